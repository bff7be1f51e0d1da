"""A 7-D grasp executed verbatim, as a robot controller would (Baxter's left arm, Rethink gripper).

The grasp comes in the camera optical frame (gripper x = opening direction, y = along the
plates, z = approach; origin = midway between the finger tips' ends). The controller maps it
through the hand-eye calibration it believes (``T_base_camera_est``) and the gripper's fixed TCP
offset (grasp frame -> grip site, :data:`TCP_OFFSET`): ``T_base_tcp = T_est @ T_camera_grasp @
TCP_OFFSET``; the gripper is symmetric, so the twin turned 180 deg about the approach is the
same grasp and is used when IK prefers it (recorded as ``symmetric_flip``); a path that IK
cannot find from the pre-grasp is planned again from other arm configurations at the grasp
(:func:`plan_grasp`), never from another grasp. It opens to
``width_m`` + :data:`OPENING_MARGIN_M`, goes to a pre-grasp :data:`PREGRASP_DIST_M` back along the
approach, descends along it (the last 2 cm slowly, force-guarded: a finger tip meeting the
table stops the descent and the arm backs off until the tips are free), closes force-limited,
lifts :data:`LIFT_HEIGHT_M` straight up and holds. Nothing here looks at the image.

See docs/decisions.md, "Verbatim grasp execution".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from fuzzygrasp.simulator.ik import rotation_angle_rad
from fuzzygrasp.simulator.robot import Arm, IKResult
from fuzzygrasp.simulator.world import (
    EEF_SITE,
    FINGER_JOINTS,
    FINGER_OPEN_Q,
    FINGERTIP_BELOW_EEF_M,
    GRIPPER_PREFIX,
    MAX_OPENING_M,
    MIN_OPENING_M,
    ROBOT_PREFIX,
    World,
    WorldError,
)

__all__ = [
    "TCP_OFFSET",
    "OPENING_MARGIN_M",
    "PREGRASP_DIST_M",
    "LIFT_HEIGHT_M",
    "HOLD_S",
    "GripperConstants",
    "RETHINK",
    "CameraGrasp",
    "GraspMotion",
    "Execution",
    "measure_tcp_offset",
    "commanded_tcp",
    "plan_grasp",
    "run_grasp",
    "execute_grasp",
    "pose_dict",
    "pose_error",
]

#: The grip site's pose in the grasp frame: the grasp origin is midway between the finger tips'
#: ends, FINGERTIP_BELOW_EEF_M along the grip site's z (its approach axis); the axes coincide.
#: :func:`measure_tcp_offset` measures it on the compiled model (a test checks them).
TCP_OFFSET = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -FINGERTIP_BELOW_EEF_M], [0.0, 0.0, 0.0, 1.0]]
)
#: Commanded opening = the grasp's width_m + this (room for the calibration error; the plates the
#: simulator declares to the planner include half of it on each side).
OPENING_MARGIN_M = 0.012
PREGRASP_DIST_M = 0.12
LIFT_HEIGHT_M = 0.15
HOLD_S = 3.0
#: The guarded descent: fast (FAST_DESCENT_S) to this far before the grasp, then slowly at
#: DESCENT_SLOW_M_S, each part through DESCENT_STEPS waypoints.
SLOW_APPROACH_M = 0.02
DESCENT_SLOW_M_S = 0.03
FAST_DESCENT_S = 0.8
DESCENT_STEPS = 6
#: A planned path whose joints change more than this between two waypoints has left the IK branch.
MAX_JOINT_STEP_RAD = 0.35
#: After a guarded stop the arm backs off in steps of this, at most GUARD_BACKOFF_STEPS.
GUARD_BACKOFF_M = 0.0015
GUARD_BACKOFF_STEPS = 3
#: Before the close: an object pushed further than this, or tipped more than PUSH_TILT_DEG, is a collision.
PUSH_LIMIT_M = 0.02
PUSH_TILT_DEG = 20.0
#: Success: lifted at least this far and touching both fingers after the hold.
SUCCESS_LIFT_M = 0.10

#: Re-planning from the grasp pose: random IK seeds there, and their generator's fixed seed.
GOAL_SEEDS = 8
GOAL_SEED = 20261217

_FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])  # 180 deg about the grasp's approach axis


@dataclass(frozen=True, eq=False)
class GripperConstants:
    """What the controller knows of its gripper: the TCP offset and the opening it can command."""

    T_grasp_tcp: np.ndarray = field(default_factory=lambda: TCP_OFFSET.copy())
    opening_margin_m: float = OPENING_MARGIN_M
    min_opening_m: float = MIN_OPENING_M
    max_opening_m: float = MAX_OPENING_M

    def opening_m(self, width_m: float) -> float:
        """The commanded distance between the pads for a grasp of ``width_m``."""
        return float(np.clip(width_m + self.opening_margin_m, self.min_opening_m, self.max_opening_m))


RETHINK = GripperConstants()


@dataclass(frozen=True)
class CameraGrasp:
    """A 7-D grasp in the camera optical frame: position (m), quaternion (x, y, z, w), opening (m)."""

    position_m: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]
    width_m: float

    def __post_init__(self) -> None:
        p = np.asarray(self.position_m, float)
        q = np.asarray(self.quaternion_xyzw, float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError("position_m: must be 3 finite numbers (m, camera frame)")
        if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
            raise ValueError("quaternion_xyzw: must be a unit quaternion (x, y, z, w)")
        if not (np.isfinite(self.width_m) and self.width_m >= 0):
            raise ValueError("width_m: must be finite and >= 0")

    def matrix(self) -> np.ndarray:
        """T_camera_grasp (4x4)."""
        x, y, z, w = (float(c) for c in self.quaternion_xyzw)
        T = np.eye(4)
        q = np.array([w, x, y, z])
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q / np.linalg.norm(q))
        T[:3, :3] = R.reshape(3, 3)
        T[:3, 3] = self.position_m
        return T


def measure_tcp_offset(world: World) -> np.ndarray:
    """The grip site's pose in the grasp frame, measured on the compiled model with the gripper open:
    the grasp origin is the midpoint of the two finger-tip boxes' centres across the closing line and
    their lowest point along the grip site's z (the approach)."""
    m = world.model
    d = mujoco.MjData(m)
    d.qpos[:] = world.data.qpos
    d.qpos[m.jnt_qposadr[m.joint(FINGER_JOINTS[0]).id]] = FINGER_OPEN_Q
    d.qpos[m.jnt_qposadr[m.joint(FINGER_JOINTS[1]).id]] = -FINGER_OPEN_Q
    mujoco.mj_kinematics(m, d)
    site = m.site(EEF_SITE).id
    R_s, p_s = d.site_xmat[site].reshape(3, 3), d.site_xpos[site]
    corners = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], float)
    centres, lowest = [], []
    for side in ("l", "r"):
        g = m.geom(f"{GRIPPER_PREFIX}{side}_fingertip_g0").id
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            raise WorldError(f"finger tip geom {m.geom(g).name}: only boxes are measured")
        P = d.geom_xpos[g] + (corners * m.geom_size[g]) @ d.geom_xmat[g].reshape(3, 3).T
        P = (P - p_s) @ R_s
        centres.append(P.mean(axis=0))
        lowest.append(float(P[:, 2].max()))
    origin = np.array([(centres[0][0] + centres[1][0]) / 2, (centres[0][1] + centres[1][1]) / 2, max(lowest)])
    T = np.eye(4)
    T[:3, 3] = -origin
    return T


