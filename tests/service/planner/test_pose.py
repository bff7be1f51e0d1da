"""Eq. 1 and the rectangle -> 7-D grasp conversion."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.planner import GraspRectangle, GripperSpec
from fuzzygrasp.service.planner import pose as ps
from fuzzygrasp.service.planner import rectangles as rc
from fuzzygrasp.service.planner.objectview import ObjectView
from tests.service.planner._scenes import default_intrinsics, scene

INTR = default_intrinsics()


@settings(max_examples=25, deadline=None)
@given(st.floats(0, 639), st.floats(0, 479), st.floats(0.2, 3.0))
def test_back_projection_eq1_round_trips(u, v, d):
    p = ps.back_project(u, v, d, INTR)
    assert p[2] == pytest.approx(d)
    assert p[0] == pytest.approx(d * (u - INTR.cx) / INTR.fx)
    np.testing.assert_allclose(ps.project(p, INTR), [u, v], atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_quaternion_round_trip(q):
    q = np.asarray(q) / np.linalg.norm(q)
    R = ps.quaternion_to_rotation(q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)
    q2 = np.asarray(ps.rotation_to_quaternion(R))
    assert abs(abs(float(q2 @ q)) - 1.0) < 1e-9


def _bar_grasp(yaw=0.3):
    sc = scene("bar", yaw=yaw, noise=False)
    m = sc.object_masks[0]
    view = ObjectView(m, sc.frame.depth_m)
    rect = GraspRectangle((320.0, 240.0), yaw + math.pi / 2, 35.0, 17.0)
    d = rc.object_depth_at(rect, view)
    return sc, view, rect, d, ps.grasp_pose(rect, d, view, INTR, GripperSpec())


def test_pose_axes_and_tips_down_to_the_support():
    sc, view, rect, d, (pos, quat, width, R) = _bar_grasp()
    np.testing.assert_allclose(R, ps.quaternion_to_rotation(quat), atol=1e-9)
    x, y, z = R[:, 0], R[:, 1], R[:, 2]
    assert z == pytest.approx([0, 0, 1], abs=1e-6)  # top-down: approach along the optical axis, into the table
    # gripper x (opening) projects onto the rectangle's opening direction
    assert abs(float(x[:2] @ rect.opening_dir)) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(np.cross(x, y), z, atol=1e-9)
    # the bar is 2.5 cm tall (top at 0.825 m, table at 0.85 m), less than the fingers' reach:
    # the finger tips aim SUPPORT_PRESS_M into the table, under the centre (the bar is symmetric about it)
    assert d == pytest.approx(0.825, abs=1e-6)
    assert pos[2] == pytest.approx(0.85 + ps.SUPPORT_PRESS_M, abs=1e-3)
    np.testing.assert_allclose(ps.project(np.asarray(pos), INTR), rect.center_px, atol=0.5)
    # the opening is the rectangle's width on the top (top-down: Eq. 1 at the top's depth)
    assert width == pytest.approx(rc.metric_width(rect, d, INTR), rel=1e-6)


def test_width_is_capped_and_support_plane_is_used():
    sc, view, rect, d, _ = _bar_grasp()
    wide = GraspRectangle(rect.center_px, rect.angle_rad, 200.0, 40.0)
    _, _, width, _ = ps.grasp_pose(wide, d, view, INTR, GripperSpec(max_opening_m=0.05))
    assert width == 0.05
    pos, _, _, R = ps.grasp_pose(rect, d, view, INTR, GripperSpec(), support_plane=sc.table_plane)
    assert pos[2] == pytest.approx(0.85 + ps.SUPPORT_PRESS_M, abs=1e-3)
    assert R[:, 2] == pytest.approx([0, 0, 1], abs=1e-6)


def test_tilted_surface_normal():
    # a plane z = 0.8 + 0.2 x seen by the camera: normal (0.2, 0, -1)/|.| towards the camera
    v, u = np.mgrid[0:480, 0:640].astype(float)
    rx = (u - INTR.cx) / INTR.fx
    z = 0.8 / (1 - 0.2 * rx)
    m = np.zeros((480, 640), bool)
    m[200:280, 280:360] = True
    view = ObjectView(m, z.astype(np.float32))
    rect = GraspRectangle((320.0, 240.0), 0.0, 60.0, 30.0)
    n = ps.surface_normal(rect, view, INTR, 0.8)
    expect = np.array([0.2, 0, -1]) / math.sqrt(1.04)
    np.testing.assert_allclose(n, expect, atol=2e-3)


def test_grasp_is_no_deeper_than_the_fingers_reach_below_the_top():
    """A tall object: the support is out of the fingers' reach, so the tips go finger_depth_m below the top."""
    m = np.zeros((480, 640), bool)
    m[220:260, 300:340] = True
    depth = np.full(m.shape, 1.0, np.float32)  # the table, 1 m away
    depth[m] = 0.75  # a 25 cm tall box
    view = ObjectView(m, depth)
    rect = GraspRectangle((320.0, 240.0), 0.0, 50.0, 25.0)
    plane = (0.0, 0.0, -1.0, 1.0)  # z = 1 m, normal toward the camera
    for fd in (0.03, 0.06):
        pos, _, _, R = ps.grasp_pose(rect, 0.75, view, INTR, GripperSpec(finger_depth_m=fd), support_plane=plane)
        assert pos[2] == pytest.approx(0.75 + fd, abs=1e-9)
        # centred on the object's extent across the closing line (x) and along the plates (y): pixels
        # 300..339 and rows 220..259 (centres 319.5, 239.5), straight below (along the approach) that top point
        uv = ps.project(np.asarray(pos) - fd * R[:, 2], INTR)
        assert abs(uv[0] - 319.5) < 0.6 and abs(uv[1] - 239.5) < 0.6
    # fingers longer than the object is tall: SUPPORT_PRESS_M into the support
    pos, _, _, _ = ps.grasp_pose(rect, 0.75, view, INTR, GripperSpec(finger_depth_m=0.3), support_plane=plane)
    assert pos[2] == pytest.approx(1.0 + ps.SUPPORT_PRESS_M, abs=1e-9)
    # off the optical axis the reach is measured along the approach (top-down, z), not along the ray
    off = GraspRectangle((500.0, 240.0), 0.0, 50.0, 25.0)
    m2 = np.zeros_like(m)
    m2[220:260, 480:520] = True
    d2 = np.where(m2, np.float32(0.75), np.float32(1.0))
    pos, _, _, R = ps.grasp_pose(
        off, 0.75, ObjectView(m2, d2), INTR, GripperSpec(finger_depth_m=0.04), support_plane=plane
    )
    assert R[:, 2] == pytest.approx([0, 0, 1], abs=1e-6)
    assert pos[2] - 0.75 == pytest.approx(0.04, abs=1e-9)


