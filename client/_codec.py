"""The two encodings of the wire schema (re-exported by :mod:`client.schema`).

JSON (``application/json``): one object; images are
``{"encoding", "width", "height", "data": <base64>}``. Optional request keys
may be omitted or ``null``; unknown keys are refused (nothing is silently
dropped); ``NaN``/``Infinity`` literals are refused.

Binary (``application/x-grasp-v1``), all integers little-endian::

    0   4  magic b"GRSP"
    4   2  format version (u16) = 1
    6   1  kind (u8): 1 request, 2 response, 3 error
    7   1  flags (u8) = 0
    8   4  header length H (u32)
    12  H  JSON header, UTF-8, padded with spaces so the buffer section starts
           on a 64-byte boundary; same keys as the JSON encoding, except that
           an image is {"encoding","width","height","offset","length"} and the
           header holds "buffers_length"
    12+H   buffer section: raw image bytes at the given offsets (relative to
           the section start, 64-byte aligned by the encoder), exactly
           "buffers_length" bytes long.

Decoding gives zero-copy ``memoryview`` slices of the input for image data.
Every failure raises :class:`client.errors.SchemaError` naming the field.
"""

from __future__ import annotations

import json
import re
import struct
from collections.abc import Callable
from typing import Any

from fuzzygrasp.client._fields import describe
from fuzzygrasp.client._plans import (
    _IMAGE_BINARY_KEYS,
    _IMAGE_DATA,
    ImageIn,
    _encode,
    _error_from,
    _image_from_json,
    _image_json,
    _image_meta,
    _make,
    _obj,
    _plan,
    _request_from,
    _response_from,
)
from fuzzygrasp.client._types import (
    _RAW_DTYPES,
    MAX_SIDE_PX,
    PARAM_NAME_RE,
    RAW_ENCODINGS,
    ErrorInfo,
    Image,
    PlanRequest,
    PlanResponse,
)
from fuzzygrasp.client.errors import SchemaError

CONTENT_TYPE_JSON = "application/json"
CONTENT_TYPE_BINARY = "application/x-grasp-v1"
JSON_MEDIA_TYPES = (CONTENT_TYPE_JSON, "text/json", "text/plain")  # what a JSON body may be labelled
REQUEST_MEDIA_TYPES = (CONTENT_TYPE_BINARY, *JSON_MEDIA_TYPES)  # the media types a plan request may carry
# Same host only: a zenoh query to a planner worker's own key may carry, instead of the request, a
# JSON reference {"name", "offset", "length", "content_type"} to a POSIX shared-memory segment
# /dev/shm/<name> that holds it (see the worker's reader for what it accepts).
SHM_REF_CONTENT_TYPE = "application/x-grasp-shmref-v1"
SHM_REF_NAME_RE = re.compile(r"^grasp-[A-Za-z0-9_.-]{1,200}$")
MAGIC = b"GRSP"
FORMAT_VERSION = 1
KIND_REQUEST, KIND_RESPONSE, KIND_ERROR = 1, 2, 3
_KIND_NAMES = {KIND_REQUEST: "request", KIND_RESPONSE: "response", KIND_ERROR: "error"}
_PREFIX = struct.Struct("<4sHBBI")
_ALIGN = 64
MAX_HEADER_BYTES = 1 << 20
_RAW_BYTES_PER_PX = {enc: ch * _RAW_DTYPES[enc].itemsize for enc, (ch, _dt) in RAW_ENCODINGS.items()}
_new = object.__new__


def _reject_constant(name: str) -> Any:
    raise SchemaError("body", f"contains {name}; JSON numbers must be finite (send null where allowed)")


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    d = dict(pairs)
    if len(d) != len(pairs):
        seen: set[str] = set()
        for k, _ in pairs:
            if k in seen:
                name = k if PARAM_NAME_RE.fullmatch(k) else "body"
                raise SchemaError(name, "a key appears twice in one JSON object; send it once")
            seen.add(k)
    return d


# what json.dumps(obj, separators=..., allow_nan=False) / json.loads(text, parse_constant=...,
# object_pairs_hook=...) build on every call
_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False)
_DECODER = json.JSONDecoder(parse_constant=_reject_constant, object_pairs_hook=_pairs)


