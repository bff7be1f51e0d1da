"""Clutter removal, as VGN (Breyer et al. 2020) and GIGA (Jiang et al. 2021) run it.

A round puts ``per_round`` objects on the table: **packed** (upright at random (x, y, yaw) in
:data:`PACKED_REGION`, touching allowed, no overlap: a pose whose geoms penetrate a placed one is
redrawn) or **pile** (dropped one by one at random orientations into a box of
:data:`PILE_BOX_INNER_M` that is then removed). Objects off the table when it settles are out
of the round (objects beyond the arm's reach, ``REACH_*``, stay and are only recorded). Each step: capture, plan through the planner registry of
:mod:`fuzzygrasp.simulator.trial` (the service only through the SDK), execute the best grasp
that IK accepts verbatim (:mod:`fuzzygrasp.simulator.executor`), take the grasped object out,
re-capture. A grasp succeeds when after the lift and hold exactly one object is between the
fingers. A round ends when the table is clear, when the planner returns no viable grasp, after
:data:`MAX_CONSECUTIVE_FAILURES` failures in a row, or after ``2 * per_round + 2`` attempts.
The background frame of the empty table is rendered once per round; without it only the
frame is sent. Round ``r`` draws its scene and calibration error from
``default_rng([seed, r, 0])`` and its sensor noise and planner randomness from
``default_rng([seed, r, 1])``, so every planner and both background modes meet the same scenes.
See docs/decisions.md, "Clutter removal".
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import mujoco
import numpy as np

from fuzzygrasp.client.noise import NO_NOISE, KinectNoise
from fuzzygrasp.simulator.camera import RGBDCamera
from fuzzygrasp.simulator.clutter_attribution import ObjectLabels, rectangle_objects
from fuzzygrasp.simulator.executor import HOLD_S, RETHINK, Execution, run_grasp
from fuzzygrasp.simulator.objects import ObjectFile, load_object_spec, object_lowest_z, place_object
from fuzzygrasp.simulator.robot import Arm
from fuzzygrasp.simulator.trial import (
    CLIENT_SIDE_PLANNERS,
    EXECUTION,
    PLANNERS,
    Candidate,
    PlanRequest,
    first_reachable,
    perturb_calibration,
)
from fuzzygrasp.simulator.world import (
    FINGERTIP_BELOW_EEF_M,
    LEFT_HOME,
    PLACEMENT_REGION,
    TABLE_EXTENT,
    TABLE_TOP_Z,
    World,
    build_spec,
    compile_world,
)

SCENES = ("packed", "pile")
#: Where packed objects go (x_min, x_max, y_min, y_max), base frame: the trials' placement region.
PACKED_REGION = PLACEMENT_REGION
#: Deeper than this (m) into a placed object, a packed pose overlaps and is redrawn.
PACKED_PENETRATION_M = 0.001
PACKED_TRIES = 60
#: The pile box: inner (x, y) size, wall height and thickness (m), centred on the placement region.
PILE_BOX_INNER_M = (0.16, 0.18)
PILE_WALL_HEIGHT_M = 0.20
PILE_WALL_M = 0.01
PILE_CENTER = ((PLACEMENT_REGION[0] + PLACEMENT_REGION[1]) / 2, (PLACEMENT_REGION[2] + PLACEMENT_REGION[3]) / 2)
#: A pile object starts with its lowest point this far above the pile's highest point so far.
PILE_DROP_GAP_M = 0.02
#: Settling: step until every object on the table moves slower than SETTLE_SPEED (m/s, rad/s),
#: for at least SETTLE_MIN_S and at most SETTLE_MAX_S.
SETTLE_SPEED = 0.02
SETTLE_MIN_S = 0.3
SETTLE_MAX_S = 3.0
MAX_CONSECUTIVE_FAILURES = 2
#: An object is out of reach when the arm cannot reach its centre top-down (finger tips at the
#: centre, at least REACH_TIP_HEIGHT_M above the table, closing along any of REACH_YAWS); recorded
#: per round and per step, never acted on. IK seeds from REACH_SEED; an object is checked again
#: once it has moved REACH_RECHECK_M.
REACH_TIP_HEIGHT_M = 0.02
REACH_YAWS = (0.0, np.pi / 2)
REACH_SEED = 7
REACH_RECHECK_M = 0.01
#: After a grasp: lift the hand this far, then go home (joint space).
RETREAT_M = 0.10
SLOT_PREFIX = "c"
_PARKED_Z = -3.0  # below the opaque floor, out of sight


class ClutterError(ValueError):
    """A bad clutter setting; ``field`` names it."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


