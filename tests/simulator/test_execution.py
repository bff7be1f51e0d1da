"""Verbatim execution: the controller runs exactly the 7-D grasp it is given (no image on the robot side)."""

import json

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.camera import T_base_camera
from fuzzygrasp.simulator.executor import (
    OPENING_MARGIN_M,
    PREGRASP_DIST_M,
    RETHINK,
    TCP_OFFSET,
    CameraGrasp,
    commanded_tcp,
    execute_grasp,
    measure_tcp_offset,
    plan_grasp,
    pose_error,
)
from fuzzygrasp.simulator.ik import rotation_topdown
from fuzzygrasp.simulator.objects import place_object
from fuzzygrasp.simulator.robot import Arm
from fuzzygrasp.simulator.trial import EXECUTION, TrialConfig, TrialRunner, perturb_calibration

_FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])


def _quat_xyzw(R: np.ndarray) -> tuple[float, float, float, float]:
    from fuzzygrasp.service.planner.pose import rotation_to_quaternion

    return rotation_to_quaternion(R)


def _camera_grasp(T_base_camera: np.ndarray, tips_base: np.ndarray, closing_base: np.ndarray, width_m: float):
    """A top-down grasp whose finger tips' midpoint is ``tips_base``, expressed in the camera frame."""
    G = np.eye(4)
    G[:3, :3] = rotation_topdown(closing_base)
    G[:3, 3] = tips_base
    Gc = np.linalg.inv(T_base_camera) @ G
    return CameraGrasp(tuple(float(v) for v in Gc[:3, 3]), _quat_xyzw(Gc[:3, :3]), width_m)


def _expected_tcp(grasp: CameraGrasp, T_est: np.ndarray, flip: bool) -> np.ndarray:
    G = grasp.matrix() @ _FLIP if flip else grasp.matrix()
    return T_est @ G @ TCP_OFFSET


@pytest.fixture(scope="module")
def box_world(box_xml):
    return W.make_world(box_xml)


def test_tcp_offset_matches_the_compiled_gripper(box_world):
    np.testing.assert_allclose(measure_tcp_offset(box_world), TCP_OFFSET, atol=5e-4)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1),
    st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
    st.booleans(),
)
def test_commanded_tcp_is_the_grasp_through_the_calibration_and_the_tcp_offset(q, p, flip):
    q = np.asarray(q) / np.linalg.norm(q)
    g = CameraGrasp((p[0], p[1], 0.9 + p[2]), tuple(float(c) for c in q), 0.03)
    T_est = perturb_calibration(np.eye(4), 0.005, 2.0, np.random.default_rng(0))
    T = commanded_tcp(g, T_est, RETHINK, flip)
    np.testing.assert_allclose(T, _expected_tcp(g, T_est, flip), atol=1e-12)
    # the grasp's origin (finger tips' midpoint) lies FINGERTIP_BELOW_EEF_M ahead of the TCP along the approach
    tips = T_est @ np.append(g.position_m, 1.0)
    np.testing.assert_allclose(T[:3, 3] + W.FINGERTIP_BELOW_EEF_M * T[:3, 2], tips[:3], atol=1e-12)
    # the twin turned about the approach keeps the approach axis and the origin
    T2 = commanded_tcp(g, T_est, RETHINK, not flip)
    np.testing.assert_allclose(T2[:3, 2], T[:3, 2], atol=1e-12)
    np.testing.assert_allclose(T2[:3, 3], T[:3, 3], atol=1e-12)
    np.testing.assert_allclose(T2[:3, 0], -T[:3, 0], atol=1e-12)


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"position_m": (0.0, float("nan"), 1.0)}, "position_m"),
        ({"position_m": (0.0, 1.0)}, "position_m"),
        ({"quaternion_xyzw": (0.0, 0.0, 0.0, 2.0)}, "quaternion_xyzw"),
        ({"width_m": -0.01}, "width_m"),
    ],
)
def test_a_bad_grasp_is_refused_naming_the_field(kw, field):
    args = {"position_m": (0.0, 0.0, 1.0), "quaternion_xyzw": (0.0, 0.0, 0.0, 1.0), "width_m": 0.03, **kw}
    with pytest.raises(ValueError, match=field):
        CameraGrasp(**args)


def test_opening_is_the_width_plus_the_fixed_margin():
    assert RETHINK.opening_m(0.03) == pytest.approx(0.03 + OPENING_MARGIN_M, abs=1e-12)
    assert RETHINK.opening_m(1.0) == pytest.approx(W.MAX_OPENING_M)
    assert RETHINK.opening_m(0.0) == pytest.approx(max(W.MIN_OPENING_M, OPENING_MARGIN_M))


