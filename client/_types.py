"""Dataclasses of the wire schema (re-exported by :mod:`fuzzygrasp.client.schema`).

Every type is frozen and validated on construction; a bad value raises
:class:`~fuzzygrasp.client.errors.SchemaError` naming the field (dotted path) and the fix.
Each field is defined once, by the spec in its metadata (:mod:`._fields`): its validator, its
keys in both encodings and its JSON Schema all come from it. Sequences are normalised to
tuples, numbers to ``float``/``int``.

Decisions the paper and the contract leave open, made here:

* Raw image buffers are tightly packed, row-major, **little-endian**
  (ROS ``step == width * channels * itemsize``, ``is_bigendian = 0``).
* ``Image.data`` may be ``bytes`` or a read-only byte ``memoryview`` (the
  binary decoder hands out zero-copy views into the received message).
* NaN/inf are refused in every scalar except the nullable scores and values
  (``quality``, ``CandidateInfo.width_m``, ``RuleFailureInfo.value``/``.limit``),
  where a non-finite number becomes ``None`` (JSON ``null``): "no finite value" is information.
* Depth pixels may be 0 or NaN (= no reading); :func:`check_request` refuses
  negative depth and a depth image without a single valid pixel.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from dataclasses import field as _field  # ErrorInfo has a field named "field"
from typing import Any, ClassVar

import numpy as np

from fuzzygrasp.client._fields import (
    Bool,
    Bytes,
    Enum,
    ImageField,
    Int,
    IntMap,
    Limit,
    Nested,
    Num,
    Params,
    Pattern,
    Seq,
    Str,
    StrMap,
    Vec,
    WireType,
    describe,
    wire,
    wire_type,
)
from fuzzygrasp.client.errors import SchemaError

SCHEMA_VERSION = "1"

RAW_ENCODINGS: dict[str, tuple[int, str]] = {
    # encoding: (channels, little-endian numpy dtype)
    "rgb8": (3, "u1"),
    "bgr8": (3, "u1"),
    "mono8": (1, "u1"),
    "16UC1": (1, "<u2"),
    "32FC1": (1, "<f4"),
}
_RAW_DTYPES = {enc: np.dtype(dt) for enc, (_ch, dt) in RAW_ENCODINGS.items()}
COMPRESSED_ENCODINGS = ("png", "tiff")
ENCODINGS = tuple(RAW_ENCODINGS) + COMPRESSED_ENCODINGS
RGB_ENCODINGS = ("rgb8", "bgr8", "png", "tiff")
DEPTH_ENCODINGS = ("32FC1", "16UC1", "png", "tiff")
MASK_ENCODINGS = ("mono8", "png", "tiff")
ERROR_CODES = (
    "bad_request",
    "invalid_field",
    "too_large",
    "unauthorized",
    "deadline_exceeded",
    "unavailable",
    "internal",
)
MAX_SIDE_PX = 16384
MAX_ID_CHARS = 256
# A request id travels in HTTP headers and logs: 1..256 visible ASCII characters (0x21-0x7E), no
# space, no control character. Anything else is refused (422) before any work is done.
_ID_CHAR = r"[\x21-\x7e]"
REQUEST_ID_RE = re.compile(f"{_ID_CHAR}{{1,{MAX_ID_CHARS}}}")
# Parameter names are Python identifiers (the planner's parameter names); only such names are
# ever repeated back in an error message.
_PARAM_NAME = r"[A-Za-z_][A-Za-z0-9_]{0,63}"
PARAM_NAME_RE = re.compile(_PARAM_NAME)
MAX_PARAMS = 64
K_MAX = 1024  # the largest number of Gaussian components (K) and component index on the wire
MAX_OBJECT_ID = 2**31

_set = object.__setattr__  # (obj, name, value): frozen dataclasses normalise their own fields
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_TIFF_MAGICS = (b"II*\x00", b"MM\x00*")


def _request_id(path: str, v: Any, nonempty: bool) -> str:
    """A request id: :data:`REQUEST_ID_RE` (empty allowed in a response to a request that had none)."""
    if not isinstance(v, str):
        raise SchemaError(path, f"must be a string, got {describe(v)}")
    if not v and nonempty:
        raise SchemaError(path, "must not be empty; send 1..256 visible ASCII characters")
    if len(v) > MAX_ID_CHARS:
        raise SchemaError(path, f"is {len(v)} characters long; the limit is {MAX_ID_CHARS}")
    if v and not REQUEST_ID_RE.fullmatch(v):
        raise SchemaError(
            path,
            f"must be 1..{MAX_ID_CHARS} visible ASCII characters (0x21-0x7E: no space, "
            f"no control character), got {describe(v)}",
        )
    return v


def _request_id_spec(nonempty: bool) -> Pattern:
    return Pattern(
        max_chars=MAX_ID_CHARS,
        nonempty=nonempty,
        regex=REQUEST_ID_RE,
        slow=_request_id,
        schema_pattern=f"^{_ID_CHAR}*$",
    )


def _version_spec(who: str, required: bool | None = None) -> Enum:
    return Enum(
        values=(SCHEMA_VERSION,),
        required=required,
        message=f"is not {SCHEMA_VERSION!r} ({{got}}); this {who} speaks {SCHEMA_VERSION!r}",
    )


def _image(encodings: tuple[str, ...], nullable: bool = False) -> ImageField:
    return ImageField(cls=Image, encodings=encodings, nullable=nullable)


# ----------------------------------------------------------------- request
@wire_type("intrinsics")
@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels of the (registered) colour/depth camera.

    ``fx, fy`` focal lengths, ``cx, cy`` principal point, ``width, height`` the
    image size; all in pixels. Example: ``Intrinsics(615.0, 615.0, 320.0, 240.0, 640, 480)``.
    """

    __wire__: ClassVar[WireType]

    fx: float = _field(metadata=wire(Num(gt=0)))
    fy: float = _field(metadata=wire(Num(gt=0)))
    cx: float = _field(metadata=wire(Num()))
    cy: float = _field(metadata=wire(Num()))
    width: int = _field(metadata=wire(Int(1, MAX_SIDE_PX)))
    height: int = _field(metadata=wire(Int(1, MAX_SIDE_PX)))

    def __post_init__(self) -> None:
        Intrinsics.__wire__.check_all(self)
        w, h = self.width, self.height
        if not -w <= self.cx <= 2 * w:
            raise SchemaError("intrinsics.cx", f"{self.cx} is far outside the image width {w}; pass cx in pixels")
        if not -h <= self.cy <= 2 * h:
            raise SchemaError("intrinsics.cy", f"{self.cy} is far outside the image height {h}; pass cy in pixels")
        if max(self.fx, self.fy) > 100 * max(w, h):
            raise SchemaError(
                "intrinsics.fx", f"focal length {self.fx}/{self.fy} px is absurd for {w}x{h}; pass pixels"
            )


