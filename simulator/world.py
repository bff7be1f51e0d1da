"""The simulated world: robosuite's Baxter + Rethink electric gripper + table + Kinect-like camera.

Composed with ``mujoco.MjSpec`` from the MJCF files shipped in robosuite's wheel,
found without importing robosuite (its import pulls opencv-python, which clashes
with opencv-python-headless). The world frame is the Baxter base frame (x
forward, y left, z up), so ``T_base_camera`` is the camera's pose in the world.
Where the paper and robosuite are silent: joint position servos with gravity
compensation replace robosuite's torque motors; the finger pads get rubber
friction and sit 4 mm further in (``MIN_OPENING_M``..``MAX_OPENING_M``, 6.1-70.8
mm); closing is force-limited, ``GRIP_FORCE_N`` per finger whatever the width, as
on the real gripper; the camera is fixed on Baxter's head. See
docs/decisions.md, "Simulated world".
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
SCENE_XML = ASSETS_DIR / "scene.xml"

#: Table top height in the base frame (matches assets/table.xml).
TABLE_TOP_Z = -0.18
#: Table extent (x_min, x_max, y_min, y_max) in the base frame.
TABLE_EXTENT = (0.40, 1.10, -0.45, 0.55)
#: Where objects are placed (x_min, x_max, y_min, y_max): the left arm's comfortable
#: top-down workspace, inside the camera's view.
PLACEMENT_REGION = (0.58, 0.76, 0.10, 0.32)

ROBOT_PREFIX = "baxter_"
LEFT_ARM_JOINTS = tuple(f"{ROBOT_PREFIX}left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2"))
RIGHT_ARM_JOINTS = tuple(f"{ROBOT_PREFIX}right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2"))
GRIPPER_PREFIX = ROBOT_PREFIX + "gripper0_"
FINGER_JOINTS = (GRIPPER_PREFIX + "l_finger_joint", GRIPPER_PREFIX + "r_finger_joint")
EEF_SITE = GRIPPER_PREFIX + "grip_site"
CAMERA_NAME = "kinect"

#: Right arm parked down and to the right, clear of the table and the camera (s0..w2).
#: (Baxter's own "tucked" pose intersects robosuite's collision primitives.)
RIGHT_TUCK = (-0.8, 0.6, 0.0, 0.5, 0.0, 0.6, 0.0)
#: Left arm pose out of the camera's view (raised to the left), used for background / capture.
LEFT_HOME = (0.9, -0.9, -0.4, 1.6, 0.3, 0.9, 0.0)

#: Finger slot offset (m) toward the gripper centre, per finger (see module docstring).
FINGER_SLOT_SHIFT_M = 0.004
#: Half gap between the pads at finger joint 0, from the Rethink gripper geometry.
_PAD_HALF_GAP_AT_ZERO = 0.01855 - FINGER_SLOT_SHIFT_M
FINGER_OPEN_Q = 0.020833
FINGER_CLOSED_Q = -0.0115
#: The finger servo's gain (robosuite's) and force limit (N per finger).
GRIPPER_KP = 1000.0
GRIP_FORCE_N = 20.0
#: How far past the closed limit a close command aims (m): kp x this exceeds GRIP_FORCE_N, so a
#: blocked finger always pushes with the full GRIP_FORCE_N (see the module docstring).
CLOSE_OVERDRIVE_M = 0.03
#: Largest / smallest distance between the pads (m).
MAX_OPENING_M = 2 * (_PAD_HALF_GAP_AT_ZERO + FINGER_OPEN_Q)
MIN_OPENING_M = 2 * (_PAD_HALF_GAP_AT_ZERO + FINGER_CLOSED_Q)
#: Pad extent along the closing line (thickness of the finger tip) and across it.
PLATE_WIDTH_M = 0.008
PLATE_LENGTH_M = 0.010
#: What one finger occupies along the closing line at the height of the tips, from the pad's face
#: outward: the tip (8 mm) sits on the inner face of the finger bar, whose collision box
#: (robosuite's ``finger_g0``, 13.5 mm thick, like the ``standard_narrow`` mesh's ~12.4 mm bar)
#: reaches to 1 mm above the tip's end and 7.3 mm beyond the tip's outer face: 15.45 mm from the
#: pad's face, measured on the compiled model by :func:`finger_footprint_m` (a test checks them).
FINGER_FOOTPRINT_M = 0.0155
#: Lowest finger-tip point below the grip site (m), from the gripper geometry.
FINGERTIP_BELOW_EEF_M = 0.0139

ARM_KP = 1500.0
ARM_DAMPING = 40.0
PAD_FRICTION = (1.2, 0.02, 0.0001)
#: The finger tips (the boxes under the pads; rubber-tipped, as Rethink sells them) grip a bit less.
TIP_FRICTION = (1.0, 0.01, 0.0001)


class WorldError(RuntimeError):
    """The robot files cannot be found or the world does not compile."""


def robosuite_assets_dir() -> Path:
    """robosuite's ``models/assets`` folder, found without importing robosuite."""
    spec = importlib.util.find_spec("robosuite")
    if spec is None or not spec.submodule_search_locations:
        raise WorldError(
            "robosuite is not installed: install it without its dependencies "
            "(pip install --no-deps robosuite==1.5.2) — only its MJCF files and meshes are used"
        )
    path = Path(list(spec.submodule_search_locations)[0]) / "models" / "assets"
    if not (path / "robots" / "baxter" / "robot.xml").is_file():
        raise WorldError(f"robosuite at {path} has no robots/baxter/robot.xml")
    return path


