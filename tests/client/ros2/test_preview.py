"""The marker preview: the wireframes project where the pinhole model puts them, and are drawn there only."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzygrasp.client.ros2 import convert as C
from fuzzygrasp.client.ros2 import preview as P
from fuzzygrasp.client.ros2.types import new
from fuzzygrasp.client.schema import GraspInfo, GripperSpec, Intrinsics, PlanResponse, RectPx

INTR = Intrinsics(200.0, 210.0, 80.0, 60.0, 160, 120)
GRIPPER = GripperSpec()
HEADER = new("std_msgs/msg/Header", frame_id="camera_color_optical_frame")


def _markers(position_m, width_m=0.05, angle_rad=0.0, viable=True):
    g = GraspInfo(
        position_m=position_m,
        quaternion_xyzw=(0.0, 0.0, math.sin(angle_rad / 2), math.cos(angle_rad / 2)),
        width_m=width_m,
        quality=0.9,
        object_id=1,
        viable=viable,
        rect=RectPx((80.0, 60.0), angle_rad, 30.0, 8.0),
        k=2,
        component=1,
    )
    return C.marker_array(PlanResponse("r", grasps=(g,)), HEADER, GRIPPER)


@given(
    st.floats(-0.1, 0.1),
    st.floats(-0.1, 0.1),
    st.floats(0.3, 1.5),
    st.floats(0.01, 0.085),
)
def test_the_palm_projects_through_the_pinhole_model(x, y, z, width_m):
    """The first segment joins the plates at the palm, (+-width/2, 0, -finger_depth/2) in the gripper's frame."""
    seg = P.marker_segments_px(_markers((x, y, z), width_m).markers[1], INTR)
    zp = z - GRIPPER.finger_depth_m / 2
    expected = [
        (INTR.fx * (x - width_m / 2) / zp + INTR.cx, INTR.fy * y / zp + INTR.cy),
        (INTR.fx * (x + width_m / 2) / zp + INTR.cx, INTR.fy * y / zp + INTR.cy),
    ]
    np.testing.assert_allclose(seg[0], expected, rtol=1e-9, atol=1e-9)


@given(st.floats(-math.pi, math.pi), st.floats(0.3, 1.5))
def test_a_turn_about_the_optical_axis_turns_the_palm_in_the_image(angle_rad, z):
    seg = P.marker_segments_px(_markers((0.0, 0.0, z), 0.06, angle_rad).markers[1], INTR)
    (u0, v0), (u1, v1) = seg[0]
    # fx != fy: undo the pixel aspect before reading the angle
    got = math.atan2((v1 - v0) / INTR.fy, (u1 - u0) / INTR.fx)
    assert math.isclose(math.remainder(got - angle_rad, 2 * math.pi), 0.0, abs_tol=1e-9)


def test_rotation_of_is_a_rotation_and_normalises():
    q = new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=2 * math.sin(0.3), w=2 * math.cos(0.3))
    r = P.rotation_of(q)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(r[:2, :2], [[math.cos(0.6), -math.sin(0.6)], [math.sin(0.6), math.cos(0.6)]], atol=1e-12)
    assert np.array_equal(P.rotation_of(new("geometry_msgs/msg/Quaternion", w=0.0)), np.eye(3))


def test_draw_markers_colours_the_wireframe_only():
    bg = np.full((INTR.height, INTR.width, 3), 40, np.uint8)
    markers = _markers((0.0, 0.0, 0.6), 0.06)
    out = P.draw_markers(bg, markers, INTR)
    assert out.shape == bg.shape and np.array_equal(bg, np.full_like(bg, 40))  # the input is not changed
    changed = np.any(out != bg, axis=2)
    seg = P.marker_segments_px(markers.markers[1], INTR).reshape(-1, 2)
    assert all(changed[int(round(v)), int(round(u))] for u, v in seg if 0 <= u < INTR.width and 0 <= v < INTR.height)
    assert not changed[:10, :10].any() and not changed[-10:, -10:].any()  # the corners stay background
    green = out[changed].astype(int)
    assert np.all(green[:, 1] > green[:, 0])  # viable: green


def test_markers_behind_the_camera_and_deleteall_draw_nothing():
    bg = np.zeros((INTR.height, INTR.width, 3), np.uint8)
    behind = _markers((0.0, 0.0, -0.5))
    assert P.marker_segments_px(behind.markers[1], INTR).shape == (0, 2, 2)
    assert np.array_equal(P.draw_markers(bg, behind, INTR), bg)
    only_delete = new("visualization_msgs/msg/MarkerArray", markers=[behind.markers[0]])
    assert np.array_equal(P.draw_markers(bg, only_delete, INTR), bg)


def test_draw_markers_refuses_an_image_that_is_not_rgb():
    with pytest.raises(ValueError, match="rgb"):
        P.draw_markers(np.zeros((4, 4), np.uint8), _markers((0.0, 0.0, 0.6)), INTR)
