"""Dataclasses of the wire schema (re-exported by :mod:`client.schema`).

Every type is frozen and validated on construction; a bad value raises
:class:`client.errors.SchemaError` naming the field (dotted path) and the fix.
Sequences are normalised to tuples, numbers to ``float``/``int``.

Decisions the paper and the contract leave open, made here:

* Raw image buffers are tightly packed, row-major, **little-endian**
  (ROS ``step == width * channels * itemsize``, ``is_bigendian = 0``).
* ``Image.data`` may be ``bytes`` or a read-only byte ``memoryview`` (the
  binary decoder hands out zero-copy views into the received message).
* NaN/inf are refused in every scalar except ``RuleFailureInfo.value`` and
  ``.limit``, where a non-finite number becomes ``None`` (JSON ``null``):
  "no finite value/limit" is information, not an error.
* Depth pixels may be 0 or NaN (= no reading); :func:`check_request` refuses
  negative depth and a depth image without a single valid pixel.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from collections.abc import Mapping  # not typing.Mapping: its isinstance() goes through typing's hook
from typing import Any

import numpy as np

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
REQUEST_ID_RE = re.compile(r"[\x21-\x7e]{1,%d}" % MAX_ID_CHARS)
# Parameter names are Python identifiers (the planner's parameter names); only such names are
# ever repeated back in an error message.
PARAM_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
MAX_PARAMS = 64
MAX_STR_CHARS = 4096

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_TIFF_MAGICS = (b"II*\x00", b"MM\x00*")


# ----------------------------------------------------------------- validators
# Each has a fast path for the plain Python type the decoders produce (``type(v) is float``...),
# and builds the field path of its message only on failure: the response of a plan is decoded
# (and built) through these on every round trip, where they were most of the time spent.
_isfinite = math.isfinite


def describe(v: Any) -> str:
    """What an error message may say about an input value: a finite number, or its type and size.

    Decision (hardening): error messages never repeat input bytes or strings. A client's own
    value is of no use to it in the reply, and a message that echoes it lets whoever can point
    the service at data (a shared-memory reference, say) read that data back.
    """
    if isinstance(v, bool) or v is None:
        return repr(v)
    if isinstance(v, (int, np.integer)):
        i = int(v)
        return str(i) if abs(i) < 10**18 else f"an integer of {len(str(abs(i)))} digits"
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return f"a string of {len(v)} characters"
    if isinstance(v, (bytes, bytearray, memoryview)):
        return f"{len(v)} bytes"
    if isinstance(v, (list, tuple, dict)):
        return f"a {type(v).__name__} of {len(v)} items"
    return f"a {type(v).__name__}"


def _num(path: str, v: Any) -> float:
    t = type(v)
    if t is float:
        if _isfinite(v):
            return v
        raise SchemaError(path, f"must be finite, got {v!r}; NaN/inf are not allowed here")
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise SchemaError(path, f"must be a number, got {type(v).__name__}")
    f = float(v)
    if not _isfinite(f):
        raise SchemaError(path, f"must be finite, got {f!r}; NaN/inf are not allowed here")
    return f


def _pos(path: str, v: Any) -> float:
    f = _num(path, v)
    if f <= 0:
        raise SchemaError(path, f"must be > 0, got {f!r}")
    return f


def _nonneg(path: str, v: Any) -> float:
    f = v if type(v) is float and _isfinite(v) else _num(path, v)
    if f < 0:
        raise SchemaError(path, f"must be >= 0, got {f!r}")
    return f


def _int(path: str, v: Any, lo: int, hi: int) -> int:
    if type(v) is int:
        i = v
    elif isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise SchemaError(path, f"must be an integer in {lo}..{hi}, got {describe(v)}")
    else:
        i = int(v)
    if not lo <= i <= hi:
        raise SchemaError(path, f"must be an integer in {lo}..{hi}, got {i}")
    return i


def _str(path: str, v: Any, max_chars: int = MAX_STR_CHARS, nonempty: bool = False) -> str:
    if type(v) is not str and not isinstance(v, str):
        raise SchemaError(path, f"must be a string, got {type(v).__name__}")
    if len(v) > max_chars:
        raise SchemaError(path, f"is {len(v)} characters long; the limit is {max_chars}")
    if nonempty and not v:
        raise SchemaError(path, "must not be empty")
    return v


def _request_id(path: str, v: Any, nonempty: bool) -> str:
    """A request id: :data:`REQUEST_ID_RE` (empty allowed in a response to a request that had none)."""
    if type(v) is not str and not isinstance(v, str):
        raise SchemaError(path, f"must be a string, got {describe(v)}")
    if not v and nonempty:
        raise SchemaError(path, "must not be empty; send 1..256 visible ASCII characters")
    if len(v) > MAX_ID_CHARS:
        raise SchemaError(path, f"is {len(v)} characters long; the limit is {MAX_ID_CHARS}")
    if v and not REQUEST_ID_RE.fullmatch(v):
        raise SchemaError(path, f"must be 1..{MAX_ID_CHARS} visible ASCII characters (0x21-0x7E: no space, "
                                f"no control character), got {describe(v)}")
    return v


def _bool(path: str, v: Any) -> bool:
    if v is True or v is False:
        return v
    if not isinstance(v, (bool, np.bool_)):
        raise SchemaError(path, f"must be true or false, got {type(v).__name__}")
    return bool(v)


def _vec(path: str, v: Any, n: int) -> tuple[float, ...]:
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if not isinstance(v, (tuple, list)) or len(v) != n:
        raise SchemaError(path, f"must be a sequence of {n} numbers, got {describe(v)}")
    for x in v:
        if type(x) is not float or not _isfinite(x):
            return tuple(_num(f"{path}[{i}]", x) for i, x in enumerate(v))
    return tuple(v)


_set = object.__setattr__  # (obj, name, value): frozen dataclasses normalise their own fields


# ----------------------------------------------------------------- request
@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels of the (registered) colour/depth camera.

    ``fx, fy`` focal lengths, ``cx, cy`` principal point, ``width, height`` the
    image size; all in pixels. Example: ``Intrinsics(615.0, 615.0, 320.0, 240.0, 640, 480)``.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        _set(self, "fx", _pos("intrinsics.fx", self.fx))
        _set(self, "fy", _pos("intrinsics.fy", self.fy))
        _set(self, "cx", _num("intrinsics.cx", self.cx))
        _set(self, "cy", _num("intrinsics.cy", self.cy))
        _set(self, "width", _int("intrinsics.width", self.width, 1, MAX_SIDE_PX))
        _set(self, "height", _int("intrinsics.height", self.height, 1, MAX_SIDE_PX))
        w, h = self.width, self.height
        if not -w <= self.cx <= 2 * w:
            raise SchemaError("intrinsics.cx", f"{self.cx} is far outside the image width {w}; pass cx in pixels")
        if not -h <= self.cy <= 2 * h:
            raise SchemaError("intrinsics.cy", f"{self.cy} is far outside the image height {h}; pass cy in pixels")
        if max(self.fx, self.fy) > 100 * max(w, h):
            raise SchemaError("intrinsics.fx", f"focal length {self.fx}/{self.fy} px is absurd for {w}x{h}; pass pixels")


@dataclass(frozen=True, repr=False)
class Image:
    """One image: ``encoding`` plus explicit ``width``/``height`` and the bytes.

    Raw encodings (``rgb8``, ``bgr8``, ``mono8``, ``16UC1``, ``32FC1``) are
    tightly packed little-endian buffers of ``width*height*channels*itemsize``
    bytes; ``png``/``tiff`` carry the file bytes (decoded by the service).

    Example::

        img = Image.from_array(np.zeros((480, 640), np.float32))   # 32FC1
        arr = img.to_array()                                       # read-only view
    """

    encoding: str
    width: int
    height: int
    data: bytes | memoryview = field(compare=True)

    def __post_init__(self) -> None:
        self._validate("image")

    def _validate(self, path: str) -> None:
        enc = self.encoding
        if enc not in ENCODINGS:
            raise SchemaError(f"{path}.encoding", f"unknown encoding ({describe(enc)}); use one of {', '.join(ENCODINGS)}")
        _set(self, "width", _int(f"{path}.width", self.width, 1, MAX_SIDE_PX))
        _set(self, "height", _int(f"{path}.height", self.height, 1, MAX_SIDE_PX))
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
    def from_array(cls, arr: np.ndarray, encoding: str | None = None, *, copy: bool = True) -> "Image":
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
                    "image", f"cannot pick an encoding for dtype {a.dtype} shape {a.shape}; "
                    "use uint8 HxWx3 (rgb8), uint8 HxW (mono8), uint16 HxW (16UC1) or float32 HxW (32FC1)"
                )
        if encoding not in RAW_ENCODINGS:
            raise SchemaError("image.encoding", f"from_array needs a raw encoding ({', '.join(RAW_ENCODINGS)}), got {encoding!r}")
        ch, dt = RAW_ENCODINGS[encoding]
        want_ndim = 3 if ch == 3 else 2
        if a.ndim != want_ndim or (ch == 3 and a.shape[2] != 3):
            raise SchemaError("image", f"{encoding} needs shape {'HxWx3' if ch == 3 else 'HxW'}, got {arr.shape}")
        if a.dtype.kind != np.dtype(dt).kind or (a.dtype.itemsize != np.dtype(dt).itemsize and a.dtype != np.float64):
            raise SchemaError("image", f"{encoding} needs dtype {np.dtype(dt).name}, got {a.dtype}")
        a = np.array(a, dtype=np.dtype(dt), order="C") if copy else np.ascontiguousarray(a, dtype=np.dtype(dt))
        data = memoryview(a).cast("B") if a.size else b""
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


@dataclass(frozen=True)
class GripperSpec:
    """A parallel gripper, metres: largest opening, plate width (along the closing line) and length,
    how far the fingers reach below the object's top (``finger_depth_m``), and the free space wanted
    between each plate and the object (``clearance_m``, 0 = off).

    Defaults: the Baxter electric gripper with wide fingers, as in the paper.
    """

    max_opening_m: float = 0.085
    plate_width_m: float = 0.012
    plate_length_m: float = 0.02
    finger_depth_m: float = 0.04
    clearance_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("max_opening_m", "plate_width_m", "plate_length_m", "finger_depth_m"):
            _set(self, name, _pos(f"gripper.{name}", getattr(self, name)))
        _set(self, "clearance_m", _num("gripper.clearance_m", self.clearance_m))
        if self.max_opening_m > 2.0:
            raise SchemaError("gripper.max_opening_m", f"{self.max_opening_m} m is not a gripper; pass metres")
        if not 0.0 <= self.clearance_m <= 0.5 * self.max_opening_m:
            raise SchemaError("gripper.clearance_m", f"must be in 0 .. max_opening_m / 2 (metres), got {self.clearance_m}")


ParamValue = float | int | str


def _check_image(path: str, img: Any, allowed: tuple[str, ...], intr: Intrinsics) -> None:
    if not isinstance(img, Image):
        raise SchemaError(path, f"must be an Image, got {type(img).__name__}; use Image.from_array(arr)")
    if img.encoding not in allowed:
        raise SchemaError(f"{path}.encoding", f"{img.encoding} is not allowed for {path}; use one of {', '.join(allowed)}")
    if (img.width, img.height) != (intr.width, intr.height):
        raise SchemaError(
            path, f"is {img.width}x{img.height} but intrinsics say {intr.width}x{intr.height}; register and resize to match"
        )


@dataclass(frozen=True)
class PlanRequest:
    """One planning request; it carries everything (the service is stateless).

    ``depth``: ``32FC1`` metres, or ``16UC1``/``png`` in units of
    ``depth_scale_m`` metres (default 0.001: millimetres). Invalid depth
    pixels are 0 or NaN. ``background_rgb``/``background_depth`` (together)
    enable the paper's background subtraction; ``mask`` (mono8, nonzero =
    object) replaces segmentation. ``params`` overrides planner parameters by
    name (``{"k_max": 4}``). ``deadline_ms``: the service gives up after it.
    """

    request_id: str
    rgb: Image
    depth: Image
    intrinsics: Intrinsics
    background_rgb: Image | None = None
    background_depth: Image | None = None
    mask: Image | None = None
    gripper: GripperSpec | None = None
    params: dict[str, ParamValue] = field(default_factory=dict)
    deadline_ms: float | None = None
    depth_scale_m: float = 0.001

    def __post_init__(self) -> None:
        _request_id("request_id", self.request_id, nonempty=True)
        if not isinstance(self.intrinsics, Intrinsics):
            raise SchemaError("intrinsics", f"must be an Intrinsics, got {type(self.intrinsics).__name__}")
        intr = self.intrinsics
        _check_image("rgb", self.rgb, RGB_ENCODINGS, intr)
        _check_image("depth", self.depth, DEPTH_ENCODINGS, intr)
        if (self.background_rgb is None) != (self.background_depth is None):
            missing = "background_depth" if self.background_depth is None else "background_rgb"
            raise SchemaError(missing, "background_rgb and background_depth go together; send both or neither")
        if self.background_rgb is not None:
            _check_image("background_rgb", self.background_rgb, RGB_ENCODINGS, intr)
            _check_image("background_depth", self.background_depth, DEPTH_ENCODINGS, intr)
        if self.mask is not None:
            _check_image("mask", self.mask, MASK_ENCODINGS, intr)
        if self.gripper is not None and not isinstance(self.gripper, GripperSpec):
            raise SchemaError("gripper", f"must be a GripperSpec or None, got {type(self.gripper).__name__}")
        _set(self, "params", _check_params(self.params))
        if self.deadline_ms is not None:
            d = _pos("deadline_ms", self.deadline_ms)
            if d > 3_600_000:
                raise SchemaError("deadline_ms", f"{d} ms is over an hour; pass milliseconds")
            _set(self, "deadline_ms", d)
        s = _pos("depth_scale_m", self.depth_scale_m)
        if s > 10:
            raise SchemaError("depth_scale_m", f"{s} m per unit is absurd; millimetre depth is 0.001")
        _set(self, "depth_scale_m", s)


def _check_params(params: Any) -> dict[str, ParamValue]:
    if not isinstance(params, Mapping):
        raise SchemaError("params", f"must be a mapping name -> number|string, got {type(params).__name__}")
    if len(params) > MAX_PARAMS:
        raise SchemaError("params", f"has {len(params)} entries; the limit is {MAX_PARAMS}")
    out: dict[str, ParamValue] = {}
    for k, v in params.items():
        if not isinstance(k, str) or not PARAM_NAME_RE.fullmatch(k):
            raise SchemaError("params", f"keys must be non-empty parameter names ([A-Za-z_][A-Za-z0-9_]*, <= 64 chars), "
                                        f"got {describe(k)}")
        p = f"params.{k}"
        if isinstance(v, str):
            out[k] = _str(p, v, 256)
        elif isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)):
            out[k] = int(v)
        elif isinstance(v, (float, np.floating)):
            out[k] = _num(p, v)
        else:
            raise SchemaError(p, f"must be a number or a string, got {type(v).__name__}")
    return out


def check_request(req: PlanRequest) -> None:
    """Deeper (pixel-level) checks, done client-side before sending and by the service.

    Raises SchemaError on negative depth (-inf included) or a depth image
    without a single valid (finite, > 0) pixel.

    Cost, decided here: two NaN-ignoring reductions (``np.fmin``/``np.fmax``)
    per raw 32FC1 depth image, no temporaries -- about 0.03 ms for 640x480
    (the earlier comparison masks took 0.15 ms each), so the check stays on
    both sides: the client refuses before sending, the service never trusts
    the client. Only an image whose largest value is +inf needs the exact
    (masked) test for "some pixel is finite and > 0".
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


