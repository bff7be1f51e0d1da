"""Eq. 21-22 and the width / plate-collision rules."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.planner import GraspRectangle, GripperSpec, PlannerParams
from fuzzygrasp.service.planner import rectangles as rc
from fuzzygrasp.service.planner.objectview import ObjectView
from tests.service.planner._scenes import default_intrinsics

INTR = default_intrinsics()


def test_rectangle_is_eq_21_22():
    p = PlannerParams()
    r = rc.rectangle_from_gaussian((100.0, 50.0), np.diag([100.0, 25.0]), p)
    assert r.width_px == pytest.approx(2.5 * 2 * 5.0)  # f * 2 * sqrt(lambda_min)
    assert r.height_px == pytest.approx(r.width_px / 2)
    assert abs(math.sin(r.angle_rad)) == pytest.approx(1.0)  # opening along v, the minor axis
    assert r.center_px == (100.0, 50.0)


@pytest.mark.parametrize("seed", range(5))
def test_eig2_matches_numpy_and_minor_axis(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(2, 2))
    cov = a @ a.T + 0.1 * np.eye(2)
    lmax, lmin, ang = rc.eig2(cov)
    ev, vec = np.linalg.eigh(cov)
    assert (lmin, lmax) == pytest.approx(tuple(ev))
    r = rc.rectangle_from_gaussian((0, 0), cov, PlannerParams())
    assert abs(float(r.opening_dir @ vec[:, 0])) == pytest.approx(1.0)  # opening along the smallest eigenvector


def test_metric_width_is_px_times_depth_over_f():
    r = GraspRectangle((320, 240), 0.0, 57.0, 20.0)
    assert rc.metric_width(r, 1.0, INTR) == pytest.approx(57.0 / 570.0)
    r2 = GraspRectangle((320, 240), math.pi / 3, 57.0, 20.0)
    assert rc.metric_width(r2, 0.5, INTR) == pytest.approx(0.5 * 57.0 / 570.0)  # fx == fy: any direction


def _bar_view(h=480, w=640):
    m = np.zeros((h, w), bool)
    m[230:250, 250:390] = True  # 20 px tall bar along u
    d = np.full((h, w), 0.85, np.float32)
    d[m] = 0.82
    return m, ObjectView(m, d)


def test_object_depth_at_is_the_object_median():
    m, view = _bar_view()
    r = GraspRectangle((320, 240), math.pi / 2, 30.0, 15.0)
    assert rc.object_depth_at(r, view) == pytest.approx(0.82)
    r_off = GraspRectangle((100, 100), 0.0, 10.0, 5.0)
    assert rc.object_depth_at(r_off, view) is None


def test_plates_outside_the_bar_do_not_collide_and_on_it_do():
    m, view = _bar_view()
    g = GripperSpec()
    ok = GraspRectangle((320, 240), math.pi / 2, 30.0, 15.0)  # across the bar, 5 px clearance each side
    w, frac, fails = rc.check_geometry(ok, 0.82, view, INTR, g)
    assert frac == 0.0 and not fails
    assert w == pytest.approx(30.0 * 0.82 / 570.0)
    bad = GraspRectangle((320, 240), 0.0, 30.0, 15.0)  # along the bar: plates land on it
    _, frac, fails = rc.check_geometry(bad, 0.82, view, INTR, g)
    assert frac > 0.9 and [f.rule for f in fails] == ["collision"]
    fp = rc.plate_footprints(ok, 7.0, 15.0)
    assert len(fp) == 2 and all(f.shape == (4, 2) for f in fp)


def test_width_rule_and_depth_rule():
    m, view = _bar_view()
    wide = GraspRectangle((320, 240), math.pi / 2, 300.0, 15.0)
    w, _, fails = rc.check_geometry(wide, 0.82, view, INTR, GripperSpec(max_opening_m=0.085))
    assert w > 0.085 and "width" in [f.rule for f in fails]
    w, frac, fails = rc.check_geometry(wide, None, view, INTR, GripperSpec())
    assert math.isnan(w) and [f.rule for f in fails] == ["depth"]


def test_plates_beyond_the_image_read_the_border():
    m = np.zeros((100, 100), bool)
    m[40:60, 0:30] = True  # cut by the left border
    view = ObjectView(m, np.full((100, 100), 0.8, np.float32))
    r = GraspRectangle((5, 50), 0.0, 12.0, 10.0)  # left plate beyond the image, on the object's continuation
    assert rc.plate_overlap(r, view, 6.0, 10.0) > 0.9


@pytest.mark.parametrize("angle", [0.0, 0.3, -1.2, math.pi / 2])
def test_grid_index_picks_the_pixels_of_rect_grid(angle):
    m, view = _bar_view()
    r = GraspRectangle((636.2, 3.7), angle, 23.0, 11.5)  # near a corner: clipping into the image matters
    c, s = math.cos(r.angle_rad), math.sin(r.angle_rad)  # the rectangle normalises its angle
    for s_rng, t_rng, ns, nt in (((-11.5, 11.5), (-5.75, 5.75), 9, 9), ((11.5, 18.0), (-14.0, 14.0), 8, 29)):
        u, v = rc.rect_grid(r.center_px, r.opening_dir, r.plate_dir, s_rng, t_rng, ns, nt)
        assert np.array_equal(view.grid_index(r.center_px, c, s, s_rng, t_rng, ns, nt), view.flat_index(u, v))
    # both plates at once = one grid per plate
    both = view.plates_index(r.center_px, c, s, 11.5, 6.5, 28.0, 8, 29)
    for row, sgn in zip(both, (-1.0, 1.0)):
        one = view.grid_index(r.center_px, c, s, (sgn * 11.5, sgn * 18.0), (-14.0, 14.0), 8, 29)
        assert sorted(row.tolist()) == sorted(one.tolist())


# --- rule 1 in the "contacts" reading (beyond the paper) -------------------------------------------------

BAR_M = 20 * 0.82 / 570.0  # the bar's 20 px at its depth


def test_width_failure_names_the_need_and_the_limit():
    g = GripperSpec(max_opening_m=0.085)
    assert rc.width_failure(0.085, g) is None and rc.width_failure(float("nan"), g) is None
    f = rc.width_failure(0.0851, g, "span")
    assert f.rule == "width" and f.value == 0.0851 and f.limit == 0.085
    assert f.message == "span 85.1 mm exceeds the gripper's 85.0 mm"


def test_contacts_rule_passes_what_fits_and_refuses_span_plus_clearance_beyond_the_opening():
    m, view = _bar_view()
    wide = GraspRectangle((320, 240), math.pi / 2, 100.0, 15.0)  # Eq. 21-like: 144 mm, wider than the gripper
    assert rc.metric_width(wide, 0.82, INTR) > 0.085
    r, fails = rc.contact_width_rule(wide, BAR_M, 0.82, view, INTR, GripperSpec())
    assert r is wide and fails == []  # the 29 mm bar fits the 85 mm opening: Eq. 21's rectangle stays
    r, fails = rc.contact_width_rule(wide, BAR_M, 0.82, view, INTR, GripperSpec(clearance_m=0.03))
    assert r is wide and [f.rule for f in fails] == ["width"] and fails[0].value == pytest.approx(BAR_M + 0.06)
    _, fails = rc.contact_width_rule(wide, float("nan"), 0.82, view, INTR, GripperSpec())
    assert [f.rule for f in fails] == ["width"]  # no contacts: Eq. 21's width decides
    assert fails[0].value == pytest.approx(rc.metric_width(wide, 0.82, INTR))


def test_contacts_rule_widens_a_rectangle_narrower_than_the_need():
    m, view = _bar_view()
    narrow = GraspRectangle((320, 240), math.pi / 2, 24.0, 15.0)
    r, fails = rc.contact_width_rule(narrow, BAR_M, 0.82, view, INTR, GripperSpec(clearance_m=0.005))
    assert not fails and r.center_px == narrow.center_px and r.angle_rad == narrow.angle_rad
    assert r.width_px == pytest.approx((BAR_M + 0.01) * 570.0 / 0.82)  # span + 2 x clearance, in pixels
    assert r.height_px == narrow.height_px


def test_contacts_reading_puts_the_plates_at_the_commanded_opening():
    """A neighbour just outside the 85 mm opening, inside Eq. 21's wider sides: only the real plates meet it."""
    m, _ = _bar_view()
    other = np.zeros_like(m)
    other[272:278, 300:340] = True  # 32-38 px below the centre: where a plate of an 85 mm opening comes down
    d = np.full(m.shape, 0.85, np.float32)
    d[m | other] = 0.82
    view = ObjectView(m, d, m | other)
    wide = GraspRectangle((320, 240), math.pi / 2, 100.0, 15.0)
    g = GripperSpec()
    assert rc.commanded_width_px(wide, 0.82, INTR, g) == pytest.approx(0.085 * 570.0 / 0.82)
    _, frac, fails = rc.check_geometry(wide, 0.82, view, INTR, g, width_rule=False)
    assert frac > 0.05 and [f.rule for f in fails] == ["collision"] and "maximum opening" in fails[0].message
    _, frac, fails = rc.check_geometry(wide, 0.82, view, INTR, g)  # the paper's reading: plates at its sides
    assert frac == 0.0 and [f.rule for f in fails] == ["width"]