@wire_type("image")
@dataclass(frozen=True, repr=False)
class Image:
    """One image: ``encoding``, ``width``/``height`` and the bytes: a raw encoding's tightly packed
    little-endian rows (``width*height*channels*itemsize`` bytes), or a png/tiff file (decoded by the service).

    Example::

        img = Image.from_array(np.zeros((480, 640), np.float32))   # 32FC1
        arr = img.to_array()                                       # read-only view
    """

    __wire__: ClassVar[WireType]

    encoding: str = _field(
        metadata=wire(Enum(values=ENCODINGS, message="unknown encoding ({got}); use one of {allowed}"))
    )
    width: int = _field(metadata=wire(Int(1, MAX_SIDE_PX)))
    height: int = _field(metadata=wire(Int(1, MAX_SIDE_PX)))
    data: bytes | memoryview = _field(metadata=wire(Bytes()))

    def __post_init__(self) -> None:
        check = Image.__wire__.check
        enc = check["encoding"](self.encoding)
        _set(self, "width", check["width"](self.width))
        _set(self, "height", check["height"](self.height))
        path = "image"
        data = self.data
        if isinstance(data, (bytearray, np.ndarray)):
            data = bytes(data)
        elif isinstance(data, memoryview):
            if not data.contiguous:
                data = data.tobytes()
            elif data.format != "B" or data.ndim != 1:
                data = data.cast("B")
        elif not isinstance(data, bytes):
            raise SchemaError(f"{path}.data", f"must be bytes, got {type(data).__name__}")
        if data is not self.data:
            _set(self, "data", data)
        n = len(data)
        if enc in RAW_ENCODINGS:
            ch = RAW_ENCODINGS[enc][0]
            size = _RAW_DTYPES[enc].itemsize
            want = self.width * self.height * ch * size
            if n != want:
                raise SchemaError(
                    f"{path}.data",
                    f"{enc} {self.width}x{self.height} needs {want} bytes "
                    f"(width*height*{ch}*{size}), got {n}; send tightly packed rows",
                )
        elif enc == "png" and bytes(data[:8]) != _PNG_MAGIC:
            raise SchemaError(f"{path}.data", "is not a PNG file (bad signature); send the .png file bytes")
        elif enc == "tiff" and bytes(data[:4]) not in _TIFF_MAGICS:
            raise SchemaError(f"{path}.data", "is not a TIFF file (bad signature); send the .tiff file bytes")

    def __reduce__(self) -> tuple[Any, ...]:  # picklable even when data is a view
        return (type(self), (self.encoding, self.width, self.height, bytes(self.data)))

    def __repr__(self) -> str:
        return f"Image(encoding={self.encoding!r}, width={self.width}, height={self.height}, data=<{len(self.data)} bytes>)"

    @property
    def is_raw(self) -> bool:
        return self.encoding in RAW_ENCODINGS

    @classmethod
    def from_array(cls, arr: np.ndarray, encoding: str | None = None, *, copy: bool = True) -> Image:
        """Wrap a numpy array as a raw image.

        The encoding is picked from dtype and shape when not given: uint8 HxWx3
        → ``rgb8``, uint8 HxW → ``mono8``, uint16 HxW → ``16UC1``, float32/64
        HxW → ``32FC1`` (float64 is cast). bool HxW → ``mono8`` (0/255).
        ``copy=False`` shares memory with a C-contiguous little-endian input
        (the hot path of :class:`GraspClient`); do not mutate it until sent.
        """
        if not isinstance(arr, np.ndarray):
            raise SchemaError("image", f"must be a numpy array, got {type(arr).__name__}")
        a = arr
        if a.ndim == 3 and a.shape[2] == 1:
            a = a[:, :, 0]
        if a.dtype == np.bool_:
            a = a.astype(np.uint8) * np.uint8(255)
        kind, size = a.dtype.kind, a.dtype.itemsize
        if encoding is None:
            if kind == "u" and size == 1 and a.ndim == 3 and a.shape[2] == 3:
                encoding = "rgb8"
            elif kind == "u" and size == 1 and a.ndim == 2:
                encoding = "mono8"
            elif kind == "u" and size == 2 and a.ndim == 2:
                encoding = "16UC1"
            elif kind == "f" and size in (4, 8) and a.ndim == 2:
                encoding = "32FC1"
            else:
                raise SchemaError(
                    "image",
                    f"cannot pick an encoding for dtype {a.dtype} shape {a.shape}; "
                    "use uint8 HxWx3 (rgb8), uint8 HxW (mono8), uint16 HxW (16UC1) or float32 HxW (32FC1)",
                )
        if encoding not in RAW_ENCODINGS:
            raise SchemaError(
                "image.encoding", f"from_array needs a raw encoding ({', '.join(RAW_ENCODINGS)}), got {encoding!r}"
            )
        ch, dt = RAW_ENCODINGS[encoding]
        want_ndim = 3 if ch == 3 else 2
        if a.ndim != want_ndim or (ch == 3 and a.shape[2] != 3):
            raise SchemaError("image", f"{encoding} needs shape {'HxWx3' if ch == 3 else 'HxW'}, got {arr.shape}")
        if a.dtype.kind != np.dtype(dt).kind or (a.dtype.itemsize != np.dtype(dt).itemsize and a.dtype != np.float64):
            raise SchemaError("image", f"{encoding} needs dtype {np.dtype(dt).name}, got {a.dtype}")
        a = np.array(a, dtype=np.dtype(dt), order="C") if copy else np.ascontiguousarray(a, dtype=np.dtype(dt))
        data = a.data.cast("B") if a.size else b""
        if not copy:
            return cls(encoding, a.shape[1], a.shape[0], data)
        return cls(encoding, a.shape[1], a.shape[0], data.toreadonly() if isinstance(data, memoryview) else data)

    def to_array(self) -> np.ndarray:
        """A read-only numpy view of a raw image: HxWx3 uint8, HxW uint8/uint16/float32.

        PNG/TIFF decoding needs OpenCV and lives in the service; here it raises SchemaError.
        """
        if self.encoding not in RAW_ENCODINGS:
            raise SchemaError("image.encoding", f"to_array() decodes raw encodings only, not {self.encoding!r}")
        ch = RAW_ENCODINGS[self.encoding][0]
        a = np.frombuffer(self.data, dtype=_RAW_DTYPES[self.encoding])
        shape = (self.height, self.width, 3) if ch == 3 else (self.height, self.width)
        a = a.reshape(shape)
        if a.flags.writeable:
            a.flags.writeable = False
        return a