def _oblique_box_scene(yaw: float, cx_m: float, cy_m: float, half=(0.02, 0.03, 0.025)):
    """A box on a table seen from 0.93 m at ~36 deg from the vertical: depth by ray casting (camera frame),
    the box's mask, the table plane (camera frame) and the box in the table frame (x right, y away, z up)."""
    o = np.array([0.0, -0.55, 0.75])  # the camera in the table frame, looking at the table frame's origin
    zc = -o / np.linalg.norm(o)
    xc = np.array([1.0, 0.0, 0.0])
    yc = np.cross(zc, xc)
    R = np.column_stack([xc, yc, zc])  # table <- camera
    v, u = np.mgrid[0:480, 0:640].astype(float)
    rays = np.stack([(u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, np.ones_like(u)], -1) @ R.T
    t_table = -o[2] / rays[..., 2]
    c, s = math.cos(yaw), math.sin(yaw)
    Rb = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # table <- box
    ob = Rb.T @ (o - np.array([cx_m, cy_m, half[2]]))
    db = rays @ Rb
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-np.asarray(half) - ob) / db
        t2 = (np.asarray(half) - ob) / db
    t_near = np.nanmax(np.minimum(t1, t2), axis=-1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=-1)
    hit = (t_near <= t_far) & (t_near > 0)
    t = np.where(hit, t_near, t_table)
    depth = (t * (rays @ zc)).astype(np.float32)  # z-depth: the hit point's camera z (rays have camera z = 1)
    n_cam = R.T @ np.array([0.0, 0.0, 1.0])
    plane = (*n_cam, -float(n_cam @ (R.T @ (-o))))
    return hit, depth, plane, R, o, Rb


