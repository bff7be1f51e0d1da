"""What the gripper can hit around one object: every surface, segmented or not, by its height.

Decision (beyond the paper, whose plates are checked against the object masks): the plates
come down until their tips are ``finger_depth_m`` below the object's top, so anything under a
plate's footprint that rises above that floor -- a neighbour, a part of the scene segmentation
missed or dropped, the robot in view -- is in the way, whatever the masks say; and anything
between the plates other than the object itself would be closed on too. A surface counts
when it stands above ``max(floor, OBSTACLE_MIN_M)`` (below that the support's own unevenness
and noise); the object's own mask grown by ``OWN_MARGIN_PX`` (its outline is uncertain by a
pixel or two, and mixed pixels lie there) is never an obstacle to itself. Looked at over the
object's box grown by the reach of an open gripper only. The palm (``GripperSpec.palm_*``)
stays ``palm_reach_m`` above the tips, which stop on the support at the lowest: every surface
other than the object that stands above that height under the palm's footprint, placed where
the grasp pose puts the palm, is hit as the gripper comes down (:func:`palm_overlap`). See
docs/decisions.md, "Rectangles and the geometric rules" and "Clutter: touching objects".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ._plane import up_and_offset
from ._quantile import percentiles
from .types import CameraIntrinsics, GripperSpec, RuleFailure

__all__ = [
    "OBSTACLE_MIN_M",
    "OWN_MARGIN_PX",
    "PALM_MARGIN_M",
    "PALM_TOLERANCE",
    "PalmObstacles",
    "heights_in_box",
    "palm_failures",
    "palm_obstacles",
    "palm_overlap",
    "surroundings",
]

#: A surface lower than this above the support is the support (its noise and unevenness): the
#: smallest piece ``segment.split`` calls an object (``MIN_PIECE_TOP_M``).
OBSTACLE_MIN_M = 0.01
#: The object's own mask grown by this many pixels is the object, not an obstacle.
OWN_MARGIN_PX = 2
#: A palm collides when more than this fraction of its footprint's area lies on something above it.
PALM_TOLERANCE = 0.02
#: The palm's footprint is grown by this much on every side: the hand-eye calibration's error.
PALM_MARGIN_M = 0.0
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


def _around(mask, heights, depth_m, box, intr: CameraIntrinsics, reach_m: float):
    """The object's box (y0, y1, x0, x1) grown by ``reach_m`` at its nearest depth, and the heights
    there: ``((ya, yb, xa, xb), heights)``; None without depth on the object or without heights."""
    y0, y1, x0, x1 = box
    z = depth_m[y0:y1, x0:x1][mask[y0:y1, x0:x1]]
    z = z[z > 0]
    if not z.size:
        return None
    r = int(math.ceil(reach_m * max(intr.fx, intr.fy) / float(z.min()))) + 2
    h, w = mask.shape
    grown = (max(y0 - r, 0), min(y1 + r, h), max(x0 - r, 0), min(x1 + r, w))
    hc = heights(grown)
    return None if hc is None else (grown, hc)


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
    reach_m = 0.5 * gripper.max_opening_m + gripper.plate_width_m + 0.5 * gripper.plate_length_m
    crop = _around(mask, heights, depth_m, box, intr, reach_m)
    if crop is None:
        return None
    (ya, yb, xa, xb), hc = crop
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


@dataclass(frozen=True, eq=False)
class PalmObstacles:
    """The surfaces around one object that a palm could come down on.

    ``points_m`` (N x 3, camera frame) and ``heights_m`` (N) of the pixels other than the object
    that stand above ``gripper.palm_reach_m`` over the support; ``area_m2`` (N) the area each pixel
    covers seen along the support's normal; ``up`` the support's unit normal toward the camera and
    ``d_sup`` its offset (a point's height is ``up . X + d_sup``).
    """

    points_m: np.ndarray
    heights_m: np.ndarray
    area_m2: np.ndarray
    up: np.ndarray
    d_sup: float


def palm_obstacles(
    mask: np.ndarray,
    heights,
    depth_m: np.ndarray,
    box: tuple[int, int, int, int],
    intr: CameraIntrinsics,
    gripper: GripperSpec,
    support_plane,
) -> PalmObstacles | None:
    """What of the object's surroundings stands high enough to meet the palm (module doc); None without
    a palm, a support plane or heights, or when nothing does. Arguments as :func:`surroundings`."""
    if not gripper.has_palm or support_plane is None:
        return None
    up, d_sup = up_and_offset(support_plane)
    # the tips end on the object's top, the palm about them: its footprint's half diagonal, plus the
    # opening's half (the pose re-centres the tips within the span the plates close over)
    reach_m = (
        0.5 * math.hypot(gripper.palm_width_m, gripper.palm_length_m) + PALM_MARGIN_M + 0.5 * gripper.max_opening_m
    )
    crop = _around(mask, heights, depth_m, box, intr, reach_m)
    if crop is None:
        return None
    (ya, yb, xa, xb), hc = crop
    own = cv2.dilate(np.ascontiguousarray(mask[ya:yb, xa:xb], np.uint8), _CROSS, iterations=OWN_MARGIN_PX).view(bool)
    iv, iu = np.nonzero((hc > np.float32(gripper.palm_reach_m)) & ~own)  # NaN compares False
    if not iv.size:
        return None
    iv, iu = iv + ya, iu + xa
    d = depth_m[iv, iu].astype(float)
    rx, ry = (iu - intr.cx) / intr.fx, (iv - intr.cy) / intr.fy
    pts = np.stack([rx * d, ry * d, d], axis=1)
    # a pixel's footprint on a surface parallel to the support: z^2 / (fx fy) / |ray . up|
    cos = np.abs(rx * up[0] + ry * up[1] + up[2])
    area = d * d / (intr.fx * intr.fy) / np.maximum(cos, 1e-3)
    return PalmObstacles(pts, pts @ up + d_sup, area, up, d_sup)


def palm_overlap(
    positions_m: np.ndarray, rotations: np.ndarray, obstacles: PalmObstacles, gripper: GripperSpec
) -> tuple[np.ndarray, np.ndarray]:
    """For n grasp poses (tips' midpoint ``positions_m`` n x 3, ``rotations`` n x 3 x 3 with columns
    opening, along the plates, approach): the fraction of the palm's footprint area on a surface above
    the palm, and the palm's height above the support (the tips' height, at least 0, plus
    ``gripper.palm_reach_m``)."""
    pos = np.asarray(positions_m, float).reshape(-1, 3)
    rot = np.asarray(rotations, float).reshape(-1, 3, 3)
    floor = np.maximum(pos @ obstacles.up + obstacles.d_sup, 0.0) + gripper.palm_reach_m
    half_w, half_l = 0.5 * gripper.palm_width_m + PALM_MARGIN_M, 0.5 * gripper.palm_length_m + PALM_MARGIN_M
    frac = np.zeros(len(pos))
    for i in range(len(pos)):
        above = obstacles.heights_m > floor[i]
        if not above.any():
            continue
        st = (obstacles.points_m[above] - pos[i]) @ rot[i, :, :2]  # along the opening, along the plates
        under = (np.abs(st[:, 0]) <= half_w) & (np.abs(st[:, 1]) <= half_l)
        frac[i] = float(obstacles.area_m2[above][under].sum()) / (gripper.palm_width_m * gripper.palm_length_m)
    return frac, floor


def palm_failures(
    positions_m: np.ndarray, rotations: np.ndarray, obstacles: PalmObstacles, gripper: GripperSpec
) -> list[RuleFailure | None]:
    """A ``collision`` failure for each pose whose palm would come down on something (more than
    :data:`PALM_TOLERANCE` of its footprint), else None."""
    frac, floor = palm_overlap(positions_m, rotations, obstacles, gripper)
    out: list[RuleFailure | None] = []
    for f, hb in zip(frac.tolist(), floor.tolist()):
        if f > PALM_TOLERANCE:
            out.append(
                RuleFailure(
                    "collision",
                    f,
                    PALM_TOLERANCE,
                    f"the palm comes down to {hb * 1000:.0f} mm above the support and {f * 100:.0f}% of its"
                    " footprint lies on something higher",
                )
            )
        else:
            out.append(None)
    return out
