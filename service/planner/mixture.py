"""Gaussian mixtures of an object's 2-D shape (paper Eq. 5-20).

Points
    :func:`sample_points` draws ``n`` *distinct* pixels of the object mask
    uniformly (without replacement; ``n = params.n_points``, 400 by default;
    all pixels when the object has fewer) and adds uniform sub-pixel jitter in
    [-0.5, 0.5) px, so the data are continuous and a covariance can never
    collapse onto one row. Coordinates are ``(u, v)`` in pixels.
    Distinct pixels because with replacement a 1,500-pixel object (the
    Cornell glasses, a pen) repeats ~12 % of its 400 draws, which weighs those
    pixels twice and makes the fit vary more from seed to seed. Measured over
    16 seeds on the real frames (no other change): Cornell 91.0 % vs 90.75 %
    mean image-wise accuracy, Jacquard 89.4 % vs 87.0 %; ~7 us more per object.

Fits
    * K = 1: closed form (Eq. 19-20), no iteration.
    * K >= 2: standard EM (Eq. 9-12) or fuzzy EM (Eq. 13-18), both in the log
      domain: ``log(w_i p_i(x_t))`` is computed directly and normalised with a
      log-sum-exp, so nothing underflows. (Speed only: for standard EM and
      m = 2, whose updates need only the ratios ``e_i / sum_j e_j``, the
      exponentials are taken unshifted whenever every point's sum is above
      1e-200, which saves two array passes per iteration; an iteration where
      a point lies so far from every component that its sum underflows is
      redone shifted by the column maximum. The same fits to rounding: 290
      plans of synthetic and Cornell frames gave the same K, iterations and
      grasps to 1e-7.)

Decisions where the paper is silent (ALGORITHM.md "Open"):
    * Fuzziness ``m`` = ``params.fuzziness`` = 2, the customary fuzzy
      c-means exponent. The fuzzy membership is Eq. 14 rewritten as a softmax
      of ``log(w_i p_i) / (m - 1)`` (equal to Eq. 15, checked in the tests);
      the updates weigh points by ``u_it^m``. As m -> 1 the membership
      becomes the hard (k-means-like) assignment; at m = 2 the membership is
      the standard EM posterior and the updates weigh points by its square.
      Measured (``python -m service.bench`` points, 50 fits each, mean EM
      iterations, standard vs m = 2 / 1.5 / 1.25): bar K=2 13.4 vs 12.0 /
      10.2 / 6.8; T K=2 8.8 vs 8.3 / 8.9 / 9.2; ring K=3 18.4 vs 12.7 / 12.4
      / 11.5; ring K=2 26.9 vs 13.7 / 14.1 / 12.1. m = 2 is the only value
      tried that needs fewer iterations than standard EM on all four (the
      paper's claim), and it planned the real frames as well or better
      (Cornell 217 vs 218 correct of 250 frame x seed runs, Jacquard 101 vs
      98 of 115; m = 1.5 was the earlier default).
    * Initialisation: seeded k-means++ (D^2 sampling) picks K centres from the
      points, refined by at most 3 Lloyd (k-means) steps; the hard
      assignment to the nearest centre gives the initial weights, means and
      covariances (as scikit-learn's default ``init_params="kmeans"``). The
      same init is used by both variants.
    * Convergence: stop when the change of the mean log-likelihood per point
      (of the plain mixture density, computed in every E-step anyway) is below
      ``tol`` -- the same test as scikit-learn's ``GaussianMixture(tol=...)``,
      so iteration counts compare like for like -- or after ``max_iters``.
    * Regularisation: ``reg_px2`` (default 0.25 px^2) is added to the
      diagonal of every covariance after each M-step.
    * Speed: the points are centred and scaled once; the E-step is one
      ``(K, 6) @ (6, n)`` product of quadratic-form coefficients with the
      feature rows ``[1, x, y, x^2, xy, y^2]`` and the M-step is one
      ``(K, n) @ (n, 6)`` product giving every sufficient statistic. 2x2
      inverses and determinants are closed form, in Python floats (K is
      small). For the default m = 2 the fuzzy weights are the squared
      posterior, ``(e / sum e)^2``, and for m = 1.5 they need no log/exp either:
      with ``e = exp(log(w_i p_i) - max_j)`` (each column's largest is 1),
      ``u = e^2 / sum e^2`` and ``u^m = e^3 / (sum e^2)^1.5`` -- the same
      numbers as the log-domain softmax to rounding (other m: log domain).
      Both fast paths are checked against the log domain in the tests.
      K = 1 inside the planner reuses the prepared features' moments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .types import PlannerInputError

__all__ = [
    "Mixture",
    "sample_points",
    "sample_points_flat",
    "fit_single",
    "fit_em",
    "fit_fuzzy_em",
    "fit_mixture",
    "prepare",
    "log_weighted_densities",
    "fuzzy_memberships",
    "mean_log_likelihood",
    "DEFAULT_REG_PX2",
]

DEFAULT_REG_PX2 = 0.25
_LLOYD_ITERS = 3
_LOG_2PI = math.log(2.0 * math.pi)
_UNSHIFTED_MIN = 1e-200  # smallest column sum of the unshifted densities used as they are (see _run_em)


@dataclass(frozen=True, eq=False)
class Mixture:
    """A fitted 2-D Gaussian mixture in pixel coordinates.

    ``weights`` (K,), ``means_px`` (K, 2) as (u, v), ``covariances_px2``
    (K, 2, 2). ``iterations``: EM iterations (0 for the closed form).
    ``log_likelihood``: mean log-likelihood per point at the end.
    ``variant``: ``"closed_form"``, ``"standard"`` or ``"fuzzy"``.
    """

    weights: np.ndarray
    means_px: np.ndarray
    covariances_px2: np.ndarray
    iterations: int
    converged: bool
    log_likelihood: float
    variant: str

    @property
    def k(self) -> int:
        return int(self.weights.shape[0])


def sample_points(mask: np.ndarray, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """``n_points`` jittered (u, v) samples of the True pixels of ``mask`` (see module doc)."""
    if not isinstance(mask, np.ndarray) or mask.ndim != 2:
        raise PlannerInputError("mask", "must be a 2-D boolean array")
    return sample_points_flat(np.flatnonzero(mask), mask.shape[1], n_points, rng)


def sample_points_flat(flat: np.ndarray, width: int, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """As :func:`sample_points`, from the flat (row-major) indices of the object's pixels in an image ``width`` wide."""
    if flat.size == 0:
        raise PlannerInputError("mask", "the object has no pixels")
    if flat.size > n_points:
        flat = flat[rng.choice(flat.size, n_points, replace=False)]  # distinct pixels (module doc)
    v, u = np.divmod(flat, width)
    pts = np.empty((flat.size, 2))
    pts[:, 0] = u
    pts[:, 1] = v
    pts += rng.random(pts.shape) - 0.5
    return pts


