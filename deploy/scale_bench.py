"""Scaling benchmark: ``grasp-scale-bench [--duration S] [--counts 1,2,3] [--json OUT]``.

Starts a Zenoh router (``python -m fuzzygrasp.deploy.router``) on loopback, then
1, 2, 3 service replicas in client mode behind it, and after each addition runs
the load tool (:func:`fuzzygrasp.client.loadtest.run_load`, Zenoh through the
router) for ``--duration`` seconds, in a closed loop at one concurrency for
every count. Prints one table: replicas, answered requests, errors, throughput,
latency p50/p99 and the throughput ratio to one replica, with the core count and
load average. Everything is torn down at the end, also on Ctrl-C. See
docs/decisions.md, "Scaling benchmark".
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path
from typing import Any

from fuzzygrasp.client.loadtest import load_frames, run_load
from fuzzygrasp.client.schema import encode_request

from .topology import Topology

MAX_DURATION_S = 120.0
MAX_COUNT = 8


def _size(s: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in s.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--size: write WxH, e.g. 640x480, got {s!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise argparse.ArgumentTypeError("--size: each side must be 16..4096 px")
    return w, h


def _counts(s: str) -> tuple[int, ...]:
    try:
        counts = tuple(sorted({int(x) for x in s.split(",") if x.strip()}))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--counts: write e.g. 1,2,3, got {s!r}") from None
    if not counts or counts[0] < 1 or counts[-1] > MAX_COUNT:
        raise argparse.ArgumentTypeError(f"--counts: replica counts must be 1..{MAX_COUNT}")
    return counts


def machine() -> dict[str, Any]:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpus": os.cpu_count(),
        "cpu_model": model or platform.processor(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "loadavg_before": list(os.getloadavg()),
    }


def run(
    duration_s: float,
    counts: tuple[int, ...],
    clients: int,
    workers: int,
    size: tuple[int, int],
    deadline_s: float,
    quiet: bool,
    frames: str = "synthetic",
) -> dict[str, Any]:
    rows: list[dict[str, Any]] = []
    info = machine()
    frame = load_frames(frames, size=size)[0]
    request_bytes = len(encode_request(frame, binary=True))
    with Topology(0, workers=workers) as topo:
        for n in counts:
            while len(topo.replicas) < n:
                topo.add_replica(f"r{len(topo.replicas) + 1}")
            rep = run_load(
                "zenoh",
                clients=clients,
                duration_s=duration_s,
                service=topo.client_url,
                size=size,
                frames=frames,
                deadline_s=deadline_s,
                warmup=max(2, clients),
                quiet=True,
            )
            row = {
                "replicas": n,
                "requests": rep["requests"],
                "errors": rep["errors"],
                "throughput_rps": rep["throughput_rps"],
                "p50_ms": rep["latency_ms"]["p50"],
                "p99_ms": rep["latency_ms"]["p99"],
                "plan_ms_p50": rep.get("plan_ms_p50"),
                "answers_by_replica": rep["replicas"],
                "errors_by_kind": rep["errors_by_kind"],
            }
            rows.append(row)
            if not quiet:
                print(f"  {n} replica(s): {row['throughput_rps']:.1f} req/s", file=sys.stderr, flush=True)
    base = rows[0]["throughput_rps"] or None
    for r in rows:
        r["ratio_to_1"] = round(r["throughput_rps"] / base, 3) if base else None
    info["loadavg_after"] = list(os.getloadavg())
    return {
        "machine": info,
        "duration_s": duration_s,
        "clients": clients,
        "workers_per_replica": workers,
        "frame_size": list(size),
        "frames": frames,
        "request_bytes": request_bytes,
        "rows": rows,
    }


def table(result: dict[str, Any]) -> str:
    m = result["machine"]
    head = (
        f"machine: {m['cpus']} CPUs ({m['cpu_model']}), load avg before {m['loadavg_before'][0]:.2f}; "
        f"{result['clients']} clients, {result['workers_per_replica']} worker(s)/replica, "
        f"{result['frame_size'][0]}x{result['frame_size'][1]} frames ({result['request_bytes'] / 1e6:.2f} MB a request), "
        f"{result['duration_s']:.0f} s per count\n"
    )
    lines = [
        "| replicas | requests | errors | throughput (req/s) | p50 (ms) | p99 (ms) | ratio to 1 |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in result["rows"]:
        p50 = "-" if r["p50_ms"] is None else f"{r['p50_ms']:.1f}"
        p99 = "-" if r["p99_ms"] is None else f"{r['p99_ms']:.1f}"
        ratio = "-" if r["ratio_to_1"] is None else f"{r['ratio_to_1']:.2f}"
        lines.append(
            f"| {r['replicas']} | {r['requests']} | {r['errors']} | {r['throughput_rps']:.1f} | "
            f"{p50} | {p99} | {ratio} |"
        )
    return head + "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="grasp-scale-bench", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--duration", type=float, default=10.0, help=f"seconds of load per replica count (max {MAX_DURATION_S:.0f})"
    )
    ap.add_argument("--counts", type=_counts, default=(1, 2, 3), help="replica counts, e.g. 1,2,3")
    ap.add_argument("--clients", type=int, default=None, help="concurrent requests (default 2 x the largest count)")
    ap.add_argument("--workers", type=int, default=1, help="planner workers per replica (default 1)")
    ap.add_argument("--size", type=_size, default=(640, 480), help="synthetic frame size WxH (default 640x480)")
    ap.add_argument(
        "--frames", default="synthetic", help="'synthetic' or a directory of .npz frames (the load tool's format)"
    )
    ap.add_argument("--deadline-s", type=float, default=5.0, help="per-request deadline (default 5)")
    ap.add_argument("--json", dest="json_out", type=Path, default=None, help="write the result here")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    if not (0 < a.duration <= MAX_DURATION_S):
        ap.error(f"--duration must be in (0, {MAX_DURATION_S:.0f}] seconds")
    clients = a.clients if a.clients is not None else 2 * a.counts[-1]
    if not (1 <= clients <= 256):
        ap.error("--clients must be 1..256")
    if not (1 <= a.workers <= 16):
        ap.error("--workers must be 1..16")
    result = run(a.duration, a.counts, clients, a.workers, a.size, a.deadline_s, a.quiet, a.frames)
    print(table(result), flush=True)
    if a.json_out is not None:
        a.json_out.parent.mkdir(parents=True, exist_ok=True)
        a.json_out.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