@dataclass(frozen=True)
class ClutterConfig:
    """One benchmark cell: a scene kind, a planner, the calibration error, background or not."""

    scene: str = "packed"
    per_round: int = 5
    rounds: int = 20
    seed: int = 0
    planner: str = "fuzzy"
    calib_t_m: float = 0.005
    calib_rot_deg: float = 2.0
    background: bool = True
    noise: bool = True
    hold_s: float = HOLD_S
    deadline_s: float | None = None

    def __post_init__(self) -> None:
        if self.scene not in SCENES:
            raise ClutterError("scene", f"must be one of {SCENES}, got {self.scene!r}")
        if not 1 <= self.per_round <= 12:
            raise ClutterError("per_round", f"must be 1..12, got {self.per_round}")
        if self.rounds < 1:
            raise ClutterError("rounds", f"must be >= 1, got {self.rounds}")
        if self.planner not in PLANNERS:
            raise ClutterError("planner", f"must be one of {tuple(PLANNERS)}, got {self.planner!r}")
        if self.calib_t_m < 0 or self.calib_rot_deg < 0:
            raise ClutterError("calib_error", "translation (m) and rotation (deg) must be >= 0")
        if self.hold_s < 0:
            raise ClutterError("hold_s", f"must be >= 0, got {self.hold_s}")

    @property
    def max_attempts(self) -> int:
        return 2 * self.per_round + 2


@dataclass
class StepRecord:
    """One step of a round: what the planner returned, what ran, what came of it."""

    round: int
    step: int
    on_table: tuple[str, ...]  # object names (slot prefix removed) before the step
    candidates: list[Candidate] = field(default_factory=list)
    executed: Candidate | None = None
    execution: Execution | None = None
    success: bool = False
    reason: str | None = None  # a failure reason, or "no_grasp" (ends the round, not an attempt)
    removed: str | None = None
    message: str = ""
    plan_ms: float | None = None
    roundtrip_ms: float | None = None
    grasps_tried: int = 0
    ik_refusals: list[str] = field(default_factory=list)  # why IK refused each candidate it skipped
    target: str | None = None  # the object the executed (else the best) grasp is on (ground truth, record only)
    target_in_reach: bool | None = None  # whether the arm reaches that object's centre top-down (REACH_*)
    rect_objects: dict[str, float] = field(default_factory=dict)  # objects under that rectangle, their shares
    roi_px: tuple[int, int, int, int] | None = None  # (u0, v0, u1, v1) around the objects on the table
    rgb: np.ndarray | None = field(default=None, repr=False)

    @property
    def attempt(self) -> bool:
        return self.reason != "no_grasp"

    def to_json(self) -> dict:
        e: dict[str, Any] = {
            "step": self.step,
            "on_table": list(self.on_table),
            "viable_grasps": len(self.candidates),
            "success": self.success,
            "reason": self.reason,
            "removed": self.removed,
            "message": self.message,
            "plan_ms": self.plan_ms,
            "roundtrip_ms": self.roundtrip_ms,
            "grasps_tried": self.grasps_tried,
            "ik_refusals": list(self.ik_refusals),
            "target": self.target,
            "target_in_reach": self.target_in_reach,
            "rect_objects": dict(self.rect_objects),
            "candidates": [_candidate_json(c) for c in self.candidates],
        }
        if self.execution is not None:
            e.update(self.execution.to_json())
        return e


