"""One grasp trial, as the paper ran it on its Baxter (ALGORITHM.md, Table 2).

1. Calibration: the robot believes ``T_base_camera_est``, the true pose perturbed
   by a seeded rigid error of ``calib_t_m`` and ``calib_rot_deg``, turned about the
   workspace centre (``calib_pivot="camera"``: about the camera).
2. A background RGB-D frame of the empty table; 3. the object at a random
   (x, y, yaw) in ``PLACEMENT_REGION``, settled by physics, and its RGB-D frame.
4. The frame goes to the service through :class:`fuzzygrasp.client.GraspClient`,
   the simulator's only way to the planner, with the gripper as this robot
   executes a rectangle (:func:`gripper_spec_kwargs`); or to the ``random``
   baseline (:func:`random_candidates`).
5. The viable grasps are tried best first; one without IK solutions is skipped.
6. Execution from the rectangle alone, top-down: pre-grasp, guarded descent,
   force-limited close, lift, hold (:func:`execute_topdown`).
7. Success: after the hold the object is >= 10 cm above its start and touches
   both fingers; else one of :data:`FAILURE_REASONS`.

See docs/decisions.md, "Simulated grasp trial".
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from fuzzygrasp.client.noise import NO_NOISE, KinectNoise
from fuzzygrasp.simulator.camera import RGBDCamera, backproject, transform
from fuzzygrasp.simulator.objects import hide_object, place_object
from fuzzygrasp.simulator.robot import Arm, IKResult
from fuzzygrasp.simulator.world import (
    FINGER_FOOTPRINT_M,
    FINGERTIP_BELOW_EEF_M,
    GRIPPER_PREFIX,
    LEFT_HOME,
    MAX_OPENING_M,
    MIN_OPENING_M,
    PLACEMENT_REGION,
    PLATE_LENGTH_M,
    ROBOT_PREFIX,
    TABLE_TOP_Z,
    World,
)

FAILURE_REASONS = ("no_grasp", "ik", "collision", "slip", "missed", "service_error")
PLANNERS = ("fuzzy", "standard", "k1", "random")
PLANNER_PARAMS: dict[str, dict[str, str | int]] = {
    "fuzzy": {},
    "standard": {"em_variant": "standard"},
    "k1": {"k_max": 1},
}
WORKSPACE_CENTER = np.array([0.68, 0.17, TABLE_TOP_Z])

PREGRASP_HEIGHT_M = 0.12
LIFT_HEIGHT_M = 0.15
HOLD_S = 3.0
TIP_CLEARANCE_M = 0.004
GUARD_BACKOFF_M = 0.0015
TOUCH_SEARCH_M = 0.012
OPENING_MARGIN_M = 0.012
MAX_GRASPS_TRIED = 5


@dataclass(frozen=True)
class TrialConfig:
    calib_t_m: float = 0.005
    calib_rot_deg: float = 2.0
    calib_pivot: str = "workspace"
    noise: bool = True
    planner: str = "fuzzy"
    compare_standard: bool = True
    hold_s: float = HOLD_S
    deadline_s: float | None = None

    def __post_init__(self) -> None:
        if self.calib_t_m < 0 or self.calib_rot_deg < 0:
            raise ValueError("calib_error: translation (m) and rotation (deg) must be >= 0")
        if self.calib_pivot not in ("workspace", "camera"):
            raise ValueError("calib_pivot: must be 'workspace' or 'camera'")
        if self.planner not in PLANNERS:
            raise ValueError(f"planner: must be one of {PLANNERS}, got {self.planner!r}")
        if self.hold_s < 0:
            raise ValueError("hold_s: must be >= 0")


@dataclass(frozen=True)
class Candidate:
    """A grasp to try: rectangle in the captured image (+ what the planner said)."""

    center_px: tuple[float, float]
    angle_rad: float
    width_px: float
    height_px: float
    quality: float
    k: int
    source: str  # "service" | "random"


@dataclass
class TrialRecord:
    object_name: str
    success: bool
    reason: str | None
    pose_xy_yaw: tuple[float, float, float]
    plan_ms: float | None = None
    roundtrip_ms: float | None = None
    k: int | None = None
    standard_plan_ms: float | None = None
    standard_k: int | None = None
    fit_ms: float | None = None  # the mixture fit alone (timings_ms["fit"]): EM vs fuzzy EM
    standard_fit_ms: float | None = None
    em_iterations: int | None = None  # summed over objects and K tried
    standard_em_iterations: int | None = None
    grasps_tried: int = 0
    candidate: Candidate | None = None
    wall_s: float = 0.0
    message: str = ""
    warnings: dict[str, int] = field(default_factory=dict)  # MuJoCo warning counters (empty = clean)
    rgb: np.ndarray | None = field(default=None, repr=False)


# --------------------------------------------------------------------------- calibration
def _rotvec_to_matrix(rv: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    angle = float(np.linalg.norm(rv))
    axis = rv / angle if angle > 0 else np.array([1.0, 0.0, 0.0])
    mujoco.mju_axisAngle2Quat(q, axis, angle)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q)
    return R.reshape(3, 3)


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def perturb_calibration(
    T_true: np.ndarray, t_m: float, rot_deg: float, rng: np.random.Generator, pivot: str = "workspace"
) -> np.ndarray:
    """T_base_camera_est = E @ T_true, E a rigid error (see module docstring)."""
    R = _rotvec_to_matrix(_unit(rng) * np.deg2rad(rot_deg))
    t = _unit(rng) * t_m
    c = WORKSPACE_CENTER if pivot == "workspace" else T_true[:3, 3]
    E = np.eye(4)
    E[:3, :3] = R
    E[:3, 3] = c - R @ c + t
    return E @ T_true


# --------------------------------------------------------------------------- geometry
def _ray_plane(u: float, v: float, K, T: np.ndarray, z_plane: float) -> np.ndarray:
    ray = transform(T, backproject(np.array([u]), np.array([v]), np.array([1.0]), K))[0] - T[:3, 3]
    o = T[:3, 3]
    s = (z_plane - o[2]) / ray[2]
    return o + s * ray


def object_mask(depth: np.ndarray, bg_depth: np.ndarray, min_height_m: float = 0.004) -> np.ndarray:
    """Pixels nearer than the background by > min_height_m (both depths valid)."""
    return (depth > 0) & (bg_depth > 0) & (bg_depth - depth > min_height_m)


@dataclass(frozen=True)
class GraspTarget:
    position_base: np.ndarray  # grip-site target (m), base frame (as the robot believes)
    closing_dir_base: np.ndarray
    top_z: float
    table_z: float
    opening_m: float = MAX_OPENING_M  # commanded opening between the pads
    touch_down: bool = False  # thin object: descend until a tip touches the table (guarded)


def candidate_to_target(
    c: Candidate, depth: np.ndarray, bg_depth: np.ndarray, K, T_est: np.ndarray
) -> GraspTarget | None:
    H, W = depth.shape
    v, u = np.mgrid[0:H, 0:W]
    a = np.array([np.cos(c.angle_rad), np.sin(c.angle_rad)])
    b = np.array([-a[1], a[0]])
    du = u - c.center_px[0]
    dv = v - c.center_px[1]
    inside = (np.abs(du * a[0] + dv * a[1]) <= c.width_px / 2) & (
        np.abs(du * b[0] + dv * b[1]) <= max(c.height_px, 6) / 2
    )
    bgv = inside & (bg_depth > 0)
    if not bgv.any():
        return None
    tbl = transform(T_est, backproject(u[bgv], v[bgv], bg_depth[bgv], K))[:, 2]
    table_z = float(np.median(tbl))
    obj = inside & object_mask(depth, bg_depth)
    pts = transform(T_est, backproject(u[obj], v[obj], depth[obj], K)) if obj.any() else np.zeros((0, 3))
    top_z = float(np.percentile(pts[:, 2], 90)) if len(pts) else table_z + 0.01
    center = _ray_plane(c.center_px[0], c.center_px[1], K, T_est, top_z)
    p1 = _ray_plane(c.center_px[0] + a[0] * c.width_px / 2, c.center_px[1] + a[1] * c.width_px / 2, K, T_est, top_z)
    p0 = _ray_plane(c.center_px[0] - a[0] * c.width_px / 2, c.center_px[1] - a[1] * c.width_px / 2, K, T_est, top_z)
    closing = p1 - p0
    closing[2] = 0.0
    if np.linalg.norm(closing) < 1e-6:
        return None
    closing /= np.linalg.norm(closing)
    if len(pts) >= 10:
        # Centre across the closing line on the object's visible extent in 3-D (its side faces are
        # where the plates land), not on the image centroid, which an oblique view pulls toward
        # the camera.
        s = (pts[:, :2] - center[:2]) @ closing[:2]
        center = center + closing * 0.5 * (np.percentile(s, 2) + np.percentile(s, 98))
    z_table_limit = table_z + FINGERTIP_BELOW_EEF_M + TIP_CLEARANCE_M
    touch = top_z - 0.025 < z_table_limit
    z = z_table_limit if touch else top_z - 0.025
    pos = np.array([center[0], center[1], z])
    rect_width_m = float(np.linalg.norm((p1 - p0)[:2]))
    opening = float(np.clip(rect_width_m + OPENING_MARGIN_M, MIN_OPENING_M + 0.005, MAX_OPENING_M))
    return GraspTarget(pos, closing, top_z, table_z, opening, touch)


# --------------------------------------------------------------------------- execution
class _Monitor:
    """Watches contacts while approaching: robot links (not finger pads) on table/object."""

    def __init__(self, world: World, obj_body: str) -> None:
        m = world.model
        self.world = world
        self.obj_id = m.body(obj_body).id
        self.table_id = m.body("table").id
        self.robot_body = np.array([m.body(b).name.startswith(ROBOT_PREFIX) for b in range(m.nbody)])
        self.finger_body = np.array(
            ["finger" in m.body(b).name and m.body(b).name.startswith(GRIPPER_PREFIX) for b in range(m.nbody)]
        )
        self.active = True
        self.guard_table = False
        self.arm_hit: str | None = None
        self.tip_on_table = False

    def __call__(self) -> bool:
        """Records arm collisions; returns True (stop) when guarding and a finger touches the table."""
        if not self.active:
            return False
        m, d = self.world.model, self.world.data
        for i in range(d.ncon):
            con = d.contact[i]
            b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
            for rb, ob in ((b1, b2), (b2, b1)):
                if not self.robot_body[rb] or ob not in (self.obj_id, self.table_id):
                    continue
                if not self.finger_body[rb]:
                    self.arm_hit = self.arm_hit or f"{m.body(rb).name} hit {m.body(ob).name}"
                elif ob == self.table_id and self.guard_table:
                    self.tip_on_table = True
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


def _fingers_touch(world: World, obj_body: str) -> tuple[bool, bool]:
    m, d = world.model, world.data
    oid = m.body(obj_body).id
    left = right = False
    for i in range(d.ncon):
        con = d.contact[i]
        b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
        other = b2 if b1 == oid else b1 if b2 == oid else None
        if other is None:
            continue
        name = m.body(other).name
        if name.startswith(GRIPPER_PREFIX + "l_finger"):
            left = True
        elif name.startswith(GRIPPER_PREFIX + "r_finger"):
            right = True
    return left, right


@dataclass(frozen=True)
class ExecOutcome:
    success: bool
    reason: str | None
    message: str


def plan_motion(arm: Arm, target: GraspTarget) -> tuple[IKResult, IKResult, IKResult]:
    pre = target.position_base + np.array([0, 0, PREGRASP_HEIGHT_M])
    r_pre = arm.solve_topdown(pre, target.closing_dir_base)
    if not r_pre.ok:
        return r_pre, r_pre, r_pre
    p, R = arm.fk(r_pre.q)
    r_grasp = arm.solve(target.position_base, R, q_seed=r_pre.q, n_random=4)
    r_lift = arm.solve(target.position_base + np.array([0, 0, LIFT_HEIGHT_M]), R, q_seed=r_grasp.q, n_random=4)
    return r_pre, r_grasp, r_lift


def execute_topdown(
    world: World,
    arm: Arm,
    obj_body: str,
    target: GraspTarget,
    hold_s: float = HOLD_S,
    motion: tuple[IKResult, IKResult, IKResult] | None = None,
) -> ExecOutcome:
    """Pre-grasp, descend, close, lift, hold; classify the outcome (module docstring, 6-7)."""
    m, d = world.model, world.data
    r_pre, r_grasp, r_lift = motion or plan_motion(arm, target)
    if not (r_pre.ok and r_grasp.ok and r_lift.ok):
        bad = next(r for r in (r_pre, r_grasp, r_lift) if not r.ok)
        return ExecOutcome(False, "ik", bad.message)
    _, R = arm.fk(r_pre.q)
    obj = m.body(obj_body).id
    x0 = d.xpos[obj].copy()
    z_start = float(x0[2])
    quat0 = d.xquat[obj].copy()
    mon = _Monitor(world, obj_body)
    arm.set_gripper((target.opening_m - MIN_OPENING_M) / (MAX_OPENING_M - MIN_OPENING_M))
    arm.move_joints(r_pre.q, 1.5, mon)
    start = arm.eef_pose()[0]
    goal = target.position_base.copy()
    if target.touch_down:
        goal[2] -= TOUCH_SEARCH_M  # search below the estimated table; the touch guard stops it
    # Fast to 2 cm above the planned grasp height, then slowly (3 cm/s) under the touch guard.
    near = target.position_base + np.array([0.0, 0.0, 0.02])
    steps = [start + (near - start) * s for s in np.linspace(1 / 6, 1.0, 6)]
    mon.guard_table = True
    r = arm.move_cartesian(steps, R, 0.8, mon)
    if r.ok and r.message != "stopped":
        n = 6
        slow_s = float(np.linalg.norm(goal - near)) / 0.03
        r = arm.move_cartesian([near + (goal - near) * s for s in np.linspace(1 / n, 1.0, n)], R, slow_s, mon)
    mon.guard_table = False
    if not r.ok:
        return ExecOutcome(False, "ik", r.message)
    if r.message == "stopped":
        # Guarded descent (Baxter senses the end-point force): a finger tip met the table. Back off
        # from the height of first touch until the tips are free, instead of dragging them over it.
        touch_z = float(arm.eef_pose()[0][2])
        p_xy = arm.eef_pose()[0]
        for k in range(1, 4):
            p_back = np.array([p_xy[0], p_xy[1], touch_z + k * GUARD_BACKOFF_M])
            r2 = arm.solve(p_back, R, q_seed=arm.q, n_random=2)
            if not r2.ok:
                break
            arm.move_joints(r2.q, 0.15, mon, settle_s=0.1)
            if not _tips_on_table(world):
                break
    if mon.arm_hit:
        return ExecOutcome(False, "collision", mon.arm_hit)
    moved = float(np.linalg.norm(d.xpos[obj][:2] - x0[:2]))
    tilt = 2 * np.degrees(np.arccos(min(1.0, abs(float(np.dot(d.xquat[obj], quat0))))))
    if moved > 0.02 or (tilt > 20 and d.xpos[obj][2] > z_start + 0.01):
        return ExecOutcome(False, "collision", f"the fingers pushed the object {moved * 100:.1f} cm before closing")
    mon.active = False
    arm.close_gripper()
    arm.wait(0.6)
    lq, rq = arm.finger_q()
    left, right = _fingers_touch(world, obj_body)
    if not (left and right):
        return ExecOutcome(False, "missed", f"nothing between the fingers (finger joints {lq:.4f}, {rq:.4f})")
    steps = [target.position_base + np.array([0, 0, LIFT_HEIGHT_M * s]) for s in (0.33, 0.66, 1.0)]
    r = arm.move_cartesian(steps, R, 1.2)
    if not r.ok:
        return ExecOutcome(False, "ik", r.message)
    lifted = float(d.xpos[obj][2]) - z_start
    if lifted < 0.02:
        return ExecOutcome(False, "missed", f"the object did not come up (lifted {lifted * 100:.1f} cm)")
    arm.wait(hold_s)
    lifted = float(d.xpos[obj][2]) - z_start
    left, right = _fingers_touch(world, obj_body)
    if lifted >= 0.10 and left and right:
        return ExecOutcome(True, None, f"held {hold_s:.1f} s at +{lifted * 100:.1f} cm")
    return ExecOutcome(False, "slip", f"lost during lift/hold (object at +{lifted * 100:.1f} cm)")


# --------------------------------------------------------------------------- planners
def random_candidates(
    depth: np.ndarray, bg_depth: np.ndarray, K, rng: np.random.Generator, n: int = 5
) -> list[Candidate]:
    """The random-rectangle baseline: centre on a random object pixel (depth background
    subtraction, > 4 mm above the table), uniform random angle, random opening 2-7 cm."""
    mask = object_mask(depth, bg_depth)
    vs, us = np.nonzero(mask)
    if len(us) == 0:
        return []
    out = []
    for _ in range(n):
        i = int(rng.integers(len(us)))
        z = float(depth[vs[i], us[i]])
        width_m = float(rng.uniform(0.02, 0.07))
        w = width_m * K.fx / z
        out.append(
            Candidate(
                (float(us[i]), float(vs[i])), float(rng.uniform(-np.pi / 2, np.pi / 2)), w, w / 2, 0.0, 0, "random"
            )
        )
    return out


def gripper_spec_kwargs() -> dict[str, float]:
    """The gripper as this robot executes a rectangle: each plate's footprint beyond the rectangle's
    short side is half the opening margin plus the finger's footprint (docs/decisions.md, "Simulated
    grasp trial")."""
    return {
        "max_opening_m": round(MAX_OPENING_M, 4),
        "plate_width_m": round(OPENING_MARGIN_M / 2 + FINGER_FOOTPRINT_M, 4),
        "plate_length_m": PLATE_LENGTH_M,
    }


