"""Planner benchmark, one core: ``grasp-bench --json OUT.json [--runs 200]``.

Background cases (bar, T, ring: K = 1, 2, 3 in the paper's reading of the
width rule, ``CASES``): ``--runs`` plans each with the
background frame (full pipeline: segmentation, fit, rectangles, S(R), pose),
over 10 rendered synthetic 640x480 scenes with different noise and yaw and a
different planner seed per run; per-stage and whole-plan p50/p90 in
milliseconds (wall clock), and the whole plan's thread CPU time (robust to the
process being descheduled on a shared machine). On the same sampled points it
compares fuzzy and standard EM (iterations, time) and our fit against
``sklearn.mixture.GaussianMixture`` with the same K, tolerance, regularisation,
k-means++ initialisation and iteration cap (``sklearn_ratio`` = sklearn's fit
time / ours; for K = 1, ours is the closed form), and times Open3D's
full-frame normal estimation against our outline normals.

Single-frame cases (``single_frame_cases``: no background frame, the
support-plane segmentation): the Cornell frames of ``--data`` and frames of
the simulator's built-in objects rendered with its Kinect noise (``--sim``
objects; skipped when the simulator cannot load).

The learned peer in the same run: GR-ConvNet's forward pass (the simulator's
``peers.GRConvNet``, onnxruntime, one thread) on a 1x4x224x224 crop, run after
every ``--peer-every``-th plan of every case, so the peer and each case meet
the same machine; ``peer_ratio`` = the peer's p50 over that case's loop / the
case's plan p50, ``peer_cpu_ratio`` the same in thread CPU time (onnxruntime
with one intra-op thread runs on the caller's thread).

Runs on one core: the process is pinned to one CPU, OpenCV gets
``cv2.setNumThreads(1)`` and OPENBLAS/OMP/MKL threads are set to 1 before
numpy is imported (when this module is the entry point).
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402
from types import SimpleNamespace  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from fuzzygrasp.client.testing import percentile  # noqa: E402

__all__ = ["run_bench", "main"]

CASES = (("bar", 1), ("T", 2), ("ring", 3))
SINGLE_FRAME_CASES = ("cornell", "sim")
DEFAULT_DATA_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def _pin_one_core():
    """Pin to one CPU and one OpenCV thread; returns a function restoring the previous settings."""
    import cv2

    n_threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        before = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {min(before)})
    except (AttributeError, OSError):
        before = None

    def restore() -> None:
        cv2.setNumThreads(n_threads)
        if before is not None:
            os.sched_setaffinity(0, before)

    return restore


def _fit_compare(points_list, k, params, sk_runs):
    from fuzzygrasp.service.planner import mixture as mx

    its = {"fuzzy": [], "standard": []}
    tms = {"fuzzy": [], "standard": []}
    for i, pts in enumerate(points_list):
        for v in its:
            t0 = time.perf_counter()
            m = mx.fit_mixture(
                pts, k, np.random.default_rng(i), v, params.fuzziness, params.em_tol, params.em_max_iters
            )
            tms[v].append((time.perf_counter() - t0) * 1e3)
            its[v].append(m.iterations)
    ours_ms = float(np.median(tms[params.em_variant])) if k > 1 else float("nan")
    if k == 1:
        t1 = []
        for pts in points_list:
            t0 = time.perf_counter()
            mx.fit_single(pts)
            t1.append((time.perf_counter() - t0) * 1e3)
        ours_ms = float(np.median(t1))
    sk_ms = float("nan")
    try:
        from sklearn.mixture import GaussianMixture

        ts = []
        for i, pts in enumerate(points_list[:sk_runs]):
            g = GaussianMixture(
                k,
                covariance_type="full",
                tol=params.em_tol,
                reg_covar=mx.DEFAULT_REG_PX2,
                max_iter=params.em_max_iters,
                init_params="k-means++",
                random_state=i,
            )
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                g.fit(pts)
            ts.append((time.perf_counter() - t0) * 1e3)
        sk_ms = float(np.median(ts)) if ts else float("nan")
    except ImportError:
        pass
    return its, tms, ours_ms, sk_ms


def _normals_compare(scene, result) -> dict:
    """Open3D full-frame normals vs our outline normals at the contacts of the best rectangle."""
    from fuzzygrasp.service.planner import quality as q
    from fuzzygrasp.service.planner.objectview import ObjectView

    out: dict[str, float] = {}
    best = result.best
    if best is None:
        return out
    intr, d = scene.intrinsics, scene.frame.depth_m
    view = ObjectView(result.object_masks[best.object_id - 1], d)
    t0 = time.perf_counter()
    from fuzzygrasp.service.planner.rectangles import object_depth_at

    ref = object_depth_at(best.candidate.rect, view) or float(best.position_m[2])
    view.outline_normals(np.zeros(1, np.intp), np.zeros(1, np.intp))  # build the per-object field first; time it apart
    t0 = time.perf_counter()
    view2 = ObjectView(result.object_masks[best.object_id - 1], d)
    view2.outline_normals(np.zeros(1, np.intp), np.zeros(1, np.intp))
    out["ours_normal_field_per_object_ms"] = (time.perf_counter() - t0) * 1e3
    t0 = time.perf_counter()
    S, det = q.quality(best.candidate.rect, view, intr, np.random.default_rng(0), 100, ref, detail=True)
    out["ours_quality_call_ms"] = (time.perf_counter() - t0) * 1e3
    try:
        import open3d as o3d
    except ImportError:
        return out
    h, w = d.shape
    v, u = np.mgrid[0:h, 0:w]
    z = d.astype(np.float64)
    pts = np.stack([z * (u - intr.cx) / intr.fx, z * (v - intr.cy) / intr.fy, z], axis=-1).reshape(-1, 3)
    valid = np.isfinite(pts[:, 2]) & (pts[:, 2] > 0)
    idx = np.full(h * w, -1)
    idx[valid] = np.arange(int(valid.sum()))
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts[valid]))
    t0 = time.perf_counter()
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=0.01, max_nn=30))
    out["open3d_full_frame_ms"] = (time.perf_counter() - t0) * 1e3
    n = np.asarray(pc.normals)
    c = np.concatenate([det.c1[det.ok], det.c2[det.ok]])
    ii = idx[c[:, 1] * w + c[:, 0]]
    ii = ii[ii >= 0]
    if ii.size:
        ang = np.degrees(np.arccos(np.clip(np.abs(n[ii, 2]), 0, 1)))
        out["open3d_normal_tilt_from_optical_axis_deg_median"] = float(np.median(ang))
    return out


def _planner_scene(kind: str, i: int) -> SimpleNamespace:
    """Scene ``i`` of a case (its own noise, yaw and position), as the planner's frame types."""
    from fuzzygrasp.client.synthetic import shapes_scene
    from fuzzygrasp.service.planner import CameraIntrinsics, RGBDFrame

    s = shapes_scene(kind, center_px=(320 + 8 * (i % 3), 240 - 6 * (i % 4)), yaw_rad=0.37 * i, seed=100 + i)
    k = s.intrinsics
    intrinsics = CameraIntrinsics(fx=k.fx, fy=k.fy, cx=k.cx, cy=k.cy, width=k.width, height=k.height)
    return SimpleNamespace(
        frame=RGBDFrame(s.rgb, s.depth_m),
        intrinsics=intrinsics,
        mask=s.mask,
        background=RGBDFrame(s.background_rgb, s.background_depth_m),
    )