@dataclass
class RoundRecord:
    """One round: the objects placed (on the table when it starts), the steps, why it ended."""

    round: int
    objects: tuple[str, ...]
    placed: int
    left_out: tuple[str, ...] = ()  # chosen but not on the table when the round starts
    steps: list[StepRecord] = field(default_factory=list)
    end: str = ""  # "cleared", "no_grasp", "failures" or "max_attempts"
    fell_off: int = 0
    out_of_reach: tuple[str, ...] = ()  # on the table at the start, beyond the arm's reach (see REACH_*)
    wall_s: float = 0.0
    T_base_camera_est: np.ndarray | None = field(default=None, repr=False)  # the calibration the robot used

    @property
    def attempts(self) -> int:
        return sum(s.attempt for s in self.steps)

    @property
    def successes(self) -> int:
        return sum(s.success for s in self.steps)

    def to_json(self) -> dict:
        return {
            "round": self.round,
            "objects": list(self.objects),
            "placed": self.placed,
            "left_out": list(self.left_out),
            "cleared": self.successes,
            "attempts": self.attempts,
            "end": self.end,
            "fell_off": self.fell_off,
            "out_of_reach": list(self.out_of_reach),
            "wall_s": round(self.wall_s, 2),
            "T_base_camera_est": None if self.T_base_camera_est is None else self.T_base_camera_est.tolist(),
            "steps": [s.to_json() for s in self.steps],
        }


def _candidate_json(c: Candidate) -> dict:
    return {
        "position_m": [float(v) for v in c.grasp.position_m],
        "quaternion_xyzw": [float(v) for v in c.grasp.quaternion_xyzw],
        "width_m": float(c.grasp.width_m),
        "center_px": [round(float(v), 2) for v in c.center_px],
        "angle_rad": round(float(c.angle_rad), 5),
        "width_px": round(float(c.width_px), 2),
        "height_px": round(float(c.height_px), 2),
        "quality": round(float(c.quality), 5),
    }


def choose_objects(objects: Sequence[ObjectFile], n: int, rng: np.random.Generator) -> list[ObjectFile]:
    """``n`` objects drawn without replacement (with replacement when the set is smaller)."""
    if not objects:
        raise ClutterError("objects", "the object set is empty")
    idx = rng.choice(len(objects), size=n, replace=len(objects) < n)
    return [objects[int(i)] for i in idx]


def _random_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


