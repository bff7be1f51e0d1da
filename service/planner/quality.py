"""Pose-error-robust grasp quality S(R) (paper Eq. 23-24), with contacts on the outline.

Reading chosen (ALGORITHM.md "Observed"): along N = ``params.n_pairs`` lines
across the rectangle, jittered for pose error (a rotation of up to
+-``ANGLE_JITTER_RAD``, a shift of up to +-``SHIFT_FRACTION`` of the width) and
drawn as a Latin hypercube, the plates close from the short sides; p1 and p2 are
the first object pixels they meet before the centre line, and each normal is the
outward normal of the mask outline there. Both go to 3-D in the plane through the
object's top parallel to the support (without a support: Eq. 1 at the contact's
depth). ``s = max(0, -n1.d) * max(0, n2.d)``, d = unit(p2 - p1) (Eq. 23); a line
with a missing contact, or whose plate starts on the object, scores 0. The same
contacts give the opening the object needs (``quality_batch(..., spans=True)``): the
widest contact-to-contact distance of the lines that found both, plus one sample
step. See docs/decisions.md, "Grasp quality S(R)".
"""

from __future__ import annotations

import math

import numpy as np

from ._cache import BoundedCache
from .objectview import NORMAL_RADIUS_PX, ObjectView
from .types import CameraIntrinsics, GraspRectangle

__all__ = [
    "ANGLE_JITTER_RAD",
    "SHIFT_FRACTION",
    "NORMAL_RADIUS_PX",
    "DEPTH_TOLERANCE_M",
    "antipodal_score",
    "find_contacts",
    "find_contacts_batch",
    "quality",
    "quality_batch",
    "QualityDetail",
]

ANGLE_JITTER_RAD = math.radians(5.0)
SHIFT_FRACTION = 0.05
DEPTH_TOLERANCE_M = 0.01
_REMAP_MAX_ROWS = 32767  # cv2.remap's limit on a map's rows (SHRT_MAX)
MAX_STEPS = 32  # samples per half-line: 1 px steps up to a 64 px wide rectangle, coarser beyond (the 7x7 normal window spans the step)


def antipodal_score(p1: np.ndarray, p2: np.ndarray, n1: np.ndarray, n2: np.ndarray) -> np.ndarray:
    """Eq. 23 for arrays of pairs (..., 3): ``max(0, -n1.d) * max(0, n2.d)``, d = unit(p2 - p1), n outward unit normals."""
    d = np.asarray(p2, float) - p1
    nd2 = (d * d).sum(axis=-1)
    c1 = -(n1 * d).sum(axis=-1)
    c2 = (n2 * d).sum(axis=-1)
    ok = nd2 > 0
    return np.where(ok, np.maximum(c1, 0.0) * np.maximum(c2, 0.0) / np.where(ok, nd2, 1.0), 0.0)


_STEPS: BoundedCache[int, np.ndarray] = BoundedCache(64)
_STRATA: BoundedCache[int, np.ndarray] = BoundedCache(64)


def _strata(n: int) -> np.ndarray:
    """(3, n) stratum indices of the line angle, the offset along the plates and the shift (cached).

    A Latin hypercube with fixed strides: line j has offset stratum j, angle
    stratum (a j) mod n and shift stratum (b j) mod n, a and b the first
    integers above n/3 and n/2 coprime to n, so each dimension's n strata are
    used once each and the three are not aligned.
    """
    a = _STRATA.get(n)
    if a is None:
        j = np.arange(n)

        def stride(x):
            x = max(1, int(x))
            while math.gcd(x, n) != 1:
                x += 1
            return x

        a = _STRATA[n] = np.stack([(stride(n / 3 + 1) * j) % n, j, (stride(n / 2 + 1) * j) % n]).astype(np.float64)
    return a


def _steps(n: int) -> np.ndarray:
    """1 .. 0 in ``n`` equal steps, float32 (cached)."""
    a = _STEPS.get(n)
    if a is None:
        a = _STEPS[n] = np.linspace(1.0, 0.0, n).astype(np.float32)
    return a


def _n_steps(width_px: float) -> int:
    """Samples on a half-line of a rectangle ``width_px`` wide, its short side and centre line included."""
    return max(2, min(int(math.ceil(width_px / 2.0)), MAX_STEPS) + 1)


