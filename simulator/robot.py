"""Baxter's left arm: inverse kinematics (simulator/ik.py), joint position servos and the gripper.

IK tries several seeds (the current pose, ``LEFT_READY``, then random poses) and keeps the
converged solution nearest the reference pose; the random poses come from the caller's ``rng`` or
else the arm's own seeded generator, which every solve advances (so a result may depend on the
solves before it; pass ``rng`` where it must not); a target no seed reaches returns an
:class:`IKResult` with ``ok=False`` and the residuals (:meth:`Arm.solve_or_raise` raises
:class:`IKError`). Top-down grasps try both signs of the closing direction: the gripper is
symmetric.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from fuzzygrasp.simulator.ik import (
    IK_POS_TOL_M,
    IK_ROT_TOL_RAD,
    LEFT_READY,
    SELF_CLEARANCE_M,
    ArmIK,
    IKError,
    IKResult,
    rotation_topdown,
)
from fuzzygrasp.simulator.world import (
    CLOSE_OVERDRIVE_M,
    EEF_SITE,
    FINGER_CLOSED_Q,
    FINGER_OPEN_Q,
    GRIPPER_PREFIX,
    LEFT_ARM_JOINTS,
    ROBOT_PREFIX,
    World,
)

__all__ = ["IK_POS_TOL_M", "IK_ROT_TOL_RAD", "LEFT_READY", "Arm", "IKError", "IKResult", "rotation_topdown"]


def _checked_target(p_target: np.ndarray, R_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(p_target, float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError("p_target: must be a finite 3-vector (m, base frame)")
    R = np.asarray(R_target, float)
    if (
        R.shape != (3, 3)
        or not np.all(np.isfinite(R))
        or not np.allclose(R.T @ R, np.eye(3), atol=1e-6)
        or np.linalg.det(R) < 0
    ):
        raise ValueError("R_target: must be a 3x3 rotation matrix (base frame)")
    return p, R


class Arm:
    """Left arm + gripper of a :class:`World`: IK, servo motions and gripper commands."""

    def __init__(self, world: World, seed: int = 0) -> None:
        self.world = world
        m = world.model
        self._scratch = mujoco.MjData(m)
        self.ik = ArmIK(m)
        self.qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in LEFT_ARM_JOINTS])
        self.act = np.array([m.actuator("pos_" + n).id for n in LEFT_ARM_JOINTS])
        self.lo, self.hi = self.ik.lo, self.ik.hi
        self.site = m.site(EEF_SITE).id
        self.grip_act = (
            m.actuator(GRIPPER_PREFIX + "gripper_l_finger_joint").id,
            m.actuator(GRIPPER_PREFIX + "gripper_r_finger_joint").id,
        )
        self.finger_qadr = (
            m.jnt_qposadr[m.joint(GRIPPER_PREFIX + "l_finger_joint").id],
            m.jnt_qposadr[m.joint(GRIPPER_PREFIX + "r_finger_joint").id],
        )
        self._rng = np.random.default_rng(seed)
        names = [m.body(b).name for b in range(m.nbody)]
        self._left_body = np.array(
            [n.startswith(ROBOT_PREFIX + "left_") or n.startswith(GRIPPER_PREFIX) for n in names]
        )
        self._robot_body = np.array([n.startswith(ROBOT_PREFIX) for n in names])

    def self_collision(self, q: np.ndarray) -> str | None:
        """Name of a left-arm / rest-of-robot geom pair nearer than SELF_CLEARANCE_M at q, or None."""
        m, d = self.world.model, self._scratch
        d.qpos[:] = self.world.data.qpos
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if (
                c.dist < SELF_CLEARANCE_M
                and self._robot_body[b1]
                and self._robot_body[b2]
                and (self._left_body[b1] != self._left_body[b2])
            ):
                return f"{m.geom(c.geom1).name} / {m.geom(c.geom2).name}"
        return None

    # ---------------------------------------------------------------- kinematics
    @property
    def q(self) -> np.ndarray:
        return self.world.data.qpos[self.qadr].copy()

    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation matrix) of the grip site for left-arm joints q."""
        d = self._scratch
        d.qpos[:] = self.world.data.qpos
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.world.model, d)
        return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy()

    def eef_pose(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.world.data
        return d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy()

    def _solve_from(self, q0: np.ndarray, p_t: np.ndarray, R_t: np.ndarray, iters: int) -> IKResult:
        r = self.ik.run(self.world.data.qpos, np.clip(np.asarray(q0, float), self.lo, self.hi), p_t, R_t, iters)
        if r.converged:
            if r.table_violation:
                return IKResult(
                    False,
                    r.q,
                    r.pos_err_m,
                    r.rot_err_rad,
                    r.iterations,
                    f"only solutions too near the table ({r.table_violation})",
                )
            hit = self.self_collision(r.q)
            if hit:
                return IKResult(
                    False, r.q, r.pos_err_m, r.rot_err_rad, r.iterations, f"only self-colliding solutions ({hit})"
                )
            return IKResult(True, r.q, r.pos_err_m, r.rot_err_rad, r.iterations, "ok")
        return IKResult(
            False,
            r.q,
            r.pos_err_m,
            r.rot_err_rad,
            r.iterations,
            f"IK did not converge: position error {r.pos_err_m * 1000:.1f} mm, "
            f"rotation error {np.rad2deg(r.rot_err_rad):.1f} deg",
        )

    def solve(
        self,
        p_target: np.ndarray,
        R_target: np.ndarray,
        q_seed: np.ndarray | None = None,
        n_random: int = 6,
        iters: int = 150,
        rng: np.random.Generator | None = None,
    ) -> IKResult:
        """IK for the grip site; tries seeds until one converges (nearest to q_seed wins).

        The ``n_random`` random seeds are drawn from ``rng``, else from the arm's own generator."""
        p_target, R_target = _checked_target(p_target, R_target)
        q_ref = self.q if q_seed is None else np.asarray(q_seed, float)
        seeds = [q_ref, np.array(LEFT_READY)]
        gen = self._rng if rng is None else rng
        seeds += [gen.uniform(self.lo * 0.8, self.hi * 0.8) for _ in range(n_random)]
        best_fail: IKResult | None = None
        oks: list[IKResult] = []
        for s in seeds:
            r = self._solve_from(s, p_target, R_target, iters)
            if r.ok:
                oks.append(r)
                if len(oks) >= 2 or s is seeds[0]:
                    break
            elif best_fail is None or r.pos_err_m < best_fail.pos_err_m:
                best_fail = r
        if oks:
            return min(oks, key=lambda r: float(np.linalg.norm(r.q - q_ref)))
        assert best_fail is not None
        return IKResult(
            False,
            best_fail.q,
            best_fail.pos_err_m,
            best_fail.rot_err_rad,
            best_fail.iterations,
            f"unreachable: target {np.round(p_target, 3).tolist()} m — best of {len(seeds)} seeds left "
            f"{best_fail.pos_err_m * 1000:.1f} mm / {np.rad2deg(best_fail.rot_err_rad):.1f} deg ({best_fail.message})",
        )

    def solutions(
        self,
        p_target: np.ndarray,
        R_target: np.ndarray,
        rng: np.random.Generator,
        n_random: int = 8,
        q_seed: np.ndarray | None = None,
        iters: int = 150,
        min_apart_rad: float = 0.1,
    ) -> list[IKResult]:
        """Every distinct accepted solution (joints more than ``min_apart_rad`` apart) from the seeds
        ``q_seed`` (default: the current pose), ``LEFT_READY`` and ``n_random`` random poses of
        ``rng``, nearest to ``q_seed`` first: the start configurations a controller can plan from."""
        p_target, R_target = _checked_target(p_target, R_target)
        q_ref = self.q if q_seed is None else np.asarray(q_seed, float)
        seeds = [q_ref, np.array(LEFT_READY)] + [rng.uniform(self.lo * 0.8, self.hi * 0.8) for _ in range(n_random)]
        found: list[IKResult] = []
        for s in seeds:
            r = self._solve_from(s, p_target, R_target, iters)
            if r.ok and all(float(np.max(np.abs(r.q - f.q))) > min_apart_rad for f in found):
                found.append(r)
        return sorted(found, key=lambda r: float(np.linalg.norm(r.q - q_ref)))

    def solve_topdown(
        self,
        p_target: np.ndarray,
        closing_dir_base: np.ndarray,
        q_seed: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
    ) -> IKResult:
        """Top-down IK; tries both signs of the (symmetric) closing direction."""
        c = np.asarray(closing_dir_base, float)
        q_ref = self.q if q_seed is None else np.asarray(q_seed, float)
        results = [self.solve(p_target, rotation_topdown(s * c), q_seed=q_ref, rng=rng) for s in (1.0, -1.0)]
        oks = [r for r in results if r.ok]
        if oks:
            return min(oks, key=lambda r: float(np.linalg.norm(r.q - q_ref)))
        return min(results, key=lambda r: r.pos_err_m)

    def solve_or_raise(
        self, p_target: np.ndarray, R_target: np.ndarray, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        r = self.solve(p_target, R_target, rng=rng)
        if not r.ok:
            raise IKError(r)
        return r.q

    # ---------------------------------------------------------------- motion
    def move_joints(
        self,
        q_target: np.ndarray,
        duration_s: float,
        monitor: Callable[[], bool | None] | None = None,
        settle_s: float = 0.15,
    ) -> bool:
        """Servo the arm along a minimum-jerk joint path to q_target, stepping physics.

        ``monitor`` runs after every step; if it returns True the motion stops where the arm is
        (a guarded move) and this returns False."""
        m, d = self.world.model, self.world.data
        q0 = d.ctrl[self.act].copy()
        q_target = np.clip(np.asarray(q_target, float), self.lo, self.hi)
        n = max(1, int(round(duration_s / m.opt.timestep)))
        for i in range(1, n + 1):
            s = i / n
            s = 10 * s**3 - 15 * s**4 + 6 * s**5
            d.ctrl[self.act] = q0 + s * (q_target - q0)
            mujoco.mj_step(m, d)
            if monitor is not None and monitor():
                d.ctrl[self.act] = d.qpos[self.qadr]
                return False
        self.wait(settle_s, monitor)
        return True

    def wait(self, seconds: float, monitor: Callable[[], bool | None] | None = None) -> None:
        m, d = self.world.model, self.world.data
        for _ in range(int(round(seconds / m.opt.timestep))):
            mujoco.mj_step(m, d)
            if monitor is not None:
                monitor()

    def move_cartesian(
        self,
        waypoints: list[np.ndarray],
        R_target: np.ndarray,
        duration_s: float,
        monitor: Callable[[], bool | None] | None = None,
    ) -> IKResult:
        """Straight-ish line: IK at each waypoint (warm-started), servo through them.

        A monitor returning True stops the motion (guarded move); the result is still ok, with
        ``message="stopped"``."""
        q = self.world.data.ctrl[self.act].copy()
        qs = []
        for p in waypoints:
            r = self.solve(p, R_target, q_seed=q, n_random=2)
            if not r.ok:
                return r
            q = r.q
            qs.append(q)
        for q in qs:
            if not self.move_joints(q, duration_s / len(qs), monitor, settle_s=0.0):
                return IKResult(True, self.q, 0.0, 0.0, 0, "stopped")
        self.wait(0.15, monitor)
        return IKResult(True, q, 0.0, 0.0, 0, "ok")

    # ---------------------------------------------------------------- gripper
    def set_gripper(self, opening: float) -> None:
        """opening in [0, 1]: 0 = fully closed command, 1 = fully open."""
        opening = float(np.clip(opening, 0.0, 1.0))
        q = FINGER_CLOSED_Q + opening * (FINGER_OPEN_Q - FINGER_CLOSED_Q)
        d = self.world.data
        d.ctrl[self.grip_act[0]] = q
        d.ctrl[self.grip_act[1]] = -q

    def open_gripper(self) -> None:
        self.set_gripper(1.0)

    def close_gripper(self) -> None:
        """Force-limited close (world.py): aim past the closed limit so each finger pushes with the
        servo's full force limit until the object or the limit stops it."""
        d = self.world.data
        q = FINGER_CLOSED_Q - CLOSE_OVERDRIVE_M
        d.ctrl[self.grip_act[0]] = q
        d.ctrl[self.grip_act[1]] = -q

    def finger_q(self) -> tuple[float, float]:
        d = self.world.data
        return float(d.qpos[self.finger_qadr[0]]), float(d.qpos[self.finger_qadr[1]])
