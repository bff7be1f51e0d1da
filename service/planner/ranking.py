"""The order of the grasps across all objects: what a robot clearing a table tries first.

Decision (beyond the paper, which ranks one object's rectangles by S(R)): viable grasps
first; then grasps on objects whose top stands at least ``LOW_TOP_M`` above the support
before lower ones (the pads hold a thin, flat object by a strip: it is the likeliest miss,
and two misses in a row end a clearing round); then grasps on an *exposed* object -- one no
touching neighbour stands above (its top within ``TOP_TOLERANCE_M`` of theirs, or nothing
touches it) -- before the others: the top of a pile or a row comes out first, its plates go
down past lower neighbours, and taking it does not drag what lies on or against it; then by
S(R), the surest first. Objects touch when their masks come within one plate's thickness
(the plates must fit between them). Without heights, or with one object, the order is the
paper's. See docs/decisions.md, "Ranking".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ._quantile import percentiles
from .types import CameraIntrinsics, Grasp, GripperSpec

__all__ = ["LOW_TOP_M", "TOP_TOLERANCE_M", "ObjectOrder", "exposed_objects", "object_order", "object_tops_m", "rank"]

#: Two tops closer than this are level: the single-frame segmentation's height bar.
TOP_TOLERANCE_M = 0.006
#: An object lower than this is thin and flat for the pads (the library's plates, spanners, spoons):
#: the height below which ``segment.split`` gives a piece no side to hold (``MIN_PIECE_TOP_M``).
LOW_TOP_M = 0.01


@dataclass(frozen=True)
class ObjectOrder:
    """Per object id (1-based): whether it is exposed, and whether it is low (module doc)."""

    exposed: frozenset[int]
    low: frozenset[int]


def object_tops_m(masks, heights) -> list[float]:
    """Each object's top above the support (95th percentile of its heights, m; NaN when unknown).

    ``heights(i, mask)`` returns the heights of object ``i``'s pixels (NaN invalid), or None.
    """
    tops = []
    for i, m in enumerate(masks):
        hv = heights(i, m)
        hv = None if hv is None else hv[hv == hv]
        tops.append(float(percentiles(hv, (95,))[0]) if hv is not None and hv.size else math.nan)
    return tops


def exposed_objects(
    masks, tops_m: list[float], depth_m: np.ndarray, intr: CameraIntrinsics, gripper: GripperSpec
) -> set[int]:
    """The object ids (1-based) that no touching neighbour stands above (module doc)."""
    ids = set(range(1, len(masks) + 1))
    if len(masks) < 2 or all(t != t for t in tops_m):
        return ids
    out = set()
    for i, m in enumerate(masks, start=1):
        ti = tops_m[i - 1]
        if ti != ti:
            out.add(i)
            continue
        z = depth_m[m]
        z = z[z > 0]
        r = 1 if not z.size else max(1, int(math.ceil(gripper.plate_width_m * intr.fx / float(np.median(z)))))
        ys, xs = np.nonzero(m)
        y0, y1 = max(int(ys.min()) - r, 0), min(int(ys.max()) + r + 1, m.shape[0])
        x0, x1 = max(int(xs.min()) - r, 0), min(int(xs.max()) + r + 1, m.shape[1])
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        ring = cv2.dilate(m[y0:y1, x0:x1].view(np.uint8), k).astype(bool)
        above = False
        for j, n in enumerate(masks, start=1):
            tj = tops_m[j - 1]
            if j == i or tj != tj or not tj > ti + TOP_TOLERANCE_M:
                continue
            if np.any(ring & n[y0:y1, x0:x1]):
                above = True
                break
        if not above:
            out.add(i)
    return out


def object_order(masks, heights, depth_m: np.ndarray, intr: CameraIntrinsics, gripper: GripperSpec) -> ObjectOrder:
    """:class:`ObjectOrder` of the objects: their tops (:func:`object_tops_m`), exposed and low ones."""
    tops = object_tops_m(masks, heights)
    low = frozenset(i for i, t in enumerate(tops, start=1) if t == t and t < LOW_TOP_M)
    return ObjectOrder(frozenset(exposed_objects(masks, tops, depth_m, intr, gripper)), low)


def rank(grasps: list[Grasp], order: ObjectOrder | None = None) -> None:
    """Sort ``grasps`` in place: viable, not low, exposed, higher S(R) first (module doc); NaN S(R) last."""
    low, exposed = (order.low, order.exposed) if order is not None else (frozenset(), None)
    grasps.sort(
        key=lambda g: (
            not g.viable,
            g.object_id in low,
            exposed is not None and g.object_id not in exposed,
            -g.quality if g.quality == g.quality else math.inf,
        )
    )
