"""GR-ConvNet (Kumra et al. 2020), the authors' Cornell model, as a baseline planner in the simulator.

The ONNX model is read from the peers folder (``$GRASP_PEERS_DIR``, default
``../shared/peers`` beside the repository) and runs in onnxruntime on one thread.
Input as the repository's live-camera code builds it (``utils/data/camera_data.py``):
the centre 224x224 crop (top = (H-224)//2, left = (W-224)//2); depth channel
``clip(d - mean(d), -1, 1)`` in metres, missing pixels 0 as a camera reports them;
colour ``rgb/255`` minus the crop's one mean over all channels; order [depth, r, g, b].
Output as ``inference/post_process.py`` and ``detect_grasps``: q, angle and width·150
blurred (sigma 2, 2, 1; :mod:`.maps`), peaks of q >= 20 px apart with q > 0.2,
strongest first. A peak becomes a rectangle in full-frame pixels (opening angle =
minus the model's, which turns counter-clockwise on screen; plate size = width/2) and
the peer's own top-down grasp (``inference/grasp_generator.py``): position = centre
pixel back-projected at its depth, approach straight down the robot's vertical as its
calibration ``T_base_camera_est`` puts it (the optical axis without one), opening =
the rectangle's width at that depth. A peak without depth is dropped, as there.
``tip_depth_m`` moves the position that far along the approach: the repository sends
its robot the surface point and leaves the fingers' depth to the robot's side.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from fuzzygrasp.client.schema import GraspInfo, Intrinsics, RectPx
from fuzzygrasp.simulator.peers.maps import gaussian_nearest, peak_local_max

__all__ = [
    "PEERS_DIR_ENV",
    "MODEL_FILE",
    "INPUT_SIZE_PX",
    "PeerError",
    "PeerUnavailable",
    "PeerInputError",
    "PeerMaps",
    "PeerPeak",
    "default_peers_dir",
    "model_path",
    "crop_origin",
    "network_input",
    "post_process",
    "detect_peaks",
    "peak_rect",
    "grasp_from_rect",
    "GRConvNet",
    "default_model",
    "plan",
]

PEERS_DIR_ENV = "GRASP_PEERS_DIR"
MODEL_FILE = "grconvnet3_cornell_ch16.onnx"
INPUT_SIZE_PX = 224
WIDTH_SCALE_PX = 150.0
Q_SIGMA_PX = 2.0
ANGLE_SIGMA_PX = 2.0
WIDTH_SIGMA_PX = 1.0
MIN_PEAK_DISTANCE_PX = 20
Q_THRESHOLD = 0.2
DEFAULT_MAX_GRASPS = 5
_OUTPUTS = ("pos", "cos", "sin", "width")
_REPO_ROOT = Path(__file__).resolve().parents[2]


class PeerError(Exception):
    """Base of the errors a learned peer raises on purpose."""


class PeerUnavailable(PeerError, RuntimeError):
    """The model file or onnxruntime is missing; the message names the setting to fix."""


class PeerInputError(PeerError, ValueError):
    """A bad argument; ``field`` names it."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def default_peers_dir() -> Path:
    """``$GRASP_PEERS_DIR`` if set, else ``../shared/peers`` relative to the repository."""
    env = os.environ.get(PEERS_DIR_ENV)
    return Path(env) if env else _REPO_ROOT.parent / "shared" / "peers"


def model_path(peers_dir: Path | str | None = None) -> Path:
    """The ONNX file in ``peers_dir`` (default :func:`default_peers_dir`); raises PeerUnavailable if absent."""
    d = Path(peers_dir) if peers_dir is not None else default_peers_dir()
    p = d / MODEL_FILE
    if not p.is_file():
        raise PeerUnavailable(
            f"{p}: GR-ConvNet model not found; set {PEERS_DIR_ENV} to the folder holding {MODEL_FILE}"
        )
    return p