def _baxter_spec() -> mujoco.MjSpec:
    robot = mujoco.MjSpec.from_file(str(robosuite_assets_dir() / "robots" / "baxter" / "robot.xml"))
    base = robot.body("base")
    base.pos = [0.0, 0.0, 0.0]
    for act in list(robot.actuators):
        robot.delete(act)
    for body in robot.bodies:
        body.gravcomp = 1.0
    for name in LEFT_ARM_JOINTS + RIGHT_ARM_JOINTS:
        joint = robot.joint(name[len(ROBOT_PREFIX) :])
        joint.damping = [ARM_DAMPING, 0.0, 0.0]
        joint.armature = 0.05
    return robot


def _gripper_spec() -> mujoco.MjSpec:
    grip = mujoco.MjSpec.from_file(str(robosuite_assets_dir() / "grippers" / "rethink_gripper.xml"))
    for sensor in list(grip.sensors):
        grip.delete(sensor)
    # robosuite gives each finger actuator the *other* finger's range (l: -0.0208..0.0115 while
    # l_finger_joint spans -0.0115..0.0208), which caps the opening at 52 mm; use the joint's.
    for act in grip.actuators:
        lo, hi = grip.joint(act.target).range
        # The closing side is the lower limit for l (ctrl = q) and the upper one for r (ctrl = -q).
        act.ctrlrange = [lo - CLOSE_OVERDRIVE_M, hi] if act.target.startswith("l_") else [lo, hi + CLOSE_OVERDRIVE_M]
        act.forcerange = [-GRIP_FORCE_N, GRIP_FORCE_N]
        if abs(act.gainprm[0] - GRIPPER_KP) > 1e-9 or GRIPPER_KP * CLOSE_OVERDRIVE_M <= GRIP_FORCE_N:
            raise WorldError(
                f"gripper actuator {act.name}: kp {act.gainprm[0]} x overdrive must exceed the force limit"
            )
    for body in grip.bodies:
        body.gravcomp = 1.0
    grip.body("l_finger").pos = [0.0, 0.01 - FINGER_SLOT_SHIFT_M, 0.0444]
    grip.body("r_finger").pos = [0.0, -0.01 + FINGER_SLOT_SHIFT_M, 0.0444]
    for geom in grip.geoms:
        if geom.name and ("finger" in geom.name) and geom.contype == 0 and geom.conaffinity == 1:
            geom.friction = list(TIP_FRICTION if "fingertip" in geom.name else PAD_FRICTION)
            geom.condim = 4
            geom.priority = 1
    return grip


def build_spec(scene_xml: Path | str = SCENE_XML) -> mujoco.MjSpec:
    """The full scene spec (no object yet): scene file + Baxter + gripper on the left hand."""
    scene = mujoco.MjSpec.from_file(str(scene_xml))
    robot = _baxter_spec()
    grip = _gripper_spec()
    hand_frame = robot.body("left_hand").add_frame()
    robot.attach(grip, prefix="gripper0_", frame=hand_frame)
    mount = scene.frame("robot_mount")
    scene.attach(robot, prefix=ROBOT_PREFIX, frame=mount)
    # Left arm + right arm position servos (the right arm just holds its tucked pose).
    for name in LEFT_ARM_JOINTS + RIGHT_ARM_JOINTS:
        joint = scene.joint(name)
        act = scene.add_actuator()
        act.name = "pos_" + name
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=ARM_KP)
        act.ctrlrange = list(joint.range)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-150.0, 150.0]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    key = scene.add_key()
    key.name = "home"
    return scene


