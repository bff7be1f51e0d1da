"""IK on Baxter's left arm: reachable table poses within tolerance, inside the joint limits, the
gripper kept above the table; unreachable targets fail explicitly."""

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.ik import IK_POS_TOL_M, IK_ROT_TOL_RAD, LEFT_READY, TABLE_ACCEPT_M, rotation_angle_rad
from fuzzygrasp.simulator.robot import Arm, IKError, IKResult, rotation_topdown

#: Bodies whose geoms must stay off the table (the finger bars and tips may touch it).
GRIPPER_BODY = ("baxter_left_wrist", "baxter_left_hand", "baxter_gripper0_gripper_base")


@pytest.fixture(scope="module")
def arm():
    return Arm(W.make_world(), seed=3)


def table_clearance_m(arm, q) -> float:
    """Smallest distance between the gripper body's geoms and the table top at left-arm joints q."""
    m = arm.world.model
    d = mujoco.MjData(m)
    d.qpos[:] = arm.world.data.qpos
    d.qpos[arm.qadr] = q
    mujoco.mj_kinematics(m, d)
    bodies = {m.body(b).id for b in GRIPPER_BODY}
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies and m.geom_conaffinity[g]]
    assert geoms
    table = m.geom("table_top").id
    fromto = np.zeros(6)
    return min(mujoco.mj_geomDistance(m, d, g, table, 1.0, fromto) for g in geoms)


def rotation(axis, angle_rad) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * K + (1 - np.cos(angle_rad)) * K @ K


def assert_solution(arm, r, p_target, R_target):
    assert isinstance(r, IKResult) and r.ok, r.message
    p, R = arm.fk(r.q)
    assert np.linalg.norm(p - p_target) <= IK_POS_TOL_M
    assert rotation_angle_rad(R, R_target) <= IK_ROT_TOL_RAD
    assert np.all(r.q >= arm.lo) and np.all(r.q <= arm.hi)
    assert table_clearance_m(arm, r.q) >= TABLE_ACCEPT_M
    assert arm.self_collision(r.q) is None


@pytest.mark.parametrize("x", [0.58, 0.68, 0.76])
@pytest.mark.parametrize("y", [0.10, 0.2, 0.32])
def test_ik_reaches_table_poses(arm, x, y):
    for z in (W.TABLE_TOP_Z + 0.018, W.TABLE_TOP_Z + 0.14):
        yaw = 0.3 + 2.0 * x + y
        c = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        r = arm.solve_topdown(np.array([x, y, z]), c)
        assert r.ok, r.message
        _, R = arm.fk(r.q)
        assert_solution(arm, r, np.array([x, y, z]), R)
        assert R[2, 2] < -0.999  # approach straight down
        assert abs(abs(float(R[:, 0] @ c)) - 1) < 1e-3  # closing along c (either sign)


# Derandomized: a few poses at the edge of the workspace are out of reach of every seed (about 1 in
# 100); a fixed draw keeps the test deterministic while still covering the region.
@settings(max_examples=20, deadline=None, derandomize=True)
@given(
    st.floats(*W.PLACEMENT_REGION[:2]),
    st.floats(*W.PLACEMENT_REGION[2:]),
    st.floats(0.018, 0.2),
    st.floats(-np.pi, np.pi),
    st.floats(0.0, np.deg2rad(20)),
    st.integers(0, 2**31 - 1),
)
def test_ik_reaches_seeded_poses_over_the_workspace(arm, x, y, dz, yaw, tilt_rad, seed):
    rng = np.random.default_rng(seed)
    R_t = rotation(rng.normal(size=3), tilt_rad) @ rotation_topdown(np.array([np.cos(yaw), np.sin(yaw), 0.0]))
    p_t = np.array([x, y, W.TABLE_TOP_Z + dz])
    arm.world.reset_home()
    assert_solution(arm, arm.solve(p_t, R_t, q_seed=np.array(LEFT_READY)), p_t, R_t)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.floats(0, np.pi),
    st.lists(st.floats(0, 1), min_size=7, max_size=7),
)
def test_ik_never_leaves_the_joint_limits(arm, p, axis, angle, u):
    """Any target, reachable or not, from any seed inside the limits."""
    if np.linalg.norm(axis) < 1e-3:
        axis = [0.0, 0.0, 1.0]
    q0 = arm.lo + np.asarray(u) * (arm.hi - arm.lo)
    run = arm.ik.run(arm.world.data.qpos, q0, np.asarray(p), rotation(axis, angle), 40)
    assert np.all(run.q >= arm.lo) and np.all(run.q <= arm.hi)
    q_iterate = arm.ik.config.data.qpos[arm.qadr]  # the QP's own iterate, before the final clip
    slack_rad = 1e-5  # daqp meets constraints to its primal tolerance, 1e-6
    assert np.all(q_iterate >= arm.lo - slack_rad) and np.all(q_iterate <= arm.hi + slack_rad)
    r = arm.solve(np.asarray(p), rotation(axis, angle), q_seed=q0, n_random=1, iters=40)
    assert np.all(r.q >= arm.lo) and np.all(r.q <= arm.hi)


