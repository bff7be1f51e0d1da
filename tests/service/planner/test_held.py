"""The part the plates can hold, against the gripper's smallest closed gap (pose.held_extents, the pipeline's rule).

A T-profile lying flange down (a 4 mm web, 40 mm tall, on a 4 mm flange): the plates closing across the
web meet only the web above the flange, and a gripper that closes to no less than 6.1 mm cannot hold
it; along the web (its 50 mm length) it can.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.planner import CameraIntrinsics, GripperSpec, PlannerInputError, RGBDFrame
from fuzzygrasp.service.planner.objectview import ObjectView
from fuzzygrasp.service.planner.pipeline import plan
from fuzzygrasp.service.planner.pose import grasp_poses, held_extents
from fuzzygrasp.service.planner.types import GraspRectangle

K = CameraIntrinsics(1000.0, 1000.0, 319.5, 239.5, 640, 480)
Z_TABLE_M = 0.5
PLANE = (0.0, 0.0, 1.0, -Z_TABLE_M)  # z = 0.5 m, camera looking straight down
SIM_GRIPPER = dict(max_opening_m=0.0708, plate_width_m=0.0215, plate_length_m=0.01)


def _heights(yaw: float, web_m: float) -> np.ndarray:
    vv, uu = np.mgrid[0 : K.height, 0 : K.width].astype(float)
    x, y = (uu - K.cx) / K.fx * Z_TABLE_M, (vv - K.cy) / K.fy * Z_TABLE_M
    a = x * math.cos(yaw) + y * math.sin(yaw)  # along the web
    b = -x * math.sin(yaw) + y * math.cos(yaw)  # across it
    h = np.zeros(x.shape)
    h[(np.abs(a) <= 0.025) & (np.abs(b) <= 0.020)] = 0.004
    h[(np.abs(a) <= 0.025) & (np.abs(b) <= web_m / 2)] = 0.040
    return h


def _t_profile(yaw: float = 0.0, web_m: float = 0.004) -> tuple[RGBDFrame, RGBDFrame, np.ndarray]:
    h = _heights(yaw, web_m)
    rgb = np.full(h.shape + (3,), 128, np.uint8)
    rgb[h > 0] = (200, 40, 40)
    bg = RGBDFrame(np.full(h.shape + (3,), 128, np.uint8), np.full(h.shape, Z_TABLE_M, np.float32))
    return RGBDFrame(rgb, (Z_TABLE_M - h).astype(np.float32)), bg, h


def _across_web(g, yaw: float) -> bool:
    """Whether grasp ``g`` closes across the web (its opening within 30 degrees of the web's normal)."""
    d = (g.candidate.rect.angle_rad - (yaw + math.pi / 2)) % math.pi
    return min(d, math.pi - d) < math.radians(30)


@pytest.mark.parametrize("yaw", [0.0, 0.6, -1.1])
def test_a_web_thinner_than_the_closed_gap_is_not_held_across(yaw):
    frame, bg, _ = _t_profile(yaw)
    free = plan(frame, K, gripper=GripperSpec(**SIM_GRIPPER), background=bg)
    assert any(g.viable and _across_web(g, yaw) for g in free.grasps)  # no minimum: across the web is proper
    r = plan(frame, K, gripper=GripperSpec(**SIM_GRIPPER, min_opening_m=0.0061), background=bg)
    assert not any(g.viable and _across_web(g, yaw) for g in r.grasps)
    assert any("can hold" in f.message and f.rule == "width" for g in r.grasps for f in g.candidate.failures)
    assert any(g.viable and not _across_web(g, yaw) for g in r.grasps)  # lengthwise, turned from Eq. 21's line


def test_a_web_wider_than_the_closed_gap_is_held_across():
    frame, bg, _ = _t_profile(0.0, web_m=0.012)
    r = plan(frame, K, gripper=GripperSpec(**SIM_GRIPPER, min_opening_m=0.0061), background=bg)
    assert any(g.viable and _across_web(g, 0.0) for g in r.grasps)


def _held(yaw: float, web_mm: float, opening_rad: float) -> float:
    frame, _, h = _t_profile(yaw, web_m=web_mm / 1000)
    mask = h > 0
    view = ObjectView(mask, frame.depth_m, mask)
    rect = GraspRectangle((K.cx, K.cy), opening_rad, 80.0, 30.0)
    poses = grasp_poses([rect], [Z_TABLE_M - 0.04], view, K, GripperSpec(**SIM_GRIPPER), PLANE)
    return float(held_extents([rect], poses, view, K, PLANE, 0.01, 0.01)[0])


@settings(max_examples=25, deadline=None)
@given(yaw=st.floats(-math.pi / 2, math.pi / 2), web_mm=st.floats(3.0, 6.0), tilt=st.floats(-0.6, 0.6))
def test_held_width_across_a_web_is_its_thickness(yaw, web_mm, tilt):
    """Closing up to ~35 degrees off a thin web's normal: the squeezed web turns flat on the plates, so
    what is held is its thickness, to two pixels (0.46 mm each at the web's top). The scene is drawn in
    metres at the table's depth, so at the web's top (40 mm nearer) it is 0.92 of that. (Within the
    plates' 10 mm, a web about as thick as that has no major axis to tell: not asserted.)"""
    x = _held(yaw, web_mm, yaw + math.pi / 2 + tilt)
    assert x == pytest.approx((Z_TABLE_M - 0.04) / Z_TABLE_M * web_mm / 1000, abs=0.001)


@settings(max_examples=25, deadline=None)
@given(yaw=st.floats(-math.pi / 2, math.pi / 2), tilt=st.floats(-0.4, 0.4))
def test_held_width_along_a_web_is_its_length(yaw, tilt):
    """Closing within 30 degrees of the web's length: the plates take it by its ends, the extent along the
    closing line of what lies in their 10 mm band (all 50 mm of the web, 0.92 of it at the top, when
    closing along it; a slant leaves less in the band, but far more than a gripper's closed gap)."""
    x = _held(yaw, 4.0, yaw + tilt)
    length = (Z_TABLE_M - 0.04) / Z_TABLE_M * 0.05
    assert 0.02 < x <= length / math.cos(tilt) + 0.002
    if abs(tilt) < 0.01:
        assert x == pytest.approx(length, abs=0.003)


def test_no_support_plane_no_verdict():
    frame, _, h = _t_profile()
    mask = h > 0
    view = ObjectView(mask, frame.depth_m, mask)
    rect = GraspRectangle((K.cx, K.cy), math.pi / 2, 60.0, 30.0)
    poses = grasp_poses([rect], [Z_TABLE_M - 0.04], view, K, GripperSpec(), None)
    assert np.isnan(held_extents([rect], poses, view, K, None, 0.01, 0.01)).all()


@pytest.mark.parametrize("value", [-0.001, 0.0708, 0.1, float("inf")])
def test_bad_min_opening_is_refused_by_field(value):
    with pytest.raises(PlannerInputError) as ei:
        GripperSpec(**SIM_GRIPPER, min_opening_m=value)
    assert ei.value.field == "gripper.min_opening_m"