def _loads(raw: bytes | memoryview, where: str = "body") -> Any:
    try:
        text = bytes(raw).decode("utf-8")
    except UnicodeDecodeError as e:
        raise SchemaError(where, f"is not UTF-8 ({e.reason} at byte {e.start}); send UTF-8 JSON") from None
    try:
        return _DECODER.decode(text)
    except SchemaError:
        raise
    except json.JSONDecodeError as e:
        raise SchemaError(where, f"is not valid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    except RecursionError:
        raise SchemaError(where, "is nested too deeply") from None
    except ValueError as e:  # e.g. integer string too long
        raise SchemaError(where, f"is not valid JSON: {e}") from None


def _as_buffer(data: Any) -> memoryview:
    if isinstance(data, (bytes, bytearray)):
        return memoryview(data)
    if isinstance(data, memoryview):
        return data if (data.format == "B" and data.ndim == 1) else data.cast("B")
    raise SchemaError("body", f"must be bytes, got {type(data).__name__}")


def media_type(content_type: str | None) -> str | None:
    """``"application/json; charset=utf-8"`` → ``"application/json"``; None/"" → None."""
    if content_type is None:
        return None
    if not isinstance(content_type, str):
        raise SchemaError("content_type", f"must be a string, got {type(content_type).__name__}")
    mt = content_type.split(";", 1)[0].strip().lower()
    return mt or None


def _is_binary(buf: memoryview, content_type: str | None) -> bool:
    mt = media_type(content_type)
    if mt is None:
        return bytes(buf[:4]) == MAGIC
    if mt == CONTENT_TYPE_BINARY:
        if bytes(buf[:1]) == b"{":
            raise SchemaError(
                "content_type",
                f"says {CONTENT_TYPE_BINARY} but the body looks like JSON; send Content-Type: {CONTENT_TYPE_JSON}",
            )
        return True
    if mt in JSON_MEDIA_TYPES:
        if bytes(buf[:4]) == MAGIC:
            raise SchemaError(
                "content_type",
                f"says {mt} but the body is a binary {CONTENT_TYPE_BINARY} message; "
                f"send Content-Type: {CONTENT_TYPE_BINARY}",
            )
        return False
    raise SchemaError("content_type", f"unsupported content type; use {CONTENT_TYPE_JSON} or {CONTENT_TYPE_BINARY}")


# ================================================================= binary frame
def _frame_parts(kind: int, header: dict[str, Any], buffers: list[Any]) -> list[Any]:
    h = _ENCODER.encode(header).encode("utf-8")
    h += b" " * ((-(_PREFIX.size + len(h))) % _ALIGN)
    return [_PREFIX.pack(MAGIC, FORMAT_VERSION, kind, 0, len(h)), h, *buffers]


def _frame(kind: int, header: dict[str, Any], buffers: list[Any]) -> bytes:
    return b"".join(_frame_parts(kind, header, buffers))


def _unframe(data: Any, want_kind: int) -> tuple[dict[str, Any], memoryview]:
    buf = _as_buffer(data)
    n = len(buf)
    if n < _PREFIX.size:
        raise SchemaError("body", f"is {n} bytes, shorter than the {_PREFIX.size}-byte binary prefix (truncated?)")
    magic, version, kind, flags, hlen = _PREFIX.unpack_from(buf, 0)
    if magic != MAGIC:
        raise SchemaError("body", f"bad magic: binary messages start with {MAGIC!r} (or send {CONTENT_TYPE_JSON})")
    if version != FORMAT_VERSION:
        raise SchemaError("format_version", f"is {version}; this side speaks binary format {FORMAT_VERSION}")
    if kind != want_kind:
        raise SchemaError("kind", f"is {_KIND_NAMES.get(kind, kind)}; expected a {_KIND_NAMES[want_kind]} message")
    if flags != 0:
        raise SchemaError("flags", f"is {flags}; no flags are defined in format {FORMAT_VERSION}, send 0")
    if hlen > MAX_HEADER_BYTES:
        raise SchemaError("header_length", f"is {hlen} bytes; the limit is {MAX_HEADER_BYTES}")
    start = _PREFIX.size + hlen
    if start > n:
        raise SchemaError("header_length", f"says {hlen} bytes but only {n - _PREFIX.size} follow (truncated?)")
    header = _loads(buf[_PREFIX.size : start], "header")
    if not isinstance(header, dict):
        raise SchemaError("header", f"must be a JSON object, got {type(header).__name__}")
    section = buf[start:]
    bl = header.pop("buffers_length", None)
    if isinstance(bl, bool) or not isinstance(bl, int):
        raise SchemaError("buffers_length", "is missing or not an integer; the binary header must say it")
    if bl != len(section):
        raise SchemaError(
            "buffers_length",
            f"says {bl} bytes but {len(section)} follow the header "
            f"({'truncated' if bl > len(section) else 'trailing bytes'}?)",
        )
    return header, section


def _image_from_section(section: memoryview) -> ImageIn:
    def image_in(path: str, d: Any) -> Image:
        d = _obj(d, path, _IMAGE_BINARY_KEYS)
        off, ln = d.pop("offset"), d.pop("length")
        for k, v in (("offset", off), ("length", ln)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise SchemaError(f"{path}.{k}", f"must be a non-negative integer, got {describe(v)}")
        if off + ln > len(section):
            raise SchemaError(
                f"{path}.length", f"bytes {off}..{off + ln} run past the {len(section)}-byte buffer section"
            )
        d[_IMAGE_DATA] = section[off : off + ln]
        return _make(path, _plan(Image), d)

    return image_in


def _fast_image_from_section(section: memoryview, image_in: ImageIn) -> ImageIn:
    """``image_in`` for the compiled decoder: a raw image whose header is valid as it is becomes its
    Image here (the checks of ``image_in`` and ``Image.__post_init__``, inline); anything else goes to
    ``image_in`` on a copy of the dict."""
    n = len(section)

    def fast_image_in(path: str, d: Any) -> Image:
        if len(d) == 5:
            enc, w, h = d.get("encoding"), d.get("width"), d.get("height")
            off, ln = d.get("offset"), d.get("length")
            px = _RAW_BYTES_PER_PX.get(enc) if type(enc) is str else None
            if (
                px is not None
                and type(w) is int
                and type(h) is int
                and type(off) is int
                and type(ln) is int
                and 1 <= w <= MAX_SIDE_PX
                and 1 <= h <= MAX_SIDE_PX
                and 0 <= off
                and ln == w * h * px
                and off + ln <= n
            ):
                img: Any = _new(Image)
                img.__dict__.update({"encoding": enc, "width": w, "height": h, "data": section[off : off + ln]})
                return img
        return image_in(path, dict(d))

    return fast_image_in


# ================================================================= public API
def _guarded(fn: Callable[..., Any], data: Any, content_type: str | None, what: str) -> Any:
    """Make sure only SchemaError escapes a decoder, whatever the bytes."""
    try:
        return fn(data, content_type)
    except SchemaError:
        raise
    except (MemoryError, RecursionError) as e:
        raise SchemaError("body", f"undecodable {what}: {type(e).__name__}") from None
    except Exception as e:  # pragma: no cover - would be a bug; still a typed error for the caller
        raise SchemaError("body", f"undecodable {what}: {type(e).__name__}") from None


def encode_request(req: PlanRequest, binary: bool = True) -> bytes:
    """Encode a :class:`PlanRequest`; ``binary`` picks ``application/x-grasp-v1`` over JSON.

    The binary result is one contiguous ``bytes``: building it is one copy of
    the image data (memory bandwidth bound). :func:`encode_request_parts`
    gives the same bytes as a list of buffers without that copy.
    """
    if not isinstance(req, PlanRequest):
        raise SchemaError("request", f"must be a PlanRequest, got {type(req).__name__}")
    if not binary:
        return _ENCODER.encode(_encode(req, _image_json)).encode("utf-8")
    return b"".join(encode_request_parts(req))


def encode_request_parts(req: PlanRequest) -> list[bytes | memoryview]:
    """The binary encoding as buffers whose concatenation is ``encode_request(req, True)``.

    Zero-copy: the image buffers are the request's own (for scatter-gather
    writes, e.g. ``socket.sendmsg`` or a streaming HTTP body).
    """
    if not isinstance(req, PlanRequest):
        raise SchemaError("request", f"must be a PlanRequest, got {type(req).__name__}")
    buffers: list[Any] = []
    pos = 0

    def image_out(path: str, img: Image) -> dict[str, Any]:
        nonlocal pos
        pad = (-pos) % _ALIGN
        if pad:
            buffers.append(b"\0" * pad)
            pos += pad
        d = _image_meta(img)
        d["offset"], d["length"] = pos, len(img.data)
        buffers.append(img.data)
        pos += len(img.data)
        return d

    header = _encode(req, image_out)
    header["buffers_length"] = pos
    return _frame_parts(KIND_REQUEST, header, buffers)


def _decode_request(data: Any, content_type: str | None = None) -> PlanRequest:
    """Decode a request; ``content_type`` None sniffs the binary magic. Raises only SchemaError."""
    buf = _as_buffer(data)
    if _is_binary(buf, content_type):
        header, section = _unframe(buf, KIND_REQUEST)
        image_in = _image_from_section(section)
        return _request_from(header, image_in, _fast_image_from_section(section, image_in))
    return _request_from(_loads(buf), _image_from_json)


def encode_response(resp: PlanResponse, binary: bool = True) -> bytes:
    """Encode a :class:`PlanResponse` (binary: the frame with a JSON header and no buffers)."""
    if not isinstance(resp, PlanResponse):
        raise SchemaError("response", f"must be a PlanResponse, got {type(resp).__name__}")
    d = _encode(resp, _image_json)
    if not binary:
        return _ENCODER.encode(d).encode("utf-8")
    d["buffers_length"] = 0
    return _frame(KIND_RESPONSE, d, [])


def _decode_response(data: Any, content_type: str | None = None) -> PlanResponse:
    """Decode a response; ``content_type`` None sniffs the binary magic. Raises only SchemaError."""
    buf = _as_buffer(data)
    if _is_binary(buf, content_type):
        header, _ = _unframe(buf, KIND_RESPONSE)
        return _response_from(header)
    return _response_from(_loads(buf))


def encode_error(err: ErrorInfo, binary: bool = False) -> bytes:
    """Encode an :class:`ErrorInfo`; JSON by default (errors are small; zenoh replies use JSON)."""
    if not isinstance(err, ErrorInfo):
        raise SchemaError("error", f"must be an ErrorInfo, got {type(err).__name__}")
    d = _encode(err, _image_json)
    if not binary:
        return _ENCODER.encode(d).encode("utf-8")
    d["buffers_length"] = 0
    return _frame(KIND_ERROR, d, [])


def _decode_error(data: Any, content_type: str | None = None) -> ErrorInfo:
    """Decode an error body (JSON or binary; None sniffs). Raises only SchemaError."""
    buf = _as_buffer(data)
    if _is_binary(buf, content_type):
        header, _ = _unframe(buf, KIND_ERROR)
        return _error_from(header)
    return _error_from(_loads(buf))


def decode_request(data: bytes | bytearray | memoryview, content_type: str | None = None) -> PlanRequest:
    """Decode a :class:`PlanRequest` from ``data``.

    ``content_type`` picks the encoding (parameters such as ``; charset=utf-8``
    are ignored); ``None`` sniffs the binary magic. Binary image data are
    zero-copy views into ``data``. Raises only :class:`SchemaError`.
    """
    return _guarded(_decode_request, data, content_type, "request")


def decode_response(data: bytes | bytearray | memoryview, content_type: str | None = None) -> PlanResponse:
    """Decode a :class:`PlanResponse`; see :func:`decode_request`. Raises only :class:`SchemaError`."""
    return _guarded(_decode_response, data, content_type, "response")


def decode_error(data: bytes | bytearray | memoryview, content_type: str | None = None) -> ErrorInfo:
    """Decode an :class:`ErrorInfo` body (JSON or binary). Raises only :class:`SchemaError`."""
    return _guarded(_decode_error, data, content_type, "error")