@pytest.mark.slow
@pytest.mark.parametrize("yaw", [0.0, 1.2])
def test_the_grasp_is_executed_verbatim_through_the_believed_calibration(box_world, yaw):
    w = box_world
    arm = Arm(w)
    m, d = w.model, w.data
    mujoco.mj_resetData(m, d)
    w.reset_home()
    place_object(m, d, w.object_body, 0.68, 0.2, yaw, W.TABLE_TOP_Z)
    arm.wait(0.3)
    T_true = T_base_camera(m, d)
    T_est = perturb_calibration(T_true, 0.002, 0.5, np.random.default_rng([5, int(yaw * 10)]))
    # 2.5 cm below the box's 5 cm top, across its 4 cm side: well clear of the table, no guard stop
    tips = np.array([0.68, 0.2, W.TABLE_TOP_Z + 0.025])
    g = _camera_grasp(T_true, tips, np.array([np.cos(yaw), np.sin(yaw), 0.0]), 0.04)
    motion = plan_grasp(arm, g, T_est)
    assert motion.ok, motion.message
    np.testing.assert_allclose(motion.tcp_base, _expected_tcp(g, T_est, motion.symmetric_flip), atol=1e-9)
    # the pre-grasp is PREGRASP_DIST_M back along the commanded approach
    p_pre, R_pre = arm.fk(motion.q_pre)
    a = motion.tcp_base[:3, 2]
    np.testing.assert_allclose(p_pre, motion.tcp_base[:3, 3] - PREGRASP_DIST_M * a, atol=2e-3)
    ex = execute_grasp(w, arm, g, T_est, (w.object_body,), hold_s=3.0)
    np.testing.assert_allclose(ex.tcp_commanded_base, _expected_tcp(g, T_est, ex.symmetric_flip), atol=1e-9)
    assert ex.guard_stop_m is None and ex.tcp_reached_base is not None
    dp, dr = pose_error(ex.tcp_reached_base, ex.tcp_commanded_base)
    assert dp <= 0.002 and np.degrees(dr) <= 1.0, (dp, np.degrees(dr))
    assert ex.opening_m == pytest.approx(0.04 + OPENING_MARGIN_M)
    assert ex.success, ex
    assert w.warnings() == {}


@pytest.mark.slow
def test_a_grasp_into_the_table_is_stopped_by_the_force_guard(box_world):
    """Commanded 1 cm below the table beside the box: the descent stops on the tips' touch, short of it."""
    w = box_world
    arm = Arm(w)
    m, d = w.model, w.data
    mujoco.mj_resetData(m, d)
    w.reset_home()
    place_object(m, d, w.object_body, 0.68, 0.2, 0.0, W.TABLE_TOP_Z)
    arm.wait(0.3)
    T_true = T_base_camera(m, d)
    tips = np.array([0.68, 0.12, W.TABLE_TOP_Z - 0.01])
    g = _camera_grasp(T_true, tips, np.array([1.0, 0.0, 0.0]), 0.03)
    ex = execute_grasp(w, arm, g, T_true, (w.object_body,), hold_s=0.5)
    assert not ex.success and ex.reason == "missed"
    assert ex.guard_stop_m is not None and 0.005 <= ex.guard_stop_m <= 0.02
    assert ex.tcp_reached_base is not None
    # it stopped on the commanded approach line: off it by < 2 mm, the orientation within 1 deg
    off = ex.tcp_reached_base[:3, 3] - ex.tcp_commanded_base[:3, 3]
    a = ex.tcp_commanded_base[:3, 2]
    assert float(np.linalg.norm(off - (off @ a) * a)) <= 0.002
    assert np.degrees(pose_error(ex.tcp_reached_base, ex.tcp_commanded_base)[1]) <= 1.0


def _assert_path_reaches_the_waypoints(arm, motion):
    """Every planned configuration reaches its TCP waypoint (IK tolerance), joints step < the limit."""
    from fuzzygrasp.simulator.executor import MAX_JOINT_STEP_RAD, _waypoints
    from fuzzygrasp.simulator.ik import IK_POS_TOL_M, IK_ROT_TOL_RAD, rotation_angle_rad

    T = motion.tcp_base
    pre, down, lift = _waypoints(T)
    qs = [motion.q_pre, *motion.q_fast, *motion.q_slow]
    for q, p in zip(qs, [pre, *down], strict=True):
        p_q, R_q = arm.fk(q)
        assert np.linalg.norm(p_q - p) <= IK_POS_TOL_M and rotation_angle_rad(R_q, T[:3, :3]) <= IK_ROT_TOL_RAD
    for q, p in zip(motion.q_lift, lift, strict=True):
        assert np.linalg.norm(arm.fk(q)[0] - p) <= IK_POS_TOL_M
    steps = np.abs(np.diff(np.array(qs + list(motion.q_lift[:1])), axis=0)).max(axis=1)
    assert steps.max() <= MAX_JOINT_STEP_RAD
    assert all(arm.self_collision(q) is None for q in qs)


