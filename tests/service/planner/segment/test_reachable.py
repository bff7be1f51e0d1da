"""What a top-down gripper reaches (segment.reachable) and how the rectangles are shaped to the gripper."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzygrasp.service.planner.segment import reachable_top
from fuzzygrasp.service.planner.types import CameraIntrinsics, PlannerInputError, PlannerParams
from tests.service.planner.segment._frames import BOX, INTR, H, W, render

ONE = PlannerParams(split_touching=False)  # the block and the plate are one stepped object here


def _stepped_heights():
    """A tall block (10 cm, 40x40 px) with a low plate (1 cm, 120x40 px) beside it, as one mask."""
    h = np.zeros((H, W), np.float32)
    h[200:240, 260:300] = 0.10
    h[200:240, 300:420] = 0.01
    return h, h > 0


def test_reachable_top_is_the_band_below_the_top():
    h, m = _stepped_heights()
    band, coll = reachable_top(m, h, 0.04, 80)
    assert np.array_equal(band, m & (h > 0.05)) and np.array_equal(coll, band)
    # fingers long enough to reach the plate: the whole object
    assert reachable_top(m, h, 0.095, 80) is None
    # no heights (background / mask segmentation): the whole object
    assert reachable_top(m, None, 0.04, 80) is None
    # a band smaller than min_object_px is not trusted
    assert reachable_top(m, h, 0.04, 1601) is None


def test_reachable_top_keeps_invalid_depth_and_judges_neighbours_by_height():
    h, m = _stepped_heights()
    h = h.copy()
    h[210, 270] = np.nan  # unknown height on the block: kept
    h[210, 350] = np.nan  # unknown on the plate: kept too (as segmentation kept it)
    other = np.zeros((H, W), bool)
    other[300:340, 260:300] = True  # a tall neighbour
    h[300:340, 260:300] = 0.09
    low = np.zeros((H, W), bool)
    low[300:340, 400:440] = True  # a low neighbour, under the finger tips
    h[300:340, 400:440] = 0.02
    band, coll = reachable_top(m, h, 0.04, 80, collide=m | other | low)
    assert band[210, 270] and band[210, 350] and not band[220, 350]
    assert coll[320, 280] and not coll[320, 420] and not coll[220, 350]


def test_upright_object_is_gripped_at_its_top():
    """Plane mode: the grasp lies on the part the fingers reach, unless they reach everything."""
    from fuzzygrasp.service.planner import GripperSpec, plan

    tall = dict(kind="box", center=(280, 240), size=(40, 40), angle=0, height_m=0.10, rgb=(40, 60, 160))
    plate = dict(kind="box", center=(360, 240), size=(120, 40), angle=0, height_m=0.012, rgb=(40, 60, 160))
    fr, truth = render([plate, tall], tilt_deg=0.0, noise_m=0.0005, seed=3)
    res = plan(fr, INTR, GripperSpec(finger_depth_m=0.04), ONE)
    assert res.segmentation_method == "plane" and res.n_objects == 1
    u, v = res.best.candidate.rect.center_px
    assert 258 <= u <= 302 and 218 <= v <= 262, (u, v)
    pts = res.objects[0].points_px
    assert pts[:, 0].max() <= 302  # the fit sampled the block's top only
    res2 = plan(fr, INTR, GripperSpec(finger_depth_m=0.5), ONE)
    assert (res2.objects[0].points_px[:, 0] > 305).mean() > 0.5  # fingers reach everything: the whole object


def test_upright_object_is_gripped_at_its_top_with_a_background():
    """Background mode: the heights from the empty table's plane give the same reachable top as plane mode."""
    from fuzzygrasp.service.planner import GripperSpec, plan

    tall = dict(kind="box", center=(280, 240), size=(40, 40), angle=0, height_m=0.10, rgb=(40, 60, 160))
    plate = dict(kind="box", center=(360, 240), size=(120, 40), angle=0, height_m=0.012, rgb=(40, 60, 160))
    fr, truth = render([plate, tall], tilt_deg=0.0, noise_m=0.0005, seed=3)
    bg, _ = render(tilt_deg=0.0, noise_m=0.0005, seed=4)
    res = plan(fr, INTR, GripperSpec(finger_depth_m=0.04), ONE, background=bg)
    assert res.segmentation_method == "background" and res.n_objects == 1
    u, v = res.best.candidate.rect.center_px
    assert 258 <= u <= 302 and 218 <= v <= 262, (u, v)
    assert res.objects[0].points_px[:, 0].max() <= 302  # the fit sampled the block's top only
    res2 = plan(fr, INTR, GripperSpec(finger_depth_m=0.5), ONE, background=bg)
    assert (res2.objects[0].points_px[:, 0] > 305).mean() > 0.5  # fingers reach everything: the whole object
    # a flat object is its own band: the whole mask is sampled
    fr3, t3 = render([BOX], tilt_deg=0.0, noise_m=0.0005, seed=5)
    res3 = plan(fr3, INTR, GripperSpec(finger_depth_m=0.04), background=bg)
    assert res3.n_objects == 1 and res3.best is not None


