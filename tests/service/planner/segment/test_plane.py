"""The one plane fit (segment.plane): its callers' numbers, geometric properties, and Open3D as the reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.planner.segment.background import TABLE_FIT, fit_table_plane
from fuzzygrasp.service.planner.segment.plane import (
    MIN_NORMAL_Z,
    RansacSpec,
    back_project,
    fit_plane,
    refit_plane,
    sample_grid,
)
from fuzzygrasp.service.planner.segment.table import SUPPORT_FIT
from fuzzygrasp.service.planner.types import CameraIntrinsics
from tests.service.planner._scenes import make_scene
from tests.service.planner.segment._frames import BOX, DISC, INTR, H, W, render

FEW = settings(max_examples=25, deadline=None)


def _plain_ransac(z, ok_img, intr, n_samples, iters, seed, dtype):
    """The RANSAC of both callers as first written (np.median, np.cross, a fresh generator per call; float64
    votes by matrix products for the table, float32 broadcast votes for the support): (points, inliers)."""
    h, w = z.shape
    step = max(1, int(round(np.sqrt(h * w / n_samples))))
    vs = np.arange(step // 2, h, step)
    us = np.arange(step // 2, w, step)
    zz = z[np.ix_(vs, us)]
    ok = ok_img[np.ix_(vs, us)]
    if np.count_nonzero(ok) < 50:
        return None
    uu, vv = np.meshgrid(us.astype(np.float64), vs.astype(np.float64))
    zs = zz[ok].astype(np.float64)
    uo, vo = uu[ok], vv[ok]
    pts = np.stack([zs * (uo - intr.cx) / intr.fx, zs * (vo - intr.cy) / intr.fy, zs], axis=1)
    wgt = np.exp(-0.5 * (((uo - w / 2) / (0.3 * w)) ** 2 + ((vo - h / 2) / (0.3 * h)) ** 2))
    tol = 0.004 + 0.008 * float(np.median(zs))
    idx = np.random.default_rng(seed).integers(0, len(pts), size=(iters, 3))
    p0 = pts[idx[:, 0]]
    nrm = np.cross(pts[idx[:, 1]] - p0, pts[idx[:, 2]] - p0)
    ln = np.linalg.norm(nrm, axis=1)
    good = ln > 1e-9
    nrm[good] /= ln[good, None]
    dd_all = -np.einsum("ij,ij->i", nrm, p0)  # the support's order: offsets of every draw, then the filter
    good &= np.abs(nrm[:, 2]) >= MIN_NORMAL_Z
    if not good.any():
        return None
    if dtype == np.float64:
        nrm = nrm[good]
        dd = -np.einsum("ij,ij->i", nrm, p0[good])
        res = np.abs(pts @ nrm.T + dd[None, :])
        inl = res[:, int(np.argmax(wgt @ (res < tol)))] < tol
    else:
        p32, n32 = pts.astype(np.float32), nrm[good].astype(np.float32)
        res = p32[:, 0:1] * n32[None, :, 0]
        res += p32[:, 1:2] * n32[None, :, 1]
        res += p32[:, 2:3] * n32[None, :, 2]
        res += dd_all[good][None, :].astype(np.float32)
        np.abs(res, out=res)
        score = np.einsum("n,ni->i", wgt.astype(np.float32), (res < np.float32(tol)).astype(np.float32))
        inl = res[:, int(np.argmax(score))] < tol
    return (pts, inl) if np.count_nonzero(inl) >= 20 else None


def _plain_table_plane(z, intr):
    """fit_table_plane as first written: the plain RANSAC, then the least-squares refit of its inliers."""
    hit = _plain_ransac(z, z > 0, intr, TABLE_FIT.samples, TABLE_FIT.hypotheses, 0, np.float64)
    return None if hit is None else refit_plane(hit[0][hit[1]])


def test_table_plane_fit_equals_the_plain_fit():
    rng = np.random.default_rng(1)
    for i in range(12):
        sc = make_scene("ring", seed=i, tilt_rad=float(rng.uniform(0, 0.8)), table_depth_m=float(rng.uniform(0.5, 1.5)))
        z = sc.background.depth_m.copy()
        if i % 3 == 1:
            z[rng.random(z.shape) < 0.2] = 0
        if i % 3 == 2:
            z[:200] = np.nan
        got = fit_table_plane(z, sc.intrinsics)
        assert got is not None and got == _plain_table_plane(z, sc.intrinsics)
    assert fit_table_plane(np.zeros((480, 640), np.float32), sc.intrinsics) is None


@pytest.mark.parametrize("seed", [0, 3, 11])
def test_support_fit_has_the_inliers_of_the_plain_fit_and_its_plane(seed):
    """The single-frame caller's samples, draws and float32 votes are those it had before the merge; its refit
    (SVD of the centred inliers then, the scatter's eigenvector now) agrees to rounding."""
    for k, (tilt, holes) in enumerate([(8.0, 0.0), (25.0, 0.03), (0.0, 0.1)]):
        fr, _ = render([BOX, DISC], tilt_deg=tilt, noise_m=0.0015, holes=holes, seed=seed + k)
        valid = np.isfinite(fr.depth_m) & (fr.depth_m > 0)
        z = np.where(valid, fr.depth_m, np.float32(0))
        fit = fit_plane(z, INTR, SUPPORT_FIT, seed, valid)
        pts, inl = _plain_ransac(z, valid, INTR, SUPPORT_FIT.samples, SUPPORT_FIT.hypotheses, seed, np.float32)
        assert np.array_equal(fit.samples.points_m, pts) and np.array_equal(fit.inliers, inl)
        c = pts[inl].mean(axis=0)
        n = np.linalg.svd(pts[inl] - c, full_matrices=False)[2][2]
        n, d = (n, -float(n @ c)) if n @ c < 0 else (-n, float(n @ c))
        np.testing.assert_allclose(fit.plane, [*n, d], rtol=1e-9, atol=1e-12)


def test_a_bad_ransac_spec_names_its_field():
    for kw, field in (
        (dict(samples=0, hypotheses=48), "samples"),
        (dict(samples=600, hypotheses=2.5), "hypotheses"),
        (dict(samples=600, hypotheses=48, score_dtype=np.float16), "score_dtype"),
    ):
        with pytest.raises(ValueError, match=f"RansacSpec.{field}"):
            RansacSpec(**kw)


# --- geometry: properties ----------------------------------------------------------------------------


def _plane_depth(n, d, intr, h=H, w=W):
    """Noiseless z-depth of the plane n . X + d = 0 (0 where a pixel's ray misses it or it is beyond 10 m)."""
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    dot = n[0] * (u - intr.cx) / intr.fx + n[1] * (v - intr.cy) / intr.fy + n[2]
    with np.errstate(divide="ignore"):
        z = np.where(dot < 0, -d / dot, 0.0)
    z[z > 10] = 0
    return z.astype(np.float32)


def _normal(tilt_rad, azimuth_rad):
    """Unit normal toward the camera, ``tilt_rad`` from the (negative) optical axis."""
    return np.array(
        [math.sin(tilt_rad) * math.cos(azimuth_rad), math.sin(tilt_rad) * math.sin(azimuth_rad), -math.cos(tilt_rad)]
    )


@FEW
@given(
    tilt=st.floats(0, 0.75),
    azimuth=st.floats(-math.pi, math.pi),
    d=st.floats(0.3, 2.5),
    spec=st.sampled_from([TABLE_FIT, SUPPORT_FIT]),
    seed=st.integers(0, 2**16),
)
def test_fit_recovers_any_plane_facing_the_camera(tilt, azimuth, d, spec, seed):
    n = _normal(tilt, azimuth)
    z = _plane_depth(n, d, INTR)
    fit = fit_plane(z, INTR, spec, seed)
    assert fit is not None
    a, b, c, dd = fit.plane
    assert math.hypot(a, b, c) == pytest.approx(1.0, abs=1e-12) and dd > 0
    # z is float32: the samples lie on the plane to ~1e-7 relative
    assert np.dot([a, b, c], n) > math.cos(1e-5) and dd == pytest.approx(d, rel=1e-5)
    assert fit.inliers.all()  # noiseless: every sample is within the tolerance


def test_planes_seen_edge_on_are_refused_and_too_few_samples_give_none():
    z = _plane_depth(_normal(math.radians(76), 0.4), 0.5, INTR)  # ~76 degrees from the optical axis: a wall
    assert np.count_nonzero(z) > 10000
    assert fit_plane(z, INTR, TABLE_FIT) is None and fit_plane(z, INTR, SUPPORT_FIT, 5) is None
    sparse = np.zeros((H, W), np.float32)
    sparse[::97, ::97] = 0.9  # a few dozen valid pixels: too few samples on either grid
    assert sample_grid(sparse, INTR, TABLE_FIT.samples) is None
    assert fit_plane(sparse, INTR, SUPPORT_FIT) is None


@FEW
@given(
    u=st.floats(-50, 700),
    v=st.floats(-50, 530),
    z=st.floats(0.05, 20.0),
    fx=st.floats(200, 1500),
    fy=st.floats(200, 1500),
    cx=st.floats(0, 640),
    cy=st.floats(0, 480),
)
def test_back_projection_inverts_the_pinhole_projection(u, v, z, fx, fy, cx, cy):
    intr = CameraIntrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=W, height=H)
    ((x, y, zz),) = back_project(np.array([z]), np.array([u]), np.array([v]), intr)
    assert zz == z
    assert fx * x / zz + cx == pytest.approx(u, abs=1e-9) and fy * y / zz + cy == pytest.approx(v, abs=1e-9)


