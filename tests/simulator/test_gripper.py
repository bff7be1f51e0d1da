"""The gripper as the simulator models and declares it (issue #4: the scissors' 8 mm loop bars).

* The close is force-limited: an 8 mm bar is squeezed with the full 20 N per finger, both pads on it
  (robosuite's position servo stopped 1-2 mm short with ~0 N).
* The finger's footprint along the closing line is measured on the compiled model, and the plate
  the simulator declares to the planner covers where the executed finger comes down.
* Every built-in object is one piece (the scissors had a 16 mm gap between blades and loops).
"""

import mujoco
import numpy as np
import pytest

from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.objects import BUILTIN_DIR, place_object
from fuzzygrasp.simulator.robot import Arm
from fuzzygrasp.simulator.trial import OPENING_MARGIN_M, GraspTarget, execute_topdown, gripper_spec_kwargs

BAR_XML = """<mujoco model="bar">
  <worldbody>
    <body name="bar">
      <geom name="bar" type="box" size="0.004 0.03 0.005" pos="0 0 0.005" rgba="0.1 0.6 0.25 1" mass="0.05"/>
    </body>
  </worldbody>
</mujoco>
"""


def _pad_gap_m(world: W.World) -> float:
    m, d = world.model, world.data
    ql = float(d.qpos[m.jnt_qposadr[m.joint(W.FINGER_JOINTS[0]).id]])
    qr = float(d.qpos[m.jnt_qposadr[m.joint(W.FINGER_JOINTS[1]).id]])
    return W.MAX_OPENING_M - (W.FINGER_OPEN_Q - ql) - (W.FINGER_OPEN_Q + qr)


def test_finger_footprint_is_measured_on_the_model():
    along, across = W.finger_footprint_m(W.make_world())
    assert along == pytest.approx(W.FINGER_FOOTPRINT_M, abs=2e-4)
    assert across == pytest.approx(W.PLATE_LENGTH_M, abs=5e-4)
    assert along > W.PLATE_WIDTH_M + 0.005  # the finger bar, not just the 8 mm tip


def test_declared_plate_covers_the_executed_finger():
    from fuzzygrasp.client import GripperSpec

    spec = gripper_spec_kwargs()
    along, across = W.finger_footprint_m(W.make_world())
    # The pads land OPENING_MARGIN_M / 2 outside the rectangle's short sides; the finger reaches
    # its footprint further out. The planner's plate rule must see all of it.
    assert spec["plate_width_m"] >= OPENING_MARGIN_M / 2 + along - 1e-4
    assert spec["plate_length_m"] >= across - 5e-4
    assert spec["max_opening_m"] == pytest.approx(W.MAX_OPENING_M, abs=1e-4)
    GripperSpec(**spec)  # the wire type accepts it


def test_closed_gripper_with_nothing_reaches_its_limit():
    w = W.make_world()
    arm = Arm(w)
    arm.close_gripper()
    arm.wait(0.8)
    # at the limit (the soft joint limit gives ~0.5 mm under the full 20 N), not stuck short of it
    assert W.MIN_OPENING_M - 0.002 < _pad_gap_m(w) < W.MIN_OPENING_M + 3e-4
    assert w.warnings() == {}


@pytest.mark.slow
def test_force_limited_close_squeezes_an_8mm_bar_with_both_pads(tmp_path):
    path = tmp_path / "bar.xml"
    path.write_text(BAR_XML)
    w = W.make_world(path)
    arm = Arm(w)
    m, d = w.model, w.data
    place_object(m, d, w.object_body, 0.66, 0.18, 0.3, W.TABLE_TOP_Z)
    arm.wait(0.3)
    top = W.TABLE_TOP_Z + 0.010
    closing = np.array([np.cos(0.3), np.sin(0.3), 0.0])  # across the 8 mm side
    z = W.TABLE_TOP_Z + W.FINGERTIP_BELOW_EEF_M + 0.004
    target = GraspTarget(np.array([0.66, 0.18, z]), closing, top, W.TABLE_TOP_Z, opening_m=0.030, touch_down=True)
    out = execute_topdown(w, arm, w.object_body, target, hold_s=1.0)
    assert out.success, out
    # held: the pads press into the bar's faces (soft contacts, ~1 mm at 20 N), not 1-2 mm short of
    # them, each finger pushing with the full force limit
    assert 0.005 < _pad_gap_m(w) < 0.008
    ids = [
        m.actuator(W.GRIPPER_PREFIX + "gripper_l_finger_joint").id,
        m.actuator(W.GRIPPER_PREFIX + "gripper_r_finger_joint").id,
    ]
    assert np.all(np.abs(d.actuator_force[ids]) >= 0.95 * W.GRIP_FORCE_N)
    assert w.warnings() == {}


@pytest.mark.parametrize("name", sorted(p.stem for p in BUILTIN_DIR.glob("*.xml")))
def test_builtin_object_is_one_piece(name):
    """Geoms within 0.5 mm of each other are joined; every geom must be reachable from the first."""
    w = W.make_world(BUILTIN_DIR / f"{name}.xml")
    m, d = w.model, w.data
    oid = m.body(w.object_body).id
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == oid]
    fromto = np.zeros(6)
    seen, stack = {geoms[0]}, [geoms[0]]
    while stack:
        a = stack.pop()
        for b in geoms:
            if b not in seen and mujoco.mj_geomDistance(m, d, a, b, 0.01, fromto) <= 5e-4:
                seen.add(b)
                stack.append(b)
    assert seen == set(geoms), f"{name}: parts apart from the rest: {[m.geom(g).name for g in geoms if g not in seen]}"