_CLEARANCE = "must be in 0 .. max_opening_m / 2 (metres), got {}"
_METRES = Limit(hi=2.0, message="{} m is not a gripper; pass metres")


@wire_type("gripper")
@dataclass(frozen=True)
class GripperSpec:
    """A parallel gripper, metres: largest opening, plate width (along the closing line) and length,
    how far the fingers reach below the object's top (``finger_depth_m``), the free space wanted
    between each plate and the object (``clearance_m``, 0 = off), and the palm: how far the fingers
    reach below it (``finger_length_m``) and its footprint seen along the approach, ``palm_width_m``
    along the closing line by ``palm_length_m`` across it, centred on the grasp (0 = no palm check),
    and the smallest gap the plates close to (``min_opening_m``, 0 = unknown: no check).

    Defaults: the Baxter electric gripper with wide fingers, as in the paper; the palm is the
    Rethink gripper's base as the simulator's model has it.
    """

    __wire__: ClassVar[WireType]

    max_opening_m: float = _field(
        metadata=wire(Num(gt=0, limit=Limit(hi=2.0, message="{} m is not a gripper; pass metres"))), default=0.085
    )
    plate_width_m: float = _field(metadata=wire(Num(gt=0)), default=0.012)
    plate_length_m: float = _field(metadata=wire(Num(gt=0)), default=0.02)
    finger_depth_m: float = _field(metadata=wire(Num(gt=0)), default=0.04)
    clearance_m: float = _field(metadata=wire(Num(limit=Limit(lo=0.0, message=_CLEARANCE))), default=0.0)
    finger_length_m: float = _field(metadata=wire(Num(gt=0, limit=_METRES)), default=0.0539)
    palm_width_m: float = _field(metadata=wire(Num(ge=0, limit=_METRES)), default=0.1)
    palm_length_m: float = _field(metadata=wire(Num(ge=0, limit=_METRES)), default=0.066)
    min_opening_m: float = _field(metadata=wire(Num(ge=0, limit=_METRES)), default=0.0)

    def __post_init__(self) -> None:
        GripperSpec.__wire__.check_all(self)
        if self.clearance_m > 0.5 * self.max_opening_m:
            raise SchemaError("gripper.clearance_m", _CLEARANCE.format(self.clearance_m))
        if self.min_opening_m >= self.max_opening_m:
            raise SchemaError(
                "gripper.min_opening_m", f"must be below max_opening_m (metres), got {self.min_opening_m}"
            )


