"""Single-frame table segmentation: the objects standing on the dominant support plane.

Decision (the paper always had a background frame; this is ours, for a robot that
never saw the empty table and for the Cornell / Jacquard frames): the support is the
dominant plane near the image centre (:func:`~.plane.fit_plane`) with a degree-4 height
correction for bowed depth; objects are what stands on it, or differs strongly from its
colour, inside the convex hull of the table; components along the table's edge, cut by
the image border or of implausible size are refused. See docs/decisions.md, "Segmentation".
"""

from __future__ import annotations

import cv2
import numpy as np

from .._cache import BoundedCache
from ..types import CameraIntrinsics, PlannerParams, RGBDFrame
from ._scratch import Scratch, scratch
from .components import Segmentation, _cc, _from_stats
from .plane import RansacSpec, fit_plane

__all__ = ["segment_plane", "fit_support_plane"]

_ONES13 = np.ones((1, 3), np.float32)

# the support's fit: ~2500 samples, 128 hypotheses drawn with params.seed, float32 votes
SUPPORT_FIT = RansacSpec(samples=2500, hypotheses=128, score_dtype=np.float32)
_FLAT_RING_TABLE = 0.6  # share of the ring that must be table around a flat component
_RAISED_FRAC = 0.05  # a component with fewer pixels than this share above the height bar is flat


def _plane_tuple(plane: np.ndarray) -> tuple[float, float, float, float]:
    """(a, b, c, d) of a fitted plane as Python floats, as :class:`Segmentation` keeps it."""
    a, b, c, d = (float(x) for x in plane)
    return a, b, c, d


_SURF_DEG = 4  # degree of the support surface's height correction polynomial in (u, v)


def _poly_terms(deg: int = _SURF_DEG) -> list[tuple[int, int]]:
    return [(i, j) for i in range(deg + 1) for j in range(deg + 1 - i)]


def _poly_basis(u: np.ndarray, v: np.ndarray, w: int, h: int) -> np.ndarray:
    x = (u - w / 2) / w
    y = (v - h / 2) / h
    return np.stack([x**i * y**j for i, j in _poly_terms()], axis=-1)


_BASES: BoundedCache = BoundedCache(16)  # keyed by image size and sample grid


def _grid_basis(h: int, w: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """:func:`_poly_basis` at every pixel of a sample grid, row-major as :func:`~.plane.sample_grid`'s samples
    (read-only, cached: the same floats as computing it for the valid samples alone)."""
    key = _grid_key(h, w, rows, cols)
    b = _BASES.get(key)
    if b is None:
        uu, vv = np.meshgrid(cols.astype(np.float64), rows.astype(np.float64))
        b = _poly_basis(uu.ravel(), vv.ravel(), w, h)
        b.setflags(write=False)
        _BASES[key] = b
    return b


def _median(x: np.ndarray) -> float:
    """``np.median`` of a 1-D array without NaN, the same value in ``x``'s dtype, by one partition."""
    n = x.size
    k = n // 2
    if n % 2:
        return float(np.partition(x, k)[k])
    p = np.partition(x, (k - 1, k))
    return float((p[k - 1] + p[k]) / 2)


def fit_support_plane(z: np.ndarray, valid: np.ndarray, intr: CameraIntrinsics, seed: int = 0):
    """RANSAC plane + smooth height correction of the support surface.

    Returns ``(plane (4,), coef, sigma_m, samples)`` or ``None``. ``plane`` is
    :func:`~.plane.fit_plane`'s with :data:`SUPPORT_FIT` (``samples``: its grid); ``coef`` a degree-4 polynomial in
    normalised (u, v) of the residual height, fitted by iteratively re-weighted
    least squares with a band shrinking to 3 robust sigmas: real depth maps are
    not flat (the Cornell board bows by 1-4 cm; Kinect v1 depth has a like radial
    distortion) and a flat plane would stand half the table above itself.
    """
    fit = fit_plane(z, intr, SUPPORT_FIT, seed, valid)
    if fit is None:
        return None
    s = fit.samples
    h, w = z.shape
    pts, wgt, tol = s.points_m, s.weights, fit.tol_m
    plane = np.array(fit.plane)
    basis = _grid_basis(h, w, s.rows_px, s.cols_px)
    if pts.shape[0] < basis.shape[0]:  # the grid's valid samples only
        basis = basis[s.valid.ravel()]
    r = pts @ plane[:3] + plane[3]
    inl = np.abs(r) < 2 * tol
    coef = np.zeros(basis.shape[1])
    sigma = tol / 3
    ridge = 1e-6 * np.eye(basis.shape[1])
    for _ in range(6):
        if np.count_nonzero(inl) < 3 * basis.shape[1]:
            break
        bi = basis[inl]
        bw = bi * wgt[inl][:, None]
        coef = np.linalg.solve(bw.T @ bi + ridge, bw.T @ r[inl])
        r2 = r - basis @ coef
        sigma = max(1.4826 * _median(np.abs(r2[inl])), 0.0003)
        nxt = np.abs(r2) < max(3 * sigma, 0.0015)
        if np.array_equal(nxt, inl):  # a fixed point: the remaining rounds would repeat this one exactly
            break
        inl = nxt
    return plane, coef, sigma, s


_CENTRE_WEIGHTS: BoundedCache = BoundedCache(16)  # keyed by image size and sample grid


def _grid_key(h: int, w: int, rows: np.ndarray, cols: np.ndarray) -> tuple[int, ...]:
    return (h, w, rows.size, cols.size, int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1]))