def _steps_matrix(widths: list[float]) -> np.ndarray:
    """Per rectangle, the samples from its short side to its centre line (1 .. 0 times w/2, float32).

    Rows shorter than the longest are padded with 0 (the centre line again),
    so a padded sample reads the same pixel as the row's last real sample and
    the first hit of every row is unchanged.
    """
    nsteps = [_n_steps(w) for w in widths]
    out = np.zeros((len(widths), max(nsteps)), np.float32)
    for i, (w, ns) in enumerate(zip(widths, nsteps)):
        np.multiply(_steps(ns), np.float32(w / 2), out=out[i, :ns])
    return out


def find_contacts(
    rect: GraspRectangle,
    view: ObjectView,
    rng: np.random.Generator,
    n_pairs: int,
    angle_jitter_rad: float = ANGLE_JITTER_RAD,
    shift_fraction: float = SHIFT_FRACTION,
):
    """Where the plates first meet the object along ``n_pairs`` jittered lines.

    Returns (c1, c2, ok): integer pixel (u, v) arrays (n, 2) of the S1-side and
    S3-side contacts and a flag per line (both contacts found before the
    centre line, neither plate's first sample already on the object).
    """
    c1, c2, ok = find_contacts_batch([rect], view, rng, n_pairs, angle_jitter_rad, shift_fraction)
    return c1[0], c2[0], ok[0]


def find_contacts_batch(
    rects,
    view: ObjectView,
    rng: np.random.Generator,
    n_pairs: int,
    angle_jitter_rad: float = ANGLE_JITTER_RAD,
    shift_fraction: float = SHIFT_FRACTION,
):
    """:func:`find_contacts` for several rectangles of one object at once: (c1, c2, ok) of shapes (R, n, 2), (R, n).

    The random draws are those of calling :func:`find_contacts` on each
    rectangle in turn (one ``rng.random((3, n))`` per rectangle, in order).
    The samples of every line are looked up with one nearest-pixel
    ``cv2.remap`` (float32 coordinates rounded half to even, clipped into the
    image: a point beyond the image reads the border pixel).
    """
    import cv2

    nr, n = len(rects), n_pairs
    jit = rng.random((nr, 3, n))
    if n > 1:  # stratified draws (module doc): u -> (stratum + u) / n, one stratum per line in each dimension
        jit += _strata(n)
        jit *= 1.0 / n
    ang = np.array([r.angle_rad for r in rects])[:, None]
    wid = [r.width_px for r in rects]
    hei = np.array([r.height_px for r in rects])[:, None]
    # complex image coordinates z = u + i v: opening direction e^{i angle}, plate direction i e^{i angle}
    cen = np.array([complex(*r.center_px) for r in rects])[:, None]
    jit[:, 0] *= 2.0 * angle_jitter_rad
    jit[:, 0] += ang - angle_jitter_rad  # jittered line angle
    dirs = np.exp(1j * jit[:, 0])  # (R, n) unit direction of each line
    off = (2.0 * shift_fraction) * np.array(wid)[:, None] * (jit[:, 2] - 0.5) + 1j * ((jit[:, 1] - 0.5) * hei)
    z0 = cen + np.exp(1j * ang) * off  # (R, n) line centres: shift along the opening, offset along the plates
    steps = _steps_matrix(wid)  # (R, L), from the short side (w/2) to the centre line (0)
    L = steps.shape[1]
    sd = dirs.astype(np.complex64)[:, :, None] * steps[:, None, :]  # (R, n, L)
    z0 = z0.astype(np.complex64)[:, :, None]
    pts = np.empty((nr, 2, n, L), np.complex64)
    np.subtract(z0, sd, out=pts[:, 0])  # the S1 plate: from -w/2 towards the centre (moving +opening)
    np.add(z0, sd, out=pts[:, 1])  # the S3 plate: from +w/2 towards the centre
    uv = pts.view(np.float32).reshape(nr * 2 * n, L, 2)  # interleaved (u, v): a CV_32FC2 map
    if uv.shape[0] < _REMAP_MAX_ROWS:
        m = cv2.remap(view.mask_u8, uv, None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE).view(np.bool_)
    else:  # cv2.remap takes maps of fewer than 2^15 rows: look the lines up in blocks (same pixels)
        m = np.concatenate(
            [
                cv2.remap(
                    view.mask_u8,
                    uv[i : i + _REMAP_MAX_ROWS - 1],
                    None,
                    cv2.INTER_NEAREST,
                    borderMode=cv2.BORDER_REPLICATE,
                ).view(np.bool_)
                for i in range(0, uv.shape[0], _REMAP_MAX_ROWS - 1)
            ]
        )
    first = m.argmax(axis=1)  # the first object sample, or 0 when there is none
    hit = first > 0  # found, and not already on the object at the plate's first sample
    c = np.rint(uv[np.arange(m.shape[0]), first])  # the pixel remap read: rounded half to even, clipped into the image
    np.maximum(c, 0.0, out=c)
    np.minimum(c, view.wh_max, out=c)
    c = c.astype(np.intp).reshape(nr, 2, n, 2)
    hit = hit.reshape(nr, 2, n)
    return c[:, 0], c[:, 1], hit[:, 0] & hit[:, 1]


