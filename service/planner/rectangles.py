"""Gaussian component -> grasping rectangle (Eq. 21-22) and the geometric rules of Sect. 4.3.

The rectangle is centred on mu_i, its opening (its *width*) along the eigenvector
of Sigma_i's smallest eigenvalue: ``width_px = f * 2 * sqrt(lambda_min)`` (f =
``params.width_factor``), ``height_px = width_px * params.height_ratio``. Where
the paper is silent: the object's depth at a rectangle is the median valid depth
of its object pixels under it; each plate is a footprint *outside* its short
side, and collides when more than ``COLLISION_TOLERANCE`` of it lies on any
object (or, with heights, on any surface above its tips: :mod:`.obstacles`); the
span between the plates holding more than that of another object closes on two and
breaks the same rule. The width rule has two readings (``params.width_rule``): ``"eq21"``, the
paper's (the rectangle's width against the maximum opening), and ``"contacts"``
(beyond the paper): the opening the object needs between the contacts S(R) finds,
plus ``gripper.clearance_m`` each side (:func:`width_failure`), with the plates
checked where the gripper opens, the rectangle's width capped at the maximum.
See docs/decisions.md, "Rectangles and the geometric rules".
"""

from __future__ import annotations

import math

import numpy as np

from .objectview import ObjectView, unit_grid
from .types import CameraIntrinsics, GraspRectangle, GripperSpec, PlannerParams, RuleFailure

__all__ = [
    "COLLISION_TOLERANCE",
    "rectangle_from_gaussian",
    "TURNS_RAD",
    "turned_rectangle",
    "eig2",
    "rect_grid",
    "ObjectView",
    "object_depth_at",
    "px_per_m",
    "metric_width",
    "plate_footprints",
    "plate_overlap",
    "span_overlap",
    "check_geometry",
    "commanded_width_px",
    "width_failure",
    "contact_width_rule",
    "fit_gripper",
    "object_extent_px",
]

COLLISION_TOLERANCE = 0.05


def eig2(cov: np.ndarray) -> tuple[float, float, float]:
    """Closed-form eigen-decomposition of a symmetric 2x2: (lambda_max, lambda_min, angle of the major axis)."""
    a, b, c = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
    h = 0.5 * (a + c)
    r = math.hypot(0.5 * (a - c), b)
    return h + r, max(h - r, 0.0), 0.5 * math.atan2(2.0 * b, a - c)


def rectangle_from_gaussian(mean_px, cov_px2: np.ndarray, params: PlannerParams) -> GraspRectangle:
    """Eq. 21-22: the rectangle of one Gaussian component."""
    _, lmin, major = eig2(cov_px2)
    width = params.width_factor * 2.0 * math.sqrt(max(lmin, 1e-6))
    return GraspRectangle(
        (float(mean_px[0]), float(mean_px[1])), major + math.pi / 2, width, width * params.height_ratio
    )


#: The turns tried when no K gives a proper rectangle (pipeline): the major axis and both diagonals.
TURNS_RAD = (math.pi / 2, math.pi / 4, -math.pi / 4)


def turned_rectangle(mean_px, cov_px2: np.ndarray, turn_rad: float, params: PlannerParams) -> GraspRectangle:
    """Eq. 21-22's rectangle of one component with its opening turned by ``turn_rad`` from the minor axis:
    the width is Eq. 21's along the turned direction d, ``f * 2 * sqrt(d' Sigma d)``."""
    _, _, major = eig2(cov_px2)
    ang = major + math.pi / 2 + turn_rad
    d = np.array([math.cos(ang), math.sin(ang)])
    var = float(d @ np.asarray(cov_px2, float) @ d)
    width = params.width_factor * 2.0 * math.sqrt(max(var, 1e-6))
    ang = (ang + math.pi / 2) % math.pi - math.pi / 2
    return GraspRectangle((float(mean_px[0]), float(mean_px[1])), ang, width, width * params.height_ratio)


