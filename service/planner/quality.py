"""Pose-error-robust grasp quality S(R) (paper Eq. 23-24).

Reading chosen (ALGORITHM.md "Observed"): *contacts on the outline*.
    The rectangle is split along its width into thirds S1 | S2 | S3. For each
    of N = ``params.n_pairs`` random lines across the rectangle -- a random
    offset along the plates over the whole plate length, jittered for pose
    error by a random rotation of up to +-``ANGLE_JITTER_RAD`` and a shift
    along the opening of up to +-``SHIFT_FRACTION`` of the width -- the two
    plates close from the rectangle's short sides; p1 is the first object
    pixel the S1 plate meets and p2 the first the S3 plate meets, each
    searched from its short side through its third *and on to the centre
    line* (S1 or S3 plus the outer half of S2): a Gaussian's mean on a
    curved part (an arc of the tape ring) sits off the part's midline, so one
    outline falls in S2 although the grasp is good. Each contact's
    normal is the outward normal of the mask outline there (away from the
    centroid of the object pixels in a 7x7 window, see ``objectview``),
    lifted to 3-D by Eq. 1 at the contact's depth and made perpendicular to
    the approach axis ``up`` (the support-plane normal, else the optical
    axis): the sides of an object seen from above are not visible, so the
    outline is the only evidence of their normals. p1, p2 go to 3-D by Eq. 1
    with the organised depth at the contact pixel (replaced by the
    rectangle's object depth where it is invalid or more than
    ``DEPTH_TOLERANCE_M`` away -- edge pixels mix object and table).
    ``s = max(0, -n1.d) * max(0, n2.d)`` with d the unit vector p1 -> p2
    (Eq. 23, cosines signed so a normal facing away from its plate scores 0).

Why: read literally (random object pixels of S1 and S3, normals of the
    organised cloud) the normals of a top-down view face the camera, the
    contact line is horizontal, and S(R) stays near 0.25-0.55 for boxes and
    cylinders, so the 0.7 threshold of Eq. 25 would never pass. The plates
    touch an object where they first meet it, i.e. on its outline, and that
    is what the antipodal score of Eq. 23 is about.

A pair scores 0 when a plate finds no object pixel before the centre line
    (the rectangle is off the object), when the plate's first
    sample is already on the object (it lands on it), or when the normal is
    undefined. So S(R) of an ideal antipodal pair is 1 and an off-centre
    rectangle scores low.

Normals are cheap: the outline-normal field of an object is one separable
    7x7 filter over its bounding box (computed once per object, tens of
    microseconds), then two look-ups per contact. Open3D's full-frame
    ``estimate_normals`` (radius 1 cm, 30 neighbours) on the 640x480 cloud
    took ~1 s on the (shared, loaded) development machine, and at our contact
    pixels its normals lie within a median ~13 degrees of the optical axis:
    they face the camera, which is why the literal reading fails
    (``python -m service.bench`` measures both).
"""

from __future__ import annotations

import math

import numpy as np

from .objectview import NORMAL_RADIUS_PX, ObjectView
from .types import CameraIntrinsics, GraspRectangle

__all__ = ["ANGLE_JITTER_RAD", "SHIFT_FRACTION", "NORMAL_RADIUS_PX", "DEPTH_TOLERANCE_M",
           "antipodal_score", "find_contacts", "quality", "QualityDetail"]

ANGLE_JITTER_RAD = math.radians(5.0)
SHIFT_FRACTION = 0.05
DEPTH_TOLERANCE_M = 0.01
MAX_STEPS = 32  # samples per half-line: 1 px steps up to a 64 px wide rectangle, coarser beyond (the 7x7 normal window spans the step)

def antipodal_score(p1: np.ndarray, p2: np.ndarray, n1: np.ndarray, n2: np.ndarray) -> np.ndarray:
    """Eq. 23 for arrays of pairs (..., 3): ``max(0, -n1.d) * max(0, n2.d)``, d = unit(p2 - p1), n outward unit normals."""
    d = np.asarray(p2, float) - p1
    nd2 = (d * d).sum(axis=-1)
    c1 = -(n1 * d).sum(axis=-1)
    c2 = (n2 * d).sum(axis=-1)
    ok = nd2 > 0
    return np.where(ok, np.maximum(c1, 0.0) * np.maximum(c2, 0.0) / np.where(ok, nd2, 1.0), 0.0)


_STEPS: dict[int, np.ndarray] = {}


def _steps(n: int) -> np.ndarray:
    """1 .. 0 in ``n`` equal steps (cached)."""
    a = _STEPS.get(n)
    if a is None:
        a = _STEPS[n] = np.linspace(1.0, 0.0, n)
    return a


