"""Trial sets over objects, their summary (OUT.json) and the report folder.

Seeding: trial ``i`` of object ``j`` uses ``np.random.default_rng([seed, j, i])``; equal seeds give
equal placements, calibration errors and sensor noise, so planners compare on the same trials.

Report folder: ``report.md`` (Table 2 style success per object + overall; Table 1 style planning
time and K per object, fuzzy vs standard EM, measured by re-sending each captured frame with
``params={"em_variant": "standard"}``; baselines when run), ``overlays/<planner>_<object>_<ii>.png``
(what the planner saw, :mod:`fuzzygrasp.simulator.report_pictures`: the frame cropped to the object,
its segmentation, the chosen K's Gaussians, every candidate coloured by the rule it broke, the
grasp executed with green opening edges and yellow plates, the outcome in the key),
``success.png`` (bar chart drawn with OpenCV) and ``index.html`` (the tables, the chart and each
trial's thumbnail linking to its picture).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fuzzygrasp.simulator.objects import ObjectFile
from fuzzygrasp.simulator.report_pictures import DiagnosingClient
from fuzzygrasp.simulator.trial import CLIENT_SIDE_PLANNERS, EXECUTION, TrialConfig, TrialRecord, TrialRunner
from fuzzygrasp.simulator.world import make_world

if TYPE_CHECKING:
    from fuzzygrasp.client import GraspClient


@dataclass(frozen=True)
class ExperimentConfig:
    objects: str
    trials: int
    seed: int
    transport: str
    service: str
    trial: TrialConfig
    planners: tuple[str, ...] = ("fuzzy",)

    def __post_init__(self) -> None:
        if self.trials < 1:
            raise ValueError("trials: must be >= 1")
        if self.transport not in ("zenoh", "http"):
            raise ValueError("transport: must be 'zenoh' or 'http'")


def run_object_trials(
    obj: ObjectFile,
    j: int,
    cfg: ExperimentConfig,
    trial_cfg: TrialConfig,
    client,
    on_trial: Callable[[TrialRecord], None] | None = None,
) -> list[TrialRecord]:
    world = make_world(obj.path)
    runner = TrialRunner(world, obj.name)
    out = []
    try:
        for i in range(cfg.trials):
            rng = np.random.default_rng([cfg.seed, j, i])
            rec = runner.run(client, rng, trial_cfg)
            out.append(rec)
            if on_trial:
                on_trial(rec)
    finally:
        runner.close()
    return out


def _p50(xs: Iterable[float | None]) -> float | None:
    v = [x for x in xs if x is not None]
    return round(float(np.median(v)), 3) if v else None


def _mode(xs: Iterable[int | None]) -> int | None:
    v = [x for x in xs if x is not None]
    if not v:
        return None
    vals, counts = np.unique(v, return_counts=True)
    return int(vals[np.argmax(counts)])


def summarize(records: dict[str, list[TrialRecord]]) -> dict:
    per = {}
    total = succ = 0
    for name, recs in records.items():
        fails: dict[str, int] = {}
        for r in recs:
            if not r.success:
                fails[r.reason or "unknown"] = fails.get(r.reason or "unknown", 0) + 1
        s = sum(r.success for r in recs)
        per[name] = {
            "trials": len(recs),
            "successes": int(s),
            "success_rate": round(s / len(recs), 4) if recs else 0.0,
            "failures": fails,
            "plan_ms_p50": _p50(r.plan_ms for r in recs),
            "roundtrip_ms_p50": _p50(r.roundtrip_ms for r in recs),
            "K": _mode(r.k for r in recs),
            "standard_plan_ms_p50": _p50(r.standard_plan_ms for r in recs),
            "fit_ms_p50": _p50(r.fit_ms for r in recs),
            "standard_fit_ms_p50": _p50(r.standard_fit_ms for r in recs),
            "em_iterations_p50": _p50(r.em_iterations for r in recs),
            "standard_em_iterations_p50": _p50(r.standard_em_iterations for r in recs),
            "standard_K": _mode(r.standard_k for r in recs),
            "trial_wall_s_p50": _p50(r.wall_s for r in recs),
        }
        total += len(recs)
        succ += s
    return {
        "overall_success": round(succ / total, 4) if total else 0.0,
        "trials": total,
        "successes": int(succ),
        "per_object": per,
    }


# --------------------------------------------------------------------------- report
def trial_notes(planner: str, index: int, rec: TrialRecord) -> list[str]:
    """The lines a trial's picture gives in its key: which trial, its outcome, K and planning time."""
    head = f"{planner} / {rec.object_name} #{index}: {'OK' if rec.success else rec.reason}"
    if rec.k is not None:
        head += f", K = {rec.k}"
    if rec.plan_ms is not None:
        head += f", planned in {rec.plan_ms:.1f} ms"
    return [head] + ([rec.message] if rec.message and not rec.success else [])