def crop_origin(height: int, width: int, size: int = INPUT_SIZE_PX) -> tuple[int, int]:
    """(top, left) of the centre crop, as CameraData computes it."""
    if height < size or width < size:
        raise PeerInputError("rgb", f"the frame {width}x{height} is smaller than the network's {size}x{size} crop")
    return (height - size) // 2, (width - size) // 2


def network_input(rgb: np.ndarray, depth_m: np.ndarray, size: int = INPUT_SIZE_PX) -> tuple[np.ndarray, int, int]:
    """The network's input ``x`` (float32 [1, 4, size, size]) and the crop's (top, left) (module doc)."""
    rgb = np.asarray(rgb)
    depth = np.asarray(depth_m)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise PeerInputError("rgb", f"must be a uint8 HxWx3 colour image, got {rgb.dtype} {rgb.shape}")
    if depth.shape != rgb.shape[:2] or not np.issubdtype(depth.dtype, np.floating):
        raise PeerInputError(
            "depth_m", f"must be a float HxW map of the colour image's size, got {depth.dtype} {depth.shape}"
        )
    top, left = crop_origin(rgb.shape[0], rgb.shape[1], size)
    d = depth[top : top + size, left : left + size].astype(np.float32)
    d[~np.isfinite(d)] = 0.0
    d = np.clip(d - d.mean(), -1, 1)
    c = rgb[top : top + size, left : left + size].astype(np.float32) / 255.0
    c -= c.mean()
    x = np.concatenate([d[None], c.transpose(2, 0, 1)], axis=0)[None]
    return np.ascontiguousarray(x, dtype=np.float32), top, left


@dataclass(frozen=True, eq=False)
class PeerMaps:
    """Post-processed maps over the crop: quality, angle (the model's sense, rad), opening width (px)."""

    q: np.ndarray
    angle_rad: np.ndarray
    width_px: np.ndarray


def post_process(pos: np.ndarray, cos: np.ndarray, sin: np.ndarray, width: np.ndarray) -> PeerMaps:
    """``inference/post_process.py``: blur q and angle (sigma 2) and width·150 (sigma 1)."""
    maps = [np.squeeze(np.asarray(a, dtype=np.float64)) for a in (pos, cos, sin, width)]
    if any(m.ndim != 2 or m.shape != maps[0].shape for m in maps):
        raise PeerInputError(
            "maps", f"pos, cos, sin, width must be 2-D maps of one shape, got {[m.shape for m in maps]}"
        )
    q, c, s, w = maps
    return PeerMaps(
        q=gaussian_nearest(q, Q_SIGMA_PX),
        angle_rad=gaussian_nearest(np.arctan2(s, c) / 2.0, ANGLE_SIGMA_PX),
        width_px=gaussian_nearest(w * WIDTH_SCALE_PX, WIDTH_SIGMA_PX),
    )


@dataclass(frozen=True)
class PeerPeak:
    """One detected grasp in crop pixels, as ``detect_grasps`` returns it."""

    row: int
    col: int
    q: float
    angle_rad: float  # the model's sense: counter-clockwise on screen
    width_px: float


def detect_peaks(maps: PeerMaps, max_grasps: int = DEFAULT_MAX_GRASPS) -> list[PeerPeak]:
    """``detect_grasps``: q's peaks (min distance 20 px, q > 0.2), strongest first, at most ``max_grasps``."""
    if int(max_grasps) != max_grasps or max_grasps < 1:
        raise PeerInputError("max_grasps", f"must be an integer >= 1, got {max_grasps!r}")
    rc = peak_local_max(maps.q, MIN_PEAK_DISTANCE_PX, Q_THRESHOLD, int(max_grasps))
    return [
        PeerPeak(int(r), int(c), float(maps.q[r, c]), float(maps.angle_rad[r, c]), float(maps.width_px[r, c]))
        for r, c in rc
    ]