class _Peer:
    """The learned peer's forward pass, timed on one fixed input; ``tick()`` runs it every ``every``-th call."""

    def __init__(self, every: int, rgb: np.ndarray, depth_m: np.ndarray) -> None:
        from fuzzygrasp.simulator.peers.grconvnet import GRConvNet, network_input

        self.net = GRConvNet(threads=1)
        self.x, _, _ = network_input(rgb, depth_m)
        self.every = every
        self.calls = 0
        self.ms: list[float] = []
        self.cpu_ms: list[float] = []  # thread CPU time: onnxruntime runs one intra-op thread on the caller's
        self.net.forward(self.x)  # warm-up: the session's first run allocates

    def tick(self) -> None:
        self.calls += 1
        if self.calls % self.every == 0:
            c0 = time.thread_time()
            t0 = time.perf_counter()
            self.net.forward(self.x)
            self.ms.append((time.perf_counter() - t0) * 1e3)
            self.cpu_ms.append((time.thread_time() - c0) * 1e3)


def _load_peer(every: int, frame) -> tuple[_Peer | None, dict[str, Any]]:
    """The peer, or None with the reason it is skipped (the simulator's peers package or its model missing)."""
    if every < 1:
        return None, {"skipped": "--peer-every 0"}
    try:
        peer = _Peer(every, frame.rgb, frame.depth_m)
    except Exception as e:  # ImportError, the peer's PeerUnavailable, onnxruntime's errors
        return None, {"skipped": f"{type(e).__name__}: {e}"}
    return peer, {"model": peer.net.model_path.name, "threads": 1, "input": [1, 4, 224, 224], "every": every}


