"""The client's synthetic scenes as planner types (RGBDFrame, CameraIntrinsics), cached: rendering costs ~50 ms."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fuzzygrasp.client import synthetic
from fuzzygrasp.client.synthetic import ObjectSpec
from fuzzygrasp.service.planner.types import CameraIntrinsics, RGBDFrame


@dataclass(frozen=True, eq=False)
class PlannerScene:
    frame: RGBDFrame
    background: RGBDFrame
    intrinsics: CameraIntrinsics
    objects: tuple[ObjectSpec, ...]
    object_masks: tuple[np.ndarray, ...]
    mask: np.ndarray
    table_plane: tuple[float, float, float, float]


def planner_intrinsics(k) -> CameraIntrinsics:
    return CameraIntrinsics(fx=k.fx, fy=k.fy, cx=k.cx, cy=k.cy, width=k.width, height=k.height)


def default_intrinsics(width: int = 640, height: int = 480, f: float = 570.0) -> CameraIntrinsics:
    return planner_intrinsics(synthetic.default_intrinsics(width, height, f))


def make_scene(objects="bar", **kw) -> PlannerScene:
    """``synthetic.shapes_scene`` with the same arguments."""
    s = synthetic.shapes_scene(objects, **kw)
    return PlannerScene(
        RGBDFrame(s.rgb, s.depth_m),
        RGBDFrame(s.background_rgb, s.background_depth_m),
        planner_intrinsics(s.intrinsics),
        s.objects,
        s.object_masks,
        s.mask,
        s.table_plane,
    )


@lru_cache(maxsize=64)
def scene(kind: str = "bar", center=(320.0, 240.0), yaw: float = 0.0, seed: int = 0, noise: bool = True):
    return make_scene(kind, center_px=center, yaw_rad=yaw, seed=seed, noise=noise)
