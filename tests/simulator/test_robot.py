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
        r = arm.solve_topdown(np.array([x, y, z]), c, rng=np.random.default_rng(0))
        assert r.ok, r.message
        _, R = arm.fk(r.q)
        assert_solution(arm, r, np.array([x, y, z]), R)
        assert R[2, 2] < -0.999  # approach straight down
        assert abs(abs(float(R[:, 0] @ c)) - 1) < 1e-3  # closing along c (either sign)


#: The workspace sample: poses over the placement region, 1.8 to 20 cm above the table, any yaw,
#: tipped up to 20 deg about a random axis. A fixed draw (not hypothesis: even with
#: ``derandomize=True`` its draws mix in number constants mined from every project module imported
#: so far, so earlier test modules changed the examples) and each pose solved with its own seeded
#: generator (not the module's shared Arm, whose generator every solve advances).
WORKSPACE_SAMPLE_SEED = 20261217
N_WORKSPACE_POSES = 60
#: The edge of the workspace: grasps tipped more than about 12 deg near the torso side of the region
#: (x >= 0.69 m, y <= 0.2 m) can need the elbow inside the base. Of 3000 poses drawn from the
#: sample's distribution, 10 were out of reach of 20 generators x 8 seeds (each one reachable
#: top-down), about 1 in 300; 8 more were missed by their first generator only.
EDGE_POSE = (0.75, 0.125, 0.125, 0.0, 0.25, 1)  # x, y, dz (m), yaw, tilt (rad), axis seed: CI's shrunk failure


def tilted_pose(x, y, dz, yaw, tilt_rad, axis_seed) -> tuple[np.ndarray, np.ndarray]:
    """Target (p, R): top-down closing along yaw, tipped tilt_rad about a random axis."""
    axis = np.random.default_rng(axis_seed).normal(size=3)
    R = rotation(axis, tilt_rad) @ rotation_topdown(np.array([np.cos(yaw), np.sin(yaw), 0.0]))
    return np.array([x, y, W.TABLE_TOP_Z + dz]), R


def workspace_pose(i: int) -> tuple[np.ndarray, np.ndarray]:
    g = np.random.default_rng([WORKSPACE_SAMPLE_SEED, i])
    x, y = g.uniform(*W.PLACEMENT_REGION[:2]), g.uniform(*W.PLACEMENT_REGION[2:])
    dz, yaw, tilt_rad = g.uniform(0.018, 0.2), g.uniform(-np.pi, np.pi), g.uniform(0.0, np.deg2rad(20))
    return tilted_pose(x, y, dz, yaw, tilt_rad, g.integers(2**31))


@pytest.mark.parametrize("i", range(N_WORKSPACE_POSES))
def test_ik_reaches_seeded_poses_over_the_workspace(arm, i):
    p_t, R_t = workspace_pose(i)
    arm.world.reset_home()
    r = arm.solve(p_t, R_t, q_seed=np.array(LEFT_READY), rng=np.random.default_rng([WORKSPACE_SAMPLE_SEED, i]))
    assert_solution(arm, r, p_t, R_t)


def test_tilted_poses_beside_the_torso_are_refused_as_self_colliding(arm):
    """EDGE_POSE is out of reach: from 300 seeds IK hit it exactly 65 times, every time with the
    elbow (baxter_left_e0) into the base link, and stalled >= 0.8 mm short (held off the base by the
    self-collision constraint) the rest. The same point is reached top-down and tipped 12 deg."""
    x, y, dz, yaw, tilt_rad, axis_seed = EDGE_POSE
    p_t, R_t = tilted_pose(*EDGE_POSE)
    arm.world.reset_home()
    r = arm.solve(p_t, R_t, q_seed=np.array(LEFT_READY), rng=np.random.default_rng(0))
    assert not r.ok
    assert "unreachable" in r.message and "self-colliding" in r.message
    assert r.pos_err_m <= IK_POS_TOL_M and r.rot_err_rad <= IK_ROT_TOL_RAD  # reached, then refused
    assert arm.self_collision(r.q) is not None
    for tilt in (0.0, np.deg2rad(12)):
        p, R = tilted_pose(x, y, dz, yaw, tilt, axis_seed)
        assert_solution(arm, arm.solve(p, R, q_seed=np.array(LEFT_READY), rng=np.random.default_rng(0)), p, R)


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
    r = arm.solve(np.asarray(p), rotation(axis, angle), q_seed=q0, n_random=1, iters=40, rng=np.random.default_rng(0))
    assert np.all(r.q >= arm.lo) and np.all(r.q <= arm.hi)


