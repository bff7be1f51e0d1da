"""Readers for the Cornell and Jacquard grasp datasets, and the rectangle metric.

The files are read as the datasets ship them (``../shared/data/README.md``);
rectangles become 4x2 corner arrays in the Cornell order (p0->p1 along the
opening). Cornell (real Kinect v1, 640x480): ``pcdNNNNr.png`` RGB,
``pcdNNNNd.tiff`` range along the pixel's ray (converted to z-depth),
``pcdNNNNcpos.txt`` corners; intrinsics :data:`CORNELL_INTRINSICS`. Jacquard
(synthetic renders, 1024x1024): ``_RGB.png``, ``_perfect_depth.tiff`` /
``_stereo_depth.tiff`` (z, metres), ``_mask.png``, ``_grasps.txt`` lines
``x;y;theta;w;h`` (theta: the opening's direction from +x toward +y, degrees);
focal length :data:`JACQUARD_FOCAL_PX`. Neither dataset ships intrinsics: both
are parameters. :func:`split_halves` cuts a dataset into a tuning and a held-out
half by a hash of each frame's key (Cornell: the frame; Jacquard: the object, so
a held-out object is never seen), never by hand. See docs/decisions.md,
"Dataset evaluation".
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from fuzzygrasp.service.planner.types import CameraIntrinsics, GraspRectangle, RGBDFrame

__all__ = [
    "Sample",
    "CORNELL_INTRINSICS",
    "JACQUARD_FOCAL_PX",
    "range_to_z",
    "read_cornell_rects",
    "load_cornell",
    "iter_cornell",
    "read_jacquard_grasps",
    "load_jacquard",
    "iter_jacquard",
    "frame_names",
    "rect_iou",
    "angle_diff_deg",
    "rect_correct",
    "split_key",
    "split_halves",
    "DatasetError",
]

CORNELL_INTRINSICS = dict(fx=585.0, fy=585.0, cx=320.0, cy=240.0)
JACQUARD_FOCAL_PX = 1200.0


class DatasetError(ValueError):
    """A dataset file is missing or malformed; the message names the file."""


@dataclass(frozen=True, eq=False)
class Sample:
    """One frame of a dataset with its ground truth (corners 4x2 per rectangle, u/v px)."""

    name: str
    frame: RGBDFrame
    intrinsics: CameraIntrinsics
    gt_corners: tuple[np.ndarray, ...]
    true_mask: np.ndarray | None = field(default=None, repr=False)


# --- geometry ------------------------------------------------------------------


def range_to_z(range_m: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """Convert range along each pixel's ray to z-depth (float32)."""
    h, w = range_m.shape
    u = (np.arange(w, dtype=np.float32) - np.float32(cx)) / np.float32(fx)
    v = (np.arange(h, dtype=np.float32) - np.float32(cy)) / np.float32(fy)
    k = np.sqrt(1.0 + u[None, :] ** 2 + v[:, None] ** 2).astype(np.float32)
    return (range_m.astype(np.float32) / k).astype(np.float32)


def rect_from_corners(c: np.ndarray) -> GraspRectangle:
    """GraspRectangle of 4 corners in the Cornell order (p0->p1 = opening)."""
    c = np.asarray(c, dtype=np.float64)
    e1 = c[1] - c[0]
    e2 = c[2] - c[1]
    return GraspRectangle(
        center_px=tuple(c.mean(axis=0)),
        angle_rad=math.atan2(e1[1], e1[0]),
        width_px=max(float(np.hypot(*e1)), 1e-6),
        height_px=max(float(np.hypot(*e2)), 1e-6),
    )


def corners_angle_deg(c: np.ndarray) -> float:
    e1 = np.asarray(c[1], float) - np.asarray(c[0], float)
    return math.degrees(math.atan2(e1[1], e1[0]))


def angle_diff_deg(a_deg: float, b_deg: float) -> float:
    """Difference of two grasp angles modulo 180 degrees, in [0, 90]."""
    d = abs(a_deg - b_deg) % 180.0
    return min(d, 180.0 - d)


def rect_iou(c1: np.ndarray, c2: np.ndarray) -> float:
    """Jaccard index of two (rotated) rectangles given by their 4x2 corners."""
    p1 = np.asarray(c1, np.float32).reshape(-1, 1, 2)
    p2 = np.asarray(c2, np.float32).reshape(-1, 1, 2)
    a1 = abs(cv2.contourArea(p1))
    a2 = abs(cv2.contourArea(p2))
    if a1 <= 0 or a2 <= 0:
        return 0.0
    inter, _ = cv2.intersectConvexConvex(_ccw(p1), _ccw(p2))
    inter = max(float(inter), 0.0)
    union = a1 + a2 - inter
    return inter / union if union > 0 else 0.0


