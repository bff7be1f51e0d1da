"""Background subtraction (Eq. 2-3) and the empty table seen in the background frame.

Decision: ``P_O = {(u,v) : ||w o (I(u,v) - B(u,v))||_2 > s}`` with ``I = [R, G, B, D]``,
colour scaled to [0, 1] and weighed per channel, depth as ``clip((D_B - D) / depth_scale_m,
0, 1)`` (only closer than the empty table counts; invalid depth in either frame adds 0),
run on a 2x2-decimated grid for frames larger than 320x240 as a uint8 fixed-point chain,
cleaned by a 3x3 opening and closing. The table is the background depth's plane
(:func:`fit_table_plane`), cached per background object with its decimated copy, and
gives heights above it on demand (:class:`SupportModel`). See docs/decisions.md,
"Segmentation".
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import cv2
import numpy as np

from .._cache import BoundedCache
from ..types import CameraIntrinsics, PlannerInputError, PlannerParams, RGBDFrame
from .components import Segmentation, _cc, _objects_on_grid
from .plane import RansacSpec, fit_plane

__all__ = ["SupportModel", "background_support", "fit_table_plane", "segment_background"]

_KERNEL3 = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))
_Q = 100  # fixed-point unit: a pixel is object when the scaled squared distance exceeds _Q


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
        s2 = params.seg_threshold**2
        lc = np.clip(np.round((params.weight_color * x) ** 2 / s2 * _Q), 0, 255).astype(np.uint8)
        ld = np.clip(np.round((params.weight_depth * x) ** 2 / s2 * _Q), 0, 255).astype(np.uint8)
        _LUT_CACHE[key] = (lc, ld)
    return _LUT_CACHE[key]


def _nearest(rgb: np.ndarray, depth: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(rgb, depth) resized to ``size`` = (width, height) by nearest neighbour (cv2.resize, faster than a
    strided copy; at a whole-number ratio it picks every ratio-th pixel from the first)."""
    return (
        cv2.resize(np.ascontiguousarray(rgb), size, interpolation=cv2.INTER_NEAREST),
        cv2.resize(np.ascontiguousarray(depth), size, interpolation=cv2.INTER_NEAREST),
    )