def _check_depth_f32(path: str, d: np.ndarray) -> None:
    with np.errstate(invalid="ignore"):
        lo = np.fmin.reduce(d, axis=None)  # NaN only when every pixel is NaN
        if lo < 0:
            raise SchemaError(path, "has negative depth; depth is metres along +z, invalid pixels 0 or NaN")
        hi = np.fmax.reduce(d, axis=None)
        if not hi > 0 or (hi == np.inf and not np.logical_and(d > 0, d < np.inf).any()):
            raise SchemaError(path, "has no valid pixel (all 0/NaN/inf); check the depth stream and its units")


# ----------------------------------------------------------------- response
@dataclass(frozen=True)
class RectPx:
    """A grasping rectangle in pixels: centre (u, v), opening angle from +u towards +v, width along the opening."""

    center_px: tuple[float, float]
    angle_rad: float
    width_px: float
    height_px: float

    def __post_init__(self) -> None:
        _set(self, "center_px", _vec("rect.center_px", self.center_px, 2))
        _set(self, "angle_rad", _num("rect.angle_rad", self.angle_rad))
        _set(self, "width_px", _nonneg("rect.width_px", self.width_px))
        _set(self, "height_px", _nonneg("rect.height_px", self.height_px))


def _opt_num(path: str, v: Any) -> float | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise SchemaError(path, f"must be a number or null, got {type(v).__name__}")
    f = float(v)
    return f if math.isfinite(f) else None


