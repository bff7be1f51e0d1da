"""Eq. 5-20: sampling, the closed form, standard and fuzzy EM, checked against direct computations."""

import inspect
import math
import warnings

import numpy as np
import pytest

from fuzzygrasp.service.planner import PlannerInputError, PlannerParams
from fuzzygrasp.service.planner import mixture as mx
from tests.service.planner._scenes import scene


def _blobs(seed=0, n=400, sep=60.0):
    rng = np.random.default_rng(seed)
    a = rng.normal([100, 100], [8, 3], (n // 2, 2))
    b = rng.normal([100 + sep, 140], [4, 9], (n - n // 2, 2))
    return np.concatenate([a, b])


def _direct_log_wp(x, w, mu, cov):
    out = []
    for i in range(len(w)):
        d = x - mu[i]
        inv = np.linalg.inv(cov[i])
        q = np.sum(d @ inv * d, axis=1)
        p = np.exp(-0.5 * q) / math.sqrt((2 * math.pi) ** 2 * np.linalg.det(cov[i]))  # Eq. 6
        out.append(np.log(w[i] * p))
    return np.array(out)


def test_sample_points_are_object_pixels_and_seeded():
    sc = scene("T")
    a = mx.sample_points(sc.mask, 400, np.random.default_rng(3))
    b = mx.sample_points(sc.mask, 400, np.random.default_rng(3))
    c = mx.sample_points(sc.mask, 400, np.random.default_rng(4))
    assert a.shape == (400, 2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    iu, iv = np.rint(a[:, 0]).astype(int), np.rint(a[:, 1]).astype(int)
    assert sc.mask[iv, iu].all()


def test_sample_points_are_distinct_pixels():
    m = np.zeros((60, 60), bool)
    m[10:50, 20:30] = True  # 400 px: 300 draws with replacement would repeat ~90 of them
    p = mx.sample_points(m, 300, np.random.default_rng(1))
    px = np.rint(p).astype(int)
    assert len({(int(u), int(v)) for u, v in px}) == 300


def test_sample_points_small_object_uses_every_pixel():
    m = np.zeros((50, 50), bool)
    m[10:15, 10:14] = True
    p = mx.sample_points(m, 400, np.random.default_rng(0))
    assert p.shape == (20, 2)
    with pytest.raises(PlannerInputError, match="mask"):
        mx.sample_points(np.zeros((50, 50), bool), 400, np.random.default_rng(0))


def test_closed_form_k1_is_eq_19_20():
    x = _blobs()
    m = mx.fit_single(x, reg_px2=0.0)
    np.testing.assert_allclose(m.means_px[0], x.mean(axis=0))
    np.testing.assert_allclose(m.covariances_px2[0], np.cov(x.T, bias=True), rtol=1e-10)
    assert m.iterations == 0 and m.variant == "closed_form"
    assert m.log_likelihood == pytest.approx(mx.mean_log_likelihood(x, m), rel=1e-9)


def test_closed_form_equals_em_at_k1():
    x = _blobs(1)
    a = mx.fit_single(x)
    for b in (mx.fit_em(x, 1, np.random.default_rng(0)), mx.fit_fuzzy_em(x, 1, np.random.default_rng(0))):
        np.testing.assert_allclose(b.means_px, a.means_px, atol=1e-9)
        np.testing.assert_allclose(b.covariances_px2, a.covariances_px2, rtol=1e-9)


def test_log_densities_match_eq_6():
    x = _blobs(2)
    m = mx.fit_em(x, 2, np.random.default_rng(0))
    np.testing.assert_allclose(
        mx.log_weighted_densities(x, m.weights, m.means_px, m.covariances_px2),
        _direct_log_wp(x, m.weights, m.means_px, m.covariances_px2),
        rtol=1e-9,
    )
    # the fitted log-likelihood (computed with the quadratic-feature E-step) equals Eq. 8 computed directly
    assert m.converged
    lw = _direct_log_wp(x, m.weights, m.means_px, m.covariances_px2)
    assert m.log_likelihood == pytest.approx(float(np.mean(np.log(np.exp(lw).sum(axis=0)))), abs=1e-9)


def test_em_is_a_fixed_point_of_eq_9_12():
    x = _blobs(3)
    m = mx.fit_em(x, 2, np.random.default_rng(0), tol=1e-10, max_iters=2000, reg_px2=0.0)
    lw = _direct_log_wp(x, m.weights, m.means_px, m.covariances_px2)
    post = np.exp(lw - lw.max(axis=0))
    post /= post.sum(axis=0)
    n = post.sum(axis=1)
    np.testing.assert_allclose(m.weights, n / len(x), atol=1e-6)  # Eq. 10
    for i in range(2):
        mu = post[i] @ x / n[i]  # Eq. 11
        d = x - mu
        cov = (post[i][:, None] * d).T @ d / n[i]  # Eq. 12
        np.testing.assert_allclose(m.means_px[i], mu, atol=1e-4)
        np.testing.assert_allclose(m.covariances_px2[i], cov, rtol=1e-4, atol=1e-4)


def test_fuzzy_em_is_a_fixed_point_of_eq_16_18():
    x = _blobs(4)
    mm = 1.5
    m = mx.fit_fuzzy_em(x, 2, np.random.default_rng(0), m=mm, tol=1e-12, max_iters=5000, reg_px2=0.0)
    u = mx.fuzzy_memberships(_direct_log_wp(x, m.weights, m.means_px, m.covariances_px2), mm)
    um = u**mm
    np.testing.assert_allclose(m.weights, um.sum(axis=1) / um.sum(), atol=1e-6)  # Eq. 16
    for i in range(2):
        mu = um[i] @ x / um[i].sum()  # Eq. 17
        d = x - mu
        np.testing.assert_allclose(m.means_px[i], mu, atol=1e-4)
        np.testing.assert_allclose(
            m.covariances_px2[i], (um[i][:, None] * d).T @ d / um[i].sum(), rtol=1e-4, atol=1e-4
        )  # Eq. 18


@pytest.mark.parametrize("m", [1.2, 1.5, 2.0, 3.0])
def test_eq15_equals_eq14(m):
    x = _blobs(5)
    fit = mx.fit_em(x, 3, np.random.default_rng(0))
    lw = _direct_log_wp(x, fit.weights, fit.means_px, fit.covariances_px2)
    d = np.sqrt(1.0 / np.exp(lw))  # Eq. 13: d_it^2 = [w_i p_i(x_t)]^-1
    with np.errstate(over="ignore"):  # far points: a ratio overflows to inf and u -> 0, as it should
        u14 = 1.0 / np.sum((d[:, None, :] / d[None, :, :]) ** (2.0 / (m - 1.0)), axis=1)  # Eq. 14
    np.testing.assert_allclose(mx.fuzzy_memberships(lw, m), u14, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(mx.fuzzy_memberships(lw, m).sum(axis=0), 1.0)


def test_fuzzy_m2_membership_is_the_em_posterior_and_m_to_1_approaches_em():
    x = _blobs(6)
    fit = mx.fit_em(x, 2, np.random.default_rng(0))
    lw = _direct_log_wp(x, fit.weights, fit.means_px, fit.covariances_px2)
    post = np.exp(lw) / np.exp(lw).sum(axis=0)
    np.testing.assert_allclose(mx.fuzzy_memberships(lw, 2.0), post, rtol=1e-9)
    # m -> 1: memberships harden (the limit is a hard, classification EM) ...
    hard = [np.mean(mx.fuzzy_memberships(lw, m).max(axis=0)) for m in (3.0, 2.0, 1.5, 1.1)]
    assert all(b >= a for a, b in zip(hard, hard[1:])) and hard[-1] > 0.999
    # ... and on separated clusters the estimates coincide with standard EM's
    for m in (1.3, 1.05):
        f = mx.fit_fuzzy_em(x, 2, np.random.default_rng(0), m=m, tol=1e-9, max_iters=2000)
        order, ref = np.argsort(f.means_px[:, 0]), np.argsort(fit.means_px[:, 0])
        np.testing.assert_allclose(f.means_px[order], fit.means_px[ref], atol=0.05)
        np.testing.assert_allclose(f.covariances_px2[order], fit.covariances_px2[ref], atol=0.5)


def test_em_log_likelihood_never_decreases():
    x = mx.sample_points(scene("ring").mask, 400, np.random.default_rng(0))
    lls = [
        mx.mean_log_likelihood(x, mx.fit_em(x, 3, np.random.default_rng(1), tol=1e-12, max_iters=j))
        for j in range(1, 15)
    ]
    assert all(b >= a - 1e-9 for a, b in zip(lls, lls[1:]))


@pytest.mark.parametrize("variant,m", [("standard", 2.0), ("fuzzy", 2.0), ("fuzzy", 1.5), ("fuzzy", 3.0)])
def test_deterministic_for_a_seed_and_log_domain_safe(variant, m):
    x = _blobs(7) * 50.0  # spread over 10^4 px: densities underflow outside the log domain
    a = mx.fit_mixture(x, 3, np.random.default_rng(9), variant, m)
    b = mx.fit_mixture(x, 3, np.random.default_rng(9), variant, m)
    assert a.variant == variant
    np.testing.assert_array_equal(a.means_px, b.means_px)
    assert np.all(np.isfinite(a.covariances_px2)) and np.all(np.isfinite(a.weights))
    assert a.weights.sum() == pytest.approx(1.0)
    for c in a.covariances_px2:
        assert np.all(np.linalg.eigvalsh(c) > 0)


def _far_points():
    """Two tight blobs of 5000 points 100 px apart and one point half way. A point always pulls some
    component's covariance (to ~ distance^2 / n), so only with many points can one lie so far (~30 sigma)
    from every component that its densities underflow."""
    r = np.random.default_rng(4)
    return np.concatenate([r.normal(0.0, 0.5, (5000, 2)), r.normal(0.0, 0.5, (5000, 2)) + 100.0, [[50.0, 50.0]]])


@pytest.mark.parametrize("variant", ["standard", "fuzzy"])
def test_unshifted_densities_fall_back_to_the_shifted_form_where_they_underflow(monkeypatch, variant):
    x = _far_points()
    fit = lambda: mx.fit_mixture(x, 2, np.random.default_rng(0), variant, 2.0)  # noqa: E731
    got = fit()
    monkeypatch.setattr(mx, "_UNSHIFTED_MIN", np.inf)  # always shifted: the textbook log-sum-exp
    ref = fit()
    assert got.iterations == ref.iterations and np.all(np.isfinite(got.means_px))
    np.testing.assert_allclose(got.means_px, ref.means_px, rtol=1e-9)
    np.testing.assert_allclose(got.covariances_px2, ref.covariances_px2, rtol=1e-9)
    assert got.log_likelihood == pytest.approx(ref.log_likelihood, rel=1e-12)
    monkeypatch.setattr(mx, "_UNSHIFTED_MIN", -1.0)  # never shifted: the far points' sums are 0
    with np.errstate(all="ignore"):
        assert not np.isfinite(fit().log_likelihood)  # so the fallback above was taken


def test_bad_points():
    rng = np.random.default_rng(0)
    with pytest.raises(PlannerInputError, match="points"):
        mx.fit_em(np.zeros((10, 3)), 2, rng)
    with pytest.raises(PlannerInputError, match="points"):
        mx.fit_em(np.full((10, 2), np.nan), 2, rng)
    with pytest.raises(PlannerInputError, match="points"):
        mx.fit_em(np.zeros((2, 2)), 3, rng)
    with pytest.raises(PlannerInputError, match="fuzziness"):
        mx.fit_fuzzy_em(_blobs(), 2, rng, m=1.0)
    with pytest.raises(PlannerInputError, match="em_variant"):
        mx.fit_mixture(_blobs(), 2, rng, "other")


def test_fuzzy_needs_fewer_iterations_than_standard_on_the_ring():
    m = PlannerParams().fuzziness  # the shipped fuzziness
    sc = scene("ring")
    pts = [mx.sample_points(sc.mask, 400, np.random.default_rng(i)) for i in range(12)]
    std = np.mean([mx.fit_em(p, 2, np.random.default_rng(i)).iterations for i, p in enumerate(pts)])
    fz = np.mean([mx.fit_fuzzy_em(p, 2, np.random.default_rng(i), m=m).iterations for i, p in enumerate(pts)])
    assert fz < std


def test_defaults_are_the_shipped_planner_params():
    p = PlannerParams()
    for fn in (mx.fit_fuzzy_em, mx.fit_mixture):
        sig = inspect.signature(fn).parameters
        assert sig["m"].default == p.fuzziness
        assert (sig["tol"].default, sig["max_iters"].default) == (p.em_tol, p.em_max_iters)
    assert inspect.signature(mx.fit_mixture).parameters["variant"].default == p.em_variant


def test_standard_em_reaches_sklearns_fit():
    """Same model, regularisation and stop test as ``sklearn.mixture.GaussianMixture``: the same optimum (the
    speed ratio is the benchmark's ``sklearn_ratio``, not a test)."""
    sk = pytest.importorskip("sklearn.mixture")
    x = mx.sample_points(scene("T").mask, 400, np.random.default_rng(0))
    ours = mx.fit_em(x, 2, np.random.default_rng(0), tol=1e-10, max_iters=2000)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = sk.GaussianMixture(
            2, tol=1e-10, reg_covar=mx.DEFAULT_REG_PX2, init_params="k-means++", random_state=0, max_iter=2000
        ).fit(x)
    assert ours.converged and g.converged_
    a, b = np.argsort(ours.means_px[:, 0]), np.argsort(g.means_[:, 0])
    np.testing.assert_allclose(ours.weights[a], g.weights_[b], atol=1e-5)
    np.testing.assert_allclose(ours.means_px[a], g.means_[b], atol=1e-3)
    np.testing.assert_allclose(ours.covariances_px2[a], g.covariances_[b], rtol=1e-4, atol=1e-3)
    assert ours.log_likelihood == pytest.approx(g.score(x), abs=1e-8)


def test_closed_form_k1_from_prepared_features_equals_plain():
    x = _blobs(8) * 3.0 + 100.0
    a = mx.fit_single(x)
    b = mx.fit_mixture(x, 1, np.random.default_rng(0), features=mx.prepare(x))
    np.testing.assert_allclose(b.means_px, a.means_px, rtol=1e-12)
    np.testing.assert_allclose(b.covariances_px2, a.covariances_px2, rtol=1e-10)
    assert b.log_likelihood == pytest.approx(a.log_likelihood, rel=1e-10) and b.variant == "closed_form"


@pytest.mark.parametrize("m", [1.5, 2.0])
def test_fuzzy_fast_weights_equal_the_log_domain_path(m):
    """m = 2 (the default: squared posterior) and m = 1.5 (u^m = e^3 / (sum e^2)^1.5) skip the log domain;
    any other m goes through it: the same fit as m + 1e-12."""
    x = _blobs(9, sep=25.0)
    a = mx.fit_fuzzy_em(x, 3, np.random.default_rng(4), m=m, tol=1e-10, max_iters=40)
    b = mx.fit_fuzzy_em(x, 3, np.random.default_rng(4), m=m + 1e-12, tol=1e-10, max_iters=40)
    assert a.iterations == b.iterations
    np.testing.assert_allclose(a.means_px, b.means_px, atol=1e-6)
    np.testing.assert_allclose(a.covariances_px2, b.covariances_px2, atol=1e-5)
    np.testing.assert_allclose(a.weights, b.weights, atol=1e-9)
