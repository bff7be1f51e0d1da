"""What RViz shows of ``/grasps/markers``, drawn without ROS: the gripper wireframes projected onto the colour image.

:func:`draw_markers` projects each ``LINE_LIST`` marker of a ``MarkerArray`` (points in the marker's
pose, the pose in the camera's optical frame) through the pinhole intrinsics and draws its segments
in the marker's colour, alpha-blended, onto an RGB image; a ``DELETEALL`` clears nothing here (the
image is the background). It needs numpy only, so a robot without RViz (or a README) can see what
the node publishes. Points behind the camera are not drawn.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzygrasp.client.schema import Intrinsics

__all__ = ["draw_markers", "marker_segments_px", "rotation_of"]

_LINE_LIST, _ADD = 5, 0


def rotation_of(q: Any) -> np.ndarray:
    """The 3x3 rotation of a ``geometry_msgs/Quaternion`` (x, y, z, w; normalised here)."""
    x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0:
        return np.eye(3)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def marker_segments_px(marker: Any, intr: Intrinsics) -> np.ndarray:
    """A LINE_LIST marker's segments in image pixels, shape (n, 2, 2) as (u, v); segments behind the camera dropped."""
    pts = np.array([[p.x, p.y, p.z] for p in marker.points], float).reshape(-1, 3)
    if len(pts) < 2:
        return np.zeros((0, 2, 2))
    pos = marker.pose.position
    p_cam = pts[: len(pts) // 2 * 2] @ rotation_of(marker.pose.orientation).T + np.array([pos.x, pos.y, pos.z])
    seg = p_cam.reshape(-1, 2, 3)
    seg = seg[np.all(seg[:, :, 2] > 1e-6, axis=1)]
    u = intr.fx * seg[:, :, 0] / seg[:, :, 2] + intr.cx
    v = intr.fy * seg[:, :, 1] / seg[:, :, 2] + intr.cy
    return np.stack([u, v], axis=-1)


def draw_markers(rgb: np.ndarray, markers: Any, intr: Intrinsics, thickness_px: int = 2) -> np.ndarray:
    """A copy of the (H, W, 3) uint8 ``rgb`` with every ADD LINE_LIST marker of ``markers`` drawn on it."""
    img = np.array(rgb, dtype=np.uint8, copy=True)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"rgb must be an (H, W, 3) array, got shape {img.shape}")
    h, w = img.shape[:2]
    half = max(int(thickness_px), 1) // 2
    for m in markers.markers:
        if int(m.type) != _LINE_LIST or int(m.action) != _ADD:
            continue
        colour = np.array([m.color.r, m.color.g, m.color.b], float) * 255.0
        alpha = float(np.clip(m.color.a, 0.0, 1.0))
        mask = np.zeros((h, w), bool)
        for (u0, v0), (u1, v1) in marker_segments_px(m, intr):
            n = int(np.ceil(max(abs(u1 - u0), abs(v1 - v0)))) + 1
            if n > 4 * (w + h):  # a segment far outside the image: not worth drawing
                continue
            t = np.linspace(0.0, 1.0, n)
            us, vs = np.rint(u0 + t * (u1 - u0)).astype(int), np.rint(v0 + t * (v1 - v0)).astype(int)
            for du in range(-half, half + 1):
                for dv in range(-half, half + 1):
                    uu, vv = us + du, vs + dv
                    ok = (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h)
                    mask[vv[ok], uu[ok]] = True
        img[mask] = np.rint((1 - alpha) * img[mask] + alpha * colour).astype(np.uint8)
    return img
