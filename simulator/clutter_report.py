"""``grasp-sim clutter``: runs the clutter benchmark (:mod:`fuzzygrasp.simulator.clutter`) and
writes its results.

OUT.json maps each planner to its summary (``scene``, ``rounds``, ``per_round``, ``attempts``,
``successes``, ``gsr``, ``placed``, ``cleared``, ``dr``, ``failures``, ``plan_ms_p50``,
``config``, and the round log). The report folder holds ``report.md`` and ``index.html`` (a table
per scene and planner beside the published single-view figures of VGN and GIGA, the rounds),
``chart.png`` (GSR and DR per planner, OpenCV) and ``steps/<planner>_r<RR>_s<SS>.png``: what
the planner saw at each step (:mod:`fuzzygrasp.simulator.report_pictures`: the frame cropped to
the objects, their segmentation, the chosen K's Gaussians, every candidate coloured by the rule
it broke, the grasp executed with green opening edges and yellow plates, the outcome in the key);
``index.html`` links each step's thumbnail to its picture.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fuzzygrasp.simulator.clutter import SCENES, ClutterConfig, ClutterError, StepRecord, config_dict, run_benchmark
from fuzzygrasp.simulator.objects import ObjectFile

#: Published single-view clutter-removal figures (GSR %, DR %) on their own object sets.
PUBLISHED = {
    "packed": {"VGN": (74.5, 79.2), "GIGA": (87.9, 86.0)},
    "pile": {"VGN": (60.7, 44.0), "GIGA": (69.8, 51.1)},
}
DEFAULT_SERVICE = {"zenoh": "zenoh://tcp/127.0.0.1:7447", "http": "http://127.0.0.1:8000"}


# --------------------------------------------------------------------------- pictures
def step_picture(rec: StepRecord, response: Any = None) -> np.ndarray:
    """The step's picture (BGR uint8): ``response`` (the service's PlanResponse with diagnostics;
    None: the step's viable candidates) drawn by :func:`fuzzygrasp.simulator.report_pictures.picture_bgr`."""
    from fuzzygrasp.simulator.report_pictures import picture_bgr

    outcome = "OK " + (rec.removed or "") if rec.success else (rec.reason or "")
    note = f"round {rec.round} step {rec.step}: {outcome} ({len(rec.candidates)} viable, {len(rec.on_table)} on table)"
    return picture_bgr(rec.rgb, response, rec.candidates, rec.executed, [note])