def _check_points(points: np.ndarray, k: int) -> None:
    if not isinstance(points, np.ndarray) or points.ndim != 2 or points.shape[1] != 2:
        raise PlannerInputError("points", f"must be an n×2 array of (u, v), got {getattr(points, 'shape', None)}")
    if points.shape[0] < max(2, k):
        raise PlannerInputError("points", f"need at least {max(2, k)} points for K={k}, got {points.shape[0]}")
    if not np.all(np.isfinite(points)):
        raise PlannerInputError("points", "contain NaN or inf")


def fit_single(points: np.ndarray, reg_px2: float = DEFAULT_REG_PX2, features=None) -> Mixture:
    """K = 1 in closed form (Eq. 19-20): mean and (biased, 1/n) covariance, plus ``reg_px2`` on the diagonal.

    ``features`` (from :func:`prepare`): reuse its centred, scaled second moments instead of recomputing them.
    """
    if features is None:
        _check_points(points, 1)
        mu = points.mean(axis=0)
        d = points - mu
        s = (d.T @ d) / points.shape[0]
        sxx, sxy, syy = float(s[0, 0]), float(s[0, 1]), float(s[1, 1])
    else:
        mu = features.centre
        m3, m4, m5 = (np.add.reduce(features.f[3:6], 1) * (features.scale * features.scale / features.f.shape[1])).tolist()
        sxx, sxy, syy = m3, m4, m5
    a, b, c = sxx + reg_px2, sxy, syy + reg_px2
    det = a * c - b * b
    tr = (c * sxx - 2 * b * sxy + a * syy) / det  # trace(cov^-1 s)
    ll = -_LOG_2PI - 0.5 * math.log(det) - 0.5 * tr
    return Mixture(np.ones(1), np.array([[float(mu[0]), float(mu[1])]]), np.array([[[a, b], [b, c]]]), 0, True,
                   float(ll), "closed_form")


