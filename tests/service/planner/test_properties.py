"""Property tests: equivariance of the plan under image rotation/translation, pose consistency, Eq. 23."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.planner import GripperSpec, PlannerParams, RGBDFrame, plan
from fuzzygrasp.service.planner import pose as ps
from fuzzygrasp.service.planner import quality as q
from tests.service.planner._scenes import scene

FEW = settings(max_examples=8, deadline=None)


def _angle_diff(a, b):
    return abs((a - b + math.pi / 2) % math.pi - math.pi / 2)


@FEW
@given(st.floats(-math.pi, math.pi))
def test_rotating_the_scene_rotates_the_grasp(yaw):
    sc = scene("bar", (320.0, 240.0), round(yaw, 3), 1)
    r = plan(sc.frame, sc.intrinsics, mask=sc.mask)
    assert r.viable
    assert _angle_diff(r.best.candidate.rect.angle_rad, round(yaw, 3) + math.pi / 2) < math.radians(3)


@FEW
@given(st.floats(-math.pi, math.pi))
def test_rotating_the_T_keeps_the_grasp_on_the_handle(yaw):
    yaw = round(yaw, 3)
    sc = scene("T", (320.0, 240.0), yaw, 2)
    r = plan(sc.frame, sc.intrinsics, params=PlannerParams(width_rule="eq21"), mask=sc.mask)  # the paper's K = 2
    assert r.k_chosen == {1: 2}
    d = np.asarray(r.best.candidate.rect.center_px) - (320.0, 240.0)
    assert d @ [math.cos(yaw), math.sin(yaw)] < 0  # the handle side
    assert _angle_diff(r.best.candidate.rect.angle_rad, yaw + math.pi / 2) < math.radians(4)


@FEW
@given(st.integers(-150, 150), st.integers(-100, 100))
def test_translating_the_image_moves_the_grasp_exactly(du, dv):
    sc = scene("T", (320.0, 240.0), 0.6, 3)
    base = plan(sc.frame, sc.intrinsics, params=PlannerParams(seed=4), mask=sc.mask)
    sh = lambda a: np.roll(a, (dv, du), axis=(0, 1))  # noqa: E731  (the table is flat: rolling is a translation)
    fr = RGBDFrame(sh(sc.frame.rgb), sh(sc.frame.depth_m))
    moved = plan(fr, sc.intrinsics, params=PlannerParams(seed=4), mask=sh(sc.mask))
    assert moved.k_chosen == base.k_chosen
    for a, b in zip(base.candidates, moved.candidates):
        np.testing.assert_allclose(np.asarray(b.rect.center_px) - a.rect.center_px, [du, dv], atol=1e-6)
        assert abs(a.rect.angle_rad - b.rect.angle_rad) < 1e-9 or _angle_diff(a.rect.angle_rad, b.rect.angle_rad) < 1e-9


@FEW
@given(st.sampled_from(["bar", "T", "ring"]), st.floats(-math.pi, math.pi), st.integers(0, 3))
def test_the_7d_pose_lies_under_the_rectangle_along_the_approach(kind, yaw, seed):
    sc = scene(kind, (300.0, 260.0), round(yaw, 3), seed)
    r = plan(sc.frame, sc.intrinsics, params=PlannerParams(seed=seed), mask=sc.mask)
    assert r.grasps
    for g in r.grasps:
        rect = g.candidate.rect
        R = ps.quaternion_to_rotation(g.quaternion_xyzw)
        pos, z = np.asarray(g.position_m), R[:, 2]
        # back along the approach, within the fingers' reach, the grasp is over the rectangle's opening:
        # inside its width across the closing line, and along the plates inside the window its top is
        # centred on (pose._top_along_points: max(1.5 width, height / 2) either side)
        c, o = np.asarray(rect.center_px), np.asarray(rect.opening_dir)
        ts = np.linspace(0.0, GripperSpec().finger_depth_m + ps.SUPPORT_PRESS_M, 201)
        rel = ps.project(pos[None] - ts[:, None] * z[None], sc.intrinsics) - c
        across, along = np.abs(rel @ o), np.abs(rel @ np.array([-o[1], o[0]]))
        half_along = max(1.5 * rect.width_px, rect.height_px / 2)
        assert bool(np.any((across <= rect.width_px / 2) & (along <= half_along + 0.5)))
        # gripper x projects along the rectangle's opening; z approaches away from the camera
        x2 = R[:2, 0] / np.linalg.norm(R[:2, 0])
        assert abs(float(x2 @ rect.opening_dir)) > 0.99
        assert R[2, 2] > 0.9
        assert 0 < g.width_m <= 0.085


@settings(max_examples=30, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-1.0, 1.0), st.floats(0.005, 0.2), st.floats(0.3, 2.0))
def test_ideal_antipodal_pair_scores_one(theta, phi, dist, depth):
    d = np.array([math.cos(theta) * math.cos(phi), math.sin(theta) * math.cos(phi), math.sin(phi)])
    p1 = np.array([0.0, 0.0, depth])
    p2 = p1 + dist * d
    assert q.antipodal_score(p1, p2, -d, d) == np.float64(1.0) or abs(q.antipodal_score(p1, p2, -d, d) - 1.0) < 1e-12