def rect_grid(center, opening_dir, plate_dir, s_range, t_range, ns: int, nt: int) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of an ns x nt grid: s along the opening in s_range, t along the plates in t_range (pixels)."""
    gs, gt = unit_grid(ns, nt)
    s = (s_range[0] + s_range[1]) * 0.5 + gs * (s_range[1] - s_range[0])
    t = (t_range[0] + t_range[1]) * 0.5 + gt * (t_range[1] - t_range[0])
    return center[0] + s * opening_dir[0] + t * plate_dir[0], center[1] + s * opening_dir[1] + t * plate_dir[1]


def object_depth_at(rect: GraspRectangle, view: ObjectView) -> float | None:
    """Median valid depth (m) of the object pixels under the rectangle, or None."""
    c, s = math.cos(rect.angle_rad), math.sin(rect.angle_rad)
    for n in (9, 27):
        fi = view.grid_index(
            rect.center_px,
            c,
            s,
            (-rect.width_px / 2, rect.width_px / 2),
            (-rect.height_px / 2, rect.height_px / 2),
            n,
            n,
        )
        d = view.depth_flat[fi[view.mask_flat[fi]]]
        d = d[d > 0]  # NaN compares False
        if d.size:
            return fast_median(d)
    return None


def fast_median(x: np.ndarray) -> float:
    """Median of a small 1-D array, without ``np.median``'s fixed overhead."""
    x = np.sort(x)
    n = x.size
    return float(x[n // 2]) if n % 2 else 0.5 * (float(x[n // 2 - 1]) + float(x[n // 2]))


def px_per_m(angle_rad: float, depth_m: float, intr: CameraIntrinsics) -> float:
    """Pixels per metre along image direction ``angle_rad`` for a fronto-parallel surface at ``depth_m``."""
    return 1.0 / (depth_m * math.hypot(math.cos(angle_rad) / intr.fx, math.sin(angle_rad) / intr.fy))


def metric_width(rect: GraspRectangle, depth_m: float, intr: CameraIntrinsics) -> float:
    """The rectangle's opening in metres at ``depth_m``."""
    return rect.width_px / px_per_m(rect.angle_rad, depth_m, intr)


def plate_footprints(rect: GraspRectangle, thickness_px: float, length_px: float) -> list[np.ndarray]:
    """The two plates' footprints as 4x2 corner arrays (u, v), outside the short sides."""
    c = np.asarray(rect.center_px)
    o, p = rect.opening_dir, rect.plate_dir
    out = []
    for sgn in (-1.0, 1.0):
        s0, s1 = sgn * rect.width_px / 2, sgn * (rect.width_px / 2 + thickness_px)
        out.append(
            np.array(
                [
                    c + s0 * o - length_px / 2 * p,
                    c + s1 * o - length_px / 2 * p,
                    c + s1 * o + length_px / 2 * p,
                    c + s0 * o + length_px / 2 * p,
                ]
            )
        )
    return out


def plate_overlap(
    rect: GraspRectangle, view: ObjectView, thickness_px: float, length_px: float, opening_px: float | None = None
) -> float:
    """Largest fraction of one plate's footprint on any object (beyond the image: the border pixel).

    The plates' inner faces are ``opening_px`` apart (default: the rectangle's width).
    """
    ns = max(2, int(math.ceil(thickness_px)) + 1)
    nt = max(2, int(math.ceil(length_px)) + 1)
    c, s = math.cos(rect.angle_rad), math.sin(rect.angle_rad)
    hw = (rect.width_px if opening_px is None else opening_px) / 2
    fi = view.plates_index(rect.center_px, c, s, hw, thickness_px, length_px, ns, nt)
    return int(np.count_nonzero(view.collide_flat[fi], axis=1).max()) / (ns * nt)


def object_extent_px(rect: GraspRectangle, view: ObjectView, length_px: float, reach_px: float) -> float | None:
    """Extent (px) along the opening of the object part between the plates, or None when there is none.

    The plates sweep a band ``length_px`` long (along the plates) through the
    rectangle's centre; on 5 lines across that band, 1 px samples out to
    ``reach_px`` either side of the centre find the object's pixels, and the
    extent is the run of object samples (any line; gaps up to 2 px bridged)
    holding, or nearest to, the centre.
    """
    n = int(math.ceil(reach_px))
    ns = 2 * n + 1
    u, v = rect_grid(rect.center_px, rect.opening_dir, rect.plate_dir, (-n, n), (-length_px / 2, length_px / 2), ns, 5)
    inside = (u > -0.5) & (u < view.w - 0.5) & (v > -0.5) & (v < view.h - 0.5)
    on = (view.mask_flat[view.flat_index(u, v)] & inside).reshape(ns, 5).any(axis=1)
    idx = np.flatnonzero(on)
    if not idx.size:
        return None
    j = int(idx[np.argmin(np.abs(idx - n))])
    gaps = np.flatnonzero(np.diff(idx) > 3)  # a break: more than 2 empty samples
    starts = np.concatenate([[0], gaps + 1])
    ends = np.concatenate([gaps, [idx.size - 1]])
    r = int(np.searchsorted(idx[ends], j))
    return float(idx[ends[r]] - idx[starts[r]] + 1)


def fit_gripper(
    rect: GraspRectangle,
    depth_m: float,
    view: ObjectView,
    intr: CameraIntrinsics,
    gripper: GripperSpec,
    widen: bool = True,
) -> GraspRectangle:
    """The rectangle as the gripper occupies it: the plates' real length, and the opening with clearance.

    ``height_px`` becomes ``max(Eq. 22, gripper.plate_length_m at depth_m)``. With
    ``widen`` (the ``"eq21"`` reading; ``"contacts"`` applies its clearance in
    :func:`contact_width_rule`) and
    ``gripper.clearance_m > 0`` the opening is raised to the object's extent between
    the plates (:func:`object_extent_px`) plus the clearance on each side, capped at
    the gripper's maximum opening; when that need itself exceeds the maximum, the
    width is the need and the width rule fails. See docs/decisions.md, "Rectangles
    and the geometric rules".

    Parameters
    ----------
    rect : GraspRectangle
        The rectangle of Eq. 21-22.
    depth_m : float
        The object's depth at the rectangle, metres.
    view : ObjectView
        The object, for its extent between the plates.
    intr : CameraIntrinsics
        The camera's intrinsics.
    gripper : GripperSpec
        The gripper whose plates and clearance apply.

    Returns
    -------
    GraspRectangle
        ``rect`` itself when nothing changes, else the reshaped rectangle (same centre and angle).
    """
    ppm_p = px_per_m(rect.angle_rad + math.pi / 2, depth_m, intr)
    h = max(rect.height_px, gripper.plate_length_m * ppm_p)
    w = rect.width_px
    if widen and gripper.clearance_m > 0:
        ppm_o = px_per_m(rect.angle_rad, depth_m, intr)
        max_px = gripper.max_opening_m * ppm_o
        clear_px = gripper.clearance_m * ppm_o
        ext = object_extent_px(rect, view, h, max(w, max_px) / 2 + clear_px + 2)
        if ext is not None:
            need = ext + 2 * clear_px
            w = min(max(w, need), max_px) if need <= max_px else max(w, need)
    if w == rect.width_px and h == rect.height_px:
        return rect
    return GraspRectangle(rect.center_px, rect.angle_rad, w, h)


def width_failure(need_m: float, gripper: GripperSpec, what: str = "opening") -> RuleFailure | None:
    """Rule 1 of Sect. 4.3: a ``width`` failure when ``need_m`` exceeds the gripper's maximum opening, else None."""
    if not need_m > gripper.max_opening_m:
        return None
    return RuleFailure(
        "width",
        need_m,
        gripper.max_opening_m,
        f"{what} {need_m * 1000:.1f} mm exceeds the gripper's {gripper.max_opening_m * 1000:.1f} mm",
    )


def commanded_width_px(rect: GraspRectangle, depth_m: float, intr: CameraIntrinsics, gripper: GripperSpec) -> float:
    """The opening the gripper comes down with, in pixels: the rectangle's width, capped at the maximum opening."""
    return min(rect.width_px, gripper.max_opening_m * px_per_m(rect.angle_rad, depth_m, intr))


def check_geometry(
    rect: GraspRectangle,
    depth_at: float | None,
    view: ObjectView,
    intr: CameraIntrinsics,
    gripper: GripperSpec,
    width_rule: bool = True,
) -> tuple[float, float, list[RuleFailure]]:
    """Rules 1-2 of Sect. 4.3 (width, plate collision) and the depth precondition.

    Returns (width_m, collision_fraction, failures). ``width_m`` is NaN when
    there is no depth. ``width_rule=False`` (the ``"contacts"`` reading, whose
    width rule needs S(R)'s contacts) skips rule 1 and puts the plates at the
    commanded opening (:func:`commanded_width_px`) instead of the rectangle's sides.
    """
    failures: list[RuleFailure] = []
    if depth_at is None:
        failures.append(RuleFailure("depth", 0.0, 0.0, "no valid depth on the object under the rectangle"))
        return float("nan"), float("nan"), failures
    width_m = metric_width(rect, depth_at, intr)
    fail = width_failure(width_m, gripper) if width_rule else None
    if fail is not None:
        failures.append(fail)
    ppm_open = px_per_m(rect.angle_rad, depth_at, intr)
    ppm_plate = px_per_m(rect.angle_rad + math.pi / 2, depth_at, intr)
    thickness = gripper.plate_width_m * ppm_open
    length = max(rect.height_px, gripper.plate_length_m * ppm_plate)
    opening = None if width_rule else commanded_width_px(rect, depth_at, intr, gripper)
    frac = plate_overlap(rect, view, thickness, length, opening)
    if frac > COLLISION_TOLERANCE:
        where = " at the gripper's maximum opening" if opening is not None and opening < rect.width_px else ""
        failures.append(
            RuleFailure(
                "collision",
                frac,
                COLLISION_TOLERANCE,
                f"{frac * 100:.0f}% of a plate's footprint lies on the object{where}",
            )
        )
    if view.others_flat is not None:
        between = span_overlap(rect, view, rect.width_px if opening is None else opening, length)
        if between > COLLISION_TOLERANCE:
            failures.append(
                RuleFailure(
                    "collision",
                    between,
                    COLLISION_TOLERANCE,
                    f"{between * 100:.0f}% of the span between the plates lies on another object: it would close on two",
                )
            )
    return width_m, frac, failures


def span_overlap(rect: GraspRectangle, view: ObjectView, opening_px: float, length_px: float) -> float:
    """Fraction of the span between the plates (``opening_px`` x ``length_px``, 1-px grid up to 64 x 16)
    that lies on ``view.others_flat`` (something other than the object); 0 when there is none."""
    if view.others_flat is None:
        return 0.0
    ns = min(max(2, int(math.ceil(opening_px)) + 1), 64)
    nt = min(max(2, int(math.ceil(length_px)) + 1), 16)
    c, s = math.cos(rect.angle_rad), math.sin(rect.angle_rad)
    fi = view.grid_index(
        rect.center_px, c, s, (-opening_px / 2, opening_px / 2), (-length_px / 2, length_px / 2), ns, nt
    )
    return int(np.count_nonzero(view.others_flat[fi])) / (ns * nt)


def contact_width_rule(
    rect: GraspRectangle,
    span_m: float,
    depth_m: float,
    view: ObjectView,
    intr: CameraIntrinsics,
    gripper: GripperSpec,
) -> tuple[GraspRectangle, list[RuleFailure]]:
    """Rule 1 in the ``"contacts"`` reading: the opening the object needs, from S(R)'s contacts.

    The need is ``span_m`` (the object between the contacts,
    ``quality.quality_batch(..., spans=True)``) plus
    ``gripper.clearance_m`` each side; with no span (no line found both contacts)
    it is the rectangle's width. A need above the maximum opening is a ``width``
    failure. A need above the rectangle's width widens the rectangle to it (the
    gripper must open that far), and the plates are checked again there.

    Returns
    -------
    (GraspRectangle, list of RuleFailure)
        The rectangle (``rect`` itself unless widened) and the failures this rule adds.
    """
    if span_m != span_m:
        need_m, what = metric_width(rect, depth_m, intr), "opening"
    else:
        need_m, what = span_m + 2.0 * gripper.clearance_m, "the object's span plus clearance"
    fail = width_failure(need_m, gripper, what)
    if fail is not None:
        return rect, [fail]
    need_px = need_m * px_per_m(rect.angle_rad, depth_m, intr)
    if need_px <= rect.width_px:
        return rect, []
    wide = GraspRectangle(rect.center_px, rect.angle_rad, need_px, rect.height_px)
    _, _, fails = check_geometry(wide, depth_m, view, intr, gripper, width_rule=False)
    return wide, fails