@dataclass(frozen=True)
class RuleFailureInfo:
    """A rule a candidate broke: ``rule`` (width|collision|quality|depth), ``value`` vs ``limit``, a message.

    Non-finite ``value``/``limit`` become ``None`` (JSON null).
    """

    rule: str
    value: float | None
    limit: float | None
    message: str

    def __post_init__(self) -> None:
        _str("failure.rule", self.rule, 64, nonempty=True)
        _set(self, "value", _opt_num("failure.value", self.value))
        _set(self, "limit", _opt_num("failure.limit", self.limit))
        _str("failure.message", self.message)


@dataclass(frozen=True)
class GraspInfo:
    """A 7-D grasp in ``frame_id`` (camera optical: x right, y down, z forward).

    ``position_m`` (x, y, z) m; ``quaternion_xyzw`` unit; gripper axes: x =
    opening, y = along the plates, z = approach. ``width_m``: opening to
    command. ``quality``: S(R), or ``None`` (JSON null) when it was not
    scored because the candidate already broke the width or collision rule.
    ``viable``: passed every rule.
    """

    position_m: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]
    width_m: float
    quality: float | None
    object_id: int
    viable: bool
    rect: RectPx
    k: int
    component: int
    frame_id: str = "camera_optical"

    def __post_init__(self) -> None:
        _set(self, "position_m", _vec("grasp.position_m", self.position_m, 3))
        q = _vec("grasp.quaternion_xyzw", self.quaternion_xyzw, 4)
        if abs(math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1.0) > 1e-3:
            raise SchemaError("grasp.quaternion_xyzw", f"must be a unit quaternion (x, y, z, w), norm is {math.hypot(*q):.4f}")
        _set(self, "quaternion_xyzw", q)
        _set(self, "width_m", _nonneg("grasp.width_m", self.width_m))
        _set(self, "quality", _opt_num("grasp.quality", self.quality))
        _set(self, "object_id", _int("grasp.object_id", self.object_id, 0, 2**31))
        _set(self, "viable", _bool("grasp.viable", self.viable))
        if not isinstance(self.rect, RectPx):
            raise SchemaError("grasp.rect", f"must be a RectPx, got {type(self.rect).__name__}")
        _set(self, "k", _int("grasp.k", self.k, 1, 1024))
        _set(self, "component", _int("grasp.component", self.component, 0, 1024))
        _str("grasp.frame_id", self.frame_id, 256, nonempty=True)


