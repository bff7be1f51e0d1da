"""Gaussian mixtures of an object's 2-D shape (paper Eq. 5-20).

K = 1 is the closed form (Eq. 19-20). K >= 2 runs one EM loop,
:func:`_fit_em`, with a small strategy for what differs: the standard
posterior (Eq. 9-12) or the fuzzy weights ``u_it^m`` (Eq. 13-18), both from
``log(w_i p_i)`` so nothing underflows. Where the paper is silent: the
fuzziness is ``PlannerParams.fuzziness`` (2), the init is seeded k-means++
with 3 Lloyd steps, the stop test is scikit-learn's (change of the mean
log-likelihood below ``tol``) and ``reg_px2`` is added to every covariance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .types import PlannerInputError, PlannerParams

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
_UNSHIFTED_MIN = 1e-200  # smallest column sum of the unshifted densities used as they are (_e_step_unshifted)
_DEFAULTS = PlannerParams()  # the library's defaults are the shipped planner's
_dot, _exp, _log = np.dot, np.exp, np.log
_add, _amax, _amin = np.add.reduce, np.maximum.reduce, np.minimum.reduce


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
    """``n_points`` distinct True pixels of ``mask``, drawn uniformly, as jittered (u, v) px (n, 2).

    All pixels when there are fewer. Distinct, so no pixel weighs twice; jitter uniform in [-0.5, 0.5) px, so
    the data are continuous and no covariance collapses onto a row.
    """
    if not isinstance(mask, np.ndarray) or mask.ndim != 2:
        raise PlannerInputError("mask", "must be a 2-D boolean array")
    return sample_points_flat(np.flatnonzero(mask), mask.shape[1], n_points, rng)


def sample_points_flat(flat: np.ndarray, width: int, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """As :func:`sample_points`, from the flat (row-major) indices of the object's pixels in an image ``width`` wide."""
    if flat.size == 0:
        raise PlannerInputError("mask", "the object has no pixels")
    if flat.size > n_points:
        flat = flat[rng.choice(flat.size, n_points, replace=False)]  # distinct pixels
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
        m3, m4, m5 = (
            np.add.reduce(features.f[3:6], 1) * (features.scale * features.scale / features.f.shape[1])
        ).tolist()
        sxx, sxy, syy = m3, m4, m5
    a, b, c = sxx + reg_px2, sxy, syy + reg_px2
    det = a * c - b * b
    tr = (c * sxx - 2 * b * sxy + a * syy) / det  # trace(cov^-1 s)
    ll = -_LOG_2PI - 0.5 * math.log(det) - 0.5 * tr
    return Mixture(
        np.ones(1),
        np.array([[float(mu[0]), float(mu[1])]]),
        np.array([[[a, b], [b, c]]]),
        0,
        True,
        float(ll),
        "closed_form",
    )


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


def _kmeanspp_init(feats: _Features, k: int, rng: np.random.Generator) -> np.ndarray:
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


def _e_step_shifted(q: np.ndarray, f: np.ndarray, inv_n: float):
    """E-step: ``e = exp(log(w_i p_i) - max_i)`` (K, n), its column sums ``s`` (>= 1) and the mean log-likelihood.

    Returns ``(ll, e, s)``; ``e`` is computed in place of the (K, n) product.
    """
    lw = _dot(q, f)
    mx = _amax(lw, 0)
    lw -= mx
    e = _exp(lw, out=lw)
    s = _add(e, 0)
    return (_add(_log(s)) + _add(mx)) * inv_n, e, s


def _e_step_unshifted(q: np.ndarray, f: np.ndarray, inv_n: float):
    """As :func:`_e_step_shifted` but unshifted: ``e = w_i p_i``, for updates that need only ``e / s``.

    Two array passes fewer; where a point's sum underflows (below ``_UNSHIFTED_MIN``) it redoes the shifted form.
    """
    lw = _dot(q, f)
    e = _exp(lw, out=lw)
    s = _add(e, 0)
    if _amin(s) > _UNSHIFTED_MIN:
        return _add(_log(s)) * inv_n, e, s
    return _e_step_shifted(q, f, inv_n)