def _cornell_frames(data_dir: Path, limit: int | None) -> list[SimpleNamespace]:
    """The Cornell frames of ``data_dir/cornell`` with grasp-eval's gripper; empty when the folder is missing."""
    from fuzzygrasp.service.planner import GripperSpec
    from fuzzygrasp.service.tools.datasets import iter_cornell
    from fuzzygrasp.service.tools.evaluate import DEFAULT_FINGER_DEPTH_M, DEFAULT_MAX_OPENING_M, DEFAULT_PLATE_LENGTH_M

    root = data_dir / "cornell"
    if not root.is_dir():
        return []
    gripper = GripperSpec(
        max_opening_m=DEFAULT_MAX_OPENING_M["cornell"],
        plate_length_m=DEFAULT_PLATE_LENGTH_M,
        finger_depth_m=DEFAULT_FINGER_DEPTH_M["cornell"],
    )
    out = []
    for s in iter_cornell(root):
        out.append(SimpleNamespace(name=s.name, frame=s.frame, intrinsics=s.intrinsics, gripper=gripper))
        if limit is not None and len(out) >= limit:
            break
    return out


def _sim_frames(n_objects: int, seed: int = 0) -> tuple[list[SimpleNamespace], str]:
    """One Kinect-noised frame of each of the first ``n_objects`` built-in simulator objects, at a seeded pose
    in the placement region, settled by physics, with the gripper the simulator declares; ``([], why)`` when
    the simulator cannot render."""
    if n_objects < 1:
        return [], "--sim 0"
    try:
        import fuzzygrasp.simulator as sim
        from fuzzygrasp.client.noise import KinectNoise
        from fuzzygrasp.service.planner import CameraIntrinsics, GripperSpec, RGBDFrame
        from fuzzygrasp.simulator.camera import RGBDCamera
        from fuzzygrasp.simulator.objects import place_object
        from fuzzygrasp.simulator.robot import Arm
        from fuzzygrasp.simulator.trial import gripper_spec_kwargs
        from fuzzygrasp.simulator.world import PLACEMENT_REGION, TABLE_TOP_Z, make_world
    except Exception as e:  # mujoco or a GL backend missing
        return [], f"{type(e).__name__}: {e}"
    rng = np.random.default_rng(seed)
    gripper = GripperSpec(**gripper_spec_kwargs())
    out = []
    for path in sorted((Path(sim.__file__).parent / "assets" / "objects").glob("*.xml"))[:n_objects]:
        world = make_world(path)
        assert world.object_body is not None  # make_world with an object file names its body
        with RGBDCamera(world) as cam:
            x0, x1, y0, y1 = PLACEMENT_REGION
            pose = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(rng.uniform(-np.pi, np.pi)))
            place_object(world.model, world.data, world.object_body, *pose, TABLE_TOP_Z)
            Arm(world).wait(0.4)
            rgb, depth = cam.render(rng, KinectNoise())
            k = cam.intrinsics
        intr = CameraIntrinsics(fx=k.fx, fy=k.fy, cx=k.cx, cy=k.cy, width=k.width, height=k.height)
        out.append(SimpleNamespace(name=path.stem, frame=RGBDFrame(rgb, depth), intrinsics=intr, gripper=gripper))
    return out, ""