def test_grid_samples_are_the_back_projected_valid_grid_pixels():
    fr, _ = render([BOX], noise_m=0.001, holes=0.05, seed=4)
    s = sample_grid(fr.depth_m, INTR, SUPPORT_FIT.samples)
    step = int(s.rows_px[1] - s.rows_px[0])
    assert step == round(math.sqrt(H * W / SUPPORT_FIT.samples)) and s.rows_px[0] == s.cols_px[0] == step // 2
    vv, uu = np.meshgrid(s.rows_px, s.cols_px, indexing="ij")
    zg = fr.depth_m[vv, uu]
    assert np.array_equal(s.valid, zg > 0)
    assert np.array_equal(s.u_px, uu[s.valid]) and np.array_equal(s.v_px, vv[s.valid])
    assert np.array_equal(s.points_m, back_project(zg[s.valid], uu[s.valid], vv[s.valid], INTR))
    assert np.all((s.weights > 0) & (s.weights <= 1))


# --- Open3D as the reference -------------------------------------------------------------------------


def _o3d_intrinsics(o3d, intr):
    return o3d.camera.PinholeCameraIntrinsic(intr.width, intr.height, intr.fx, intr.fy, intr.cx, intr.cy)


def test_back_projection_equals_open3d_create_from_depth_image():
    o3d = pytest.importorskip("open3d")
    intr = CameraIntrinsics(fx=575.3, fy=571.9, cx=318.2, cy=243.7, width=W, height=H)  # fx != fy, off-centre
    fr, _ = render([BOX, DISC], tilt_deg=20.0, noise_m=0.002, holes=0.05, seed=2)
    z = fr.depth_m.copy()
    z[:20] = np.nan
    v, u = np.nonzero(z > 0)  # row-major, as Open3D walks the image
    ours = back_project(z[v, u], u.astype(np.float64), v.astype(np.float64), intr)
    pcd = o3d.geometry.PointCloud.create_from_depth_image(
        o3d.geometry.Image(z),
        _o3d_intrinsics(o3d, intr),
        depth_scale=1.0,
        depth_trunc=1e6,
        stride=1,
        project_valid_depth_only=True,
    )
    theirs = np.asarray(pcd.points)
    assert theirs.shape == ours.shape == (u.size, 3)
    np.testing.assert_allclose(ours, theirs, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    "tilt_deg,dist,noise_m,holes,seed",
    [
        (0.0, 0.9, 0.001, 0.0, 1),
        (8.0, 0.7, 0.0015, 0.02, 2),
        (25.0, 1.2, 0.002, 0.05, 3),
        (40.0, 0.6, 0.001, 0.1, 4),
    ],
)
def test_plane_fit_agrees_with_open3d_segment_plane(tilt_deg, dist, noise_m, holes, seed):
    """A noisy table with two objects on it (outliers): our plane (both callers' settings) and Open3D's RANSAC
    on the whole cloud agree to within a degree and a millimetre."""
    o3d = pytest.importorskip("open3d")
    fr, _ = render([BOX, DISC], tilt_deg=tilt_deg, dist=dist, noise_m=noise_m, holes=holes, seed=seed)
    pcd = o3d.geometry.PointCloud.create_from_depth_image(
        o3d.geometry.Image(fr.depth_m), _o3d_intrinsics(o3d, INTR), depth_scale=1.0, depth_trunc=1e6, stride=2
    )
    o3d.utility.random.seed(seed)
    model, _ = pcd.segment_plane(distance_threshold=max(3 * noise_m, 0.003), ransac_n=3, num_iterations=1000)
    ref = np.asarray(model, np.float64)
    ref /= np.linalg.norm(ref[:3])
    if ref[3] < 0:  # the normal toward the camera
        ref = -ref
    for spec, s in ((TABLE_FIT, 0), (SUPPORT_FIT, seed)):
        fit = fit_plane(fr.depth_m, INTR, spec, s)
        assert fit is not None
        a, b, c, d = fit.plane
        angle_deg = math.degrees(math.acos(min(1.0, float(np.dot([a, b, c], ref[:3])))))
        assert angle_deg < 1.0, (spec, angle_deg)
        assert abs(d - ref[3]) < 0.001, (spec, d, ref[3])