def _decimate(fr: RGBDFrame, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-neighbour decimation of the whole frame."""
    if step == 1:
        return np.ascontiguousarray(fr.rgb), np.ascontiguousarray(fr.depth_m)
    return _nearest(fr.rgb, fr.depth_m, ((fr.width + step - 1) // step, (fr.height + step - 1) // step))


def _decimate_crop(fr: RGBDFrame, step: int, y0: int, y1: int, x0: int, x1: int) -> tuple[np.ndarray, np.ndarray]:
    """The decimated grid of ``fr`` over grid rows y0:y1 and columns x0:x1 only (a size that is a multiple of
    ``step``: the same pixels as :func:`_decimate`'s)."""
    return _nearest(
        fr.rgb[y0 * step : y1 * step, x0 * step : x1 * step],
        fr.depth_m[y0 * step : y1 * step, x0 * step : x1 * step],
        (x1 - x0, y1 - y0),
    )


def _valid(d: np.ndarray) -> np.ndarray:
    """0/255 where the depth is valid (> 0; NaN compares false)."""
    return cv2.compare(d, 0.0, cv2.CMP_GT)  # type: ignore[call-overload]  # stubs: src2 must be an array


# A robot plans many frames against one background: its decimated copy is kept per
# RGBDFrame object (weakly, dropped with the frame). The frame is treated as immutable.
_BG_CACHE: weakref.WeakKeyDictionary[RGBDFrame, tuple] = weakref.WeakKeyDictionary()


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
    seen once per frame do not. A bowed table (Kinect v1 depth) is not modelled here: the heights only
    decide what the fingers reach (``reachable_top``), to a few millimetres.
    """

    plane: tuple[float, float, float, float]
    ray_u: np.ndarray
    ray_v: np.ndarray

    def heights(self, depth_m: np.ndarray, flat: np.ndarray | None = None) -> np.ndarray:
        """Heights above the table (m, float32), NaN where depth is invalid: of the whole frame (H x W),
        or of the pixels ``flat`` (row-major indices)."""
        if flat is None:
            return self.heights_box(depth_m, (0, depth_m.shape[0], 0, depth_m.shape[1]))
        v, u = np.divmod(flat, depth_m.shape[1])
        z = depth_m.reshape(-1)[flat]
        h = self.ray_u[u]
        h += self.ray_v[v]
        h *= z
        h += np.float32(self.plane[3])
        h[~(z > 0)] = np.nan
        return h

    def heights_box(self, depth_m: np.ndarray, box: tuple[int, int, int, int], step: int = 1) -> np.ndarray:
        """:meth:`heights` of the pixels of ``box`` (y0, y1, x0, x1), half-open, as a (y1 - y0) x (x1 - x0) array;
        with ``step`` > 1 of every step-th row and column from (y0, x0) only (the same values there)."""
        y0, y1, x0, x1 = box
        z = depth_m[y0:y1:step, x0:x1:step]
        h = self.ray_u[None, x0:x1:step] + self.ray_v[y0:y1:step, None]
        h *= z
        h += np.float32(self.plane[3])
        h[~(z > 0)] = np.nan
        return h


_SUPPORT_CACHE: weakref.WeakKeyDictionary[RGBDFrame, dict] = weakref.WeakKeyDictionary()


def background_support(bg: RGBDFrame, intr: CameraIntrinsics, step: int = 1) -> SupportModel | None:
    """The table of an empty-table background frame (:class:`SupportModel`), or None when no plane fits.

    The plane is :func:`fit_table_plane`'s on the background's depth. Cached per
    background frame object (weakly, like its decimated copy) and intrinsics;
    a service decodes a new background object per request, so the fit itself
    must be cheap too (the benchmark reuses its background objects, so there it
    hits the cache). With ``step`` > 1 the plane is fitted on the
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


# the empty table's fit: ~600 samples, 48 hypotheses, float64 votes, fixed seed
TABLE_FIT = RansacSpec(samples=600, hypotheses=48, score_dtype=np.float64)


def fit_table_plane(z: np.ndarray, intr: CameraIntrinsics) -> tuple[float, float, float, float] | None:
    """The dominant plane of an empty-table depth frame: (a, b, c, d), unit normal toward the camera, or None.

    :func:`~.plane.fit_plane` with :data:`TABLE_FIT` and seed 0 (deterministic). No bow
    correction: the heights it gives only decide what the fingers reach.
    """
    fit = fit_plane(z, intr, TABLE_FIT)
    return None if fit is None else fit.plane


def _eq3_raw(
    rgb: np.ndarray, d: np.ndarray, brgb: np.ndarray, bd: np.ndarray, bvalid: np.ndarray, params: PlannerParams
) -> np.ndarray:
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
    return cv2.compare(total, _Q, cv2.CMP_GT)  # type: ignore[call-overload]  # stubs: src2 must be an array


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


def _background_crop(
    bg: RGBDFrame, step: int, y0: int, y1: int, x0: int, x1: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rgb, depth, valid) of the background's decimated grid over rows y0:y1, columns x0:x1 (grid px):
    a slice of its cached grid when there is one, else decimated from the frame over the crop only."""
    hit = _cached_grid(bg, step)
    if hit is not None:
        rgb_g, d_g, valid_g = hit
        return rgb_g[y0:y1, x0:x1], d_g[y0:y1, x0:x1], valid_g[y0:y1, x0:x1]
    rgb, d = _decimate_crop(bg, step, y0, y1, x0, x1)
    return rgb, d, _valid(d)


_BG_EVEN: weakref.WeakKeyDictionary[RGBDFrame, tuple] = weakref.WeakKeyDictionary()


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
    isolated pixels, which almost never make a run of 3, so the box is the objects'. Needs the frame's
    size to be a multiple of ``2 step`` (the decimations then pick exactly those pixels); the caller checks.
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
    m[: max(ya - _ROI_KEEP - y0, 0)] = 0
    m[yb + _ROI_KEEP + 1 - y0 :] = 0
    m[:, : max(xa - _ROI_KEEP - x0, 0)] = 0
    m[:, xb + _ROI_KEEP + 1 - x0 :] = 0
    return m, (y0, x0)


def segment_background(
    frame: RGBDFrame, intrinsics: CameraIntrinsics, params: PlannerParams, background: RGBDFrame
) -> Segmentation:
    """The objects of ``frame`` that differ from the empty-table ``background`` (Eq. 3), with the table's
    :class:`SupportModel`."""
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
        n, lab, stats = _cc(m[by : by + bh + 1, bx : bx + bw + 1])
    else:
        n, lab, stats = 1, np.zeros((1, 1), np.uint16), np.zeros((1, 5), np.int32)
    sup = background_support(background, intrinsics, step)
    return _objects_on_grid(
        n,
        lab,
        stats,
        step,
        params.min_object_px,
        params.max_objects,
        None if sup is None else sup.plane,
        sup,
        "nothing differs from the background frame (Eq. 3 found no object pixels)",
        (frame.height, frame.width),
        (by + oy, bx + ox),
        grid_shape,
    )
