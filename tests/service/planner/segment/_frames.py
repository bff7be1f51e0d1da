"""Synthetic RGB-D frames made here with numpy for the segmentation tests: a table plane with objects on it."""

from __future__ import annotations

import math

import cv2
import numpy as np

from fuzzygrasp.service.planner.segment import Segmentation
from fuzzygrasp.service.planner.types import CameraIntrinsics, RGBDFrame

H, W = 480, 640
INTR = CameraIntrinsics(fx=580.0, fy=580.0, cx=319.5, cy=239.5, width=W, height=H)
TABLE_RGB = (200, 196, 190)


def table_plane(tilt_deg: float = 8.0, dist: float = 0.9):
    t = math.radians(tilt_deg)
    n = np.array([0.0, -math.sin(t), -math.cos(t)])  # toward the camera
    return n, dist


def render(objects=(), tilt_deg=8.0, dist=0.9, noise_m=0.0, seed=0, holes=0.0, rgb_noise=0):
    """A table plane (normal toward the camera, at ``dist`` m) with objects standing on it.

    ``objects``: dicts with ``kind`` ('box' | 'disc'), pixel ``center`` (u, v), ``size`` (w, h) or
    ``radius`` px, ``angle`` deg, ``height_m``, ``rgb``. Each object's top face is at height_m
    above the plane (no side walls; enough for segmentation).
    """
    rng = np.random.default_rng(seed)
    n, d = table_plane(tilt_deg, dist)
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    ray_dot = n[0] * (u - INTR.cx) / INTR.fx + n[1] * (v - INTR.cy) / INTR.fy + n[2]
    height = np.zeros((H, W))
    rgb = np.empty((H, W, 3), np.uint8)
    rgb[:] = TABLE_RGB
    truth = []
    for ob in objects:
        m = np.zeros((H, W), np.uint8)
        if ob["kind"] == "box":
            box = cv2.boxPoints((ob["center"], ob["size"], ob.get("angle", 0.0)))
            cv2.fillConvexPoly(m, np.round(box).astype(np.int32), 1)
        else:
            cv2.circle(m, tuple(int(c) for c in ob["center"]), int(ob["radius"]), 1, -1)
        mb = m.astype(bool)
        height[mb] = ob["height_m"]
        rgb[mb] = ob["rgb"]
        truth.append(mb)
    z = (height - d) / ray_dot
    if noise_m:
        z = z + rng.normal(0, noise_m, z.shape)
    if rgb_noise:
        rgb = np.clip(rgb.astype(int) + rng.integers(-rgb_noise, rgb_noise + 1, rgb.shape), 0, 255).astype(np.uint8)
    z = z.astype(np.float32)
    if holes:
        hm = rng.random((H, W)) < holes
        z[hm] = 0.0
    return RGBDFrame(rgb=rgb, depth_m=z), truth


def iou(a, b):
    return np.count_nonzero(a & b) / max(np.count_nonzero(a | b), 1)


BOX = dict(kind="box", center=(300, 250), size=(90, 50), angle=20, height_m=0.05, rgb=(40, 60, 160))
DISC = dict(kind="disc", center=(470, 170), radius=28, height_m=0.08, rgb=(180, 40, 40))


def check_invariants(seg: Segmentation):
    assert seg.labels.shape == (H, W) and seg.labels.dtype == np.int32
    assert len(seg.object_masks) == int(seg.labels.max())
    areas = [int(m.sum()) for m in seg.object_masks]
    assert areas == sorted(areas, reverse=True)
    for k, m in enumerate(seg.object_masks, 1):
        assert m.dtype == bool and m.shape == (H, W)
        assert np.array_equal(m, seg.labels == k)