@pytest.mark.slow
def test_a_path_ik_cannot_find_from_the_pre_grasp_is_replanned_from_the_grasp_verbatim():
    """Near the edge of reach (x = 0.82 m, tips 4 cm above the table) the descent from the pre-grasp's
    IK solution has no solution for the arm's seed 0; planned from configurations at the grasp itself
    the same TCP waypoints are reached, and the commanded TCP is still T_est . pose . TCP offset."""
    w = W.make_world()
    G = np.eye(4)
    G[:3, :3] = rotation_topdown(np.array([np.cos(np.pi / 3), np.sin(np.pi / 3), 0.0]))
    G[:3, 3] = [0.82, 0.18, W.TABLE_TOP_Z + 0.04]
    g = CameraGrasp(tuple(G[:3, 3]), _quat_xyzw(G[:3, :3]), 0.03)
    mujoco.mj_resetData(w.model, w.data)
    w.reset_home()
    first = plan_grasp(Arm(w, seed=0), g, np.eye(4), replan=False)
    assert not first.ok and "unreachable" in first.message
    arm = Arm(w, seed=0)
    motion = plan_grasp(arm, g, np.eye(4))
    assert motion.ok, motion.message
    np.testing.assert_allclose(motion.tcp_base, _expected_tcp(g, np.eye(4), motion.symmetric_flip), atol=1e-12)
    _assert_path_reaches_the_waypoints(arm, motion)


@pytest.mark.slow
def test_a_trial_records_the_returned_commanded_and_reached_pose(box_xml):
    """A client-side (random-baseline) trial: the record holds the grasp as returned, the calibration the
    robot believed, and the commanded TCP = T_est . returned pose . TCP offset."""
    from fuzzygrasp.simulator.experiments import ExperimentConfig, config_dict, trial_entry

    runner = TrialRunner(W.make_world(box_xml), "box")
    try:
        recs = [
            runner.run(
                None, np.random.default_rng([11, i]), TrialConfig(planner="random", compare_standard=False, noise=False)
            )
            for i in range(3)
        ]
    finally:
        runner.close()
    executed = [r for r in recs if r.execution is not None]
    assert executed, [(r.reason, r.message) for r in recs]
    for r in executed:
        ex = r.execution
        assert ex.grasp_camera == r.candidate.grasp
        np.testing.assert_allclose(
            ex.tcp_commanded_base, _expected_tcp(ex.grasp_camera, r.T_base_camera_est, ex.symmetric_flip), atol=1e-9
        )
        e = json.loads(json.dumps(trial_entry("random", 0, r)))
        assert e["grasp_camera"]["position_m"] == list(ex.grasp_camera.position_m)
        assert e["grasp_camera"]["width_m"] == ex.grasp_camera.width_m
        np.testing.assert_allclose(e["tcp_commanded_base"]["position_m"], ex.tcp_commanded_base[:3, 3], atol=1e-12)
        assert e["tcp_reached_base"] is not None and len(e["tcp_reached_base"]["quaternion_xyzw"]) == 4
        np.testing.assert_allclose(e["T_base_camera_est"], r.T_base_camera_est, atol=1e-12)
    assert (
        config_dict(ExperimentConfig("box", 3, 11, "zenoh", "-", TrialConfig()))["execution"]
        == EXECUTION
        == "service_pose"
    )


@pytest.mark.slow
def test_a_registered_planner_runs_in_a_trial_and_is_executed_verbatim(box_xml):
    """register_planner: a client-side planner returning one fixed grasp above the box's middle."""
    from fuzzygrasp.simulator.trial import (
        CLIENT_SIDE_PLANNERS,
        PLANNERS,
        Candidate,
        PlanOutput,
        PlanRequest,
        register_planner,
    )

    world = W.make_world(box_xml)
    T_true = T_base_camera(world.model, world.data)

    def over_the_box(req: PlanRequest) -> PlanOutput:
        assert req.T_base_camera_est is not None and req.client is None
        box = world.data.body(world.object_body)
        tips = np.array([box.xpos[0], box.xpos[1], W.TABLE_TOP_Z + 0.02])
        c, s = box.xmat.reshape(3, 3)[:2, 0]
        g = _camera_grasp(T_true, tips, np.array([c, s, 0.0]), 0.04)
        return PlanOutput([Candidate(g, (0.0, 0.0), 0.0, 1.0, 0.5, 1.0, 1, "over_the_box")], plan_ms=0.0)

    with pytest.raises(ValueError, match="planner name"):
        register_planner("a,b", over_the_box)
    register_planner("over_the_box", over_the_box)
    runner = TrialRunner(world, "box")
    try:
        rec = runner.run(None, np.random.default_rng([12, 0]), TrialConfig(planner="over_the_box", noise=False))
    finally:
        runner.close()
        PLANNERS.pop("over_the_box")
        CLIENT_SIDE_PLANNERS.discard("over_the_box")
    assert rec.candidate is not None and rec.candidate.source == "over_the_box"
    ex = rec.execution
    np.testing.assert_allclose(
        ex.tcp_commanded_base, _expected_tcp(ex.grasp_camera, rec.T_base_camera_est, ex.symmetric_flip), atol=1e-9
    )
    assert rec.success, rec.message
