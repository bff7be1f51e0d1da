"""Wire schema (:mod:`fuzzygrasp.client.schema`) <-> planner types (:mod:`fuzzygrasp.service.planner.types`).

Decided here: raw encodings become zero-copy views where they can (``rgb8``,
``32FC1``), ``16UC1`` and 16-bit PNG/TIFF depth is scaled by the request's
``depth_scale_m``; a PNG/TIFF must declare, in its header, the size the request
states, and a request's images decode to at most
:data:`~fuzzygrasp.service.request.limits.MAX_DECODED_BYTES`, both checked before
decoding; the planner work a request asks for is bounded
(:func:`~fuzzygrasp.service.request.limits.check_work`). Errors map to
``bad_request`` (the body or its content type), ``invalid_field`` (naming the
field) or ``internal`` (logged; the client sees only the request id), and no
message repeats input. See docs/decisions.md, "Request conversion".
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import (
    RAW_ENCODINGS,
    SCHEMA_VERSION,
    CandidateInfo,
    DiagnosticsInfo,
    DiagnosticsOptions,
    ErrorInfo,
    GaussianInfo,
    GraspInfo,
    Image,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
    describe,
)
from fuzzygrasp.client.schema import GripperSpec as WireGripper
from fuzzygrasp.service.planner.types import (
    CameraIntrinsics,
    GripperSpec,
    PlannerInputError,
    PlannerParams,
    PlanResult,
    RGBDFrame,
)
from fuzzygrasp.service.request import limits
from fuzzygrasp.service.request.imageheader import HeaderError, declared_size

__all__ = [
    "PlannerInputs",
    "ServiceError",
    "decode_image_rgb",
    "decode_image_depth",
    "depth16_to_metres",
    "decode_image_mask",
    "params_from_overrides",
    "request_to_planner",
    "result_to_response",
    "diagnostics_info",
    "labels_png",
    "error_from_exception",
    "HTTP_STATUS",
]

log = logging.getLogger("service.convert")

HTTP_STATUS = {
    "bad_request": 400,
    "invalid_field": 422,
    "too_large": 413,
    "unauthorized": 401,
    "deadline_exceeded": 408,  # the request's own deadline_ms passed (504 when the service's limit fires)
    "unavailable": 503,
    "internal": 500,
}

_PARAM_FIELDS = {f.name: f for f in dataclasses.fields(PlannerParams)}
_PARAM_DEFAULTS = PlannerParams()
_WHOLE_BODY_FIELDS = {"body", "content_type", None, ""}


class ServiceError(Exception):
    """An error the service decides on itself (too large, deadline, unavailable...)."""

    def __init__(self, code: str, message: str, field: str | None = None) -> None:
        super().__init__(f"{code}: {message}")
        self.info = ErrorInfo(code, message, field)


@dataclass(frozen=True, eq=False)
class PlannerInputs:
    """Everything :func:`fuzzygrasp.service.planner.plan` takes, converted from one request."""

    frame: RGBDFrame
    intrinsics: CameraIntrinsics
    gripper: GripperSpec
    params: PlannerParams
    background: RGBDFrame | None
    mask: np.ndarray | None

    def as_kwargs(self) -> dict[str, Any]:
        return {
            "frame": self.frame,
            "intrinsics": self.intrinsics,
            "gripper": self.gripper,
            "params": self.params,
            "background": self.background,
            "mask": self.mask,
        }


# ---------------------------------------------------------------- images
_IMAGE_FIELDS = ("rgb", "depth", "background_rgb", "background_depth", "mask")


def check_decoded_size(req: PlanRequest, max_bytes: int = limits.MAX_DECODED_BYTES) -> None:
    """Refuse, before decoding anything, a request whose images would decode to over ``max_bytes``.

    A PNG/TIFF must declare the size its image says (read from its header); raw
    buffers count as their length (the schema has checked it).
    """
    total = 0
    for path in _IMAGE_FIELDS:
        img: Image | None = getattr(req, path)
        if img is None:
            continue
        if img.encoding in RAW_ENCODINGS:
            total += len(img.data)
            continue
        try:
            size = declared_size(img.encoding, img.data)
        except HeaderError as e:
            raise SchemaError(f"{path}.data", f"{e}; send a valid .{img.encoding} file") from None
        if (size.width, size.height) != (img.width, img.height):
            raise SchemaError(
                path,
                f"the {img.encoding} header says {size.width}x{size.height} but the image says "
                f"{img.width}x{img.height}",
            )
        total += size.decoded_bytes
    if total > max_bytes:
        raise SchemaError("body", f"the images decode to {total} bytes; the limit is {max_bytes}")


def _imdecode(path: str, img: Image) -> np.ndarray:
    import cv2

    buf = np.frombuffer(img.data, dtype=np.uint8)
    try:
        arr = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    except cv2.error:
        arr = None
    if arr is None:
        raise SchemaError(
            f"{path}.data", f"could not decode the {img.encoding} bytes; send a valid .{img.encoding} file"
        )
    if arr.shape[:2] != (img.height, img.width):
        raise SchemaError(
            path,
            f"the {img.encoding} decodes to {arr.shape[1]}x{arr.shape[0]} but the image says {img.width}x{img.height}",
        )
    return arr


def decode_image_rgb(path: str, img: Image) -> np.ndarray:
    """H×W×3 uint8 RGB from rgb8 / bgr8 / png / tiff."""
    if img.encoding == "rgb8":
        return img.to_array()
    if img.encoding == "bgr8":
        return np.ascontiguousarray(img.to_array()[:, :, ::-1])
    if img.encoding in ("png", "tiff"):
        import cv2

        arr = _imdecode(path, img)
        if arr.dtype != np.uint8:
            raise SchemaError(
                f"{path}.data", f"colour {img.encoding} must be 8-bit, got {arr.dtype}; save it as 8-bit RGB"
            )
        if arr.ndim == 2:
            return cv2.cvtColor(arr, cv2.COLOR_GRAY2RGB)
        if arr.shape[2] == 3:
            return cv2.cvtColor(arr, cv2.COLOR_BGR2RGB)
        if arr.shape[2] == 4:
            return cv2.cvtColor(arr, cv2.COLOR_BGRA2RGB)
        raise SchemaError(f"{path}.data", f"colour {img.encoding} has {arr.shape[2]} channels; send 1, 3 or 4")
    raise SchemaError(f"{path}.encoding", f"{img.encoding} is not a colour encoding; use rgb8, bgr8, png or tiff")


def depth16_to_metres(a: np.ndarray, depth_scale_m: float) -> np.ndarray:
    """uint16 × ``depth_scale_m`` as float32: the same numbers as ``a.astype(float32) * float32(scale)``.

    One OpenCV pass instead of numpy's buffered cast-and-multiply. Exact: a
    uint16 and the float32 scale are exact in float32, and OpenCV rounds their
    product once, as IEEE float32 multiplication does (a test compares every
    uint16 value). Scales so small that a product could be subnormal (< 1e-30,
    OpenCV may flush those to zero) take numpy's path.
    """
    s = np.float32(depth_scale_m)
    if s >= 1e-30 and a.ndim == 2 and a.dtype.isnative:
        import cv2

        out = cv2.multiply(a, 1.0, scale=float(s), dtype=cv2.CV_32F)
        if out.shape == a.shape:
            return out
    return np.multiply(a, s, dtype=np.float32)


def decode_image_depth(path: str, img: Image, depth_scale_m: float) -> np.ndarray:
    """H×W float32 metres from 32FC1 / 16UC1 (× depth_scale_m) / png / tiff."""
    if img.encoding == "32FC1":
        return img.to_array()
    if img.encoding == "16UC1":
        return depth16_to_metres(img.to_array(), depth_scale_m)
    if img.encoding in ("png", "tiff"):
        arr = _imdecode(path, img)
        if arr.ndim != 2:
            raise SchemaError(f"{path}.data", f"depth {img.encoding} must have one channel, got {arr.shape[2]}")
        if arr.dtype == np.uint16:
            return arr.astype(np.float32) * np.float32(depth_scale_m)
        if arr.dtype == np.float32:
            return arr
        raise SchemaError(
            f"{path}.data",
            f"depth {img.encoding} must be 16-bit (units of depth_scale_m) or float32 metres, got {arr.dtype}",
        )
    raise SchemaError(f"{path}.encoding", f"{img.encoding} is not a depth encoding; use 32FC1, 16UC1, png or tiff")


def decode_image_mask(path: str, img: Image) -> np.ndarray:
    """H×W bool (non-zero = object) from mono8 / png / tiff."""
    if img.encoding == "mono8":
        return img.to_array() != 0
    if img.encoding in ("png", "tiff"):
        arr = _imdecode(path, img)
        return (arr != 0) if arr.ndim == 2 else (arr != 0).any(axis=2)
    raise SchemaError(f"{path}.encoding", f"{img.encoding} is not a mask encoding; use mono8, png or tiff")


# ---------------------------------------------------------------- params
def params_from_overrides(overrides: dict[str, Any], work_budget: float = 1.0) -> PlannerParams:
    """PlannerParams with ``overrides`` applied; unknown names, wrong types and work past the budget
    (:func:`~fuzzygrasp.service.request.limits.check_work`, its totals scaled by ``work_budget``) raise
    PlannerInputError. An integral float (``4.0``) is accepted for an integer parameter."""
    if not overrides:
        return _PARAM_DEFAULTS
    kw: dict[str, Any] = {}
    for name, value in overrides.items():
        f = _PARAM_FIELDS.get(name)
        if f is None:
            raise PlannerInputError(
                f"params.{name}", f"unknown planner parameter; known: {', '.join(sorted(_PARAM_FIELDS))}"
            )
        default = getattr(_PARAM_DEFAULTS, name)
        if isinstance(default, bool):  # pragma: no cover - no bool params today
            raise PlannerInputError(f"params.{name}", "boolean parameters are not supported over the wire")
        if isinstance(default, int):
            if isinstance(value, float) and math.isfinite(value) and value.is_integer():
                value = int(value)
            if not isinstance(value, int):
                raise PlannerInputError(f"params.{name}", f"must be an integer, got {describe(value)}")
        elif isinstance(default, float):
            if isinstance(value, int):
                value = float(value)
            if not isinstance(value, float):
                raise PlannerInputError(f"params.{name}", f"must be a number, got {describe(value)}")
        elif isinstance(default, str) and not isinstance(value, str):
            raise PlannerInputError(f"params.{name}", f"must be a string, got {describe(value)}")
        kw[name] = value
    p = dataclasses.replace(_PARAM_DEFAULTS, **kw)
    limits.check_work(p, work_budget)
    return p


# ---------------------------------------------------------------- request
def _gripper(g: WireGripper | None) -> GripperSpec:
    if g is None:
        return GripperSpec()
    return GripperSpec(
        max_opening_m=g.max_opening_m,
        plate_width_m=g.plate_width_m,
        plate_length_m=g.plate_length_m,
        finger_depth_m=g.finger_depth_m,
        clearance_m=g.clearance_m,
        finger_length_m=g.finger_length_m,
        palm_width_m=g.palm_width_m,
        palm_length_m=g.palm_length_m,
        min_opening_m=g.min_opening_m,
    )


def request_to_planner(req: PlanRequest, work_budget: float = 1.0) -> PlannerInputs:
    """Decode the images of ``req`` and build the planner's inputs (raises SchemaError / PlannerInputError).

    Cheap checks first: the parameters and their work, then the images' declared sizes, then decoding.
    """
    params = params_from_overrides(dict(req.params), work_budget)
    check_decoded_size(req)
    i = req.intrinsics
    intr = CameraIntrinsics(fx=i.fx, fy=i.fy, cx=i.cx, cy=i.cy, width=i.width, height=i.height)
    rgb = decode_image_rgb("rgb", req.rgb)
    depth = decode_image_depth("depth", req.depth, req.depth_scale_m)
    frame = RGBDFrame(rgb=rgb, depth_m=depth)
    frame.check_matches(intr, "rgb")
    background = None
    if req.background_rgb is not None and req.background_depth is not None:
        background = RGBDFrame(
            rgb=decode_image_rgb("background_rgb", req.background_rgb),
            depth_m=decode_image_depth("background_depth", req.background_depth, req.depth_scale_m),
        )
        background.check_matches(intr, "background_rgb")
    mask = decode_image_mask("mask", req.mask) if req.mask is not None else None
    if mask is not None and not mask.any():
        raise PlannerInputError(
            "mask", "has no object pixel (all zero); send non-zero where the objects are, or no mask"
        )
    return PlannerInputs(
        frame=frame,
        intrinsics=intr,
        gripper=_gripper(req.gripper),
        params=params,
        background=background,
        mask=mask,
    )


# ---------------------------------------------------------------- response
def _vec3(v: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, z = v
    return float(x), float(y), float(z)


def _quat(q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    x, y, z, w = q
    return float(x), float(y), float(z), float(w)


def _rect(r: Any) -> RectPx:
    return RectPx(
        center_px=tuple(r.center_px),
        angle_rad=float(r.angle_rad),
        width_px=float(r.width_px),
        height_px=float(r.height_px),
    )


def labels_png(masks: tuple[np.ndarray, ...]) -> Image | None:
    """The objects' masks as one mono8 PNG (0 = no object, i = object i; a later object wins an overlap)."""
    if not masks:
        return None
    import cv2

    height, width = (int(n) for n in masks[0].shape[:2])
    lab = np.zeros((height, width), np.uint8)
    for i, m in enumerate(masks, start=1):
        lab[m] = min(i, 255)
    ok, buf = cv2.imencode(".png", lab)
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise RuntimeError("OpenCV could not encode the labels as PNG")
    return Image("png", width, height, buf.tobytes())