@dataclass(frozen=True)
class CandidateInfo:
    """One rectangle of one Gaussian component of one fit, with the rules it broke (none = proper).

    ``quality`` is ``None`` when S(R) was not scored (an earlier rule already failed);
    ``width_m`` is ``None`` when there is no valid depth under the rectangle (rule ``depth``).
    """

    rect: RectPx
    quality: float | None
    k: int
    component: int
    object_id: int
    width_m: float | None
    failures: tuple[RuleFailureInfo, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.rect, RectPx):
            raise SchemaError("candidate.rect", f"must be a RectPx, got {type(self.rect).__name__}")
        _set(self, "quality", _opt_num("candidate.quality", self.quality))
        _set(self, "k", _int("candidate.k", self.k, 1, 1024))
        _set(self, "component", _int("candidate.component", self.component, 0, 1024))
        _set(self, "object_id", _int("candidate.object_id", self.object_id, 0, 2**31))
        w = _opt_num("candidate.width_m", self.width_m)
        if w is not None and w < 0:
            raise SchemaError("candidate.width_m", f"must be >= 0 or null, got {w!r}")
        _set(self, "width_m", w)
        f = tuple(self.failures) if isinstance(self.failures, (list, tuple)) else self.failures
        if not isinstance(f, tuple) or not all(isinstance(x, RuleFailureInfo) for x in f):
            raise SchemaError("candidate.failures", "must be a sequence of RuleFailureInfo")
        _set(self, "failures", f)

    @property
    def proper(self) -> bool:
        return not self.failures


