"""Evaluate the planner on real frames with the rectangle metric.

    grasp-eval cornell DIR --json OUT.json [--split A|B] [--seeds 8] [--overlays DIR2] [--fx 585 ...]
    grasp-eval jacquard DIR --json OUT.json [--split A|B] [--seeds 8] [--depth perfect|stereo] [--focal 1200]

Every frame is planned from its RGB image, depth image and intrinsics only (no
background, no mask), as a robot would have them; the ground truth only scores.
The top-ranked grasp (``result.best``, viable or not) is correct when some
ground-truth rectangle is within 30 degrees (modulo 180) and has IoU > 0.25 with
its rectangle as the gripper opens (:func:`grasp_rectangle`); accuracy = correct frames / frames, averaged over the seeds (``--seeds N``:
seeds ``--seed`` .. ``--seed`` + N - 1; a seed draws the planner's fit points,
its k-means++ start and its S(R) lines). ``--split A|B`` keeps one half
(``datasets.split_halves``): parameters are chosen on one half, the other is
reported. ``--diagnostic-true-mask`` (Jacquard) is a diagnostic, never the
headline; Jacquard's headline depth is ``perfect``, with ``stereo`` reported
beside it. The gripper is a per-dataset scale fixed once, never read from the
labels. See docs/decisions.md, "Dataset evaluation".
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from fuzzygrasp.service.planner import Grasp, GraspRectangle, GripperSpec, PlannerParams, plan
from fuzzygrasp.service.tools.datasets import (
    CORNELL_INTRINSICS,
    JACQUARD_FOCAL_PX,
    DatasetError,
    Sample,
    frame_names,
    iter_cornell,
    iter_jacquard,
    rect_correct,
    split_halves,
)

__all__ = ["evaluate", "grasp_rectangle", "score_sample", "main"]

DEFAULT_MAX_OPENING_M = {"cornell": 0.085, "jacquard": 0.27}
DEFAULT_PLATE_LENGTH_M = 0.04
# finger depth: Baxter's 4 cm on Cornell; on Jacquard the whole gripper is scaled like its opening (0.27 / 0.085)
DEFAULT_FINGER_DEPTH_M = {"cornell": 0.04, "jacquard": round(0.04 * 0.27 / 0.085, 3)}


def grasp_rectangle(grasp: Grasp, gripper: GripperSpec) -> GraspRectangle:
    """The rectangle of a grasp as executed: Eq. 21's, its width capped at the gripper's maximum opening.

    The gripper cannot open wider than its maximum, so a rectangle wider than
    that (a viable one in the ``"contacts"`` reading) is scored at the opening it
    commands; the scale is the candidate's own pixels per metre.
    """
    r = grasp.candidate.rect
    w_m = grasp.candidate.width_m
    if not w_m > gripper.max_opening_m:
        return r
    return GraspRectangle(r.center_px, r.angle_rad, r.width_px * gripper.max_opening_m / w_m, r.height_px)


def score_sample(sample: Sample, gripper: GripperSpec, params: PlannerParams, use_true_mask: bool = False):
    """Plan one frame and score its top grasp; returns (per-frame record, PlanResult)."""
    t0 = time.perf_counter()
    mask = sample.true_mask if use_true_mask else None
    res = plan(sample.frame, sample.intrinsics, gripper, params, mask=mask)
    ms = (time.perf_counter() - t0) * 1e3
    rec = {
        "name": sample.name,
        "n_gt": len(sample.gt_corners),
        "n_objects": res.n_objects,
        "plan_ms": round(ms, 2),
        "segment_ms": round(float(res.timings_ms.get("segment", float("nan"))), 2),
    }
    best = res.best
    if best is None:
        rec.update(correct=False, reason=res.message or "no grasp", iou=0.0, angle_diff_deg=90.0)
        return rec, res
    r = grasp_rectangle(best, gripper)
    corners = r.corners_px()
    ok, iou, da = rect_correct(corners, sample.gt_corners)
    rec.update(
        correct=bool(ok),
        iou=round(float(iou), 3),
        angle_diff_deg=round(float(da), 1),
        viable=bool(best.viable),
        k=int(best.candidate.k),
        quality=round(float(best.quality), 3),
        rect={
            "center_px": [round(c, 1) for c in r.center_px],
            "angle_deg": round(math.degrees(r.angle_rad), 1),
            "width_px": round(r.width_px, 1),
            "height_px": round(r.height_px, 1),
            "eq21_width_px": round(best.candidate.rect.width_px, 1),
        },
        failures=[f.rule for f in best.candidate.failures],
    )
    if not ok:
        rec["reason"] = "angle" if da >= 30 else "iou"
    return rec, res


def _draw_overlay(sample: Sample, res, params: PlannerParams, path: Path) -> None:
    img = None
    try:
        from fuzzygrasp.service.planner.overlay import draw_overlay  # the planner's Fig. 6/8 picture (RGB)

        img = np.ascontiguousarray(draw_overlay(sample.frame, res, params, references=sample.gt_corners)[:, :, ::-1])
    except Exception as e:  # noqa: BLE001 - the overlay is a convenience, never fails the evaluation
        print(
            f"  (overlay: planner picture unavailable, {type(e).__name__}: {e}; drawing a plain one)", file=sys.stderr
        )
        img = None
    if img is None:
        img = np.ascontiguousarray(sample.frame.rgb[:, :, ::-1]).copy()
        for m in res.object_masks:
            cnts, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            cv2.drawContours(img, cnts, -1, (255, 128, 0), 1)
        if res.best is not None:
            c = res.best.candidate.rect.corners_px()
            cv2.polylines(img, [np.round(c).astype(np.int32)], True, (0, 0, 255), 2)
        for g in sample.gt_corners:  # ground truth: thin magenta outlines, opening edge p0->p1 thicker
            gi = np.round(g).astype(np.int32)
            cv2.polylines(img, [gi.reshape(-1, 1, 2)], True, (255, 0, 255), 1)
            cv2.line(img, (int(gi[0][0]), int(gi[0][1])), (int(gi[1][0]), int(gi[1][1])), (255, 0, 255), 2)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img)


def evaluate(
    dataset: str,
    samples,
    gripper: GripperSpec,
    params: PlannerParams,
    use_true_mask: bool = False,
    overlays: Path | None = None,
    out="stdout",
    extra: dict | None = None,
    seeds=None,
) -> dict:
    """Run the metric over an iterable of :class:`Sample`; returns the JSON-able report.

    ``seeds``: plan every frame once per seed (default: ``params.seed`` alone);
    ``accuracy`` is the mean over the seeds of the share of frames correct,
    ``accuracy_per_seed`` and ``accuracy_std`` (sample standard deviation, 0 for
    one seed) go beside it; ``n`` counts frames, ``correct`` correct plans of
    all seeds. ``out``: where the progress lines go (``"stdout"``, a file, or
    ``None`` for silence). Overlays are drawn for the first seed.
    """
    if out == "stdout":
        out = sys.stdout
    seeds = [params.seed] if seeds is None else [int(x) for x in seeds]
    if not seeds:
        raise ValueError("seeds: at least one seed")
    per = []
    n_frames = 0
    t0 = time.perf_counter()
    for i, s in enumerate(samples, 1):
        n_frames = i
        for j, seed in enumerate(seeds):
            p = params if seed == params.seed else dataclasses.replace(params, seed=seed)
            rec, res = score_sample(s, gripper, p, use_true_mask)
            rec["seed"] = seed
            per.append(rec)
            if overlays is not None and j == 0:
                _draw_overlay(s, res, p, Path(overlays) / f"{s.name}.png")
            n_ok = sum(r["correct"] for r in per)
            if out is not None:
                print(
                    f"[{i:3d}] {s.name} seed {seed}: {'OK ' if rec['correct'] else 'BAD'} iou={rec['iou']:.2f} "
                    f"dang={rec['angle_diff_deg']:.0f} objs={rec['n_objects']} {rec['plan_ms']:.0f} ms "
                    f"{rec.get('reason', '')}  (running {n_ok}/{len(per)} = {n_ok / len(per):.1%}, "
                    f"{time.perf_counter() - t0:.0f} s)",
                    file=out,
                    flush=True,
                )
    correct = sum(r["correct"] for r in per)
    per_seed = [sum(r["correct"] for r in per if r["seed"] == sd) / n_frames if n_frames else 0.0 for sd in seeds]
    rep = {
        "dataset": dataset,
        "n": n_frames,
        "correct": correct,
        "accuracy": statistics.fmean(per_seed),
        "seeds": seeds,
        "accuracy_per_seed": per_seed,
        "accuracy_std": statistics.stdev(per_seed) if len(per_seed) > 1 else 0.0,
        "diagnostic_true_mask": bool(use_true_mask),
        "per_frame": per,
    }
    if extra:
        rep.update(extra)
    if out is not None:
        label = " [DIAGNOSTIC: true mask, not a headline figure]" if use_true_mask else ""
        if len(seeds) == 1:
            head = f"{correct}/{n_frames} = {rep['accuracy']:.1%}"
        else:
            head = (
                f"{rep['accuracy']:.1%} ± {rep['accuracy_std']:.1%} over {len(seeds)} seeds "
                f"({min(per_seed):.1%} .. {max(per_seed):.1%}), {n_frames} frames"
            )
        split = f" [split {extra['split']}]" if extra and extra.get("split") else ""
        print(f"{dataset}: image-wise accuracy {head}{split}{label}", file=out, flush=True)
    return rep


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="grasp-eval", description=__doc__.split("\n\n")[0])
    p.add_argument("dataset", choices=["cornell", "jacquard"])
    p.add_argument("dir", type=Path, help="folder of the dataset's files")
    p.add_argument("--json", type=Path, required=True, help="write the report here")
    p.add_argument("--overlays", type=Path, default=None, help="save one overlay picture per frame here")
    p.add_argument("--fx", type=float, default=None, help=f"Cornell fx, px (default {CORNELL_INTRINSICS['fx']})")
    p.add_argument("--fy", type=float, default=None, help="Cornell fy, px (default = fx)")
    p.add_argument("--cx", type=float, default=CORNELL_INTRINSICS["cx"], help="Cornell cx, px")
    p.add_argument("--cy", type=float, default=CORNELL_INTRINSICS["cy"], help="Cornell cy, px")
    p.add_argument("--focal", type=float, default=JACQUARD_FOCAL_PX, help="Jacquard focal length, px")
    p.add_argument(
        "--depth",
        choices=["perfect", "stereo"],
        default="perfect",
        help="Jacquard depth map (default perfect, the common benchmark's; report stereo beside it)",
    )
    p.add_argument(
        "--max-opening", type=float, default=None, help="gripper max opening, m (default: 0.085 Cornell, 0.27 Jacquard)"
    )
    p.add_argument(
        "--plate-length",
        type=float,
        default=DEFAULT_PLATE_LENGTH_M,
        help="gripper plate length, m (default 0.04: the datasets' annotated jaw size)",
    )
    p.add_argument(
        "--finger-depth",
        type=float,
        default=None,
        help="gripper finger depth below the object's top, m (default: 0.04 Cornell, 0.127 Jacquard)",
    )
    p.add_argument(
        "--clearance",
        type=float,
        default=0.0,
        help="gripper clearance each side of the object's span, m (default 0; the contacts width rule)",
    )
    p.add_argument(
        "--diagnostic-true-mask",
        action="store_true",
        help="Jacquard only: plan with the dataset's mask (a diagnostic, not the headline)",
    )
    p.add_argument(
        "--width-rule",
        choices=["contacts", "eq21"],
        default=PlannerParams.width_rule,
        help="rule 1: the object's span between the contacts plus clearance (default), or Eq. 21's width (the paper)",
    )
    p.add_argument(
        "--split",
        choices=["A", "B"],
        default=None,
        help="only one half of the frames (by a hash of the frame, Jacquard: of the object); default all",
    )
    p.add_argument("--limit", type=int, default=None, help="only the first N frames (of the split)")
    p.add_argument("--seed", type=int, default=0, help="the first seed")
    p.add_argument("--seeds", type=int, default=1, help="how many seeds, from --seed (default 1)")
    return p


def main(argv=None) -> int:
    a = _parser().parse_args(argv)
    if not a.dir.is_dir():
        print(f"error: {a.dir} is not a folder", file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    opening = a.max_opening if a.max_opening is not None else DEFAULT_MAX_OPENING_M[a.dataset]
    finger = a.finger_depth if a.finger_depth is not None else DEFAULT_FINGER_DEPTH_M[a.dataset]
    try:
        gripper = GripperSpec(
            max_opening_m=opening, plate_length_m=a.plate_length, finger_depth_m=finger, clearance_m=a.clearance
        )
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if a.seeds < 1:
        print(f"error: --seeds must be at least 1, got {a.seeds}", file=sys.stderr)
        return 2
    try:
        params = PlannerParams(seed=a.seed, width_rule=a.width_rule)
        names = None
        if a.split is not None:
            halves = split_halves(a.dataset, frame_names(a.dataset, a.dir))
            names = {n for n, h in halves.items() if h == a.split}
    except (ValueError, DatasetError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    extra: dict[str, Any]
    if a.dataset == "cornell":
        if a.diagnostic_true_mask:
            print("error: Cornell ships no masks; --diagnostic-true-mask is for jacquard", file=sys.stderr)
            return 2
        fx = a.fx if a.fx is not None else CORNELL_INTRINSICS["fx"]
        fy = a.fy if a.fy is not None else fx
        samples = iter_cornell(a.dir, names=names, fx=fx, fy=fy, cx=a.cx, cy=a.cy)
        extra = {"intrinsics": {"fx": fx, "fy": fy, "cx": a.cx, "cy": a.cy}}
    else:
        samples = iter_jacquard(a.dir, names=names, depth=a.depth, focal_px=a.focal, with_mask=a.diagnostic_true_mask)
        extra = {"depth": a.depth, "focal_px": a.focal}
    extra["split"] = a.split
    extra["width_rule"] = a.width_rule
    extra["max_opening_m"] = opening
    extra["plate_length_m"] = a.plate_length
    extra["finger_depth_m"] = finger
    extra["clearance_m"] = a.clearance
    if a.limit is not None:
        samples = (s for i, s in enumerate(samples) if i < a.limit)
    try:
        rep = evaluate(
            a.dataset,
            samples,
            gripper,
            params,
            a.diagnostic_true_mask,
            a.overlays,
            extra=extra,
            seeds=range(a.seed, a.seed + a.seeds),
        )
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(rep, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