def _time_plans(frames: list, runs: int, peer: _Peer | None, background: bool = False) -> dict[str, Any]:
    """Plan ``runs`` times over ``frames`` (cycled, planner seed = run) and time it; the peer ticks after each plan."""
    from fuzzygrasp.service.planner import GripperSpec, PlannerParams, plan

    first = frames[0]
    plan(
        first.frame,
        first.intrinsics,
        getattr(first, "gripper", GripperSpec()),
        background=getattr(first, "background", None) if background else None,
    )  # warm-up (imports, caches)
    start = len(peer.ms) if peer is not None else 0
    stage: dict[str, list[float]] = {}
    total, ks, cpu, viable = [], [], [], 0
    for r in range(runs):
        sc = frames[r % len(frames)]
        bg = sc.background if background else None
        c0 = time.thread_time()
        res = plan(sc.frame, sc.intrinsics, getattr(sc, "gripper", GripperSpec()), PlannerParams(seed=r), bg)
        cpu.append((time.thread_time() - c0) * 1e3)
        for st, v in res.timings_ms.items():
            stage.setdefault(st, []).append(v)
        total.append(res.timings_ms["total"])
        ks.append(res.k_chosen.get(1, 0))
        viable += any(g.viable for g in res.grasps)
        if peer is not None:
            peer.tick()
    out: dict[str, Any] = {
        "ks": ks,
        "plan_ms_p50": percentile(total, 50),
        "plan_ms_p90": percentile(total, 90),
        "plan_cpu_ms_p50": percentile(cpu, 50),
        "plan_cpu_ms_p90": percentile(cpu, 90),
        "stages_ms": {st: {"p50": percentile(v, 50), "p90": percentile(v, 90)} for st, v in stage.items()},
        "viable_fraction": viable / runs,
    }
    if peer is not None and len(peer.ms) > start:
        out["peer_forward_ms_p50"] = percentile(peer.ms[start:], 50)
        out["peer_forward_cpu_ms_p50"] = percentile(peer.cpu_ms[start:], 50)
        out["peer_forward_runs"] = len(peer.ms) - start
        out["peer_ratio"] = out["peer_forward_ms_p50"] / out["plan_ms_p50"]
        out["peer_cpu_ratio"] = out["peer_forward_cpu_ms_p50"] / out["plan_cpu_ms_p50"]
    return out


def _peer_frame(cornell: list, sim_frames: list):
    """The frame whose centre crop the peer sees: a Cornell frame (its training domain), else a rendered one."""
    if cornell:
        return cornell[0].frame
    if sim_frames:
        return sim_frames[0].frame
    return _planner_scene("bar", 0).frame


