"""Synthetic RGB-D frames in pure numpy: a table seen from above with one box on it.

Used by the load tool (``--frames synthetic``), the golden files and tests;
no OpenCV. The scene is exact, so the planner should find a grasp across the
box's short side:

* camera optical frame (x right, y down, z forward) looking straight down;
  the table is the plane ``z = table_depth_m``;
* a box (a bar by default, 0.04 m x 0.12 m, 0.05 m tall) whose top face is at
  ``z = table_depth_m - box_height_m``, centred at ``box_center_m`` (x, y) and
  rotated by ``box_angle_rad`` about the optical axis (from +x towards +y, the
  image's +u towards +v); only the top face is visible (no side walls: the
  camera is assumed far above compared with the box height);
* the table has a faint deterministic texture; the box is a saturated red with
  a slight shading; depth noise is Gaussian with ``noise_m`` sigma (seeded).

Also returns the matching background frame (table only) and object mask.
Default intrinsics scale a 615 px focal length (a RealSense D435 at 640x480)
with the image width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fuzzygrasp.client.schema import Intrinsics

__all__ = ["SyntheticScene", "synthetic_scene"]


@dataclass(frozen=True, eq=False)
class SyntheticScene:
    """One synthetic frame, its background, the object mask and the ground truth."""

    rgb: np.ndarray  # HxWx3 uint8
    depth_m: np.ndarray  # HxW float32 metres
    background_rgb: np.ndarray
    background_depth_m: np.ndarray
    mask: np.ndarray  # HxW bool, True on the box top face
    intrinsics: Intrinsics
    box_center_px: tuple[float, float]  # (u, v) of the top-face centre
    box_angle_rad: float  # long axis, from +u towards +v
    box_size_m: tuple[float, float, float]  # (length, width, height)
    box_top_depth_m: float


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
    """Render the scene (a few ms at 640x480).

    Example::

        s = synthetic_scene()                     # 640x480, box in the middle
        s = synthetic_scene(64, 48, fx=200, fy=200)   # the small golden frame
    """
    if width < 8 or height < 8:
        raise ValueError(f"width/height must be >= 8, got {width}x{height}")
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

    # table: beige with a faint deterministic texture (so colour is not constant)
    ui, vi = np.arange(width)[None, :], np.arange(height)[:, None]
    tex = (((ui * 7 + vi * 13) % 11) - 5).astype(np.float32)  # integer pattern: bit-identical everywhere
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
        depth = (depth + rng.normal(0.0, noise_m, depth.shape)).astype(np.float32)
        bg_depth = (bg_depth + rng.normal(0.0, noise_m, depth.shape)).astype(np.float32)

    cu = cx + box_center_m[0] * fx / z_top
    cv = cy + box_center_m[1] * fy / z_top
    return SyntheticScene(
        rgb=rgb,
        depth_m=depth,
        background_rgb=bg,
        background_depth_m=bg_depth,
        mask=mask,
        intrinsics=intr,
        box_center_px=(float(cu), float(cv)),
        box_angle_rad=float(box_angle_rad),
        box_size_m=(float(length), float(wid), float(box_h)),
        box_top_depth_m=float(z_top),
    )
