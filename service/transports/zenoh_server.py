"""The I/O process's Zenoh side of a replica: the shared and per-replica keys, fed to the worker pool.

Decided here: the queryable's callback only checks the query, copies its
payload and hands it to the pool's central queue; the reply goes out from
the pool's completion (a reader thread), so a slow plan never holds up the
delivery of other queries. The replica's liveliness token is withdrawn
first on shutdown. Keys, config and reply format: :mod:`.zenoh_common`; the
workers' own keys: :mod:`fuzzygrasp.service.runtime.worker_zenoh`; frame
streams, on the same session and pool: :mod:`.zenoh_stream`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

import zenoh

from fuzzygrasp.client.schema import ErrorInfo
from fuzzygrasp.service.runtime.log import log_event
from fuzzygrasp.service.runtime.metrics import Metrics
from fuzzygrasp.service.runtime.pool import JobTimeout, PoolUnavailable, WorkerPool
from fuzzygrasp.service.runtime.protocol import WorkerReply
from fuzzygrasp.service.runtime.settings import Settings
from fuzzygrasp.service.transports.zenoh_common import (
    PLAN_KEY,
    alive_key,
    answer,
    build_config,
    check_query,
    dispose,
    replica_key,
    reply_err,
)
from fuzzygrasp.service.transports.zenoh_stream import StreamServer

__all__ = ["PLAN_KEY", "ZenohServer", "alive_key", "build_config", "replica_key"]

log = logging.getLogger("service.zenoh")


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
        self.streams: StreamServer | None = None

    # ---------------------------------------------------------------- life
    def start(self) -> None:
        self.session = zenoh.open(build_config(self.settings))
        rid = self.settings.replica_id
        for key in (PLAN_KEY, replica_key(rid)):
            self._queryables.append(self.session.declare_queryable(key, self._make_callback(key), complete=False))
        self._token = self.session.liveliness().declare_token(alive_key(rid))
        self.streams = StreamServer(
            self.session, rid, self.pool, self.metrics, self.is_closing, self.settings.max_body_bytes
        )
        self.streams.start()

    def withdraw(self) -> None:
        """Stop advertising this replica (liveliness token first, then the shared key) and taking streams."""
        dispose(self._token, "undeclare")
        self._token = None
        if self.streams is not None:
            self.streams.withdraw()

    def wait_idle(self, timeout: float) -> bool:
        end = time.monotonic() + timeout
        with self._lock:
            while self._in_flight:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._idle.wait(min(left, 0.1))
        return self.streams is None or self.streams.wait_idle(max(0.0, end - time.monotonic()))

    def close(self) -> None:
        self.withdraw()
        if self.streams is not None:
            self.streams.close()
        for q in self._queryables:
            dispose(q, "undeclare")
        self._queryables.clear()
        dispose(self.session, "close")
        self.session = None

    # ------------------------------------------------------------- queries
    def _make_callback(self, key: str) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            try:
                self._on_query(key, query)
            except Exception:  # a callback must never raise into zenoh
                log.exception("zenoh query handling failed")
                reply_err(query, ErrorInfo("internal", "internal error receiving the query; the service logged it"))

        return on_query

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
            log_event(
                log,
                level,
                "plan",
                transport="zenoh",
                request_id=request_id,
                outcome=outcome,
                ms=round(dt * 1e3, 3),
                key=key,
            )
            with self._lock:
                self._in_flight -= 1
                self._idle.notify_all()

        def refuse(info: ErrorInfo) -> None:
            reply_err(query, info)
            finish(info.code)

        if self.is_closing():
            return refuse(ErrorInfo("unavailable", "replica is shutting down; retry on another replica"))
        refusal, ct = check_query(query, self.settings.max_body_bytes)
        if refusal is not None:
            return refuse(refusal)
        payload = query.payload
        assert payload is not None  # check_query refuses a query without one
        try:
            fut = self.pool.submit(payload.to_bytes(), ct, None)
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
                reply_err(query, ErrorInfo(code, msg))
                finish(code)
                return
            r: WorkerReply = f.result()
            answer(query, key, r.ok, r.body, r.content_type, r.request_id)
            finish(r.code, r.timings_ms, r.request_id)

        fut.add_done_callback(done)
