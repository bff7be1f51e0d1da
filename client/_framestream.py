"""Frame streams from the SDK: :meth:`GraspClient.stream` and :meth:`AsyncGraspClient.stream`.

The sender's side of :mod:`fuzzygrasp.client.stream`. A stream holds its camera's liveliness
token, puts each frame at once and keeps the newest unread result: one not read before a newer
one arrives is dropped. Decided here:

* A put never waits for planning, only for the frame to be handed to the link (congestion
  control BLOCK): with zenoh's DROP a burst loses its newest frames, the ones that matter; the
  service, not the network, drops the stale ones.

* ``dropped`` is counted from the sequence numbers this stream sent: every frame between the
  previous result read and this one, whatever dropped it (the service planning a newer frame,
  the network, a hand-over between replicas, a slow reader).
* Only results of frames this stream sent (sequence and stamp) and newer than the last one
  read are taken: another sender's or an earlier stream's results on the same key are ignored.
* Responses are decoded by the reader, not on zenoh's thread.
"""

from __future__ import annotations

import asyncio
import collections
import threading
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzygrasp.client._zenoh import _callback
from fuzzygrasp.client.errors import InvalidRequest, SchemaError, Timeout
from fuzzygrasp.client.schema import (
    ErrorInfo,
    GripperSpec,
    Image,
    Intrinsics,
    ParamValue,
    PlanRequest,
    check_request,
    decode_response,
    encode_request,
)
from fuzzygrasp.client.stream import (
    MAX_SEQUENCE,
    StreamFrameInfo,
    StreamResult,
    StreamResultInfo,
    check_camera,
    decode_result_info,
    encode_info,
    results_key,
    stream_key,
)

if TYPE_CHECKING:
    from fuzzygrasp.client._client import _Base

__all__ = ["AsyncFrameStream", "FrameStream"]

SENT_MEMORY = 4096  # frames whose (sequence, stamp) are remembered to match their results


def _stamp(stamp_ns: Any) -> int:
    if isinstance(stamp_ns, bool) or not isinstance(stamp_ns, (int, np.integer)) or not 0 <= stamp_ns <= MAX_SEQUENCE:
        raise InvalidRequest("stamp_ns", f"must be integer nanoseconds since the Unix epoch >= 0, got {stamp_ns!r}")
    return int(stamp_ns)