@wire_type("diagnostics")
@dataclass(frozen=True)
class DiagnosticsOptions:
    """Ask for what the planner saw (:class:`DiagnosticsInfo` in ``PlanResponse.diagnostics``): ``labels``
    (the segmentation) and ``gaussians`` (every mixture fit). Off unless the request carries it."""

    __wire__: ClassVar[WireType]

    labels: bool = _field(metadata=wire(Bool()), default=True)
    gaussians: bool = _field(metadata=wire(Bool()), default=True)

    def __post_init__(self) -> None:
        DiagnosticsOptions.__wire__.check_all(self)


ParamValue = float | int | str


@wire_type("", envelope={"schema_version": _version_spec("service")}, null_is_default=True)
@dataclass(frozen=True)
class PlanRequest:
    """One planning request; it carries everything (the service is stateless).

    ``depth``: ``32FC1`` metres, or ``16UC1``/``png`` in units of
    ``depth_scale_m`` metres (default 0.001: millimetres). Invalid depth
    pixels are 0 or NaN. ``background_rgb``/``background_depth`` (together)
    enable the paper's background subtraction; ``mask`` (mono8, nonzero =
    object) replaces segmentation. ``params`` overrides planner parameters by
    name (``{"k_max": 4}``). ``deadline_ms``: the service gives up after it.
    ``diagnostics``: also send what the planner saw (``PlanResponse.diagnostics``).
    """

    __wire__: ClassVar[WireType]

    request_id: str = _field(metadata=wire(_request_id_spec(nonempty=True)))
    rgb: Image = _field(metadata=wire(_image(RGB_ENCODINGS)))
    depth: Image = _field(metadata=wire(_image(DEPTH_ENCODINGS)))
    intrinsics: Intrinsics = _field(metadata=wire(Nested(cls=Intrinsics)))
    background_rgb: Image | None = _field(metadata=wire(_image(RGB_ENCODINGS, nullable=True)), default=None)
    background_depth: Image | None = _field(metadata=wire(_image(DEPTH_ENCODINGS, nullable=True)), default=None)
    mask: Image | None = _field(metadata=wire(_image(MASK_ENCODINGS, nullable=True)), default=None)
    gripper: GripperSpec | None = _field(metadata=wire(Nested(cls=GripperSpec, nullable=True)), default=None)
    params: dict[str, ParamValue] = _field(
        metadata=wire(Params(names=PARAM_NAME_RE, name_pattern=f"^{_PARAM_NAME}$", max_items=MAX_PARAMS)),
        default_factory=dict,
    )
    deadline_ms: float | None = _field(
        metadata=wire(
            Num(gt=0, nullable=True, limit=Limit(hi=3_600_000, message="{} ms is over an hour; pass milliseconds"))
        ),
        default=None,
    )
    depth_scale_m: float = _field(
        metadata=wire(Num(gt=0, limit=Limit(hi=10, message="{} m per unit is absurd; millimetre depth is 0.001"))),
        default=0.001,
    )
    diagnostics: DiagnosticsOptions | None = _field(
        metadata=wire(Nested(cls=DiagnosticsOptions, nullable=True)), default=None
    )

    def __post_init__(self) -> None:
        wt = PlanRequest.__wire__
        check = wt.check
        check["request_id"](self.request_id)
        intr = check["intrinsics"](self.intrinsics)
        self._check_image("rgb", intr)
        self._check_image("depth", intr)
        if (self.background_rgb is None) != (self.background_depth is None):
            missing = "background_depth" if self.background_depth is None else "background_rgb"
            raise SchemaError(missing, "background_rgb and background_depth go together; send both or neither")
        for name in ("background_rgb", "background_depth", "mask"):
            self._check_image(name, intr)
        wt.check_each(self, _REQUEST_REST)

    def _check_image(self, name: str, intr: Intrinsics) -> None:
        img = PlanRequest.__wire__.check[name](getattr(self, name))
        if img is not None and (img.width, img.height) != (intr.width, intr.height):
            raise SchemaError(
                name,
                f"is {img.width}x{img.height} but intrinsics say {intr.width}x{intr.height}; register and resize to match",
            )