def commanded_tcp(
    grasp: CameraGrasp, T_base_camera_est: np.ndarray, gripper: GripperConstants = RETHINK, flip: bool = False
) -> np.ndarray:
    """T_base_tcp = T_est @ T_camera_grasp (@ the 180 deg twin) @ TCP offset."""
    G = grasp.matrix() @ _FLIP if flip else grasp.matrix()
    return np.asarray(T_base_camera_est, float) @ G @ gripper.T_grasp_tcp


def pose_dict(T: np.ndarray) -> dict[str, list[float]]:
    """A 4x4 pose as {"position_m": [x, y, z], "quaternion_xyzw": [x, y, z, w]} (w >= 0)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(T[:3, :3]).reshape(-1))
    if q[0] < 0:
        q = -q
    return {
        "position_m": [float(v) for v in T[:3, 3]],
        "quaternion_xyzw": [float(q[1]), float(q[2]), float(q[3]), float(q[0])],
    }


@dataclass(frozen=True, eq=False)
class GraspMotion:
    """A grasp's joint path, planned before moving: pre-grasp, the descent's waypoints along the
    approach (fast, then slow), and the lift's; ``message`` says why it is not ``ok``."""

    tcp_base: np.ndarray
    symmetric_flip: bool
    ok: bool
    message: str
    q_pre: np.ndarray | None = None
    q_fast: tuple[np.ndarray, ...] = ()
    q_slow: tuple[np.ndarray, ...] = ()
    q_lift: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True, eq=False)
