"""IK on Baxter's left arm: reachable table poses within 2 mm; unreachable ones fail explicitly."""

import numpy as np
import pytest

from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.robot import Arm, IKError, IKResult, rotation_topdown


@pytest.fixture(scope="module")
def arm():
    return Arm(W.make_world(), seed=3)


@pytest.mark.parametrize("x", [0.58, 0.68, 0.76])
@pytest.mark.parametrize("y", [0.10, 0.2, 0.32])
def test_ik_reaches_table_poses_within_2mm(arm, x, y):
    for z in (W.TABLE_TOP_Z + 0.018, W.TABLE_TOP_Z + 0.14):
        yaw = 0.3 + 2.0 * x + y
        c = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        r = arm.solve_topdown(np.array([x, y, z]), c)
        assert isinstance(r, IKResult) and r.ok, r.message
        p, R = arm.fk(r.q)
        assert np.linalg.norm(p - [x, y, z]) < 2e-3
        assert np.all(r.q >= arm.lo - 1e-9) and np.all(r.q <= arm.hi + 1e-9)
        assert R[2, 2] < -0.999  # approach straight down
        assert abs(abs(float(R[:, 0] @ c)) - 1) < 1e-3  # closing along c (either sign)


def test_servos_track_the_ik_solution(arm):
    target = np.array([0.66, 0.2, W.TABLE_TOP_Z + 0.1])
    r = arm.solve_topdown(target, np.array([0.0, 1.0, 0.0]))
    assert r.ok
    arm.world.reset_home()
    arm.move_joints(r.q, 1.5, settle_s=0.5)
    p, _ = arm.eef_pose()
    assert np.linalg.norm(p - target) < 2e-3


@pytest.mark.parametrize("target", [(1.5, 0.2, 0.0), (0.68, 0.17, -0.9), (0.0, 0.0, 0.0), (-0.6, 0.3, 0.2)])
def test_unreachable_fails_explicitly(arm, target):
    r = arm.solve_topdown(np.array(target), np.array([1.0, 0.0, 0.0]))
    assert not r.ok
    assert r.pos_err_m > 2e-3 or "self-colliding" in r.message
    assert "unreachable" in r.message
    with pytest.raises(IKError) as ei:
        arm.solve_or_raise(np.array(target), rotation_topdown(np.array([1.0, 0.0, 0.0])))
    assert ei.value.result.ok is False


def test_bad_targets_are_typed_errors(arm):
    with pytest.raises(ValueError, match="p_target"):
        arm.solve(np.array([np.nan, 0, 0]), np.eye(3))
    with pytest.raises(ValueError, match="closing_dir_base"):
        rotation_topdown(np.array([0.0, 0.0, 1.0]))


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
