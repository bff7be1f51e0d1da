"""Segmentation of the objects to grasp (Eq. 2-3 and what the paper leaves open).

Three ways in, one result type (:class:`Segmentation`):

``background`` given -- Eq. 3, RGB + depth background subtraction
    ``P_O = {(u,v) : ||w o (I(u,v) - B(u,v))||_2 > s}`` with ``I = [R, G, B, D]``.
    Decisions where the paper is silent:

    * colour is scaled to [0, 1] (``/255``) and each of R, G, B is weighed by
      ``params.weight_color`` (0.6 *per channel*); depth by ``params.weight_depth``.
    * the depth channel is ``clip((D_B - D) / params.depth_scale_m, 0, 1)``:
      only a pixel *closer* to the camera than the empty table counts. An object
      put on the table is always closer; a pixel that got farther (something
      removed, a mixed pixel at an edge) is not an object, and clipping at 1
      keeps a tall object from outweighing colour.
    * a pixel whose depth is invalid (0 or NaN) in either frame gets a depth
      term of 0 there: it can still be an object by colour alone.
    * the test runs on a 2x2-decimated grid (the top-left pixel of every block)
      for frames larger than 320x240, and the labels are scaled back with
      nearest-neighbour: edges are exact to 1 px. All of it is a uint8 chain
      (absdiff, squared-term LUTs in fixed point where s^2 = 100, saturating
      sums, a 3x3 opening and closing, 16-bit connected components); what
      is read of the background (its decimated copy and valid-depth mask, or
      on the screened path below only the grid's even rows of them) is cached
      per background object. Components are labelled only over the bounding box
      of the object pixels (started on even rows/columns: the same labels and
      stats as the whole grid); each object's full-size mask is its component
      upsampled over its own box only, and the H x W int32 ``labels`` are built
      from the grid labels on first read (``_GridSegmentation``), so the
      planner, which needs only the masks, never pays for them (~0.1-0.3 ms).
      For frames whose size is a multiple of 4, Eq. 3 and the clean-up run on
      the whole grid only where the result can be non-zero
      (:func:`_background_mask_roi`): a screening pass over the grid's even
      rows finds runs of 3 object pixels, and the grid pass runs on their box
      grown by 8 grid px -- the same mask bit for bit (proof in the function,
      checked against the whole grid in tests/planner/test_segment_speed.py).
      Measured on one core of a shared 2-vCPU Xeon VM, benchmark stage
      "segment" p50 (frames not in cache): 0.54-0.59 ms side by side with
      0.82-0.87 ms for the whole-grid pass (which was itself 1.09-1.16 ms
      before the label and box shortcuts).
    * clean-up: 3x3 opening (speckle) then 3x3 closing (pinholes), on the grid; components
      of fewer than ``params.min_object_px`` pixels are dropped; at most
      ``params.max_objects`` are kept, largest first.
    * the support: the empty table's plane is fitted once per background frame
      (:func:`background_support`, cached with it) and returned as
      ``support_plane``, with a :class:`SupportModel` (``support``) that gives
      heights above the table on demand: the pipeline asks for them only over an
      object's own pixels, and for the whole frame only when that object is
      taller than the fingers reach (``reachable_top``), so the flat case costs a
      few tens of microseconds.

``mask`` given -- its connected components (8-connected), same size filter.

neither -- a single frame of a robot that never saw the empty table (and the
    Cornell / Jacquard frames): see :func:`segment_plane`.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import cv2
import numpy as np

from ._cache import BoundedCache

from .types import CameraIntrinsics, PlannerInputError, PlannerParams, RGBDFrame

__all__ = ["Segmentation", "SupportModel", "background_support", "fit_table_plane", "segment", "components", "reachable_top", "reachable_top_pixels"]

_KERNEL3 = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))
_ONES13 = np.ones((1, 3), np.float32)
_Q = 100  # fixed-point unit: a pixel is object when the scaled squared distance exceeds _Q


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
    support: "SupportModel | None" = field(default=None, repr=False)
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
    return _from_stats(n, lab, stats, 1, min_px, max_objects, method, support_plane, empty_message, keep,
                       binary.shape)


def _cc(m: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """8-connected components with stats; 16-bit labels (~3x faster than 32-bit with stats
    in OpenCV 5), 32-bit when there are more than 65535 components (OpenCV raises then)."""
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
    int32 label image (1.2 MB at 640x480, ~0.1-0.3 ms to upsample and widen) is made
    from the grid labels only when something reads ``labels``.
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
        return (Segmentation, (self.labels, self.object_masks, self.method, self.support_plane, self.message,
                               self.height_m, self.support, self.object_boxes))


def _objects_on_grid(n, lab, stats, step, min_px, max_objects, plane, support, empty_message, full_shape,
                     origin=(0, 0), grid_shape=None):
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
        crop = lab[y0:y0 + bh, x0:x0 + bw] == i
        ya, xa = (y0 + oy) * step, (x0 + ox) * step
        if step > 1:
            crop = crop.repeat(step, axis=0).repeat(step, axis=1)
        yb, xb = min(ya + crop.shape[0], h), min(xa + crop.shape[1], w)
        m = np.zeros((h, w), bool)
        m[ya:yb, xa:xb] = crop[:yb - ya, :xb - xa]
        masks.append(m)
        boxes.append((ya, yb, xa, xb))

    def labels() -> np.ndarray:
        lut = np.zeros(max(n, 256), np.int32)
        lut[np.asarray(order)] = np.arange(1, len(order) + 1)
        g = lut[lab]
        if grid_shape is not None and g.shape != tuple(grid_shape):
            full = np.zeros(grid_shape, np.int32)
            full[oy:oy + g.shape[0], ox:ox + g.shape[1]] = g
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
        raise PlannerInputError("mask", f"shape {mask.shape} differs from the frame {(frame.height, frame.width)}; pass an H×W mask")
    if mask.dtype == bool:
        return mask.view(np.uint8)
    if mask.dtype != np.uint8:
        raise PlannerInputError("mask", f"must be bool or uint8 (0 = background), got {mask.dtype}")
    return mask


def _check_background(bg: RGBDFrame, frame: RGBDFrame) -> None:
    if not isinstance(bg, RGBDFrame):
        raise PlannerInputError("background", f"must be an RGBDFrame, got {type(bg).__name__}")
    if (bg.height, bg.width) != (frame.height, frame.width):
        raise PlannerInputError(
            "background",
            f"size {bg.width}×{bg.height} differs from the frame {frame.width}×{frame.height}; "
            "take the background with the same camera and resolution",
        )


_LUT_CACHE: BoundedCache[tuple[float, float, float], tuple[np.ndarray, np.ndarray]] = BoundedCache(16)


def _luts(params: PlannerParams) -> tuple[np.ndarray, np.ndarray]:
    """uint8 -> uint8 squared-term tables, in units where the threshold s^2 is _Q.

    Colour LUT: ``(w_c * x/255)^2 / s^2 * _Q`` per channel; the three channel
    terms are summed with saturation (a value >= 255 is object anyway). Depth LUT
    on ``q = clip(dz/scale, 0, 1) * 255``: ``(w_d * q/255)^2 / s^2 * _Q``.
    """
    key = (params.weight_color, params.weight_depth, params.seg_threshold)
    if key not in _LUT_CACHE:
        x = np.arange(256, dtype=np.float64) / 255.0
        s2 = params.seg_threshold ** 2
        lc = np.clip(np.round((params.weight_color * x) ** 2 / s2 * _Q), 0, 255).astype(np.uint8)
        ld = np.clip(np.round((params.weight_depth * x) ** 2 / s2 * _Q), 0, 255).astype(np.uint8)
        _LUT_CACHE[key] = (lc, ld)
    return _LUT_CACHE[key]


def _nearest(rgb: np.ndarray, depth: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(rgb, depth) resized to ``size`` = (width, height) by nearest neighbour (cv2.resize is ~5x faster
    than a strided copy; at a whole-number ratio it picks every ratio-th pixel from the first)."""
    return (cv2.resize(np.ascontiguousarray(rgb), size, interpolation=cv2.INTER_NEAREST),
            cv2.resize(np.ascontiguousarray(depth), size, interpolation=cv2.INTER_NEAREST))