class QualityDetail:
    """Per-pair intermediate values (for tests and the overlay)."""

    __slots__ = ("c1", "c2", "ok", "scores")

    def __init__(self, c1, c2, ok, scores):
        self.c1, self.c2, self.ok, self.scores = c1, c2, ok, scores


def quality(
    rect: GraspRectangle,
    view: ObjectView,
    intr: CameraIntrinsics,
    rng: np.random.Generator,
    n_pairs: int,
    ref_depth_m: float,
    up: np.ndarray | None = None,
    angle_jitter_rad: float = ANGLE_JITTER_RAD,
    shift_fraction: float = SHIFT_FRACTION,
    detail: bool = False,
):
    """S(R) of Eq. 24 in the outline-contact reading (module doc).

    Parameters
    ----------
    rect : GraspRectangle
        The rectangle, in pixels.
    view : ObjectView
        The object's mask, depth and outline normals.
    intr : CameraIntrinsics
        The camera's intrinsics.
    rng : numpy.random.Generator
        Source of the line draws (one ``rng.random((3, n_pairs))``).
    n_pairs : int
        N of Eq. 24, the number of lines.
    ref_depth_m : float
        The object's depth at the rectangle, metres.
    up : ndarray of shape (3,) or None, default None
        The support's unit normal (camera frame); None: no support plane.
    angle_jitter_rad, shift_fraction : float
        The pose-error jitter of each line.
    detail : bool, default False
        Also return the per-line values.

    Returns
    -------
    float or (float, QualityDetail)
        S(R), the mean of Eq. 23 over the lines; with ``detail`` also the contacts and scores.
    """
    out = quality_batch([rect], view, intr, rng, n_pairs, [ref_depth_m], up, angle_jitter_rad, shift_fraction, detail)
    if detail:
        S, det = out
        return S[0], QualityDetail(det.c1[0], det.c2[0], det.ok[0], det.scores[0])
    return out[0]


def quality_batch(
    rects,
    view: ObjectView,
    intr: CameraIntrinsics,
    rng: np.random.Generator,
    n_pairs: int,
    ref_depths_m,
    up: np.ndarray | None = None,
    angle_jitter_rad: float = ANGLE_JITTER_RAD,
    shift_fraction: float = SHIFT_FRACTION,
    detail: bool = False,
    spans: bool = False,
):
    """S(R) of several rectangles of one object: a list of floats (and a batched QualityDetail when ``detail``).

    Equal to calling :func:`quality` on each rectangle in turn with the same
    ``rng`` (same draws, same order); vectorised over all pairs at once. With
    ``spans`` (and not ``detail``) it returns ``(S, spans_m)``: per rectangle the
    object's span between the plates, the largest distance between the two
    contacts of the lines that found both (in the grasp plane with a support,
    else between their Eq. 1 points) plus one sample step at the rectangle's
    depth (a contact is the first object sample, up to a step inside the
    outline); NaN when no line found both.
    """
    c1, c2, ok, scores, dist = _score_lines(
        rects, view, intr, rng, n_pairs, ref_depths_m, up, angle_jitter_rad, shift_fraction
    )
    S = scores.mean(axis=1).tolist()
    if detail:
        return S, QualityDetail(c1, c2, ok, scores)
    if spans:
        return S, [_span(r, d[k], float(z), intr) for r, d, k, z in zip(rects, dist, ok, ref_depths_m)]
    return S


