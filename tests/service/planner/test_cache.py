"""Caches keyed by request values are bounded: planning many different requests grows no planner global."""

from __future__ import annotations

import sys

import numpy as np

from fuzzygrasp.service.planner import plan
from fuzzygrasp.service.planner._cache import BoundedCache
from fuzzygrasp.service.planner.types import GripperSpec, PlannerParams
from tests.service.planner._scenes import default_intrinsics, make_scene

PLANNER_MODULES = [m for name, m in sys.modules.items() if name.startswith("fuzzygrasp.service.planner")]


def test_bounded_cache_drops_the_least_recently_used():
    c: BoundedCache[int, int] = BoundedCache(3)
    for i in range(3):
        c[i] = i
    assert c.get(0) == 0  # 0 is now the most recent
    c[3] = 3
    assert 1 not in c and {0, 2, 3} == {k for k in range(4) if k in c} and len(c) == 3
    assert c.get(99, -1) == -1


def _sizes() -> dict[str, int]:
    out = {}
    for m in list(sys.modules.values()):
        name = getattr(m, "__name__", "")
        if not name.startswith("fuzzygrasp.service.planner"):
            continue
        for k, v in vars(m).items():
            if isinstance(v, (dict, list, set, BoundedCache)) and not k.startswith("__"):
                try:
                    out[f"{name}.{k}"] = len(v)
                except TypeError:
                    pass
    return out


def test_varied_requests_grow_no_planner_global_past_its_bound():
    rng = np.random.default_rng(3)
    sc = make_scene()

    def run(i: int) -> None:
        f = float(rng.uniform(450, 700))
        intr = default_intrinsics(f=f)
        p = PlannerParams(
            seed=i,
            n_pairs=int(rng.integers(20, 300)),
            weight_color=float(rng.uniform(0.3, 0.9)),
            seg_threshold=float(rng.uniform(0.08, 0.2)),
            k_max=int(rng.integers(1, 5)),
        )
        plan(sc.frame, intr, GripperSpec(), p, background=sc.background)
        plan(sc.frame, intr, GripperSpec(), p)  # the single-frame path too

    for i in range(40):
        run(i)
    mid = _sizes()
    for i in range(40, 160):
        run(i)
    end = _sizes()
    grown = {k: (mid.get(k), v) for k, v in end.items() if v > mid.get(k, 0) and v > 256}
    assert not grown, grown
    for m in list(sys.modules.values()):
        if getattr(m, "__name__", "").startswith("fuzzygrasp.service.planner"):
            for v in vars(m).values():
                if isinstance(v, BoundedCache):
                    assert len(v) <= v.maxsize
