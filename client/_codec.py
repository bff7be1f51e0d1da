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

import base64
import binascii
import json
import re
import struct
from typing import Any, Callable

from fuzzygrasp.client._types import (
    PARAM_NAME_RE,
    SCHEMA_VERSION,
    CandidateInfo,
    ErrorInfo,
    GraspInfo,
    GripperSpec,
    Image,
    Intrinsics,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
    describe,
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

_IMAGE_FIELDS = ("rgb", "depth", "background_rgb", "background_depth", "mask")


# ================================================================= helpers
def _reprefix(path: str, e: SchemaError) -> SchemaError:
    """Rewrite a dataclass-local field name ("rect.width_px") under ``path`` ("grasps[2].rect")."""
    if not path:
        return e
    f = e.field
    new = path + f[f.index("."):] if "." in f else path
    return SchemaError(new, e.message)


def _build(path: str, cls: type, **kw: Any) -> Any:
    try:
        return cls(**kw)
    except SchemaError as e:
        raise _reprefix(path, e) from None
    except TypeError as e:  # a positional/keyword mismatch cannot happen with checked keys, but be safe
        raise SchemaError(path or cls.__name__, f"cannot build {cls.__name__}: {e}") from None


_ALLOWED: dict[tuple[tuple[str, ...], tuple[str, ...]], frozenset[str]] = {}


def _obj(d: Any, path: str, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, Any]:
    where = path or "body"
    if not isinstance(d, dict):
        raise SchemaError(where, f"must be a JSON object, got {type(d).__name__}")
    for k in required:
        if k not in d:
            raise SchemaError(f"{path}.{k}" if path else k, "is missing; it is required")
    allowed = _ALLOWED.get((required, optional))
    if allowed is None:
        allowed = _ALLOWED[(required, optional)] = frozenset(required) | frozenset(optional)
    if not allowed.issuperset(d):
        for k in d:
            if k not in allowed:
                # the key is named only when it is a plain name (never repeat arbitrary input)
                name = k if PARAM_NAME_RE.fullmatch(k) else "<a key that is not a plain name>"
                raise SchemaError(
                    f"{path}.{name}" if path else name,
                    f"unknown field; remove it or fix the spelling (known: {', '.join(sorted(allowed))})",
                )
    return d


def _list(v: Any, path: str) -> list[Any]:
    if not isinstance(v, list):
        raise SchemaError(path, f"must be a JSON array, got {type(v).__name__}")
    return v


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
            raise SchemaError("content_type", f"says {CONTENT_TYPE_BINARY} but the body looks like JSON; "
                                              f"send Content-Type: {CONTENT_TYPE_JSON}")
        return True
    if mt in JSON_MEDIA_TYPES:
        if bytes(buf[:4]) == MAGIC:
            raise SchemaError("content_type", f"says {mt} but the body is a binary {CONTENT_TYPE_BINARY} message; "
                                              f"send Content-Type: {CONTENT_TYPE_BINARY}")
        return False
    raise SchemaError("content_type", f"unsupported content type; use {CONTENT_TYPE_JSON} or {CONTENT_TYPE_BINARY}")


# ================================================================= to dicts
ImageOut = Callable[[str, Image], dict[str, Any]]


def _image_json(path: str, img: Image) -> dict[str, Any]:
    return {
        "encoding": img.encoding,
        "width": img.width,
        "height": img.height,
        "data": base64.b64encode(img.data).decode("ascii"),
    }


_GRIPPER_FIELDS = ("max_opening_m", "plate_width_m", "plate_length_m", "finger_depth_m", "clearance_m")


def _request_dict(req: PlanRequest, image_out: ImageOut) -> dict[str, Any]:
    i = req.intrinsics
    d: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "request_id": req.request_id}
    for name in _IMAGE_FIELDS:
        img = getattr(req, name)
        if img is not None:
            d[name] = image_out(name, img)
    d["intrinsics"] = {"fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy, "width": i.width, "height": i.height}
    if req.gripper is not None:
        g = req.gripper
        d["gripper"] = {name: getattr(g, name) for name in _GRIPPER_FIELDS}
    d["params"] = dict(req.params)
    d["deadline_ms"] = req.deadline_ms
    d["depth_scale_m"] = req.depth_scale_m
    return d


def _rect_dict(r: RectPx) -> dict[str, Any]:
    return {"center_px": list(r.center_px), "angle_rad": r.angle_rad, "width_px": r.width_px, "height_px": r.height_px}


def _response_dict(resp: PlanResponse) -> dict[str, Any]:
    return {
        "schema_version": resp.schema_version,
        "request_id": resp.request_id,
        "grasps": [
            {
                "position_m": list(g.position_m),
                "quaternion_xyzw": list(g.quaternion_xyzw),
                "width_m": g.width_m,
                "quality": g.quality,
                "object_id": g.object_id,
                "viable": g.viable,
                "rect": _rect_dict(g.rect),
                "k": g.k,
                "component": g.component,
                "frame_id": g.frame_id,
            }
            for g in resp.grasps
        ],
        "candidates": [
            {
                "rect": _rect_dict(c.rect),
                "quality": c.quality,
                "k": c.k,
                "component": c.component,
                "object_id": c.object_id,
                "width_m": c.width_m,
                "failures": [{"rule": f.rule, "value": f.value, "limit": f.limit, "message": f.message} for f in c.failures],
            }
            for c in resp.candidates
        ],
        "k_chosen": {str(k): v for k, v in resp.k_chosen.items()},
        "em_iterations": {str(k): {str(kk): vv for kk, vv in v.items()} for k, v in resp.em_iterations.items()},
        "timings_ms": dict(resp.timings_ms),
        "n_objects": resp.n_objects,
        "message": resp.message,
        "replica_id": resp.replica_id,
    }


def _error_dict(err: ErrorInfo) -> dict[str, Any]:
    return {"code": err.code, "message": err.message, "field": err.field}


# ================================================================= from dicts
ImageIn = Callable[[str, Any], Image]


def _image_from_json(path: str, d: Any) -> Image:
    d = _obj(d, path, ("encoding", "width", "height", "data"))
    s = d["data"]
    if not isinstance(s, str):
        raise SchemaError(f"{path}.data", f"must be a base64 string, got {type(s).__name__}")
    try:
        raw = base64.b64decode(s, validate=True)
    except (binascii.Error, ValueError) as e:
        raise SchemaError(f"{path}.data", f"is not valid base64 ({e}); send standard base64 with padding") from None
    return _build(path, Image, encoding=d["encoding"], width=d["width"], height=d["height"], data=raw)


def _key_int(path: str, k: str) -> int:
    if not (isinstance(k, str) and k.isascii() and k.isdigit() and len(k) <= 10):
        raise SchemaError(path, f"keys must be object ids written as decimal strings, got {describe(k)}")
    return int(k)


def _int_map(d: Any, path: str) -> dict[int, Any]:
    if not isinstance(d, dict):
        raise SchemaError(path, f"must be a JSON object, got {type(d).__name__}")
    return {_key_int(path, k): v for k, v in d.items()}


def _request_from(d: Any, image_in: ImageIn, extra: tuple[str, ...] = ()) -> PlanRequest:
    d = _obj(
        d, "", ("request_id", "rgb", "depth", "intrinsics"),
        ("schema_version", "background_rgb", "background_depth", "mask", "gripper", "params", "deadline_ms",
         "depth_scale_m") + extra,
    )
    if "schema_version" in d and d["schema_version"] != SCHEMA_VERSION:
        raise SchemaError("schema_version", f"is not {SCHEMA_VERSION!r} ({describe(d['schema_version'])}); "
                                            f"this service speaks {SCHEMA_VERSION!r}")
    kw: dict[str, Any] = {"request_id": d["request_id"]}
    for name in _IMAGE_FIELDS:
        v = d.get(name)
        if v is not None:
            kw[name] = image_in(name, v)
    intr = _obj(d["intrinsics"], "intrinsics", ("fx", "fy", "cx", "cy", "width", "height"))
    kw["intrinsics"] = _build("intrinsics", Intrinsics, **intr)
    if d.get("gripper") is not None:
        g = _obj(d["gripper"], "gripper", (), _GRIPPER_FIELDS)
        kw["gripper"] = _build("gripper", GripperSpec, **g)
    if d.get("params") is not None:
        kw["params"] = d["params"]
    for k in ("deadline_ms", "depth_scale_m"):
        if d.get(k) is not None:
            kw[k] = d[k]
    return _build("", PlanRequest, **kw)


def _rect_from(d: Any, path: str) -> RectPx:
    d = _obj(d, path, ("center_px", "angle_rad", "width_px", "height_px"))
    return _build(path, RectPx, **d)


def _response_from(d: Any) -> PlanResponse:
    d = _obj(
        d, "", ("schema_version", "request_id", "grasps", "candidates"),
        ("k_chosen", "em_iterations", "timings_ms", "n_objects", "message", "replica_id"),
    )
    if d["schema_version"] != SCHEMA_VERSION:
        raise SchemaError("schema_version", f"is not {SCHEMA_VERSION!r} ({describe(d['schema_version'])}); "
                                            f"this client speaks {SCHEMA_VERSION!r}")
    grasps = []
    for i, g in enumerate(_list(d["grasps"], "grasps")):
        p = f"grasps[{i}]"
        g = _obj(g, p, ("position_m", "quaternion_xyzw", "width_m", "quality", "object_id", "viable", "rect", "k",
                        "component"), ("frame_id",))
        g = dict(g, rect=_rect_from(g["rect"], f"{p}.rect"))
        grasps.append(_build(p, GraspInfo, **g))
    cands = []
    for i, c in enumerate(_list(d["candidates"], "candidates")):
        p = f"candidates[{i}]"
        c = _obj(c, p, ("rect", "quality", "k", "component", "object_id", "width_m"), ("failures",))
        fails = []
        for j, f in enumerate(_list(c.get("failures", []), f"{p}.failures")):
            fp = f"{p}.failures[{j}]"
            fails.append(_build(fp, RuleFailureInfo, **_obj(f, fp, ("rule", "value", "limit", "message"))))
        c = dict(c, rect=_rect_from(c["rect"], f"{p}.rect"), failures=tuple(fails))
        cands.append(_build(p, CandidateInfo, **c))
    kw: dict[str, Any] = {k: d[k] for k in ("request_id", "schema_version", "timings_ms", "n_objects", "message",
                                            "replica_id") if k in d}
    if "k_chosen" in d:
        kw["k_chosen"] = _int_map(d["k_chosen"], "k_chosen")
    if "em_iterations" in d:
        kw["em_iterations"] = {k: _int_map(v, f"em_iterations.{k}") for k, v in _int_map(d["em_iterations"], "em_iterations").items()}
    return _build("", PlanResponse, grasps=tuple(grasps), candidates=tuple(cands), **kw)


def _error_from(d: Any) -> ErrorInfo:
    d = _obj(d, "", ("code", "message"), ("field",))
    return _build("", ErrorInfo, **d)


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
    header = _loads(buf[_PREFIX.size:start], "header")
    if not isinstance(header, dict):
        raise SchemaError("header", f"must be a JSON object, got {type(header).__name__}")
    section = buf[start:]
    bl = header.pop("buffers_length", None)
    if isinstance(bl, bool) or not isinstance(bl, int):
        raise SchemaError("buffers_length", "is missing or not an integer; the binary header must say it")
    if bl != len(section):
        raise SchemaError("buffers_length", f"says {bl} bytes but {len(section)} follow the header "
                                            f"({'truncated' if bl > len(section) else 'trailing bytes'}?)")
    return header, section


def _image_from_section(section: memoryview) -> ImageIn:
    def image_in(path: str, d: Any) -> Image:
        d = _obj(d, path, ("encoding", "width", "height", "offset", "length"))
        off, ln = d["offset"], d["length"]
        for k, v in (("offset", off), ("length", ln)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise SchemaError(f"{path}.{k}", f"must be a non-negative integer, got {describe(v)}")
        if off + ln > len(section):
            raise SchemaError(f"{path}.length", f"bytes {off}..{off + ln} run past the {len(section)}-byte buffer section")
        return _build(path, Image, encoding=d["encoding"], width=d["width"], height=d["height"],
                      data=section[off:off + ln])
    return image_in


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
        return _ENCODER.encode(_request_dict(req, _image_json)).encode("utf-8")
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
        d = {"encoding": img.encoding, "width": img.width, "height": img.height, "offset": pos, "length": len(img.data)}
        buffers.append(img.data)
        pos += len(img.data)
        return d

    header = _request_dict(req, image_out)
    header["buffers_length"] = pos
    return _frame_parts(KIND_REQUEST, header, buffers)


def _decode_request(data: Any, content_type: str | None = None) -> PlanRequest:
    """Decode a request; ``content_type`` None sniffs the binary magic. Raises only SchemaError."""
    buf = _as_buffer(data)
    if _is_binary(buf, content_type):
        header, section = _unframe(buf, KIND_REQUEST)
        return _request_from(header, _image_from_section(section))
    return _request_from(_loads(buf), _image_from_json)


def encode_response(resp: PlanResponse, binary: bool = True) -> bytes:
    """Encode a :class:`PlanResponse` (binary: the frame with a JSON header and no buffers)."""
    if not isinstance(resp, PlanResponse):
        raise SchemaError("response", f"must be a PlanResponse, got {type(resp).__name__}")
    d = _response_dict(resp)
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
    d = _error_dict(err)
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
