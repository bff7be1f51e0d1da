"""The Zenoh side of a replica: two queryables and a liveliness token.

* ``grasp/v1/plan`` -- any replica may answer (Zenoh picks one).
* ``grasp/v1/replica/<replica_id>/plan`` -- this replica only (the SDK spreads
  load and retries over these keys).
* ``grasp/v1/alive/<replica_id>`` -- a liveliness token, held while serving;
  undeclared first thing on shutdown so clients stop choosing this replica.

The query payload is the encoded request; its content type is the query's
encoding (or, if that is the default ``zenoh/bytes``, the attachment as a
string; neither -> the binary magic is sniffed). Replies: ``reply`` with the
encoded PlanResponse (encoding = its content type) or ``reply_err`` with the
encoded ErrorInfo (JSON, encoding ``application/json``).

Copies, decided here (eclipse-zenoh 1.10.2): ``ZBytes`` has no buffer
protocol, so ``payload.to_bytes()`` (one copy) is the only way to the bytes,
and the pool copies them once more into the worker's shared-memory slot.
An SHM payload does not change that: ``payload.as_shm()`` gives a ``ZShm``
that again offers only ``bytes()``. Zenoh's shared-memory *transport* is on
by default (``transport/shared_memory``, with ``transport_optimization``:
payloads > 3 KiB from a same-host peer arrive through SHM, not TCP) and this
config leaves it so: on loopback it halves the transfer (4.3 MB request:
~5.4 ms round-trip overhead with it disabled, ~3.1 ms with it). There is
no separate setting for it: a ``--zenoh-config`` file may still set
``transport/shared_memory/enabled``. Replies (~1.2 kB) are below zenoh's SHM
threshold and are sent as they are; building them in SHM would gain nothing.
The SDK's opt-in ``zenoh_shm=True`` (client side only) saves one more copy.

The Zenoh callback only copies the payload and hands it to the worker pool;
the reply is sent from the pool's completion (a reader thread), so a slow
plan never blocks the delivery of other queries. Configuration: the mode and
endpoints come from :class:`Settings`; multicast scouting is off unless asked
for; a ``--zenoh-config`` json5 file is the starting point when given.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from concurrent.futures import Future
from typing import Any, Callable

import zenoh

from client.schema import CONTENT_TYPE_BINARY, CONTENT_TYPE_JSON, ErrorInfo, encode_error, media_type

from .log import log_event
from .metrics import Metrics
from .settings import Settings
from .workers import JobTimeout, PoolUnavailable, WorkerPool, WorkerReply

__all__ = ["ZenohServer", "build_config", "PLAN_KEY", "replica_key", "alive_key"]

log = logging.getLogger("service.zenoh")

PLAN_KEY = "grasp/v1/plan"


def replica_key(replica_id: str) -> str:
    return f"grasp/v1/replica/{replica_id}/plan"


def alive_key(replica_id: str) -> str:
    return f"grasp/v1/alive/{replica_id}"


def build_config(settings: Settings) -> zenoh.Config:
    """The session config: the config file (if any), then mode/endpoints/scouting from settings."""
    conf = zenoh.Config.from_file(settings.zenoh_config) if settings.zenoh_config else zenoh.Config()
    mode = settings.effective_zenoh_mode
    if mode is not None:
        conf.insert_json5("mode", json.dumps(mode))
    listen = settings.effective_zenoh_listen
    if listen is not None:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if settings.zenoh_connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(settings.zenoh_connect)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(settings.zenoh_multicast)))
    return conf


def _content_type(query: zenoh.Query) -> str | None:
    enc = query.encoding
    ct = str(enc) if enc is not None else ""
    if ct and not ct.startswith("zenoh/"):
        return ct
    att = query.attachment
    if att is not None:
        try:
            s = att.to_string().strip()
        except Exception:
            s = ""
        if s:
            return s
    return None


def _direct(fn: Callable[[zenoh.Query], None]) -> Any:
    """Run ``fn`` on zenoh's own thread (no hand-off to a Python thread); fall back where unsupported.

    ``indirect=False`` is marked unstable in eclipse-zenoh 1.x; without it a
    plain function gets a Python thread fed through a channel.
    """
    try:
        return zenoh.handlers.Callback(fn, None, indirect=False)
    except (TypeError, AttributeError):  # pragma: no cover - older/newer eclipse-zenoh
        return fn


class ZenohServer:
    """Serve plan queries of one replica over Zenoh (see the module docstring)."""

    def __init__(self, settings: Settings, pool: WorkerPool, metrics: Metrics, is_closing: Callable[[], bool]) -> None:
        self.settings = settings
        self.pool = pool
        self.metrics = metrics
        self.is_closing = is_closing
        self.session: zenoh.Session | None = None
        self._queryables: list[Any] = []
        self._token: Any = None
        self._lock = threading.Lock()
        self._in_flight = 0
        self._idle = threading.Condition(self._lock)

    # ---------------------------------------------------------------- life
    def start(self) -> None:
        self.session = zenoh.open(build_config(self.settings))
        rid = self.settings.replica_id
        for key in (PLAN_KEY, replica_key(rid)):
            self._queryables.append(self.session.declare_queryable(key, self._make_callback(key), complete=False))
        self._token = self.session.liveliness().declare_token(alive_key(rid))

    def withdraw(self) -> None:
        """Stop advertising this replica (liveliness token first, then the shared key)."""
        if self._token is not None:
            try:
                self._token.undeclare()
            except Exception:
                pass
            self._token = None

    def wait_idle(self, timeout: float) -> bool:
        end = time.monotonic() + timeout
        with self._lock:
            while self._in_flight:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._idle.wait(min(left, 0.1))
        return True

    def close(self) -> None:
        self.withdraw()
        for q in self._queryables:
            try:
                q.undeclare()
            except Exception:
                pass
        self._queryables.clear()
        if self.session is not None:
            try:
                self.session.close()
            except Exception:
                pass
            self.session = None

    # ------------------------------------------------------------- queries
    def _make_callback(self, key: str) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            try:
                self._on_query(key, query)
            except Exception:  # a callback must never raise into zenoh
                log.exception("zenoh query handling failed")
                self._reply_err(query, ErrorInfo("internal", "internal error receiving the query; the service logged it"))

        return on_query

    def _reply_err(self, query: zenoh.Query, info: ErrorInfo) -> None:
        try:
            query.reply_err(encode_error(info), encoding=CONTENT_TYPE_JSON)
        except Exception as exc:
            log_event(log, logging.WARNING, "zenoh reply_err failed", error=repr(exc))
        finally:
            try:
                query.drop()
            except Exception:
                pass

    def _on_query(self, key: str, query: zenoh.Query) -> None:
        t0 = time.perf_counter()
        with self._lock:
            self._in_flight += 1
        self.metrics.in_flight.inc()

        def finish(outcome: str, timings: dict[str, float] | None = None, request_id: str = "") -> None:
            dt = time.perf_counter() - t0
            self.metrics.observe("zenoh", outcome, dt, timings)
            self.metrics.in_flight.dec()
            level = logging.INFO if outcome == "ok" else logging.WARNING
            log_event(log, level, "plan", transport="zenoh", request_id=request_id, outcome=outcome, ms=round(dt * 1e3, 3), key=key)
            with self._lock:
                self._in_flight -= 1
                self._idle.notify_all()

        def refuse(info: ErrorInfo) -> None:
            self._reply_err(query, info)
            finish(info.code)

        if self.is_closing():
            return refuse(ErrorInfo("unavailable", "replica is shutting down; retry on another replica"))
        payload = query.payload
        if payload is None:
            return refuse(ErrorInfo("bad_request", "the query has no payload; send an encoded PlanRequest", "body"))
        data = payload.to_bytes()
        if len(data) > self.settings.max_body_bytes:
            return refuse(ErrorInfo("too_large", f"request is {len(data)} bytes; the limit is {self.settings.max_body_bytes}", "body"))
        ct = _content_type(query)
        mt = media_type(ct) if ct else None
        if mt is not None and mt not in (CONTENT_TYPE_BINARY, CONTENT_TYPE_JSON, "text/json", "text/plain"):
            return refuse(ErrorInfo("bad_request", f"unsupported content type {ct!r:.80}; use {CONTENT_TYPE_BINARY} or {CONTENT_TYPE_JSON}", "content_type"))
        try:
            fut = self.pool.submit(data, ct or "", None)
        except PoolUnavailable as exc:
            return refuse(ErrorInfo("unavailable", exc.reason))

        def done(f: Future) -> None:
            exc = f.exception()
            if exc is not None:
                if isinstance(exc, PoolUnavailable):
                    code, msg = "unavailable", exc.reason
                elif isinstance(exc, JobTimeout):
                    code, msg = "deadline_exceeded", str(exc)
                else:
                    code, msg = "internal", "a planner worker failed on this request; retry"
                self._reply_err(query, ErrorInfo(code, msg))
                finish(code)
                return
            r: WorkerReply = f.result()
            try:
                if r.ok:
                    query.reply(key, r.body, encoding=r.content_type)
                else:
                    query.reply_err(r.body, encoding=CONTENT_TYPE_JSON)
            except Exception as e:
                log_event(log, logging.WARNING, "zenoh reply failed", request_id=r.request_id, error=repr(e))
            finally:
                try:
                    query.drop()
                except Exception:
                    pass
            finish(r.code, r.timings_ms, r.request_id)

        fut.add_done_callback(done)
