"""Zenoh transport: discovery by liveliness, round robin over replicas, retry within the deadline.

Replicas announce ``grasp/v1/alive/<id>``, their planner workers
``grasp/v1/alive/<id>/w<i>``. A request goes round robin to a live replica: to
one of its workers with nothing of ours in flight, else to the replica's own key;
with no replica known, to ``grasp/v1/plan``. A replica that vanishes, times out
or answers ``unavailable`` is benched for ``bench_s`` and the call moves on
while its deadline allows; other error replies are final. Towards a worker on
the same host the request goes by a shared-memory reference
(:class:`ShmRefWriter`); ``shm=True`` puts it into Zenoh's own shared memory
(:class:`ShmWriter`). See docs/decisions.md, "Client Zenoh transport".
"""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import secrets
import shutil
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from fuzzygrasp.client.errors import ConnectionError_, PlanningError, SchemaError, Timeout
from fuzzygrasp.client.schema import SHM_REF_CONTENT_TYPE, ErrorInfo, PlanResponse, decode_error, decode_response

KEY_PLAN = "grasp/v1/plan"
KEY_REPLICA_PLAN = "grasp/v1/replica/{replica_id}/plan"
KEY_ALIVE_PREFIX = "grasp/v1/alive/"
KEY_ALIVE = KEY_ALIVE_PREFIX + "*"
KEY_ALIVE_ALL = KEY_ALIVE_PREFIX + "**"  # replicas (<id>) and their planner workers (<id>/w<i>)
KEY_WORKER_PLAN = "grasp/v1/replica/{replica_id}/{worker}/plan"
WORKER_BUSY_BENCH_S = 0.5  # a worker that said "busy" is skipped this long (saturated: the replica queue is better)
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
INSTALL_HINT = "the zenoh transport needs eclipse-zenoh: pip install fuzzygrasp[client]"


def import_zenoh() -> Any:
    try:
        import zenoh  # noqa: PLC0415 - lazy on purpose: `import client` stays light
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError(INSTALL_HINT) from e
    return zenoh


def make_config(endpoints: tuple[str, ...] | list[str], mode: str = "peer", config_path: str | None = None) -> Any:
    """A zenoh.Config: ``mode``, ``connect/endpoints``, no listen, multicast scouting off."""
    zenoh = import_zenoh()
    if mode not in ("peer", "client"):
        raise ValueError(f"zenoh mode must be 'peer' or 'client', got {mode!r}")
    cfg = zenoh.Config.from_file(config_path) if config_path else zenoh.Config()
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("connect/endpoints", json.dumps(list(endpoints)))
    cfg.insert_json5("listen/endpoints", json.dumps([]))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    return cfg


SHM_REF_SLOTS = 3
SHM_POOL_BYTES = 32 * 1024 * 1024
SHM_MIN_PAYLOAD_BYTES = 64 * 1024  # below this the copy saved is noise next to the round trip
REPLY_QUEUE = 16  # replies one blocking call may queue before it takes the first (zenoh would block past it)


def _check_shm_room(shm_dir: str, nbytes: int) -> None:
    """Raise OSError unless twice ``nbytes`` is free in ``shm_dir``: tmpfs overcommits, and touching
    pages of a segment past the free space would SIGBUS."""
    free = shutil.disk_usage(shm_dir).free
    if free < 2 * nbytes:
        raise OSError(f"only {free} bytes free in {shm_dir}; {nbytes} bytes of shared memory need twice that")