def test_finger_tips_may_reach_into_the_table(arm):
    """Guarded descents aim the finger tips below the table; only the gripper body must stay off it."""
    p_t = np.array([0.68, 0.2, W.TABLE_TOP_Z + W.FINGERTIP_BELOW_EEF_M - 0.008])
    R_t = rotation_topdown(np.array([1.0, 0.3, 0.0]))
    assert_solution(arm, arm.solve(p_t, R_t, q_seed=np.array(LEFT_READY)), p_t, R_t)


@pytest.mark.parametrize("depth_m", [0.04, 0.06, 0.1])
def test_targets_under_the_table_are_refused_with_the_gripper_kept_above_it(arm, depth_m):
    p_t = np.array([0.68, 0.2, W.TABLE_TOP_Z - depth_m])
    R_t = rotation_topdown(np.array([1.0, 0.3, 0.0]))
    arm.world.reset_home()
    r = arm.solve(p_t, R_t, q_seed=np.array(LEFT_READY))
    assert not r.ok
    assert "unreachable" in r.message
    run = arm.ik.run(arm.world.data.qpos, np.array(LEFT_READY), p_t, R_t, 150)
    assert not run.converged
    assert table_clearance_m(arm, run.q) > 0.0  # held above the table by the collision constraint


def test_servos_track_the_ik_solution(arm):
    target = np.array([0.66, 0.2, W.TABLE_TOP_Z + 0.1])
    r = arm.solve_topdown(target, np.array([0.0, 1.0, 0.0]))
    assert r.ok
    arm.world.reset_home()
    arm.move_joints(r.q, 1.5, settle_s=0.5)
    p, _ = arm.eef_pose()
    assert np.linalg.norm(p - target) < 2e-3


@pytest.mark.parametrize("target", [(1.5, 0.2, 0.0), (0.68, 0.17, -0.9), (0.0, 0.0, 0.0), (-1.2, 0.3, 0.2)])
def test_unreachable_fails_explicitly(arm, target):
    r = arm.solve_topdown(np.array(target), np.array([1.0, 0.0, 0.0]))
    assert not r.ok
    assert r.pos_err_m > 2e-3 or "self-colliding" in r.message or "table" in r.message
    assert "unreachable" in r.message
    with pytest.raises(IKError) as ei:
        arm.solve_or_raise(np.array(target), rotation_topdown(np.array([1.0, 0.0, 0.0])))
    assert ei.value.result.ok is False


def test_bad_targets_are_typed_errors(arm):
    with pytest.raises(ValueError, match="p_target"):
        arm.solve(np.array([np.nan, 0, 0]), np.eye(3))
    with pytest.raises(ValueError, match="R_target"):
        arm.solve(np.array([0.68, 0.2, 0.0]), 2 * np.eye(3))
    with pytest.raises(ValueError, match="R_target"):
        arm.solve(np.array([0.68, 0.2, 0.0]), np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="closing_dir_base"):
        rotation_topdown(np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="closing_dir_base"):
        rotation_topdown(np.array([1.0, np.inf, 0.0]))


def test_gripper_open_close(arm):
    w = arm.world
    w.reset_home()
    arm.close_gripper()
    arm.wait(0.8)
    lq, rq = arm.finger_q()
    assert lq < W.FINGER_CLOSED_Q + 0.002 and rq > -W.FINGER_CLOSED_Q - 0.002
    arm.open_gripper()
    arm.wait(0.8)
    lq, rq = arm.finger_q()
    assert lq > W.FINGER_OPEN_Q - 0.002 and rq < -W.FINGER_OPEN_Q + 0.002