class ClutterScene:
    """A round's world: the robot, the table, one free body per chosen object (slots ``c0_``,
    ``c1_``, ...) and, for piles, the box (a mocap body). Objects out of the round are parked
    below the floor without collisions or gravity."""

    def __init__(self, objects: Sequence[ObjectFile], scene: str) -> None:
        if scene not in SCENES:
            raise ClutterError("scene", f"must be one of {SCENES}, got {scene!r}")
        self.scene = scene
        spec = build_spec()
        bodies = []
        for i, obj in enumerate(objects):
            src = load_object_spec(obj.path)
            body = src.worldbody.bodies[0]
            body.name = body.name or obj.name
            frame = spec.worldbody.add_frame()
            frame.pos = [0.0, 0.0, _PARKED_Z - i]
            att = frame.attach_body(body, f"{SLOT_PREFIX}{i}_", "")
            att.add_freejoint(name=f"{SLOT_PREFIX}{i}_free")
            bodies.append(att.name)
        if scene == "pile":
            self._add_box(spec)
        self.world: World = compile_world(spec)
        self.bodies: tuple[str, ...] = tuple(bodies)
        self.names = {b: obj.name for b, obj in zip(bodies, objects)}
        m = self.world.model
        self._bid = {b: m.body(b).id for b in bodies}
        self._geoms = {b: np.flatnonzero(m.geom_bodyid == self._bid[b]) for b in bodies}
        self._collide = {b: (m.geom_contype[g].copy(), m.geom_conaffinity[g].copy()) for b, g in self._geoms.items()}
        self.camera = RGBDCamera(self.world)
        self.labels = ObjectLabels(self.world, self.names, self.camera.width, self.camera.height)
        self.arm = Arm(self.world)
        self.active: set[str] = set()
        self._reach: dict[str, tuple[np.ndarray, bool]] = {}  # body -> (where it was checked, reachable)

    @staticmethod
    def _add_box(spec: mujoco.MjSpec) -> None:
        box = spec.worldbody.add_body(name="pile_box", mocap=True, pos=[*PILE_CENTER, TABLE_TOP_Z])
        (ix, iy), h, t = PILE_BOX_INNER_M, PILE_WALL_HEIGHT_M, PILE_WALL_M
        for sx, sy, hx, hy in (
            (1, 0, t / 2, iy / 2 + t),
            (-1, 0, t / 2, iy / 2 + t),
            (0, 1, ix / 2, t / 2),
            (0, -1, ix / 2, t / 2),
        ):
            g = box.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, h / 2])
            g.pos = [sx * (ix / 2 + t / 2), sy * (iy / 2 + t / 2), h / 2]
            g.rgba = [0.6, 0.5, 0.4, 1.0]

    def close(self) -> None:
        self.camera.close()
        self.labels.close()

    def name(self, body: str) -> str:
        return self.names[body]

    # ---------------------------------------------------------------- bodies in and out
    def _free(self, body: str) -> tuple[int, int]:
        m = self.world.model
        j = m.body_jntadr[self._bid[body]]
        return int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])

    def park(self, body: str) -> None:
        """Take ``body`` out of the round: below the floor, no collisions, no gravity, at rest."""
        m, d = self.world.model, self.world.data
        g = self._geoms[body]
        m.geom_contype[g] = 0
        m.geom_conaffinity[g] = 0
        m.body_gravcomp[self._bid[body]] = 1.0
        q, v = self._free(body)
        d.qpos[q : q + 7] = [0.0, 0.0, _PARKED_Z - self.bodies.index(body), 1.0, 0.0, 0.0, 0.0]
        d.qvel[v : v + 6] = 0.0
        self.active.discard(body)
        mujoco.mj_forward(m, d)

    def _unpark(self, body: str) -> None:
        m = self.world.model
        m.geom_contype[self._geoms[body]], m.geom_conaffinity[self._geoms[body]] = self._collide[body]
        m.body_gravcomp[self._bid[body]] = 0.0
        self.active.add(body)

    def on_table(self, body: str) -> bool:
        """The body's centre is above the table top (within 2 cm) and over the table."""
        p = self.world.data.xpos[self._bid[body]]
        x0, x1, y0, y1 = TABLE_EXTENT
        return bool(p[2] > TABLE_TOP_Z - 0.02 and x0 <= p[0] <= x1 and y0 <= p[1] <= y1)

    def cull(self) -> int:
        """Park the active bodies that left the table; how many."""
        gone = [b for b in sorted(self.active) if not self.on_table(b)]
        for b in gone:
            self.park(b)
        return len(gone)

    def in_reach(self, body: str) -> bool:
        """The arm reaches the body's centre top-down (see REACH_*); remembered until it moves."""
        p = self.world.data.xpos[self._bid[body]].copy()
        known = self._reach.get(body)
        if known is not None and float(np.linalg.norm(known[0] - p)) < REACH_RECHECK_M:
            return known[1]
        grip = np.array([p[0], p[1], max(float(p[2]), TABLE_TOP_Z + REACH_TIP_HEIGHT_M) + FINGERTIP_BELOW_EEF_M])
        ok = any(
            self.arm.solve_topdown(
                grip, np.array([np.cos(a), np.sin(a), 0.0]), rng=np.random.default_rng(REACH_SEED)
            ).ok
            for a in REACH_YAWS
        )
        self._reach[body] = (p, ok)
        return ok

    def roi_px(self, margin_m: float = 0.02) -> tuple[int, int, int, int] | None:
        """The pixel box (u0, v0, u1, v1) around the active objects' bounding spheres, true camera."""
        m, d = self.world.model, self.world.data
        geoms = [g for b in self.active for g in self._geoms[b]]
        if not geoms:
            return None
        T = self.camera.T_base_camera()
        K = self.camera.intrinsics
        P = (d.geom_xpos[geoms] - T[:3, 3]) @ T[:3, :3]
        r = (m.geom_rbound[geoms] + margin_m) * K.fx / P[:, 2]
        u, v = K.fx * P[:, 0] / P[:, 2] + K.cx, K.fy * P[:, 1] / P[:, 2] + K.cy
        return int((u - r).min()), int((v - r).min()), int((u + r).max()) + 1, int((v + r).max()) + 1

    def settle(self) -> None:
        """Step until the objects on the table are at rest (see SETTLE_SPEED), bounded."""
        d = self.world.data
        self.arm.wait(SETTLE_MIN_S)
        t = SETTLE_MIN_S
        while t < SETTLE_MAX_S:
            dofs = [self._free(b)[1] for b in self.active]
            if not dofs or max(float(np.abs(d.qvel[v : v + 6]).max()) for v in dofs) < SETTLE_SPEED:
                return
            self.arm.wait(0.1)
            t += 0.1

    def poses(self) -> dict[str, tuple[float, ...]]:
        """Each active body's (x, y, z, qw, qx, qy, qz)."""
        d = self.world.data
        return {
            b: tuple(float(v) for v in d.qpos[self._free(b)[0] : self._free(b)[0] + 7]) for b in sorted(self.active)
        }

    # ---------------------------------------------------------------- generation
    def reset(self) -> None:
        """Robot home, every object parked, the box (if any) away: the empty table."""
        mujoco.mj_resetData(self.world.model, self.world.data)
        self.world.reset_home()
        for b in self.bodies:
            self.park(b)
        self._box_at(_PARKED_Z - 20.0)
        self._reach.clear()

    def _box_at(self, z: float) -> None:
        if self.scene == "pile":
            self.world.data.mocap_pos[0] = [PILE_CENTER[0], PILE_CENTER[1], z]
            mujoco.mj_forward(self.world.model, self.world.data)

    def _penetrates(self, body: str) -> bool:
        m, d = self.world.model, self.world.data
        mine = self._bid[body]
        others = {self._bid[b] for b in self.active if b != body}
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
            if ((b1 == mine and b2 in others) or (b2 == mine and b1 in others)) and c.dist < -PACKED_PENETRATION_M:
                return True
        return False

    def place_packed(self, rng: np.random.Generator) -> None:
        """Each object upright at a random (x, y, yaw) in PACKED_REGION overlapping none placed
        before it (PACKED_TRIES draws, else it stays out), then settled."""
        m, d = self.world.model, self.world.data
        x0, x1, y0, y1 = PACKED_REGION
        for b in self.bodies:
            self._unpark(b)
            for _ in range(PACKED_TRIES):
                place_object(
                    m,
                    d,
                    b,
                    float(rng.uniform(x0, x1)),
                    float(rng.uniform(y0, y1)),
                    float(rng.uniform(-np.pi, np.pi)),
                    TABLE_TOP_Z,
                )
                if not self._penetrates(b):
                    break
            else:
                self.park(b)
        self.settle()

    def _pile_top_z(self) -> float:
        m, d = self.world.model, self.world.data
        top = TABLE_TOP_Z
        for b in self.active:
            for g in self._geoms[b]:
                top = max(top, float(d.geom_xpos[g][2] + m.geom_rbound[g]))
        return top

    def place_pile(self, rng: np.random.Generator) -> None:
        """Each object dropped at a random orientation into the box, above the pile so far; then
        the box is taken away and the pile settles."""
        m, d = self.world.model, self.world.data
        hx, hy = (s / 2 - 0.03 for s in PILE_BOX_INNER_M)
        self._box_at(TABLE_TOP_Z)
        for b in self.bodies:
            top = self._pile_top_z()
            self._unpark(b)
            q, v = self._free(b)
            d.qpos[q : q + 3] = [PILE_CENTER[0] + rng.uniform(-hx, hx), PILE_CENTER[1] + rng.uniform(-hy, hy), 0.0]
            d.qpos[q + 3 : q + 7] = _random_quaternion(rng)
            d.qvel[v : v + 6] = 0.0
            mujoco.mj_forward(m, d)
            d.qpos[q + 2] += top + PILE_DROP_GAP_M - object_lowest_z(m, d, b)
            mujoco.mj_forward(m, d)
            self.settle()
        self._box_at(_PARKED_Z - 20.0)
        self.settle()

    def generate(self, rng: np.random.Generator) -> int:
        """Reset, place the objects as the scene kind says, park those off the table; how many
        are on it."""
        self.reset()
        (self.place_packed if self.scene == "packed" else self.place_pile)(rng)
        self.cull()
        return len(self.active)

    # ---------------------------------------------------------------- the robot between steps
    def retreat(self) -> None:
        """Open, lift the hand RETREAT_M, go home, let the scene settle."""
        arm = self.arm
        arm.open_gripper()
        arm.wait(0.4)
        p, R = arm.eef_pose()
        arm.move_cartesian([p + np.array([0.0, 0.0, RETREAT_M])], R, 0.6)
        arm.move_joints(np.array(LEFT_HOME), 1.5)
        self.settle()