def _decimate(fr: RGBDFrame, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-neighbour decimation of the whole frame."""
    if step == 1:
        return np.ascontiguousarray(fr.rgb), np.ascontiguousarray(fr.depth_m)
    return _nearest(fr.rgb, fr.depth_m, ((fr.width + step - 1) // step, (fr.height + step - 1) // step))


def _decimate_crop(fr: RGBDFrame, step: int, y0: int, y1: int, x0: int, x1: int) -> tuple[np.ndarray, np.ndarray]:
    """The decimated grid of ``fr`` over grid rows y0:y1 and columns x0:x1 only (a size that is a multiple of
    ``step``: the same pixels as :func:`_decimate`'s)."""
    return _nearest(fr.rgb[y0 * step:y1 * step, x0 * step:x1 * step],
                    fr.depth_m[y0 * step:y1 * step, x0 * step:x1 * step], (x1 - x0, y1 - y0))


def _valid(d: np.ndarray) -> np.ndarray:
    """0/255 where the depth is valid (> 0; NaN compares false)."""
    return cv2.compare(d, 0.0, cv2.CMP_GT)


# A robot plans many frames against one background: its decimated copy is kept per
# RGBDFrame object (weakly, dropped with the frame). The frame is treated as immutable.
_BG_CACHE: "weakref.WeakKeyDictionary[RGBDFrame, tuple]" = weakref.WeakKeyDictionary()


def _cached_grid(bg: RGBDFrame, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The background's decimated (rgb, depth, valid) if :func:`_decimate_background` has built it."""
    hit = _BG_CACHE.get(bg)
    return hit[1:] if hit is not None and hit[0] == step else None


def _decimate_background(bg: RGBDFrame, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rgb, depth, valid-depth 0/255) of the background on the decimated grid, cached per frame object."""
    hit = _cached_grid(bg, step)
    if hit is not None:
        return hit
    rgb, d = _decimate(bg, step)
    valid = _valid(d)
    try:
        _BG_CACHE[bg] = (step, rgb, d, valid)
    except TypeError:  # not weak-referenceable: just do not cache
        pass
    return rgb, d, valid


@dataclass(frozen=True, eq=False)
class SupportModel:
    """The empty table seen in a background frame: heights above it on demand.

    Decision (beyond the paper, whose objects were flat and whose
    segmentation gave no heights): the table is the plane fitted to the
    background frame's depth (``plane``, unit normal n toward the camera,
    ``n . X + d = 0``); the height of a pixel (u, v) of z-depth z above it is
    ``h = z (n . ray) + d`` with ray = ``((u - cx)/fx, (v - cy)/fy, 1)``, in
    closed form from two 1-D tables (``ray_u`` over u, ``ray_v`` over v; their
    sum is n . ray). No full-frame map is kept: looking the object's pixels up
    in two small tables stays in cache, where full-frame maps of a background
    seen once per frame do not (measured ~0.1 ms per lookup on the benchmark).
    A bowed table (Kinect v1 depth) is not modelled here: the heights only
    decide what the fingers reach (``reachable_top``), to a few millimetres.
    """

    plane: tuple[float, float, float, float]
    ray_u: np.ndarray
    ray_v: np.ndarray

    def heights(self, depth_m: np.ndarray, flat: np.ndarray | None = None) -> np.ndarray:
        """Heights above the table (m, float32), NaN where depth is invalid: of the whole frame (H x W),
        or of the pixels ``flat`` (row-major indices)."""
        d = np.float32(self.plane[3])
        if flat is None:
            h = depth_m * (self.ray_u[None, :] + self.ray_v[:, None])
            h += d
            h[~(depth_m > 0)] = np.nan
            return h
        v, u = np.divmod(flat, depth_m.shape[1])
        z = depth_m.reshape(-1)[flat]
        h = self.ray_u[u]
        h += self.ray_v[v]
        h *= z
        h += d
        h[~(z > 0)] = np.nan
        return h


_SUPPORT_CACHE: "weakref.WeakKeyDictionary[RGBDFrame, dict]" = weakref.WeakKeyDictionary()


def background_support(bg: RGBDFrame, intr: CameraIntrinsics, step: int = 1) -> SupportModel | None:
    """The table of an empty-table background frame (:class:`SupportModel`), or None when no plane fits.

    The plane is :func:`fit_table_plane`'s on the background's depth. Cached per
    background frame object (weakly, like its decimated copy) and intrinsics;
    a service decodes a new background object per request, so the fit itself
    must be cheap too (~0.1-0.2 ms; the benchmark reuses its background objects,
    so there it hits the cache). With ``step`` > 1 the plane is fitted on the
    background's decimated grid (one pixel of every ``step`` x ``step`` block,
    with the intrinsics scaled to that grid): its cached copy when Eq. 3 built
    one, else a strided view of the frame with the same values (the screened
    Eq. 3 of :func:`_background_mask_roi` never decimates a background whole;
    ~600 depth samples are read either way).
    """
    key = (intr.fx, intr.fy, intr.cx, intr.cy, step)
    try:
        per = _SUPPORT_CACHE.setdefault(bg, {})
    except TypeError:  # not weak-referenceable: do not cache
        per = {}
    if key in per:
        return per[key]
    if step > 1:
        hit = _cached_grid(bg, step)
        if hit is not None:
            z = hit[1]
        elif bg.height % step == 0 and bg.width % step == 0:
            z = bg.depth_m[::step, ::step]  # the decimated grid's values (a view: only ~600 of them are read)
        else:
            z = _decimate_background(bg, step)[1]
        zi = CameraIntrinsics(intr.fx / step, intr.fy / step, intr.cx / step, intr.cy / step, z.shape[1], z.shape[0])
        plane = fit_table_plane(z, zi)
    else:
        plane = fit_table_plane(bg.depth_m, intr)
    model = None
    if plane is not None:
        a, b, c, d = plane
        h, w = bg.depth_m.shape
        ru = ((np.arange(w) - intr.cx) * (a / intr.fx)).astype(np.float32)
        rv = ((np.arange(h) - intr.cy) * (b / intr.fy) + c).astype(np.float32)
        model = SupportModel((a, b, c, d), ru, rv)
    per[key] = model
    return model


_TABLE_SAMPLES = 600
_TABLE_ITERS = 48
_TABLE_GRID: BoundedCache = BoundedCache(16)  # keyed by image size and intrinsics
_TABLE_DRAWS: BoundedCache = BoundedCache(64)  # keyed by the number of valid samples


def fit_table_plane(z: np.ndarray, intr: CameraIntrinsics) -> tuple[float, float, float, float] | None:
    """The dominant plane of an empty-table depth frame: (a, b, c, d), unit normal toward the camera, or None.

    A lean :func:`fit_support_plane` for a frame that is (mostly) the table:
    ~600 depth pixels on a regular grid, 48 RANSAC hypotheses scored by
    centre-weighted inliers (tolerance 4 mm + 0.8 % of the depth; planes more
    than ~70 degrees from the optical axis refused), then least squares on the
    inliers. No bow correction: the heights it gives only decide what the
    fingers reach. Deterministic (fixed seed). Speed only (the same numbers as
    the plain computation, checked in tests/planner/test_segment_speed.py): the
    grid's pixel terms and centre weights are kept per image size and
    intrinsics, the 48 draws per number of valid samples, the median by one
    sort, the cross products written out (~2x faster: ~0.15 instead of ~0.3 ms
    on the loaded VM).
    """
    h, w = z.shape
    step = max(1, int(round(np.sqrt(h * w / _TABLE_SAMPLES))))
    zz = np.asarray(z[step // 2::step, step // 2::step], np.float64)
    ok = zz > 0  # NaN compares False
    n_ok = np.count_nonzero(ok)
    if n_ok < 50:
        return None
    # speed only (same numbers): the grid's pixel terms per (size, intrinsics), the draws per point count
    key = (h, w, intr.fx, intr.fy, intr.cx, intr.cy)
    grid = _TABLE_GRID.get(key)
    if grid is None:
        vs = np.arange(step // 2, h, step, dtype=np.float64)
        us = np.arange(step // 2, w, step, dtype=np.float64)
        uo, vo = np.meshgrid(us, vs)
        grid = _TABLE_GRID[key] = (uo.ravel() - intr.cx, vo.ravel() - intr.cy, np.exp(
            -0.5 * (((uo.ravel() - w / 2) / (0.3 * w)) ** 2 + ((vo.ravel() - h / 2) / (0.3 * h)) ** 2)))
    gu, gv, wgt = grid
    zs = zz.ravel()
    if n_ok < zs.size:
        sel = ok.ravel()
        zs, gu, gv, wgt = zs[sel], gu[sel], gv[sel], wgt[sel]
    pts = np.empty((zs.size, 3))
    pts[:, 0] = zs * gu / intr.fx
    pts[:, 1] = zs * gv / intr.fy
    pts[:, 2] = zs
    srt = np.sort(zs)
    m = srt.size // 2
    zmed = float(srt[m]) if srt.size % 2 else (float(srt[m - 1]) + float(srt[m])) / 2.0  # = np.median
    tol = 0.004 + 0.008 * zmed
    idx = _TABLE_DRAWS.get(zs.size)
    if idx is None:
        idx = _TABLE_DRAWS[zs.size] = np.random.default_rng(0).integers(0, zs.size, size=(_TABLE_ITERS, 3))
    p0 = pts[idx[:, 0]]
    a = pts[idx[:, 1]] - p0
    b = pts[idx[:, 2]] - p0
    nrm = np.empty_like(a)  # a x b, the arithmetic of np.cross
    nrm[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    nrm[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    nrm[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    ln = np.linalg.norm(nrm, axis=1)
    good = ln > 1e-9
    nrm[good] /= ln[good, None]
    good &= np.abs(nrm[:, 2]) >= _MIN_NORMAL_Z
    if not good.any():
        return None
    nrm = nrm[good]
    dd = -np.einsum("ij,ij->i", nrm, p0[good])
    res = np.abs(pts @ nrm.T + dd[None, :])
    best = int(np.argmax(wgt @ (res < tol)))
    inl = res[:, best] < tol
    if np.count_nonzero(inl) < 20:
        return None
    p = pts[inl]
    c = p.mean(axis=0)
    _, vec = np.linalg.eigh((p - c).T @ (p - c))
    n = vec[:, 0]  # the smallest eigenvalue's eigenvector
    d = -float(n @ c)
    if d < 0:
        n, d = -n, -d
    if abs(n[2]) < _MIN_NORMAL_Z:
        return None
    return float(n[0]), float(n[1]), float(n[2]), d


def _eq3_raw(rgb, d, brgb, bd, bvalid, params: PlannerParams) -> np.ndarray:
    """Eq. 3 pixel by pixel on co-registered grids (no clean-up); uint8 0/255."""
    lc, ld = _luts(params)
    diff = cv2.LUT(cv2.absdiff(rgb, brgb), lc)
    r, g, b = diff[:, :, 0], diff[:, :, 1], diff[:, :, 2]
    total = cv2.add(cv2.add(r, g), b)  # saturating uint8 sum
    if params.weight_depth > 0:
        d = np.ascontiguousarray(d)
        bd = np.ascontiguousarray(bd)
        dz = cv2.subtract(bd, d)  # > 0: closer than the empty table
        dz = cv2.threshold(dz, 0.0, 0.0, cv2.THRESH_TOZERO)[1]
        q = cv2.convertScaleAbs(dz, alpha=255.0 / params.depth_scale_m)  # saturates at 255 = clip to 1
        valid = cv2.bitwise_and(_valid(d), bvalid)
        dterm = cv2.bitwise_and(cv2.LUT(q, ld), valid)  # NaN / 0 in either frame -> 0
        total = cv2.add(total, dterm)
    return cv2.compare(total, _Q, cv2.CMP_GT)


def _clean(m: np.ndarray) -> np.ndarray:
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _KERNEL3)
    return cv2.morphologyEx(m, cv2.MORPH_CLOSE, _KERNEL3)


def _background_mask(frame: RGBDFrame, bg: RGBDFrame, params: PlannerParams, step: int) -> np.ndarray:
    """Eq. 3 on the decimated grid; returns a uint8 0/255 mask (after clean-up)."""
    rgb, d = _decimate(frame, step)
    brgb, bd, bvalid = _decimate_background(bg, step)
    return _clean(_eq3_raw(rgb, d, brgb, bd, bvalid, params))


# Clean-up reach, in grid pixels (see _background_mask_roi)
_ROI_KEEP = 3
_ROI_MARGIN = 8  # >= _ROI_KEEP + 4 (the clean-up's reach), even (keeps the crop on even grid rows / columns)
_RUN3 = np.ones((1, 3), np.uint8)


def _even_rows_background(bg: RGBDFrame, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The even rows of the background's decimated grid (rgb, depth, valid), cached per frame object.

    Read straight from the frame (every ``2 step``-th row, every ``step``-th column: the grid's even
    rows, for a size that is a multiple of ``2 step``), so a background seen once is never decimated whole.
    """
    hit = _BG_EVEN.get(bg)
    if hit is not None and hit[0] == step:
        return hit[1]
    rgb, d = _nearest(bg.rgb, bg.depth_m, (bg.width // step, bg.height // (2 * step)))
    out = (rgb, d, _valid(d))
    try:
        _BG_EVEN[bg] = (step, out)
    except TypeError:  # not weak-referenceable: do not cache
        pass
    return out


def _background_crop(bg: RGBDFrame, step: int, y0: int, y1: int, x0: int, x1: int):
    """(rgb, depth, valid) of the background's decimated grid over rows y0:y1, columns x0:x1 (grid px):
    a slice of its cached grid when there is one, else decimated from the frame over the crop only."""
    hit = _cached_grid(bg, step)
    if hit is not None:
        return tuple(a[y0:y1, x0:x1] for a in hit)
    rgb, d = _decimate_crop(bg, step, y0, y1, x0, x1)
    return rgb, d, _valid(d)


_BG_EVEN: "weakref.WeakKeyDictionary[RGBDFrame, tuple]" = weakref.WeakKeyDictionary()


def _background_mask_roi(frame: RGBDFrame, bg: RGBDFrame, params: PlannerParams, step: int):
    """:func:`_background_mask` computed only where it can be non-zero: ``(mask crop, (row, col) origin)``
    on the decimated grid, or None when the mask is empty. The same pixels, bit for bit (speed only).

    A screening pass runs Eq. 3 on the grid's even rows only (every ``2 step``-th frame row, the same
    pixels and arithmetic as the grid's) and keeps the pixels that centre a run of 3 set
    pixels along the row (a 1 x 3 erosion; outside the image counts as set, as in the opening). Every
    pixel the clean-up leaves set lies within Chebyshev distance 3 of such a run centre: the opening
    keeps only the union of fully set 3x3 blocks (cut at the image's edge, where the outside counts as
    set), any such block spans 2 or 3 grid rows and so an even one (the grid has an even number of
    rows), on which its 3 columns are a run, centred 1 from the block's centre; the block's pixels lie
    within 1 of its centre and the closing adds at most 1. So the grid pass runs only on the run
    centres' bounding box grown by ``_ROI_MARGIN`` = 8 grid px, and its result is kept within 3 of that
    box: there each output pixel depends only on raw pixels within 4 more (inside the crop, or the image's
    own edge), so it equals the whole grid's; beyond 3 the whole grid's is zero. Sensor noise sets
    isolated pixels, which almost never make a run of 3, so the box is the objects' (the whole grid pass
    cost ~0.35 ms on the benchmark; screening and crop ~0.2). Needs the frame's size to be a multiple of
    ``2 step`` (the decimations then pick exactly those pixels); the caller checks.
    """
    h, w = frame.height, frame.width
    hg, wg = h // step, w // step
    rgb_e, d_e = _nearest(frame.rgb, frame.depth_m, (wg, hg // 2))
    runs = cv2.erode(_eq3_raw(rgb_e, d_e, *_even_rows_background(bg, step), params), _RUN3)
    x, y, bw, bh = cv2.boundingRect(runs)
    if bw == 0:
        return None
    # even-row (i, j) is grid (2i, j); the box on the grid, inclusive
    ya, yb, xa, xb = 2 * y, 2 * (y + bh - 1), x, x + bw - 1
    y0, y1 = max(0, ya - _ROI_MARGIN), min(hg, yb + _ROI_MARGIN + 1)
    x0, x1 = max(0, (xa - _ROI_MARGIN) & ~1), min(wg, xb + _ROI_MARGIN + 1)
    rgb, d = _decimate_crop(frame, step, y0, y1, x0, x1)
    m = _clean(_eq3_raw(rgb, d, *_background_crop(bg, step, y0, y1, x0, x1), params))
    # zero beyond _ROI_KEEP of the box (only the crop's own edges could leave set pixels there)
    m[:max(ya - _ROI_KEEP - y0, 0)] = 0
    m[yb + _ROI_KEEP + 1 - y0:] = 0
    m[:, :max(xa - _ROI_KEEP - x0, 0)] = 0
    m[:, xb + _ROI_KEEP + 1 - x0:] = 0
    return m, (y0, x0)


def segment(
    frame: RGBDFrame,
    intrinsics: CameraIntrinsics,
    params: PlannerParams,
    background: RGBDFrame | None = None,
    mask: np.ndarray | None = None,
) -> Segmentation:
    """Find the objects of ``frame`` (see the module docstring for the three ways).

    A given ``mask`` wins over a ``background``. An empty result is not an
    error: it has no objects and says why in ``message``.
    """
    if not isinstance(frame, RGBDFrame):
        raise PlannerInputError("frame", f"must be an RGBDFrame, got {type(frame).__name__}")
    frame.check_matches(intrinsics)
    if mask is not None:
        m = _check_mask(mask, frame)
        return components(m, params.min_object_px, params.max_objects, "mask",
                          empty_message="the mask has no object pixels")
    if background is not None:
        _check_background(background, frame)
        step = 2 if frame.width > 320 and frame.height > 240 else 1
        if step == 2 and frame.width % 4 == 0 and frame.height % 4 == 0:
            grid_shape = (frame.height // 2, frame.width // 2)
            hit = _background_mask_roi(frame, background, params, step)
            m, (oy, ox) = hit if hit is not None else (np.zeros((1, 1), np.uint8), (0, 0))
        else:
            m = _background_mask(frame, background, params, step)
            grid_shape, oy, ox = m.shape, 0, 0
        # components only over the box of the object pixels (a few % of the grid; the same labels and
        # stats: the box starts on even rows/columns, so 2x2-block labelling scans it in the same order)
        bx, by, bw, bh = cv2.boundingRect(m)
        bx, by = bx & ~1, by & ~1
        if bw:
            n, lab, stats = _cc(m[by:by + bh + 1, bx:bx + bw + 1])
        else:
            n, lab, stats = 1, np.zeros((1, 1), np.uint16), np.zeros((1, 5), np.int32)
        sup = background_support(background, intrinsics, step)
        return _objects_on_grid(n, lab, stats, step, params.min_object_px, params.max_objects,
                                None if sup is None else sup.plane, sup,
                                "nothing differs from the background frame (Eq. 3 found no object pixels)",
                                (frame.height, frame.width), (by + oy, bx + ox), grid_shape)
    return segment_plane(frame, intrinsics, params)


# --- no background: the support plane -------------------------------------------------
#
# Decisions (the paper always had a background frame; this is ours):
#
# * The support is the dominant plane near the image centre: RANSAC (128 hypotheses) on ~2500
#   depth pixels on a regular grid, back-projected with the intrinsics (Eq. 1);
#   an inlier counts more the nearer it is to the image centre (a robot looks at
#   its workspace; a floor or wall seen beyond the table lies towards the border).
#   Planes seen at more than ~70 degrees from the optical axis are refused (walls).
#   The winner is refitted by least squares on its inliers.
# * Heights above the plane for every pixel come from the plane in closed form:
#   h = z (A u + B v + C) + d, with the unit normal toward the camera (h > 0 = up),
#   minus a degree-4 polynomial in (u, v) fitted robustly to the support's
#   residuals (real depth maps bow: see fit_support_plane).
# * The table region is the convex hull of the plane-inlier component holding most
#   centre-weighted inliers: an object's footprint is a hole or a bay in it, the
#   hull fills both. Nothing outside it (floor, wall, clutter) is an object. A
#   component is refused when more than 15 % of it lies within 2 % of the image
#   size of the hull's edge, or when less than 30 % of a ring around it (2 % of
#   the image wide) is table: the table's own edge, a wall foot, the floor seen past a
#   corner. An object on a table is surrounded by table. A *flat* component (fewer
#   than 5 % of its pixels above the height bar below, so colour alone made it) needs
#   60 % of that ring to be table: on the Cornell frames the floor's colour bleeds
#   over the board's edge in strips of 4-7 x 20-100 px with the board's depth (colour
#   and depth misregistered there), 47-54 % surrounded by table; they came and went
#   with the RANSAC seed and, being proper thin "objects", took the top grasp from the
#   real object in 6 of 400 frame x seed runs. Flat objects inside the table (paper,
#   glasses, whose thin frame the depth misses) are surrounded (>= 0.85 measured); a
#   tall object at the edge keeps the 30 % bar.
# * Object pixels in the region: height > max(6 mm, 4 sigma); or height >
#   max(2 mm, 1.5 sigma) and a colour unlike the table's (median colour of the
#   inliers, distance > max(0.12, 4 robust spreads) in RGB/255); or invalid depth
#   and such a colour; or a *strong* colour cue -- darker than 45 % of the table's
#   brightness, or another hue (chromaticity distance > max(0.05, 5 spreads)) --
#   at any height not below the table. Mild colour change (shadow, stain) alone
#   never makes an object: it only lowers the height bar.
# * Clean-up: opening then closing with a kernel of ~3 full-res px at 640 wide (a 3x3 cross on the grid);
#   components < params.min_object_px dropped; a component is refused when it lies
#   on the image border along more than half its longest side (a cut-off thing we
#   cannot see whole), or when its size in metres is implausible for a graspable
#   object (sqrt(area) outside 8 mm .. 0.8 m). At most params.max_objects, largest first.

_PLANE_SAMPLES = 2500
_RANSAC_ITERS = 128
_FLAT_RING_TABLE = 0.6  # share of the ring that must be table around a flat component (see above)
_RAISED_FRAC = 0.05  # a component with fewer pixels than this share above the height bar is flat
_MIN_NORMAL_Z = 0.34  # |cos| of the plane normal to the optical axis (~70 degrees)


def _plane_heights(z: np.ndarray, intr: CameraIntrinsics, plane: np.ndarray) -> np.ndarray:
    a, b, c, d = (float(x) for x in plane)
    h, w = z.shape
    ru = (a / intr.fx) * (np.arange(w, dtype=np.float32) - np.float32(intr.cx))
    rv = (b / intr.fy) * (np.arange(h, dtype=np.float32) - np.float32(intr.cy)) + np.float32(c)
    ray = ru[None, :].astype(np.float32) + rv[:, None].astype(np.float32)
    out = z * ray
    out += np.float32(d)
    return out


def _fit_plane_lsq(p: np.ndarray) -> np.ndarray:
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    n = vt[2]
    d = -float(n @ c)
    if d < 0:
        n, d = -n, -d
    return np.array([n[0], n[1], n[2], d])


_SURF_DEG = 4  # degree of the support surface's height correction polynomial in (u, v)


def _poly_terms(deg: int = _SURF_DEG) -> list[tuple[int, int]]:
    return [(i, j) for i in range(deg + 1) for j in range(deg + 1 - i)]


def _poly_basis(u: np.ndarray, v: np.ndarray, w: int, h: int) -> np.ndarray:
    x = (u - w / 2) / w
    y = (v - h / 2) / h
    return np.stack([x ** i * y ** j for i, j in _poly_terms()], axis=-1)


def fit_support_plane(z: np.ndarray, valid: np.ndarray, intr: CameraIntrinsics, seed: int = 0):
    """RANSAC plane + smooth height correction of the support surface.

    Returns ``(plane (4,), coef, sigma_m, grid)`` or ``None``. ``plane`` is the
    least-squares plane of the RANSAC inliers; ``coef`` a degree-4 polynomial in
    normalised (u, v) of the residual height, fitted by iteratively re-weighted
    least squares with a band shrinking to 3 robust sigmas: real depth maps are
    not flat (the Cornell board bows by 1-4 cm; Kinect v1 depth has a like radial
    distortion) and a flat plane would stand half the table above itself.
    """
    h, w = z.shape
    step = max(1, int(round(np.sqrt(h * w / _PLANE_SAMPLES))))
    vs = np.arange(step // 2, h, step)
    us = np.arange(step // 2, w, step)
    zz = z[np.ix_(vs, us)]
    ok = valid[np.ix_(vs, us)]
    if np.count_nonzero(ok) < 50:
        return None
    uu, vv = np.meshgrid(us.astype(np.float64), vs.astype(np.float64))
    zs = zz[ok].astype(np.float64)
    uo, vo = uu[ok], vv[ok]
    pts = np.stack([zs * (uo - intr.cx) / intr.fx, zs * (vo - intr.cy) / intr.fy, zs], axis=1)
    wgt = np.exp(-0.5 * (((uo - w / 2) / (0.3 * w)) ** 2 + ((vo - h / 2) / (0.3 * h)) ** 2))
    zmed = float(np.median(zs))
    tol = 0.004 + 0.008 * zmed
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(pts), size=(_RANSAC_ITERS, 3))
    p0, p1, p2 = pts[idx[:, 0]], pts[idx[:, 1]], pts[idx[:, 2]]
    nrm = np.cross(p1 - p0, p2 - p0)
    ln = np.linalg.norm(nrm, axis=1)
    good = ln > 1e-9
    nrm[good] /= ln[good, None]
    dd = -np.einsum("ij,ij->i", nrm, p0)
    good &= np.abs(nrm[:, 2]) >= _MIN_NORMAL_Z
    if not good.any():
        return None
    nrm, dd = nrm[good], dd[good]
    p32 = pts.astype(np.float32)
    n32 = nrm.astype(np.float32)
    # N x hypotheses residuals, without BLAS (its threads cost more than they give on this size)
    res = p32[:, 0:1] * n32[None, :, 0]
    res += p32[:, 1:2] * n32[None, :, 1]
    res += p32[:, 2:3] * n32[None, :, 2]
    res += dd[None, :].astype(np.float32)
    np.abs(res, out=res)
    score = np.einsum("n,ni->i", wgt.astype(np.float32), (res < np.float32(tol)).astype(np.float32))
    best = int(np.argmax(score))
    inl = res[:, best] < tol
    if np.count_nonzero(inl) < 20:
        return None
    plane = _fit_plane_lsq(pts[inl])
    if abs(plane[2]) < _MIN_NORMAL_Z:
        return None
    basis = _poly_basis(uo, vo, w, h)
    r = pts @ plane[:3] + plane[3]
    inl = np.abs(r) < 2 * tol
    coef = np.zeros(basis.shape[1])
    sigma = tol / 3
    ridge = 1e-6 * np.eye(basis.shape[1])
    for _ in range(6):
        if np.count_nonzero(inl) < 3 * basis.shape[1]:
            break
        bw = basis[inl] * wgt[inl, None]
        coef = np.linalg.solve(bw.T @ basis[inl] + ridge, bw.T @ r[inl])
        r2 = r - basis @ coef
        sigma = max(1.4826 * float(np.median(np.abs(r2[inl]))), 0.0003)
        inl = np.abs(r2) < max(3 * sigma, 0.0015)
    return plane, coef, sigma, (vs, us, ok, inl)


def _support_heights(z: np.ndarray, intr: CameraIntrinsics, plane: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """Height of every pixel above the fitted support surface, metres (float32)."""
    h, w = z.shape
    out = _plane_heights(z, intr, plane)
    x = ((np.arange(w, dtype=np.float64) - w / 2) / w)
    y = ((np.arange(h, dtype=np.float64) - h / 2) / h)
    terms = _poly_terms()
    for i in range(_SURF_DEG + 1):
        col = sum(c * y ** j for (ii, j), c in zip(terms, coef) if ii == i)  # (H,)
        out -= (x ** i).astype(np.float32)[None, :] * np.asarray(col, np.float32)[:, None]
    return out


def _odd(k: float) -> int:
    k = max(3, int(round(k)))
    return k if k % 2 else k + 1


_PLANE_WORK_PX = 640  # the no-background way runs on a grid decimated to about this many px across


def segment_plane(frame: RGBDFrame, intr: CameraIntrinsics, params: PlannerParams) -> Segmentation:
    """Objects standing on the dominant support plane of a single RGB-D frame.

    Runs on a decimated copy (step = round(max(W, H) / 640): 1 for 640x480, 2 for
    1024x1024; each step x step block sampled at its centre pixel) with the
    intrinsics scaled to match; the labels come back at full size by
    nearest-neighbour (edges exact to ``step // 2`` px, no systematic shift).
    Measured (one core, shared VM under load): ~13 ms for 640x480 at full
    resolution (was ~26 ms before the per-pixel colour distances moved from
    numpy broadcasting to cv2.subtract / cv2.multiply with identical output),
    ~10 ms at step 2 (``_PLANE_WORK_PX = 400``, before that change); step 1 is kept for
    VGA because 2-3 px thin parts (glasses' temples, pens) survive the clean-up. Sizes in pixels
    (``params.min_object_px``) stay in full-resolution pixels.
    """
    step = max(1, int(round(max(frame.width, frame.height) / _PLANE_WORK_PX)))
    off = step // 2  # sample each block at its centre: no systematic shift of the upsampled labels
    rgb = np.ascontiguousarray(frame.rgb[off::step, off::step])
    z = np.ascontiguousarray(frame.depth_m[off::step, off::step])
    hs, ws = z.shape
    if step > 1:
        intr = CameraIntrinsics(fx=intr.fx / step, fy=intr.fy / step, cx=(intr.cx - off) / step,
                                cy=(intr.cy - off) / step, width=ws, height=hs)
    return _segment_plane(rgb, z, intr, params, step, (frame.height, frame.width))


def _segment_plane(rgb: np.ndarray, z: np.ndarray, intr: CameraIntrinsics, params: PlannerParams, step: int,
                   full_hw: tuple[int, int]) -> Segmentation:
    h, w = z.shape
    valid = np.isfinite(z) & (z > 0)
    empty = np.zeros(full_hw, np.int32)
    zc = np.where(valid, z, np.float32(0)).astype(np.float32, copy=False)
    fit = fit_support_plane(zc, valid, intr, params.seed)
    if fit is None:
        return Segmentation(empty, (), "plane", None,
                            "no support plane found: too little valid depth, or no plane facing the camera")
    plane, coef, sigma, (vs, us, ok, inl_grid) = fit
    hgt = _support_heights(zc, intr, plane, coef)
    band = max(3 * sigma, 0.0015)
    k = _odd(3 * full_hw[1] / 640 / step)  # 3 full-res px at 640 wide, >= 3 grid px
    # a 3x3 cross on a decimated grid (a square would erase 2-3 px thin parts), squares otherwise
    kern = cv2.getStructuringElement(cv2.MORPH_CROSS if step > 1 and k == 3 else cv2.MORPH_RECT, (k, k))
    on_plane = (valid & (np.abs(hgt) < band)).view(np.uint8) * np.uint8(255)
    on_plane = cv2.morphologyEx(on_plane, cv2.MORPH_OPEN, kern)
    n, lab, stats = _cc(on_plane)
    if n < 2:
        return Segmentation(empty, (), "plane", tuple(map(float, plane)), "the support plane has no extent")
    # the table: the plane component holding most centre-weighted grid inliers
    gl = lab[np.ix_(vs, us)]
    uu, vv = np.meshgrid(us, vs)
    cw = np.exp(-0.5 * (((uu - w / 2) / (0.3 * w)) ** 2 + ((vv - h / 2) / (0.3 * h)) ** 2))
    votes = np.bincount(gl.ravel(), weights=cw.ravel(), minlength=n)
    votes[0] = 0
    table = int(np.argmax(votes))
    tmask = (lab == table).view(np.uint8) * np.uint8(255)
    cnts, _ = cv2.findContours(tmask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    region = np.zeros((h, w), np.uint8)
    cv2.fillConvexPoly(region, cv2.convexHull(np.concatenate(cnts)), 255)
    # table colour from the inliers
    sel = tmask[np.ix_(vs, us)] > 0
    samp = rgb[np.ix_(vs, us)][sel].astype(np.float32) / 255.0
    if len(samp) < 10:
        samp = rgb[np.ix_(vs, us)].reshape(-1, 3).astype(np.float32) / 255.0
    col = np.median(samp, axis=0)
    spread = float(np.median(np.linalg.norm(samp - col, axis=1))) * 1.4826
    ct = max(0.12, 4 * spread)
    # per-pixel colour tests in 0..255 units with cv2.transform for the channel sums
    # (numpy's reductions over a last axis of 3 are ~10x slower)
    rgbf = rgb.astype(np.float32)
    c255 = (col * 255).astype(np.float32)
    dcol = cv2.subtract(rgbf, (float(c255[0]), float(c255[1]), float(c255[2]), 0.0))  # per-channel scalar: ~10x numpy
    cdist2 = cv2.transform(cv2.multiply(dcol, dcol), _ONES13)
    odd_colour = cdist2 > np.float32((ct * 255) ** 2)
    # strong colour cue, robust to shading: much darker than the table, or another hue
    ib = float(col.sum())
    chroma_b = col / max(ib, 1e-6)
    cs = samp / np.maximum(samp.sum(axis=1, keepdims=True), 1e-6)
    cspread = float(np.median(np.linalg.norm(cs - chroma_b, axis=1))) * 1.4826
    cht = max(0.05, 5 * cspread)
    inten = cv2.transform(rgbf, _ONES13)  # r + g + b
    # ||rgb / I - chroma_b||^2 > cht^2  <=>  ||rgb - chroma_b I||^2 > cht^2 I^2
    e = cv2.transform(rgbf, (np.eye(3) - chroma_b[:, None] * np.ones((1, 3))).astype(np.float32))
    chd2 = cv2.transform(cv2.multiply(e, e), _ONES13)
    strong = (inten < np.float32(0.45 * ib * 255)) | ((chd2 > np.float32(cht * cht) * inten * inten)
                                                      & (inten > np.float32(0.06 * 255)))
    hi = max(0.006, 4 * sigma)
    lo = max(0.002, 1.5 * sigma)
    floor_ok = ~valid | (hgt > np.float32(-3 * sigma - 0.002))  # not a hole / the floor beyond
    obj = (valid & (hgt > hi)) | (odd_colour & ((valid & (hgt > lo)) | ~valid)) | (strong & floor_ok)
    m = cv2.bitwise_and(obj.view(np.uint8) * np.uint8(255), region)
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, kern)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, kern)
    ke = _odd(0.02 * max(w, h))
    inner = cv2.erode(region, cv2.getStructuringElement(cv2.MORPH_RECT, (ke, ke)),
                      borderType=cv2.BORDER_CONSTANT, borderValue=0)
    ring_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (ke, ke))
    zmed = float(np.median(z[np.ix_(vs, us)][ok]))
    f = 0.5 * (intr.fx + intr.fy)

    refused: dict[str, int] = {}

    def refuse(why: str) -> bool:
        refused[why] = refused.get(why, 0) + 1
        return False

    def keep(i, st, lab_):
        x0, y0, bw, bh, area = (int(v) for v in st)
        comp = lab_[y0:y0 + bh, x0:x0 + bw] == i
        border = 0
        if y0 == 0:
            border += int(np.count_nonzero(comp[0]))
        if y0 + bh == h:
            border += int(np.count_nonzero(comp[-1]))
        if x0 == 0:
            border += int(np.count_nonzero(comp[:, 0]))
        if x0 + bw == w:
            border += int(np.count_nonzero(comp[:, -1]))
        if border > 0.5 * max(bw, bh):
            return refuse("cut by the image border")
        if np.count_nonzero(inner[y0:y0 + bh, x0:x0 + bw][comp]) < 0.85 * area:
            return refuse("along the table's edge")
        ya, yb, xa, xb = max(0, y0 - ke), min(h, y0 + bh + ke), max(0, x0 - ke), min(w, x0 + bw + ke)
        cm = (lab_[ya:yb, xa:xb] == i).view(np.uint8)
        ring = cv2.dilate(cm, ring_k) > cm
        n_ring = int(np.count_nonzero(ring))
        if n_ring:
            n_table = int(np.count_nonzero(tmask[ya:yb, xa:xb][ring]))
            if n_table < 0.3 * n_ring:
                return refuse("not surrounded by table")
            if n_table < _FLAT_RING_TABLE * n_ring:
                # half off the table and flat: colour alone made it (the floor past the table's edge,
                # misregistered with the depth of the edge); an object standing there has height
                hv = hgt[y0:y0 + bh, x0:x0 + bw][comp & valid[y0:y0 + bh, x0:x0 + bw]]
                if np.count_nonzero(hv > hi) < _RAISED_FRAC * area:
                    return refuse("a flat patch at the table's edge")
        size_m = np.sqrt(area) * zmed / f
        if not 0.008 <= size_m <= 0.8:
            return refuse("implausible size for a graspable object")
        return True

    n, lab, stats = _cc(m)
    seg = _from_stats(n, lab, stats, step, params.min_object_px, params.max_objects, "plane",
                      tuple(float(x) for x in plane), "nothing stands on the support plane", keep, full_hw)
    if refused and not seg.object_masks:
        why = ", ".join(f"{k} ({v})" for k, v in refused.items())
        seg = Segmentation(seg.labels, (), "plane", seg.support_plane, f"{seg.message}; component(s) refused: {why}")
    hfull = hgt.astype(np.float32, copy=False)  # hgt is not used below: NaN where depth is invalid, in place
    hfull[~valid] = np.float32(np.nan)
    if step > 1:
        hfull = cv2.resize(hfull, (w * step, h * step), interpolation=cv2.INTER_NEAREST)[:full_hw[0], :full_hw[1]]
        if hfull.shape != full_hw:
            hfull = np.pad(hfull, ((0, full_hw[0] - hfull.shape[0]), (0, full_hw[1] - hfull.shape[1])), mode="edge")
    return Segmentation(seg.labels, seg.object_masks, "plane", seg.support_plane, seg.message, hfull)



# --- what a top-down gripper reaches ---------------------------------------------------


def reachable_top(mask: np.ndarray, height_m: np.ndarray | None, finger_depth_m: float, min_px: int,
                  collide: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of an object a gripper coming down on it can reach, and what its plates can hit.

    Returns ``(band, collide_band)`` (H x W bool each) or ``None`` (use the whole mask).

    Decision (beyond the paper, whose objects were flat): the plates come down
    along the support's normal and reach ``finger_depth_m`` below the object's
    top, so only that band can be gripped, and only things higher than the
    finger tips can hit a plate. The object's top is the 95th percentile of its
    pixels' heights above the support (robust to a few flying pixels); the band
    is its pixels higher than ``top - finger_depth_m``, plus its pixels of
    invalid depth (unknown: kept, as segmentation kept them). An upright box
    seen obliquely shows its side: the band is its top face and the side's top
    strip, not the whole side. ``collide_band``: the band plus the pixels of
    ``collide`` (all objects) outside ``mask`` that are not below the band's
    floor -- a neighbour lower than the finger tips is passed over. ``None``
    when there are no heights, when the band is the whole object (a flat one)
    or has fewer than ``min_px`` pixels.
    """
    if height_m is None:
        return None
    hv = height_m[mask]
    ok = np.isfinite(hv)
    if np.count_nonzero(ok) < 10:
        return None
    floor = np.float32(np.percentile(hv[ok], 95) - finger_depth_m)
    if not np.any(hv[ok] <= floor):
        return None
    band = mask & ~(height_m <= floor)  # NaN compares False: invalid depth stays
    if np.count_nonzero(band) < min_px:
        return None
    if collide is None or collide is mask:
        return band, band
    return band, (collide & ~mask & ~(height_m <= floor)) | band


def reachable_top_pixels(shape: tuple[int, int], flat: np.ndarray, hv: np.ndarray, finger_depth_m: float,
                         min_px: int) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`reachable_top` of one object alone (nothing else to collide with), from its pixels' heights.

    ``flat``: the object's row-major pixel indices in an image of ``shape``;
    ``hv``: their heights (NaN = invalid depth). Returns ``(band, band_flat)``
    (H x W bool and its pixel indices) or ``None``, with the same rules as
    :func:`reachable_top`, at the cost of the object's pixels, not the frame's.
    """
    ok = hv[hv == hv]
    if ok.size < 10:
        return None
    if float(np.fmax.reduce(ok)) - float(np.fmin.reduce(ok)) <= finger_depth_m:
        return None  # flat: nothing can lie below the floor (the cheap common case)
    k = 0.95 * (ok.size - 1)  # np.percentile's linear 95th percentile, by partition
    k0 = int(k)
    k1 = min(k0 + 1, ok.size - 1)
    p = np.partition(ok, (k0, k1))
    floor = np.float32(float(p[k0]) + (k - k0) * (float(p[k1]) - float(p[k0])) - finger_depth_m)
    below = hv <= floor  # NaN compares False: invalid depth stays
    if not below.any():
        return None
    band_flat = flat[~below]
    if band_flat.size < min_px:
        return None
    band = np.zeros(shape[0] * shape[1], bool)
    band[band_flat] = True
    return band.reshape(shape), band_flat
