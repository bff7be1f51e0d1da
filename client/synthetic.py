"""Synthetic RGB-D table scenes with known geometry, in numpy only: the SDK's demo frame, the test and bench scenes.

Pinhole camera, optical frame x right, y down, z forward, z-depth in metres. Objects are prisms standing
on the table, seen by their top faces only (no side walls). Every scene comes with the empty table's frame
(drawn with its own noise), ground-truth masks and the SDK's ``Intrinsics``; depth noise is the one model
of :mod:`fuzzygrasp.client.noise`, seeded.

* ``synthetic_scene``: one box (0.12 x 0.04 x 0.05 m) on a table seen straight down, fx = 615 px scaled
  with the width (a RealSense D435 at 640x480), Gaussian depth noise of ``noise_m``;
* ``shapes_scene``: the planner's objects (``SHAPES``: bar, T, ring; or boxes) on a table 0.85 m away,
  optionally tilted, fx = fy = 570 px, ``SCENE_NOISE``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fuzzygrasp.client.noise import NO_NOISE, SCENE_NOISE, KinectNoise, apply_kinect_noise
from fuzzygrasp.client.schema import Intrinsics

__all__ = ["SHAPES", "ObjectSpec", "SyntheticScene", "default_intrinsics", "shapes_scene", "synthetic_scene"]

#: The planner's test objects: bar (one Gaussian fits, K = 1), a hammer-like T (K = 2), a roll of tape (K = 3).
SHAPES = ("bar", "T", "ring")
_HEIGHTS_M = {"bar": 0.025, "T": 0.03, "ring": 0.045}
_COLOURS = {"bar": (40, 70, 200), "T": (170, 40, 40), "ring": (230, 200, 40), "box": (200, 30, 35)}


@dataclass(frozen=True)
class ObjectSpec:
    """One object: ``kind`` in SHAPES or ``"box"`` with ``size_m`` (length, width, height); the pixel where its
    footprint centre is seen; yaw of its length in the image (rad, from +u towards +v)."""

    kind: str
    center_px: tuple[float, float] = (320.0, 240.0)
    yaw_rad: float = 0.0
    size_m: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.kind == "box":
            if self.size_m is None or len(self.size_m) != 3 or not all(s > 0 for s in self.size_m):
                raise ValueError(f"size_m: a box needs (length, width, height) > 0 in metres, got {self.size_m!r}")
        elif self.kind not in SHAPES:
            raise ValueError(f"kind: must be one of {SHAPES} or 'box', got {self.kind!r}")
        elif self.size_m is not None:
            raise ValueError(f"size_m: {self.kind!r} has a fixed size, got {self.size_m!r}")

    @property
    def height_m(self) -> float:
        if self.kind == "box":
            assert self.size_m is not None  # __post_init__: a box has its size
            return self.size_m[2]
        return _HEIGHTS_M[self.kind]


@dataclass(frozen=True, eq=False)
class SyntheticScene:
    """One frame, the empty table's frame, the ground truth and the intrinsics."""

    rgb: np.ndarray  # HxWx3 uint8
    depth_m: np.ndarray  # HxW float32, 0 = missing
    background_rgb: np.ndarray
    background_depth_m: np.ndarray
    intrinsics: Intrinsics
    objects: tuple[ObjectSpec, ...]
    object_masks: tuple[np.ndarray, ...]  # HxW bool: each object's visible top face
    mask: np.ndarray  # HxW bool: their union
    table_plane: tuple[float, float, float, float]  # (nx, ny, nz, d): n.p + d = 0, n unit towards the camera

    @property
    def name(self) -> str:
        return "+".join(o.kind for o in self.objects)


def default_intrinsics(width: int = 640, height: int = 480, f: float = 570.0) -> Intrinsics:
    """fx = fy = ``f``, principal point at the image centre (pixel centres at integers)."""
    return Intrinsics(f, f, (width - 1) / 2, (height - 1) / 2, width, height)


