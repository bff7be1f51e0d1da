"""Frame streams in the I/O process: plan the newest frame of each stream this replica owns.

Decided here (protocol: :mod:`fuzzygrasp.client.stream`):

* Ownership: the replica holds ``grasp/v1/streamers/<id>`` and subscribes to the frames of each
  live stream (a sender's liveliness token) that :func:`owner_of` gives it over the live
  streamer tokens; a stream it no longer wins is unsubscribed. The (un)subscribing runs on a
  thread of its own, never inside a zenoh callback.
* Latest wins: one frame of a stream is with the pool at a time (:data:`IN_FLIGHT_PER_STREAM`:
  two in parallel lose more frames to contention and to results overtaken by a newer one than
  they gain); a frame that arrives meanwhile replaces the one waiting (which is dropped, never
  queued), and the waiting frame goes to the pool when the result comes back. The received
  sample's bytes are read only when the frame goes to the pool.
* Results go out in sequence order (a result overtaken by a newer frame's is not published).
  ``dropped`` counts the sequence numbers skipped since the previous result; a sequence number
  lower than the newest seen starts the count afresh (a restarted sender). Results are put with
  congestion control DROP, so a subscriber that stops reading cannot stall the pool's
  completions; a result lost so is counted in the next one's ``dropped`` by the SDK.
* A frame that cannot be planned (too big, wrong media type, pool full) gets an error result;
  one whose attachment is unreadable has no sequence to answer and is logged and skipped.
* Bounded: at most :data:`MAX_SENDERS` live sender tokens are tracked (a token past the cap is
  ignored, logged, until it is declared again) and :data:`MAX_STREAMS` streams owned (each
  holds one waiting frame at most; a stream past that cap is logged and taken when one ends).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

import zenoh

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    REQUEST_MEDIA_TYPES,
    ErrorInfo,
    SchemaError,
    media_type,
)
from fuzzygrasp.client.stream import (
    STREAM_PREFIX,
    STREAMERS_PREFIX,
    StreamFrameInfo,
    StreamResultInfo,
    camera_of,
    decode_frame_info,
    encode_info,
    owner_of,
    results_key,
    stream_key,
    streamer_key,
)
from fuzzygrasp.service.runtime.log import log_event
from fuzzygrasp.service.runtime.metrics import Metrics
from fuzzygrasp.service.runtime.pool import JobTimeout, PoolUnavailable, WorkerPool
from fuzzygrasp.service.runtime.protocol import WorkerReply
from fuzzygrasp.service.transports.zenoh_common import dispose

__all__ = ["StreamServer"]

log = logging.getLogger("service.zenoh")
_LOG_EVERY = 100  # unreadable frames / ignored tokens: the first of each run of this many is logged
MAX_STREAMS = 16  # streams one replica plans at once (each may hold a frame of up to max_body_bytes)
MAX_SENDERS = 1024  # live sender tokens (cameras) one replica keeps track of
IN_FLIGHT_PER_STREAM = 1  # frames of one stream with the pool at once
_INFO_FIELDS = frozenset({"attachment", "sequence", "stamp_ns"})  # the field names a skipped frame may log
_RESULT_CONGESTION = zenoh.CongestionControl.DROP  # a subscriber that stops reading never stalls the pool


@dataclass
class _Frame:
    info: StreamFrameInfo
    payload: Any  # the sample's ZBytes, read when the frame goes to the pool
    content_type: str
    received: float  # perf_counter
    epoch: int


@dataclass
class _Stream:
    """One owned stream's state (guarded by :attr:`StreamServer._lock`)."""

    camera: str
    subscriber: Any = None
    waiting: _Frame | None = None
    with_pool: int = 0
    newest: int | None = None  # the highest sequence number received
    published: int | None = None  # the sequence number of the last result put
    first: int | None = None  # the first sequence number received in this epoch
    epoch: int = 0
    counts: dict[str, int] = field(default_factory=lambda: {"received": 0, "planned": 0, "superseded": 0})


