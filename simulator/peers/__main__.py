"""``python -m fuzzygrasp.simulator.peers [--repeat N] [--threads T]``: time GR-ConvNet on this machine.

Runs the model (onnxruntime, ``--threads`` threads, default 1) on a synthetic
640x480 frame of a box on a table and prints the forward pass's and the whole
plan's (crop, forward, post-processing, poses) p50 and p90 in milliseconds, after
a few warm-up runs.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from fuzzygrasp.client.schema import Intrinsics
from fuzzygrasp.simulator.peers.grconvnet import GRConvNet, PeerError, model_path

WARMUP_RUNS = 3


def _frame() -> tuple[np.ndarray, np.ndarray, Intrinsics]:
    depth = np.full((480, 640), 0.65, np.float32)
    rgb = np.full((480, 640, 3), 200, np.uint8)
    depth[225:255, 290:350] = 0.61
    rgb[225:255, 290:350] = (200, 30, 30)
    return rgb, depth, Intrinsics(585.0, 585.0, 319.5, 239.5, 640, 480)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m fuzzygrasp.simulator.peers", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=50, help="timed runs of each (default 50)")
    p.add_argument("--threads", type=int, default=1, help="onnxruntime intra-op threads (default 1)")
    a = p.parse_args(argv)
    if a.repeat < 1:
        p.error("--repeat: must be >= 1")
    try:
        net = GRConvNet(model_path(), threads=a.threads)
    except PeerError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    rgb, depth, K = _frame()
    for _ in range(WARMUP_RUNS):
        net.plan(rgb, depth, K)
    forward, total = [], []
    for _ in range(a.repeat):
        net.plan(rgb, depth, K)
        forward.append(net.last_timings_ms["forward"])
        total.append(net.last_timings_ms["plan"])
    out = {
        "threads": a.threads,
        "runs": a.repeat,
        "forward_ms_p50": round(float(np.percentile(forward, 50)), 1),
        "forward_ms_p90": round(float(np.percentile(forward, 90)), 1),
        "plan_ms_p50": round(float(np.percentile(total, 50)), 1),
        "plan_ms_p90": round(float(np.percentile(total, 90)), 1),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
