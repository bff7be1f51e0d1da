"""Inverse kinematics of the grip site over Baxter's 7 left-arm joints, with mink.

Each iteration solves mink's QP (``daqp``) on the world's own model, on a private ``MjData``:
a :class:`mink.FrameTask` on ``grip_site`` (position and orientation), a low-cost
:class:`mink.PostureTask` towards ``LEFT_READY`` (elbow up and out, clear of the torso), every
other dof frozen (:class:`mink.DofFreezingTask` as an equality constraint), and as inequality
constraints the joint limits, a per-iteration step cap (:class:`mink.VelocityLimit`) and
:class:`mink.CollisionAvoidanceLimit` pairs: the hand, gripper body and finger crossbars keep
``TABLE_CLEARANCE_M`` from the table top, the forearm and hand keep ``SELF_CLEARANCE_M`` from
the torso, head and right arm. The finger bars and tips are left out of the table pairs: guarded
descents aim them at and below the table on purpose.

Success = position error <= ``IK_POS_TOL_M`` and orientation error <= ``IK_ROT_TOL_RAD``, with
the constraints checked on the final configuration (a linearised constraint can be overstepped).
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from fuzzygrasp.simulator.world import EEF_SITE, GRIPPER_PREFIX, LEFT_ARM_JOINTS, ROBOT_PREFIX

IK_POS_TOL_M = 5e-4
IK_ROT_TOL_RAD = np.deg2rad(0.5)
#: The forearm and hand keep this far from the rest of the robot (a QP constraint).
SELF_CLEARANCE_M = 0.005
#: The hand, gripper body and finger crossbars keep this far from the table top (a QP constraint);
#: a solution nearer than TABLE_ACCEPT_M (the linearised constraint oversteps a little) is rejected.
TABLE_CLEARANCE_M = 0.01
TABLE_ACCEPT_M = 0.008
TABLE_GEOM = "table_top"
#: A joint configuration of the left arm with the gripper over the table (seed, posture target).
LEFT_READY = (0.05, -0.55, -1.3, 1.6, 0.6, 1.25, -0.3)
#: Largest change of any joint in one iteration (rad): a trust region for the linearisation.
STEP_MAX_RAD = 0.25
QP_SOLVER = "daqp"

_FRAME_POSITION_COST = 1.0  # per m
_FRAME_ORIENTATION_COST = 0.5  # per rad
_POSTURE_COST = 5e-3  # per rad
_DAMPING = 1e-4
#: Within this of the target the posture task is dropped (its pull would bias the frame task's
#: fixed point); the iteration then goes on to _PRECISE_* or until it stops converging.
_POLISH_FROM_M = 2e-3
_POLISH_FROM_RAD = np.deg2rad(2.0)
_PRECISE_M = 2e-5
_PRECISE_RAD = np.deg2rad(0.02)
#: A seed whose error (m + rad x _M_PER_RAD) has not fallen by 1 % in this many iterations is given up.
_STALL_ITERS = 10
_M_PER_RAD = 0.1
#: Collision pairs enter the QP from this distance on.
_DETECT_M = 0.10
#: Negative bound relaxation of the table pairs: a pair inside its minimum distance must separate
#: by this much per iteration, so that a hand held off the table does not creep down through the
#: linearisation error. (Self pairs have none: it would hold the elbow further from the torso than
#: SELF_CLEARANCE_M and lose solutions; a self pair that creeps is caught by Arm.self_collision.)
_PUSH_OUT_M = 1e-3
_TABLE_LINKS = ("left_lower_forearm", "left_wrist", "left_hand", "gripper0_gripper_base")
_TABLE_FINGER_GEOMS = ("l_finger_g1", "r_finger_g1")
_SELF_LINKS = (
    "left_upper_elbow",
    "left_lower_elbow",
    "left_upper_forearm",
    "left_lower_forearm",
    "left_wrist",
    "left_hand",
    "gripper0_gripper_base",
    "gripper0_l_finger",
    "gripper0_r_finger",
)


class IKError(RuntimeError):
    """No joint configuration reaches the target pose (see ``.result``)."""

    def __init__(self, result: IKResult) -> None:
        self.result = result
        super().__init__(result.message)


@dataclass(frozen=True)
class IKResult:
    ok: bool
    q: np.ndarray  # 7 left-arm joint angles (rad), best found even when not ok
    pos_err_m: float
    rot_err_rad: float
    iterations: int
    message: str


def rotation_topdown(closing_dir_base: np.ndarray) -> np.ndarray:
    """Rotation (columns = grip-site axes in the base frame) of a top-down gripper.

    The grip site's z axis is the approach (down); its x axis is the closing direction
    (the Rethink gripper's fingers slide along -x of ``grip_site``)."""
    c = np.asarray(closing_dir_base, float).copy()
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError("closing_dir_base: must be a finite 3-vector (base frame)")
    c[2] = 0.0
    n = np.linalg.norm(c)
    if n < 1e-9:
        raise ValueError("closing_dir_base: must have a horizontal component for a top-down grasp")
    c /= n
    z = np.array([0.0, 0.0, -1.0])
    y = np.cross(z, c)
    return np.column_stack([c, y, z])


def rotation_angle_rad(R: np.ndarray, R_target: np.ndarray) -> float:
    """Angle of the rotation taking R onto R_target."""
    cos = (float(np.trace(R.T @ R_target)) - 1.0) / 2.0
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


def _geoms_of(model: mujoco.MjModel, body_suffixes: tuple[str, ...]) -> list[int]:
    bodies = {model.body(ROBOT_PREFIX + b).id for b in body_suffixes}
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies and model.geom_conaffinity[g]]


