"""One grasp trial, as the paper ran it on its Baxter (ALGORITHM.md, Table 2).

1. Calibration: the robot believes ``T_base_camera_est``, the true pose perturbed by a seeded
   rigid error of ``calib_t_m`` and ``calib_rot_deg``, turned about the workspace centre
   (``calib_pivot="camera"``: about the camera).
2. A background RGB-D frame of the empty table; 3. the object at a random (x, y, yaw) in
   ``PLACEMENT_REGION``, settled by physics, and its RGB-D frame.
4. A planner of :data:`PLANNERS` turns the frames into ranked 7-D grasps in the camera frame:
   the service through :class:`fuzzygrasp.client.GraspClient` (the simulator's only way to it),
   with the gripper as this robot executes a grasp (:func:`gripper_spec_kwargs`), or the
   client-side ``random`` baseline.
5. The viable grasps are tried best first; one without IK solutions is skipped.
6. Each is executed verbatim (:mod:`fuzzygrasp.simulator.executor`): its pose through the
   believed calibration and the gripper's TCP offset, its width plus the opening margin.
7. Success: after the hold the object is >= 10 cm above its start and touches both fingers;
   else one of :data:`FAILURE_REASONS`.

See docs/decisions.md, "Simulated grasp trial" and "Verbatim grasp execution".
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from fuzzygrasp.client.noise import NO_NOISE, KinectNoise
from fuzzygrasp.simulator.camera import RGBDCamera, backproject
from fuzzygrasp.simulator.executor import (
    HOLD_S,
    LIFT_HEIGHT_M,
    OPENING_MARGIN_M,
    RETHINK,
    TCP_OFFSET,
    CameraGrasp,
    Execution,
    GraspMotion,
    commanded_tcp,
    plan_grasp,
    run_grasp,
)
from fuzzygrasp.simulator.ik import rotation_topdown
from fuzzygrasp.simulator.objects import hide_object, place_object
from fuzzygrasp.simulator.robot import Arm
from fuzzygrasp.simulator.world import (
    FINGER_FOOTPRINT_M,
    LEFT_HOME,
    MAX_OPENING_M,
    MIN_OPENING_M,
    PLACEMENT_REGION,
    PLATE_LENGTH_M,
    TABLE_TOP_Z,
    World,
)

#: What the trial JSON's ``config.execution`` says: grasps are executed from the planner's 7-D pose.
EXECUTION = "service_pose"
FAILURE_REASONS = ("no_grasp", "ik", "collision", "slip", "missed", "multiple", "service_error")
WORKSPACE_CENTER = np.array([0.68, 0.17, TABLE_TOP_Z])
MAX_GRASPS_TRIED = 5
#: How far below an object's top the random baseline lets the finger tips go (the planner's default reach).
RANDOM_FINGER_DEPTH_M = 0.04


@dataclass(frozen=True)
class Candidate:
    """A ranked grasp to try: its 7-D pose in the camera frame, and the rectangle it came from."""

    grasp: CameraGrasp
    center_px: tuple[float, float]
    angle_rad: float
    width_px: float
    height_px: float
    quality: float
    k: int
    source: str  # the planner's name, or "service"


@dataclass(frozen=True)
class Reachable:
    """The first ranked candidate whose motion IK accepts (``candidate``/``motion`` None when none
    did), how many candidates were tried, the last IK refusal's message and every refusal's."""

    candidate: Candidate | None
    motion: GraspMotion | None
    tried: int
    message: str
    refusals: tuple[str, ...] = ()


def first_reachable(arm: Arm, cands: Sequence[Candidate], T_base_camera_est: np.ndarray) -> Reachable:
    """Fall back down the ranked list on IK failure: the best of the first MAX_GRASPS_TRIED that IK accepts."""
    refusals: list[str] = []
    for i, c in enumerate(cands[:MAX_GRASPS_TRIED]):
        motion = plan_grasp(arm, c.grasp, T_base_camera_est, RETHINK)
        if motion.ok:
            return Reachable(c, motion, i + 1, "", tuple(refusals))
        refusals.append(motion.message)
    return Reachable(None, None, min(len(cands), MAX_GRASPS_TRIED), refusals[-1] if refusals else "", tuple(refusals))


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """What a planner gets: the frames, the camera, the trial's random stream, the service client and
    the hand-eye calibration the robot believes (a peer that approaches along the robot's vertical
    needs it)."""

    rgb: np.ndarray
    depth_m: np.ndarray
    background_rgb: np.ndarray
    background_depth_m: np.ndarray
    intrinsics: Any  # fuzzygrasp.client.Intrinsics
    rng: np.random.Generator
    client: Any = None  # fuzzygrasp.client.GraspClient, for the service planners
    deadline_s: float | None = None
    T_base_camera_est: np.ndarray | None = None


@dataclass
class PlanOutput:
    """A planner's answer: the viable grasps, best first, and what it reports about itself."""

    candidates: list[Candidate]
    plan_ms: float | None = None
    roundtrip_ms: float | None = None
    k: int | None = None
    fit_ms: float | None = None
    em_iterations: int | None = None
    message: str = ""


