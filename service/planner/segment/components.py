"""The result type of the segmentation and the ranking of connected components.

Decision: objects are 8-connected components of an object mask; components smaller
than ``params.min_object_px`` (full-size pixels) are dropped and at most
``params.max_objects`` kept, largest first (a ``keep`` veto lets a caller refuse
more). See docs/decisions.md, "Segmentation".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..types import PlannerInputError, PlannerParams, RGBDFrame

if TYPE_CHECKING:
    from .background import SupportModel

__all__ = ["Segmentation", "components", "segment_mask"]


@dataclass(frozen=True, eq=False)
class Segmentation:
    """The objects found in one frame.

    ``labels``: H x W int32, 0 = background, 1..n object ids, largest first.
    ``object_masks``: one bool H x W mask per id, in id order.
    ``method``: ``"background"``, ``"plane"`` or ``"mask"``.
    ``support_plane``: (a, b, c, d) in the camera frame, ``a x + b y + c z + d = 0``,
    unit normal pointing toward the camera (so ``d > 0``); ``None`` unless fitted.
    ``message``: why there are no objects, when there are none.
    """

    labels: np.ndarray
    object_masks: tuple[np.ndarray, ...]
    method: str
    support_plane: tuple[float, float, float, float] | None = None
    message: str = ""
    height_m: np.ndarray | None = field(default=None, repr=False)
    support: SupportModel | None = field(default=None, repr=False)
    object_boxes: tuple[tuple[int, int, int, int], ...] | None = field(default=None, repr=False)

    # ``height_m`` (additive to the contract): H x W float32 height of every pixel above the
    # fitted support surface, metres, NaN where depth is invalid; only for ``method == "plane"``.
    # It lets the pipeline take an object's *top* (what a top-down gripper's fingers reach).
    # ``support`` (additive): with a background frame, the empty table's surface
    # (:class:`SupportModel`): heights on demand, only where the pipeline needs them.
    # ``object_boxes`` (additive, speed only): per object, its mask's bounding box (y0, y1, x0, x1),
    # half-open, full-size pixels, when segmentation knows it (background mode); None otherwise.

    @property
    def n_objects(self) -> int:
        return len(self.object_masks)


def components(
    binary: np.ndarray,
    min_px: int,
    max_objects: int,
    method: str,
    support_plane: tuple[float, float, float, float] | None = None,
    empty_message: str = "no object pixels",
    keep=None,
) -> Segmentation:
    """Label the 8-connected components of a uint8 0/255 (or bool) mask.

    Components smaller than ``min_px`` are dropped, at most ``max_objects`` are
    kept, largest first. ``keep(i, stats_row, labels)`` may veto a component.
    """
    if binary.dtype == bool:
        binary = binary.view(np.uint8)
    n, lab, stats = _cc(binary)
    return _from_stats(n, lab, stats, 1, min_px, max_objects, method, support_plane, empty_message, keep, binary.shape)


def _cc(m: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """8-connected components with stats: 16-bit labels (the faster kind with stats), 32-bit when there
    are more than 65535 components (OpenCV raises then)."""
    try:
        n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8, ltype=cv2.CV_16U)
    except cv2.error:
        n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8, ltype=cv2.CV_32S)
    return n, lab, stats


def _ranked(stats, scale, min_px, max_objects, empty_message, keep=None, lab=None) -> tuple[list[int], str]:
    """The labels to keep, largest first (full-size area >= ``min_px``, passing ``keep``, at most
    ``max_objects``), and the message for when none is left (saying how many were too small)."""
    areas = stats[1:, cv2.CC_STAT_AREA].astype(np.int64) * (scale * scale)
    order = [i + 1 for i in np.argsort(-areas, kind="stable") if areas[i] >= min_px]
    if keep is not None:
        order = [i for i in order if keep(i, stats[i], lab)]
    order = order[:max_objects]
    msg = empty_message
    if not order:
        n_small = int(np.count_nonzero((areas > 0) & (areas < min_px)))
        if n_small:
            msg += f"; {n_small} component(s) smaller than min_object_px={min_px} were dropped"
    return order, msg


def _from_stats(n, lab, stats, scale, min_px, max_objects, method, plane, empty_message, keep, full_shape):
    h, w = full_shape
    order, msg = _ranked(stats, scale, min_px, max_objects, empty_message, keep, lab)
    if not order:
        return Segmentation(np.zeros((h, w), np.int32), (), method, plane, msg)
    if n <= 256:  # the common case: 8-bit labels, an 8-bit table lookup, 8-bit compares
        lab8 = lab.astype(np.uint8)
        if order == list(range(1, n)):
            remap = lab8  # already in area order, nothing dropped
        else:
            lut = np.zeros(256, np.uint8)
            lut[np.asarray(order)] = np.arange(1, len(order) + 1)
            remap = cv2.LUT(lab8, lut)
    else:
        lut = np.zeros(n, lab.dtype)
        lut[np.asarray(order)] = np.arange(1, len(order) + 1)
        remap = np.take(lut, lab)
    if scale != 1:
        lh, lw = remap.shape
        remap = cv2.resize(remap, (lw * scale, lh * scale), interpolation=cv2.INTER_NEAREST)[:h, :w]
        if remap.shape != (h, w):  # a grid sampled at block centres can be one block short
            remap = np.pad(remap, ((0, h - remap.shape[0]), (0, w - remap.shape[1])), mode="edge")
    labels = remap.astype(np.int32)
    masks = tuple(remap == k for k in range(1, len(order) + 1))
    return Segmentation(labels, masks, method, plane, "")


class _GridSegmentation(Segmentation):
    """A background-mode :class:`Segmentation` whose full-frame ``labels`` are built on first read.

    Speed only (same values): the pipeline needs only the per-object masks, which are
    upsampled over each object's bounding box (:func:`_objects_on_grid`); the H x W
    int32 label image (1.2 MB at 640x480) is made from the grid labels only when
    something reads ``labels``.
    """

    def _get_labels(self) -> np.ndarray:
        d = self.__dict__
        lab = d.get("_labels")
        if lab is None:
            lab = d["_labels"] = d.pop("_labels_fn")()
        return lab

    def _set_labels(self, value) -> None:  # the dataclass __init__ sets the field once
        self.__dict__["_labels"] = value

    labels = property(_get_labels, _set_labels)

    def __reduce__(self):  # pickle / copy as a plain Segmentation, labels built
        return (
            Segmentation,
            (
                self.labels,
                self.object_masks,
                self.method,
                self.support_plane,
                self.message,
                self.height_m,
                self.support,
                self.object_boxes,
            ),
        )


def _objects_on_grid(
    n, lab, stats, step, min_px, max_objects, plane, support, empty_message, full_shape, origin=(0, 0), grid_shape=None
):
    """:func:`_from_stats` for the background path (no veto), with lazy labels and per-box masks.

    Each object's full-size mask is its grid component upsampled by nearest-neighbour
    (each grid pixel -> a step x step block, as ``cv2.resize`` of the whole label image
    did) over its bounding box only, into a zeroed H x W mask; ``object_boxes`` gives the
    boxes (y0, y1, x0, x1), half-open, full-size pixels: the masks' exact extents.
    ``lab``/``stats`` may be of a crop of the grid at ``origin`` (row, col) of a ``grid_shape`` grid.
    """
    oy, ox = origin
    h, w = full_shape
    order, msg = _ranked(stats, step, min_px, max_objects, empty_message)
    if not order:
        return Segmentation(np.zeros((h, w), np.int32), (), "background", plane, msg, None, support)
    masks, boxes = [], []
    for i in order:
        x0, y0, bw, bh = (int(v) for v in stats[i, :4])
        crop = lab[y0 : y0 + bh, x0 : x0 + bw] == i
        ya, xa = (y0 + oy) * step, (x0 + ox) * step
        if step > 1:
            crop = crop.repeat(step, axis=0).repeat(step, axis=1)
        yb, xb = min(ya + crop.shape[0], h), min(xa + crop.shape[1], w)
        m = np.zeros((h, w), bool)
        m[ya:yb, xa:xb] = crop[: yb - ya, : xb - xa]
        masks.append(m)
        boxes.append((ya, yb, xa, xb))

    def labels() -> np.ndarray:
        lut = np.zeros(max(n, 256), np.int32)
        lut[np.asarray(order)] = np.arange(1, len(order) + 1)
        g = lut[lab]
        if grid_shape is not None and g.shape != tuple(grid_shape):
            full = np.zeros(grid_shape, np.int32)
            full[oy : oy + g.shape[0], ox : ox + g.shape[1]] = g
            g = full
        if step > 1:
            lh, lw = g.shape
            g = cv2.resize(g, (lw * step, lh * step), interpolation=cv2.INTER_NEAREST)[:h, :w]
            if g.shape != (h, w):
                g = np.pad(g, ((0, h - g.shape[0]), (0, w - g.shape[1])), mode="edge")
        return np.ascontiguousarray(g, np.int32)

    seg = _GridSegmentation(None, tuple(masks), "background", plane, "", None, support, tuple(boxes))
    seg.__dict__["_labels_fn"] = labels
    return seg


def _check_mask(mask: np.ndarray, frame: RGBDFrame) -> np.ndarray:
    if not isinstance(mask, np.ndarray):
        raise PlannerInputError("mask", f"must be a numpy array, got {type(mask).__name__}")
    if mask.shape != (frame.height, frame.width):
        raise PlannerInputError(
            "mask", f"shape {mask.shape} differs from the frame {(frame.height, frame.width)}; pass an H×W mask"
        )
    if mask.dtype == bool:
        return mask.view(np.uint8)
    if mask.dtype != np.uint8:
        raise PlannerInputError("mask", f"must be bool or uint8 (0 = background), got {mask.dtype}")
    return mask


def segment_mask(frame: RGBDFrame, mask: np.ndarray, params: PlannerParams) -> Segmentation:
    """The objects of a given object mask (bool, or uint8 with 0 = background): its components."""
    m = _check_mask(mask, frame)
    return components(
        m, params.min_object_px, params.max_objects, "mask", empty_message="the mask has no object pixels"
    )
