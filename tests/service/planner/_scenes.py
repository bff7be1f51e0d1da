"""Cached synthetic scenes for the planner tests (rendering costs ~50 ms each)."""

from __future__ import annotations

from functools import lru_cache

from fuzzygrasp.service.planner.synthetic import make_scene


@lru_cache(maxsize=64)
def scene(kind: str = "bar", center=(320.0, 240.0), yaw: float = 0.0, seed: int = 0, noise: bool = True):
    return make_scene(kind, center_px=center, yaw_rad=yaw, seed=seed, noise=noise)
