"""What the gripper can hit around one object: every surface, segmented or not, by its height.

Decision (beyond the paper, whose plates are checked against the object masks): the plates
come down until their tips are ``finger_depth_m`` below the object's top, so anything under a
plate's footprint that rises above that floor -- a neighbour, a part of the scene segmentation
missed or dropped, the robot in view -- is in the way, whatever the masks say; and anything
between the plates other than the object itself would be closed on too. A surface counts
when it stands above ``max(floor, OBSTACLE_MIN_M)`` (below that the support's own unevenness
and noise); the object's own mask grown by ``OWN_MARGIN_PX`` (its outline is uncertain by a
pixel or two, and mixed pixels lie there) is never an obstacle to itself. Looked at over the
object's box grown by the reach of an open gripper only. See docs/decisions.md, "Rectangles
and the geometric rules".
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ._quantile import percentiles
from .types import CameraIntrinsics, GripperSpec

__all__ = ["OBSTACLE_MIN_M", "OWN_MARGIN_PX", "heights_in_box", "surroundings"]

#: A surface lower than this above the support is the support (its noise and unevenness): the
#: smallest piece ``segment.split`` calls an object (``MIN_PIECE_TOP_M``).
OBSTACLE_MIN_M = 0.01
#: The object's own mask grown by this many pixels is the object, not an obstacle.
OWN_MARGIN_PX = 2
_CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


def heights_in_box(height_m, support, depth_m: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray | None:
    """Heights above the support (m, NaN invalid) over ``box`` (y0, y1, x0, x1): a slice of the
    single-frame path's ``height_m``, else from a background's ``support`` model; None without either."""
    y0, y1, x0, x1 = box
    if height_m is not None:
        return height_m[y0:y1, x0:x1]
    if support is None:
        return None
    return support.heights_box(depth_m, box)


def surroundings(
    mask: np.ndarray,
    collide: np.ndarray,
    heights,
    depth_m: np.ndarray,
    box: tuple[int, int, int, int],
    intr: CameraIntrinsics,
    gripper: GripperSpec,
) -> tuple[np.ndarray, np.ndarray] | None:
    """The plates' obstacles and the other things between them, for one object (module doc).

    ``mask``: the object (H x W bool); ``collide``: what the plates must avoid by the masks
    (the object's reachable band and the neighbours above its floor); ``heights(box)`` the
    heights above the support over ``box`` (y0, y1, x0, x1), or None; ``box``: the object's
    bounding box. Returns ``(collide, others)`` (H x W bool): ``collide`` plus every raised
    surface, and what of that is not the object; None without heights or depth, or when the
    object is alone (``collide is mask``) and nothing around it is raised.
    """
    y0, y1, x0, x1 = box
    z = depth_m[y0:y1, x0:x1][mask[y0:y1, x0:x1]]
    z = z[z > 0]
    if not z.size:
        return None
    reach_m = 0.5 * gripper.max_opening_m + gripper.plate_width_m + 0.5 * gripper.plate_length_m
    r = int(math.ceil(reach_m * max(intr.fx, intr.fy) / float(z.min()))) + 2
    h, w = mask.shape
    ya, yb, xa, xb = max(y0 - r, 0), min(y1 + r, h), max(x0 - r, 0), min(x1 + r, w)
    hc = heights((ya, yb, xa, xb))
    if hc is None:
        return None
    mc = mask[ya:yb, xa:xb]
    own_h = hc[mc]
    own_h = own_h[own_h == own_h]
    if not own_h.size:
        return None
    floor = float(percentiles(own_h, (95,))[0]) - gripper.finger_depth_m
    own = cv2.dilate(np.ascontiguousarray(mc, np.uint8), _CROSS, iterations=OWN_MARGIN_PX).view(bool)
    raised = (hc > np.float32(max(floor, OBSTACLE_MIN_M))) & ~own  # NaN compares False
    if collide is mask and not raised.any():
        return None  # alone, nothing raised around it: the masks' rule is the whole rule
    coll = collide.copy()
    coll[ya:yb, xa:xb] |= raised
    others = coll & ~mask
    return coll, others
