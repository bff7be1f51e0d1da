"""The frame-stream protocol over Zenoh: its keys, its attachments, and which replica plans a stream.

A robot streams camera ``<camera>`` (1-64 characters of ``[A-Za-z0-9_.-]``) with any zenoh binding:

* it holds a liveliness token on ``grasp/v1/stream/<camera>`` while it streams;
* it puts each frame on ``grasp/v1/stream/<camera>``: the payload an encoded PlanRequest
  (the sample's encoding says binary or JSON), the attachment a :class:`StreamFrameInfo` in JSON;
* it subscribes to ``grasp/v1/stream/<camera>/grasps``: the payload the encoded PlanResponse
  (empty for an error), the attachment a :class:`StreamResultInfo` in JSON.

Replicas that plan streams hold ``grasp/v1/streamers/<replica_id>``; each stream is planned by
exactly one of them, :func:`owner_of` (rendezvous hashing of the camera over those ids), which
only it subscribes to: no claim to race for, and a stream moves when its owner's token goes.
The owner plans the newest frame whenever a planner is free; older ones are dropped, never
queued. The SDK's sender is :meth:`fuzzygrasp.client.GraspClient.stream` (a ``FrameStream``,
also importable from here, giving a :class:`StreamResult` per result). See docs/decisions.md, "Frame streams".
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from fuzzygrasp.client._codec import _ENCODER, _loads
from fuzzygrasp.client._plans import _decode, _encode, _image_json, _no_images
from fuzzygrasp.client._types import MAX_SEQUENCE, ErrorInfo, PlanResponse, StreamFrameInfo, StreamResultInfo
from fuzzygrasp.client.errors import PlanningError, SchemaError

__all__ = [
    "CAMERA_RE",
    "MAX_INFO_BYTES",
    "MAX_MESSAGE_CHARS",
    "MAX_SEQUENCE",
    "STREAMERS_PREFIX",
    "STREAM_PREFIX",
    "StreamFrameInfo",
    "StreamResult",
    "StreamResultInfo",
    "camera_of",
    "check_camera",
    "decode_frame_info",
    "decode_result_info",
    "encode_info",
    "owner_of",
    "results_key",
    "stream_key",
    "streamer_key",
]

STREAM_PREFIX = "grasp/v1/stream/"
STREAMERS_PREFIX = "grasp/v1/streamers/"
RESULTS_SUFFIX = "/grasps"
CAMERA_RE = re.compile(r"[A-Za-z0-9_.-]{1,64}")  # one key-expression chunk, like a replica id
MAX_INFO_BYTES = 8192  # an attachment longer than this is refused before it is decoded
MAX_MESSAGE_CHARS = 1000  # a result's error message is cut to this (so its attachment fits)


@dataclass(frozen=True)
class StreamResult:
    """The result of one frame of a stream.

    ``sequence``/``stamp_ns``: the frame it answers (as sent); ``dropped``: frames this stream
    sent since the previous result read that got none; ``response``: the grasps (None when
    ``error`` says why there are none); ``received_ns``: ``time.time_ns()`` when it arrived;
    ``held_ms``: how long the frame waited for a planner in the service; ``replica_id``: who planned it.
    """

    sequence: int
    stamp_ns: int
    dropped: int
    response: PlanResponse | None
    error: ErrorInfo | None
    received_ns: int
    held_ms: float
    replica_id: str

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def latency_ms(self) -> float:
        """From the frame's stamp to the result's arrival (one clock when sender and reader share a host)."""
        return (self.received_ns - self.stamp_ns) / 1e6

    def raise_for_error(self) -> PlanResponse:
        """The response, or :class:`PlanningError` with the service's error."""
        if self.error is not None or self.response is None:
            raise PlanningError(self.error or ErrorInfo("internal", "no response"), replica_id=self.replica_id)
        return self.response