#: A planner: frames in, ranked camera-frame grasps out.
PlannerFn = Callable[[PlanRequest], PlanOutput]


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
            raise ValueError(f"planner: must be one of {tuple(PLANNERS)}, got {self.planner!r}")
        if self.hold_s < 0:
            raise ValueError("hold_s: must be >= 0")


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
    execution: Execution | None = None  # the executed grasp: poses returned, commanded, reached
    calib_shift_m: float | None = None  # |commanded TCP - the TCP the true calibration gives|
    T_base_camera_est: np.ndarray | None = field(default=None, repr=False)  # the calibration the robot used
    wall_s: float = 0.0
    message: str = ""
    warnings: dict[str, int] = field(default_factory=dict)  # MuJoCo warning counters (empty = clean)
    rgb: np.ndarray | None = field(default=None, repr=False)
    response: Any = field(default=None, repr=False)  # the service's PlanResponse with diagnostics, for the report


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


# --------------------------------------------------------------------------- planners
def object_mask(depth: np.ndarray, bg_depth: np.ndarray, min_height_m: float = 0.004) -> np.ndarray:
    """Pixels nearer than the background by > min_height_m (both depths valid)."""
    return (depth > 0) & (bg_depth > 0) & (bg_depth - depth > min_height_m)


def gripper_spec_kwargs() -> dict[str, float]:
    """The gripper as this robot executes a grasp: each plate's footprint beyond the rectangle's short
    side is half the opening margin plus the finger's footprint (docs/decisions.md, "Simulated grasp
    trial"); the palm is the gripper base, and the fingers close to MIN_OPENING_M at the least."""
    return {
        "max_opening_m": round(MAX_OPENING_M, 4),
        "plate_width_m": round(OPENING_MARGIN_M / 2 + FINGER_FOOTPRINT_M, 4),
        "plate_length_m": PLATE_LENGTH_M,
        # the gripper base's collision cylinder (r 29 mm, 100 mm along the closing line, 4 mm off the
        # grip site across it; either twin about the approach may run): tests/simulator/test_palm_spec.py
        "finger_length_m": 0.0539,
        "palm_width_m": 0.1,
        "palm_length_m": 0.066,
        "min_opening_m": round(MIN_OPENING_M, 4),
    }


def _local_table(bg_depth: np.ndarray, K, u: float, v: float, half_px: int = 40) -> np.ndarray | None:
    """(n, d) of the least-squares plane n . X + d = 0 (n toward the camera) of the background's points
    around pixel (u, v), camera frame."""
    H, W = bg_depth.shape
    u0, v0 = int(round(u)), int(round(v))
    vs, us = np.mgrid[
        max(0, v0 - half_px) : min(H, v0 + half_px + 1) : 4, max(0, u0 - half_px) : min(W, u0 + half_px + 1) : 4
    ]
    z = bg_depth[vs, us]
    ok = z > 0
    if np.count_nonzero(ok) < 10:
        return None
    P = backproject(us[ok], vs[ok], z[ok], K)
    c = P.mean(axis=0)
    n = np.linalg.svd(P - c)[2][2]
    if n[2] > 0:
        n = -n
    return np.append(n, -float(n @ c))


def _rotation_to_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).reshape(-1))
    q = q / np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    return float(q[1]), float(q[2]), float(q[3]), float(q[0])