class StreamServer:
    """The frame streams of one replica, on its I/O process's zenoh session (see the module docstring)."""

    def __init__(
        self,
        session: zenoh.Session,
        replica_id: str,
        pool: WorkerPool,
        metrics: Metrics,
        is_closing: Callable[[], bool],
        max_body_bytes: int,
    ) -> None:
        self.session = session
        self.replica_id = replica_id
        self.pool = pool
        self.metrics = metrics
        self.is_closing = is_closing
        self.max_body_bytes = max_body_bytes
        self.per_stream = IN_FLIGHT_PER_STREAM
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._streamers: set[str] = set()
        self._senders: set[str] = set()  # cameras with a live sender token (one sender per camera)
        self._owned: dict[str, _Stream] = {}
        self._with_pool = 0
        self._bad = 0
        self._ignored_senders = 0
        self._refused: set[str] = set()  # cameras this replica wins but has no room for (logged once)
        self._token: Any = None
        self._subs: list[Any] = []
        self._changed = threading.Event()
        self._stop = False
        self._thread: threading.Thread | None = None

    # ---------------------------------------------------------------- life
    def start(self) -> None:
        lv = self.session.liveliness()
        self._subs = [
            lv.declare_subscriber(STREAMERS_PREFIX + "*", _callback(self._on_streamer), history=True),
            lv.declare_subscriber(STREAM_PREFIX + "*", _callback(self._on_sender), history=True),
        ]
        self._token = lv.declare_token(streamer_key(self.replica_id))
        with self._lock:
            self._streamers.add(self.replica_id)
        for key, on in ((STREAMERS_PREFIX + "*", self._on_streamer), (STREAM_PREFIX + "*", self._on_sender)):
            try:  # seed now; the subscribers' history arrives asynchronously
                for reply in lv.get(key, timeout=0.5):
                    if reply.ok is not None:
                        on(reply.ok)
            except Exception:
                log.exception("stream discovery query failed")
        self._thread = threading.Thread(target=self._rebalance_loop, name="grasp-streams", daemon=True)
        self._thread.start()
        self._changed.set()

    def withdraw(self) -> None:
        """Stop taking streams: the streamer token goes (the others take over), frames are no longer read."""
        dispose(self._token, "undeclare")
        self._token = None
        with self._lock:
            self._streamers.discard(self.replica_id)
            owned, self._owned = self._owned, {}
            for st in owned.values():
                st.waiting = None
        for st in owned.values():
            dispose(st.subscriber, "undeclare")
        self._changed.set()

    def wait_idle(self, timeout: float) -> bool:
        end = time.monotonic() + timeout
        with self._lock:
            while self._with_pool:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._idle.wait(min(left, 0.1))
        return True

    def close(self) -> None:
        self.withdraw()
        self._stop = True
        self._changed.set()
        if self._thread is not None:
            self._thread.join(2.0)
        for s in self._subs:
            dispose(s, "undeclare")
        self._subs.clear()

    def owned(self) -> list[str]:
        """The cameras whose streams this replica plans now."""
        with self._lock:
            return sorted(self._owned)

    # ------------------------------------------------------------ ownership
    def _on_streamer(self, sample: Any) -> None:
        key = str(sample.key_expr)
        rid = key[len(STREAMERS_PREFIX) :]
        with self._lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                if rid != self.replica_id or self._token is None:
                    self._streamers.discard(rid)
            else:
                self._streamers.add(rid)
        self._changed.set()

    def _on_sender(self, sample: Any) -> None:
        camera = camera_of(str(sample.key_expr))
        if camera is None:
            return
        with self._lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._senders.discard(camera)
            elif camera in self._senders or len(self._senders) < MAX_SENDERS:
                self._senders.add(camera)
            else:
                self._ignored_senders += 1
                if self._ignored_senders % _LOG_EVERY == 1:
                    log_event(log, logging.WARNING, "stream senders at capacity", limit=MAX_SENDERS)
                return
        self._changed.set()

    def _rebalance_loop(self) -> None:
        while not self._stop:
            self._changed.wait(0.5)
            self._changed.clear()
            if self._stop:
                return
            try:
                self._rebalance()
            except Exception:  # the session may be closing; the next change retries
                log.exception("stream rebalance failed")

    def _rebalance(self) -> None:
        with self._lock:
            won: set[str] = set()
            if self._token is not None and not self.is_closing():
                won = {c for c in self._senders if owner_of(c, self._streamers) == self.replica_id}
            kept = sorted(won & self._owned.keys())  # a stream planned now keeps its place
            mine = set(kept + sorted(won - self._owned.keys())[: max(0, MAX_STREAMS - len(kept))])
            refused = won - mine - self._refused  # newly refused: logged once
            self._refused = won - mine
            gone = [self._owned.pop(c) for c in list(self._owned) if c not in mine]
            new = [c for c in mine if c not in self._owned]
            for st in gone:
                st.waiting = None
        for st in gone:
            dispose(st.subscriber, "undeclare")
            log_event(log, logging.INFO, "stream released", camera=st.camera, **st.counts)
        for camera in sorted(refused):
            log_event(log, logging.WARNING, "stream not taken: at capacity", camera=camera, limit=MAX_STREAMS)
        for camera in new:
            st = _Stream(camera)
            st.subscriber = self.session.declare_subscriber(stream_key(camera), _callback(self._frames_of(st)))
            with self._lock:
                if self._token is None or camera in self._owned:  # withdrawn meanwhile / a second pass
                    dispose(st.subscriber, "undeclare")
                    continue
                self._owned[camera] = st
            log_event(log, logging.INFO, "stream taken", camera=camera)

    # --------------------------------------------------------------- frames
    def _frames_of(self, st: _Stream) -> Callable[[Any], None]:
        return lambda sample: self._on_frame(st, sample)

    def _on_frame(self, st: _Stream, sample: Any) -> None:
        """On zenoh's thread: keep the frame as the stream's newest; send it on if a planner slot is free."""
        try:
            now = time.perf_counter()
            try:
                info = decode_frame_info(sample.attachment.to_bytes() if sample.attachment is not None else None)
            except SchemaError as e:
                self._bad += 1
                if self._bad % _LOG_EVERY == 1:
                    fld = e.field if e.field in _INFO_FIELDS else "attachment"  # an unknown key is input: not logged
                    log_event(
                        log, logging.WARNING, "stream frame skipped", camera=st.camera, field=fld, skipped=self._bad
                    )
                return
            ct = str(sample.encoding)
            refusal = self._refusal(len(sample.payload), ct)
            if refusal is not None:
                self._publish(st, info, now, ErrorInfo(*refusal), None, count=False)
                return
            with self._lock:
                if self.is_closing() or self._owned.get(st.camera) is not st:
                    return
                if st.newest is not None and info.sequence <= st.newest:
                    if info.sequence == st.newest:
                        return  # the same frame twice
                    st.epoch += 1  # a restarted sender
                    st.published = st.first = None
                    st.waiting = None
                st.newest = info.sequence
                if st.first is None:
                    st.first = info.sequence
                st.counts["received"] += 1
                frame = _Frame(info, sample.payload, ct, now, st.epoch)
                if st.with_pool >= self.per_stream:
                    if st.waiting is not None:
                        st.counts["superseded"] += 1
                    st.waiting = frame
                    return
                self._take(st)
            self._submit(st, frame)
        except Exception:  # a callback must never raise into zenoh
            log.exception("stream frame handling failed")

    def _refusal(self, nbytes: int, content_type: str) -> tuple[str, str, str] | None:
        if nbytes > self.max_body_bytes:
            return "too_large", f"frame is {nbytes} bytes; the limit is {self.max_body_bytes}", "body"
        mt = media_type(content_type) if content_type and not content_type.startswith("zenoh/") else None
        if mt is not None and mt not in REQUEST_MEDIA_TYPES:
            return (
                "bad_request",
                f"unsupported content type; put frames as {CONTENT_TYPE_BINARY} or {CONTENT_TYPE_JSON}",
                "content_type",
            )
        return None

    def _take(self, st: _Stream) -> None:
        """Count one more frame of ``st`` with the pool (under the lock)."""
        st.with_pool += 1
        self._with_pool += 1

    def _submit(self, st: _Stream, frame: _Frame) -> None:
        held_ms = (time.perf_counter() - frame.received) * 1e3
        ct = frame.content_type if not frame.content_type.startswith("zenoh/") else ""
        self.metrics.in_flight.inc()
        try:
            fut = self.pool.submit(frame.payload.to_bytes(), ct, None)
        except PoolUnavailable as exc:
            self._done(st, frame, held_ms, None, ErrorInfo("unavailable", exc.reason))
            return
        fut.add_done_callback(lambda f: self._completed(st, frame, held_ms, f))

    def _completed(self, st: _Stream, frame: _Frame, held_ms: float, f: Future) -> None:
        """On the pool's thread: publish the result, then send the waiting frame on."""
        exc = f.exception()
        if exc is None:
            self._done(st, frame, held_ms, f.result(), None)
            return
        if isinstance(exc, PoolUnavailable):
            info = ErrorInfo("unavailable", exc.reason)
        elif isinstance(exc, JobTimeout):
            info = ErrorInfo("deadline_exceeded", str(exc))
        else:
            info = ErrorInfo("internal", "a planner worker failed on this frame")
        self._done(st, frame, held_ms, None, info)

    def _done(
        self, st: _Stream, frame: _Frame, held_ms: float, reply: WorkerReply | None, error: ErrorInfo | None
    ) -> None:
        self.metrics.in_flight.dec()
        try:
            if reply is not None and not reply.ok:
                error = _error_of(reply)
            self._publish(st, frame.info, frame.received, error, reply, held_ms=held_ms, epoch=frame.epoch)
            code = error.code if error is not None else "ok"
            self.metrics.observe(
                "zenoh_stream", code, time.perf_counter() - frame.received, reply.timings_ms if reply else None
            )
        finally:
            with self._lock:
                st.with_pool -= 1
                self._with_pool -= 1
                nxt, st.waiting = st.waiting, None
                if nxt is not None:
                    self._take(st)
                self._idle.notify_all()
            if nxt is not None:
                self._submit(st, nxt)

    def _publish(
        self,
        st: _Stream,
        info: StreamFrameInfo,
        received: float,
        error: ErrorInfo | None,
        reply: WorkerReply | None,
        *,
        held_ms: float = 0.0,
        epoch: int | None = None,
        count: bool = True,
    ) -> None:
        """Put the result of frame ``info`` unless a newer frame's result went out already."""
        seq = info.sequence
        with self._lock:
            same_epoch = epoch is None or epoch == st.epoch
            if count and same_epoch:
                if st.published is not None and seq <= st.published:
                    return  # overtaken by a newer frame's result
                before = st.published if st.published is not None else (st.first if st.first is not None else seq) - 1
                dropped = max(0, seq - before - 1)
                st.published = seq
                st.counts["planned"] += 1
            else:
                dropped = 0
        att = encode_info(StreamResultInfo(seq, info.stamp_ns, dropped, held_ms, self.replica_id, error))
        body = reply.body if reply is not None and error is None else b""
        ct = reply.content_type if reply is not None and error is None else CONTENT_TYPE_JSON
        try:
            self.session.put(
                results_key(st.camera), body, encoding=ct, attachment=att, congestion_control=_RESULT_CONGESTION
            )
        except Exception as exc:
            log_event(log, logging.WARNING, "stream result not sent", camera=st.camera, error=repr(exc))


def _error_of(reply: WorkerReply) -> ErrorInfo:
    """The ErrorInfo a failed reply carries (a worker's error body is the encoded ErrorInfo)."""
    from fuzzygrasp.client.schema import decode_error  # noqa: PLC0415 - only on the error path

    try:
        return decode_error(reply.body, CONTENT_TYPE_JSON)
    except SchemaError:
        return ErrorInfo("internal", "the planner's error could not be read; the service logged it")


def _callback(fn: Callable[[Any], None]) -> Any:
    """Run ``fn`` on zenoh's own thread (``indirect=False``, unstable in eclipse-zenoh 1.x) where supported."""
    try:
        return zenoh.handlers.Callback(fn, None, indirect=False)
    except (TypeError, AttributeError):  # pragma: no cover - older/newer eclipse-zenoh
        return fn