class _StreamBase:
    """What both streams share: the zenoh entities, sending, and the newest unread result."""

    def __init__(
        self,
        client: _Base,
        camera: str,
        intrinsics: Intrinsics,
        *,
        background_rgb: np.ndarray | Image | None,
        background_depth_m: np.ndarray | Image | None,
        gripper: GripperSpec | None,
        params: Mapping[str, ParamValue] | None,
        deadline_s: float | None,
    ) -> None:
        from fuzzygrasp.client._client import _depth, _image, build_request  # noqa: PLC0415 - _client imports us

        if client.transport_name != "zenoh":
            raise InvalidRequest("url", "frame streams need the zenoh transport; use 'zenoh' or 'zenoh://<endpoint>'")
        try:
            self.camera = check_camera(camera)
        except SchemaError as e:
            raise InvalidRequest(e.field, e.message) from None
        if not isinstance(intrinsics, Intrinsics):
            raise InvalidRequest("intrinsics", f"must be a client.Intrinsics, got {type(intrinsics).__name__}")
        self.intrinsics = intrinsics
        self._build = build_request
        self._bg_rgb = (
            None if background_rgb is None else _image("background_rgb", background_rgb, "rgb8", "uint8 HxWx3")
        )
        self._bg_depth = None if background_depth_m is None else _depth("background_depth_m", background_depth_m)
        self._gripper, self._params = gripper, dict(params or {})
        self.deadline_s = client.timeout_s if deadline_s is None else deadline_s
        self._binary = client.binary
        t = client._t
        self._shm = t.shm
        session, z = t.session, t.zenoh
        self._lock = threading.Lock()
        self._sent: collections.OrderedDict[int, int] = collections.OrderedDict()  # sequence -> stamp_ns
        self._next = 0
        self._first: int | None = None
        self._last: int | None = None  # the sequence of the last result read
        self._latest: tuple[StreamResultInfo, bytes, str, int] | None = None
        self.closed = False
        self.sent = 0
        self.superseded = 0  # results replaced by a newer one before they were read
        self.ignored = 0  # results not of this stream's frames, or older than one read
        key = stream_key(self.camera)
        self._token = session.liveliness().declare_token(key)
        self._pub = session.declare_publisher(
            key, encoding=client.content_type, congestion_control=z.CongestionControl.BLOCK
        )
        self._sub = session.declare_subscriber(results_key(self.camera), _callback(z, self._on_result))

    # ------------------------------------------------------------ sending
    def send(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        *,
        mask: np.ndarray | None = None,
        stamp_ns: int | None = None,
    ) -> int:
        """Put one frame (the stream's intrinsics, background, gripper and params); returns its sequence.

        ``stamp_ns``: its capture time, ns since the Unix epoch (default: now). Raises
        InvalidRequest for a bad input (nothing sent); never waits for planning.
        """
        stamp = time.time_ns() if stamp_ns is None else _stamp(stamp_ns)
        with self._lock:
            seq = self._next
        req = self._build(
            rgb,
            depth_m,
            self.intrinsics,
            background_rgb=self._bg_rgb,
            background_depth_m=self._bg_depth,
            mask=mask,
            gripper=self._gripper,
            params=self._params,
            deadline_s=self.deadline_s,
            request_id=f"{self.camera}-{seq}",
        )
        return self._put(req, stamp)

    def send_request(self, req: PlanRequest, *, stamp_ns: int | None = None) -> int:
        """Put a ready :class:`PlanRequest` as the next frame; returns its sequence."""
        stamp = time.time_ns() if stamp_ns is None else _stamp(stamp_ns)
        if not isinstance(req, PlanRequest):
            raise InvalidRequest("request", f"must be a PlanRequest, got {type(req).__name__}")
        try:
            check_request(req)
        except SchemaError as e:
            raise InvalidRequest(e.field, e.message) from None
        return self._put(req, stamp)

    def _put(self, req: PlanRequest, stamp: int) -> int:
        if self.closed:
            raise InvalidRequest("stream", "is closed")
        body = encode_request(req, self._binary)
        with self._lock:
            seq = self._next
            self._next += 1
            if self._first is None:
                self._first = seq
            self._sent[seq] = stamp
            while len(self._sent) > SENT_MEMORY:
                self._sent.popitem(last=False)
            self.sent += 1
        payload = self._shm.payload(body) if self._shm is not None else body
        self._pub.put(payload, attachment=encode_info(StreamFrameInfo(seq, stamp)))
        return seq

    def is_taken(self) -> bool:
        """Whether a replica subscribes to this stream's frames now."""
        status = self._pub.matching_status
        return bool(getattr(status, "matching", status))

    # ------------------------------------------------------------ results
    def _on_result(self, sample: Any) -> None:
        """On zenoh's thread: keep the result if it is the newest of this stream's frames."""
        received = time.time_ns()
        try:
            att = sample.attachment
            info = decode_result_info(att.to_bytes() if att is not None else None)
        except SchemaError:
            self.ignored += 1
            return
        with self._lock:
            newest = self._latest[0].sequence if self._latest is not None else self._last
            if self._sent.get(info.sequence) != info.stamp_ns or (newest is not None and info.sequence <= newest):
                self.ignored += 1
                return
            if self._latest is not None:
                self.superseded += 1
            self._latest = (info, sample.payload.to_bytes(), str(sample.encoding), received)
        self._wake()

    def _wake(self) -> None:
        raise NotImplementedError

    def poll(self) -> StreamResult | None:
        """The newest result not read yet, or None (never waits)."""
        with self._lock:
            item, self._latest = self._latest, None
            if item is None:
                return None
            info = item[0]
            before = self._last if self._last is not None else (self._first or 0) - 1
            self._last = info.sequence
        _, payload, encoding, received = item
        response, error = None, info.error
        if error is None:
            try:
                response = decode_response(payload, encoding or None)
            except SchemaError as e:
                error = ErrorInfo("internal", f"the result's response is undecodable: {e}", e.field)
        dropped = max(0, info.sequence - before - 1)
        return StreamResult(
            info.sequence, info.stamp_ns, dropped, response, error, received, info.held_ms, info.replica_id
        )

    def _close(self) -> None:
        if self.closed:
            return
        self.closed = True
        for x in (self._token, self._sub, self._pub):
            try:
                x.undeclare()
            except Exception:  # the session may be gone already
                pass
        self._wake()