def random_pose(
    u: float, v: float, angle_rad: float, width_m: float, depth: np.ndarray, bg_depth: np.ndarray, K
) -> CameraGrasp | None:
    """The random baseline's own 7-D pose for a rectangle centred on object pixel (u, v): approach
    along minus the local table normal, finger tips down to the table (at most
    RANDOM_FINGER_DEPTH_M below the pixel's point), opening along the rectangle's angle."""
    plane = _local_table(bg_depth, K, u, v)
    z_d = float(depth[int(round(v)), int(round(u))])
    if plane is None or not z_d > 0:
        return None
    n, d = plane[:3], float(plane[3])
    top = backproject(np.array([u]), np.array([v]), np.array([z_d]), K)[0]
    h = float(n @ top + d)
    z = -n
    pos = top + min(max(h, 0.0), RANDOM_FINGER_DEPTH_M) * z
    o = np.array([np.cos(angle_rad) / K.fx, np.sin(angle_rad) / K.fy, 0.0])
    x = o - (o @ z) * z
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return CameraGrasp((float(pos[0]), float(pos[1]), float(pos[2])), _rotation_to_quaternion(R), float(width_m))


def plan_random(req: PlanRequest, n: int = 5) -> PlanOutput:
    """The random baseline: centre on a random object pixel (depth background subtraction, > 4 mm
    above the table), uniform random angle, random opening 2-7 cm; posed by :func:`random_pose`."""
    t0 = time.perf_counter()
    K, depth, bg = req.intrinsics, req.depth_m, req.background_depth_m
    vs, us = np.nonzero(object_mask(depth, bg))
    out: list[Candidate] = []
    for _ in range(n if len(us) else 0):
        i = int(req.rng.integers(len(us)))
        width_m = float(req.rng.uniform(0.02, 0.07))
        angle = float(req.rng.uniform(-np.pi / 2, np.pi / 2))
        g = random_pose(float(us[i]), float(vs[i]), angle, width_m, depth, bg, K)
        if g is None:
            continue
        w = width_m * K.fx / float(depth[vs[i], us[i]])
        out.append(Candidate(g, (float(us[i]), float(vs[i])), angle, w, w / 2, 0.0, 0, "random"))
    return PlanOutput(out, plan_ms=(time.perf_counter() - t0) * 1000)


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


def service_planner(params: dict[str, str | int]) -> PlannerFn:
    """A planner that asks the service (over the request's client) with ``params``."""

    def plan(req: PlanRequest) -> PlanOutput:
        from fuzzygrasp.client import GripperSpec

        t0 = time.perf_counter()
        resp = req.client.plan(
            req.rgb,
            req.depth_m,
            req.intrinsics,
            background_rgb=req.background_rgb,
            background_depth_m=req.background_depth_m,
            gripper=GripperSpec(**gripper_spec_kwargs()),
            params=dict(params),
            deadline_s=req.deadline_s,
        )
        rt = (time.perf_counter() - t0) * 1000
        cands = [
            Candidate(
                CameraGrasp(tuple(g.position_m), tuple(g.quaternion_xyzw), float(g.width_m)),
                tuple(g.rect.center_px),
                g.rect.angle_rad,
                g.rect.width_px,
                g.rect.height_px,
                g.quality,
                g.k,
                "service",
            )
            for g in resp.grasps
            if g.viable
        ]
        return PlanOutput(cands, _plan_ms(resp), rt, _k_of(resp), _fit_ms(resp), _em_iters(resp), resp.message)

    return plan


def plan_grconvnet(req: PlanRequest) -> PlanOutput:
    """GR-ConvNet in this process (:mod:`fuzzygrasp.simulator.peers.planner`; onnxruntime loads on first use)."""
    from fuzzygrasp.simulator.peers.planner import plan_grconvnet as plan

    return plan(req)


#: The planners a trial can run, by name; each returns ranked camera-frame grasps (``PlannerFn``).
#: ``standard`` is also what ``compare_standard`` re-sends each fuzzy frame to.
PLANNERS: dict[str, PlannerFn] = {
    "fuzzy": service_planner({}),
    "standard": service_planner({"em_variant": "standard"}),
    "k1": service_planner({"k_max": 1}),
    "random": plan_random,
    "grconvnet": plan_grconvnet,
}
#: The planners that need no service client.
CLIENT_SIDE_PLANNERS: set[str] = {"random", "grconvnet"}


def register_planner(name: str, fn: PlannerFn, client_side: bool = True) -> None:
    """Add a planner under ``name`` (``--planner NAME``); ``client_side``: it needs no service."""
    if not name or "," in name:
        raise ValueError(f"planner name: must be non-empty without commas, got {name!r}")
    PLANNERS[name] = fn
    if client_side:
        CLIENT_SIDE_PLANNERS.add(name)
    else:
        CLIENT_SIDE_PLANNERS.discard(name)


