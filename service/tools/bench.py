"""Planner benchmark on synthetic 640x480 frames: ``python -m service.bench --json OUT.json [--runs 200]``.

For each case (bar K=1, T K=2, ring K=3) it plans ``--runs`` times with the
background frame (full pipeline: segmentation, fit, rectangles, S(R), pose),
over 10 rendered scenes with different noise and yaw and a different planner
seed per run, and reports per-stage and whole-plan p50/p90 in milliseconds
(wall clock), and the whole plan's thread CPU time (robust to the process
being descheduled on a shared machine).
On the same sampled points it compares fuzzy and standard EM (iterations,
time) and our fit against ``sklearn.mixture.GaussianMixture`` with the same
K, tolerance (``params.em_tol``, change of the mean log-likelihood),
regularisation, k-means++ initialisation and iteration cap: ``sklearn_ratio``
= sklearn's fit time / ours (for K = 1, ours is the closed form). It also
times Open3D's full-frame normal estimation against our outline normals.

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
from types import SimpleNamespace

import numpy as np  # noqa: E402

from fuzzygrasp.client.testing import percentile  # noqa: E402

__all__ = ["run_bench", "main"]

CASES = (("bar", 1), ("T", 2), ("ring", 3))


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


def run_bench(runs: int = 200, sk_runs: int = 30, fit_samples: int = 50, with_normals: bool = True) -> dict:
    """Run every case; returns the JSON-able report."""
    from fuzzygrasp.service.planner import PlannerParams, plan
    from fuzzygrasp.service.planner import mixture as mx

    cases = []
    for name, k_expect in CASES:
        scenes = [_planner_scene(name, i) for i in range(10)]
        plan(scenes[0].frame, scenes[0].intrinsics, background=scenes[0].background)  # warm-up (imports)
        stage: dict[str, list[float]] = {}
        total, ks, cpu = [], [], []
        for r in range(runs):
            sc = scenes[r % len(scenes)]
            c0 = time.thread_time()
            res = plan(sc.frame, sc.intrinsics, params=PlannerParams(seed=r), background=sc.background)
            cpu.append((time.thread_time() - c0) * 1e3)
            for s, v in res.timings_ms.items():
                stage.setdefault(s, []).append(v)
            total.append(res.timings_ms["total"])
            ks.append(res.k_chosen.get(1, 0))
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
            "plan_ms_p50": percentile(total, 50),
            "plan_ms_p90": percentile(total, 90),
            "plan_cpu_ms_p50": percentile(cpu, 50),
            "plan_cpu_ms_p90": percentile(cpu, 90),
            "stages_ms": {s: {"p50": percentile(v, 50), "p90": percentile(v, 90)} for s, v in stage.items()},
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
    return {"runs": runs, "one_core": True, "cases": cases}


def _table(rep: dict) -> str:
    hdr = (
        f"{'case':6} {'K':>2} {'plan p50':>9} {'p90':>7} {'cpu p50':>7} {'seg':>6} {'fit':>6} {'rect':>6} {'S(R)':>6} {'pose':>6} "
        f"{'EM it':>6} {'fuzzy it':>8} {'EM ms':>6} {'fz ms':>6} {'skl x':>6}"
    )
    lines = [hdr, "-" * len(hdr)]
    for c in rep["cases"]:

        def g(stage: str, st: dict = c["stages_ms"]) -> float:
            return st.get(stage, {}).get("p50", float("nan"))

        lines.append(
            f"{c['name']:6} {c['K']:>2} {c['plan_ms_p50']:9.2f} {c['plan_ms_p90']:7.2f} {c['plan_cpu_ms_p50']:7.2f} {g('segment'):6.2f} {g('fit'):6.2f} "
            f"{g('rectangles'):6.2f} {g('quality'):6.2f} {g('pose'):6.2f} {c['em_iters']:6.1f} {c['fuzzy_iters']:8.1f} "
            f"{c['em_ms_p50']:6.2f} {c['fuzzy_ms_p50']:6.2f} {c['sklearn_ratio']:6.1f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m service.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, help="write the report here")
    ap.add_argument("--runs", type=int, default=200, help="plans per case (default 200)")
    ap.add_argument("--sklearn-runs", type=int, default=30, help="sklearn fits per case (default 30)")
    ap.add_argument("--no-normals", action="store_true", help="skip the Open3D normals timing")
    a = ap.parse_args(argv)
    if a.runs < 1:
        ap.error("--runs must be >= 1")
    restore = _pin_one_core()
    try:
        rep = run_bench(a.runs, a.sklearn_runs, with_normals=not a.no_normals)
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