class Execution:
    """What happened to one grasp: outcome and the poses (base frame) commanded and reached."""

    success: bool
    reason: str | None
    message: str
    grasp_camera: CameraGrasp
    tcp_commanded_base: np.ndarray
    symmetric_flip: bool = False
    opening_m: float = 0.0
    tcp_reached_base: np.ndarray | None = None  # where the descent ended (before any back-off)
    guard_stop_m: float | None = None  # how far short of the commanded TCP, along the approach, a touch stopped it
    backoff_m: float = 0.0  # how far the arm then backed off along the approach before the close
    held: tuple[str, ...] = ()  # bodies touching both fingers after the hold

    def to_json(self) -> dict:
        g = self.grasp_camera
        return {
            "grasp_camera": {
                "position_m": [float(v) for v in g.position_m],
                "quaternion_xyzw": [float(v) for v in g.quaternion_xyzw],
                "width_m": float(g.width_m),
            },
            "tcp_commanded_base": pose_dict(self.tcp_commanded_base),
            "tcp_reached_base": None if self.tcp_reached_base is None else pose_dict(self.tcp_reached_base),
            "symmetric_flip": self.symmetric_flip,
            "opening_m": round(self.opening_m, 5),
            "guard_stop_m": None if self.guard_stop_m is None else round(self.guard_stop_m, 5),
            "backoff_m": round(self.backoff_m, 5),
        }


def _path(
    arm: Arm, points: list[np.ndarray], R: np.ndarray, q: np.ndarray, rng: np.random.Generator | None = None
) -> tuple[list[np.ndarray], str]:
    """IK along ``points`` from joints ``q``, each solution seeded by the previous; ("", ...) on success,
    else why: a point without a solution, or a jump of more than MAX_JOINT_STEP_RAD between two."""
    out: list[np.ndarray] = []
    for p in points:
        r = arm.solve(p, R, q_seed=q, n_random=2, rng=rng)
        if not r.ok:
            return out, r.message
        jump = float(np.max(np.abs(r.q - q)))
        if jump > MAX_JOINT_STEP_RAD:
            return out, f"the path jumps {jump:.2f} rad between two waypoints at {np.round(p, 3).tolist()} m"
        out.append(r.q)
        q = r.q
    return out, ""


