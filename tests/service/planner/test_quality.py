"""Eq. 23-24, the outline-contact reading of S(R)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.planner import CameraIntrinsics, GraspRectangle
from fuzzygrasp.service.planner import quality as q
from fuzzygrasp.service.planner.objectview import ObjectView
from tests.service.planner._scenes import default_intrinsics

INTR = default_intrinsics()


def _view(mask, depth=0.8):
    return ObjectView(mask, np.full(mask.shape, depth, np.float32))


def _box(h=480, w=640, u0=300, u1=340, v0=200, v1=280):
    m = np.zeros((h, w), bool)
    m[v0:v1, u0:u1] = True
    return m


def test_antipodal_score_eq_23():
    p1, p2 = np.array([0.0, 0, 1]), np.array([0.05, 0, 1])
    assert q.antipodal_score(p1, p2, np.array([-1.0, 0, 0]), np.array([1.0, 0, 0])) == pytest.approx(1.0)
    a = math.radians(30)
    n2 = np.array([math.cos(a), math.sin(a), 0])
    assert q.antipodal_score(p1, p2, np.array([-1.0, 0, 0]), n2) == pytest.approx(math.cos(a))
    assert q.antipodal_score(p1, p2, np.array([0.0, 1, 0]), np.array([1.0, 0, 0])) == pytest.approx(0.0)
    assert q.antipodal_score(p1, p2, np.array([1.0, 0, 0]), np.array([1.0, 0, 0])) == 0.0  # normal facing away


def test_ideal_box_scores_one_without_jitter_and_high_with_it():
    view = _view(_box())
    r = GraspRectangle((320, 240), 0.0, 58.0, 29.0)  # across the 40 px wide box, centred
    s = q.quality(r, view, INTR, np.random.default_rng(0), 100, 0.8, angle_jitter_rad=0.0, shift_fraction=0.0)
    assert s == pytest.approx(1.0, abs=1e-12)
    s = q.quality(r, view, INTR, np.random.default_rng(0), 100, 0.8)
    assert 0.97 < s <= 1.0


def test_seeded_and_n_pairs():
    view = _view(_box())
    r = GraspRectangle((322, 243), 0.1, 58.0, 29.0)
    a, da = q.quality(r, view, INTR, np.random.default_rng(5), 37, 0.8, detail=True)
    b = q.quality(r, view, INTR, np.random.default_rng(5), 37, 0.8)
    assert a == b and da.scores.shape == (37,)
    assert da.c1.shape == (37, 2) and da.c2.shape == (37, 2) and da.ok.shape == (37,)
    assert a == da.scores.mean()


def test_contacts_are_on_the_outline_inside_the_rectangle():
    view = _view(_box())
    r = GraspRectangle((320, 240), 0.0, 58.0, 29.0)
    c1, c2, ok = q.find_contacts(r, view, np.random.default_rng(0), 50, 0.0, 0.0)
    assert ok.all()
    assert np.all(c1[:, 0] == 300) and np.all(c2[:, 0] == 339)


def test_off_object_and_landing_rectangles_score_zero():
    view = _view(_box())
    off = GraspRectangle((100, 100), 0.0, 58.0, 29.0)
    assert q.quality(off, view, INTR, np.random.default_rng(0), 100, 0.8) == 0.0
    landing = GraspRectangle((320, 240), math.pi / 2, 40.0, 20.0)  # along the 80 px box: plates start on it
    assert q.quality(landing, view, INTR, np.random.default_rng(0), 100, 0.8) == 0.0
    shifted = GraspRectangle((345, 240), 0.0, 58.0, 29.0)  # centre beyond the box edge: one plate finds nothing
    assert (
        q.quality(shifted, view, INTR, np.random.default_rng(0), 100, 0.8, angle_jitter_rad=0.0, shift_fraction=0.0)
        == 0.0
    )


def test_disk_scores_high_and_outline_normals_are_radial():
    v, u = np.mgrid[0:480, 0:640]
    m = (u - 320) ** 2 + (v - 240) ** 2 <= 30**2
    view = _view(m)
    r = GraspRectangle((320, 240), 0.7, 75.0, 37.0)
    # a line at lateral offset t meets the circle where the normal is tilted by asin(t / R):
    # E[cos^2] over t ~ U(-h/2, h/2) is 1 - (h/2)^2 / (3 R^2)
    expect = 1 - (37.0 / 2) ** 2 / (3 * 30.0**2)
    s = q.quality(r, view, INTR, np.random.default_rng(0), 400, 0.8, angle_jitter_rad=0.0, shift_fraction=0.0)
    assert s == pytest.approx(expect, abs=0.07)  # pixelised outline: normals err by a few degrees
    assert q.quality(r, view, INTR, np.random.default_rng(0), 100, 0.8) > 0.7
    ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    iu = np.rint(320 + 30 * np.cos(ang)).astype(np.intp)
    iv = np.rint(240 + 30 * np.sin(ang)).astype(np.intp)
    nu, nv, ok = view.outline_normals(iu, iv)
    assert ok.all()
    err = np.degrees(np.arccos(np.clip(nu * np.cos(ang) + nv * np.sin(ang), -1, 1)))
    assert err.max() < 10.0 and err.mean() < 5.0


def test_invalid_contact_depth_falls_back_to_the_rectangle_depth():
    m = _box()
    d = np.full(m.shape, 0.8, np.float32)
    d[:, 300:302] = 0.0  # IR shadow on the left edge
    d[:, 338:340] = np.nan
    r = GraspRectangle((320, 240), 0.0, 58.0, 29.0)
    s = q.quality(
        r, ObjectView(m, d), INTR, np.random.default_rng(0), 100, 0.8, angle_jitter_rad=0.0, shift_fraction=0.0
    )
    assert s == pytest.approx(1.0)


def test_batched_s_r_equals_one_call_per_rectangle():
    """The pipeline scores the rectangles of one K in one call: same draws, same S(R) as calling them in turn."""
    yy, xx = np.mgrid[0:480, 0:640]
    ring = ((xx - 320) ** 2 + (yy - 240) ** 2 <= 60**2) & ((xx - 320) ** 2 + (yy - 240) ** 2 >= 38**2)
    view = _view(ring)
    rects = [
        GraspRectangle((320 + 49 * math.cos(a), 240 + 49 * math.sin(a)), a, 34.0 + 3 * i, 17.0)
        for i, a in enumerate((0.1, 2.2, 4.3))
    ]
    refs = [0.8, 0.8, 0.8]
    rng = np.random.default_rng(11)
    one = [q.quality(r, view, INTR, rng, 100, d) for r, d in zip(rects, refs)]
    batched = q.quality_batch(rects, view, INTR, np.random.default_rng(11), 100, refs)
    np.testing.assert_allclose(batched, one, rtol=0, atol=1e-12)
    assert min(one) > 0.7  # arcs of a ring, grasped across: proper
    # and the generator ends in the same state (the next draw, e.g. of the next K, is unchanged)
    r1, r2 = np.random.default_rng(11), np.random.default_rng(11)
    for r, d in zip(rects, refs):
        q.quality(r, view, INTR, r1, 100, d)
    q.quality_batch(rects, view, INTR, r2, 100, refs)
    assert r1.random() == r2.random()


@pytest.mark.parametrize("centre", [(320, 240), (2, 240), (637, 478)])
def test_outline_gradient_direct_windows_equal_the_filtered_field(centre):
    m = _box(u0=max(centre[0] - 20, 0), u1=centre[0] + 20, v0=max(centre[1] - 30, 0), v1=centre[1] + 30)
    rng = np.random.default_rng(3)
    for n in (50, 600):  # few pixels: windows summed directly; many: the filtered crop
        view = _view(m)
        flat = view.flat[rng.integers(0, view.flat.size, n)]
        iv, iu = np.divmod(flat, 640)
        gx, gy = view.outline_gradient(iu, iv)
        nu, nv, ok = view.outline_normals(iu, iv)  # the filtered field, normalised
        norm = np.hypot(gx, gy)
        assert np.array_equal(norm > 0, ok)
        np.testing.assert_allclose(-gx[ok] / norm[ok], nu[ok], atol=1e-12)
        np.testing.assert_allclose(-gy[ok] / norm[ok], nv[ok], atol=1e-12)


def _tilted_box_mask(tilt_deg, u_off_m=0.12, half=(0.02, 0.05), dist=0.7):
    """A flat 2*half[0] x 2*half[1] m box top (x by in-plane y) in a support plane tilted ``tilt_deg`` about x.

    Returns (mask, depth, up, ref_depth, centre_px): depth = z of that plane at every pixel (what
    the camera sees of the top), up = the plane's unit normal (toward the camera).
    """
    import cv2

    a = math.radians(tilt_deg)
    up = np.array([0.0, -math.sin(a), -math.cos(a)])
    e_plate = np.array([0.0, math.cos(a), -math.sin(a)])  # in-plane, perpendicular to x
    c3 = np.array([u_off_m, 0.0, dist])
    corners = [
        c3 + sx * half[0] * np.array([1.0, 0, 0]) + sy * half[1] * e_plate
        for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    uv = np.array([[INTR.fx * p[0] / p[2] + INTR.cx, INTR.fy * p[1] / p[2] + INTR.cy] for p in corners])
    m = np.zeros((480, 640), np.uint8)
    cv2.fillConvexPoly(m, np.rint(uv * 16).astype(np.int32), 1, lineType=cv2.LINE_8, shift=4)
    v, u = np.mgrid[0:480, 0:640]
    ray_up = ((u - INTR.cx) / INTR.fx) * up[0] + ((v - INTR.cy) / INTR.fy) * up[1] + up[2]
    depth = (float(up @ c3) / ray_up).astype(np.float32)
    cen = (INTR.fx * c3[0] / c3[2] + INTR.cx, INTR.fy * c3[1] / c3[2] + INTR.cy)
    return m.astype(bool), depth, up, float(c3[2]), cen


@pytest.mark.parametrize("tilt", [0.0, 30.0, 52.0])
@pytest.mark.parametrize("across", ["x", "tilted"])
def test_ideal_antipodal_pair_scores_one_on_a_tilted_support(tilt, across):
    """The plates close parallel to a tilted support: contacts and normals in the plane through the top (module doc).

    Across the tilted direction the contacts' depths differ by more than ``DEPTH_TOLERANCE_M``
    (52 degrees: ~3 cm over 4 cm); the camera-plane reading scored such a correct grasp ~0.4.
    """
    half = (0.02, 0.05) if across == "x" else (0.05, 0.02)
    m, depth, up, z, cen = _tilted_box_mask(tilt, half=half)
    view = ObjectView(m, depth)
    ys = np.flatnonzero(m.any(axis=1))
    xs = np.flatnonzero(m.any(axis=0))
    ang, w = (0.0, xs[-1] - xs[0] + 16.0) if across == "x" else (math.pi / 2, ys[-1] - ys[0] + 16.0)
    r = GraspRectangle(cen, ang, float(w), 10.0)
    s = q.quality(r, view, INTR, np.random.default_rng(0), 200, z, up, angle_jitter_rad=0.0, shift_fraction=0.0)
    assert s > 0.97  # the camera-plane reading: 0.38 at 52 degrees across the tilt
    s = q.quality(r, view, INTR, np.random.default_rng(0), 100, z, up)
    assert s > 0.95
    bad = GraspRectangle(cen, ang + math.pi / 4, float(w), 10.0)  # 45 degrees off: the plates meet corners
    assert q.quality(bad, view, INTR, np.random.default_rng(0), 100, z, up) < 0.8


def test_support_plane_facing_the_camera_equals_the_camera_reading():
    view = _view(_box())
    r = GraspRectangle((322, 243), 0.1, 58.0, 29.0)
    a = q.quality(r, view, INTR, np.random.default_rng(3), 100, 0.8)
    b = q.quality(r, view, INTR, np.random.default_rng(3), 100, 0.8, np.array([0.0, 0.0, -1.0]))
    assert b == pytest.approx(a, abs=1e-9)


def test_stratified_lines_cover_every_stratum_once_and_cut_the_spread():
    """The N lines are a Latin hypercube: each of N strata of every draw holds one line; S(R) varies less over seeds."""
    for n in (1, 7, 100, 128):
        st = q._strata(n)
        assert st.shape == (3, n)
        for row in st:  # a permutation of 0..n-1 per dimension
            assert sorted(row.astype(int).tolist()) == list(range(n))
    # the contacts' offsets along the plates: one line per stratum of the plate length
    m = _box(u0=250, u1=390, v0=200, v1=280)  # 140 px along the plates (u), 80 px across (v)
    r = GraspRectangle((320.0, 240.0), math.pi / 2, 100.0, 100.0)  # opening along v, plates along u, 100 px long
    c1, _, ok = q.find_contacts(r, _view(m), np.random.default_rng(0), 50, 0.0, 0.0)
    assert ok.all()
    u = np.sort(c1[:, 0].astype(float))  # 50 lines over u in [270, 370): one per 2 px stratum
    assert u[0] <= 272 and u[-1] >= 368 and np.diff(u).max() <= 5  # no gap beyond two strata (+ rounding)
    # lower spread of S(R) over seeds than with independent draws, same mean
    yy, xx = np.mgrid[0:480, 0:640]
    disc = (xx - 320) ** 2 + (yy - 240) ** 2 <= 30**2
    view = _view(disc)
    rd = GraspRectangle((320.0, 240.0), 0.3, 80.0, 40.0)
    strat = [q.quality(rd, view, INTR, np.random.default_rng(s), 100, 0.8) for s in range(30)]
    orig = q._strata
    try:  # independent draws: strata of width 1 (u -> (0 + u) * n / n)
        q._strata = lambda n: np.zeros((3, n))
        iid = [q.quality(rd, view, INTR, np.random.default_rng(s), 1, 0.8) for s in range(3000)]
    finally:
        q._strata = orig
    iid = np.asarray(iid).reshape(30, 100).mean(axis=1)  # 30 estimates of N = 100 independent pairs
    assert abs(np.mean(strat) - np.mean(iid)) < 0.03
    assert np.std(strat) < 0.6 * np.std(iid)


def _scores_plane_3d(cc, gx, gy, rects, intr: CameraIntrinsics, ref_depths, rid, k, up):
    """The 3-D form of quality._scores_plane as first written (contacts, Jacobian and up x t in camera coordinates).

    ``rid``: the rectangle of each of the k pairs; ``up``: the support's unit normal.
    """
    ux, uy, uz = (float(c) for c in up)
    cen = np.array([r.center_px for r in rects], np.float64)
    # the plane up . X = c through each rectangle's centre ray at its object depth
    cst = (((cen[:, 0] - intr.cx) / intr.fx) * ux + ((cen[:, 1] - intr.cy) / intr.fy) * uy + uz) * ref_depths
    cst = np.concatenate([cst[rid], cst[rid]])
    rx = (cc[:, 0] - intr.cx) * (1.0 / intr.fx)
    ry = (cc[:, 1] - intr.cy) * (1.0 / intr.fy)
    ur = rx * ux + ry * uy + uz  # up . ray
    okr = np.abs(ur) > 1e-9
    t = np.divide(cst, ur, out=np.zeros_like(ur), where=okr)  # ray parameter = z of the contact
    okr &= t > 0
    # Jacobian of the ray-plane map: dX/du = t/fx (e_x - (ux / ur) r), dX/dv = t/fy (e_y - (uy / ur) r)
    iur = np.divide(1.0, ur, out=np.zeros_like(ur), where=okr)
    a, b = t * (1.0 / intr.fx), t * (1.0 / intr.fy)
    au, bv = a * ux * iur, b * uy * iur
    jux, juy, juz = a - au * rx, -au * ry, -au
    jvx, jvy, jvz = -bv * rx, b - bv * ry, -bv
    # image tangent (-gv, gu) of the outward normal g = -(gx, gy), lifted; and the lifted outward normal
    tu, tv = gy, -gx
    tx, ty, tz = jux * tu + jvx * tv, juy * tu + jvy * tv, juz * tu + jvz * tv
    ox, oy, oz = -(jux * gx + jvx * gy), -(juy * gx + jvy * gy), -(juz * gx + jvz * gy)
    nx, ny, nz = uy * tz - uz * ty, uz * tx - ux * tz, ux * ty - uy * tx  # up x t
    sgn = np.sign(nx * ox + ny * oy + nz * oz)
    nx *= sgn
    ny *= sgn
    nz *= sgn
    nn = np.where(okr, nx * nx + ny * ny + nz * nz, 0.0)
    px, py, pz = rx * t, ry * t, t
    dx, dy, dz = px[k:] - px[:k], py[k:] - py[:k], pz[k:] - pz[:k]
    c1n = nx[:k] * dx + ny[:k] * dy + nz[:k] * dz
    c2n = nx[k:] * dx + ny[k:] * dy + nz[k:] * dz
    d2 = np.where(okr[:k] & okr[k:], dx * dx + dy * dy + dz * dz, 0.0)
    return q._eq23(c1n, c2n, nn, d2, k), d2


@pytest.mark.parametrize("up", [(0.0, 0.0, -1.0), (0.0, 0.6, -0.8), (0.3, -0.5, -0.81), (0.95, 0.1, -0.29)])
def test_plane_scores_in_plane_coordinates_equal_the_3d_form(up):
    rng = np.random.default_rng(5)
    up = np.asarray(up) / np.linalg.norm(up)
    intr = CameraIntrinsics(585.0, 590.0, 320.0, 240.0, 640, 480)
    rects = [
        GraspRectangle(
            (float(rng.uniform(100, 540)), float(rng.uniform(80, 400))), float(rng.uniform(-1.5, 1.5)), 30.0, 15.0
        )
        for _ in range(3)
    ]
    k = 250
    rid = rng.integers(0, 3, k)
    cc = np.concatenate([rng.integers(0, 640, (2 * k, 1)), rng.integers(0, 480, (2 * k, 1))], axis=1).astype(np.intp)
    gx, gy = rng.normal(size=2 * k) * 10, rng.normal(size=2 * k) * 10
    gx[:5] = gy[:5] = 0.0  # undefined normals score 0 either way
    depths = rng.uniform(0.4, 1.2, 3)
    got, nd2 = q._scores_plane(cc, gx, gy, rects, intr, depths, rid, k, up)
    ref, ref_d2 = _scores_plane_3d(cc, gx, gy, rects, intr, depths, rid, k, up)
    assert np.count_nonzero(ref > 0.05) > 20
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    # the contact distance (the span of the width rule) is the 3-D distance in that plane
    assert np.count_nonzero(nd2 > 0) > 100
    np.testing.assert_allclose(nd2, ref_d2, rtol=1e-9, atol=1e-15)


# --- the span between the contacts (rule 1, "contacts" reading) -------------------------------------------


def _rotated_box(w_px, length_px, angle, centre=(320.0, 240.0)):
    """A box ``w_px`` wide across ``angle`` (the opening direction) and ``length_px`` along the plates."""
    import cv2

    o = np.array([math.cos(angle), math.sin(angle)])
    p = np.array([-o[1], o[0]])
    c = np.asarray(centre)
    pts = [c + sa * w_px / 2 * o + sb * length_px / 2 * p for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    m = np.zeros((480, 640), np.uint8)
    cv2.fillConvexPoly(m, np.rint(np.array(pts) * 16).astype(np.int32), 1, lineType=cv2.LINE_8, shift=4)
    return m.astype(bool)


def test_spans_come_with_the_same_draws_and_scores_as_quality_batch():
    view = _view(_box())
    rects = [GraspRectangle((320, 240), 0.0, 58.0, 29.0), GraspRectangle((100, 100), 0.0, 20.0, 10.0)]
    s, spans = q.quality_batch(rects, view, INTR, np.random.default_rng(4), 100, [0.8, 0.8], spans=True)
    assert s == q.quality_batch(rects, view, INTR, np.random.default_rng(4), 100, [0.8, 0.8])
    assert math.isnan(spans[1])  # off the object: no line found both contacts
    assert 40 * 0.8 / 570 <= spans[0] <= 42 * 0.8 / 570


@settings(max_examples=25, deadline=None)
@given(st.floats(8.0, 60.0), st.floats(-math.pi / 2, math.pi / 2), st.integers(0, 1000))
def test_span_of_a_box_is_its_width_within_a_pixel_and_the_jitter(w_px, angle, seed):
    """Across a box, the span is its width: at least the width less a pixel (the outline's rasterisation),
    at most the width seen along a line turned by the jitter, plus two pixels and one sample step."""
    m = _rotated_box(w_px, 4.0 * w_px + 40.0, angle)
    rect = GraspRectangle((320.0, 240.0), angle, 1.44 * w_px + 4.0, 0.72 * w_px + 2.0)  # Eq. 21-like
    _, (span_m,) = q.quality_batch([rect], _view(m), INTR, np.random.default_rng(seed), 100, [0.8], spans=True)
    span_px = span_m * 570.0 / 0.8
    step = rect.width_px / 2 / (q._n_steps(rect.width_px) - 1)
    assert w_px - 1.0 <= span_px <= w_px / math.cos(q.ANGLE_JITTER_RAD) + 2.0 + step