@settings(max_examples=12, deadline=None)
@given(st.floats(-math.pi / 2, math.pi / 2), st.floats(-0.08, 0.08), st.floats(-0.06, 0.06))
def test_an_oblique_view_puts_the_grasp_on_the_box_not_on_its_image_centroid(yaw, cx_m, cy_m):
    """The rectangle's centre (the mask's centroid) is pulled toward the camera by the visible side face; the
    grasp must still close across the box's middle, come down along the table's normal and reach the table."""
    mask, depth, plane, R, o, Rb = _oblique_box_scene(yaw, cx_m, cy_m)
    vs, us = np.nonzero(mask)
    centre = (float(us.mean()), float(vs.mean()))
    closing_t = Rb[:, 0]  # across the box's 4 cm side
    # the closing line in the image: project the box's top centre +- the closing direction
    top_t = np.array([cx_m, cy_m, 0.05])
    a, b = (ps.project(R.T @ (top_t + s_ * 0.03 * closing_t - o), INTR) for s_ in (-1.0, 1.0))
    ang = math.atan2(b[1] - a[1], b[0] - a[0])
    w_px = float(np.linalg.norm(b - a))
    rect = GraspRectangle(centre, ang, w_px, w_px / 2)
    view = ObjectView(mask, depth)
    d = rc.object_depth_at(rect, view)
    pos, quat, width, Rg = ps.grasp_pose(rect, d, view, INTR, GripperSpec(), support_plane=plane)
    p_t = R @ np.asarray(pos) + o  # the grasp in the table frame
    z_t = R @ Rg[:, 2]
    np.testing.assert_allclose(z_t, [0.0, 0.0, -1.0], atol=1e-6)  # straight down the table's normal
    off = p_t[:2] - np.array([cx_m, cy_m])
    across = float(off @ closing_t[:2])
    assert abs(across) <= 0.002, f"{across * 1000:.1f} mm off the box's middle across the closing line"
    assert p_t[2] == pytest.approx(0.05 - GripperSpec().finger_depth_m, abs=0.003)  # 4 cm down from the 5 cm top
    # the naive point, the centroid's ray on the top, is biased: the test has a bias to remove
    naive = R @ ps.back_project(*centre, float(depth[int(round(centre[1])), int(round(centre[0]))]), INTR) + o
    assert float(np.linalg.norm(naive[:2] - [cx_m, cy_m])) > 0.003