def run_bench(
    runs: int = 200,
    sk_runs: int = 30,
    fit_samples: int = 50,
    with_normals: bool = True,
    single_runs: int = 100,
    data_dir: Path | None = DEFAULT_DATA_DIR,
    cornell_limit: int | None = None,
    sim_objects: int = 9,
    peer_every: int = 5,
) -> dict:
    """Run every case; returns the JSON-able report (module docstring). ``data_dir=None`` or
    ``single_runs=0`` skips the Cornell case, ``sim_objects=0`` the simulator's, ``peer_every=0`` the peer."""
    from fuzzygrasp.service.planner import PlannerParams, plan
    from fuzzygrasp.service.planner import mixture as mx

    cornell = _cornell_frames(data_dir, cornell_limit) if data_dir is not None and single_runs > 0 else []
    sim_frames, sim_why = _sim_frames(sim_objects) if single_runs > 0 else ([], "single_runs = 0")
    peer, peer_info = _load_peer(peer_every, _peer_frame(cornell, sim_frames))
    cases = []
    for name, k_expect in CASES:
        scenes = [_planner_scene(name, i) for i in range(10)]
        timed = _time_plans(scenes, runs, peer, background=True)
        ks = timed.pop("ks")
        vals, counts = np.unique(ks, return_counts=True)
        k_mode = int(vals[np.argmax(counts)])
        params = PlannerParams()
        pts_list = [
            mx.sample_points(scenes[i % len(scenes)].mask, params.n_points, np.random.default_rng(i))
            for i in range(fit_samples)
        ]
        k_fit = max(1, k_expect)
        its, tms, ours_ms, sk_ms = _fit_compare(pts_list, k_fit, params, sk_runs)
        its2, tms2, _, _ = _fit_compare(pts_list, max(2, k_expect), params, 0) if k_fit == 1 else (its, tms, 0, 0)
        case = {
            "name": name,
            "K": k_mode,
            "K_expected": k_expect,
            "K_hist": {str(int(a)): int(b) for a, b in zip(vals, counts)},
            **timed,
            "em_K": max(2, k_expect),
            "em_iters": float(np.mean(its2["standard"])),
            "fuzzy_iters": float(np.mean(its2["fuzzy"])),
            "em_ms_p50": percentile(tms2["standard"], 50),
            "fuzzy_ms_p50": percentile(tms2["fuzzy"], 50),
            "fit_K": k_fit,
            "fit_ms_p50": ours_ms,
            "sklearn_ms_p50": sk_ms,
            "sklearn_ratio": sk_ms / ours_ms if ours_ms and ours_ms == ours_ms and sk_ms == sk_ms else float("nan"),
        }
        if with_normals and name == "bar":
            case["normals"] = _normals_compare(
                scenes[0], plan(scenes[0].frame, scenes[0].intrinsics, background=scenes[0].background)
            )
        cases.append(case)
    single: list[dict[str, Any]] = []
    skipped: dict[str, str] = {}
    for name, frames, why in (("cornell", cornell, "no Cornell frames in --data"), ("sim", sim_frames, sim_why)):
        if not frames:
            skipped[name] = why
            continue
        timed = _time_plans(frames, single_runs, peer)
        timed.pop("ks")
        single.append({"name": name, "frames": len(frames), "runs": single_runs, **timed})
    if peer is not None:
        peer_info["forward_ms_p50"] = percentile(peer.ms, 50) if peer.ms else float("nan")
        peer_info["forward_ms_p90"] = percentile(peer.ms, 90) if peer.ms else float("nan")
        peer_info["forward_cpu_ms_p50"] = percentile(peer.cpu_ms, 50) if peer.ms else float("nan")
        peer_info["runs"] = len(peer.ms)
    return {
        "runs": runs,
        "one_core": True,
        "cases": cases,
        "single_frame_cases": single,
        "single_frame_skipped": skipped,
        "peer": peer_info,
    }