def _e_step_log(q: np.ndarray, f: np.ndarray, inv_n: float):
    """E-step keeping the log domain: ``(ll, log(w_i p_i) - max_i, None)``, for the fuzzy weights of any m."""
    lw = _dot(q, f)
    mx = _amax(lw, 0)
    lw -= mx
    s = _add(_exp(lw), 0)
    return (_add(_log(s)) + _add(mx)) * inv_n, lw, None


def _posterior(e: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Standard EM (Eq. 9-12): point t weighs ``p(i | x_t) = e_i / s`` in component i's statistics."""
    e *= 1.0 / s
    return e


def _posterior_squared(e: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Fuzzy EM at m = 2: ``u_it`` (Eq. 15 with ``1 / (m - 1) = 1``) is the posterior; the weights are its square."""
    e *= 1.0 / s
    e *= e
    return e


def _fuzzy_m15(e: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Fuzzy EM at m = 1.5 without log/exp: ``u = e^2 / sum e^2``, ``u^m = e^3 / (sum e^2)^1.5`` (shifted ``e``)."""
    wts = e * e
    s2 = _add(wts, 0)
    wts *= e
    wts *= s2**-1.5
    return wts


def _fuzzy_log_domain(m: float):
    """Fuzzy EM at any m > 1: Eq. 15 as a log-domain softmax of ``log(w_i p_i) / (m - 1)``, weights ``u_it^m``."""
    inv_m1 = 1.0 / (m - 1.0)

    def weights(lw: np.ndarray, _unused) -> np.ndarray:
        la = lw * inv_m1
        la -= np.log(np.exp(la).sum(axis=0))
        la *= m
        return np.exp(la, out=la)

    return weights


class _Strategy(NamedTuple):
    """What differs between the EM variants (cf. scikit-learn's ``BaseMixture._e_step`` / ``_m_step`` hooks).

    ``e_step(q, f, inv_n) -> (ll, a, b)``: from the E-step rows ``q`` (K, 6) and the feature rows ``f`` (6, n), the
    mean log-likelihood and what ``m_weights(a, b)`` turns into the M-step's (K, n) point weights.
    """

    variant: str
    e_step: Callable
    m_weights: Callable


_STANDARD = _Strategy("standard", _e_step_unshifted, _posterior)
_FUZZY_M2 = _Strategy("fuzzy", _e_step_unshifted, _posterior_squared)
_FUZZY_M15 = _Strategy("fuzzy", _e_step_shifted, _fuzzy_m15)


def _fuzzy_strategy(m: float) -> _Strategy:
    """The fuzzy strategy for ``m``: the shortcuts without log/exp at m = 2 and 1.5, else the log domain."""
    if m == 2.0:
        return _FUZZY_M2
    if m == 1.5:
        return _FUZZY_M15
    return _Strategy("fuzzy", _e_step_log, _fuzzy_log_domain(m))


def _fit_em(points, k, rng, tol, max_iters, reg_px2, strategy: _Strategy, features=None) -> Mixture:
    """The EM loop of both variants (cf. scikit-learn's ``BaseMixture.fit_predict``), in centred, scaled units.

    The ``strategy`` gives the E-step and the M-step's point weights; the M-step itself is one ``(K, n) @ (n, 6)``
    product of sufficient statistics, turned into the next E-step's rows in closed form.
    """
    if features is None:
        _check_points(points, k)
        feats = _Features(points)
    else:  # precomputed by prepare(), which checked the points
        feats = features
        if points.shape[0] < max(2, k):
            _check_points(points, k)
    reg = reg_px2 / (feats.scale * feats.scale)
    f, ft = feats.f, feats.ft
    rows = _dot(_kmeanspp_init(feats, k, rng), ft).tolist()
    q = _qrows_from_stats(rows, reg)
    e_step, m_weights = strategy.e_step, strategy.m_weights
    inv_n = 1.0 / points.shape[0]
    prev = ll = -np.inf
    converged = False
    it = 0
    while it < max_iters:
        ll, a, b = e_step(q, f, inv_n)
        if abs(ll - prev) < tol:
            converged = True
            break
        prev = ll
        rows = _dot(m_weights(a, b), ft).tolist()  # M-step: Eq. 10-12 / 16-18
        q = _qrows_from_stats(rows, reg)
        it += 1
    return _to_pixels(rows, reg, feats, it, converged, float(ll), strategy.variant)


def _to_pixels(rows: list, reg: float, feats: _Features, it: int, converged: bool, ll: float, variant: str) -> Mixture:
    """The :class:`Mixture` of the last M-step's statistics, back in pixel units."""
    comps = _components(rows, reg)
    s = feats.scale
    s2 = s * s
    c0, c1 = float(feats.centre[0]), float(feats.centre[1])
    w = np.array([cp[0] for cp in comps])
    means = np.array([(cp[1] * s + c0, cp[2] * s + c1) for cp in comps])
    covs = np.array([((cp[3] * s2, cp[4] * s2), (cp[4] * s2, cp[5] * s2)) for cp in comps])
    return Mixture(w, means, covs, it, converged, ll - 2.0 * math.log(s), variant)  # density in px units


def fit_em(
    points: np.ndarray,
    k: int,
    rng: np.random.Generator,
    tol: float = _DEFAULTS.em_tol,
    max_iters: int = _DEFAULTS.em_max_iters,
    reg_px2: float = DEFAULT_REG_PX2,
    features=None,
) -> Mixture:
    """Standard EM (Eq. 9-12) from a seeded k-means++ init.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        (u, v) in px; else :class:`PlannerInputError` on ``points``.
    k : int
        Number of components.
    rng : numpy.random.Generator
        Draws the k-means++ centres.
    tol, max_iters : float, int
        Stop when the mean log-likelihood per point changes by less than ``tol``, or after ``max_iters``.
    reg_px2 : float
        Added to the diagonal of every covariance (px^2).
    features : optional
        From :func:`prepare` on the same points, reused across K.
    """
    return _fit_em(points, k, rng, tol, max_iters, reg_px2, _STANDARD, features)


def fit_fuzzy_em(
    points: np.ndarray,
    k: int,
    rng: np.random.Generator,
    m: float = _DEFAULTS.fuzziness,
    tol: float = _DEFAULTS.em_tol,
    max_iters: int = _DEFAULTS.em_max_iters,
    reg_px2: float = DEFAULT_REG_PX2,
    features=None,
) -> Mixture:
    """Fuzzy EM (Eq. 13-18), same init and stop test as :func:`fit_em`.

    Parameters
    ----------
    m : float
        Fuzziness, > 1; else :class:`PlannerInputError` on ``params.fuzziness``.
    points, k, rng, tol, max_iters, reg_px2, features
        As :func:`fit_em`.
    """
    if not m > 1.0:
        raise PlannerInputError("params.fuzziness", f"m must be > 1, got {m}")
    return _fit_em(points, k, rng, tol, max_iters, reg_px2, _fuzzy_strategy(float(m)), features)


def fit_mixture(
    points: np.ndarray,
    k: int,
    rng: np.random.Generator,
    variant: str = _DEFAULTS.em_variant,
    m: float = _DEFAULTS.fuzziness,
    tol: float = _DEFAULTS.em_tol,
    max_iters: int = _DEFAULTS.em_max_iters,
    reg_px2: float = DEFAULT_REG_PX2,
    features=None,
) -> Mixture:
    """The paper's fit: K = 1 closed form (:func:`fit_single`), K >= 2 fuzzy or standard EM.

    Parameters
    ----------
    variant : {"fuzzy", "standard"}
        Else :class:`PlannerInputError` on ``params.em_variant``.
    points, k, rng, m, tol, max_iters, reg_px2, features
        As :func:`fit_fuzzy_em`.
    """
    if k == 1:
        return fit_single(points, reg_px2, features)
    if variant == "fuzzy":
        return fit_fuzzy_em(points, k, rng, m, tol, max_iters, reg_px2, features)
    if variant == "standard":
        return fit_em(points, k, rng, tol, max_iters, reg_px2, features)
    raise PlannerInputError("params.em_variant", f"must be 'fuzzy' or 'standard', got {variant!r}")