def _service_candidates(client, rgb, depth, bg_rgb, bg_depth, K, planner: str, deadline_s: float | None):
    from fuzzygrasp.client import GripperSpec

    t0 = time.perf_counter()
    resp = client.plan(
        rgb,
        depth,
        K,
        background_rgb=bg_rgb,
        background_depth_m=bg_depth,
        gripper=GripperSpec(**gripper_spec_kwargs()),
        params=dict(PLANNER_PARAMS[planner]),
        deadline_s=deadline_s,
    )
    rt = (time.perf_counter() - t0) * 1000
    cands = [
        Candidate(
            tuple(g.rect.center_px), g.rect.angle_rad, g.rect.width_px, g.rect.height_px, g.quality, g.k, "service"
        )
        for g in resp.grasps
        if g.viable
    ]
    return cands, resp, rt


def _plan_ms(resp) -> float | None:
    t = dict(resp.timings_ms)
    for key in ("plan", "total", "planner", "pipeline"):
        if key in t:
            return float(t[key])
    return float(sum(t.values())) if t else None


def _fit_ms(resp) -> float | None:
    v = dict(resp.timings_ms).get("fit")
    return None if v is None else float(v)


def _em_iters(resp) -> int | None:
    it = dict(resp.em_iterations)
    return int(sum(sum(per.values()) for per in it.values())) if it else None