def _table(rep: dict) -> str:
    hdr = (
        f"{'case':8} {'K':>2} {'plan p50':>9} {'p90':>7} {'cpu p50':>7} {'seg':>6} {'fit':>6} {'rect':>6} {'S(R)':>6} "
        f"{'pose':>6} {'peer x':>7} {'cpu x':>6} {'EM it':>6} {'fuzzy it':>8} {'EM ms':>6} {'fz ms':>6} {'skl x':>6}"
    )
    lines = [hdr, "-" * len(hdr)]
    for c in rep["cases"] + rep.get("single_frame_cases", []):

        def g(stage: str, st: dict = c["stages_ms"]) -> float:
            return st.get(stage, {}).get("p50", float("nan"))

        def f(key: str, fmt: str, c: dict = c) -> str:
            v = c.get(key)
            return format(v, fmt) if v is not None else f"{'-':>{int(fmt.split('.')[0])}}"

        lines.append(
            f"{c['name']:8} {c.get('K', '-'):>2} {c['plan_ms_p50']:9.2f} {c['plan_ms_p90']:7.2f} "
            f"{c['plan_cpu_ms_p50']:7.2f} {g('segment'):6.2f} {g('fit'):6.2f} {g('rectangles'):6.2f} "
            f"{g('quality'):6.2f} {g('pose'):6.2f} {f('peer_ratio', '7.1f')} {f('peer_cpu_ratio', '6.1f')} {f('em_iters', '6.1f')} "
            f"{f('fuzzy_iters', '8.1f')} {f('em_ms_p50', '6.2f')} {f('fuzzy_ms_p50', '6.2f')} {f('sklearn_ratio', '6.1f')}"
        )
    peer = rep.get("peer", {})
    if "forward_ms_p50" in peer:
        lines.append(
            f"peer: GR-ConvNet forward ({peer['model']}, onnxruntime, 1 thread) p50 {peer['forward_ms_p50']:.1f} ms "
            f"(CPU {peer['forward_cpu_ms_p50']:.1f}) over {peer['runs']} runs; 'peer x' = its p50 during the case / "
            "the case's plan p50, 'cpu x' the same in thread CPU time"
        )
    elif peer.get("skipped"):
        lines.append(f"peer: skipped ({peer['skipped']})")
    for name, why in rep.get("single_frame_skipped", {}).items():
        lines.append(f"{name}: skipped ({why})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="grasp-bench", description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, help="write the report here")
    ap.add_argument("--runs", type=int, default=200, help="plans per background case (default 200)")
    ap.add_argument("--sklearn-runs", type=int, default=30, help="sklearn fits per case (default 30)")
    ap.add_argument("--no-normals", action="store_true", help="skip the Open3D normals timing")
    ap.add_argument("--single-runs", type=int, default=100, help="plans per single-frame case (default 100; 0 skips)")
    ap.add_argument(
        "--data", type=Path, default=DEFAULT_DATA_DIR, help=f"folder holding cornell/ (default {DEFAULT_DATA_DIR})"
    )
    ap.add_argument("--cornell-frames", type=int, default=None, help="only the first N Cornell frames")
    ap.add_argument(
        "--sim", type=int, default=9, help="simulator objects rendered, one frame each (default 9; 0 skips)"
    )
    ap.add_argument(
        "--peer-every", type=int, default=5, help="one peer forward pass after every N-th plan (default 5; 0 skips)"
    )
    a = ap.parse_args(argv)
    for name in ("runs", "sklearn_runs", "single_runs", "sim", "peer_every"):
        if getattr(a, name) < (1 if name == "runs" else 0):
            ap.error(f"--{name.replace('_', '-')} must be >= {1 if name == 'runs' else 0}")
    if a.cornell_frames is not None and a.cornell_frames < 1:
        ap.error("--cornell-frames must be >= 1")
    restore = _pin_one_core()
    try:
        rep = run_bench(
            a.runs,
            a.sklearn_runs,
            with_normals=not a.no_normals,
            single_runs=a.single_runs,
            data_dir=a.data,
            cornell_limit=a.cornell_frames,
            sim_objects=a.sim,
            peer_every=a.peer_every,
        )
    finally:
        restore()
    with open(a.json, "w") as f:
        json.dump(rep, f, indent=1)
    print(_table(rep))
    for c in rep["cases"]:
        if "normals" in c:
            print("normals:", {k: round(v, 2) for k, v in c["normals"].items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