# the fields checked after the ones __post_init__ names, each with its plausibility limit right after it
_REQUEST_REST = tuple(
    n
    for n in PlanRequest.__wire__.specs
    if n not in ("request_id", "intrinsics", "rgb", "depth", "background_rgb", "background_depth", "mask")
)


def check_request(req: PlanRequest) -> None:
    """Deeper (pixel-level) checks, done client-side before sending and by the service.

    Raises SchemaError on negative depth (-inf included) or a depth image
    without a single valid (finite, > 0) pixel. Decision: cheap enough to run on
    both sides (the service never trusts the client): no temporaries, and a raw
    32FC1 image is read once unless 0 is its smallest value (:func:`_check_depth_f32`).
    """
    for path in ("depth", "background_depth"):
        img: Image | None = getattr(req, path)
        if img is None or not img.is_raw:
            continue
        d = img.to_array()
        if img.encoding == "32FC1":
            _check_depth_f32(path, d)
        elif not np.count_nonzero(d):  # the same test as d.any(), ~1.5x faster on uint16
            raise SchemaError(path, "has no valid pixel (all 0); check the depth stream")


_NEGATIVE = "has negative depth; depth is metres along +z, invalid pixels 0 or NaN"
_NO_VALID = "has no valid pixel (all 0/NaN/inf); check the depth stream and its units"