def _k_of(resp) -> int | None:
    k = dict(resp.k_chosen)
    return int(max(k.values())) if k else None


# --------------------------------------------------------------------------- the trial
class TrialRunner:
    """Holds one object's world, camera and arm across trials (compiling is the slow part)."""

    def __init__(self, world: World, object_name: str) -> None:
        if world.object_body is None:
            raise ValueError("world: needs an object (make_world(object_path))")
        self.world = world
        self.object_name = object_name
        self.camera = RGBDCamera(world)
        self.arm = Arm(world)

    def close(self) -> None:
        self.camera.close()

    def run(self, client, rng: np.random.Generator, config: TrialConfig) -> TrialRecord:
        t_start = time.perf_counter()
        w = self.world
        m, d = w.model, w.data
        body = w.object_body
        assert body is not None  # __init__ refuses a world without an object
        mujoco.mj_resetData(m, d)
        w.reset_home()
        noise = KinectNoise() if config.noise else NO_NOISE
        # 1. calibration
        T_true = self.camera.T_base_camera()
        T_est = perturb_calibration(T_true, config.calib_t_m, config.calib_rot_deg, rng, config.calib_pivot)
        # 2. background
        hide_object(m, d, body)
        bg_rgb, bg_depth = self.camera.render(rng, noise)
        # 3. object
        x0, x1, y0, y1 = PLACEMENT_REGION
        pose = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(rng.uniform(-np.pi, np.pi)))
        place_object(m, d, body, *pose, TABLE_TOP_Z)
        self.arm.wait(0.4)
        rgb, depth = self.camera.render(rng, noise)
        rec = TrialRecord(self.object_name, False, None, pose, rgb=rgb)
        # 4. plan
        try:
            if config.planner == "random":
                t0 = time.perf_counter()
                cands = random_candidates(depth, bg_depth, self.camera.intrinsics, rng)
                rec.plan_ms = (time.perf_counter() - t0) * 1000
            else:
                cands, resp, rt = _service_candidates(
                    client, rgb, depth, bg_rgb, bg_depth, self.camera.intrinsics, config.planner, config.deadline_s
                )
                rec.roundtrip_ms, rec.plan_ms, rec.k = rt, _plan_ms(resp), _k_of(resp)
                rec.fit_ms, rec.em_iterations = _fit_ms(resp), _em_iters(resp)
                if config.compare_standard and config.planner == "fuzzy":
                    _, resp_s, _ = _service_candidates(
                        client, rgb, depth, bg_rgb, bg_depth, self.camera.intrinsics, "standard", config.deadline_s
                    )
                    rec.standard_plan_ms, rec.standard_k = _plan_ms(resp_s), _k_of(resp_s)
                    rec.standard_fit_ms, rec.standard_em_iterations = _fit_ms(resp_s), _em_iters(resp_s)
                if not cands:
                    rec.message = resp.message
        except Exception as exc:  # the client's typed errors, whatever the transport
            rec.reason = "service_error"
            rec.message = f"{type(exc).__name__}: {exc}"
            rec.wall_s = time.perf_counter() - t_start
            return rec
        if not cands:
            rec.reason = "no_grasp"
            rec.message = rec.message or "the planner returned no viable grasp"
            rec.wall_s = time.perf_counter() - t_start
            return rec
        # 5. fall back down the ranked list on IK failure
        K = self.camera.intrinsics
        last_ik = ""
        for c in cands[:MAX_GRASPS_TRIED]:
            target = candidate_to_target(c, depth, bg_depth, K, T_est)
            rec.grasps_tried += 1
            if target is None:
                last_ik = "the rectangle has no valid depth"
                continue
            motion = plan_motion(self.arm, target)
            if not all(r.ok for r in motion):
                last_ik = next(r for r in motion if not r.ok).message
                continue
            rec.candidate = c
            out = execute_topdown(w, self.arm, body, target, config.hold_s, motion)
            rec.success, rec.reason, rec.message = out.success, out.reason, out.message
            break
        else:
            rec.reason, rec.message = "ik", last_ik
        rec.warnings = w.warnings()
        rec.wall_s = time.perf_counter() - t_start
        return rec


__all__ = [
    "TrialConfig",
    "TrialRecord",
    "TrialRunner",
    "Candidate",
    "GraspTarget",
    "perturb_calibration",
    "candidate_to_target",
    "execute_topdown",
    "plan_motion",
    "random_candidates",
    "FAILURE_REASONS",
    "PLANNERS",
    "LEFT_HOME",
]