def diagnostics_info(result: PlanResult, opts: DiagnosticsOptions) -> DiagnosticsInfo:
    """What the planner saw, as far as ``opts`` asks: the labels image and every fit's components."""
    gaussians: tuple[GaussianInfo, ...] = ()
    if opts.gaussians:
        gaussians = tuple(
            GaussianInfo(
                object_id=int(ob.object_id),
                k=int(fit.k),
                component=i,
                weight=max(0.0, float(fit.weights[i])),
                mean_px=(float(fit.means_px[i][0]), float(fit.means_px[i][1])),
                covariance_px2=(
                    float(fit.covariances_px2[i][0, 0]),
                    float(fit.covariances_px2[i][0, 1]),
                    float(fit.covariances_px2[i][1, 1]),
                ),
            )
            for ob in result.objects
            for fit in ob.fits
            for i in range(int(fit.k))
        )
    labels = labels_png(tuple(result.object_masks)) if opts.labels else None
    return DiagnosticsInfo(labels=labels, gaussians=gaussians, segmentation=result.segmentation_method)


def result_to_response(
    request_id: str,
    result: PlanResult,
    *,
    replica_id: str = "",
    extra_timings_ms: dict[str, float] | None = None,
    diagnostics: DiagnosticsOptions | None = None,
) -> PlanResponse:
    """The wire PlanResponse of a PlanResult (grasps keep the planner's ranking); ``diagnostics``:
    the request's :class:`DiagnosticsOptions`, None = send none (the default)."""
    grasps = tuple(
        GraspInfo(
            position_m=_vec3(g.position_m),
            quaternion_xyzw=_quat(g.quaternion_xyzw),
            width_m=float(g.width_m),
            quality=float(g.quality),
            object_id=int(g.object_id),
            viable=bool(g.viable),
            rect=_rect(g.candidate.rect),
            k=int(g.candidate.k),
            component=int(g.candidate.component),
        )
        for g in result.grasps
    )
    candidates = tuple(
        CandidateInfo(
            rect=_rect(c.rect),
            quality=float(c.quality),
            k=int(c.k),
            component=int(c.component),
            object_id=int(c.object_id),
            width_m=float(c.width_m),
            failures=tuple(RuleFailureInfo(f.rule, float(f.value), float(f.limit), f.message) for f in c.failures),
        )
        for c in result.candidates
    )
    timings = {str(k): max(0.0, float(v)) for k, v in result.timings_ms.items() if math.isfinite(float(v))}
    for k, v in (extra_timings_ms or {}).items():
        timings[k] = max(0.0, float(v))
    return PlanResponse(
        request_id=request_id,
        schema_version=SCHEMA_VERSION,
        grasps=grasps,
        candidates=candidates,
        k_chosen={int(k): int(v) for k, v in result.k_chosen.items()},
        em_iterations={int(k): {int(kk): int(vv) for kk, vv in v.items()} for k, v in result.em_iterations.items()},
        timings_ms=timings,
        n_objects=int(result.n_objects),
        message=result.message,
        replica_id=replica_id,
        diagnostics=None if diagnostics is None else diagnostics_info(result, diagnostics),
    )