# --------------------------------------------------------------------------- a round
def _request(
    cfg: ClutterConfig,
    rgb: np.ndarray,
    depth: np.ndarray,
    background: tuple[np.ndarray, np.ndarray],
    scene: ClutterScene,
    rng: np.random.Generator,
    client: Any,
    T_est: np.ndarray,
) -> PlanRequest:
    """The planner's input; without the background a service planner is sent the frame alone
    (a client-side baseline, which cannot segment without it, still gets it)."""
    common = {"intrinsics": scene.camera.intrinsics, "rng": rng, "client": client, "deadline_s": cfg.deadline_s}
    if cfg.background or cfg.planner in CLIENT_SIDE_PLANNERS:
        bg_rgb, bg_depth = background
        return PlanRequest(rgb, depth, bg_rgb, bg_depth, T_base_camera_est=T_est, **common)
    # PlanRequest types its background non-optional; the service planners send None as "no background".
    return PlanRequest(rgb, depth, None, None, T_base_camera_est=T_est, **common)  # type: ignore[arg-type]


def _plan(cfg: ClutterConfig, req: PlanRequest, rec: StepRecord) -> list[Candidate] | None:
    try:
        out = PLANNERS[cfg.planner](req)
    except Exception as exc:  # the client's typed errors, whatever the transport
        rec.reason, rec.message = "service_error", f"{type(exc).__name__}: {exc}"
        return None
    rec.plan_ms, rec.roundtrip_ms = out.plan_ms, out.roundtrip_ms
    rec.candidates = list(out.candidates)
    if not out.candidates:
        rec.reason, rec.message = "no_grasp", out.message or "the planner returned no viable grasp"
        return None
    return rec.candidates