def _grid_centre_weights(h: int, w: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Centre weights of a sample grid's pixels (len(rows) x len(cols); read-only, cached)."""
    key = _grid_key(h, w, rows, cols)
    cw = _CENTRE_WEIGHTS.get(key)
    if cw is None:
        uu, vv = np.meshgrid(cols, rows)
        cw = np.exp(-0.5 * (((uu - w / 2) / (0.3 * w)) ** 2 + ((vv - h / 2) / (0.3 * h)) ** 2))
        cw.setflags(write=False)
        _CENTRE_WEIGHTS[key] = cw
    return cw


def _support_heights(
    z: np.ndarray, intr: CameraIntrinsics, plane: np.ndarray, coef: np.ndarray, scr: Scratch
) -> np.ndarray:
    """Height of every pixel above the fitted support surface, metres (float32, a new array).

    ``h = z (A u + B v + C) + d`` minus the correction polynomial, one term in u at a time
    (its products in a scratch array).
    """
    h, w = z.shape
    a, b, c, d = (float(x) for x in plane)
    ru = (a / intr.fx) * (np.arange(w, dtype=np.float32) - np.float32(intr.cx))
    rv = (b / intr.fy) * (np.arange(h, dtype=np.float32) - np.float32(intr.cy)) + np.float32(c)
    tmp = scr.array("heights", (h, w), np.float32)
    np.add(ru.astype(np.float32)[None, :], rv.astype(np.float32)[:, None], out=tmp)  # the ray term, in float32
    out = np.multiply(z, tmp)
    out += np.float32(d)
    x = (np.arange(w, dtype=np.float64) - w / 2) / w
    y = (np.arange(h, dtype=np.float64) - h / 2) / h
    terms = _poly_terms()
    for i in range(_SURF_DEG + 1):
        col = np.asarray(sum(c * y**j for (ii, j), c in zip(terms, coef) if ii == i), np.float32)  # (H,)
        if i == 0:  # x**0 = 1: the product is the column itself
            out -= col[:, None]
            continue
        np.multiply((x**i).astype(np.float32)[None, :], col[:, None], out=tmp)
        out -= tmp
    return out


def _odd(k: float) -> int:
    k = max(3, int(round(k)))
    return k if k % 2 else k + 1


def _labels(m: np.ndarray) -> tuple[int, np.ndarray]:
    """8-connected component labels without stats (16-bit; 32-bit past 65535 components), as :func:`_cc`'s."""
    try:
        return cv2.connectedComponents(m, connectivity=8, ltype=cv2.CV_16U)
    except cv2.error:
        return cv2.connectedComponents(m, connectivity=8, ltype=cv2.CV_32S)


def _object_pixels(
    scr: Scratch,
    rgb: np.ndarray,
    valid: np.ndarray,
    invalid: np.ndarray,
    hgt: np.ndarray,
    col: np.ndarray,
    ct: float,
    ib: float,
    chroma_b: np.ndarray,
    cht: float,
    hi: float,
    lo: float,
    sigma: float,
) -> np.ndarray:
    """The object test of :func:`_segment_plane` per pixel (bool, a scratch array of ``valid``'s shape).

    ``col``: the table's colour (RGB/255), ``ct`` the colour distance that is unlike it; ``ib``,
    ``chroma_b``: its brightness and chromaticity, ``cht`` the chromaticity distance of another hue;
    ``hi``/``lo``: the height bars (m). Colour distances are taken in 0..255 units with OpenCV
    (numpy's reductions over a last axis of 3 are ~10x slower), in scratch arrays.
    """
    h, w = valid.shape
    rgbf = scr.array("rgbf", (h, w, 3), np.float32)
    np.copyto(rgbf, rgb, casting="unsafe")
    c3 = scr.array("colour3", (h, w, 3), np.float32)
    c1 = scr.array("colour1", (h, w), np.float32)
    c255 = (col * 255).astype(np.float32)
    # a per-channel scalar (cv2's stubs take only arrays for src2)
    dcol = cv2.subtract(rgbf, (float(c255[0]), float(c255[1]), float(c255[2]), 0.0), dst=c3)  # type: ignore[call-overload]
    dcol = cv2.multiply(dcol, dcol, dst=dcol)
    cdist2 = cv2.transform(dcol, _ONES13, dst=c1)
    odd_colour = np.greater(cdist2, np.float32((ct * 255) ** 2), out=scr.array("odd", (h, w), bool))
    inten = cv2.transform(rgbf, _ONES13, dst=scr.array("inten", (h, w), np.float32))  # r + g + b
    # ||rgb / I - chroma_b||^2 > cht^2  <=>  ||rgb - chroma_b I||^2 > cht^2 I^2
    e = cv2.transform(rgbf, (np.eye(3) - chroma_b[:, None] * np.ones((1, 3))).astype(np.float32), dst=c3)
    e = cv2.multiply(e, e, dst=e)
    chd2 = cv2.transform(e, _ONES13, dst=c1)
    lim = np.multiply(inten, np.float32(cht * cht), out=scr.array("limit", (h, w), np.float32))
    lim *= inten
    obj = np.greater(chd2, lim, out=scr.array("object", (h, w), bool))
    t = scr.array("test", (h, w), bool)
    obj &= np.greater(inten, np.float32(0.06 * 255), out=t)
    obj |= np.less(inten, np.float32(0.45 * ib * 255), out=t)  # strong
    floor_ok = np.greater(hgt, np.float32(-3 * sigma - 0.002), out=t)  # not a hole / the floor beyond
    floor_ok |= invalid
    obj &= floor_ok
    odd_h = np.greater(hgt, lo, out=t)
    odd_h &= valid
    odd_h |= invalid
    odd_h &= odd_colour
    obj |= odd_h
    high = np.greater(hgt, hi, out=t)
    high &= valid
    obj |= high
    return obj


_PLANE_WORK_PX = 640  # the no-background way runs on a grid decimated to about this many px across


def segment_plane(frame: RGBDFrame, intr: CameraIntrinsics, params: PlannerParams) -> Segmentation:
    """Objects standing on the dominant support plane of a single RGB-D frame.

    Runs on a decimated copy (step = round(max(W, H) / 640): 1 for 640x480, 2 for
    1024x1024; each step x step block sampled at its centre pixel) with the
    intrinsics scaled to match; the labels come back at full size by
    nearest-neighbour (edges exact to ``step // 2`` px, no systematic shift).
    Step 1 is kept for VGA so that 2-3 px thin parts (glasses' temples, pens)
    survive the clean-up. Sizes in pixels (``params.min_object_px``) stay in
    full-resolution pixels.
    """
    step = max(1, int(round(max(frame.width, frame.height) / _PLANE_WORK_PX)))
    off = step // 2  # sample each block at its centre: no systematic shift of the upsampled labels
    rgb = np.ascontiguousarray(frame.rgb[off::step, off::step])
    z = np.ascontiguousarray(frame.depth_m[off::step, off::step])
    hs, ws = z.shape
    if step > 1:
        intr = CameraIntrinsics(
            fx=intr.fx / step,
            fy=intr.fy / step,
            cx=(intr.cx - off) / step,
            cy=(intr.cy - off) / step,
            width=ws,
            height=hs,
        )
    with scratch() as scr:
        return _segment_plane(rgb, z, intr, params, step, (frame.height, frame.width), scr)


def _segment_plane(
    rgb: np.ndarray,
    z: np.ndarray,
    intr: CameraIntrinsics,
    params: PlannerParams,
    step: int,
    full_hw: tuple[int, int],
    scr: Scratch,
) -> Segmentation:
    """:func:`segment_plane` on the (decimated) grid; ``full_hw``: the frame's size; ``scr``: its scratch arrays.

    The table is the plane component holding most centre-weighted sample inliers, filled to
    its convex hull. Object pixels inside it: higher than max(6 mm, 4 sigma); or higher than
    max(2 mm, 1.5 sigma), or of invalid depth, with a colour unlike the table's; or a strong
    colour cue (darker than 45 % of the table's brightness, or another hue) not below the
    table. After an opening and a closing, a component is refused when the image border cuts
    it along more than half its longest side, when more than 15 % of it lies near the hull's
    edge, when less than 30 % of a ring around it is table (60 % for a flat one), or when its
    size is implausible (sqrt(area) outside 8 mm .. 0.8 m).
    """
    h, w = z.shape
    valid = scr.array("valid", (h, w), bool)
    invalid = scr.array("invalid", (h, w), bool)
    np.isfinite(z, out=valid)
    valid &= np.greater(z, 0, out=invalid)
    np.logical_not(valid, out=invalid)
    zc = scr.array("depth", (h, w), np.float32)
    np.copyto(zc, z)
    np.copyto(zc, np.float32(0), where=invalid)
    fit = fit_support_plane(zc, valid, intr, params.seed)
    if fit is None:
        return Segmentation(
            np.zeros(full_hw, np.int32),
            (),
            "plane",
            None,
            "no support plane found: too little valid depth, or no plane facing the camera",
        )
    plane, coef, sigma, samples = fit
    plane4 = _plane_tuple(plane)
    vs, us, ok = samples.rows_px, samples.cols_px, samples.valid
    hgt = _support_heights(zc, intr, plane, coef, scr)
    band = max(3 * sigma, 0.0015)
    k = _odd(3 * full_hw[1] / 640 / step)  # 3 full-res px at 640 wide, >= 3 grid px
    # a 3x3 cross on a decimated grid (a square would erase 2-3 px thin parts), squares otherwise
    kern = cv2.getStructuringElement(cv2.MORPH_CROSS if step > 1 and k == 3 else cv2.MORPH_RECT, (k, k))
    # |h| < band, in one pass: inRange is inclusive, so its bounds are the float32 just inside +-band
    inside = float(np.nextafter(np.float32(band), np.float32(0)))
    on_plane = cv2.bitwise_and(cv2.inRange(hgt, -inside, inside), valid.view(np.uint8))
    n, lab = _labels(cv2.morphologyEx(on_plane, cv2.MORPH_OPEN, kern))
    if n < 2:
        return Segmentation(np.zeros(full_hw, np.int32), (), "plane", plane4, "the support plane has no extent")
    # the table: the plane component holding most centre-weighted grid inliers
    gl = lab[np.ix_(vs, us)]
    cw = _grid_centre_weights(h, w, vs, us)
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
    col = np.array([_median(samp[:, i]) for i in range(3)], np.float32)  # = np.median(samp, axis=0)
    spread = _median(np.linalg.norm(samp - col, axis=1)) * 1.4826
    ct = max(0.12, 4 * spread)
    # strong colour cue, robust to shading: much darker than the table, or another hue
    ib = float(col.sum())
    chroma_b = col / max(ib, 1e-6)
    cs = samp / np.maximum(samp.sum(axis=1, keepdims=True), 1e-6)
    cspread = _median(np.linalg.norm(cs - chroma_b, axis=1)) * 1.4826
    cht = max(0.05, 5 * cspread)
    hi = max(0.006, 4 * sigma)
    lo = max(0.002, 1.5 * sigma)
    # object pixels exist only inside the table's region: the tests run over its bounding box
    x0, y0, bw, bh = cv2.boundingRect(region)
    box = (slice(y0, y0 + bh), slice(x0, x0 + bw))
    obj = _object_pixels(scr, rgb[box], valid[box], invalid[box], hgt[box], col, ct, ib, chroma_b, cht, hi, lo, sigma)
    in_region = np.zeros((h, w), np.uint8)
    in_region[box] = cv2.bitwise_and(obj.view(np.uint8), region[box])
    m = cv2.morphologyEx(in_region, cv2.MORPH_OPEN, kern)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, kern)
    ke = _odd(0.02 * max(w, h))
    inner = cv2.erode(
        region, cv2.getStructuringElement(cv2.MORPH_RECT, (ke, ke)), borderType=cv2.BORDER_CONSTANT, borderValue=0
    )
    ring_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (ke, ke))
    zmed = _median(z[np.ix_(vs, us)][ok])
    f = 0.5 * (intr.fx + intr.fy)

    refused: dict[str, int] = {}

    def refuse(why: str) -> bool:
        refused[why] = refused.get(why, 0) + 1
        return False

    def keep(i, st, lab_):
        x0, y0, bw, bh, area = (int(v) for v in st)
        comp = lab_[y0 : y0 + bh, x0 : x0 + bw] == i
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
        if np.count_nonzero(inner[y0 : y0 + bh, x0 : x0 + bw][comp]) < 0.85 * area:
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
                hv = hgt[y0 : y0 + bh, x0 : x0 + bw][comp & valid[y0 : y0 + bh, x0 : x0 + bw]]
                if np.count_nonzero(hv > hi) < _RAISED_FRAC * area:
                    return refuse("a flat patch at the table's edge")
        size_m = np.sqrt(area) * zmed / f
        if not 0.008 <= size_m <= 0.8:
            return refuse("implausible size for a graspable object")
        return True

    n, lab, stats = _cc(m)
    seg = _from_stats(
        n,
        lab,
        stats,
        step,
        params.min_object_px,
        params.max_objects,
        "plane",
        plane4,
        "nothing stands on the support plane",
        keep,
        full_hw,
    )
    if refused and not seg.object_masks:
        why = ", ".join(f"{k} ({v})" for k, v in refused.items())
        seg = Segmentation(seg.labels, (), "plane", seg.support_plane, f"{seg.message}; component(s) refused: {why}")
    # hgt is not used below: NaN where depth is invalid, in place
    hfull: np.ndarray = hgt
    np.copyto(hfull, np.float32(np.nan), where=invalid)
    if step > 1:
        hfull = cv2.resize(hfull, (w * step, h * step), interpolation=cv2.INTER_NEAREST)[: full_hw[0], : full_hw[1]]
        if hfull.shape != full_hw:
            hfull = np.pad(hfull, ((0, full_hw[0] - hfull.shape[0]), (0, full_hw[1] - hfull.shape[1])), mode="edge")
    return Segmentation(seg.labels, seg.object_masks, "plane", seg.support_plane, seg.message, hfull)