# ---------------------------------------------------------------- errors
def error_from_exception(exc: BaseException, request_id: str = "") -> ErrorInfo:
    """Map any exception to the ErrorInfo a client sees.

    A :class:`SchemaError` whose field is the body as a whole or the content type
    is ``bad_request``; any other SchemaError and every :class:`PlannerInputError`
    is ``invalid_field`` with that field; a :class:`ServiceError` is its own
    code; anything else is ``internal``, logged with the request id and
    traceback, and the client sees only the request id (never a traceback or a
    path).
    """
    if isinstance(exc, ServiceError):
        return exc.info
    if isinstance(exc, SchemaError):
        code = "bad_request" if exc.field in _WHOLE_BODY_FIELDS else "invalid_field"
        return ErrorInfo(code, _clip(exc.message), None if exc.field in _WHOLE_BODY_FIELDS else _clip(exc.field, 256))
    if isinstance(exc, PlannerInputError):
        return ErrorInfo("invalid_field", _clip(exc.message), _clip(exc.field, 256))
    log.error("internal error while planning", exc_info=exc, extra={"request_id": request_id})
    rid = f" {request_id}" if request_id else ""  # a request id is validated: visible ASCII only
    return ErrorInfo("internal", f"internal error while planning request{rid}; the service logged the details")


def _clip(s: str, n: int = 2000) -> str:
    s = str(s)
    return s if len(s) <= n else s[: n - 3] + "..."