def _execute(
    scene: ClutterScene, cands: list[Candidate], T_est: np.ndarray, cfg: ClutterConfig, rec: StepRecord
) -> None:
    """The best grasp IK accepts, executed verbatim against every object on the table."""
    pick = first_reachable(scene.arm, cands, T_est)
    rec.grasps_tried += pick.tried
    rec.ik_refusals = list(pick.refusals)
    if pick.candidate is None or pick.motion is None:
        rec.reason, rec.message = "ik", pick.message
        return
    c = rec.executed = pick.candidate
    ex = run_grasp(scene.world, scene.arm, c.grasp, pick.motion, sorted(scene.active), RETHINK, cfg.hold_s)
    rec.execution, rec.success, rec.reason, rec.message = ex, ex.success, ex.reason, ex.message
    if ex.success:
        rec.removed = scene.name(ex.held[0])
        scene.park(ex.held[0])


def _attribute(rec: StepRecord, labels: np.ndarray, scene: ClutterScene, reach: dict[str, bool]) -> None:
    """The step's target object, whether it was in reach (``reach``: each active object's, at the
    frame's time) and the objects under its grasp's rectangle (the executed grasp, else the best
    one), from the true scene's labels at the frame's time."""
    c = rec.executed or (rec.candidates[0] if rec.candidates else None)
    if c is not None:
        rec.target, rec.rect_objects = rectangle_objects(
            labels, scene.labels.names, c.center_px, c.angle_rad, c.width_px, c.height_px
        )
        rec.target_in_reach = reach.get(rec.target) if rec.target is not None else None