def test_turned_rectangle_is_eq_21_along_the_turned_direction():
    p = PlannerParams()
    cov = np.diag([100.0, 25.0])  # major axis along u
    r = rc.turned_rectangle((100.0, 50.0), cov, math.pi / 2, p)
    assert r.width_px == pytest.approx(2.5 * 2 * 10.0) and r.height_px == pytest.approx(r.width_px / 2)
    assert abs(math.cos(r.angle_rad)) == pytest.approx(1.0)  # opening along u, the major axis
    assert r.center_px == (100.0, 50.0)


@settings(max_examples=60, deadline=None)
@given(a=st.floats(-3, 3), b=st.floats(-3, 3), c=st.floats(-3, 3), turn=st.sampled_from(rc.TURNS_RAD))
def test_turned_rectangle_width_is_five_sigma_along_its_opening(a, b, c, turn):
    m = np.array([[a, b], [0.0, c]])
    cov = m @ m.T + np.eye(2)
    r = rc.turned_rectangle((0.0, 0.0), cov, turn, PlannerParams())
    d = np.asarray(r.opening_dir)
    assert (r.width_px / 5.0) ** 2 == pytest.approx(float(d @ cov @ d), rel=1e-6)
    _, _, major = rc.eig2(cov)
    minor = np.array([math.cos(major + math.pi / 2), math.sin(major + math.pi / 2)])
    assert abs(float(d @ minor)) == pytest.approx(abs(math.cos(turn)), abs=1e-6)
