"""``grasp-plan``: plan grasps for one RGB-D frame from files.

    grasp-plan --rgb C.png --depth D.png --intrinsics fx,fy,cx,cy [--depth-scale 0.001]
               [--background-rgb B.png --background-depth BD.png] [--mask M.png]
               [--em fuzzy|standard] [--seed N] [--max-opening-m 0.085]
               --out result.json [--overlay overlay.png] [--cloud out.ply]

Depth files: ``.png`` (16-bit, times ``--depth-scale``, default 0.001 = mm),
``.tif/.tiff`` and ``.npy`` (float: metres unless ``--depth-scale`` is given;
integer: times ``--depth-scale``, default 0.001). 0 or NaN = no depth.
Exit codes: 0 planned (even with no viable grasp: see ``message``), 2 bad
arguments or unusable input (the message names the flag).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

__all__ = ["main", "result_to_dict", "build_parser"]

_FIELD_TO_FLAG = {
    "rgb": "--rgb",
    "depth_m": "--depth",
    "intrinsics": "--intrinsics",
    "mask": "--mask",
    "background": "--background-rgb/--background-depth",
    "frame": "--rgb/--depth",
}


class _UsageError(Exception):
    def __init__(self, flag: str, message: str):
        super().__init__(f"{flag}: {message}")
        self.flag = flag


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="grasp-plan", description="Training-free grasp planning (adaptive fuzzy GMM) for one RGB-D frame."
    )
    p.add_argument("--rgb", required=True, help="colour image (png/jpg), registered to depth")
    p.add_argument("--depth", required=True, help="depth image: .png (16-bit), .tif/.tiff or .npy")
    p.add_argument("--intrinsics", required=True, help="fx,fy,cx,cy in pixels")
    p.add_argument(
        "--depth-scale",
        type=float,
        default=None,
        help="metres per depth unit (default 0.001 for integer depth, 1 for float)",
    )
    p.add_argument("--background-rgb", help="colour image of the empty table")
    p.add_argument("--background-depth", help="depth image of the empty table")
    p.add_argument("--mask", help="object mask image (non-zero = object) instead of segmentation")
    p.add_argument("--em", choices=("fuzzy", "standard"), default="fuzzy", help="EM variant for K >= 2 (default fuzzy)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--max-opening-m", type=float, default=None, help="gripper maximum opening in metres (default 0.085)"
    )
    p.add_argument("--out", required=True, help="result JSON path")
    p.add_argument("--overlay", help="write the Fig. 6/8-style overlay PNG here")
    p.add_argument("--cloud", help="write the segmented objects as a point cloud (.ply/.pcd) with Open3D")
    return p


def _read_rgb(path: str, flag: str) -> np.ndarray:
    import cv2

    if not os.path.isfile(path):
        raise _UsageError(flag, f"no such file: {path}")
    img = cv2.imread(path, cv2.IMREAD_COLOR)
    if img is None:
        raise _UsageError(flag, f"cannot read {path} as an image")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _read_depth(path: str, flag: str, scale: float | None) -> np.ndarray:
    import cv2

    if not os.path.isfile(path):
        raise _UsageError(flag, f"no such file: {path}")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npy":
        try:
            d = np.load(path, allow_pickle=False)
        except Exception as e:  # corrupt file, pickled object array
            raise _UsageError(flag, f"cannot read {path} as a .npy array ({e})") from None
    elif ext in (".png", ".tif", ".tiff"):
        d = cv2.imread(path, cv2.IMREAD_UNCHANGED)
        if d is None:
            raise _UsageError(flag, f"cannot read {path} as an image")
    else:
        raise _UsageError(flag, f"unsupported depth file type {ext!r}; use .png, .tif/.tiff or .npy")
    if d.ndim == 3 and d.shape[2] == 1:
        d = d[..., 0]
    if d.ndim != 2:
        raise _UsageError(flag, f"depth must be a single-channel image, got shape {d.shape}")
    if np.issubdtype(d.dtype, np.integer):
        s = 0.001 if scale is None else scale
    elif np.issubdtype(d.dtype, np.floating):
        s = 1.0 if scale is None else scale
    else:
        raise _UsageError(flag, f"unsupported depth dtype {d.dtype}")
    return (d.astype(np.float64) * s).astype(np.float32)


def _parse_intrinsics(text: str, width: int, height: int):
    from fuzzygrasp.service.planner import CameraIntrinsics

    parts = text.split(",")
    if len(parts) != 4:
        raise _UsageError("--intrinsics", f"expected fx,fy,cx,cy (4 numbers), got {text!r}")
    try:
        fx, fy, cx, cy = (float(x) for x in parts)
    except ValueError:
        raise _UsageError("--intrinsics", f"expected 4 numbers, got {text!r}") from None
    return CameraIntrinsics(fx, fy, cx, cy, width, height)


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _rect_dict(r) -> dict:
    return {
        "center_px": [r.center_px[0], r.center_px[1]],
        "angle_rad": r.angle_rad,
        "width_px": r.width_px,
        "height_px": r.height_px,
        "corners_px": r.corners_px().round(3).tolist(),
    }


def _cand_dict(c) -> dict:
    return {
        "object_id": c.object_id,
        "k": c.k,
        "component": c.component,
        "quality": _num(c.quality),
        "width_m": _num(c.width_m),
        "proper": c.proper,
        "rect": _rect_dict(c.rect),
        "failures": [
            {"rule": f.rule, "value": _num(f.value), "limit": _num(f.limit), "message": f.message} for f in c.failures
        ],
    }


def result_to_dict(result) -> dict:
    """The PlanResult as plain JSON-able data (frame: camera optical; quaternion (x, y, z, w))."""
    grasps = []
    for rank, g in enumerate(result.grasps):
        grasps.append(
            {
                "rank": rank,
                "object_id": g.object_id,
                "viable": g.viable,
                "quality": _num(g.quality),
                "position_m": list(g.position_m),
                "quaternion_xyzw": list(g.quaternion_xyzw),
                "width_m": g.width_m,
                "k": g.candidate.k,
                "component": g.candidate.component,
                "rect": _rect_dict(g.candidate.rect),
                "failures": [f.rule for f in g.candidate.failures],
            }
        )
    return {
        "frame": "camera optical frame (x right, y down, z forward), metres; quaternion (x, y, z, w)",
        "n_objects": result.n_objects,
        "segmentation_method": result.segmentation_method,
        "message": result.message,
        "viable": result.viable,
        "grasps": grasps,
        "k_chosen": {str(k): v for k, v in result.k_chosen.items()},
        "em_iterations": {str(o): {str(k): n for k, n in d.items()} for o, d in result.em_iterations.items()},
        "candidates": [_cand_dict(c) for c in result.candidates],
        "timings_ms": dict(result.timings_ms),
    }


def _write_cloud(path: str, frame, intr, result) -> None:
    """The segmented objects as a coloured point cloud in the camera frame, written by Open3D (optional)."""
    try:
        import open3d as o3d
    except ImportError:
        raise _UsageError("--cloud", "needs Open3D: pip install fuzzygrasp[cloud]") from None

    if not result.object_masks:
        raise _UsageError("--cloud", "no object was segmented; nothing to export")
    m = np.zeros(result.object_masks[0].shape, bool)
    for om in result.object_masks:
        m |= om
    d = frame.depth_m
    m &= np.isfinite(d) & (d > 0)
    v, u = np.nonzero(m)
    z = d[v, u].astype(np.float64)
    pts = np.stack([z * (u - intr.cx) / intr.fx, z * (v - intr.cy) / intr.fy, z], axis=1)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pc.colors = o3d.utility.Vector3dVector(frame.rgb[v, u].astype(np.float64) / 255.0)
    if not o3d.io.write_point_cloud(path, pc):  # type: ignore[arg-type]  # its stubs say PathLike; a str works
        raise _UsageError("--cloud", f"Open3D could not write {path} (use .ply or .pcd)")


def _run(args) -> int:
    import cv2

    from fuzzygrasp.service.planner import GripperSpec, PlannerParams, RGBDFrame, plan
    from fuzzygrasp.service.planner.overlay import draw_overlay

    if (args.background_rgb is None) != (args.background_depth is None):
        raise _UsageError("--background-rgb/--background-depth", "give both or neither")
    for flag, path in (("--out", args.out), ("--overlay", args.overlay), ("--cloud", args.cloud)):
        if path:
            parent = os.path.dirname(os.path.abspath(path))
            if not os.path.isdir(parent):
                raise _UsageError(flag, f"directory {parent} does not exist")
    if args.depth_scale is not None and not (math.isfinite(args.depth_scale) and args.depth_scale > 0):
        raise _UsageError("--depth-scale", f"must be > 0, got {args.depth_scale}")
    rgb = _read_rgb(args.rgb, "--rgb")
    depth = _read_depth(args.depth, "--depth", args.depth_scale)
    if depth.shape != rgb.shape[:2]:
        raise _UsageError(
            "--depth", f"size {depth.shape[1]}x{depth.shape[0]} differs from --rgb {rgb.shape[1]}x{rgb.shape[0]}"
        )
    intr = _parse_intrinsics(args.intrinsics, rgb.shape[1], rgb.shape[0])
    frame = RGBDFrame(rgb, depth)
    background = None
    if args.background_rgb:
        brgb = _read_rgb(args.background_rgb, "--background-rgb")
        bdep = _read_depth(args.background_depth, "--background-depth", args.depth_scale)
        if brgb.shape != rgb.shape or bdep.shape != depth.shape:
            raise _UsageError("--background-rgb/--background-depth", "size differs from --rgb/--depth")
        background = RGBDFrame(brgb, bdep)
    mask = None
    if args.mask:
        if not os.path.isfile(args.mask):
            raise _UsageError("--mask", f"no such file: {args.mask}")
        mk = cv2.imread(args.mask, cv2.IMREAD_GRAYSCALE)
        if mk is None:
            raise _UsageError("--mask", f"cannot read {args.mask} as an image")
        if mk.shape != depth.shape:
            raise _UsageError(
                "--mask", f"size {mk.shape[1]}x{mk.shape[0]} differs from --rgb {rgb.shape[1]}x{rgb.shape[0]}"
            )
        mask = mk > 0
    params = PlannerParams(em_variant=args.em, seed=args.seed)
    gripper = GripperSpec() if args.max_opening_m is None else GripperSpec(max_opening_m=args.max_opening_m)
    result = plan(frame, intr, gripper, params, background=background, mask=mask)
    with open(args.out, "w") as f:
        json.dump(result_to_dict(result), f, indent=1)
    if args.overlay:
        img = draw_overlay(frame, result, params)
        if not cv2.imwrite(args.overlay, cv2.cvtColor(img, cv2.COLOR_RGB2BGR)):
            raise _UsageError("--overlay", f"could not write {args.overlay} (use .png)")
    if args.cloud:
        _write_cloud(args.cloud, frame, intr, result)
    best = result.best
    if best is not None and best.viable:
        print(
            f"best grasp: object {best.object_id} K={best.candidate.k} S(R)={best.quality:.2f} "
            f"position_m={tuple(round(x, 4) for x in best.position_m)} width_m={best.width_m:.4f}"
        )
    else:
        print(f"no viable grasp: {result.message}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``grasp-plan``; returns the exit code (0 ok, 2 bad input)."""
    from fuzzygrasp.service.planner import PlannerError, PlannerInputError

    parser = build_parser()
    args = parser.parse_args(argv)  # exits 2 with a usage message on bad flags
    try:
        return _run(args)
    except _UsageError as e:
        print(f"grasp-plan: error: {e}", file=sys.stderr)
        return 2
    except PlannerInputError as e:
        flag = _FIELD_TO_FLAG.get(e.field.split(".")[0], f"--{e.field.split('.')[0].replace('_', '-')}")
        print(f"grasp-plan: error: {flag}: {e}", file=sys.stderr)
        return 2
    except PlannerError as e:
        print(f"grasp-plan: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
