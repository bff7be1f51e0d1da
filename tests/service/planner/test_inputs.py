"""Bad inputs: a typed PlannerInputError naming the problem, or a result whose message says why."""

import numpy as np
import pytest

from fuzzygrasp.service.planner import (
    CameraIntrinsics,
    GripperSpec,
    PlannerError,
    PlannerInputError,
    PlannerParams,
    RGBDFrame,
    plan,
)
from tests.service.planner._scenes import default_intrinsics, make_scene, scene

INTR = default_intrinsics()


def _rgb(h=480, w=640):
    return np.zeros((h, w, 3), np.uint8)


def test_mismatched_shapes():
    with pytest.raises(PlannerInputError) as e:
        RGBDFrame(_rgb(), np.ones((240, 320), np.float32))
    assert e.value.field == "depth_m"
    sc = scene("bar")
    small = default_intrinsics(320, 240)
    with pytest.raises(PlannerInputError) as e:
        plan(sc.frame, small, mask=sc.mask)
    assert e.value.field == "intrinsics"
    with pytest.raises(PlannerInputError) as e:
        plan(sc.frame, INTR, mask=sc.mask[:100])
    assert e.value.field == "mask"
    bg = RGBDFrame(_rgb(240, 320), np.ones((240, 320), np.float32))
    with pytest.raises(PlannerInputError) as e:
        plan(sc.frame, INTR, background=bg)
    assert e.value.field == "background"


def test_wrong_dtypes_and_types():
    with pytest.raises(PlannerInputError, match="uint8"):
        RGBDFrame(np.zeros((480, 640, 3), np.float32), np.ones((480, 640), np.float32))
    with pytest.raises(PlannerInputError, match="millimetres"):
        RGBDFrame(_rgb(), np.ones((480, 640), np.uint16))
    sc = scene("bar")
    with pytest.raises(PlannerInputError) as e:
        plan(sc.frame, INTR, params={"seed": 1}, mask=sc.mask)
    assert e.value.field == "params"
    with pytest.raises(PlannerInputError) as e:
        plan((sc.frame.rgb, sc.frame.depth_m), INTR, mask=sc.mask)
    assert e.value.field == "frame"
    with pytest.raises(PlannerInputError) as e:
        plan(sc.frame, INTR, mask=sc.mask.astype(np.float64))
    assert e.value.field == "mask"


@pytest.mark.parametrize("fill", [0.0, np.nan, -1.0])
def test_all_invalid_depth(fill):
    sc = scene("bar")
    fr = RGBDFrame(sc.frame.rgb, np.full((480, 640), fill, np.float32))
    with pytest.raises(PlannerInputError) as e:
        plan(fr, INTR, mask=sc.mask)
    assert e.value.field == "depth_m" and "no valid pixel" in e.value.message


def test_object_without_depth_is_reported_not_crashed():
    sc = scene("bar")
    d = sc.frame.depth_m.copy()
    d[sc.mask] = np.nan
    r = plan(RGBDFrame(sc.frame.rgb, d), INTR, params=PlannerParams(k_max=2), mask=sc.mask)
    assert not r.viable and r.grasps == ()
    assert all([f.rule for f in c.failures] == ["depth", "quality"] for c in r.candidates)
    assert "no viable grasp" in r.message


def test_empty_segmentation_is_a_message():
    sc = scene("bar")
    r = plan(sc.frame, INTR, mask=np.zeros((480, 640), bool))
    assert r.n_objects == 0 and r.grasps == () and r.candidates == ()
    assert r.message
    r = plan(sc.background, INTR, background=sc.background)  # nothing changed against the empty table
    assert r.n_objects == 0 and r.message


def test_object_cut_by_the_image_border():
    sc = make_scene("bar", center_px=(20.0, 240.0), yaw_rad=0.0, seed=2)
    r = plan(sc.frame, sc.intrinsics, mask=sc.mask)
    assert r.n_objects == 1
    assert "border" in r.message
    assert r.objects[0].touches_border


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(fx=0.0), "intrinsics.fx"),
        (dict(fx=float("nan")), "intrinsics.fx"),
        (dict(fx=1e7), "intrinsics.fx"),
        (dict(cx=1e5), "intrinsics.cx"),
        (dict(width=0), "intrinsics.width"),
    ],
)
def test_absurd_intrinsics(kw, field):
    base = dict(fx=570.0, fy=570.0, cx=319.5, cy=239.5, width=640, height=480)
    base.update(kw)
    with pytest.raises(PlannerInputError) as e:
        CameraIntrinsics(**base)
    assert e.value.field == field


def test_bad_params_and_gripper():
    with pytest.raises(PlannerInputError, match="em_variant"):
        PlannerParams(em_variant="hard")
    with pytest.raises(PlannerInputError, match="max_opening_m"):
        GripperSpec(max_opening_m=85.0)
    assert issubclass(PlannerInputError, PlannerError)


def test_tiny_object_below_min_size_is_a_message():
    m = np.zeros((480, 640), bool)
    m[100:105, 100:105] = True
    sc = scene("bar")
    r = plan(sc.frame, INTR, mask=m)
    assert r.n_objects == 0 and r.message