# --------------------------------------------------------------------------- scripted top-down grasps
@dataclass(frozen=True)
class GraspTarget:
    """A scripted top-down grasp in the base frame (tests; no planner): grip-site target, closing line."""

    position_base: np.ndarray  # grip-site target (m), base frame
    closing_dir_base: np.ndarray
    top_z: float
    table_z: float
    opening_m: float = MAX_OPENING_M  # commanded opening between the pads
    touch_down: bool = False  # aim TOUCH_SEARCH_M lower and let the touch guard stop the descent


TOUCH_SEARCH_M = 0.012


def target_grasp(target: GraspTarget) -> CameraGrasp:
    """The scripted target as a grasp in the base frame (T_base_camera = identity)."""
    T = np.eye(4)
    T[:3, :3] = rotation_topdown(target.closing_dir_base)
    T[:3, 3] = (
        np.asarray(target.position_base, float) + (TOUCH_SEARCH_M if target.touch_down else 0.0) * T[:3, 2]
    )  # z = approach, down
    G = T @ np.linalg.inv(TCP_OFFSET)
    width = max(0.0, target.opening_m - OPENING_MARGIN_M)
    x, y, z = (float(v) for v in G[:3, 3])
    return CameraGrasp((x, y, z), _rotation_to_quaternion(G[:3, :3]), width)


def execute_topdown(world: World, arm: Arm, obj_body: str, target: GraspTarget, hold_s: float = HOLD_S) -> Execution:
    """A scripted top-down grasp, executed like a planned one (T_base_camera = identity)."""
    g = target_grasp(target)
    motion = plan_grasp(arm, g, np.eye(4))
    return run_grasp(world, arm, g, motion, (obj_body,), RETHINK, hold_s)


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

    def _plan(self, req: PlanRequest, rec: TrialRecord, config: TrialConfig) -> PlanOutput:
        out = PLANNERS[config.planner](req)
        rec.plan_ms, rec.roundtrip_ms, rec.k = out.plan_ms, out.roundtrip_ms, out.k
        rec.fit_ms, rec.em_iterations = out.fit_ms, out.em_iterations
        if config.compare_standard and config.planner == "fuzzy":
            std = PLANNERS["standard"](req)
            rec.standard_plan_ms, rec.standard_k = std.plan_ms, std.k
            rec.standard_fit_ms, rec.standard_em_iterations = std.fit_ms, std.em_iterations
        return out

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
        rec.T_base_camera_est = T_est
        req = PlanRequest(rgb, depth, bg_rgb, bg_depth, self.camera.intrinsics, rng, client, config.deadline_s, T_est)
        try:
            planned = self._plan(req, rec, config)
        except Exception as exc:  # the client's typed errors, whatever the transport
            rec.reason = "service_error"
            rec.message = f"{type(exc).__name__}: {exc}"
            rec.wall_s = time.perf_counter() - t_start
            return rec
        cands = planned.candidates
        if not cands:
            rec.reason = "no_grasp"
            rec.message = planned.message or "the planner returned no viable grasp"
            rec.wall_s = time.perf_counter() - t_start
            return rec
        # 5. fall back down the ranked list on IK failure; 6. execute verbatim
        pick = first_reachable(self.arm, cands, T_est)
        rec.grasps_tried += pick.tried
        if pick.candidate is None or pick.motion is None:
            rec.reason, rec.message = "ik", pick.message
        else:
            c, motion = pick.candidate, pick.motion
            rec.candidate = c
            ex = run_grasp(w, self.arm, c.grasp, motion, (body,), RETHINK, config.hold_s)
            rec.execution = ex
            ideal = commanded_tcp(c.grasp, T_true, RETHINK, motion.symmetric_flip)
            rec.calib_shift_m = float(np.linalg.norm(ideal[:3, 3] - motion.tcp_base[:3, 3]))
            rec.success, rec.reason, rec.message = ex.success, ex.reason, ex.message
        rec.warnings = w.warnings()
        rec.wall_s = time.perf_counter() - t_start
        return rec


__all__ = [
    "EXECUTION",
    "Reachable",
    "first_reachable",
    "TrialConfig",
    "TrialRecord",
    "TrialRunner",
    "Candidate",
    "PlanRequest",
    "PlanOutput",
    "PlannerFn",
    "PLANNERS",
    "CLIENT_SIDE_PLANNERS",
    "register_planner",
    "service_planner",
    "plan_random",
    "random_pose",
    "GraspTarget",
    "execute_topdown",
    "perturb_calibration",
    "gripper_spec_kwargs",
    "FAILURE_REASONS",
    "OPENING_MARGIN_M",
    "LIFT_HEIGHT_M",
    "LEFT_HOME",
]