def chart(summaries: dict[str, dict], path: Path) -> None:
    """GSR and DR bars per planner, and the published figures of the scene, drawn with OpenCV."""
    import cv2

    scene = next(iter(summaries.values()))["scene"]
    rows = [(p, 100 * s["gsr"], 100 * s["dr"]) for p, s in summaries.items()]
    rows += [(f"{k} (pub.)", g, d) for k, (g, d) in PUBLISHED[scene].items()]
    W, H, left, bottom, top = 140 + 110 * len(rows), 400, 60, 60, 50
    img = np.full((H, W, 3), 255, np.uint8)
    plot_h = H - bottom - top
    for t in range(0, 101, 25):
        y = H - bottom - int(plot_h * t / 100)
        cv2.line(img, (left, y), (W - 10, y), (220, 220, 220), 1)
        cv2.putText(img, f"{t}%", (8, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    colors = ((200, 120, 30), (40, 160, 40))
    for i, (name, *vals) in enumerate(rows):
        x = left + 20 + 110 * i
        for j, v in enumerate(vals):
            y = H - bottom - int(plot_h * v / 100)
            cv2.rectangle(img, (x + 36 * j, y), (x + 36 * j + 32, H - bottom), colors[j], -1)
        cv2.putText(img, name[:14], (x, H - bottom + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    for j, key in enumerate(("GSR", "DR")):
        cv2.rectangle(img, (left + j * 80, H - 26), (left + j * 80 + 12, H - 14), colors[j], -1)
        cv2.putText(img, key, (left + j * 80 + 16, H - 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, f"clutter removal, {scene}", (left, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), img)


# --------------------------------------------------------------------------- tables
def _failures(s: dict) -> str:
    return ", ".join(f"{k}: {v}" for k, v in s["failures"].items()) or "none"


def table_rows(summaries: dict[str, dict]) -> list[list[str]]:
    """One row per planner, then the published figures: scene, planner, background, rounds, GSR, DR,
    attempts, cleared / placed, failures, round ends, plan p50."""
    rows = []
    for p, s in summaries.items():
        bg = "yes" if s["config"]["background"] else "no"
        ends = ", ".join(f"{k}: {v}" for k, v in s["round_ends"].items())
        ms = "—" if s["plan_ms_p50"] is None else f"{s['plan_ms_p50']:.1f}"
        rows.append(
            [s["scene"], p, bg, str(s["rounds"]), f"{100 * s['gsr']:.1f}", f"{100 * s['dr']:.1f}",
             str(s["attempts"]), f"{s['cleared']}/{s['placed']}", _failures(s), ends, ms]
        )  # fmt: skip
    scene = next(iter(summaries.values()))["scene"]
    for k, (g, d) in PUBLISHED[scene].items():
        rows.append([scene, f"{k} (published)", "—", "—", f"{g:.1f}", f"{d:.1f}", "—", "—", "—", "—", "—"])
    return rows


HEADER = [
    "scene",
    "planner",
    "background",
    "rounds",
    "GSR %",
    "DR %",
    "attempts",
    "cleared",
    "failures",
    "round ends",
    "plan ms p50",
]


def markdown(summaries: dict[str, dict]) -> str:
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(r) + " |" for r in table_rows(summaries)]
    cfg = next(iter(summaries.values()))["config"]
    return "\n".join(
        ["# grasp-sim clutter", "", f"Config: `{json.dumps(cfg, sort_keys=True)}`", "", *lines, "",
         "GSR = successes / attempts; DR = objects grasped out / objects placed. Published figures: "
         "single-view VGN (Breyer et al. 2020) and GIGA (Jiang et al. 2021) on their own object sets.",
         "", "Chart: `chart.png`; pictures of every step: `steps/`; the rounds: `index.html`.", ""]
    )  # fmt: skip


def write_html(report_dir: Path, summaries: dict[str, dict], pictures: dict[str, list[str]]) -> Path:
    """index.html: report.md's text and table, the chart, then each planner's rounds with a thumbnail
    of every step linking to its picture."""
    from fuzzygrasp.simulator.report_html import Gallery, Thumb, write_index

    galleries = []
    for p, s in summaries.items():
        galleries.append(Gallery(p, level=2))
        for rnd in s["round_log"]:
            prefix = f"steps/{p}_r{rnd['round']:02d}_"
            thumbs = [
                Thumb(f, f.removeprefix(prefix).removesuffix(".png"))
                for f in pictures.get(p, [])
                if f.startswith(prefix)
            ]
            title = f"round {rnd['round']}: {rnd['cleared']}/{rnd['placed']} cleared, ended: {rnd['end']}"
            galleries.append(Gallery(title, thumbs, ", ".join(rnd["objects"])))
    return write_index(report_dir, "grasp-sim clutter", markdown(summaries), galleries, images=["chart.png"])


def write_report(report_dir: Path, summaries: dict[str, dict], pictures: dict[str, list[str]]) -> None:
    """report.md, index.html and chart.png (the step pictures are written as the steps run)."""
    report_dir.mkdir(parents=True, exist_ok=True)
    chart(summaries, report_dir / "chart.png")
    (report_dir / "report.md").write_text(markdown(summaries))
    write_html(report_dir, summaries, pictures)


# --------------------------------------------------------------------------- the command
def add_parser(
    sub: Any, calib: Callable[[str], tuple[float, float]], planners: Callable[[str], tuple[str, ...]]
) -> None:
    """The ``clutter`` subcommand on ``grasp-sim``'s subparsers (``calib``, ``planners``: its
    argument types for ``--calib-error`` and ``--planner``)."""
    c = sub.add_parser("clutter", help="clutter removal (packed / pile) against a running service")
    c.add_argument("--scene", choices=SCENES, default="packed")
    c.add_argument(
        "--objects", default="builtin", help="'builtin', 'paper', 'library' or a directory of object MJCF files"
    )
    c.add_argument("--per-round", type=int, default=5)
    c.add_argument("--rounds", type=int, default=20)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--transport", choices=tuple(DEFAULT_SERVICE), default="zenoh")
    c.add_argument("--service", default=None, help="service address (zenoh://tcp/HOST:PORT or http://HOST:PORT)")
    c.add_argument("--start-service", action="store_true", help="start a service on loopback for the run, then stop it")
    c.add_argument("--calib-error", type=calib, default=(0.005, 2.0), help="hand-eye calibration error 'm,deg'")
    c.add_argument("--no-background", action="store_true", help="send only the frame, no empty-table background")
    c.add_argument("--planner", type=planners, default=("fuzzy",))
    c.add_argument("--no-noise", action="store_true", help="switch the Kinect depth/RGB noise model off")
    c.add_argument("--hold-s", type=float, default=3.0)
    c.add_argument("--timeout-s", type=float, default=10.0, help="client timeout per request")
    c.add_argument("--json", type=Path, default=None, help="write the per-planner summaries here")
    c.add_argument("--report", type=Path, default=None, help="write report.md, index.html, chart.png, steps/ here")
    c.add_argument("--quiet", action="store_true", help="no progress bar")


def _objects(spec: str) -> list[ObjectFile]:
    from fuzzygrasp.simulator.objects import discover, split_graspable

    usable, skipped = split_graspable(discover(spec))
    if skipped:
        print(f"--objects {spec}: skipping {len(skipped)} marked not graspable", file=sys.stderr)
    if not usable:
        raise SystemExit(f"--objects {spec}: every object is marked not graspable")
    return usable


def run_cli(args: argparse.Namespace) -> dict[str, dict]:
    """Run ``grasp-sim clutter`` with parsed ``args``; returns the per-planner summaries. With
    ``--start-service`` a service is started on free loopback ports for the run and stopped after."""
    if not args.start_service:
        return _run(args, args.service or DEFAULT_SERVICE[args.transport])
    if args.service:
        raise SystemExit("--start-service: starts its own service; leave --service out")
    from fuzzygrasp.client.testing import ServiceProcess, ServiceStartError

    try:
        svc = ServiceProcess(workers=1).start()
    except ServiceStartError as exc:
        raise SystemExit(f"--start-service: {exc}") from None
    try:
        return _run(args, svc.zenoh_url if args.transport == "zenoh" else svc.http_url)
    finally:
        svc.stop()


def _run(args: argparse.Namespace, addr: str) -> dict[str, dict]:
    import cv2
    from tqdm import tqdm

    from fuzzygrasp.simulator.trial import CLIENT_SIDE_PLANNERS

    if not addr.startswith(args.transport):
        raise SystemExit(
            f"--service: a {args.transport} address looks like {DEFAULT_SERVICE[args.transport]}, got {addr!r}"
        )
    try:
        base = ClutterConfig(
            scene=args.scene, per_round=args.per_round, rounds=args.rounds, seed=args.seed, planner=args.planner[0],
            calib_t_m=args.calib_error[0], calib_rot_deg=args.calib_error[1], background=not args.no_background,
            noise=not args.no_noise, hold_s=args.hold_s,
        )  # fmt: skip
    except ClutterError as exc:
        raise SystemExit(f"--{exc.field.replace('_', '-')}: {exc}") from None
    objects = _objects(args.objects)
    steps_dir = args.report / "steps" if args.report else None
    if steps_dir is not None:
        steps_dir.mkdir(parents=True, exist_ok=True)
    pictures: dict[str, list[str]] = {}
    bar = tqdm(total=base.rounds * len(args.planner), desc=f"clutter {base.scene}", unit="round", disable=args.quiet)

    def on_step(planner: str, rec: StepRecord) -> None:
        bar.set_postfix_str(f"{planner} r{rec.round} s{rec.step}: {'ok' if rec.success else rec.reason}")
        if steps_dir is not None:
            name = f"{planner}_r{rec.round:02d}_s{rec.step:02d}.png"
            cv2.imwrite(str(steps_dir / name), step_picture(rec, client.take() if client is not None else None))
            pictures.setdefault(planner, []).append(f"steps/{name}")

    client = None
    try:
        if any(p not in CLIENT_SIDE_PLANNERS for p in args.planner):
            from fuzzygrasp.client import GraspClient
            from fuzzygrasp.simulator.report_pictures import DiagnosingClient

            client = DiagnosingClient(GraspClient(addr, timeout_s=args.timeout_s))
        config = config_dict(base, str(args.objects), args.transport, addr)
        out = run_benchmark(base, args.planner, objects, client, config, on_step, lambda p, r: bar.update(1))
    finally:
        bar.close()
        if client is not None:
            client.close()
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2, sort_keys=True))
    if args.report:
        write_report(args.report, out, pictures)
    print(markdown(out))
    return out


__all__ = ["PUBLISHED", "add_parser", "chart", "markdown", "run_cli", "step_picture", "table_rows", "write_report"]