class ShmWriter:
    """Put request bytes into a zenoh shared-memory buffer of this transport (opt-in: ``shm=True``).

    :meth:`payload` never raises: it returns a ``ZBytes`` over an SHM buffer,
    or ``body`` itself when SHM is unavailable or the allocation fails.
    ``used`` / ``fallbacks`` count the two outcomes (for tests and benches).
    The provider is created on first use; a provider that cannot be created
    disables the writer for good (``reason`` says why).
    """

    def __init__(
        self,
        zenoh: Any,
        pool_bytes: int = SHM_POOL_BYTES,
        min_bytes: int = SHM_MIN_PAYLOAD_BYTES,
        shm_dir: str = "/dev/shm",
    ) -> None:
        self._zenoh = zenoh
        self.pool_bytes = int(pool_bytes)
        self.min_bytes = int(min_bytes)
        self.shm_dir = shm_dir
        self._provider: Any = None
        self._policy: Any = None
        self._lock = threading.Lock()
        self.disabled = False
        self.reason = ""
        self.used = 0
        self.fallbacks = 0

    def _init(self) -> Any:
        if self._provider is None and not self.disabled:
            try:
                import zenoh.shm as zshm  # noqa: PLC0415 - unstable module; only when asked for

                _check_shm_room(self.shm_dir, self.pool_bytes)  # else the plain path
                self._provider = zshm.ShmProvider.default_backend(self.pool_bytes)
                self._policy = zshm.GarbageCollect()
                self._prefault(self._provider, self._policy)
            except Exception as e:  # ImportError (zenoh built without shm), OSError, ZError
                self.disabled, self.reason = True, f"{type(e).__name__}: {e}"
        return self._provider

    def _prefault(self, provider: Any, policy: Any, chunk: int = 4 << 20) -> None:
        """Touch every page of the pool once, so that no request pays for the first touch (a one-off pass)."""
        zeros = bytes(chunk)
        held = []
        try:
            for _ in range(self.pool_bytes // chunk):
                buf = provider.alloc(chunk, policy)
                buf[0:chunk] = zeros
                held.append(buf)
        except Exception:  # the last chunk may not fit (alignment): the pages before it are touched
            pass
        del held

    def payload(self, body: bytes) -> Any:
        if len(body) < self.min_bytes or len(body) > self.pool_bytes:
            self.fallbacks += 1
            return body
        try:
            with self._lock:
                provider = self._init()
                if provider is None:
                    self.fallbacks += 1
                    return body
                buf = provider.alloc(len(body), self._policy)
            buf[0 : len(body)] = body if isinstance(body, (bytes, bytearray)) else bytes(body)
            zb = self._zenoh.ZBytes(buf)
        except Exception:  # pool full (several requests in flight), allocation error: plain payload
            self.fallbacks += 1
            return body
        self.used += 1
        return zb


class ShmRefWriter:
    """Same-host fast path: the request goes into a POSIX shared-memory segment, the query carries its name.

    Used only towards a planner worker's own key (``grasp/v1/replica/<id>/w<i>/plan``),
    whose worker maps the segment and decodes from it
    (:class:`fuzzygrasp.service.runtime.worker_zenoh.ShmRefReader`): the frame never
    crosses zenoh and is never copied out of a ``ZBytes``. A few segments
    (``slots``) are reused round the calls; one is busy from the send until
    its reply arrived, and one whose call ended without a reply (the worker may
    still read it) is retired, never rewritten. Segments are sized up in
    4 MiB steps, their pages touched once when made, and unlinked by
    :meth:`close` (and by Python's resource tracker if the process dies).
    :meth:`acquire` never raises: None means "send the bytes".
    """

    def __init__(
        self, slots: int = SHM_REF_SLOTS, min_bytes: int = SHM_MIN_PAYLOAD_BYTES, shm_dir: str = "/dev/shm"
    ) -> None:
        self.slots = slots
        self.min_bytes = min_bytes
        self.shm_dir = shm_dir
        self._free: list[Any] = []
        self._n = 0
        self._lock = threading.Lock()
        self.disabled = False
        self.reason = ""
        self.used = 0

    def _make(self, size: int) -> Any:
        from multiprocessing.shared_memory import SharedMemory  # noqa: PLC0415 - only when asked for

        cap = -(-size // (4 << 20)) * (4 << 20)
        _check_shm_room(self.shm_dir, cap)
        seg = SharedMemory(name=f"grasp-{os.getpid()}-{secrets.token_hex(6)}", create=True, size=cap)
        assert seg.buf is not None  # None only after close()
        seg.buf[:cap] = bytes(cap)  # touch every page once, so no request pays the first-touch faults
        return seg

    def acquire(self, body: bytes | list, content_type: str) -> tuple[bytes, Any] | None:
        """(reference payload, segment) with ``body`` written into the segment, or None.

        ``body``: the encoded request, or its parts
        (:func:`fuzzygrasp.client.schema.encode_request_parts`), which are written one
        after the other: the image buffers go straight from the caller's arrays into
        the segment, one copy instead of a join and a copy.
        """
        views = [memoryview(x).cast("B") for x in body] if isinstance(body, list) else [memoryview(body).cast("B")]
        n = sum(v.nbytes for v in views)
        if self.disabled or n < self.min_bytes:
            return None
        try:
            with self._lock:
                seg = next((x for x in self._free if x.size >= n), None)
                if seg is not None:
                    self._free.remove(seg)
                elif self._n >= self.slots and not self._free:
                    return None  # all in flight: send the bytes
                else:
                    if self._free:  # too small: replace it
                        _drop(self._free.pop(0))
                        self._n -= 1
                    seg = self._make(n)
                    self._n += 1
            pos = 0
            for v in views:
                seg.buf[pos : pos + v.nbytes] = v
                pos += v.nbytes
        except Exception as e:  # no /dev/shm, no space, ...: this transport sends bytes from now on
            self.disabled, self.reason = True, f"{type(e).__name__}: {e}"
            return None
        self.used += 1
        ref = json.dumps({"name": seg.name.lstrip("/"), "offset": 0, "length": n, "content_type": content_type})
        return ref.encode(), seg

    def release(self, seg: Any, reusable: bool) -> None:
        with self._lock:
            if reusable and not self.disabled:
                self._free.append(seg)
                return
            self._n -= 1
        _drop(seg)

    def close(self) -> None:
        with self._lock:
            segs, self._free = self._free, []
            self.disabled = True
        for seg in segs:
            _drop(seg)


def _drop(seg: Any) -> None:
    for f in (seg.close, seg.unlink):
        try:
            f()
        except Exception:
            pass


def _callback(zenoh: Any, fn: Callable[[Any], Any], drop: Callable[[], Any] | None = None) -> Any:
    """A direct (zenoh-thread) callback; ``indirect`` is an unstable keyword, so fall back without it."""
    try:
        return zenoh.handlers.Callback(fn, drop, indirect=False)
    except TypeError:  # pragma: no cover - older eclipse-zenoh 1.x
        return zenoh.handlers.Callback(fn, drop)


@dataclass
class _Attempt:
    """One query: filled from zenoh's thread by the callbacks (async calls) or by :meth:`ZenohTransport._wait`."""

    key: str
    timeout_s: float
    replica_id: str = ""
    started: float = field(default_factory=time.monotonic)
    kind: str | None = None  # "ok" | "err" | None (no reply yet / none came)
    payload: bytes = b""
    encoding: str = ""
    loop: asyncio.AbstractEventLoop | None = None
    future: asyncio.Future[None] | None = None
    worker: bool = False  # sent to one planner worker's own key (grasp/v1/replica/<id>/w<i>/plan)
    segment: Any = None  # the ShmRefWriter segment holding the request, when sent by reference
    replies: Any = None  # zenoh's reply channel (blocking calls; async ones get callbacks)

    def on_reply(self, reply: Any) -> None:
        if self.kind is not None:
            return  # first reply wins (the shared key may reach several replicas)
        try:
            s = reply.ok
            if s is not None:
                self.kind, self.payload, self.encoding = "ok", s.payload.to_bytes(), str(s.encoding)
            else:
                e = reply.err
                self.kind, self.payload, self.encoding = "err", e.payload.to_bytes(), str(e.encoding)
        except Exception as exc:  # pragma: no cover - defensive: never raise into zenoh's thread
            self.kind, self.payload, self.encoding = "err", repr(exc).encode(), "zenoh/string"
        self._finish()

    def on_drop(self) -> None:
        self._finish()

    def _finish(self) -> None:
        if self.loop is not None and self.future is not None:
            try:
                self.loop.call_soon_threadsafe(_resolve, self.future)
            except RuntimeError:  # loop closed
                pass


def _resolve(fut: asyncio.Future[None]) -> None:
    if not fut.done():
        fut.set_result(None)


class _Retry(Exception):
    """An attempt failed in a way another replica may not: try elsewhere."""

    def __init__(self, error: Exception, bench: bool = True, worker_only: bool = False, again: bool = False) -> None:
        self.error = error
        self.bench = bench
        self.again = again  # the same key may be tried again at once (only the way of sending changes)
        self.worker_only = worker_only  # only this worker failed: retry on its replica's key


class ZenohTransport:
    """The Zenoh side of :class:`fuzzygrasp.client.GraspClient` (the policy: module doc).

    Parameters
    ----------
    endpoints : sequence of str, default ("tcp/127.0.0.1:7447",)
        The ``connect/endpoints`` of the session.
    mode : {"peer", "client"}, default "peer"
        The session's mode.
    config_path : str or None, default None
        A zenoh json5 file to start from; mode, endpoints and scouting are set over it.
    bench_s : float, default 2.0
        How long a replica that failed is avoided.
    connect_grace_s : float, default 1.0
        How long to keep retrying while nothing answers at all.
    discover_timeout_s : float, default 0.5
        The first liveliness query's timeout (the live set is seeded before the first call).
    shm : bool, default False
        Put each request into Zenoh's shared memory first (:class:`ShmWriter`).
    direct : bool, default True
        Send to the planner workers' own keys when one is free.
    shm_ref : bool, default True
        With ``direct``: send to a worker by a shared-memory reference (:class:`ShmRefWriter`).
    """

    def __init__(
        self,
        endpoints: tuple[str, ...] | list[str] = (DEFAULT_ENDPOINT,),
        *,
        mode: str = "peer",
        config_path: str | None = None,
        bench_s: float = 2.0,
        connect_grace_s: float = 1.0,
        discover_timeout_s: float = 0.5,
        shm: bool = False,
        direct: bool = True,
        shm_ref: bool = True,
    ) -> None:
        zenoh = import_zenoh()
        self._zenoh = zenoh
        self.shm: ShmWriter | None = ShmWriter(zenoh) if shm else None
        self.shm_ref: ShmRefWriter | None = ShmRefWriter() if shm_ref and direct else None
        # the binary request may be handed over as its parts (encode_request_parts): the reference path
        # writes them into its segment directly, any other path joins them first
        self.wants_parts = self.shm_ref is not None
        self._no_shm_ref: set[str] = set()  # replicas whose workers cannot read our segments (other host)
        self.endpoints = tuple(endpoints)
        self.bench_s = bench_s
        self.connect_grace_s = connect_grace_s
        try:
            self._session = zenoh.open(make_config(self.endpoints, mode, config_path))
        except Exception as e:  # zenoh.ZError: e.g. client mode and nothing listening
            raise ConnectionError_(
                f"cannot open a zenoh session to {', '.join(self.endpoints)} ({mode} mode): {e}"
            ) from e
        self._lock = threading.Lock()
        self._live: dict[str, float] = {}  # replica id -> when its token appeared
        self._benched: dict[str, float] = {}  # replica id -> until when to avoid it
        self.direct = direct
        self._workers: dict[str, set[str]] = {}  # replica id -> its workers ("w0", ...) with live tokens
        self._wbenched: dict[str, float] = {}  # worker key -> until when to avoid it
        self._inflight: dict[str, int] = {}  # worker key -> this transport's calls on it now
        self._wrr = itertools.count()
        self.worker_calls = 0  # attempts sent to a worker's own key (for tests and benches)
        self.worker_retries = 0  # of those, retried on the replica key (worker busy or vanished)
        self._rr = itertools.count()
        self._closed = False
        alive = KEY_ALIVE_ALL if direct else KEY_ALIVE  # with direct, the workers' tokens too
        self._sub = self._session.liveliness().declare_subscriber(alive, _callback(zenoh, self._on_alive), history=True)
        # Seed the live set now (the subscriber's history arrives asynchronously): usually < 1 ms,
        # so the first request already goes to a replica key rather than the shared one.
        try:
            for reply in self._session.liveliness().get(alive, timeout=discover_timeout_s):
                if reply.ok is not None:
                    self._on_alive(reply.ok)
        except Exception:  # discovery is an optimisation; the shared key still works
            pass

    @property
    def session(self) -> Any:
        """The zenoh session (frame streams declare their token, publisher and subscriber on it)."""
        if self._closed:
            raise ConnectionError_("the zenoh session is closed")
        return self._session

    @property
    def zenoh(self) -> Any:
        """The ``zenoh`` module this transport uses."""
        return self._zenoh

    # ------------------------------------------------------------ discovery
    def _on_alive(self, sample: Any) -> None:
        key = str(sample.key_expr)
        if not key.startswith(KEY_ALIVE_PREFIX):
            return
        rid = key[len(KEY_ALIVE_PREFIX) :]
        rid, _, worker = rid.partition("/")
        if worker:
            if "/" in worker or not rid:
                return
            with self._lock:
                ws = self._workers.setdefault(rid, set())
                if sample.kind == self._zenoh.SampleKind.DELETE:
                    ws.discard(worker)
                else:
                    ws.add(worker)
                    self._wbenched.pop(KEY_WORKER_PLAN.format(replica_id=rid, worker=worker), None)
            return
        with self._lock:
            if sample.kind == self._zenoh.SampleKind.DELETE:
                self._live.pop(rid, None)
                self._benched.pop(rid, None)
            else:
                self._live[rid] = time.monotonic()
                self._benched.pop(rid, None)

    def replicas(self) -> list[str]:
        """The replica ids whose liveliness tokens are alive now (sorted)."""
        with self._lock:
            return sorted(self._live)

    def _pick(self, tried: set[str]) -> str | None:
        now = time.monotonic()
        with self._lock:
            fresh = [r for r in sorted(self._live) if r not in tried]
            good = [r for r in fresh if self._benched.get(r, 0.0) <= now]
            pool = good or fresh
            if not pool:
                return None
            return pool[next(self._rr) % len(pool)]

    def _bench(self, rid: str | None) -> None:
        if rid is not None:
            with self._lock:
                self._benched[rid] = time.monotonic() + self.bench_s

    def _others_left(self, tried: set[str]) -> bool:
        with self._lock:
            return any(r not in tried for r in self._live)

    # ------------------------------------------------------------ one attempt
    def _start(
        self, key: str, body: bytes, content_type: str, timeout_s: float, loop: asyncio.AbstractEventLoop | None = None
    ) -> _Attempt:
        """Send one query. With ``loop`` the replies come by callback (see :class:`_Attempt`); without,
        ``att.replies`` is zenoh's channel, for :meth:`_wait` (the blocking call)."""
        if self._closed:
            raise ConnectionError_("the zenoh session is closed")
        parts = key.split("/")
        rid = parts[3] if key.startswith("grasp/v1/replica/") else ""
        att = _Attempt(key, timeout_s, rid, loop=loop, future=loop.create_future() if loop else None)
        att.worker = len(parts) == 6
        if att.worker:
            with self._lock:
                self._inflight[key] = self._inflight.get(key, 0) + 1
                self.worker_calls += 1
        z = self._zenoh
        ct = content_type
        ref = None
        if att.worker and self.shm_ref is not None and rid not in self._no_shm_ref:
            ref = self.shm_ref.acquire(body, content_type)
        if ref is not None:
            payload, att.segment = ref
            ct = SHM_REF_CONTENT_TYPE
        else:
            if isinstance(body, list):  # parts: joined only when the bytes travel (see wants_parts)
                body = b"".join(body)
            payload = self.shm.payload(body) if self.shm is not None else body
        try:
            replies = self._session.get(
                key,
                _callback(z, att.on_reply, att.on_drop) if loop is not None else z.handlers.FifoChannel(REPLY_QUEUE),
                payload=payload,
                encoding=z.Encoding(ct),
                attachment=ct.encode(),
                timeout=max(timeout_s, 0.001),
            )
        except Exception as e:  # session closed underneath us, ...
            self._end(att)
            raise ConnectionError_(f"zenoh query on {key} failed to start: {e}") from e
        if loop is None:
            att.replies = replies
        return att

    @staticmethod
    def _wait(att: _Attempt) -> None:
        """Block (GIL released) until the first reply, or the end of the query without one.

        Zenoh ends every query by its timeout at the latest (with a ``Timeout``
        error reply), so this returns. Replies come through a channel rather than
        a callback: the caller's thread wakes straight from zenoh's, where a
        callback on zenoh's thread had to take the GIL, set an Event and hand the
        GIL over again.
        """
        replies, att.replies = att.replies, None
        try:
            reply = replies.recv()
        except Exception:  # "channel is empty and closed": the query ended without a reply
            return
        finally:
            del replies  # dropped: any later reply (the shared key reaches several replicas) is discarded
        att.on_reply(reply)

    def _outcome(self, att: _Attempt) -> PlanResponse:
        """Turn a finished attempt into a response, a final error, or a _Retry."""
        if att.kind == "ok":
            return decode_response(att.payload, att.encoding or None)
        if att.kind == "err":
            if att.payload == b"Timeout" and att.encoding.startswith("zenoh/"):  # zenoh's own query timeout
                raise _Retry(Timeout(f"no answer from {att.key} within {att.timeout_s:.3f} s"))
            try:
                info = decode_error(att.payload, att.encoding or None)
            except SchemaError:
                info = ErrorInfo("internal", f"undecodable error reply from {att.key}: {att.payload[:200]!r}")
            err = PlanningError(info, replica_id=att.replica_id)
            if info.code == "bad_request" and info.field == "shm" and att.worker:
                self._no_shm_ref.add(att.replica_id)  # e.g. a replica on another host: send bytes from now on
                raise _Retry(err, bench=False, worker_only=True, again=True)
            if info.code == "unavailable" and att.worker and info.field == "worker":
                raise _Retry(err, bench=False, worker_only=True)  # busy worker: the replica is fine
            if info.code == "unavailable":
                raise _Retry(err)
            raise err
        elapsed = time.monotonic() - att.started
        if elapsed >= 0.9 * att.timeout_s:
            raise _Retry(Timeout(f"no answer from {att.key} within {att.timeout_s:.3f} s"))
        if att.worker:  # the worker vanished (killed, restarting): its replica's queue still serves
            raise _Retry(ConnectionError_(f"no planner answered on {att.key}"), worker_only=True)
        raise _Retry(
            ConnectionError_(
                f"no planner answered on {att.key} (it vanished or none is reachable via "
                f"{', '.join(self.endpoints)}); is grasp-service running?"
            )
        )

    def workers(self, replica_id: str) -> list[str]:
        """The planner workers ("w0", ...) of ``replica_id`` whose liveliness tokens are alive now."""
        with self._lock:
            return sorted(self._workers.get(replica_id, ()))

    def _pick_worker(self, rid: str, tried_keys: set[str]) -> str | None:
        """A worker key of replica ``rid`` with nothing of ours in flight (round robin), or None."""
        if not self.direct:
            return None
        now = time.monotonic()
        with self._lock:
            keys = [KEY_WORKER_PLAN.format(replica_id=rid, worker=w) for w in sorted(self._workers.get(rid, ()))]
            free = [
                k
                for k in keys
                if k not in tried_keys and not self._inflight.get(k) and self._wbenched.get(k, 0.0) <= now
            ]
            return free[next(self._wrr) % len(free)] if free else None

    def _plan_next(self, tried: set[str], remaining: float, tried_keys: set[str]) -> tuple[str, str | None, float]:
        rid = self._pick(tried)
        key = KEY_REPLICA_PLAN.format(replica_id=rid) if rid is not None else KEY_PLAN
        if rid is not None:
            key = self._pick_worker(rid, tried_keys) or key
        timeout = remaining
        if rid is not None and self._others_left(tried | {rid}):
            timeout = max(remaining / 2, min(remaining, 0.05))
        return key, rid, timeout

    # ------------------------------------------------------------ the call, sync and async
    def request(
        self, body: bytes, content_type: str, deadline: float, rebuild: Callable[[float], bytes] | None = None
    ) -> PlanResponse:
        """Send ``body`` and return the decoded response, retrying other replicas until ``deadline`` (monotonic).

        ``rebuild(remaining_s)``, when given, re-encodes the request for a retry so
        that its ``deadline_ms`` says what is left rather than the original budget.
        """
        call = _Call(self, body, deadline, rebuild)
        while True:
            key, timeout = call.next_attempt()
            att = self._start(key, call.body, content_type, timeout)
            try:
                self._wait(att)
            finally:  # also on KeyboardInterrupt: the worker no longer counts as ours in flight
                self._end(att)
            try:
                return self._outcome(att)
            except _Retry as r:
                wait_s = call.failed(r, att)
            if wait_s:
                time.sleep(wait_s)

    async def request_async(
        self, body: bytes, content_type: str, deadline: float, rebuild: Callable[[float], bytes] | None = None
    ) -> PlanResponse:
        """As :meth:`request`, awaiting the reply without blocking the event loop."""
        loop = asyncio.get_running_loop()
        call = _Call(self, body, deadline, rebuild)
        while True:
            key, timeout = call.next_attempt()
            att = self._start(key, call.body, content_type, timeout, loop)
            assert att.future is not None
            try:
                await asyncio.wait_for(asyncio.shield(att.future), timeout + 0.5)
            except TimeoutError:
                pass
            except BaseException:  # cancelled: the worker no longer counts as ours in flight
                self._end(att)
                raise
            self._end(att)
            try:
                return self._outcome(att)
            except _Retry as r:
                wait_s = call.failed(r, att)
            if wait_s:
                await asyncio.sleep(wait_s)

    def _end(self, att: _Attempt) -> None:
        if att.segment is not None and self.shm_ref is not None:
            seg, att.segment = att.segment, None
            # No answer, or zenoh's own timeout: the worker may still be reading it -- never rewrite it.
            timed_out = att.kind == "err" and att.payload == b"Timeout" and att.encoding.startswith("zenoh/")
            self.shm_ref.release(seg, reusable=att.kind is not None and not timed_out)
        if att.worker:
            with self._lock:
                n = self._inflight.get(att.key, 0) - 1
                if n > 0:
                    self._inflight[att.key] = n
                else:
                    self._inflight.pop(att.key, None)

    def _after_failure(self, rid: str | None, tried: set[str], r: _Retry, att: _Attempt, tried_keys: set[str]) -> None:
        if att.worker:
            if r.again:
                return
            tried_keys.add(att.key)
            with self._lock:
                self._wbenched[att.key] = time.monotonic() + (WORKER_BUSY_BENCH_S if not r.bench else self.bench_s)
            if r.worker_only:
                self.worker_retries += 1
                return
        if rid is not None:
            tried.add(rid)
            if r.bench:
                self._bench(rid)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.shm_ref is not None:
            self.shm_ref.close()
        try:
            self._sub.undeclare()
        except Exception:
            pass
        try:
            self._session.close()
        except Exception:
            pass


class _Call:
    """The retry bookkeeping of one call, shared by :meth:`ZenohTransport.request` and ``request_async``.

    Which replicas and worker keys were tried, the last error, and the backoff
    while no replica is known (the shared key) within ``connect_grace_s``.
    """

    def __init__(
        self, transport: ZenohTransport, body: Any, deadline: float, rebuild: Callable[[float], bytes] | None
    ) -> None:
        self.t = transport
        self.body = body
        self.deadline = deadline
        self.rebuild = rebuild
        self.tried: set[str] = set()
        self.tried_keys: set[str] = set()
        self.last: Exception | None = None
        self.first_fail: float | None = None
        self.backoff = 0.02
        self.rid: str | None = None

    def next_attempt(self) -> tuple[str, float]:
        """(key, timeout_s) of the next attempt, re-encoding the body for a retry; raises when time is up."""
        remaining = self.deadline - time.monotonic()
        if remaining <= 0:
            raise _final(self.last, self.deadline)
        key, self.rid, timeout = self.t._plan_next(self.tried, remaining, self.tried_keys)
        if self.last is not None and self.rebuild is not None:
            self.body = self.rebuild(remaining)
        return key, timeout

    def failed(self, r: _Retry, att: _Attempt) -> float:
        """Record a failed attempt; returns the seconds to wait before the next one (raises to give up)."""
        self.last = r.error
        self.t._after_failure(self.rid, self.tried, r, att, self.tried_keys)
        if self.rid is not None:
            return 0.0
        now = time.monotonic()
        self.first_fail = self.first_fail or now
        if now - self.first_fail > self.t.connect_grace_s or isinstance(r.error, Timeout):
            raise r.error from None
        wait_s = min(self.backoff, max(0.0, self.deadline - now))
        self.backoff = min(self.backoff * 2, 0.2)
        return wait_s


def _final(last: Exception | None, deadline: float) -> Exception:
    if isinstance(last, Timeout) or last is None:
        return Timeout(f"no answer within the deadline{f' (last: {last})' if last else ''}")
    if isinstance(last, ConnectionError_):
        return last
    return Timeout(f"deadline passed; last error: {last}")