def draw_overlay(planner: str, index: int, rec: TrialRecord) -> np.ndarray:
    """The trial's picture (BGR), :func:`fuzzygrasp.simulator.report_pictures.picture_bgr`."""
    from fuzzygrasp.simulator.report_pictures import picture_bgr

    tried = [rec.candidate] if rec.candidate is not None else []
    return picture_bgr(rec.rgb, rec.response, tried, rec.candidate, trial_notes(planner, index, rec))


def bar_chart(series: dict[str, dict[str, float]], path: Path, title: str = "grasp success per object") -> None:
    """Grouped bars (one group per object, one bar per planner) drawn with OpenCV."""
    import cv2

    planners = list(series)
    objects = list(next(iter(series.values())).keys()) if series else []
    W, H, left, bottom, top = 120 + 90 * max(1, len(objects)), 420, 60, 70, 50
    img = np.full((H, W, 3), 255, np.uint8)
    colors = [(200, 120, 30), (40, 160, 40), (40, 40, 200), (140, 140, 140)]
    plot_h = H - bottom - top
    for t in range(0, 101, 25):
        y = H - bottom - int(plot_h * t / 100)
        cv2.line(img, (left, y), (W - 10, y), (220, 220, 220), 1)
        cv2.putText(img, f"{t}%", (8, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    group_w = (W - left - 20) / max(1, len(objects))
    bw = max(4, int(group_w * 0.8 / max(1, len(planners))))
    for oi, name in enumerate(objects):
        x0 = int(left + oi * group_w + group_w * 0.1)
        for pi, pl in enumerate(planners):
            v = series[pl].get(name, 0.0)
            x = x0 + pi * bw
            y = H - bottom - int(plot_h * v)
            cv2.rectangle(img, (x, y), (x + bw - 2, H - bottom), colors[pi % len(colors)], -1)
        cv2.putText(img, name[:10], (x0, H - bottom + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    for pi, pl in enumerate(planners):
        cv2.rectangle(img, (left + pi * 110, H - 30), (left + pi * 110 + 12, H - 18), colors[pi % len(colors)], -1)
        cv2.putText(img, pl, (left + pi * 110 + 16, H - 19), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, title, (left, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), img)


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def markdown_report(summaries: dict[str, dict], config: dict) -> str:
    planners = list(summaries)
    main = summaries[planners[0]]
    objects = list(main["per_object"])
    lines = [
        "# grasp-sim report",
        "",
        f"Config: `{json.dumps(config, sort_keys=True)}`",
        "",
        "## Table 2 — grasp success (simulated Baxter, one object at a time)",
        "",
    ]
    head = "| object | " + " | ".join(f"{p} success" for p in planners) + " | failures (" + planners[0] + ") |"
    lines += [head, "|---|" + "---|" * len(planners) + "---|"]
    for name in objects:
        cells = []
        for p in planners:
            po = summaries[p]["per_object"].get(name, {})
            cells.append(f"{po.get('successes', 0)}/{po.get('trials', 0)} ({_pct(po.get('success_rate', 0.0))})")
        fails = ", ".join(f"{k}: {v}" for k, v in sorted(main["per_object"][name]["failures"].items())) or "—"
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {fails} |")
    lines.append(
        "| **overall** | " + " | ".join(f"**{_pct(summaries[p]['overall_success'])}**" for p in planners) + " | |"
    )
    lines += [
        "",
        "## Table 1 — planning time (service-reported, p50) and K per object",
        "",
        "| object | plan, fuzzy EM (ms) | plan, standard EM (ms) | fit only, fuzzy (ms) | fit only, standard (ms) "
        "| EM iterations fuzzy / standard | K (fuzzy) | K (standard) | round trip (ms) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    fz = summaries.get("fuzzy", main)["per_object"]
    for name in objects:
        po = fz.get(name, {})
        std_ms = po.get("standard_plan_ms_p50")
        std_k = po.get("standard_K")
        if "standard" in summaries:
            sp = summaries["standard"]["per_object"].get(name, {})
            std_ms = std_ms if std_ms is not None else sp.get("plan_ms_p50")
            std_k = std_k if std_k is not None else sp.get("K")
        f = lambda v: "—" if v is None else f"{v:.2f}" if isinstance(v, float) else str(v)  # noqa: E731
        lines.append(
            f"| {name} | {f(po.get('plan_ms_p50'))} | {f(std_ms)} | {f(po.get('fit_ms_p50'))} | "
            f"{f(po.get('standard_fit_ms_p50'))} | {f(po.get('em_iterations_p50'))} / "
            f"{f(po.get('standard_em_iterations_p50'))} | {f(po.get('K'))} | {f(std_k)} | "
            f"{f(po.get('roundtrip_ms_p50'))} |"
        )
    lines += [
        "",
        "Times are the service's timings_ms (plan = the whole planner incl. segmentation; fit = the "
        "mixture fits of every K tried), p50 over trials. Standard-EM figures come from re-sending each "
        "captured frame with params em_variant=standard. K = 1 is closed form (no EM iterations).",
        "Execution: every grasp is the planner's 7-D pose executed verbatim (config.execution = "
        "service_pose): T_base_camera_est x the returned pose x the gripper's TCP offset, opening = width_m "
        "+ the gripper's margin; trial_log holds the poses returned, commanded and reached.",
        "Random baseline: a random rectangle on the object's pixels (depth background subtraction), "
        "uniform angle, 2-7 cm opening, posed in the simulator (approach along the local table normal, "
        "finger tips down to the table).",
        "GR-ConvNet: the authors' Cornell model (onnxruntime, in the simulator), centre 224x224 crop and "
        "post-processing as its repository; its grasp top-down from its rectangle and the depth at its centre, "
        "finger tips 1.5 cm below that point (the guarded descent stops them on the table).",
        "",
        "Overlays: `overlays/` (the grasp executed: green = opening edges, yellow = plates; the other "
        "candidates coloured by the rule they broke, key under each picture). Chart: `success.png`. "
        "Thumbnails of every trial: `index.html`.",
        "",
    ]
    return "\n".join(lines)


def write_report(
    report_dir: Path, records: dict[str, dict[str, list[TrialRecord]]], summaries: dict[str, dict], config: dict
) -> Path:
    import cv2

    report_dir.mkdir(parents=True, exist_ok=True)
    ov = report_dir / "overlays"
    ov.mkdir(exist_ok=True)
    from fuzzygrasp.simulator.report_html import Gallery, Thumb, write_index

    galleries = []
    for planner, per in records.items():
        for name, recs in per.items():
            thumbs = []
            for i, r in enumerate(recs):
                f = f"{planner}_{name}_{i:02d}.png"
                cv2.imwrite(str(ov / f), draw_overlay(planner, i, r))
                thumbs.append(Thumb(f"overlays/{f}", f"#{i} " + ("OK" if r.success else str(r.reason))))
            galleries.append(Gallery(f"{planner} / {name}", thumbs))
    bar_chart(
        {p: {n: s["success_rate"] for n, s in summ["per_object"].items()} for p, summ in summaries.items()},
        report_dir / "success.png",
    )
    md = report_dir / "report.md"
    text = markdown_report(summaries, config)
    md.write_text(text)
    write_index(report_dir, "grasp-sim report", text, galleries, images=["success.png"])
    return md


def config_dict(cfg: ExperimentConfig) -> dict:
    d = asdict(cfg)
    d["planners"] = list(cfg.planners)
    d["execution"] = EXECUTION
    return d


def trial_entry(planner: str, index: int, r: TrialRecord) -> dict:
    """One trial of OUT.json's ``trial_log``: the outcome and, when a grasp ran, the grasp as returned
    (camera frame), the TCP pose commanded and reached (base frame)."""
    e = {
        "planner": planner,
        "object": r.object_name,
        "index": index,
        "success": r.success,
        "reason": r.reason,
        "message": r.message,
        "pose_xy_yaw": [round(v, 4) for v in r.pose_xy_yaw],
        "plan_ms": r.plan_ms,
        "roundtrip_ms": r.roundtrip_ms,
        "k": r.k,
        "grasps_tried": r.grasps_tried,
        "wall_s": round(r.wall_s, 3),
        "mujoco_warnings": r.warnings,
    }
    if r.execution is not None:
        e.update(r.execution.to_json())
        e["calib_shift_m"] = None if r.calib_shift_m is None else round(r.calib_shift_m, 5)
    if r.T_base_camera_est is not None:
        e["T_base_camera_est"] = [[float(v) for v in row] for row in r.T_base_camera_est]
    return e


def run_experiment(
    cfg: ExperimentConfig,
    objects: list[ObjectFile],
    client_factory: Callable[[], GraspClient] | None,
    progress: bool = True,
    pictures: bool = True,
) -> tuple[dict, dict[str, dict[str, list[TrialRecord]]], dict[str, dict]]:
    """Every planner x object x trial. Returns (OUT.json dict, records, per-planner summaries).

    ``pictures``: re-plan each trial's request once with diagnostics for the report's picture
    (outside the timed call); False when no report is written."""
    from tqdm import tqdm

    total = len(cfg.planners) * len(objects) * cfg.trials
    bar = tqdm(total=total, desc="trials", unit="trial", disable=not progress, dynamic_ncols=True)
    records: dict[str, dict[str, list[TrialRecord]]] = {}
    summaries: dict[str, dict] = {}
    client: DiagnosingClient | None = None
    t0 = time.perf_counter()
    try:
        if any(p not in CLIENT_SIDE_PLANNERS for p in cfg.planners) and client_factory is not None:
            client = DiagnosingClient(client_factory())  # the report's pictures: what the planner saw
        for planner in cfg.planners:
            tcfg = TrialConfig(**{**asdict(cfg.trial), "planner": planner})
            per: dict[str, list[TrialRecord]] = {}
            for j, obj in enumerate(objects):

                def tick(rec: TrialRecord, planner=planner) -> None:
                    rec.response = client.take() if client is not None and pictures else None
                    bar.set_postfix_str(f"{planner}/{rec.object_name}: {'ok' if rec.success else rec.reason}")
                    bar.update(1)

                per[obj.name] = run_object_trials(obj, j, cfg, tcfg, client, tick)
            records[planner] = per
            summaries[planner] = summarize(per)
    finally:
        bar.close()
        if client is not None:
            client.close()
    main = summaries[cfg.planners[0]]
    out = {
        "overall_success": main["overall_success"],
        "per_object": main["per_object"],
        "config": config_dict(cfg),
        "wall_s": round(time.perf_counter() - t0, 2),
    }
    out["trial_log"] = [
        trial_entry(p, i, r) for p, per in records.items() for recs in per.values() for i, r in enumerate(recs)
    ]
    if len(cfg.planners) > 1:
        out["baselines"] = {
            p: {"overall_success": s["overall_success"], "per_object": s["per_object"]}
            for p, s in summaries.items()
            if p != cfg.planners[0]
        }
    return out, records, summaries