def find_contacts(rect: GraspRectangle, view: ObjectView, rng: np.random.Generator, n_pairs: int,
                  angle_jitter_rad: float = ANGLE_JITTER_RAD, shift_fraction: float = SHIFT_FRACTION):
    """Where the plates first meet the object along ``n_pairs`` jittered lines.

    Returns (c1, c2, ok): integer pixel (u, v) arrays (n, 2) of the S1-side and
    S3-side contacts and a flag per line (both contacts found before the
    centre line, neither plate's first sample already on the object).
    """
    w, h = rect.width_px, rect.height_px
    n = n_pairs
    jit = rng.random((3, n))
    a = rect.angle_rad + (2.0 * jit[0] - 1.0) * angle_jitter_rad
    t = (jit[1] - 0.5) * h
    sh = (2.0 * jit[2] - 1.0) * (shift_fraction * w)
    (ou, ov), (pu, pv) = rect.opening_dir, rect.plate_dir
    cu = rect.center_px[0] + t * pu + sh * ou
    cv = rect.center_px[1] + t * pv + sh * ov
    nstep = max(2, min(int(math.ceil(w / 2.0)), MAX_STEPS) + 1)
    s = _steps(nstep) * (w / 2)  # from the short side inward to the centre line
    ca, sa = np.cos(a), np.sin(a)
    # rows 0..n-1: the S1 plate (moving +opening); rows n..2n-1: the S3 plate
    su = np.concatenate([-ca, ca])
    sv = np.concatenate([-sa, sa])
    u = np.concatenate([cu, cu])[:, None] + su[:, None] * s[None, :]
    v = np.concatenate([cv, cv])[:, None] + sv[:, None] * s[None, :]
    fi = view.flat_index(u, v)
    m = view.mask_flat[fi]
    first = m.argmax(axis=1)
    rows = np.arange(2 * n)
    hit = m[rows, first] & (first > 0)
    f = fi[rows, first]
    cv_i, cu_i = np.divmod(f, view.w)
    c1 = np.stack([cu_i[:n], cv_i[:n]], axis=1)
    c2 = np.stack([cu_i[n:], cv_i[n:]], axis=1)
    return c1, c2, hit[:n] & hit[n:]


class QualityDetail:
    """Per-pair intermediate values (for tests and the overlay)."""

    __slots__ = ("c1", "c2", "ok", "scores")

    def __init__(self, c1, c2, ok, scores):
        self.c1, self.c2, self.ok, self.scores = c1, c2, ok, scores


def quality(rect: GraspRectangle, view: ObjectView, intr: CameraIntrinsics, rng: np.random.Generator,
            n_pairs: int, ref_depth_m: float, up: np.ndarray | None = None,
            angle_jitter_rad: float = ANGLE_JITTER_RAD, shift_fraction: float = SHIFT_FRACTION,
            detail: bool = False):
    """S(R) of Eq. 24 in the outline-contact reading (module doc). Returns S, or (S, QualityDetail)."""
    c1, c2, ok = find_contacts(rect, view, rng, n_pairs, angle_jitter_rad, shift_fraction)
    scores = np.zeros(n_pairs)
    idx = np.flatnonzero(ok)
    k = idx.size
    if k:
        iu = np.concatenate([c1[idx, 0], c2[idx, 0]])
        iv = np.concatenate([c1[idx, 1], c2[idx, 1]])
        nu, nv, nok = view.outline_normals(iu, iv)
        d = view.depth_flat[iv * view.w + iu].astype(np.float64)
        bad = ~(np.abs(d - ref_depth_m) <= DEPTH_TOLERANCE_M)  # NaN -> bad
        d[bad] = ref_depth_m
        px = d * (iu - intr.cx) * (1.0 / intr.fx)
        py = d * (iv - intr.cy) * (1.0 / intr.fy)
        # outline normal lifted to 3-D (Eq. 1 at equal depth), then made perpendicular to `up`
        nx = nu * (1.0 / intr.fx)
        ny = nv * (1.0 / intr.fy)
        if up is not None:
            ux, uy, uz = (float(c) for c in up)
            dot = nx * ux + ny * uy
            nx = nx - dot * ux
            ny = ny - dot * uy
            nz = -dot * uz
        else:
            nz = np.zeros_like(nx)
        nn = np.sqrt(nx * nx + ny * ny + nz * nz)
        nok &= nn > 1e-12
        inv = 1.0 / np.where(nok, nn, 1.0)
        nx, ny, nz = nx * inv, ny * inv, nz * inv
        # Eq. 23 with d = p2 - p1: cos a1 cos a2 = (-n1.d)(n2.d) / |d|^2
        dx, dy, dz = px[k:] - px[:k], py[k:] - py[:k], d[k:] - d[:k]
        cos1 = -(nx[:k] * dx + ny[:k] * dy + nz[:k] * dz)
        cos2 = nx[k:] * dx + ny[k:] * dy + nz[k:] * dz
        nd2 = dx * dx + dy * dy + dz * dz
        good = nok[:k] & nok[k:] & (nd2 > 0)
        sc = np.maximum(cos1, 0.0) * np.maximum(cos2, 0.0) / np.where(good, nd2, 1.0)
        scores[idx] = np.where(good, sc, 0.0)
    S = float(scores.mean())
    if detail:
        return S, QualityDetail(c1, c2, ok, scores)
    return S