def _rest_of_robot_geoms(model: mujoco.MjModel) -> list[int]:
    out = []
    for g in range(model.ngeom):
        name = model.body(model.geom_bodyid[g]).name
        if (
            name.startswith(ROBOT_PREFIX)
            and not name.startswith(ROBOT_PREFIX + "left_")
            and not name.startswith(GRIPPER_PREFIX)
            and (model.geom_contype[g] or model.geom_conaffinity[g])
        ):
            out.append(g)
    return out


@dataclass(frozen=True)
class SeedRun:
    """One run of the iteration from one seed."""

    converged: bool
    q: np.ndarray
    pos_err_m: float
    rot_err_rad: float
    iterations: int
    table_violation: str  # "" or the hand geom too near the table in the final configuration


class ArmIK:
    """mink IK of the grip site on ``model``, moving only the left-arm joints."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.config = mink.Configuration(model)
        self.qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in LEFT_ARM_JOINTS])
        dadr = [int(model.jnt_dofadr[model.joint(n).id]) for n in LEFT_ARM_JOINTS]
        self.lo = np.array([model.jnt_range[model.joint(n).id][0] for n in LEFT_ARM_JOINTS])
        self.hi = np.array([model.jnt_range[model.joint(n).id][1] for n in LEFT_ARM_JOINTS])
        self.site = model.site(EEF_SITE).id
        self.frame_task = mink.FrameTask(
            EEF_SITE,
            "site",
            position_cost=_FRAME_POSITION_COST,
            orientation_cost=_FRAME_ORIENTATION_COST,
            lm_damping=1.0,
        )
        posture_cost = np.zeros(model.nv)
        posture_cost[dadr] = _POSTURE_COST
        self.posture_task = mink.PostureTask(model, cost=posture_cost)
        self._freeze = [mink.DofFreezingTask(model, [i for i in range(model.nv) if i not in dadr])]
        hinge_or_slide = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        self._limited = np.array(
            [j for j in range(model.njnt) if model.jnt_limited[j] and int(model.jnt_type[j]) in hinge_or_slide],
            dtype=int,
        )
        self._table = model.geom(TABLE_GEOM).id
        table = [self._table]
        near_table = _geoms_of(model, _TABLE_LINKS) + [model.geom(GRIPPER_PREFIX + g).id for g in _TABLE_FINGER_GEOMS]
        self.table_limit = mink.CollisionAvoidanceLimit(
            model,
            [(near_table, table)],
            minimum_distance_from_collisions=TABLE_CLEARANCE_M,
            collision_detection_distance=_DETECT_M,
            bound_relaxation=-_PUSH_OUT_M,
        )
        self.self_limit = mink.CollisionAvoidanceLimit(
            model,
            [(_geoms_of(model, _SELF_LINKS), _rest_of_robot_geoms(model))],
            minimum_distance_from_collisions=SELF_CLEARANCE_M,
            collision_detection_distance=_DETECT_M,
        )
        self.limits = [
            mink.ConfigurationLimit(model),
            mink.VelocityLimit(model, {n: STEP_MAX_RAD for n in LEFT_ARM_JOINTS}),
            self.table_limit,
            self.self_limit,
        ]
        self._fromto = np.zeros(6)

    def table_violation(self) -> str:
        """The hand/gripper-body geom nearer than TABLE_ACCEPT_M to the table now, or ""."""
        m, d = self.model, self.config.data
        for g1, g2 in self.table_limit.geom_id_pairs:
            dist = mujoco.mj_geomDistance(m, d, g1, g2, TABLE_CLEARANCE_M, self._fromto)
            if dist < TABLE_ACCEPT_M:
                hand = g1 if g2 == self._table else g2
                return f"{m.geom(hand).name} {dist * 1000:.1f} mm from the table"
        return ""

    def errors(self, p_target: np.ndarray, R_target: np.ndarray) -> tuple[float, float]:
        d = self.config.data
        p = d.site_xpos[self.site]
        R = d.site_xmat[self.site].reshape(3, 3)
        return float(np.linalg.norm(p_target - p)), rotation_angle_rad(R, R_target)

    def run(self, qpos: np.ndarray, q0: np.ndarray, p_target: np.ndarray, R_target: np.ndarray, iters: int) -> SeedRun:
        """Iterate from left-arm joints q0; the other joints stay at qpos, clipped into their ranges
        (a frozen joint outside its range would make the QP infeasible)."""
        m = self.model
        q_full = np.array(qpos, float)
        q_full[self.qadr] = q0
        lo, hi = m.jnt_range[self._limited].T
        adr = m.jnt_qposadr[self._limited]
        q_full[adr] = np.clip(q_full[adr], lo, hi)
        self.config.update(q_full)
        self.frame_task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(R_target), p_target))
        q_post = q_full.copy()
        q_post[self.qadr] = LEFT_READY
        self.posture_task.set_target(q_post)
        pe, re = self.errors(p_target, R_target)
        best, best_it = pe + re * _M_PER_RAD, 0
        it = 0
        while it < iters and not (pe <= _PRECISE_M and re <= _PRECISE_RAD):
            near = pe <= _POLISH_FROM_M and re <= _POLISH_FROM_RAD
            tasks = [self.frame_task] if near else [self.frame_task, self.posture_task]
            it += 1
            try:
                v = mink.solve_ik(
                    self.config, tasks, 1.0, QP_SOLVER, damping=_DAMPING, limits=self.limits, constraints=self._freeze
                )
            except mink.NoSolutionFound:
                break
            self.config.integrate_inplace(v, 1.0)
            pe_last, re_last = pe, re
            pe, re = self.errors(p_target, R_target)
            if pe <= IK_POS_TOL_M and re <= IK_ROT_TOL_RAD and pe > 0.5 * pe_last and re > 0.5 * re_last:
                break  # within tolerance and no longer converging (a constraint holds it)
            if pe + re * _M_PER_RAD < 0.99 * best:
                best, best_it = pe + re * _M_PER_RAD, it
            elif it - best_it >= _STALL_ITERS:
                break
        # ConfigurationLimit holds the iterate inside the limits up to daqp's primal tolerance (1e-6).
        q = np.clip(self.config.data.qpos[self.qadr], self.lo, self.hi)
        converged = pe <= IK_POS_TOL_M and re <= IK_ROT_TOL_RAD
        return SeedRun(converged, q.copy(), pe, re, it, self.table_violation() if converged else "")