def __getattr__(name: str) -> Any:
    """``FrameStream`` / ``AsyncFrameStream`` (what :meth:`GraspClient.stream` returns), loaded on first use."""
    if name in ("FrameStream", "AsyncFrameStream"):
        from fuzzygrasp.client import _framestream  # noqa: PLC0415 - it imports this module

        return getattr(_framestream, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def check_camera(camera: Any) -> str:
    """``camera`` if it is a valid stream name, else SchemaError naming ``camera``."""
    if not isinstance(camera, str) or not CAMERA_RE.fullmatch(camera):
        raise SchemaError("camera", "must be 1-64 characters of [A-Za-z0-9_.-] (it is a key-expression chunk)")
    return camera


def stream_key(camera: str) -> str:
    """Where frames of ``camera`` are put (and its sender's liveliness token)."""
    return STREAM_PREFIX + check_camera(camera)


def results_key(camera: str) -> str:
    """Where the results of ``camera``'s frames are put."""
    return stream_key(camera) + RESULTS_SUFFIX


def streamer_key(replica_id: str) -> str:
    """The liveliness token of a replica that plans streams."""
    return STREAMERS_PREFIX + replica_id


def camera_of(key: str) -> str | None:
    """The camera of a stream key (``grasp/v1/stream/<camera>``), or None."""
    if not key.startswith(STREAM_PREFIX):
        return None
    rest = key[len(STREAM_PREFIX) :]
    return rest if CAMERA_RE.fullmatch(rest) else None


def _weight(camera: str, replica_id: str) -> bytes:
    return hashlib.blake2b(f"{camera}\0{replica_id}".encode(), digest_size=8).digest()


def owner_of(camera: str, replica_ids: Iterable[str]) -> str | None:
    """The replica that plans ``camera``'s stream: the highest rendezvous weight (None: no replica).

    Every replica computes it from the same set of tokens, so they agree without talking; a new
    replica takes only the streams it now wins, a leaving one hands over only its own.
    """
    return max(replica_ids, key=lambda r: (_weight(camera, r), r), default=None)


def encode_info(info: StreamFrameInfo | StreamResultInfo) -> bytes:
    """The JSON attachment of a frame or a result (a result's error message cut to MAX_MESSAGE_CHARS)."""
    if not isinstance(info, (StreamFrameInfo, StreamResultInfo)):
        raise SchemaError("info", f"must be a StreamFrameInfo or StreamResultInfo, got {type(info).__name__}")
    if isinstance(info, StreamResultInfo) and info.error is not None and len(info.error.message) > MAX_MESSAGE_CHARS:
        cut = ErrorInfo(info.error.code, info.error.message[: MAX_MESSAGE_CHARS - 3] + "...", info.error.field)
        info = dataclasses.replace(info, error=cut)
    return _ENCODER.encode(_encode(info, _image_json)).encode("utf-8")


def _decode_info(cls: type, data: Any, what: str) -> Any:
    if data is None:
        raise SchemaError("attachment", f"is missing; a stream {what} carries a {cls.__name__} in JSON")
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise SchemaError("attachment", f"must be bytes, got {type(data).__name__}")
    if len(data) > MAX_INFO_BYTES:
        raise SchemaError("attachment", f"is {len(data)} bytes; a {cls.__name__} takes at most {MAX_INFO_BYTES}")
    try:
        return _decode(cls, _loads(bytes(data), "attachment"), "", _no_images)
    except SchemaError as e:
        if e.field == "body":  # the attachment as a whole
            raise SchemaError("attachment", e.message) from None
        raise
    except Exception as e:  # pragma: no cover - would be a bug; still a typed error
        raise SchemaError("attachment", f"undecodable {cls.__name__}: {type(e).__name__}") from None


def decode_frame_info(data: bytes | memoryview | None) -> StreamFrameInfo:
    """A frame's attachment; raises SchemaError naming the field."""
    return _decode_info(StreamFrameInfo, data, "frame")


def decode_result_info(data: bytes | memoryview | None) -> StreamResultInfo:
    """A result's attachment; raises SchemaError naming the field."""
    return _decode_info(StreamResultInfo, data, "result")
