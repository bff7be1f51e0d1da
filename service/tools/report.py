"""``docs/benchmarks.md`` from the benchmarks' JSON files (``make benchmarks`` runs them all).

Each file is recognised by its keys: the planner bench (``grasp-bench``), the transport bench
(``grasp-transport-bench``), an evaluation (``grasp-eval``), the scaling bench
(``grasp-scale-bench``). The generated part of the page is replaced; what follows the
:data:`MARKER` line in the existing page (hand-written comparisons behind changes) is kept.
Every figure is printed beside the reference measured in the same run (scikit-learn's fit, a
bare zenoh path, one replica): this machine's speed swings by 1.5x from hour to hour.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["MARKER", "render", "main"]

MARKER = "<!-- generated above; hand-written below (kept when the page is regenerated) -->"


def _f(x: Any, nd: int = 2) -> str:
    return "–" if x is None or x != x else f"{x:.{nd}f}"


def _planner(d: dict[str, Any]) -> list[str]:
    out = [
        "## Planner (`grasp-bench`)",
        "",
        f"Synthetic 640×480 frames with a background frame, {d.get('runs', '?')} plans per case, one core; ms. "
        "The reference in the same run: scikit-learn's `GaussianMixture` on the same points (last column).",
        "",
        "| case | K chosen | plan p50 | plan p90 | segment | fit | rectangles | S(R) | pose "
        "| EM / fuzzy iterations | fit vs scikit-learn |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in d["cases"]:
        st = c["stages_ms"]
        hist = ", ".join(f"K={k}: {n}" for k, n in sorted(c.get("K_hist", {}).items()))
        out.append(
            f"| {c['name']} | {c['K']} ({hist}) | **{_f(c['plan_ms_p50'])}** | {_f(c['plan_ms_p90'])} "
            f"| {_f(st['segment']['p50'])} | {_f(st['fit']['p50'])} | {_f(st['rectangles']['p50'])} "
            f"| {_f(st['quality']['p50'])} | {_f(st['pose']['p50'])} "
            f"| {_f(c['em_iters'], 1)} / {_f(c['fuzzy_iters'], 1)} (K = {c['em_K']}) | {_f(c['sklearn_ratio'], 0)}× |"
        )
    n = next((c.get("normals") for c in d["cases"] if c.get("normals")), None)
    if n and "open3d_full_frame_ms" in n:
        out += [
            "",
            f"Normals: our outline-normal field {_f(n['ours_normal_field_per_object_ms'], 3)} ms per object against "
            f"Open3D's full-frame estimate {_f(n['open3d_full_frame_ms'], 0)} ms in the same run.",
        ]
    return out


def _transport(d: dict[str, Any]) -> list[str]:
    lat = d["latency"]
    out = [
        "## Transports (`grasp-transport-bench`)",
        "",
        "One replica with one worker; overhead = round trip − the plan time the service reported for that request; "
        "p50 / p90 in ms; the paths alternate request by request. The references in the same run: the bare zenoh "
        "paths (`zenoh*` rows send the bytes with a plain zenoh session, no SDK).",
        "",
    ]
    pays = lat.get("payloads", {})
    names = list(pays)
    out.append("| path | " + " | ".join(f"{p} ({pays[p].get('frame', '')})" for p in names) + " |")
    out.append("|---|" + "---|" * len(names))
    paths = [k for k, v in pays[names[0]].items() if isinstance(v, dict) and "overhead_ms_p50" in v]
    for k in paths:
        cells = []
        for p in names:
            v = pays[p].get(k)
            cells.append(f"{_f(v['overhead_ms_p50'])} / {_f(v['overhead_ms_p90'])}" if v else "–")
        out.append(f"| `{k}` | " + " | ".join(cells) + " |")
    sdk = lat.get("sdk_paths")
    if sdk:
        out += [
            "",
            "The whole SDK call (`GraspClient.plan_request`, encoding and decoding included), overhead p50 / p90 ms:",
            "",
        ]
        out.append("| SDK path | " + " | ".join(sdk) + " |")
        out.append("|---|" + "---|" * len(sdk))
        for k in next(iter(sdk.values())):
            out.append(
                f"| {k} | "
                + " | ".join(f"{_f(sdk[p][k]['overhead_ms_p50'])} / {_f(sdk[p][k]['overhead_ms_p90'])}" for p in sdk)
                + " |"
            )
    thr = d.get("throughput")
    if thr:
        one, two = thr.get("one", {}), thr.get("two", {})
        out += [
            "",
            f"Throughput, 4 Zenoh clients, {one.get('frame', '')}: one worker {_f(one.get('throughput_rps'), 1)} req/s, "
            f"two workers {_f(two.get('throughput_rps'), 1)} req/s: **{_f(thr.get('speedup'))}×**.",
        ]
    return out


def _evaluation(d: dict[str, Any], name: str) -> list[str]:
    acc = d.get("accuracy") or d.get("image_wise_accuracy")
    n_ok, n = d.get("correct"), d.get("n")
    return [
        f"## Real frames: {name} (`grasp-eval {d.get('dataset', name)}`)",
        "",
        f"Image-wise accuracy of the top-ranked grasp (angle < 30°, IoU > 0.25), no background, no mask: "
        f"**{_f(100 * acc, 1) if acc is not None else '–'} %** ({n_ok}/{n}), seed {d.get('seed', 0)}.",
    ]


def _machine(m: Any) -> str:
    if not isinstance(m, dict):
        return str(m)
    load = m.get("loadavg_before") or [float("nan")]
    return f"{m.get('cpus', '?')} vCPUs, {m.get('cpu_model', '?')}, load average {_f(load[0], 1)} before the run"


def _scale(d: dict[str, Any]) -> list[str]:
    size = d.get("frame_size", "")
    size = "×".join(str(x) for x in size) if isinstance(size, (list, tuple)) else size
    out = [
        "## Scale-out (`grasp-scale-bench`)",
        "",
        f"A Zenoh router + N replicas of {d.get('workers_per_replica', 1)} worker, {d.get('clients')} closed-loop clients, "
        f"{size} frames, all on one machine ({_machine(d.get('machine'))}). The reference: one replica.",
        "",
        "| replicas | requests | errors | req/s | p50 (ms) | p99 (ms) | ratio to 1 |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in d.get("rows", []):
        out.append(
            f"| {r['replicas']} | {r['requests']} | {r['errors']} | {_f(r['throughput_rps'], 1)} | {_f(r['p50_ms'], 1)} "
            f"| {_f(r['p99_ms'], 1)} | {_f(r['ratio_to_1'])} |"
        )
    return out


def _kind(d: dict[str, Any]) -> str:
    if "cases" in d and "one_core" in d:
        return "planner"
    if "latency" in d or "throughput" in d:
        return "transport"
    if "rows" in d and "workers_per_replica" in d:
        return "scale"
    if "dataset" in d and "accuracy" in d:
        return "evaluation"
    raise ValueError("not a benchmark file this report knows")


def render(files: list[Path], keep: str = "") -> str:
    """The page for ``files`` (any order), with ``keep`` (the hand-written tail) after :data:`MARKER`."""
    sections: dict[str, list[list[str]]] = {}
    for f in files:
        d = json.loads(f.read_text())
        kind = _kind(d)
        if kind == "planner":
            sections.setdefault(kind, []).append(_planner(d))
        elif kind == "transport":
            sections.setdefault(kind, []).append(_transport(d))
        elif kind == "scale":
            sections.setdefault(kind, []).append(_scale(d))
        else:
            sections.setdefault(kind, []).append(_evaluation(d, f.stem))
    today = _dt.date.today().isoformat()
    head = [
        "# Benchmarks",
        "",
        f"Generated by `python -m fuzzygrasp.service.tools.report` from the benchmarks' JSON ({today}; `make benchmarks` "
        "reruns them all). Machine: the project's 2-vCPU development VM, no GPU. Its speed swings by up to 1.5× "
        "from hour to hour, so compare figures only with the reference measured in the same run.",
        "",
    ]
    body: list[str] = []
    for kind in ("planner", "evaluation", "transport", "scale"):
        for s in sections.get(kind, []):
            body += s + [""]
    return "\n".join(head + body + [MARKER, ""]) + (keep.lstrip("\n") if keep else "")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m fuzzygrasp.service.tools.report", description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="+", type=Path, help="benchmark JSON files")
    p.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"), help="the page to (re)write")
    a = p.parse_args(argv)
    keep = ""
    if a.out.is_file():
        old = a.out.read_text()
        if MARKER in old:
            keep = old.split(MARKER, 1)[1]
    try:
        text = render(a.files, keep)
    except (ValueError, KeyError, OSError) as e:
        print(f"report: {e}", file=sys.stderr)
        return 2
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(text)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