def _span(rect: GraspRectangle, dist_m: np.ndarray, depth_m: float, intr: CameraIntrinsics) -> float:
    """The largest contact distance of one rectangle's lines plus one sample step (metres); NaN with none."""
    if not dist_m.size:
        return float("nan")
    step_px = rect.width_px / 2 / (_n_steps(rect.width_px) - 1)
    m_per_px = depth_m * math.hypot(math.cos(rect.angle_rad) / intr.fx, math.sin(rect.angle_rad) / intr.fy)
    return float(dist_m.max()) + step_px * m_per_px


def _score_lines(
    rects, view: ObjectView, intr: CameraIntrinsics, rng, n_pairs, ref_depths_m, up, angle_jitter_rad, shift_fraction
):
    """Contacts, Eq. 23 and the contact distance (m; 0 where a line found no pair) of every line: (c1, c2, ok, scores, dist)."""
    nr, n = len(rects), n_pairs
    c1, c2, ok = find_contacts_batch(rects, view, rng, n, angle_jitter_rad, shift_fraction)
    scores = np.zeros((nr, n))
    dist = np.zeros((nr, n))
    idx = np.flatnonzero(ok)  # into the flattened (R, n)
    k = idx.size
    if k:
        cc = np.concatenate([c1.reshape(-1, 2)[idx], c2.reshape(-1, 2)[idx]])  # (2k, 2) integer (u, v): S1 then S3
        iu, iv = cc[:, 0], cc[:, 1]
        gx, gy = view.outline_gradient(iu, iv)  # minus the outward outline normal, unnormalised
        if up is None:
            sc, nd2 = _scores_camera(cc, gx, gy, view, intr, np.asarray(ref_depths_m, np.float64)[idx // n], k)
        else:
            sc, nd2 = _scores_plane(
                cc, gx, gy, rects, intr, np.asarray(ref_depths_m, np.float64), idx // n, k, np.asarray(up, np.float64)
            )
        scores.reshape(-1)[idx] = sc
        dist.reshape(-1)[idx] = np.sqrt(nd2)
    return c1, c2, ok, scores, dist


def _eq23(c1n, c2n, nn, nd2, k):
    """Eq. 23 from unnormalised dot products: max(0, -n1.dd) max(0, n2.dd) / (|n1| |n2| |dd|^2); 0 where undefined."""
    den = nn[:k] * nn[k:]
    np.sqrt(den, out=den)
    den *= nd2
    num = np.minimum(c1n, 0.0)
    num *= np.maximum(c2n, 0.0)
    np.negative(num, out=num)
    return np.divide(num, den, out=np.zeros(k), where=den > 1e-300)


def _scores_camera(cc, gx, gy, view: ObjectView, intr: CameraIntrinsics, ref, k):
    """Eq. 23 with no support plane: contacts by Eq. 1 at their depth, normals in the image plane."""
    iu, iv = cc[:, 0], cc[:, 1]
    ref = np.concatenate([ref, ref])
    d = view.depth_flat[iv * view.w + iu]
    d = np.where(np.abs(d - ref) <= DEPTH_TOLERANCE_M, d, ref)  # NaN / edge pixels -> the rectangle's depth
    nx = gx * (-1.0 / intr.fx)  # outline normal lifted to 3-D (Eq. 1 at equal depth)
    ny = gy * (-1.0 / intr.fy)
    px = d * ((iu - intr.cx) * (1.0 / intr.fx))
    py = d * ((iv - intr.cy) * (1.0 / intr.fy))
    dx = px[k:] - px[:k]
    dy = py[k:] - py[:k]
    dz = d[k:] - d[:k]
    c1n = nx[:k] * dx + ny[:k] * dy
    c2n = nx[k:] * dx + ny[k:] * dy
    nd2 = dx * dx + dy * dy + dz * dz
    return _eq23(c1n, c2n, nx * nx + ny * ny, nd2, k), nd2


def _scores_plane(cc, gx, gy, rects, intr: CameraIntrinsics, ref_depths, rid, k, up):
    """Eq. 23 on the plane through the object's top parallel to the support (module doc).

    ``rid``: the rectangle of each of the k pairs; ``up``: the support's unit normal.

    Worked in 2-D coordinates of that plane (speed only: the same numbers as
    the 3-D form to rounding, checked in tests/service/planner/test_quality.py). With
    an orthonormal basis (e1, e2) of the plane and A = [e1; e2; up] K^-1, a
    pixel (u, v) with (p, q, w) = A (u, v, 1) meets the plane ``up . X = c``
    at plane coordinates c (p / w, q / w) (w = up . ray; the contact lies in
    front of the camera when c w > 0). The outline's normal there is the
    image normal carried by the inverse transpose of that map's Jacobian
    c / w J', J' = [[A00 - x A20, A01 - x A21], [A10 - y A20, A11 - y A21]]
    at (x, y) = (p / w, q / w), whose determinant is det(A) / w, and
    det(A) = 1 / (fx fy) > 0 (the basis is right-handed): so
    ``n ~ adj(J')^T (-g) w``, outward, and perpendicular in the plane to the
    lifted outline tangent, as ``up x t`` of the 3-D form. Eq. 23
    is invariant to the normals' lengths and to the scale of d, but not to
    its sign, which is c's.
    """
    ux, uy, uz = (float(c) for c in up)
    # e1: the camera x (or y) axis made orthogonal to up; e2 = up x e1
    if abs(ux) < 0.9:
        ax, ay, az = 1.0 - ux * ux, -ux * uy, -ux * uz
    else:
        ax, ay, az = -uy * ux, 1.0 - uy * uy, -uy * uz
    na = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / na, ay / na, az / na
    bx, by, bz = uy * az - uz * ay, uz * ax - ux * az, ux * ay - uy * ax
    ifx, ify = 1.0 / intr.fx, 1.0 / intr.fy
    ox_, oy_ = -intr.cx * ifx, -intr.cy * ify
    A = np.array(
        [[ex * ifx, ey * ify, ex * ox_ + ey * oy_ + ez] for ex, ey, ez in ((ax, ay, az), (bx, by, bz), (ux, uy, uz))]
    )
    pqw = np.dot(A[:, :2], cc.T.astype(np.float64))  # (3, 2k)
    pqw += A[:, 2:]
    p, q, w = pqw
    cen = np.array([r.center_px for r in rects], np.float64)
    # c of the plane up . X = c through each rectangle's centre ray at its object depth, per pair
    cst = ((((cen[:, 0] - intr.cx) * ifx) * ux + ((cen[:, 1] - intr.cy) * ify) * uy + uz) * ref_depths)[rid]
    c2 = np.concatenate([cst, cst])
    okr = (c2 * w > 0.0) & (np.abs(w) > 1e-9)  # the contact's ray meets the plane in front of the camera
    iw = np.divide(1.0, w, out=np.zeros_like(w), where=okr)
    x = p * iw
    y = q * iw
    (a00, a01, _), (a10, a11, _), (a20, a21, _) = A.tolist()
    j00, j01 = a00 - a20 * x, a01 - a21 * x
    j10, j11 = a10 - a20 * y, a11 - a21 * y
    nx = (j10 * gy - j11 * gx) * w  # adj(J')^T (-g), times w: the outward in-plane normal
    ny = (j01 * gx - j00 * gy) * w
    nn = np.where(okr, nx * nx + ny * ny, 0.0)
    dx = (x[k:] - x[:k]) * cst
    dy = (y[k:] - y[:k]) * cst
    c1n = nx[:k] * dx + ny[:k] * dy
    c2n = nx[k:] * dx + ny[k:] * dy
    nd2 = dx * dx + dy * dy
    nd2 = np.where(okr[:k] & okr[k:], nd2, 0.0)  # a contact whose ray misses the plane: no distance
    return _eq23(c1n, c2n, nn, nd2, k), nd2
