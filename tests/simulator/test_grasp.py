"""A scripted top-down grasp of a box lifts it >= 10 cm and holds it 3 s (no planner involved)."""

import numpy as np
import pytest

from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.objects import place_object
from fuzzygrasp.simulator.robot import Arm
from fuzzygrasp.simulator.trial import GraspTarget, execute_topdown


@pytest.mark.slow
@pytest.mark.parametrize("yaw", [0.0, 1.0])
def test_scripted_topdown_grasp_lifts_and_holds_a_box(box_xml, yaw):
    w = W.make_world(box_xml)
    arm = Arm(w)
    m, d = w.model, w.data
    place_object(m, d, w.object_body, 0.68, 0.2, yaw, W.TABLE_TOP_Z)
    arm.wait(0.3)
    z0 = float(d.body(w.object_body).xpos[2])
    top = W.TABLE_TOP_Z + 0.05
    closing = np.array([np.cos(yaw), np.sin(yaw), 0.0])  # across the box's 4 cm side
    target = GraspTarget(np.array([0.68, 0.2, top - 0.025]), closing, top, W.TABLE_TOP_Z, opening_m=0.06)
    out = execute_topdown(w, arm, w.object_body, target, hold_s=3.0)
    assert out.success, out
    assert float(d.body(w.object_body).xpos[2]) - z0 >= 0.10
    assert w.warnings() == {}


@pytest.mark.slow
def test_grasp_across_the_long_side_is_missed_or_collides(box_xml):
    """The box is 6 cm long: closing along it with a 5 cm opening lands a finger on the box."""
    w = W.make_world(box_xml)
    arm = Arm(w)
    place_object(w.model, w.data, w.object_body, 0.68, 0.2, 0.0, W.TABLE_TOP_Z)
    arm.wait(0.3)
    top = W.TABLE_TOP_Z + 0.05
    target = GraspTarget(
        np.array([0.68, 0.2, top - 0.025]), np.array([0.0, 1.0, 0.0]), top, W.TABLE_TOP_Z, opening_m=0.05
    )
    out = execute_topdown(w, arm, w.object_body, target, hold_s=1.0)
    assert not out.success and out.reason in ("collision", "missed")
