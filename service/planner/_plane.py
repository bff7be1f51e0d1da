"""The support plane as the pose and obstacle rules use it: a unit normal and an offset."""

from __future__ import annotations

import numpy as np

__all__ = ["up_and_offset"]


def up_and_offset(support_plane) -> tuple[np.ndarray, float]:
    """``(up, d_sup)`` of a plane ``(a, b, c, d)`` in the camera frame: ``up`` its unit normal toward
    the camera (``up[2] <= 0``, out of the support), so a point's height above it is ``up . X + d_sup``."""
    up = np.asarray(support_plane[:3], float)
    nrm = float(np.linalg.norm(up))
    up, d_sup = up / nrm, float(support_plane[3]) / nrm
    if up[2] > 0:
        up, d_sup = -up, -d_sup
    return up, d_sup