def _waypoints(T: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """The pre-grasp, the descent's waypoints (fast then slow, ending at the grasp) and the lift's."""
    R, goal = T[:3, :3], T[:3, 3]
    a = R[:, 2]
    pre, near = goal - PREGRASP_DIST_M * a, goal - SLOW_APPROACH_M * a
    fast = [pre + (near - pre) * s for s in np.linspace(1 / DESCENT_STEPS, 1.0, DESCENT_STEPS)]
    slow = [near + (goal - near) * s for s in np.linspace(1 / DESCENT_STEPS, 1.0, DESCENT_STEPS)]
    lift = [goal + np.array([0.0, 0.0, LIFT_HEIGHT_M * s]) for s in (0.33, 0.66, 1.0)]
    return pre, fast + slow, lift


def _motion(arm: Arm, T: np.ndarray, flip: bool, r_pre: IKResult) -> GraspMotion:
    """The path planned down from the pre-grasp solution ``r_pre``, then the lift."""
    R = T[:3, :3]
    if not r_pre.ok:
        return GraspMotion(T, flip, False, r_pre.message)
    _, down, lift = _waypoints(T)
    q_down, why = _path(arm, down, R, r_pre.q)
    if why:
        return GraspMotion(T, flip, False, why)
    q_lift, why = _path(arm, lift, R, q_down[-1])
    if why:
        return GraspMotion(T, flip, False, why)
    n = DESCENT_STEPS
    return GraspMotion(T, flip, True, "ok", r_pre.q, tuple(q_down[:n]), tuple(q_down[n:]), tuple(q_lift))


def _motion_from_grasp(
    arm: Arm, T: np.ndarray, flip: bool, q_grasp: np.ndarray, rng: np.random.Generator
) -> GraspMotion:
    """The same waypoints planned outward from a solution at the grasp itself: up the approach to
    the pre-grasp (then run in reverse as the descent), and the lift."""
    R = T[:3, :3]
    pre, down, lift = _waypoints(T)
    q_up, why = _path(arm, down[-2::-1] + [pre], R, q_grasp, rng)
    if why:
        return GraspMotion(T, flip, False, why)
    q_lift, why = _path(arm, lift, R, q_grasp, rng)
    if why:
        return GraspMotion(T, flip, False, why)
    q_down = q_up[-2::-1] + [q_grasp]
    n = DESCENT_STEPS
    return GraspMotion(T, flip, True, "ok", q_up[-1], tuple(q_down[:n]), tuple(q_down[n:]), tuple(q_lift))


def plan_grasp(
    arm: Arm,
    grasp: CameraGrasp,
    T_base_camera_est: np.ndarray,
    gripper: GripperConstants = RETHINK,
    replan: bool = True,
) -> GraspMotion:
    """The joint path of the grasp or of its 180 deg twin, planned before moving: the twin whose
    pre-grasp is nearer the arm's current joints first, the other when the first has no path.

    When neither has a path from its pre-grasp solution (and ``replan``), the controller plans
    again from other arm configurations: every distinct IK solution at the grasp pose itself
    (from the current pose, the ready pose and GOAL_SEEDS random seeds of a generator of its own,
    so the arm's stream is untouched), each twin in turn, the path traced from there up to the
    pre-grasp and run in reverse. The TCP poses, the waypoints and the opening are the same; only
    the joint configuration differs."""
    q_ref = arm.q
    tries = []
    for flip in (False, True):
        T = commanded_tcp(grasp, T_base_camera_est, gripper, flip)
        r_pre = arm.solve(T[:3, 3] - PREGRASP_DIST_M * T[:3, 2], T[:3, :3])
        cost = float(np.linalg.norm(r_pre.q - q_ref)) if r_pre.ok else math.inf
        tries.append((cost, flip, T, r_pre))
    tries.sort(key=lambda t: t[0])
    first = None
    for _, flip, T, r_pre in tries:
        mo = _motion(arm, T, flip, r_pre)
        if mo.ok:
            return mo
        first = first or mo
    assert first is not None
    if not replan:
        return first
    rng = np.random.default_rng(GOAL_SEED)
    for _, flip, T, _ in tries:
        for sol in arm.solutions(T[:3, 3], T[:3, :3], rng, n_random=GOAL_SEEDS, q_seed=q_ref):
            mo = _motion_from_grasp(arm, T, flip, sol.q, rng)
            if mo.ok:
                return mo
    return first


class _Monitor:
    """Watches contacts while approaching: robot links (not fingers) on the table or an object, and
    (when guarding) a finger on the table."""

    def __init__(self, world: World, objects: Sequence[str]) -> None:
        m = world.model
        self.world = world
        self.obj_ids = {m.body(b).id for b in objects}
        self.table_id = m.body("table").id
        self.robot_body = np.array([m.body(b).name.startswith(ROBOT_PREFIX) for b in range(m.nbody)])
        self.finger_body = np.array(
            ["finger" in m.body(b).name and m.body(b).name.startswith(GRIPPER_PREFIX) for b in range(m.nbody)]
        )
        self.active = True
        self.guard_table = False
        self.phase = ""
        self.arm_hit: str | None = None

    def __call__(self) -> bool:
        if not self.active:
            return False
        m, d = self.world.model, self.world.data
        for i in range(d.ncon):
            con = d.contact[i]
            b1, b2 = int(m.geom_bodyid[con.geom1]), int(m.geom_bodyid[con.geom2])
            for rb, ob in ((b1, b2), (b2, b1)):
                if not self.robot_body[rb] or (ob not in self.obj_ids and ob != self.table_id):
                    continue
                if not self.finger_body[rb]:
                    self.arm_hit = self.arm_hit or f"{m.body(rb).name} hit {m.body(ob).name} {self.phase}".rstrip()
                elif ob == self.table_id and self.guard_table:
                    return True
        return False


def _tips_on_table(world: World) -> bool:
    m, d = world.model, world.data
    tid = m.body("table").id
    for i in range(d.ncon):
        con = d.contact[i]
        b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
        other = b2 if b1 == tid else b1 if b2 == tid else None
        if other is not None and m.body(other).name.startswith(GRIPPER_PREFIX):
            return True
    return False


def _between_fingers(world: World, objects: Sequence[str]) -> tuple[str, ...]:
    """The bodies of ``objects`` touching both fingers."""
    m, d = world.model, world.data
    touch: dict[int, set[str]] = {m.body(b).id: set() for b in objects}
    for i in range(d.ncon):
        con = d.contact[i]
        b1, b2 = int(m.geom_bodyid[con.geom1]), int(m.geom_bodyid[con.geom2])
        for ob, other in ((b1, b2), (b2, b1)):
            if ob in touch:
                name = m.body(other).name
                if name.startswith(GRIPPER_PREFIX + "l_finger"):
                    touch[ob].add("l")
                elif name.startswith(GRIPPER_PREFIX + "r_finger"):
                    touch[ob].add("r")
    return tuple(m.body(b).name for b, s in touch.items() if s == {"l", "r"})


def _follow(arm: Arm, qs: tuple[np.ndarray, ...], duration_s: float, mon: _Monitor) -> bool:
    """Servo through joint waypoints in ``duration_s``; False when the monitor stopped it."""
    for q in qs:
        if not arm.move_joints(q, duration_s / len(qs), mon, settle_s=0.0):
            return False
    arm.wait(0.15, mon)
    return True


def _pose(arm: Arm) -> np.ndarray:
    p, R = arm.eef_pose()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _descend(arm: Arm, motion: GraspMotion, mon: _Monitor) -> tuple[np.ndarray, float | None, float]:
    """Down the planned approach to the commanded TCP, the last SLOW_APPROACH_M slowly and guarded.

    Returns the TCP pose where the descent ended, how far short of the commanded TCP along the
    approach a finger tip's touch on the table stopped it (None: it arrived), and how far the arm
    then backed off along the approach to free the tips (m)."""
    T = motion.tcp_base
    R, goal, a = T[:3, :3], T[:3, 3], T[:3, 2]
    mon.guard_table = True
    done = _follow(arm, motion.q_fast, FAST_DESCENT_S, mon)
    done = done and _follow(arm, motion.q_slow, SLOW_APPROACH_M / DESCENT_SLOW_M_S, mon)
    mon.guard_table = False
    reached = _pose(arm)
    if done:
        return reached, None, 0.0
    # A finger tip met the table (Baxter senses the end-point force): back off along the approach
    # from where it touched until the tips are free, instead of dragging them over the table.
    touch = reached[:3, 3]
    short = float((goal - touch) @ a)
    backoff = 0.0
    for k in range(1, GUARD_BACKOFF_STEPS + 1):
        r2 = arm.solve(touch - k * GUARD_BACKOFF_M * a, R, q_seed=arm.q, n_random=2)
        if not r2.ok:
            break
        arm.move_joints(r2.q, 0.15, mon, settle_s=0.1)
        backoff = k * GUARD_BACKOFF_M
        if not _tips_on_table(arm.world):
            break
    return reached, short, backoff


def run_grasp(
    world: World,
    arm: Arm,
    grasp: CameraGrasp,
    motion: GraspMotion,
    objects: Sequence[str],
    gripper: GripperConstants = RETHINK,
    hold_s: float = HOLD_S,
) -> Execution:
    """Execute a planned grasp (:func:`plan_grasp`) from the arm's current pose and classify it:
    success when, after the hold, one of ``objects`` is >= SUCCESS_LIFT_M above its start and
    touches both fingers and nothing else does; else ``ik``, ``collision``, ``missed``, ``slip`` or
    ``multiple`` (more than one object between the fingers)."""
    m, d = world.model, world.data
    T = motion.tcp_base
    opening = gripper.opening_m(grasp.width_m)

    def out(success: bool, reason: str | None, message: str, **kw) -> Execution:
        return Execution(success, reason, message, grasp, T, motion.symmetric_flip, opening, **kw)

    if not motion.ok:
        return out(False, "ik", motion.message)
    ids = [m.body(b).id for b in objects]
    x0 = {i: d.xpos[i].copy() for i in ids}
    quat0 = {i: d.xquat[i].copy() for i in ids}
    mon = _Monitor(world, objects)
    arm.set_gripper((opening - MIN_OPENING_M) / (MAX_OPENING_M - MIN_OPENING_M))
    assert motion.q_pre is not None  # an ok motion has its path
    mon.phase = "on the way to the pre-grasp"
    arm.move_joints(motion.q_pre, 1.5, mon)
    mon.phase = "during the descent"
    reached, short, backoff = _descend(arm, motion, mon)
    p, R = arm.eef_pose()
    kw = {"tcp_reached_base": reached, "guard_stop_m": short, "backoff_m": backoff}
    if mon.arm_hit:
        return out(False, "collision", mon.arm_hit, **kw)
    for i in ids:
        moved = float(np.linalg.norm(d.xpos[i][:2] - x0[i][:2]))
        tilt = 2 * np.degrees(np.arccos(min(1.0, abs(float(np.dot(d.xquat[i], quat0[i]))))))
        if moved > PUSH_LIMIT_M or (tilt > PUSH_TILT_DEG and d.xpos[i][2] > x0[i][2] + 0.01):
            return out(
                False, "collision", f"the fingers pushed {m.body(i).name} {moved * 100:.1f} cm before closing", **kw
            )
    mon.active = False
    arm.close_gripper()
    arm.wait(0.6)
    if not _between_fingers(world, objects):
        lq, rq = arm.finger_q()
        return out(False, "missed", f"nothing between the fingers (finger joints {lq:.4f}, {rq:.4f})", **kw)
    if short is None:
        _follow(arm, motion.q_lift, 1.2, mon)
    else:  # lift from where the guard left the hand
        r = arm.move_cartesian([p + np.array([0.0, 0.0, LIFT_HEIGHT_M * s]) for s in (0.33, 0.66, 1.0)], R, 1.2)
        if not r.ok:
            return out(False, "ik", r.message, **kw)
    lifted = {i: float(d.xpos[i][2] - x0[i][2]) for i in ids}
    if max(lifted.values()) < 0.02:
        return out(False, "missed", f"nothing came up (lifted {max(lifted.values()) * 100:.1f} cm)", **kw)
    arm.wait(hold_s)
    held = _between_fingers(world, objects)
    up = [b for b in held if float(d.xpos[m.body(b).id][2] - x0[m.body(b).id][2]) >= SUCCESS_LIFT_M]
    best = max(float(d.xpos[i][2] - x0[i][2]) for i in ids)
    if len(up) == 1 and len(held) == 1:
        return out(True, None, f"held {hold_s:.1f} s at +{best * 100:.1f} cm", held=held, **kw)
    if len(held) > 1:
        return out(False, "multiple", f"{len(held)} objects between the fingers: {', '.join(held)}", held=held, **kw)
    return out(False, "slip", f"lost during lift/hold (highest object at +{best * 100:.1f} cm)", held=held, **kw)


def execute_grasp(
    world: World,
    arm: Arm,
    grasp: CameraGrasp,
    T_base_camera_est: np.ndarray,
    objects: Sequence[str],
    gripper: GripperConstants = RETHINK,
    hold_s: float = HOLD_S,
) -> Execution:
    """Plan (:func:`plan_grasp`) and execute (:func:`run_grasp`) one grasp given in the camera frame."""
    motion = plan_grasp(arm, grasp, T_base_camera_est, gripper)
    return run_grasp(world, arm, grasp, motion, objects, gripper, hold_s)


def pose_error(T: np.ndarray, T_ref: np.ndarray) -> tuple[float, float]:
    """(position error m, rotation error rad) of T against T_ref."""
    return float(np.linalg.norm(T[:3, 3] - T_ref[:3, 3])), rotation_angle_rad(T[:3, :3], T_ref[:3, :3])
