"""Boundary types of the planner: inputs, parameters and results.

Every type is a frozen dataclass validated on construction; a bad value raises
:class:`PlannerInputError` naming the offending field and how to fix it.

Frames and units (stated once, used everywhere):

* Pixel coordinates are ``(u, v)`` = (column, row), in pixels, origin at the
  top-left pixel centre. Names ending in ``_px`` are pixels.
* The camera optical frame is x right, y down, z forward (ROS REP-103).
  Names ending in ``_m`` are metres.
* Quaternions are ``(x, y, z, w)``.
* Image angles (``angle_rad``) are measured from the image +u axis towards
  +v (clockwise on screen), the direction of the gripper's *opening*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

__all__ = [
    "PlannerError",
    "PlannerInputError",
    "CameraIntrinsics",
    "RGBDFrame",
    "GripperSpec",
    "PlannerParams",
    "GraspRectangle",
    "RuleFailure",
    "Candidate",
    "Grasp",
    "PlanResult",
    "FitTrace",
    "ObjectTrace",
]


class PlannerError(Exception):
    """Base of every error the planner raises on purpose."""


class PlannerInputError(PlannerError, ValueError):
    """An input is unusable. ``field`` names it; the message says the fix."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def _finite_positive(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise PlannerInputError(name, f"must be a number, got {type(value).__name__}")
    if not math.isfinite(value) or value <= 0:
        raise PlannerInputError(name, f"must be finite and > 0, got {value!r}")