def test_fit_gripper_plate_length_and_clearance():
    from fuzzygrasp.service.planner import GraspRectangle, GripperSpec
    from fuzzygrasp.service.planner import rectangles as R
    from fuzzygrasp.service.planner.objectview import ObjectView

    intr = CameraIntrinsics(fx=600.0, fy=600.0, cx=320.0, cy=240.0, width=W, height=H)
    m = np.zeros((H, W), bool)
    m[200:280, 300:310] = True  # a 10 px (1.67 cm at 1 m) wide pen
    view = ObjectView(m, np.ones((H, W), np.float32), m)
    r = GraspRectangle((305.0, 240.0), 0.0, 14.0, 7.0)
    g = R.fit_gripper(r, 1.0, view, intr, GripperSpec(plate_length_m=0.02))
    assert g.width_px == 14.0 and g.height_px == pytest.approx(12.0)  # 2 cm plates at 600 px/m
    big = GraspRectangle((305.0, 240.0), 0.0, 14.0, 30.0)
    assert R.fit_gripper(big, 1.0, view, intr, GripperSpec(plate_length_m=0.02)) is big  # Eq. 22 already longer
    # clearance: extent 10 px + 2 x 1 cm (6 px)
    assert R.object_extent_px(r, view, 12.0, 40.0) == pytest.approx(10.0)
    c = R.fit_gripper(r, 1.0, view, intr, GripperSpec(plate_length_m=0.02, clearance_m=0.01))
    assert c.width_px == pytest.approx(22.0)
    # capped at the maximum opening (30 mm = 18 px) when the need fits but Eq. 21 is wider
    wide = GraspRectangle((305.0, 240.0), 0.0, 25.0, 12.0)
    c2 = R.fit_gripper(wide, 1.0, view, intr, GripperSpec(max_opening_m=0.03, clearance_m=0.003))
    assert c2.width_px == pytest.approx(18.0)
    # the need exceeds the gripper: width = need, and the width rule says so
    c3 = R.fit_gripper(r, 1.0, view, intr, GripperSpec(max_opening_m=0.02, clearance_m=0.005))
    assert c3.width_px == pytest.approx(16.0)
    _, _, fails = R.check_geometry(c3, 1.0, view, intr, GripperSpec(max_opening_m=0.02, clearance_m=0.005))
    assert [f.rule for f in fails] == ["width"]


def test_object_extent_bridges_small_gaps_only():
    from fuzzygrasp.service.planner import GraspRectangle
    from fuzzygrasp.service.planner import rectangles as R
    from fuzzygrasp.service.planner.objectview import ObjectView

    m = np.zeros((H, W), bool)
    m[200:280, 300:310] = True
    m[200:280, 312:320] = True  # a 2 px slit: the same part
    m[200:280, 330:340] = True  # 10 px away: another part
    view = ObjectView(m, np.ones((H, W), np.float32), m)
    r = GraspRectangle((305.0, 240.0), 0.0, 14.0, 7.0)
    assert R.object_extent_px(r, view, 10.0, 60.0) == pytest.approx(20.0)
    off = GraspRectangle((100.0, 100.0), 0.0, 14.0, 7.0)
    assert R.object_extent_px(off, view, 10.0, 20.0) is None


def test_gripper_spec_new_fields_are_validated():
    from fuzzygrasp.service.planner import GripperSpec

    with pytest.raises(PlannerInputError) as e:
        GripperSpec(finger_depth_m=0.0)
    assert e.value.field == "gripper.finger_depth_m"
    with pytest.raises(PlannerInputError) as e:
        GripperSpec(clearance_m=-0.001)
    assert e.value.field == "gripper.clearance_m"
    with pytest.raises(PlannerInputError):
        GripperSpec(max_opening_m=0.05, clearance_m=0.03)