def run_round(
    scene: ClutterScene,
    r: int,
    cfg: ClutterConfig,
    client: Any,
    on_step: Callable[[StepRecord], None] | None = None,
) -> RoundRecord:
    """Round ``r`` of ``cfg`` on ``scene`` (its objects already chosen); see the module docstring."""
    t0 = time.perf_counter()
    rng_scene, rng = np.random.default_rng([cfg.seed, r, 0]), np.random.default_rng([cfg.seed, r, 1])
    noise = KinectNoise() if cfg.noise else NO_NOISE
    scene.reset()
    bg_rgb, bg_depth = scene.camera.render(rng, noise)
    placed = scene.generate(rng_scene)
    T_est = perturb_calibration(scene.camera.T_base_camera(), cfg.calib_t_m, cfg.calib_rot_deg, rng_scene)
    on = tuple(scene.name(b) for b in sorted(scene.active))
    left_out = tuple(scene.name(b) for b in scene.bodies if b not in scene.active)
    far = tuple(scene.name(b) for b in sorted(scene.active) if not scene.in_reach(b))
    rnd = RoundRecord(r, on, placed, left_out, T_base_camera_est=T_est, out_of_reach=far)
    failures = 0
    while True:
        if not scene.active:
            rnd.end = "cleared"
            break
        if rnd.attempts >= cfg.max_attempts:
            rnd.end = "max_attempts"
            break
        rgb, depth = scene.camera.render(rng, noise)
        labels = scene.labels.labels()
        reach = {scene.name(b): scene.in_reach(b) for b in scene.active}
        on_table = tuple(scene.name(b) for b in sorted(scene.active))
        rec = StepRecord(r, len(rnd.steps), on_table, roi_px=scene.roi_px(), rgb=rgb)
        req = _request(cfg, rgb, depth, (bg_rgb, bg_depth), scene, rng, client, T_est)
        cands = _plan(cfg, req, rec)
        if cands is not None:
            _execute(scene, cands, T_est, cfg, rec)
            _attribute(rec, labels, scene, reach)
            scene.retreat()
            rnd.fell_off += scene.cull()
        rnd.steps.append(rec)
        if on_step is not None:
            on_step(rec)
        rec.rgb = None
        if rec.reason == "no_grasp":
            rnd.end = "no_grasp"
            break
        failures = 0 if rec.success else failures + 1
        if failures >= MAX_CONSECUTIVE_FAILURES:
            rnd.end = "failures"
            break
    rnd.wall_s = time.perf_counter() - t0
    return rnd


