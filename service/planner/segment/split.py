"""Separating touching objects inside one connected component.

Decision (beyond the paper, whose objects lay apart): an object of the background or the
single-frame path is cut where the height above the support jumps between neighbouring
pixels by more than one continuous surface can give -- the sensor's noise and the steepest
surface it measures (:func:`jump_threshold_m`) -- and along its pixels of unknown depth (a
depth sensor drops the pixels at a jump). Heights, not depths: where one object's nearer
part occludes a farther part at the same height (a towel rail's two bars), depth jumps and
height does not. A 4-connected piece becomes an object when a gripper could hold it on its
own: at least ``params.min_object_px`` pixels, a disc ``MIN_PIECE_RADIUS_M`` across fits in
it, and its top stands ``MIN_PIECE_TOP_M`` above the support (a strip of table or shadow
taken along an outline, or a part too low for the pads, does not), and it lies within
``MAX_OBJECT_M`` in depth of the largest piece (else it is the scene behind, seen past an edge). The cut pixels and smaller pieces go to the nearest such
piece, so no pixel is lost; an object with fewer than two stays as it was. Without a
support (no plane found) depth jumps stand in for height jumps. Colour edges are not a cut
(real textures are full of them). A given mask is the caller's decision and is never split.
An object is first screened on a 2x2 grid with looser limits and cut at full size only when
the grid shows two parts (the cut itself is the full-size one; a lone object costs a quarter
of the pixels).
See docs/decisions.md, "Segmentation".
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .._quantile import percentiles
from ..obstacles import heights_in_box
from ..types import CameraIntrinsics, PlannerParams, RGBDFrame
from .components import Segmentation

__all__ = [
    "MAX_OBJECT_M",
    "MAX_SLOPE_RAD",
    "MIN_PIECE_RADIUS_M",
    "MIN_PIECE_TOP_M",
    "NOISE_SIGMAS",
    "SCREEN_STEP",
    "axial_sigma_m",
    "edge_map",
    "jump_threshold_m",
    "split_touching",
]

#: The steepest surface (angle between its normal and the viewing ray) a depth camera measures:
#: beyond it structured light and time of flight return no depth; so neighbours on one surface
#: lie at most (z / f) / cos(MAX_SLOPE_RAD) apart, in depth or in height.
MAX_SLOPE_RAD = math.radians(75.0)
#: A jump must exceed this many sigmas of the difference of two pixels' axial noise.
NOISE_SIGMAS = 4.0
#: A piece is an object only if a disc of this radius fits in it: the half-width of the thinnest
#: thing the gripper's pads hold (a pencil is 7.5 mm across).
MIN_PIECE_RADIUS_M = 0.003
#: Touching pieces lie within this of the largest one in (median) depth: the largest object a
#: parallel gripper takes (Jacquard's 27 cm opening); a piece farther off is the scene behind an edge.
MAX_OBJECT_M = 0.3
#: ... and its top (95th percentile of its heights) stands this high above the support: less
#: gives the pads no side to hold apart from a neighbour (the library's 4-5 mm plates slip).
MIN_PIECE_TOP_M = 0.01
#: Objects are screened on a grid of one pixel per SCREEN_STEP x SCREEN_STEP block (frames over 320x240).
SCREEN_STEP = 2
_SCREEN_MEDIAN_PX = 1  # none on the grid: there a 3x3 median erases 2-px features the full size's 5x5 keeps
_PAD = 2


def axial_sigma_m(z_m: np.ndarray) -> np.ndarray:
    """Axial depth noise of a Kinect-class sensor, metres: 1.2 mm + 1.9 mm/m^2 (z - 0.4 m)^2 (Nguyen et al. 2012)."""
    return 0.0012 + 0.0019 * np.square(np.maximum(z_m - 0.4, 0.0))


def jump_threshold_m(z_m: np.ndarray, f_px: float) -> np.ndarray:
    """The largest step (depth or height) between two neighbouring pixels of one surface at depth ``z_m``.

    The larger of the slope term ``(z / f) / cos(MAX_SLOPE_RAD)`` and ``NOISE_SIGMAS`` times
    the noise of a difference (``sqrt(2)`` sigma).
    """
    slope = z_m * (1.0 / (math.cos(MAX_SLOPE_RAD) * f_px))
    noise = (NOISE_SIGMAS * math.sqrt(2.0)) * axial_sigma_m(z_m)
    return np.maximum(slope, noise)


def edge_map(depth_m: np.ndarray, f_px: float, height_m: np.ndarray | None = None, median_px: int = 5) -> np.ndarray:
    """Bool image: the pixels on a jump no single surface gives (module doc), or of unknown depth.

    ``depth_m``: H x W z-depth of one crop (0 / NaN invalid); ``height_m``: the crop's heights
    above the support (NaN invalid), whose jumps are the cut; None: depth's are. The values are
    ``median_px`` x ``median_px`` median-filtered first (a median keeps a step and removes a
    flying pixel; 1: not filtered). Both pixels of a jumping pair are marked, so a cut is closed
    under 4-connectivity.
    """
    d0 = np.where(depth_m > 0, depth_m, 0.0).astype(np.float32)  # NaN compares False
    valid = d0 > 0
    if height_m is not None:
        valid &= height_m == height_m
        v0 = np.where(valid, height_m, 0.0).astype(np.float32)
    else:
        v0 = d0
    big = median_px > 1 and min(d0.shape) >= median_px
    v: np.ndarray = cv2.medianBlur(v0, median_px) if big else v0
    d: np.ndarray = cv2.medianBlur(d0, median_px) if big else d0
    edge = ~valid
    bar = jump_threshold_m(d, f_px).astype(np.float32)  # of the nearer pixel of a pair: the smaller bar
    for axis in (0, 1):
        a = v[:-1] if axis == 0 else v[:, :-1]
        b = v[1:] if axis == 0 else v[:, 1:]
        lim = np.minimum(bar[:-1], bar[1:]) if axis == 0 else np.minimum(bar[:, :-1], bar[:, 1:])
        ok = (valid[:-1] & valid[1:]) if axis == 0 else (valid[:, :-1] & valid[:, 1:])
        jump = (np.abs(a - b) > lim) & ok
        if axis == 0:
            edge[:-1] |= jump
            edge[1:] |= jump
        else:
            edge[:, :-1] |= jump
            edge[:, 1:] |= jump
    return edge


def _pieces(
    mask: np.ndarray, edge: np.ndarray, depth_m: np.ndarray, height_m: np.ndarray | None, f_px: float, min_px: int
) -> list[np.ndarray]:
    """The objects of ``mask`` (a crop) cut by ``edge`` (module doc), each as a crop mask; [] when fewer than two."""
    inner = (mask & ~edge).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(inner, connectivity=4, ltype=cv2.CV_32S)
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= min_px]
    if len(big) < 2:
        return []
    inscribed = cv2.distanceTransform(inner, cv2.DIST_L2, 3)
    keep: list[int] = []
    zmed: list[float] = []
    for i in big:
        x, y, w, h = (int(v) for v in stats[i, :4])
        sel = lab[y : y + h, x : x + w] == i
        z = depth_m[y : y + h, x : x + w][sel]
        z = z[z > 0]
        if not z.size or float(inscribed[y : y + h, x : x + w][sel].max()) < MIN_PIECE_RADIUS_M * f_px / float(
            np.median(z)
        ):
            continue
        if height_m is not None:
            hv = height_m[y : y + h, x : x + w][sel]
            hv = hv[hv == hv]
            if hv.size and float(percentiles(hv, (95,))[0]) < MIN_PIECE_TOP_M:
                continue
        keep.append(i)
        zmed.append(float(np.median(z)))
    if keep:  # farther in depth from the largest piece than an object's size: the scene behind an edge
        z0 = zmed[int(np.argmax([stats[i, cv2.CC_STAT_AREA] for i in keep]))]
        keep = [i for i, z in zip(keep, zmed) if abs(z - z0) <= MAX_OBJECT_M]
    if len(keep) < 2:
        return []
    lut = np.zeros(n, np.int32)
    lut[keep] = np.arange(1, len(keep) + 1)
    kept = lut[lab]
    # every other pixel of the mask goes to the piece of its nearest kept pixel
    src = np.where(kept > 0, 0, 255).astype(np.uint8)
    _, near = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    zeros = src == 0
    by_pixel = np.zeros(int(near.max()) + 1, np.int32)
    by_pixel[near[zeros]] = kept[zeros]
    owner = by_pixel[near]
    return [mask & (owner == k) for k in range(1, len(keep) + 1)]


def _may_split(mask: np.ndarray, edge: np.ndarray, min_px: float) -> bool:
    """Whether ``mask`` cut by ``edge`` leaves two 4-connected parts of at least ``min_px`` pixels."""
    inner = (mask & ~edge).view(np.uint8)
    if np.count_nonzero(inner) < 2 * min_px:
        return False
    n, _, stats, _ = cv2.connectedComponentsWithStats(inner, connectivity=4, ltype=cv2.CV_32S)
    return int(np.count_nonzero(stats[1:n, cv2.CC_STAT_AREA] >= min_px)) >= 2


def _box(m: np.ndarray) -> tuple[int, int, int, int]:
    x, y, w, h = cv2.boundingRect(m.view(np.uint8))
    return (y, y + h, x, x + w)


def _grid_heights(seg: Segmentation, depth_m: np.ndarray, box: tuple[int, int, int, int], step: int):
    """Heights above the support over ``box``, of every ``step``-th row and column from its corner."""
    y0, y1, x0, x1 = box
    if seg.height_m is not None:
        return seg.height_m[y0:y1:step, x0:x1:step]
    return None if seg.support is None else seg.support.heights_box(depth_m, box, step)


def split_touching(
    seg: Segmentation,
    frame: RGBDFrame,
    intrinsics: CameraIntrinsics,
    params: PlannerParams,
    screen_step: int | None = None,
) -> Segmentation:
    """``seg`` with each object cut into the touching objects it holds (module doc); ``seg`` itself when none is.

    On frames larger than 320x240 an object is first screened on a 2x2 grid (the top-left
    pixel of every block: the background path's own grid) with the full-size jump bar, no
    median, half the full-size area limit and none of the other tests (each only refuses
    pieces): only an object the grid shows in two such parts is cut, at full size
    (``screen_step``: another grid, 1 for none; the cut is the same whenever the screen passes
    it). The objects are ranked largest first again and at most ``params.max_objects`` kept;
    ``support_plane``, ``height_m`` and ``support`` pass through.
    """
    if not seg.object_masks or seg.method == "mask":
        return seg
    f_px = 0.5 * (intrinsics.fx + intrinsics.fy)
    h, w = frame.height, frame.width
    step = screen_step if screen_step is not None else (SCREEN_STEP if w > 320 and h > 240 else 1)
    boxes = seg.object_boxes or tuple(_box(m) for m in seg.object_masks)
    out: list[np.ndarray] = []
    changed = False
    for m, (y0, y1, x0, x1) in zip(seg.object_masks, boxes):
        ya, yb, xa, xb = max(y0 - _PAD, 0), min(y1 + _PAD, h), max(x0 - _PAD, 0), min(x1 + _PAD, w)
        crop = m[ya:yb, xa:xb]
        if np.count_nonzero(crop) < 2 * params.min_object_px:
            out.append(m)
            continue
        if step > 1:
            ga, gb = ya - ya % step, xa - xa % step  # the grid's pixels: each block's top-left one
            d_g = frame.depth_m[ga:yb:step, gb:xb:step]
            edge_g = edge_map(d_g, f_px, _grid_heights(seg, frame.depth_m, (ga, yb, gb, xb), step), _SCREEN_MEDIAN_PX)
            if not _may_split(m[ga:yb:step, gb:xb:step], edge_g, 0.5 * params.min_object_px / (step * step)):
                out.append(m)
                continue
        d = frame.depth_m[ya:yb, xa:xb]
        hgt = heights_in_box(seg.height_m, seg.support, frame.depth_m, (ya, yb, xa, xb))
        pieces = _pieces(crop, edge_map(d, f_px, hgt), d, hgt, f_px, params.min_object_px)
        if not pieces:
            out.append(m)
            continue
        changed = True
        for p in pieces:
            full = np.zeros((h, w), bool)
            full[ya:yb, xa:xb] = p
            out.append(full)
    if not changed:
        return seg
    areas = [int(np.count_nonzero(m)) for m in out]
    order = sorted(range(len(out)), key=lambda i: -areas[i])[: params.max_objects]
    masks = tuple(out[i] for i in order)
    labels = np.zeros((h, w), np.int32)
    for k, m in enumerate(masks, start=1):
        labels[m] = k
    return Segmentation(
        labels,
        masks,
        seg.method,
        seg.support_plane,
        seg.message,
        seg.height_m,
        seg.support,
        tuple(_box(m) for m in masks),
    )