def _int_dict(path: str, d: Any, lo: int = 0, hi: int = 2**31) -> dict[int, int]:
    if not isinstance(d, Mapping):
        raise SchemaError(path, f"must be a mapping int -> int, got {type(d).__name__}")
    out: dict[int, int] = {}
    for k, v in d.items():
        if type(k) is not int or not 0 <= k <= 2**31:
            k = _int(f"{path}.key", k, 0, 2**31)
        out[k] = v if type(v) is int and lo <= v <= hi else _int(f"{path}[{k}]", v, lo, hi)
    return out


@dataclass(frozen=True)
class PlanResponse:
    """The planner's answer: ranked ``grasps`` (viable first, by S(R)), every candidate,
    ``k_chosen`` (object id → K), ``em_iterations`` (object id → {K: iterations}),
    ``timings_ms`` (stage → ms; ``"plan"`` is the in-process total when the service sends it),
    ``n_objects``, a ``message`` ("" when all is well) and the answering ``replica_id``.
    """

    request_id: str
    schema_version: str = SCHEMA_VERSION
    grasps: tuple[GraspInfo, ...] = ()
    candidates: tuple[CandidateInfo, ...] = ()
    k_chosen: dict[int, int] = field(default_factory=dict)
    em_iterations: dict[int, dict[int, int]] = field(default_factory=dict)
    timings_ms: dict[str, float] = field(default_factory=dict)
    n_objects: int = 0
    message: str = ""
    replica_id: str = ""

    def __post_init__(self) -> None:
        _request_id("request_id", self.request_id, nonempty=False)
        if self.schema_version != SCHEMA_VERSION:
            raise SchemaError("schema_version", f"is not {SCHEMA_VERSION!r} ({describe(self.schema_version)}); "
                                                f"this client speaks {SCHEMA_VERSION!r}")
        for name, typ in (("grasps", GraspInfo), ("candidates", CandidateInfo)):
            v = getattr(self, name)
            v = tuple(v) if isinstance(v, (list, tuple)) else v
            if not isinstance(v, tuple) or not all(isinstance(x, typ) for x in v):
                raise SchemaError(name, f"must be a sequence of {typ.__name__}")
            _set(self, name, v)
        _set(self, "k_chosen", _int_dict("k_chosen", self.k_chosen, 1, 1024))
        em = self.em_iterations
        if not isinstance(em, Mapping):
            raise SchemaError("em_iterations", "must be a mapping object id -> {K: iterations}")
        _set(self, "em_iterations", {
            _int("em_iterations.key", k, 0, 2**31): _int_dict(f"em_iterations[{k}]", v) for k, v in em.items()
        })
        t = self.timings_ms
        if not isinstance(t, Mapping):
            raise SchemaError("timings_ms", "must be a mapping stage -> milliseconds")
        tm: dict[str, float] = {}
        for k, v in t.items():
            if type(k) is not str or len(k) > 64:
                _str("timings_ms.key", k, 64)
            tm[k] = v if type(v) is float and 0.0 <= v < math.inf else _nonneg(f"timings_ms.{k}", v)
        _set(self, "timings_ms", tm)
        _set(self, "n_objects", _int("n_objects", self.n_objects, 0, 2**31))
        _str("message", self.message)
        _str("replica_id", self.replica_id, MAX_ID_CHARS)

    @property
    def best(self) -> GraspInfo | None:
        """The top-ranked grasp, or None."""
        return self.grasps[0] if self.grasps else None

    @property
    def viable(self) -> bool:
        return any(g.viable for g in self.grasps)


@dataclass(frozen=True)
class ErrorInfo:
    """An error body ``{code, message, field}``; ``code`` is one of :data:`ERROR_CODES`."""

    code: str
    message: str
    field: str | None = None

    def __post_init__(self) -> None:
        if self.code not in ERROR_CODES:
            raise SchemaError("code", f"unknown error code ({describe(self.code)}); one of {', '.join(ERROR_CODES)}")
        _str("message", self.message)
        if self.field is not None:
            _str("field", self.field, 256)