class FrameStream(_StreamBase):
    """A blocking frame stream (:meth:`GraspClient.stream`). Example::

    with gc.stream("wrist", intr, background_rgb=bg_rgb, background_depth_m=bg_depth) as s:
        s.send(rgb, depth_m)               # from the camera's callback, at its rate
        for result in s:                   # the newest result each time; result.dropped says how many were skipped
            grasp = result.raise_for_error().best
    """

    def __init__(self, *args: Any, **kw: Any) -> None:
        self._cond = threading.Condition()
        super().__init__(*args, **kw)

    def _wake(self) -> None:
        with self._cond:
            self._cond.notify_all()

    def result(self, timeout_s: float | None = None) -> StreamResult:
        """The newest unread result, waiting up to ``timeout_s`` (default: the frames' deadline) for one.

        Raises :class:`Timeout` when none came, InvalidRequest when the stream is closed.
        """
        wait = self.deadline_s if timeout_s is None else timeout_s
        end = time.monotonic() + wait
        with self._cond:
            while True:
                r = self.poll()
                if r is not None:
                    return r
                if self.closed:
                    raise InvalidRequest("stream", "is closed")
                left = end - time.monotonic()
                if left <= 0:
                    raise Timeout(f"no result on stream {self.camera!r} within {wait:.3f} s")
                self._cond.wait(left)

    def wait_taken(self, timeout_s: float = 5.0) -> bool:
        """Wait until a replica takes the stream (subscribes to its frames); whether it did."""
        end = time.monotonic() + timeout_s
        while not self.is_taken():
            if time.monotonic() >= end:
                return False
            time.sleep(0.01)
        return True

    def __iter__(self) -> FrameStream:
        return self

    def __next__(self) -> StreamResult:
        if self.closed:
            raise StopIteration
        try:
            return self.result()
        except InvalidRequest:  # closed while waiting
            raise StopIteration from None

    def close(self) -> None:
        self._close()

    def __enter__(self) -> FrameStream:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class AsyncFrameStream(_StreamBase):
    """An asyncio frame stream (:meth:`AsyncGraspClient.stream`); made inside the running loop. Example::

    async with gc.stream("wrist", intr) as s:
        s.send(rgb, depth_m)               # not awaited: a put never waits for planning
        async for result in s:
            ...
    """

    def __init__(self, *args: Any, **kw: Any) -> None:
        self._loop = asyncio.get_running_loop()
        self._event = asyncio.Event()
        super().__init__(*args, **kw)

    def _wake(self) -> None:
        try:
            self._loop.call_soon_threadsafe(self._event.set)
        except RuntimeError:  # the loop is closed
            pass

    async def result(self, timeout_s: float | None = None) -> StreamResult:
        """As :meth:`FrameStream.result`, awaited."""
        wait = self.deadline_s if timeout_s is None else timeout_s
        end = time.monotonic() + wait
        while True:
            self._event.clear()
            r = self.poll()
            if r is not None:
                return r
            if self.closed:
                raise InvalidRequest("stream", "is closed")
            left = end - time.monotonic()
            if left <= 0:
                raise Timeout(f"no result on stream {self.camera!r} within {wait:.3f} s")
            try:
                await asyncio.wait_for(self._event.wait(), left)
            except TimeoutError:
                pass

    async def wait_taken(self, timeout_s: float = 5.0) -> bool:
        """As :meth:`FrameStream.wait_taken`, awaited."""
        end = time.monotonic() + timeout_s
        while not self.is_taken():
            if time.monotonic() >= end:
                return False
            await asyncio.sleep(0.01)
        return True

    def __aiter__(self) -> AsyncFrameStream:
        return self

    async def __anext__(self) -> StreamResult:
        if self.closed:
            raise StopAsyncIteration
        try:
            return await self.result()
        except InvalidRequest:
            raise StopAsyncIteration from None

    async def aclose(self) -> None:
        self._close()

    async def __aenter__(self) -> AsyncFrameStream:
        return self

    async def __aexit__(self, *exc: Any) -> None:
        self._close()
