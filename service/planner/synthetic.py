"""Synthetic RGB-D table scenes with known geometry (numpy only), for tests, the demo and the benchmark.

A pinhole camera (640x480, fx = fy = 570 px by default) looks down at a table
plane ~0.85 m away (optionally tilted). Objects are prisms standing on the
table, rendered by their top faces (the sides are not seen from above):

* ``bar``  -- 0.16 x 0.03 m box, 0.025 m high: one Gaussian suffices (K = 1).
* ``T``    -- a hammer-like T: handle 0.20 x 0.025 m, head 0.12 x 0.03 m at
  one end: K = 1 is too wide for an 85 mm gripper, K = 2 gives the handle.
* ``ring`` -- a roll of tape, radii 0.032 / 0.05 m, 0.045 m high (the paper's
  worked example: K = 1 too wide, K = 2 plates collide, K = 3 proper).

Noise model (when ``noise=True``): depth sigma = 1.2 mm + 1.9 mm * (z - 0.4)^2
(a Kinect-like axial model), 1 mm quantisation, 0.3 % random dropouts (0)
in small blobs and an IR-shadow band of missing depth on one side of each
object's outline; RGB noise sigma 3 with a faint table texture. A background
frame of the empty table has independent noise. Everything is seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .types import CameraIntrinsics, RGBDFrame

__all__ = ["ObjectSpec", "SyntheticScene", "make_scene", "default_intrinsics", "SHAPES"]

SHAPES = ("bar", "T", "ring")
_COLOURS = {"bar": (40, 70, 200), "T": (170, 40, 40), "ring": (230, 200, 40)}
_HEIGHTS = {"bar": 0.025, "T": 0.03, "ring": 0.045}


def default_intrinsics(width: int = 640, height: int = 480, f: float = 570.0) -> CameraIntrinsics:
    return CameraIntrinsics(fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)


@dataclass(frozen=True)
class ObjectSpec:
    """One object: ``kind`` in SHAPES, centre in pixels (where its footprint centre is seen), yaw in the image (rad)."""

    kind: str
    center_px: tuple[float, float] = (320.0, 240.0)
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in SHAPES:
            raise ValueError(f"kind must be one of {SHAPES}, got {self.kind!r}")


@dataclass(frozen=True, eq=False)
class SyntheticScene:
    frame: RGBDFrame
    background: RGBDFrame
    intrinsics: CameraIntrinsics
    objects: tuple[ObjectSpec, ...]
    object_masks: tuple[np.ndarray, ...]  # ground-truth visible top faces, one per object
    table_plane: tuple[float, float, float, float]
    mask: np.ndarray = field(repr=False, default=None)  # union of object_masks

    @property
    def name(self) -> str:
        return "+".join(o.kind for o in self.objects)


def _inside(kind: str, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Shape membership in the object's own frame (metres, x along its length)."""
    if kind == "bar":
        return (np.abs(x) <= 0.08) & (np.abs(y) <= 0.015)
    if kind == "T":
        handle = (np.abs(x) <= 0.10) & (np.abs(y) <= 0.0125)
        head = (x >= 0.07) & (x <= 0.10) & (np.abs(y) <= 0.06)
        return handle | head
    r2 = x * x + y * y
    return (r2 <= 0.05**2) & (r2 >= 0.032**2)


def make_scene(objects="bar", center_px=(320.0, 240.0), yaw_rad: float = 0.0, seed: int = 0,
               table_depth_m: float = 0.85, tilt_rad: float = 0.0, noise: bool = True,
               intrinsics: CameraIntrinsics | None = None) -> SyntheticScene:
    """Render a scene. ``objects``: a kind name, an ObjectSpec, or a sequence of them (centre/yaw args apply to a bare name)."""
    if isinstance(objects, str):
        objects = [ObjectSpec(objects, tuple(center_px), float(yaw_rad))]
    elif isinstance(objects, ObjectSpec):
        objects = [objects]
    objects = tuple(objects)
    intr = intrinsics or default_intrinsics()
    rng = np.random.default_rng(seed)
    H, W = intr.height, intr.width
    vv, uu = np.mgrid[0:H, 0:W].astype(np.float64)
    rx = (uu - intr.cx) / intr.fx
    ry = (vv - intr.cy) / intr.fy
    # table plane n.p + d = 0, n unit towards the camera (tilt about the camera x axis)
    n = np.array([0.0, math.sin(tilt_rad), -math.cos(tilt_rad)])
    d = table_depth_m * math.cos(tilt_rad)
    ndotr = n[0] * rx + n[1] * ry + n[2]
    z_table = -d / ndotr
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.cross(n, e1)
    if e2[1] < 0:
        e2 = -e2
    depth = z_table.copy()
    labels = np.zeros((H, W), np.int32)
    for i, ob in enumerate(objects, start=1):
        h = _HEIGHTS[ob.kind]
        u0, v0 = ob.center_px
        r0 = np.array([(u0 - intr.cx) / intr.fx, (v0 - intr.cy) / intr.fy, 1.0])
        o = r0 * (-d / (n @ r0))  # footprint centre on the table
        z_top = -(d - h) / ndotr
        px, py, pz = z_top * rx - o[0], z_top * ry - o[1], z_top - o[2]
        a = px * e1[0] + py * e1[1] + pz * e1[2]
        b = px * e2[0] + py * e2[1] + pz * e2[2]
        c, s = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
        inside = _inside(ob.kind, c * a + s * b, -s * a + c * b) & (z_top < depth)
        depth[inside] = z_top[inside]
        labels[inside] = i
    masks = tuple(labels == i for i in range(1, len(objects) + 1))
    union = labels > 0

    def rgb_of(lab):
        img = np.empty((H, W, 3), np.float32)
        tex = 8.0 * np.sin(uu / 23.0) * np.cos(vv / 31.0)
        img[:] = np.array([150.0, 122.0, 92.0], np.float32)
        img += tex[..., None].astype(np.float32)
        for i, ob in enumerate(objects, start=1):
            img[lab == i] = _COLOURS[ob.kind]
        if noise:
            img += rng.normal(0, 3.0, img.shape).astype(np.float32)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    def noisy(dep, lab):
        dep = dep.astype(np.float64).copy()
        if noise:
            sigma = 0.0012 + 0.0019 * (dep - 0.4) ** 2
            dep += rng.normal(0, 1, dep.shape) * sigma
            dep = np.round(dep * 1000.0) / 1000.0
            holes = rng.random((H // 4, W // 4)) < 0.003
            holes = np.repeat(np.repeat(holes, 4, axis=0), 4, axis=1)[:H, :W]
            dep[holes] = 0.0
            if lab.any():
                obj = lab > 0
                shadow = np.zeros_like(obj)
                shadow[:, 1:] = obj[:, :-1] & ~obj[:, 1:]  # right of each object edge
                shadow[:, 2:] |= shadow[:, 1:-1]
                dep[shadow & (rng.random(dep.shape) < 0.6)] = 0.0
        return dep.astype(np.float32)

    frame = RGBDFrame(rgb_of(labels), noisy(depth, labels))
    bg = RGBDFrame(rgb_of(np.zeros_like(labels)), noisy(z_table, np.zeros_like(labels)))
    return SyntheticScene(frame, bg, intr, objects, masks, (float(n[0]), float(n[1]), float(n[2]), float(d)), union)