@settings(max_examples=20, deadline=None)
@given(
    st.floats(-math.pi / 2, math.pi / 2),
    st.floats(-0.06, 0.06),
    st.lists(
        st.tuples(
            st.floats(-40, 40), st.floats(-40, 40), st.floats(-math.pi, math.pi), st.floats(2, 120), st.floats(2, 60)
        ),
        min_size=2,
        max_size=8,
    ),
)
def test_grasp_poses_of_an_object_are_its_grasp_poses_one_by_one(yaw, cx_m, rects):
    """The batched poses of one object's rectangles equal grasp_pose per rectangle (to rounding), on an oblique
    box with its support plane, rectangles anywhere near it, across it and off it (too few points, none)."""
    mask, depth, plane, *_ = _oblique_box_scene(yaw, cx_m, 0.0)
    vs, us = np.nonzero(mask)
    cu, cv = float(us.mean()), float(vs.mean())
    view = ObjectView(mask, depth)
    rs = [GraspRectangle((cu + du, cv + dv), a, w, h) for du, dv, a, w, h in rects]
    ds = [float(depth[int(round(r.center_px[1])), int(round(r.center_px[0]))]) for r in rs]
    grip = GripperSpec(finger_depth_m=0.03)
    batch = ps.grasp_poses(rs, ds, view, INTR, grip, support_plane=plane)
    assert len(batch) == len(rs)
    for r, d, (pos, quat, width, R) in zip(rs, ds, batch):
        pos1, quat1, width1, R1 = ps.grasp_pose(r, d, view, INTR, grip, support_plane=plane)
        np.testing.assert_allclose(pos, pos1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(quat, quat1, rtol=0, atol=1e-12)
        assert width == pytest.approx(width1, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(R, R1, rtol=0, atol=1e-12)


def _oblique_cylinder_scene(cx_m: float, cy_m: float, radius_m: float, height_m: float):
    """A standing cylinder on a table seen as in :func:`_oblique_box_scene`: depth by ray casting, its mask,
    the table plane (camera frame), the camera's rotation (table <- camera) and position (table frame)."""
    o = np.array([0.0, -0.55, 0.75])
    zc = -o / np.linalg.norm(o)
    xc = np.array([1.0, 0.0, 0.0])
    R = np.column_stack([xc, np.cross(zc, xc), zc])
    v, u = np.mgrid[0:480, 0:640].astype(float)
    rays = np.stack([(u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, np.ones_like(u)], -1) @ R.T
    t_table = -o[2] / rays[..., 2]
    t_top = (height_m - o[2]) / rays[..., 2]  # the top disc
    p_top = o[:2] + t_top[..., None] * rays[..., :2]
    on_top = np.sum((p_top - [cx_m, cy_m]) ** 2, -1) <= radius_m**2
    a = rays[..., 0] ** 2 + rays[..., 1] ** 2  # the side: |o_xy + t d_xy - c|^2 = r^2, nearer root
    b = 2 * ((o[0] - cx_m) * rays[..., 0] + (o[1] - cy_m) * rays[..., 1])
    c = (o[0] - cx_m) ** 2 + (o[1] - cy_m) ** 2 - radius_m**2
    disc = b * b - 4 * a * c
    t_side = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
    z_side = o[2] + t_side * rays[..., 2]
    on_side = (disc >= 0) & (z_side >= 0) & (z_side <= height_m)
    t = np.where(on_top, t_top, np.where(on_side, t_side, t_table))
    depth = (t * (rays @ zc)).astype(np.float32)
    n_cam = R.T @ np.array([0.0, 0.0, 1.0])
    plane = (*n_cam, -float(n_cam @ (R.T @ (-o))))
    return on_top | on_side, depth, plane, R, o


@settings(max_examples=12, deadline=None)
@given(st.floats(-0.08, 0.08), st.floats(-0.06, 0.06), st.floats(0.012, 0.03), st.floats(0.05, 0.12))
def test_an_oblique_view_puts_the_grasp_on_a_standing_cylinders_axis(cx_m, cy_m, radius_m, height_m):
    """Eq. 21's rectangle of a standing cylinder seen obliquely is centred on the mask, whose side face pulls
    it toward the camera along the plates; closing there the plates meet a chord near the rim. The grasp must
    close through the axis: within 3 mm of it across the closing line and along the plates."""
    mask, depth, plane, R, o = _oblique_cylinder_scene(cx_m, cy_m, radius_m, height_m)
    vs, us = np.nonzero(mask)
    centre = (float(us.mean()), float(vs.mean()))
    evals, evecs = np.linalg.eigh(np.cov(np.stack([us, vs]).astype(float)))
    rect = GraspRectangle(
        centre, math.atan2(evecs[1, 0], evecs[0, 0]), 5 * math.sqrt(evals[0]), 2.5 * math.sqrt(evals[0])
    )
    view = ObjectView(mask, depth)
    d = rc.object_depth_at(rect, view)
    for batch in (False, True):
        if batch:  # the pipeline's path: the object's rectangles posed together
            pos = ps.grasp_poses([rect, rect], [d, d], view, INTR, GripperSpec(), support_plane=plane)[0][0]
        else:
            pos = ps.grasp_pose(rect, d, view, INTR, GripperSpec(), support_plane=plane)[0]
        p_t = R @ np.asarray(pos) + o
        off_mm = 1000 * float(np.linalg.norm(p_t[:2] - [cx_m, cy_m]))
        assert off_mm <= 3.0, f"{off_mm:.1f} mm off the axis (radius {radius_m * 1000:.0f} mm)"
    # the naive point, the centroid's ray on the top plane, is biased along the plates: a bias to remove
    top_cam = ps._on_plane(*centre, INTR, np.asarray(plane[:3]), height_m - plane[3])
    naive = R @ top_cam + o
    assert float(np.linalg.norm(naive[:2] - [cx_m, cy_m])) > 0.004