def _ccw(p: np.ndarray) -> np.ndarray:
    return p if cv2.contourArea(p, oriented=True) <= 0 else p[::-1].copy()


def rect_correct(pred: np.ndarray, gts, max_angle_deg: float = 30.0, min_iou: float = 0.25):
    """The rectangle metric: (correct, best_iou_among_angle_ok, min_angle_diff)."""
    a = corners_angle_deg(pred)
    best_iou, best_ang, ok = 0.0, 90.0, False
    for g in gts:
        da = angle_diff_deg(a, corners_angle_deg(g))
        best_ang = min(best_ang, da)
        if da < max_angle_deg - 1e-9:  # strictly less; 1e-9 absorbs corner round-off
            iou = rect_iou(pred, g)
            best_iou = max(best_iou, iou)
            if iou > min_iou:
                ok = True
    return ok, best_iou, best_ang


# --- Cornell ---------------------------------------------------------------------


def read_cornell_rects(path: Path) -> tuple[np.ndarray, ...]:
    """Rectangles of a ``cpos.txt`` / ``cneg.txt`` file; ones with a NaN corner are skipped."""
    path = Path(path)
    rows = []
    for ln, line in enumerate(path.read_text().splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 2:
            raise DatasetError(f"{path}:{ln}: expected 'x y', got {line!r}")
        try:
            rows.append((float(parts[0]), float(parts[1])))
        except ValueError as e:
            raise DatasetError(f"{path}:{ln}: not a number: {line!r}") from e
    if len(rows) % 4:
        raise DatasetError(f"{path}: {len(rows)} corner lines is not a multiple of 4")
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, 4, 2)
    return tuple(r for r in arr if np.all(np.isfinite(r)))


