"""Every scene and object file loads and steps without MuJoCo warnings."""

import mujoco
import numpy as np
import pytest

from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.objects import BUILTIN_DIR, PAPER_OBJECTS, discover, place_object


def _step_clean(model, data, seconds=1.0):
    mujoco.mj_step(model, data, int(seconds / model.opt.timestep))
    return {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}


@pytest.mark.parametrize("xml", ["scene.xml"])
def test_scene_file_alone_loads_and_steps(xml):
    m = mujoco.MjModel.from_xml_path(str(W.ASSETS_DIR / xml))
    d = mujoco.MjData(m)
    assert m.camera(W.CAMERA_NAME).id >= 0
    assert _step_clean(m, d) == {}


def test_world_composes_real_baxter_with_gripper_and_steps_clean():
    w = W.make_world()
    m, d = w.model, w.data
    assert m.opt.timestep == pytest.approx(0.002)
    assert m.nmesh > 30  # robosuite's Baxter and Rethink gripper meshes
    for j in W.LEFT_ARM_JOINTS + W.RIGHT_ARM_JOINTS + W.FINGER_JOINTS:
        assert m.joint(j).id >= 0
    # Baxter's real joint limits (left_s0 ±1.70168, left_e1 -0.05..2.618)
    assert np.allclose(m.joint(W.LEFT_ARM_JOINTS[0]).range, [-1.70168, 1.70168])
    assert np.allclose(m.joint(W.LEFT_ARM_JOINTS[3]).range, [-0.05, 2.618])
    q0 = d.qpos.copy()
    assert _step_clean(m, d, 1.0) == {}
    # servos + gravity compensation hold the rest poses
    assert np.abs(d.qpos[w.left_qpos_adr] - q0[w.left_qpos_adr]).max() < 2e-3
    # no contacts at rest (arms clear of torso and table)
    assert d.ncon == 0, [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[: d.ncon]]
    assert w.warnings() == {}


def test_gripper_opening_range():
    assert 0.065 < W.MAX_OPENING_M < 0.08
    assert 0.003 < W.MIN_OPENING_M < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(p.stem for p in BUILTIN_DIR.glob("*.xml")))
def test_builtin_object_loads_rests_on_table_and_steps_clean(name):
    w = W.make_world(BUILTIN_DIR / f"{name}.xml")
    m, d = w.model, w.data
    place_object(m, d, w.object_body, 0.68, 0.2, 0.4, W.TABLE_TOP_Z)
    x0 = d.body(w.object_body).xpos.copy()
    assert _step_clean(m, d, 1.0) == {}
    x1 = d.body(w.object_body).xpos
    assert abs(x1[2] - x0[2]) < 0.003, "object sank into or bounced off the table"
    assert np.linalg.norm(x1[:2] - x0[:2]) < 0.005, "object slid or rolled on the table"
    mass = m.body_subtreemass[m.body(w.object_body).id]
    assert 0.02 < mass < 0.6


def test_paper_objects_present():
    names = [o.name for o in discover("paper")]
    assert names == list(PAPER_OBJECTS)
    assert {"umbrella", "stapler"} <= {o.name for o in discover("builtin")}


def test_robosuite_found_without_import():
    import sys

    path = W.robosuite_assets_dir()
    assert (path / "grippers" / "rethink_gripper.xml").is_file()
    assert "robosuite" not in sys.modules