def synthetic_scene(
    width: int = 640,
    height: int = 480,
    *,
    fx: float | None = None,
    fy: float | None = None,
    table_depth_m: float = 0.70,
    box_size_m: tuple[float, float, float] = (0.12, 0.04, 0.05),
    box_center_m: tuple[float, float] = (0.0, 0.0),
    box_angle_rad: float = 0.35,
    noise_m: float = 0.0,
    seed: int = 0,
) -> SyntheticScene:
    """The box scene: ``box_center_m`` (x, y) in the optical frame, ``box_angle_rad`` from +x towards +y.

    Example::

        s = synthetic_scene()                         # 640x480, box in the middle
        s = synthetic_scene(64, 48, fx=200, fy=200)   # the small golden frame
    """
    if width < 8 or height < 8:
        raise ValueError(f"width/height must be >= 8, got {width}x{height}")
    if not noise_m >= 0:
        raise ValueError(f"noise_m: must be >= 0, got {noise_m}")
    fx = float(fx if fx is not None else 615.0 * width / 640.0)
    fy = float(fy if fy is not None else fx)
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    intr = Intrinsics(fx, fy, cx, cy, width, height)
    length, wid, box_h = box_size_m
    z_top = table_depth_m - box_h
    if z_top <= 0:
        raise ValueError("box_size_m height must be below the camera (table_depth_m - height > 0)")

    u = np.arange(width, dtype=np.float32)[None, :]
    v = np.arange(height, dtype=np.float32)[:, None]
    x = (u - cx) * (z_top / fx) - box_center_m[0]
    y = (v - cy) * (z_top / fy) - box_center_m[1]
    c, s = math.cos(box_angle_rad), math.sin(box_angle_rad)
    along = x * c + y * s
    across = -x * s + y * c
    mask = (np.abs(along) <= length / 2) & (np.abs(across) <= wid / 2)

    ui, vi = np.arange(width)[None, :], np.arange(height)[:, None]
    tex = (((ui * 7 + vi * 13) % 11) - 5).astype(np.float32)  # an integer pattern: bit-identical everywhere
    bg = np.empty((height, width, 3), np.uint8)
    bg[..., 0] = np.clip(190 + tex, 0, 255).astype(np.uint8)
    bg[..., 1] = np.clip(170 + tex, 0, 255).astype(np.uint8)
    bg[..., 2] = np.clip(140 + tex, 0, 255).astype(np.uint8)
    bg_depth = np.full((height, width), table_depth_m, np.float32)

    rgb = bg.copy()
    shade = np.clip(200 + 30 * (along / max(length, 1e-9)), 0, 255).astype(np.uint8)
    rgb[..., 0] = np.where(mask, shade, rgb[..., 0])
    rgb[..., 1] = np.where(mask, 30, rgb[..., 1])
    rgb[..., 2] = np.where(mask, 35, rgb[..., 2])
    depth = np.where(mask, np.float32(z_top), bg_depth).astype(np.float32)
    if noise_m > 0:
        rng = np.random.default_rng(seed)
        gaussian = KinectNoise(sigma_a_m=noise_m, sigma_b_per_m=0.0, disparity_step_px=0.0, missing=(), rgb_sigma=0.0)
        depth = apply_kinect_noise(depth, rng, gaussian)
        bg_depth = apply_kinect_noise(bg_depth, rng, gaussian)

    footprint_px = (cx + box_center_m[0] * fx / table_depth_m, cy + box_center_m[1] * fy / table_depth_m)
    box = ObjectSpec("box", footprint_px, float(box_angle_rad), (float(length), float(wid), float(box_h)))
    return SyntheticScene(rgb, depth, bg, bg_depth, intr, (box,), (mask,), mask, (0.0, 0.0, -1.0, float(table_depth_m)))