def mean_log_likelihood(points: np.ndarray, mixture: Mixture) -> float:
    """Mean of ``log p(x_t | Theta)`` (Eq. 5, 8) by the textbook formula."""
    lw = log_weighted_densities(points, mixture.weights, mixture.means_px, mixture.covariances_px2)
    mx = lw.max(axis=0)
    return float(np.mean(mx + np.log(np.exp(lw - mx).sum(axis=0))))


def log_weighted_densities(points: np.ndarray, weights: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """``log(w_i p_i(x_t))`` (Eq. 6), shape (K, n), by the textbook formula (used for checks and the overlay)."""
    out = np.empty((weights.shape[0], points.shape[0]))
    for i in range(weights.shape[0]):
        d = points - means[i]
        inv = np.linalg.inv(covs[i])
        maha = np.einsum("ni,ij,nj->n", d, inv, d)
        out[i] = math.log(weights[i]) - 0.5 * maha - 0.5 * math.log(np.linalg.det(covs[i])) - _LOG_2PI
    return out


def fuzzy_memberships(log_wp: np.ndarray, m: float) -> np.ndarray:
    """Eq. 15 in the log domain: ``u_it = softmax_i(log(w_i p_i) / (m - 1))``; shape (K, n)."""
    a = log_wp / (m - 1.0)
    a = a - a.max(axis=0)
    e = np.exp(a)
    return e / e.sum(axis=0)


def _kmeanspp_init(feats: "_Features", k: int, rng: np.random.Generator) -> np.ndarray:
    """Seeded k-means++ centres refined by Lloyd steps -> one-hot assignment (K, n).

    Squared distances to all centres are one product ``(K, 6) @ (6, n)`` of
    rows ``[|c|^2, -2cx, -2cy, 1, 0, 1]`` with the feature rows. The nearest
    centre is taken as ``d == min(d)`` (a (K, n) comparison, several times
    cheaper than ``argmin`` over axis 0); an exact tie -- measure zero for
    jittered points -- would count a point in both clusters.
    """
    z, f = feats.z, feats.f
    n = z.shape[0]
    c0 = z[rng.integers(n)].tolist()
    draws = rng.random(k)
    # E-step-like rows [|c|^2, -2cx, -2cy, 1, 0, 1] of the centres, as Python lists (K is small)
    q = [[c0[0] * c0[0] + c0[1] * c0[1], -2.0 * c0[0], -2.0 * c0[1], 1.0, 0.0, 1.0]]
    d2 = np.dot(q[0], f)
    for j in range(1, k):
        np.maximum(d2, 0.0, out=d2)
        cs = np.cumsum(d2)
        idx = min(int(np.searchsorted(cs, draws[j] * cs[-1])), n - 1)
        cj = z[idx].tolist()
        q.append([cj[0] * cj[0] + cj[1] * cj[1], -2.0 * cj[0], -2.0 * cj[1], 1.0, 0.0, 1.0])
        if j + 1 < k:
            np.minimum(d2, np.dot(q[j], f), out=d2)
    ft3 = feats.ft3
    prev = None
    for _ in range(_LLOYD_ITERS + 1):
        d = np.dot(q, f)
        r = (d <= np.minimum.reduce(d, 0)).astype(np.float64)
        st = np.dot(r, ft3).tolist()
        if st == prev:  # same assignment as the previous pass (same sums): converged
            break
        prev = st
        for j in range(k):
            cnt = st[j][0]
            if cnt > 0:
                cx, cy = st[j][1] / cnt, st[j][2] / cnt
                q[j] = [cx * cx + cy * cy, -2.0 * cx, -2.0 * cy, 1.0, 0.0, 1.0]
    return r


def prepare(points: np.ndarray):
    """Check the points once and precompute their features, to pass as ``features=`` to fits of several K."""
    _check_points(points, 1)
    return _Features(points)


class _Features:
    """Centred/scaled points and their quadratic feature rows (6, n)."""

    def __init__(self, points: np.ndarray):
        n = points.shape[0]
        self.centre = np.add.reduce(points, axis=0) / n  # = points.mean(axis=0)
        z = points - self.centre
        self.scale = float(np.sqrt(np.add.reduce(z * z, axis=None) / n / 2.0)) or 1.0
        z /= self.scale
        self.z = z
        f = np.empty((6, n))
        f[0] = 1.0
        f[1:3] = z.T
        np.multiply(f[1], f[1], out=f[3])
        np.multiply(f[1], f[2], out=f[4])
        np.multiply(f[2], f[2], out=f[5])
        self.f = f
        self.ft = np.ascontiguousarray(f.T)
        self.ft3 = np.ascontiguousarray(self.ft[:, :3])


def _components(rows: list, reg: float) -> list:
    """(w, mx, my, a, b, c) per component from the rows (K x 6, Python floats) of the sufficient statistics.

    Pure-Python floats: for K <= ~8 this is several times faster than numpy on
    (K,)-sized arrays. ``a, b, c`` are the covariance entries (xx, xy, yy),
    regularised.
    """
    total = 0.0
    for r in rows:
        total += r[0] if r[0] > 1e-12 else 1e-12
    comps = []
    for r in rows:
        nk = r[0] if r[0] > 1e-12 else 1e-12
        inv = 1.0 / nk
        mx = r[1] * inv
        my = r[2] * inv
        a = r[3] * inv - mx * mx
        b = r[4] * inv - mx * my
        c = r[5] * inv - my * my
        comps.append((nk / total, mx, my, (a if a > 0.0 else 0.0) + reg, b, (c if c > 0.0 else 0.0) + reg))
    return comps


def _qrows_from_stats(rows: list, reg: float) -> np.ndarray:
    """E-step rows q_i (K, 6) with ``q_i . [1,x,y,x^2,xy,y^2] = log(w_i p_i(x))`` straight from the sufficient
    statistics: :func:`_components` and a closed-form 2x2 inverse (the EM inner step)."""
    log = math.log
    q = []
    for w, mx, my, a, b, c in _components(rows, reg):
        det = a * c - b * b
        if det < 1e-300:
            det = 1e-300
        inv = 1.0 / det
        p00 = c * inv
        p01 = -b * inv
        p11 = a * inv
        g0 = p00 * mx + p01 * my
        g1 = p01 * mx + p11 * my
        q.append((log(w) - _LOG_2PI - 0.5 * log(det) - 0.5 * (g0 * mx + g1 * my), g0, g1, -0.5 * p00, -p01, -0.5 * p11))
    return np.array(q)


def _run_em(points, k, rng, tol, max_iters, reg_px2, fuzzy_m: float | None, features=None) -> Mixture:
    if features is None:
        _check_points(points, k)
        feats = _Features(points)
    else:  # precomputed by prepare(), which checked the points
        feats = features
        if points.shape[0] < max(2, k):
            _check_points(points, k)
    reg = reg_px2 / (feats.scale * feats.scale)
    r = _kmeanspp_init(feats, k, rng)
    ft = feats.ft
    rows = np.dot(r, ft).tolist()
    q = _qrows_from_stats(rows, reg)
    f = feats.f
    prev = -np.inf
    inv_m1 = 0.0 if fuzzy_m is None else 1.0 / (fuzzy_m - 1.0)
    inv_n = 1.0 / points.shape[0]
    converged = False
    it = 0
    ll = -np.inf
    fast15 = fuzzy_m == 1.5
    fast2 = fuzzy_m == 2.0
    inplace = fuzzy_m is None or fast15 or fast2  # the general fuzzy path needs lw after the exp
    ratios = fuzzy_m is None or fast2  # the updates need only e_i / sum_j e_j: no shift by the column max
    dot, exp, log, add, amax, amin = np.dot, np.exp, np.log, np.add.reduce, np.maximum.reduce, np.minimum.reduce
    while it < max_iters:
        lw = dot(q, f)  # (K, n) = log(w_i p_i(x_t))
        shift = not ratios
        if ratios:
            e = exp(lw, out=lw)
            s = add(e, 0)
            if amin(s) > _UNSHIFTED_MIN:
                ll = add(log(s)) * inv_n
            else:  # a point far from every component: its densities underflow, so shift by the column max
                lw = dot(q, f)
                shift = True
        if shift:
            mx = amax(lw, 0)
            lw -= mx
            e = exp(lw, out=lw) if inplace else exp(lw)  # in (0, 1], the largest of each column is 1
            s = add(e, 0)  # >= 1
            ll = (add(log(s)) + add(mx)) * inv_n
        if abs(ll - prev) < tol:
            converged = True
            break
        prev = ll
        if fuzzy_m is None:
            e *= 1.0 / s  # posterior p(i | x_t), Eq. 9
            wts = e
        elif fast2:
            # m = 2: u = e / sum_j e_j (Eq. 15 with 1 / (m - 1) = 1: the posterior), u^m = (e / s)^2
            e *= 1.0 / s
            wts = e
            wts *= e
        elif fast15:
            # m = 1.5: u = e^2 / sum_j e_j^2 (Eq. 15), u^m = e^3 / (sum_j e_j^2)^1.5 -- no log/exp needed,
            # and no underflow trouble: each column's largest e is 1, so the sum is >= 1
            wts = e * e
            s2 = add(wts, 0)
            wts *= e
            wts *= s2 ** -1.5
        else:
            # Eq. 15 in the log domain: log u = a - log(sum_j exp a_j), a = (log w_i p_i - max) / (m - 1)
            la = lw * inv_m1
            la -= np.log(np.exp(la).sum(axis=0))
            la *= fuzzy_m
            wts = np.exp(la, out=la)  # Eq. 16-18 weights u_it^m
        rows = dot(wts, ft).tolist()
        q = _qrows_from_stats(rows, reg)
        it += 1
    ll = float(ll)
    comps = _components(rows, reg)
    s = feats.scale
    s2 = s * s
    c0, c1 = float(feats.centre[0]), float(feats.centre[1])
    w = np.array([cp[0] for cp in comps])
    means = np.array([(cp[1] * s + c0, cp[2] * s + c1) for cp in comps])
    covs = np.array([((cp[3] * s2, cp[4] * s2), (cp[4] * s2, cp[5] * s2)) for cp in comps])
    ll_px = ll - 2.0 * math.log(s)  # density in px units
    return Mixture(w, means, covs, it, converged, ll_px, "standard" if fuzzy_m is None else "fuzzy")


def fit_em(points: np.ndarray, k: int, rng: np.random.Generator, tol: float = 1e-4, max_iters: int = 200,
           reg_px2: float = DEFAULT_REG_PX2, features=None) -> Mixture:
    """Standard EM (Eq. 9-12), log domain, k-means++ init (see module doc)."""
    return _run_em(points, k, rng, tol, max_iters, reg_px2, None, features)


def fit_fuzzy_em(points: np.ndarray, k: int, rng: np.random.Generator, m: float = 1.5, tol: float = 1e-4,
                 max_iters: int = 200, reg_px2: float = DEFAULT_REG_PX2, features=None) -> Mixture:
    """Fuzzy EM (Eq. 13-18) with fuzziness ``m`` > 1, log domain, same init and stop test as :func:`fit_em`."""
    if not m > 1.0:
        raise PlannerInputError("params.fuzziness", f"m must be > 1, got {m}")
    return _run_em(points, k, rng, tol, max_iters, reg_px2, float(m), features)


def fit_mixture(points: np.ndarray, k: int, rng: np.random.Generator, variant: str = "fuzzy", m: float = 1.5,
                tol: float = 1e-4, max_iters: int = 200, reg_px2: float = DEFAULT_REG_PX2, features=None) -> Mixture:
    """The paper's choice: K = 1 closed form; K >= 2 fuzzy (or standard) EM. ``features``: from :func:`prepare`."""
    if k == 1:
        return fit_single(points, reg_px2, features)
    if variant == "fuzzy":
        return fit_fuzzy_em(points, k, rng, m, tol, max_iters, reg_px2, features)
    if variant == "standard":
        return fit_em(points, k, rng, tol, max_iters, reg_px2, features)
    raise PlannerInputError("params.em_variant", f"must be 'fuzzy' or 'standard', got {variant!r}")
