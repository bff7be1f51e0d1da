"""Soak: 60 s of valid requests whose camera, gripper and parameters change request by request.

No request may fail, and the service's memory (the I/O process and its workers, proportional set
size) may grow by less than 10 MB after the first 10 s: every cache keyed by request values is
bounded. Bounded in time (60 s of sending) and work (small frames, two transports alternating).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from fuzzygrasp.client import GraspClient, GripperSpec
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess, _children

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

DURATION_S = 60.0
WARM_S = 10.0
MAX_GROWTH_MB = 10.0
SIZES = ((320, 240), (256, 192), (160, 120), (224, 168))  # the largest first: its working set is reached early


def _pss_mb(pids: list[int]) -> float:
    """Proportional set size of ``pids`` together, MB (shared pages counted once across them)."""
    total = 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/smaps_rollup") as f:
                for line in f:
                    if line.startswith("Pss:"):
                        total += int(line.split()[1])
                        break
        except OSError:
            pass
    return total / 1024.0


def _request(rng: np.random.Generator, i: int):
    w, h = SIZES[i % len(SIZES)]
    f = float(rng.uniform(0.8, 1.25)) * 0.9 * w  # a different camera every time
    scene = synthetic_scene(
        w,
        h,
        fx=f,
        fy=f * float(rng.uniform(0.98, 1.02)),
        box_angle_rad=float(rng.uniform(-1.5, 1.5)),
        seed=int(rng.integers(1 << 30)),
    )
    gripper = GripperSpec(
        max_opening_m=float(rng.uniform(0.05, 0.12)),
        plate_width_m=float(rng.uniform(0.008, 0.02)),
        plate_length_m=float(rng.uniform(0.015, 0.03)),
        finger_depth_m=float(rng.uniform(0.02, 0.05)),
    )
    params = {
        "seed": int(rng.integers(1 << 31)),
        "weight_color": round(float(rng.uniform(0.4, 0.8)), 3),
        "weight_depth": round(float(rng.uniform(0.2, 0.6)), 3),
        "seg_threshold": round(float(rng.uniform(0.08, 0.16)), 3),
        "n_pairs": int(rng.integers(40, 200)),
        "k_max": int(rng.integers(1, 7)),
        "n_points": int(rng.integers(150, 600)),
    }
    bg = i % 2 == 0
    return scene, gripper, params, bg


def test_a_minute_of_varied_requests_keeps_memory_flat():
    rng = np.random.default_rng(7)
    with ServiceProcess(workers=2) as svc:
        pids = [svc.proc.pid, *_children(svc.proc.pid)]
        clients = [GraspClient(f"zenoh://{svc.zenoh_endpoint}", timeout_s=30), GraspClient(svc.http_url, timeout_s=30)]
        try:
            t0 = time.monotonic()
            base = None
            n, errors, samples = 0, [], []
            while (now := time.monotonic()) - t0 < DURATION_S:
                if base is None and now - t0 >= WARM_S:
                    base = _pss_mb(pids)
                scene, gripper, params, bg = _request(rng, n)
                kw = (
                    dict(background_rgb=scene.background_rgb, background_depth_m=scene.background_depth_m) if bg else {}
                )
                try:
                    clients[n % 2].plan(
                        scene.rgb,
                        scene.depth_m,
                        scene.intrinsics,
                        gripper=gripper,
                        params=params,
                        request_id=f"soak-{n}",
                        **kw,
                    )
                except Exception as e:  # noqa: BLE001 - every failure is counted and shown
                    errors.append(f"{n}: {type(e).__name__}: {e}")
                n += 1
                if n % 50 == 0:
                    samples.append(round(_pss_mb(pids), 1))
            end = _pss_mb(pids)
        finally:
            for c in clients:
                c.close()
    assert not errors, errors[:5]
    assert n > 200, f"only {n} requests in {DURATION_S} s"
    assert base is not None
    growth = end - base
    print(f"soak: {n} requests, PSS {base:.1f} -> {end:.1f} MB (+{growth:.1f}); samples {samples}")
    assert growth < MAX_GROWTH_MB, (base, end, samples)