def load_cornell(
    rgb_path: Path, fx: float = 585.0, fy: float | None = None, cx: float = 320.0, cy: float = 240.0
) -> Sample:
    rgb_path = Path(rgb_path)
    m = re.fullmatch(r"(pcd\d+)r\.png", rgb_path.name)
    if not m:
        raise DatasetError(f"{rgb_path}: not a Cornell colour file pcdNNNNr.png")
    stem = rgb_path.parent / m.group(1)
    fy = fx if fy is None else fy
    bgr = cv2.imread(str(rgb_path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise DatasetError(f"{rgb_path}: unreadable image")
    dpath = Path(f"{stem}d.tiff")
    rng = cv2.imread(str(dpath), cv2.IMREAD_UNCHANGED)
    if rng is None:
        raise DatasetError(f"{dpath}: missing or unreadable depth")
    if rng.shape != bgr.shape[:2]:
        raise DatasetError(f"{dpath}: depth {rng.shape} differs from colour {bgr.shape[:2]}")
    z = range_to_z(rng, fx, fy, cx, cy)
    h, w = z.shape
    intr = CameraIntrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=w, height=h)
    frame = RGBDFrame(rgb=np.ascontiguousarray(bgr[:, :, ::-1]), depth_m=z)
    gts = read_cornell_rects(Path(f"{stem}cpos.txt"))
    return Sample(m.group(1), frame, intr, gts)


def _cornell_files(root: Path) -> list[Path]:
    files = sorted(Path(root).glob("pcd*r.png"))
    if not files:
        raise DatasetError(f"{root}: no pcdNNNNr.png files")
    return files


def iter_cornell(root: Path, names=None, **kw):
    """Every frame of a Cornell folder in name order; ``names``: only those frames."""
    for f in _cornell_files(root):
        if names is None or f.name[: -len("r.png")] in names:
            yield load_cornell(f, **kw)


# --- Jacquard ----------------------------------------------------------------------


def read_jacquard_grasps(path: Path) -> tuple[np.ndarray, ...]:
    """Corners (Cornell order) of every ``x;y;theta;w;h`` line of a ``_grasps.txt``."""
    path = Path(path)
    out = []
    for ln, line in enumerate(path.read_text().splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        parts = line.split(";")
        if len(parts) != 5:
            raise DatasetError(f"{path}:{ln}: expected 'x;y;theta;w;h', got {line!r}")
        try:
            x, y, th, gw, gh = (float(p) for p in parts)
        except ValueError as e:
            raise DatasetError(f"{path}:{ln}: not a number: {line!r}") from e
        if not all(math.isfinite(v) for v in (x, y, th, gw, gh)) or gw <= 0 or gh <= 0:
            continue
        r = GraspRectangle(center_px=(x, y), angle_rad=math.radians(th), width_px=gw, height_px=gh)
        out.append(r.corners_px())
    return tuple(out)


def load_jacquard(
    rgb_path: Path, depth: str = "perfect", focal_px: float = JACQUARD_FOCAL_PX, with_mask: bool = False
) -> Sample:
    rgb_path = Path(rgb_path)
    if not rgb_path.name.endswith("_RGB.png"):
        raise DatasetError(f"{rgb_path}: not a Jacquard colour file *_RGB.png")
    if depth not in ("perfect", "stereo"):
        raise DatasetError(f"depth must be 'perfect' or 'stereo', got {depth!r}")
    base = str(rgb_path)[: -len("RGB.png")]
    bgr = cv2.imread(str(rgb_path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise DatasetError(f"{rgb_path}: unreadable image")
    dpath = Path(f"{base}{depth}_depth.tiff")
    z = cv2.imread(str(dpath), cv2.IMREAD_UNCHANGED)
    if z is None:
        raise DatasetError(f"{dpath}: missing or unreadable depth")
    z = z.astype(np.float32)
    z[~(z > 0)] = np.nan  # -1 = missing in the stereo maps
    h, w = z.shape
    intr = CameraIntrinsics(fx=focal_px, fy=focal_px, cx=(w - 1) / 2, cy=(h - 1) / 2, width=w, height=h)
    frame = RGBDFrame(rgb=np.ascontiguousarray(bgr[:, :, ::-1]), depth_m=z)
    gts = read_jacquard_grasps(Path(f"{base}grasps.txt"))
    mask = None
    if with_mask:
        mk = cv2.imread(f"{base}mask.png", cv2.IMREAD_GRAYSCALE)
        if mk is None:
            raise DatasetError(f"{base}mask.png: missing or unreadable mask")
        mask = mk > 127
    return Sample(rgb_path.name[: -len("_RGB.png")], frame, intr, gts, mask)


def _jacquard_files(root: Path) -> list[Path]:
    files = sorted(Path(root).rglob("*_RGB.png"))
    if not files:
        raise DatasetError(f"{root}: no *_RGB.png files")
    return files


def iter_jacquard(root: Path, names=None, **kw):
    """Every scene under a Jacquard folder in path order; ``names``: only those scenes."""
    for f in _jacquard_files(root):
        if names is None or f.name[: -len("_RGB.png")] in names:
            yield load_jacquard(f, **kw)


def frame_names(dataset: str, root: Path) -> list[str]:
    """The frame names (``Sample.name``) of a dataset folder, without reading the frames."""
    if dataset == "cornell":
        return [f.name[: -len("r.png")] for f in _cornell_files(root)]
    if dataset == "jacquard":
        return [f.name[: -len("_RGB.png")] for f in _jacquard_files(root)]
    raise DatasetError(f"unknown dataset {dataset!r}; expected 'cornell' or 'jacquard'")


# --- the tuning / held-out split ---------------------------------------------------


def split_key(dataset: str, name: str) -> str:
    """What a half holds whole: the frame (Cornell, ``pcdNNNN``) or the object (Jacquard, ``<scene>_<object>``)."""
    if dataset == "cornell":
        return name
    if dataset == "jacquard":
        scene, sep, obj = name.partition("_")
        if not sep or not obj:
            raise DatasetError(f"{name!r}: not a Jacquard frame name <scene>_<object>")
        return obj
    raise DatasetError(f"unknown dataset {dataset!r}; expected 'cornell' or 'jacquard'")


def split_halves(dataset: str, names) -> dict[str, str]:
    """Frame name -> ``"A"`` or ``"B"``: the keys (:func:`split_key`) ranked by their SHA-256, the first half A.

    Deterministic, balanced to one key, and blind to the frames' content; it
    depends on the set of keys present (adding frames may move others).
    """
    names = list(names)
    keys = sorted({split_key(dataset, n) for n in names}, key=lambda k: hashlib.sha256(k.encode()).hexdigest())
    half_a = set(keys[: (len(keys) + 1) // 2])
    return {n: "A" if split_key(dataset, n) in half_a else "B" for n in names}