def _inside(ob: ObjectSpec, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Membership of the object's footprint, in its own frame (metres, x along its length)."""
    if ob.kind == "box":
        assert ob.size_m is not None  # __post_init__: a box has its size
        return (np.abs(x) <= ob.size_m[0] / 2) & (np.abs(y) <= ob.size_m[1] / 2)
    if ob.kind == "bar":
        return (np.abs(x) <= 0.08) & (np.abs(y) <= 0.015)
    if ob.kind == "T":
        handle = (np.abs(x) <= 0.10) & (np.abs(y) <= 0.0125)
        head = (x >= 0.07) & (x <= 0.10) & (np.abs(y) <= 0.06)
        return handle | head
    r2 = x * x + y * y
    return (r2 <= 0.05**2) & (r2 >= 0.032**2)


def shapes_scene(
    objects="bar",
    center_px=(320.0, 240.0),
    yaw_rad: float = 0.0,
    seed: int = 0,
    table_depth_m: float = 0.85,
    tilt_rad: float = 0.0,
    noise: bool | KinectNoise = True,
    intrinsics: Intrinsics | None = None,
) -> SyntheticScene:
    """``objects``: a kind, an ObjectSpec or a sequence of them (``center_px``/``yaw_rad`` apply to a bare kind);
    the table is tilted by ``tilt_rad`` about the camera's x axis; ``noise``: True = SCENE_NOISE, or a model."""
    if isinstance(objects, str):
        objects = [ObjectSpec(objects, tuple(center_px), float(yaw_rad))]
    elif isinstance(objects, ObjectSpec):
        objects = [objects]
    objects = tuple(objects)
    if not isinstance(noise, KinectNoise):
        noise = SCENE_NOISE if noise else NO_NOISE
    intr = intrinsics or default_intrinsics()
    rng = np.random.default_rng(seed)
    H, W = intr.height, intr.width
    vv, uu = np.mgrid[0:H, 0:W].astype(np.float64)
    rx = (uu - intr.cx) / intr.fx
    ry = (vv - intr.cy) / intr.fy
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
        u0, v0 = ob.center_px
        r0 = np.array([(u0 - intr.cx) / intr.fx, (v0 - intr.cy) / intr.fy, 1.0])
        o = r0 * (-d / (n @ r0))  # footprint centre on the table
        z_top = -(d - ob.height_m) / ndotr
        px, py, pz = z_top * rx - o[0], z_top * ry - o[1], z_top - o[2]
        a = px * e1[0] + py * e1[1] + pz * e1[2]
        b = px * e2[0] + py * e2[1] + pz * e2[2]
        c, s = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
        inside = _inside(ob, c * a + s * b, -s * a + c * b) & (z_top < depth)
        depth[inside] = z_top[inside]
        labels[inside] = i
    masks = tuple(labels == i for i in range(1, len(objects) + 1))

    def rgb_of(lab: np.ndarray) -> np.ndarray:
        img = np.empty((H, W, 3), np.float32)
        tex = 8.0 * np.sin(uu / 23.0) * np.cos(vv / 31.0)
        img[:] = np.array([150.0, 122.0, 92.0], np.float32)
        img += tex[..., None].astype(np.float32)
        for i, ob in enumerate(objects, start=1):
            img[lab == i] = _COLOURS[ob.kind]
        if noise.enabled and noise.rgb_sigma > 0:
            img += rng.normal(0, noise.rgb_sigma, img.shape).astype(np.float32)
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    rgb = rgb_of(labels)
    depth_m = apply_kinect_noise(depth, rng, noise)
    bg_rgb = rgb_of(np.zeros_like(labels))
    bg_depth_m = apply_kinect_noise(z_table, rng, noise)
    plane = (float(n[0]), float(n[1]), float(n[2]), float(d))
    return SyntheticScene(rgb, depth_m, bg_rgb, bg_depth_m, intr, objects, masks, labels > 0, plane)