def _check_depth_f32(path: str, d: np.ndarray) -> None:
    """Negative depth or no valid pixel in a 32FC1 image: SchemaError naming ``path``.

    Decided here: one NaN-ignoring ``fmin`` pass decides unless the smallest value is 0 (a
    minimum in (0, inf) is itself a valid pixel, one below 0 a negative one, NaN or +inf
    means there is none); only then does ``fmax`` look for a valid pixel, and only a largest
    value of +inf takes the masked test.
    """
    with np.errstate(invalid="ignore"):
        lo = np.fmin.reduce(d, axis=None)  # NaN only when every pixel is NaN
        if lo > 0 and lo < np.inf:
            return
        if lo < 0:
            raise SchemaError(path, _NEGATIVE)
        hi = np.fmax.reduce(d, axis=None) if lo == 0 else lo
        if not hi > 0 or (hi == np.inf and not np.logical_and(d > 0, d < np.inf).any()):
            raise SchemaError(path, _NO_VALID)


# ----------------------------------------------------------------- response
@wire_type("rect")
@dataclass(frozen=True)
class RectPx:
    """A grasping rectangle in pixels: centre (u, v), opening angle from +u towards +v, width along the opening."""

    __wire__: ClassVar[WireType]

    center_px: tuple[float, float] = _field(metadata=wire(Vec(n=2)))
    angle_rad: float = _field(metadata=wire(Num()))
    width_px: float = _field(metadata=wire(Num(ge=0)))
    height_px: float = _field(metadata=wire(Num(ge=0)))

    def __post_init__(self) -> None:
        RectPx.__wire__.check_all(self)


@wire_type("failure")
@dataclass(frozen=True)
class RuleFailureInfo:
    """A rule a candidate broke: ``rule`` (width|collision|quality|depth), ``value`` vs ``limit``, a message.

    Non-finite ``value``/``limit`` become ``None`` (JSON null).
    """

    __wire__: ClassVar[WireType]

    rule: str = _field(metadata=wire(Str(max_chars=64, nonempty=True)))
    value: float | None = _field(metadata=wire(Num(nonfinite_null=True)))
    limit: float | None = _field(metadata=wire(Num(nonfinite_null=True)))
    message: str = _field(metadata=wire(Str()))

    def __post_init__(self) -> None:
        RuleFailureInfo.__wire__.check_all(self)


@wire_type("grasp")
@dataclass(frozen=True)
class GraspInfo:
    """A 7-D grasp in ``frame_id`` (camera optical: x right, y down, z forward).

    ``position_m`` (x, y, z) m; ``quaternion_xyzw`` unit; gripper axes: x =
    opening, y = along the plates, z = approach. ``width_m``: opening to
    command. ``quality``: S(R), or ``None`` (JSON null) when it was not
    scored because the candidate already broke the width or collision rule.
    ``viable``: passed every rule.
    """

    __wire__: ClassVar[WireType]

    position_m: tuple[float, float, float] = _field(metadata=wire(Vec(n=3)))
    quaternion_xyzw: tuple[float, float, float, float] = _field(metadata=wire(Vec(n=4, unit=True)))
    width_m: float = _field(metadata=wire(Num(ge=0)))
    quality: float | None = _field(metadata=wire(Num(nonfinite_null=True)))
    object_id: int = _field(metadata=wire(Int(0, MAX_OBJECT_ID)))
    viable: bool = _field(metadata=wire(Bool()))
    rect: RectPx = _field(metadata=wire(Nested(cls=RectPx)))
    k: int = _field(metadata=wire(Int(1, K_MAX)))
    component: int = _field(metadata=wire(Int(0, K_MAX)))
    frame_id: str = _field(metadata=wire(Str(max_chars=256, nonempty=True)), default="camera_optical")

    def __post_init__(self) -> None:
        GraspInfo.__wire__.check_all(self)