def _finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise PlannerInputError(name, f"must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise PlannerInputError(name, f"must be finite, got {value!r}")


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the colour/depth camera (depth is registered to colour).

    ``fx, fy`` focal lengths in pixels, ``cx, cy`` principal point in pixels,
    ``width, height`` the image size in pixels. There is no default: a planner
    fed wrong intrinsics gives wrong metric widths, so the caller must say.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        _finite_positive("intrinsics.fx", self.fx)
        _finite_positive("intrinsics.fy", self.fy)
        _finite("intrinsics.cx", self.cx)
        _finite("intrinsics.cy", self.cy)
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v <= 0 or v > 16384:
                raise PlannerInputError(f"intrinsics.{name}", f"must be an integer in 1..16384, got {v!r}")
        if not (-self.width <= self.cx <= 2 * self.width):
            raise PlannerInputError(
                "intrinsics.cx", f"{self.cx} is far outside the image width {self.width}; pass cx in pixels"
            )
        if not (-self.height <= self.cy <= 2 * self.height):
            raise PlannerInputError(
                "intrinsics.cy", f"{self.cy} is far outside the image height {self.height}; pass cy in pixels"
            )
        if self.fx > 100 * max(self.width, self.height) or self.fy > 100 * max(self.width, self.height):
            raise PlannerInputError(
                "intrinsics.fx",
                f"focal length {self.fx}/{self.fy} px is absurd for a {self.width}x{self.height} image; pass it in pixels",
            )

    def as_matrix(self) -> np.ndarray:
        """The 3×3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One registered RGB-D frame.

    ``rgb``: H×W×3 uint8, RGB order. ``depth_m``: H×W float32, z-depth in metres
    along the optical axis; invalid pixels are 0 or NaN.
    """

    rgb: np.ndarray
    depth_m: np.ndarray

    def __post_init__(self) -> None:
        rgb, depth = self.rgb, self.depth_m
        if not isinstance(rgb, np.ndarray):
            raise PlannerInputError("rgb", f"must be a numpy array, got {type(rgb).__name__}")
        if not isinstance(depth, np.ndarray):
            raise PlannerInputError("depth_m", f"must be a numpy array, got {type(depth).__name__}")
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise PlannerInputError("rgb", f"must be H×W×3, got shape {rgb.shape}")
        if rgb.dtype != np.uint8:
            raise PlannerInputError("rgb", f"must be uint8, got {rgb.dtype}; scale to 0..255 and cast")
        if depth.ndim != 2:
            raise PlannerInputError("depth_m", f"must be H×W, got shape {depth.shape}")
        if depth.dtype not in (np.float32, np.float64):
            raise PlannerInputError(
                "depth_m", f"must be float32 metres, got {depth.dtype}; convert millimetres with depth * 0.001"
            )
        if depth.shape != rgb.shape[:2]:
            raise PlannerInputError(
                "depth_m", f"shape {depth.shape} differs from rgb {rgb.shape[:2]}; register depth to colour first"
            )
        if rgb.shape[0] < 8 or rgb.shape[1] < 8:
            raise PlannerInputError("rgb", f"image {rgb.shape[1]}×{rgb.shape[0]} is too small (min 8×8)")
        if depth.dtype != np.float32:
            object.__setattr__(self, "depth_m", depth.astype(np.float32))

    @property
    def height(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width(self) -> int:
        return int(self.rgb.shape[1])

    def valid_depth(self) -> np.ndarray:
        """Boolean mask of pixels with usable depth (finite and > 0)."""
        d = self.depth_m
        return np.isfinite(d) & (d > 0)

    def check_matches(self, intrinsics: CameraIntrinsics, name: str = "frame") -> None:
        if (intrinsics.width, intrinsics.height) != (self.width, self.height):
            raise PlannerInputError(
                "intrinsics",
                f"intrinsics are for {intrinsics.width}×{intrinsics.height} but {name} is {self.width}×{self.height}",
            )


@dataclass(frozen=True)
class GripperSpec:
    """A parallel gripper; every length in metres.

    Parameters
    ----------
    max_opening_m : float, default 0.085
        The largest distance between the plates.
    plate_width_m : float, default 0.012
        A plate's extent along the closing line seen from above (its thickness in
        the image), for the collision rule.
    plate_length_m : float, default 0.02
        A plate's extent across the closing line.
    finger_depth_m : float, default 0.04
        How far the fingers reach below an object's top when the gripper comes
        down along the support's normal: only that part of an object can be
        gripped or hit by a plate. Used when segmentation gives heights above the
        support (``Segmentation.height_m``).
    clearance_m : float, default 0.0
        Free space wanted between each plate and the object as the gripper comes
        down: the opening is at least the object's extent between the plates plus
        twice this, and an object for which that exceeds ``max_opening_m`` is too
        wide (``PlannerParams.width_rule``: ``"contacts"`` measures the extent
        between S(R)'s contacts; ``"eq21"`` widens the rectangle to it, and 0 keeps
        Eq. 21's width and rule).
    finger_length_m : float, default 0.0539
        How far the finger tips reach below the palm along the approach. The palm
        comes down to this height above the tips (at least ``finger_depth_m``:
        fingers that reach deeper below a top are that long).
    palm_width_m : float, default 0.1
        The palm's extent along the closing line, centred on the grasp, seen along
        the approach (0: no palm check).
    palm_length_m : float, default 0.066
        The palm's extent across the closing line, centred on the grasp (0: no
        palm check).
    min_opening_m : float, default 0.0
        The smallest gap the plates close to: a grasp whose held part is
        thinner than this is not held (0: unknown, no check).

    Notes
    -----
    The defaults are a Baxter's Rethink electric gripper with its wide fingers; the
    palm is that gripper's base in the simulator's model (robosuite's
    ``rethink_gripper.xml``). See docs/decisions.md, "Planner types".
    """

    max_opening_m: float = 0.085
    plate_width_m: float = 0.012
    plate_length_m: float = 0.02
    finger_depth_m: float = 0.04
    clearance_m: float = 0.0
    finger_length_m: float = 0.0539
    palm_width_m: float = 0.1
    palm_length_m: float = 0.066
    min_opening_m: float = 0.0

    def __post_init__(self) -> None:
        _finite_positive("gripper.max_opening_m", self.max_opening_m)
        _finite_positive("gripper.plate_width_m", self.plate_width_m)
        _finite_positive("gripper.plate_length_m", self.plate_length_m)
        _finite_positive("gripper.finger_depth_m", self.finger_depth_m)
        _finite("gripper.clearance_m", self.clearance_m)
        _finite_positive("gripper.finger_length_m", self.finger_length_m)
        for name in ("palm_width_m", "palm_length_m"):
            v = getattr(self, name)
            _finite(f"gripper.{name}", v)
            if not 0.0 <= v <= 2.0:
                raise PlannerInputError(f"gripper.{name}", f"must be in 0 .. 2 (metres; 0 = no palm), got {v}")
        if not 0.0 <= self.clearance_m <= 0.5 * self.max_opening_m:
            raise PlannerInputError(
                "gripper.clearance_m", f"must be in 0 .. max_opening_m / 2 (metres), got {self.clearance_m}"
            )
        if self.max_opening_m > 2.0:
            raise PlannerInputError("gripper.max_opening_m", f"{self.max_opening_m} m is not a gripper; pass metres")
        _finite("gripper.min_opening_m", self.min_opening_m)
        if not 0.0 <= self.min_opening_m < self.max_opening_m:
            raise PlannerInputError(
                "gripper.min_opening_m",
                f"must be in 0 .. max_opening_m (metres, 0 = unknown), got {self.min_opening_m}",
            )

    @property
    def palm_reach_m(self) -> float:
        """How far the palm stays above the finger tips along the approach (class doc)."""
        return max(self.finger_length_m, self.finger_depth_m)

    @property
    def has_palm(self) -> bool:
        """Whether a palm footprint is given (both sizes > 0)."""
        return self.palm_width_m > 0 and self.palm_length_m > 0


EMVariant = Literal["fuzzy", "standard"]
WidthRule = Literal["contacts", "eq21"]


@dataclass(frozen=True)
class PlannerParams:
    """Parameters of the method, with the paper's defaults; equal inputs give equal outputs.

    Parameters
    ----------
    weight_color, weight_depth : float, default 0.6, 0.4
        ω of Eq. 3: the weight of each colour channel and of depth.
    seg_threshold : float, default 0.12
        s of Eq. 3, on the weighted distance (colour in [0, 1], depth difference
        in units of ``depth_scale_m``, clipped to 1).
    depth_scale_m : float, default 0.02
        The depth difference that counts as 1 in Eq. 3.
    width_factor : float, default 2.5
        f of Eq. 21.
    height_ratio : float, default 0.5
        Eq. 22: rectangle height over width.
    n_pairs : int, default 100
        N of Eq. 24, the lines S(R) averages over.
    quality_threshold : float, default 0.7
        s of Eq. 25: a proper rectangle has S(R) above it.
    fuzziness : float, default 2.0
        m of fuzzy EM, in (1, 10].
    k_max : int, default 6
        The largest K tried.
    em_variant : {"fuzzy", "standard"}, default "fuzzy"
        The EM of K >= 2: the paper's fuzzy EM or standard EM.
    n_points : int, default 400
        Object pixels sampled for the fit.
    em_max_iters : int, default 200
        EM iterations at most, per fit.
    em_tol : float, default 1e-4
        Stop when the mean log-likelihood changes by less.
    min_object_px : int, default 80
        Smaller segments are not objects.
    max_objects : int, default 8
        At most this many objects are planned, the largest first.
    seed : int, default 0
        Every random draw is seeded from it.
    score_all_candidates : bool, default False
        Also compute S(R) of rectangles that already broke the width or collision
        rule (by default their ``quality`` is NaN and only the rules they broke are
        listed; it saves time).
    width_rule : {"contacts", "eq21"}, default "contacts"
        Rule 1 of Sect. 4.3: ``"contacts"`` (beyond the paper) compares the opening
        the object needs between the contacts S(R) finds, plus the gripper's
        clearance, with the maximum opening; ``"eq21"`` compares the rectangle's
        width (the paper's reading). The rectangle is Eq. 21's in both.
    split_touching : bool, default True
        Cut each object of the background or single-frame path into the touching
        objects it holds (height jumps; ``segment.split``). A given mask is never split.
    turned_rectangles : bool, default True
        When no K gives a proper rectangle and something else stands within the
        gripper's reach of the object, try each fit's rectangles again turned
        by ``rectangles.TURNS_RAD`` (beyond the paper; ``width_rule="contacts"`` only;
        see ``pipeline``).
    """

    weight_color: float = 0.6
    weight_depth: float = 0.4
    seg_threshold: float = 0.12
    depth_scale_m: float = 0.02
    width_factor: float = 2.5
    height_ratio: float = 0.5
    n_pairs: int = 100
    quality_threshold: float = 0.7
    fuzziness: float = 2.0
    k_max: int = 6
    em_variant: EMVariant = "fuzzy"
    n_points: int = 400
    em_max_iters: int = 200
    em_tol: float = 1e-4
    min_object_px: int = 80
    max_objects: int = 8
    seed: int = 0
    score_all_candidates: bool = False
    width_rule: WidthRule = "contacts"
    split_touching: bool = True
    turned_rectangles: bool = True

    def __post_init__(self) -> None:
        for name in ("weight_color", "weight_depth"):
            v = getattr(self, name)
            _finite(f"params.{name}", v)
            if v < 0:
                raise PlannerInputError(f"params.{name}", f"must be ≥ 0, got {v}")
        if self.weight_color == 0 and self.weight_depth == 0:
            raise PlannerInputError("params.weight_color", "colour and depth weights cannot both be 0")
        for name in ("seg_threshold", "depth_scale_m", "width_factor", "height_ratio"):
            _finite_positive(f"params.{name}", getattr(self, name))
        _finite("params.quality_threshold", self.quality_threshold)
        if not (-1.0 <= self.quality_threshold <= 1.0):
            raise PlannerInputError("params.quality_threshold", f"S(R) lies in [-1, 1]; got {self.quality_threshold}")
        _finite("params.fuzziness", self.fuzziness)
        if self.fuzziness <= 1.0 or self.fuzziness > 10.0:
            raise PlannerInputError("params.fuzziness", f"m must be in (1, 10], got {self.fuzziness}")
        if self.em_variant not in ("fuzzy", "standard"):
            raise PlannerInputError("params.em_variant", f"must be 'fuzzy' or 'standard', got {self.em_variant!r}")
        if self.width_rule not in ("contacts", "eq21"):
            raise PlannerInputError("params.width_rule", f"must be 'contacts' or 'eq21', got {self.width_rule!r}")
        _finite_positive("params.em_tol", self.em_tol)
        for name in ("split_touching", "turned_rectangles"):
            if not isinstance(getattr(self, name), bool):
                raise PlannerInputError(f"params.{name}", f"must be True or False, got {getattr(self, name)!r}")
        if not isinstance(self.score_all_candidates, bool):
            raise PlannerInputError(
                "params.score_all_candidates", f"must be True or False, got {self.score_all_candidates!r}"
            )
        for name, lo, hi in (
            ("n_pairs", 1, 100_000),
            ("k_max", 1, 32),
            ("n_points", 10, 1_000_000),
            ("em_max_iters", 1, 100_000),
            ("min_object_px", 1, 10_000_000),
            ("max_objects", 1, 256),
            ("seed", 0, 2**63 - 1),
        ):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or not (lo <= v <= hi):
                raise PlannerInputError(f"params.{name}", f"must be an integer in {lo}..{hi}, got {v!r}")


@dataclass(frozen=True)
class GraspRectangle:
    """A grasping rectangle in the image (Eq. 21–22).

    ``center_px`` (u, v); ``angle_rad`` the direction of the opening (the
    rectangle's *width*), from +u towards +v, normalised to [-π/2, π/2);
    ``width_px`` along the opening, ``height_px`` along the plates.
    """

    center_px: tuple[float, float]
    angle_rad: float
    width_px: float
    height_px: float

    def __post_init__(self) -> None:
        _finite("rect.center_px[0]", self.center_px[0])
        _finite("rect.center_px[1]", self.center_px[1])
        _finite("rect.angle_rad", self.angle_rad)
        _finite_positive("rect.width_px", self.width_px)
        _finite_positive("rect.height_px", self.height_px)
        a = (self.angle_rad + math.pi / 2) % math.pi - math.pi / 2
        object.__setattr__(self, "angle_rad", float(a))
        object.__setattr__(self, "center_px", (float(self.center_px[0]), float(self.center_px[1])))

    @property
    def opening_dir(self) -> np.ndarray:
        """Unit vector (du, dv) along the opening (width)."""
        return np.array([math.cos(self.angle_rad), math.sin(self.angle_rad)])

    @property
    def plate_dir(self) -> np.ndarray:
        """Unit vector (du, dv) along the plates (height)."""
        return np.array([-math.sin(self.angle_rad), math.cos(self.angle_rad)])

    def corners_px(self) -> np.ndarray:
        """4×2 corners (u, v) in the Cornell order: p0→p1 along the opening, p1→p2 along the plates."""
        c = np.asarray(self.center_px)
        a = self.opening_dir * self.width_px / 2
        b = self.plate_dir * self.height_px / 2
        return np.array([c - a - b, c + a - b, c + a + b, c - a + b])


RuleName = Literal["width", "collision", "quality", "depth"]


@dataclass(frozen=True)
class RuleFailure:
    """One rule of Sect. 4.3 a candidate broke, and by how much.

    ``rule``: ``width`` (opening wider than the gripper; value and limit in m),
    ``collision`` (a plate's footprint on an object, this one or another; value =
    the larger plate's overlapping fraction), ``quality`` (S(R) not above the
    threshold), ``depth`` (no valid depth to place it in 3-D).
    """

    rule: RuleName
    value: float
    limit: float
    message: str


@dataclass(frozen=True)
class Candidate:
    """A rectangle from one Gaussian component of one fit."""

    rect: GraspRectangle
    quality: float
    k: int
    component: int
    object_id: int
    width_m: float
    failures: tuple[RuleFailure, ...] = ()

    @property
    def proper(self) -> bool:
        return not self.failures


@dataclass(frozen=True)
class Grasp:
    """A 7-D parallel-gripper grasp in the camera optical frame.

    ``position_m``: the point between the plates' centres (x, y, z), m.
    ``quaternion_xyzw``: the gripper orientation. Gripper axes, as columns of
    its rotation matrix: x = opening direction (plate to plate), y = along
    the plates, z = approach (pointing into the object, from the surface normal).
    ``width_m``: the opening to command, the rectangle's width capped at the
    gripper's maximum opening. ``viable``: False when the candidate broke a rule
    (see ``candidate.failures``).
    """

    position_m: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]
    width_m: float
    quality: float
    object_id: int
    viable: bool
    candidate: Candidate


@dataclass(frozen=True, eq=False)
class FitTrace:
    """One mixture fit of one object at one K (for the overlay and diagnostics).

    ``weights`` (K,), ``means_px`` (K, 2) as (u, v), ``covariances_px2``
    (K, 2, 2); ``variant`` ``"closed_form"`` | ``"standard"`` | ``"fuzzy"``;
    ``iterations`` EM iterations (0 for the closed form); ``converged``.
    """

    k: int
    weights: np.ndarray
    means_px: np.ndarray
    covariances_px2: np.ndarray
    variant: str
    iterations: int
    converged: bool


@dataclass(frozen=True, eq=False)
class ObjectTrace:
    """What the planner did for one object: its sampled points (n, 2) (u, v) and every fit tried."""

    object_id: int
    points_px: np.ndarray
    fits: tuple[FitTrace, ...]
    k_chosen: int | None
    touches_border: bool = False


@dataclass(frozen=True)
class PlanResult:
    """The planner's whole answer.

    ``grasps``: ranked, viable ones first by S(R) descending, then the
    non-viable ones by S(R). ``candidates``: every candidate of every K tried,
    of every object. ``k_chosen``: object id → K where a proper rectangle was
    found (absent when none). ``em_iterations``: object id → {K: iterations}.
    ``timings_ms``: stage name → milliseconds. ``message``: why the result is
    empty or has no viable grasp ("" when all is well).
    ``objects``: per object, the sampled points and every fit tried (the
    overlay draws them). ``segmentation_method``: ``"background"`` |
    ``"plane"`` | ``"mask"`` (from segmentation).
    """

    grasps: tuple[Grasp, ...]
    candidates: tuple[Candidate, ...]
    k_chosen: dict[int, int]
    em_iterations: dict[int, dict[int, int]]
    timings_ms: dict[str, float]
    n_objects: int
    message: str = ""
    object_masks: tuple[np.ndarray, ...] = field(default=(), repr=False, compare=False)
    objects: tuple[ObjectTrace, ...] = field(default=(), repr=False, compare=False)
    segmentation_method: str = ""

    @property
    def viable(self) -> bool:
        return any(g.viable for g in self.grasps)

    @property
    def best(self) -> Grasp | None:
        return self.grasps[0] if self.grasps else None