@dataclass(frozen=True, eq=False)
class World:
    """A compiled world: model, data and the ids the rest of the simulator uses."""

    model: mujoco.MjModel
    data: mujoco.MjData
    object_body: str | None = None
    ids: dict[str, int] = field(default_factory=dict)

    @property
    def left_qpos_adr(self) -> np.ndarray:
        return np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in LEFT_ARM_JOINTS])

    @property
    def left_dof_adr(self) -> np.ndarray:
        return np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in LEFT_ARM_JOINTS])

    def actuator_id(self, name: str) -> int:
        return int(self.model.actuator(name).id)

    def reset_home(self) -> None:
        """Both arms at their rest poses, gripper open, controls matching, object untouched."""
        m, d = self.model, self.data
        for name, q in zip(LEFT_ARM_JOINTS + RIGHT_ARM_JOINTS, LEFT_HOME + RIGHT_TUCK):
            d.qpos[m.jnt_qposadr[m.joint(name).id]] = q
            d.ctrl[m.actuator("pos_" + name).id] = q
        d.qpos[m.jnt_qposadr[m.joint(FINGER_JOINTS[0]).id]] = FINGER_OPEN_Q
        d.qpos[m.jnt_qposadr[m.joint(FINGER_JOINTS[1]).id]] = -FINGER_OPEN_Q
        d.ctrl[m.actuator(GRIPPER_PREFIX + "gripper_l_finger_joint").id] = FINGER_OPEN_Q
        d.ctrl[m.actuator(GRIPPER_PREFIX + "gripper_r_finger_joint").id] = -FINGER_OPEN_Q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)

    def warnings(self) -> dict[str, int]:
        """Non-zero MuJoCo warning counters (empty dict = clean)."""
        out = {}
        for i, w in enumerate(self.data.warning):
            if w.number:
                out[mujoco.mjtWarning(i).name] = int(w.number)
        return out


def compile_world(spec: mujoco.MjSpec, object_body: str | None = None) -> World:
    try:
        model = spec.compile()
    except Exception as exc:  # mujoco raises ValueError with the compiler message
        raise WorldError(f"the world does not compile: {exc}") from exc
    data = mujoco.MjData(model)
    world = World(model=model, data=data, object_body=object_body)
    world.reset_home()
    return world


def make_world(object_path: Path | str | None = None, pose: tuple[float, float, float] | None = None) -> World:
    """Compose the world, optionally with one object file (see simulator/objects.py) placed at
    ``pose`` = (x, y, yaw_rad) on the table."""
    spec = build_spec()
    name = None
    if object_path is not None:
        from fuzzygrasp.simulator.objects import add_object

        name = add_object(spec, object_path, pose or (0.68, 0.17, 0.0))
    return compile_world(spec, object_body=name)


def finger_footprint_m(world: World, reach_m: float = 0.02) -> tuple[float, float]:
    """(along, across) the closing line: the extent of one finger's collision geoms that come
    within ``reach_m`` of its tip's lowest point, from the pad's face outward (along) and across,
    with the gripper fully open and pointing down (grip-site frame, any arm pose)."""
    m = world.model
    d = mujoco.MjData(m)
    d.qpos[:] = world.data.qpos
    d.qpos[m.jnt_qposadr[m.joint(FINGER_JOINTS[0]).id]] = FINGER_OPEN_Q
    mujoco.mj_kinematics(m, d)
    site = m.site(EEF_SITE).id
    R_s, p_s = d.site_xmat[site].reshape(3, 3), d.site_xpos[site]
    corners = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float)
    boxes = []
    for g in range(m.ngeom):
        body = m.body(m.geom_bodyid[g]).name
        if not body.startswith(GRIPPER_PREFIX + "l_finger") or m.geom_conaffinity[g] == 0:
            continue
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            raise WorldError(f"finger geom {m.geom(g).name}: only boxes are measured")
        P = d.geom_xpos[g] + (corners * m.geom_size[g]) @ d.geom_xmat[g].reshape(3, 3).T
        boxes.append(((P - p_s) @ R_s, "pad" in m.geom(g).name))
    tip_end = max(float(b[:, 2].max()) for b, _ in boxes)  # grip-site z points along the approach
    low = [(b, pad) for b, pad in boxes if float(b[:, 2].max()) >= tip_end - reach_m]
    # The l finger lies on -x of the grip site; its pad's face is the largest x of the pad.
    face = max(float(b[:, 0].max()) for b, pad in low if pad)
    outer = min(float(b[:, 0].min()) for b, _ in low)
    across = max(float(b[:, 1].max()) for b, _ in low) - min(float(b[:, 1].min()) for b, _ in low)
    return face - outer, across


def setup_gl() -> None:
    """Kept for callers: the backend is chosen when the simulator package is imported."""
    from fuzzygrasp.simulator import _pick_gl

    _pick_gl()