@wire_type("candidate")
@dataclass(frozen=True)
class CandidateInfo:
    """One rectangle of one Gaussian component of one fit, with the rules it broke (none = proper).

    ``quality`` is ``None`` when S(R) was not scored (an earlier rule already failed);
    ``width_m`` is ``None`` when there is no valid depth under the rectangle (rule ``depth``).
    """

    __wire__: ClassVar[WireType]

    rect: RectPx = _field(metadata=wire(Nested(cls=RectPx)))
    quality: float | None = _field(metadata=wire(Num(nonfinite_null=True)))
    k: int = _field(metadata=wire(Int(1, K_MAX)))
    component: int = _field(metadata=wire(Int(0, K_MAX)))
    object_id: int = _field(metadata=wire(Int(0, MAX_OBJECT_ID)))
    width_m: float | None = _field(metadata=wire(Num(ge=0, nonfinite_null=True)))
    failures: tuple[RuleFailureInfo, ...] = _field(metadata=wire(Seq(cls=RuleFailureInfo)), default=())

    def __post_init__(self) -> None:
        CandidateInfo.__wire__.check_all(self)

    @property
    def proper(self) -> bool:
        return not self.failures


@wire_type("gaussian")
@dataclass(frozen=True)
class GaussianInfo:
    """One component of one mixture fit (Eq. 5), in pixels: ``weight``, ``mean_px`` (u, v) and
    ``covariance_px2`` (s_uu, s_uv, s_vv); ``k`` is its fit's K."""

    __wire__: ClassVar[WireType]

    object_id: int = _field(metadata=wire(Int(0, MAX_OBJECT_ID)))
    k: int = _field(metadata=wire(Int(1, K_MAX)))
    component: int = _field(metadata=wire(Int(0, K_MAX)))
    weight: float = _field(metadata=wire(Num(ge=0)))
    mean_px: tuple[float, float] = _field(metadata=wire(Vec(n=2)))
    covariance_px2: tuple[float, float, float] = _field(metadata=wire(Vec(n=3)))

    def __post_init__(self) -> None:
        GaussianInfo.__wire__.check_all(self)


@wire_type("diagnostics")
@dataclass(frozen=True, repr=False)
class DiagnosticsInfo:
    """What the planner saw, sent only when the request asked (:class:`DiagnosticsOptions`).

    ``labels``: the segmentation, a mono8 PNG of the frame's size (0 = no object, i = object i),
    base64 in both encodings; ``gaussians``: every component of every fit tried; ``segmentation``:
    how the objects were found (``background``, ``plane`` or ``mask``).
    """

    __wire__: ClassVar[WireType]

    labels: Image | None = _field(metadata=wire(_image(("png", "mono8"), nullable=True)), default=None)
    gaussians: tuple[GaussianInfo, ...] = _field(metadata=wire(Seq(cls=GaussianInfo)), default=())
    segmentation: str = _field(metadata=wire(Str(max_chars=64)), default="")

    def __post_init__(self) -> None:
        DiagnosticsInfo.__wire__.check_all(self)

    def __repr__(self) -> str:
        return f"DiagnosticsInfo(labels={self.labels!r}, gaussians=<{len(self.gaussians)}>, segmentation={self.segmentation!r})"


