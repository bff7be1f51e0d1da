"""The palm the simulator declares to the planner is its gripper's, measured on the compiled model.

The Rethink gripper's base (``gripper_base_col``) is the lowest non-finger collision geometry
above the open fingers; the declared ``finger_length_m`` is how far the fingertips reach below
it, and the declared footprint covers it seen along the approach, for the grasp and for its twin
turned 180 degrees about the approach (the executor may run either). The planner's defaults are
the same gripper.
"""

import mujoco
import numpy as np
import pytest

from fuzzygrasp.service.planner.types import GripperSpec as PlannerGripper
from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.trial import gripper_spec_kwargs

_CORNERS = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float)


def _geom_points(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> np.ndarray:
    """World points bounding a box or cylinder geom (a cylinder by 64 points on each rim)."""
    R, c = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
        return c + (_CORNERS * m.geom_size[g]) @ R.T
    assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER, m.geom(g).name
    r, hl = m.geom_size[g][:2]
    a = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    rim = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)
    local = np.concatenate([rim + [0, 0, -hl], rim + [0, 0, hl]])
    return c + local @ R.T


@pytest.fixture(scope="module")
def gripper_geoms():
    """Each collision geom of the gripper, open, in the grip-site frame (z along the approach)."""
    w = W.make_world()
    m = w.model
    d = mujoco.MjData(m)
    d.qpos[:] = w.data.qpos
    d.qpos[m.jnt_qposadr[m.joint(W.FINGER_JOINTS[0]).id]] = W.FINGER_OPEN_Q
    d.qpos[m.jnt_qposadr[m.joint(W.FINGER_JOINTS[1]).id]] = -W.FINGER_OPEN_Q
    mujoco.mj_kinematics(m, d)
    site = m.site(W.EEF_SITE).id
    R_s, p_s = d.site_xmat[site].reshape(3, 3), d.site_xpos[site]
    out = {}
    for g in range(m.ngeom):
        body = m.body(m.geom_bodyid[g]).name
        if not body.startswith(W.GRIPPER_PREFIX) or (m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0):
            continue
        out[m.geom(g).name] = ((_geom_points(m, d, g) - p_s) @ R_s, "finger" in body)
    return out


def test_declared_finger_length_is_tips_below_the_palm(gripper_geoms):
    tips = max(float(p[:, 2].max()) for p, finger in gripper_geoms.values() if finger)
    palm = max(float(p[:, 2].max()) for p, finger in gripper_geoms.values() if not finger)
    assert tips == pytest.approx(W.FINGERTIP_BELOW_EEF_M, abs=1e-4)
    assert gripper_spec_kwargs()["finger_length_m"] == pytest.approx(tips - palm, abs=2e-4)


def test_declared_palm_footprint_covers_the_base_and_its_twin(gripper_geoms):
    spec = gripper_spec_kwargs()
    base, _ = gripper_geoms[W.GRIPPER_PREFIX + "gripper_base_col"]
    along = float(np.abs(base[:, 0]).max())  # closing line
    across = float(np.abs(base[:, 1]).max())  # either twin: the larger side
    assert 0.5 * spec["palm_width_m"] == pytest.approx(along, abs=5e-4)
    assert 0.5 * spec["palm_length_m"] == pytest.approx(across, abs=5e-4)
    # nothing else of the gripper but the fingers comes lower or reaches outside that footprint
    for name, (p, finger) in gripper_geoms.items():
        if finger:
            continue
        assert float(p[:, 2].max()) <= float(base[:, 2].max()) + 1e-6, name


def test_knuckles_lie_within_the_palm_footprint(gripper_geoms):
    """The fingers' upper bars (``finger_g1``) sit inside the palm's footprint and above its underside."""
    spec = gripper_spec_kwargs()
    base, _ = gripper_geoms[W.GRIPPER_PREFIX + "gripper_base_col"]
    for side in ("l", "r"):
        p, _ = gripper_geoms[W.GRIPPER_PREFIX + f"{side}_finger_g1"]
        assert float(np.abs(p[:, 0]).max()) <= 0.5 * spec["palm_width_m"] + 1e-6
        assert float(np.abs(p[:, 1]).max()) <= 0.5 * spec["palm_length_m"] + 1e-6
        assert float(p[:, 2].max()) < float(base[:, 2].max())


def test_planner_defaults_are_the_simulators_palm():
    spec = gripper_spec_kwargs()
    g = PlannerGripper()
    assert (g.finger_length_m, g.palm_width_m, g.palm_length_m) == (
        spec["finger_length_m"],
        spec["palm_width_m"],
        spec["palm_length_m"],
    )


def test_declared_min_opening_is_the_closed_fingers_gap():
    assert gripper_spec_kwargs()["min_opening_m"] == pytest.approx(W.MIN_OPENING_M, abs=1e-4)
