"""Which object a clutter step's grasp was on: ground truth for the record, never for the robot.

The simulator knows what each pixel of its camera shows; a segmentation render of the true
scene, taken with the step's frame, labels every pixel with the object (slot) it shows. A
grasp's rectangle is then attributed to the objects whose pixels it covers (their share of the
rectangle's object pixels) and to the object under its centre. This only annotates the step's
JSON (``target``, ``rect_objects``) so that failures can be counted per object and grasps
across two objects found; nothing here reaches the planner or the controller.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import cv2
import mujoco
import numpy as np

from fuzzygrasp.simulator.world import CAMERA_NAME, World

#: Objects covering less than this share of a rectangle's object pixels are not listed.
MIN_SHARE = 0.02


class ObjectLabels:
    """Segmentation renders of a world's camera mapped to object names (``labels``: -1 = no object)."""

    def __init__(self, world: World, bodies: Mapping[str, str], width: int, height: int) -> None:
        m = world.model
        self.world = world
        self.names: tuple[str, ...] = tuple(bodies.values())
        index = {m.body(b).id: i for i, b in enumerate(bodies)}
        self._geom_label = np.array([index.get(int(m.geom_bodyid[g]), -1) for g in range(m.ngeom)] + [-1])
        self._renderer = mujoco.Renderer(m, height=height, width=width)
        self._renderer.enable_segmentation_rendering()

    def labels(self) -> np.ndarray:
        """H x W int: the index into ``names`` of the object each pixel shows, -1 where none."""
        r = self._renderer
        r.update_scene(self.world.data, camera=CAMERA_NAME)
        seg = r.render()
        ids, types = seg[..., 0], seg[..., 1]
        geom = np.where((types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0), ids, -1)
        return self._geom_label[geom]

    def close(self) -> None:
        self._renderer.close()


def rectangle_mask(
    shape: tuple[int, int], center_px: tuple[float, float], angle_rad: float, width_px: float, height_px: float
) -> np.ndarray:
    """The pixels inside a grasp rectangle (width along ``angle_rad``, height along the plates)."""
    (u, v), c, s = center_px, math.cos(angle_rad), math.sin(angle_rad)
    a = np.array([c, s]) * (width_px / 2)
    b = np.array([-s, c]) * (height_px / 2)
    corners = np.array([u, v]) + np.array([-a - b, a - b, a + b, b - a])
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round(corners).astype(np.int32)], 1)
    return mask.astype(bool)


def rectangle_objects(
    labels: np.ndarray,
    names: tuple[str, ...],
    center_px: tuple[float, float],
    angle_rad: float,
    width_px: float,
    height_px: float,
) -> tuple[str | None, dict[str, float]]:
    """(the object under the rectangle's centre or, off any object, the one covering most of it;
    each object's share of the rectangle's object pixels, >= MIN_SHARE, largest first)."""
    inside = labels[rectangle_mask(labels.shape, center_px, angle_rad, width_px, height_px)]
    inside = inside[inside >= 0]
    shares: dict[str, float] = {}
    if inside.size:
        idx, n = np.unique(inside, return_counts=True)
        order = np.argsort(-n, kind="stable")
        shares = {
            names[int(idx[i])]: round(float(n[i]) / inside.size, 3) for i in order if n[i] / inside.size >= MIN_SHARE
        }
    H, W = labels.shape
    u, v = int(round(center_px[0])), int(round(center_px[1]))
    at_centre = int(labels[v, u]) if 0 <= u < W and 0 <= v < H else -1
    target = names[at_centre] if at_centre >= 0 else next(iter(shares), None)
    return target, shares


__all__ = ["MIN_SHARE", "ObjectLabels", "rectangle_mask", "rectangle_objects"]