@wire_type("")
@dataclass(frozen=True)
class PlanResponse:
    """The planner's answer: ranked ``grasps`` (viable first, by S(R)), every candidate,
    ``k_chosen`` (object id → K), ``em_iterations`` (object id → {K: iterations}),
    ``timings_ms`` (stage → ms; ``"plan"`` is the in-process total when the service sends it),
    ``n_objects``, a ``message`` ("" when all is well), the answering ``replica_id`` and, when the
    request asked, ``diagnostics``.
    """

    __wire__: ClassVar[WireType]

    request_id: str = _field(metadata=wire(_request_id_spec(nonempty=False)))
    schema_version: str = _field(metadata=wire(_version_spec("client", required=True)), default=SCHEMA_VERSION)
    grasps: tuple[GraspInfo, ...] = _field(metadata=wire(Seq(cls=GraspInfo, required=True)), default=())
    candidates: tuple[CandidateInfo, ...] = _field(metadata=wire(Seq(cls=CandidateInfo, required=True)), default=())
    k_chosen: dict[int, int] = _field(metadata=wire(IntMap(value=Int(1, K_MAX))), default_factory=dict)
    em_iterations: dict[int, dict[int, int]] = _field(
        metadata=wire(
            IntMap(value=IntMap(value=Int(0, MAX_OBJECT_ID)), message="must be a mapping object id -> {K: iterations}")
        ),
        default_factory=dict,
    )
    timings_ms: dict[str, float] = _field(
        metadata=wire(StrMap(value=Num(ge=0), key_chars=64, message="must be a mapping stage -> milliseconds")),
        default_factory=dict,
    )
    n_objects: int = _field(metadata=wire(Int(0, MAX_OBJECT_ID)), default=0)
    message: str = _field(metadata=wire(Str()), default="")
    replica_id: str = _field(metadata=wire(Str(max_chars=MAX_ID_CHARS)), default="")
    diagnostics: DiagnosticsInfo | None = _field(
        metadata=wire(Nested(cls=DiagnosticsInfo, nullable=True)), default=None
    )

    def __post_init__(self) -> None:
        PlanResponse.__wire__.check_all(self)

    @property
    def best(self) -> GraspInfo | None:
        """The top-ranked grasp, or None."""
        return self.grasps[0] if self.grasps else None

    @property
    def viable(self) -> bool:
        return any(g.viable for g in self.grasps)


@wire_type("")
@dataclass(frozen=True)
class ErrorInfo:
    """An error body ``{code, message, field}``: ``field`` names the culprit (null when no field is to blame)."""

    __wire__: ClassVar[WireType]

    code: str = _field(metadata=wire(Enum(values=ERROR_CODES, message="unknown error code ({got}); one of {allowed}")))
    message: str = _field(metadata=wire(Str()))
    field: str | None = _field(metadata=wire(Str(max_chars=256, nullable=True)), default=None)

    def __post_init__(self) -> None:
        ErrorInfo.__wire__.check_all(self)


# ----------------------------------------------------------------- streams
MAX_SEQUENCE = (
    2**63 - 1
)  # sequence numbers and nanosecond stamps are signed 64-bit on the wire (ROS: int32 s + uint32 ns)


@wire_type("")
@dataclass(frozen=True)
class StreamFrameInfo:
    """What a frame put on a stream key says about itself (the sample's attachment, JSON).

    ``sequence``: the sender's frame count (one more per frame); ``stamp_ns``: the capture time in
    nanoseconds since the Unix epoch (a ROS header stamp is ``sec * 10**9 + nanosec``).
    """

    __wire__: ClassVar[WireType]

    sequence: int = _field(metadata=wire(Int(0, MAX_SEQUENCE)))
    stamp_ns: int = _field(metadata=wire(Int(0, MAX_SEQUENCE)))

    def __post_init__(self) -> None:
        StreamFrameInfo.__wire__.check_all(self)


@wire_type("")
@dataclass(frozen=True)
class StreamResultInfo:
    """What a stream's result says about the frame it answers (the sample's attachment, JSON).

    ``sequence``/``stamp_ns``: that frame's; ``dropped``: the frames of the stream left unplanned since
    the replica's previous result (superseded by a newer one while the planners were busy, or never
    received); ``held_ms``: how long the frame waited for a planner; ``replica_id``: who planned it;
    ``error``: None when the payload is the encoded PlanResponse, else why there is none (empty payload).
    """

    __wire__: ClassVar[WireType]

    sequence: int = _field(metadata=wire(Int(0, MAX_SEQUENCE)))
    stamp_ns: int = _field(metadata=wire(Int(0, MAX_SEQUENCE)))
    dropped: int = _field(metadata=wire(Int(0, MAX_SEQUENCE)), default=0)
    held_ms: float = _field(metadata=wire(Num(ge=0)), default=0.0)
    replica_id: str = _field(metadata=wire(Str(max_chars=MAX_ID_CHARS)), default="")
    error: ErrorInfo | None = _field(metadata=wire(Nested(cls=ErrorInfo, nullable=True)), default=None)

    def __post_init__(self) -> None:
        StreamResultInfo.__wire__.check_all(self)