def peak_rect(peak: PeerPeak, top: int, left: int) -> RectPx:
    """The peak's rectangle in full-frame pixels: centre, opening angle (+u towards +v), width, plates width/2."""
    w = max(peak.width_px, 0.0)
    return RectPx(
        center_px=(float(peak.col + left), float(peak.row + top)),
        angle_rad=-peak.angle_rad,
        width_px=w,
        height_px=w / 2,
    )


def _approach_camera(T_base_camera_est: np.ndarray | None) -> np.ndarray:
    if T_base_camera_est is None:
        return np.array([0.0, 0.0, 1.0])
    T = np.asarray(T_base_camera_est, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise PeerInputError("T_base_camera_est", f"must be a finite 4x4 transform, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise PeerInputError("T_base_camera_est", "its 3x3 block is not a rotation")
    z = R.T @ np.array([0.0, 0.0, -1.0])  # the base's downward vertical, in the camera frame
    return z / np.linalg.norm(z)


def _quaternion_xyzw(R: np.ndarray) -> tuple[float, float, float, float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    w, x, y, z = (float(c) for c in (q if q[0] >= 0 else -q))
    return (x, y, z, w)


def grasp_from_rect(
    rect: RectPx,
    quality: float,
    depth_m: np.ndarray,
    intrinsics: Intrinsics,
    T_base_camera_est: np.ndarray | None = None,
    max_opening_m: float | None = None,
    tip_depth_m: float = 0.0,
) -> GraspInfo | None:
    """The peer's top-down 7-D grasp of a rectangle (module doc), camera optical frame; None without depth."""
    if not (math.isfinite(tip_depth_m) and tip_depth_m >= 0):
        raise PeerInputError("tip_depth_m", f"must be finite and >= 0 (metres), got {tip_depth_m!r}")
    u, v = rect.center_px
    iu, iv = int(round(u)), int(round(v))
    h, w = np.shape(depth_m)
    if not (0 <= iu < w and 0 <= iv < h):
        raise PeerInputError("rect", f"centre ({u}, {v}) lies outside the {w}x{h} depth map")
    d = float(depth_m[iv, iu])
    if not (math.isfinite(d) and d > 0):
        return None
    fx, fy, cx, cy = intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
    z = _approach_camera(T_base_camera_est)
    pos = np.array([d * (u - cx) / fx, d * (v - cy) / fy, d]) + tip_depth_m * z
    ca, sa = math.cos(rect.angle_rad), math.sin(rect.angle_rad)
    opening = np.array([ca / fx, sa / fy, 0.0])  # the opening's 3-D direction at a constant depth
    x = opening - float(opening @ z) * z
    if np.linalg.norm(x) < 1e-9 * np.linalg.norm(opening):  # opening along the approach: any perpendicular
        x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    width_m = d * rect.width_px * float(np.linalg.norm(opening))
    if max_opening_m is not None:
        width_m = min(width_m, float(max_opening_m))
    return GraspInfo(
        position_m=(float(pos[0]), float(pos[1]), float(pos[2])),
        quaternion_xyzw=_quaternion_xyzw(R),
        width_m=float(width_m),
        quality=float(quality),
        object_id=0,
        viable=True,
        rect=rect,
        k=1,
        component=0,
        frame_id="camera_optical",
    )


class GRConvNet:
    """The loaded model (one onnxruntime session, one thread) and the planner around it.

    ``last_timings_ms``: the last :meth:`plan`'s ``preprocess``, ``forward``,
    ``postprocess`` and ``plan`` (total) times.
    """

    def __init__(self, model: Path | str | None = None, threads: int = 1) -> None:
        if int(threads) != threads or threads < 1:
            raise PeerInputError("threads", f"must be an integer >= 1, got {threads!r}")
        try:
            import onnxruntime as ort
        except ImportError as e:
            raise PeerUnavailable(
                "onnxruntime is not installed; install the 'sim' extra (pip install onnxruntime)"
            ) from e
        self.model_path = Path(model) if model is not None else model_path()
        if not self.model_path.is_file():
            raise PeerUnavailable(f"{self.model_path}: GR-ConvNet model not found")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        self._session = ort.InferenceSession(str(self.model_path), opts, providers=["CPUExecutionProvider"])
        self._input = self._session.get_inputs()[0].name
        self.last_timings_ms: dict[str, float] = {}

    def forward(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Raw outputs ``pos``, ``cos``, ``sin``, ``width`` ([1, 1, 224, 224]) of ``x`` ([1, 4, 224, 224])."""
        x = np.asarray(x)
        if x.shape != (1, 4, INPUT_SIZE_PX, INPUT_SIZE_PX) or x.dtype != np.float32:
            raise PeerInputError(
                "x", f"must be float32 [1, 4, {INPUT_SIZE_PX}, {INPUT_SIZE_PX}], got {x.dtype} {x.shape}"
            )
        outs: list[Any] = self._session.run(list(_OUTPUTS), {self._input: x})
        return dict(zip(_OUTPUTS, outs, strict=True))

    def detect(
        self, rgb: np.ndarray, depth_m: np.ndarray, max_grasps: int = DEFAULT_MAX_GRASPS
    ) -> list[tuple[RectPx, float]]:
        """Ranked (rectangle in full-frame pixels, q) of a frame; ``depth_m`` feeds only the network."""
        t0 = time.perf_counter()
        x, top, left = network_input(rgb, depth_m)
        t1 = time.perf_counter()
        out = self.forward(x)
        t2 = time.perf_counter()
        peaks = detect_peaks(post_process(out["pos"], out["cos"], out["sin"], out["width"]), max_grasps)
        t3 = time.perf_counter()
        self.last_timings_ms = {
            "preprocess": (t1 - t0) * 1e3,
            "forward": (t2 - t1) * 1e3,
            "postprocess": (t3 - t2) * 1e3,
        }
        return [(peak_rect(p, top, left), p.q) for p in peaks]

    def plan(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        intrinsics: Intrinsics,
        T_base_camera_est: np.ndarray | None = None,
        max_grasps: int = DEFAULT_MAX_GRASPS,
        max_opening_m: float | None = None,
        tip_depth_m: float = 0.0,
    ) -> list[GraspInfo]:
        """Ranked 7-D grasps (camera optical frame) of one RGB-D frame (z-depth, metres, 0 = missing)."""
        t0 = time.perf_counter()
        rgb = np.asarray(rgb)
        if rgb.ndim >= 2 and (intrinsics.width, intrinsics.height) != (rgb.shape[1], rgb.shape[0]):
            raise PeerInputError(
                "intrinsics",
                f"size {intrinsics.width}x{intrinsics.height} differs from the frame's {rgb.shape[1]}x{rgb.shape[0]}",
            )
        depth = np.asarray(depth_m)
        grasps = []
        for rect, q in self.detect(rgb, depth, max_grasps):
            g = grasp_from_rect(rect, q, depth, intrinsics, T_base_camera_est, max_opening_m, tip_depth_m)
            if g is not None:
                grasps.append(g)
        self.last_timings_ms["plan"] = (time.perf_counter() - t0) * 1e3
        return grasps


_LOADED: dict[Path, GRConvNet] = {}


def default_model() -> GRConvNet:
    """The model of :func:`model_path`, loaded once per process (per resolved path)."""
    p = model_path().resolve()
    net = _LOADED.get(p)
    if net is None:
        net = _LOADED[p] = GRConvNet(p)
    return net


def plan(
    rgb: np.ndarray,
    depth_m: np.ndarray,
    intrinsics: Intrinsics,
    T_base_camera_est: np.ndarray | None = None,
    **options: Any,
) -> list[GraspInfo]:
    """``default_model().plan(...)``; ``options``: ``max_grasps``, ``max_opening_m``, ``tip_depth_m``."""
    return default_model().plan(rgb, depth_m, intrinsics, T_base_camera_est, **options)