def test_finger_tips_may_reach_into_the_table(arm):
    """Guarded descents aim the finger tips below the table; only the gripper body must stay off it."""
    p_t = np.array([0.68, 0.2, W.TABLE_TOP_Z + W.FINGERTIP_BELOW_EEF_M - 0.008])
    R_t = rotation_topdown(np.array([1.0, 0.3, 0.0]))
    assert_solution(arm, arm.solve(p_t, R_t, q_seed=np.array(LEFT_READY), rng=np.random.default_rng(0)), p_t, R_t)


@pytest.mark.parametrize("depth_m", [0.04, 0.06, 0.1])
def test_targets_under_the_table_are_refused_with_the_gripper_kept_above_it(arm, depth_m):
    p_t = np.array([0.68, 0.2, W.TABLE_TOP_Z - depth_m])
    R_t = rotation_topdown(np.array([1.0, 0.3, 0.0]))
    arm.world.reset_home()
    r = arm.solve(p_t, R_t, q_seed=np.array(LEFT_READY), rng=np.random.default_rng(0))
    assert not r.ok
    assert "unreachable" in r.message
    run = arm.ik.run(arm.world.data.qpos, np.array(LEFT_READY), p_t, R_t, 150)
    assert not run.converged
    assert table_clearance_m(arm, run.q) > 0.0  # held above the table by the collision constraint


def test_servos_track_the_ik_solution(arm):
    target = np.array([0.66, 0.2, W.TABLE_TOP_Z + 0.1])
    r = arm.solve_topdown(target, np.array([0.0, 1.0, 0.0]), rng=np.random.default_rng(0))
    assert r.ok
    arm.world.reset_home()
    arm.move_joints(r.q, 1.5, settle_s=0.5)
    p, _ = arm.eef_pose()
    assert np.linalg.norm(p - target) < 2e-3


@pytest.mark.parametrize("target", [(1.5, 0.2, 0.0), (0.68, 0.17, -0.9), (0.0, 0.0, 0.0), (-1.2, 0.3, 0.2)])
def test_unreachable_fails_explicitly(arm, target):
    r = arm.solve_topdown(np.array(target), np.array([1.0, 0.0, 0.0]), rng=np.random.default_rng(0))
    assert not r.ok
    assert r.pos_err_m > 2e-3 or "self-colliding" in r.message or "table" in r.message
    assert "unreachable" in r.message
    with pytest.raises(IKError) as ei:
        arm.solve_or_raise(np.array(target), rotation_topdown(np.array([1.0, 0.0, 0.0])), rng=np.random.default_rng(0))
    assert ei.value.result.ok is False


def test_solutions_are_distinct_accepted_configurations_nearest_first(arm):
    arm.world.reset_home()
    p_t = np.array([0.7, 0.2, W.TABLE_TOP_Z + 0.05])
    R_t = rotation_topdown(np.array([0.6, 0.8, 0.0]))
    sols = arm.solutions(p_t, R_t, np.random.default_rng(4), n_random=6)
    assert len(sols) >= 2
    for r in sols:
        assert_solution(arm, r, p_t, R_t)
    for i, a in enumerate(sols):
        for b in sols[i + 1 :]:
            assert np.max(np.abs(a.q - b.q)) > 0.1
    dist = [float(np.linalg.norm(r.q - arm.q)) for r in sols]
    assert dist == sorted(dist)
    assert arm.solutions(np.array([1.5, 0.2, 0.0]), R_t, np.random.default_rng(4), n_random=2) == []
    with pytest.raises(ValueError, match="p_target"):
        arm.solutions(np.array([np.nan, 0, 0]), R_t, np.random.default_rng(4))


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