# --------------------------------------------------------------------------- a cell, summarised
def summarize(rounds: Sequence[RoundRecord], cfg: ClutterConfig, config: dict) -> dict:
    """The cell's result: GSR = successes / attempts, DR = cleared / placed, failures by reason."""
    steps = [s for rnd in rounds for s in rnd.steps]
    attempts = sum(s.attempt for s in steps)
    successes = sum(s.success for s in steps)
    placed = sum(rnd.placed for rnd in rounds)
    failures: dict[str, int] = {}
    for s in steps:
        if s.attempt and not s.success:
            failures[s.reason or "unknown"] = failures.get(s.reason or "unknown", 0) + 1
    ends: dict[str, int] = {}
    for rnd in rounds:
        ends[rnd.end] = ends.get(rnd.end, 0) + 1
    by_object: dict[str, dict[str, int]] = {}  # attempts by the object the grasp was on
    for s in steps:
        if s.attempt:
            row = by_object.setdefault(s.target or "unknown", {})
            key = "success" if s.success else s.reason or "unknown"
            row[key] = row.get(key, 0) + 1
    left: dict[str, dict[str, int]] = {}  # objects still on the table when a round ended, by how it ended
    for rnd in rounds:
        if rnd.end != "cleared" and rnd.steps:
            last = rnd.steps[-1]
            gone = {last.removed} if last.removed else set()
            row = left.setdefault(rnd.end, {})
            for name in last.on_table:
                if name not in gone:
                    row[name] = row.get(name, 0) + 1
    ms = [s.plan_ms for s in steps if s.plan_ms is not None]
    rt = [s.roundtrip_ms for s in steps if s.roundtrip_ms is not None]
    return {
        "scene": cfg.scene,
        "rounds": len(rounds),
        "per_round": cfg.per_round,
        "attempts": attempts,
        "successes": successes,
        "gsr": round(successes / attempts, 4) if attempts else 0.0,
        "placed": placed,
        "cleared": successes,
        "dr": round(successes / placed, 4) if placed else 0.0,
        "failures": dict(sorted(failures.items())),
        "plan_ms_p50": round(float(np.median(ms)), 3) if ms else None,
        "roundtrip_ms_p50": round(float(np.median(rt)), 3) if rt else None,
        "round_ends": dict(sorted(ends.items())),
        "attempts_by_object": {k: dict(sorted(v.items())) for k, v in sorted(by_object.items())},
        "left_on_table": {k: dict(sorted(v.items())) for k, v in sorted(left.items())},
        "fell_off": sum(rnd.fell_off for rnd in rounds),
        "out_of_reach": sum(len(rnd.out_of_reach) for rnd in rounds),
        "wall_s": round(sum(rnd.wall_s for rnd in rounds), 1),
        "config": {**config, "planner": cfg.planner},
        "round_log": [rnd.to_json() for rnd in rounds],
    }


def config_dict(cfg: ClutterConfig, objects: str, transport: str, service: str) -> dict:
    return {**asdict(cfg), "objects": objects, "transport": transport, "service": service, "execution": EXECUTION}


def run_benchmark(
    base: ClutterConfig,
    planners: Sequence[str],
    objects: Sequence[ObjectFile],
    client: Any,
    config: dict,
    on_step: Callable[[str, StepRecord], None] | None = None,
    on_round: Callable[[str, RoundRecord], None] | None = None,
) -> dict[str, dict]:
    """Every round for every planner, round by round on one compiled world per round (the same
    scene for each planner); returns each planner's summary."""
    cfgs = {p: ClutterConfig(**{**asdict(base), "planner": p}) for p in planners}
    rounds: dict[str, list[RoundRecord]] = {p: [] for p in planners}
    for r in range(base.rounds):
        chosen = choose_objects(objects, base.per_round, np.random.default_rng([base.seed, r, 2]))
        scene = ClutterScene(chosen, base.scene)
        try:
            for p in planners:
                step_cb = None if on_step is None else (lambda s, p=p: on_step(p, s))
                rnd = run_round(scene, r, cfgs[p], client, step_cb)
                rounds[p].append(rnd)
                if on_round is not None:
                    on_round(p, rnd)
        finally:
            scene.close()
    return {p: summarize(rounds[p], cfgs[p], config) for p in planners}


__all__ = [
    "SCENES",
    "ClutterConfig",
    "ClutterError",
    "ClutterScene",
    "RoundRecord",
    "StepRecord",
    "choose_objects",
    "config_dict",
    "run_benchmark",
    "run_round",
    "summarize",
]
