"""One replica: the worker pool, the Zenoh server and the HTTP server, started and stopped in order.

Start: workers (each warms the planner) -> Zenoh (queryables, then the liveliness
token; with ``zenoh_direct`` each worker's own key, :mod:`.worker_zenoh`) -> HTTP
(on a socket bound here, so port 0 works and the real port is known) -> the
``ready ...`` line on stdout. Shutdown (SIGTERM/SIGINT or
:meth:`Service.request_shutdown`): refuse new requests ``unavailable`` and
withdraw the liveliness token first, let queued and in-flight requests finish
within ``shutdown_grace_s``, then stop HTTP, Zenoh and the workers and exit 0;
a second signal skips the wait. See docs/decisions.md, "Replica start and shutdown".
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import socket
import sys
import time
from collections.abc import Iterator
from typing import Any

import uvicorn

from fuzzygrasp.service.runtime.log import log_event, setup_logging
from fuzzygrasp.service.runtime.metrics import Metrics
from fuzzygrasp.service.runtime.pool import DEFAULT_HANDLER, WorkerPool
from fuzzygrasp.service.runtime.settings import Settings
from fuzzygrasp.service.transports.http import HttpState, create_app, sink_protocol

__all__ = ["Service"]

log = logging.getLogger("service")


class _Server(uvicorn.Server):
    """uvicorn without its own signal handling: the service owns SIGTERM/SIGINT."""

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        yield


class Service:
    """One replica's pool and transports, run by :meth:`run` until a signal or :meth:`request_shutdown`.

    Parameters
    ----------
    settings : Settings
        The validated settings of the replica.
    handler : str or None, default None
        ``"module:function"`` the workers call per request; None: the planner's.
    """

    def __init__(self, settings: Settings, *, handler: str | None = None) -> None:
        self.settings = settings
        self.metrics = Metrics()
        ctx: dict[str, Any] = {
            "replica_id": settings.replica_id,
            "log_level": settings.log_level,
            "log_format": settings.log_format,
            "work_budget": settings.work_budget,
        }
        self.pool = WorkerPool(
            settings.workers,
            context=ctx,
            max_queue=settings.max_queue,
            job_timeout_s=settings.request_timeout_s,
            threads=settings.worker_threads,
            handler=handler or DEFAULT_HANDLER,
        )
        self.pool.on_reply = None
        self.zenoh: Any = None
        self.server: _Server | None = None
        self.http_port: int | None = None
        self._closing = False
        self._started = False
        self._stop: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._signals = 0

    def _on_direct(self, event: str, *args: Any) -> None:
        """Metrics of a query a worker answered on its own Zenoh key (reported over its pipe)."""
        if event == "start":
            self.metrics.in_flight.inc()
            return
        code, seconds, timings, request_id = args
        self.metrics.in_flight.dec()
        self.metrics.observe("zenoh", code, seconds, timings)
        log_event(
            log,
            logging.INFO if code == "ok" else logging.WARNING,
            "plan",
            transport="zenoh",
            direct=True,
            request_id=request_id,
            outcome=code,
            ms=round(seconds * 1e3, 3),
        )

    # ------------------------------------------------------------ state
    def is_closing(self) -> bool:
        return self._closing

    def is_ready(self) -> bool:
        return self._started and self.pool.ready and not self._closing

    def request_shutdown(self) -> None:
        """Thread-safe: begin the graceful shutdown."""
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)

    def _on_signal(self, signum: int) -> None:
        self._signals += 1
        log_event(log, logging.INFO, "signal received; shutting down", signal=signal.Signals(signum).name)
        if self._signals > 1:
            self.settings = self.settings.__class__(**{**self.settings.__dict__, "shutdown_grace_s": 0.001})
        assert self._stop is not None
        self._stop.set()

    # ------------------------------------------------------------ run
    async def run(self) -> int:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        for sig in (signal.SIGTERM, signal.SIGINT):
            with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                self._loop.add_signal_handler(sig, self._on_signal, sig)
        s = self.settings
        t0 = time.perf_counter()
        await asyncio.to_thread(self.pool.start)
        if s.zenoh_enabled:
            from fuzzygrasp.service.transports.zenoh_server import ZenohServer

            self.zenoh = ZenohServer(s, self.pool, self.metrics, self.is_closing)
            try:
                await asyncio.to_thread(self.zenoh.start)
            except Exception as exc:
                raise OSError(
                    f"cannot start Zenoh (mode={s.effective_zenoh_mode}, listen={s.effective_zenoh_listen}, "
                    f"connect={s.zenoh_connect}): {exc}"
                ) from None
            if s.zenoh_direct:
                self.pool.on_direct = self._on_direct
                self.pool.enable_direct(s)
        serve_task = None
        if s.http_enabled:
            # proto=IPPROTO_TCP matters: asyncio sets TCP_NODELAY on accepted
            # sockets only when the listener says TCP; without it Nagle + delayed
            # ACK add ~40 ms to every response (measured). NODELAY is also set on
            # the listener (Linux copies it to accepted sockets).
            family = socket.AF_INET6 if ":" in s.http_host else socket.AF_INET
            sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            try:
                sock.bind((s.http_host, s.http_port))
            except OSError as exc:
                sock.close()
                raise OSError(
                    exc.errno,
                    f"cannot bind HTTP to {s.http_host}:{s.http_port}: {exc.strerror}; "
                    "pick another --http-port (0 = disable HTTP)",
                ) from None
            self.http_port = sock.getsockname()[1]
            state = HttpState(s, self.pool, self.metrics, self.is_ready, self.is_closing)
            self._http_state = state
            config = uvicorn.Config(
                create_app(state),
                http=sink_protocol() or "auto",  # the plan route reads a body straight into an upload slot
                log_config=None,
                access_log=False,
                lifespan="off",
                timeout_graceful_shutdown=5,
                timeout_keep_alive=5,
                server_header=False,
            )
            self.server = _Server(config)
            serve_task = asyncio.create_task(self.server.serve(sockets=[sock]))
            for _ in range(2000):
                if self.server.started or serve_task.done():
                    break
                await asyncio.sleep(0.005)
            if not self.server.started:
                if serve_task.done() and serve_task.exception():
                    raise serve_task.exception()  # type: ignore[misc]
                raise RuntimeError("HTTP server did not start")
        self._started = True
        self.metrics.ready.set(1)
        line = (
            f"ready replica_id={s.replica_id} {s.endpoints_text(self.http_port)} workers={s.workers} pid={os.getpid()}"
        )
        print(line, flush=True)
        log_event(
            log,
            logging.INFO,
            "ready",
            replica_id=s.replica_id,
            startup_s=round(time.perf_counter() - t0, 3),
            endpoints=s.endpoints_text(self.http_port),
        )
        await self._stop.wait()
        await self._shutdown(serve_task)
        return 0

    async def _shutdown(self, serve_task: asyncio.Task | None) -> None:
        s = self.settings
        t0 = time.perf_counter()
        self._closing = True
        self.metrics.ready.set(0)
        self.pool.begin_shutdown()
        if self.zenoh is not None:
            self.zenoh.withdraw()
        log_event(log, logging.INFO, "draining", in_flight=self.pool.in_flight())
        await asyncio.to_thread(self.pool.close, s.shutdown_grace_s)
        end = time.monotonic() + 5.0
        while self.server is not None and self._http_state.in_flight and time.monotonic() < end:
            await asyncio.sleep(0.01)
        if self.zenoh is not None:
            await asyncio.to_thread(self.zenoh.wait_idle, 5.0)
        if self.server is not None:
            self.server.should_exit = True
        if serve_task is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(serve_task, timeout=10)
        if self.zenoh is not None:
            await asyncio.to_thread(self.zenoh.close)
        log_event(log, logging.INFO, "stopped", shutdown_s=round(time.perf_counter() - t0, 3))


def _run_loop(coro: Any, which: str = "auto") -> int:
    """uvloop when installed and not disabled (faster body uploads than asyncio's loop), else asyncio."""
    if which != "asyncio":
        try:
            import uvloop
        except ImportError:
            if which == "uvloop":
                raise OSError("--event-loop uvloop: uvloop is not installed (pip install uvloop)") from None
        else:
            return uvloop.run(coro)
    return asyncio.run(coro)


def run_service(settings: Settings) -> int:
    setup_logging(settings.log_level, settings.log_format)
    svc = Service(settings)
    try:
        return _run_loop(svc.run(), settings.event_loop)
    except Exception as exc:
        if isinstance(exc, OSError):  # e.g. port in use
            log_event(log, logging.ERROR, "could not start", error=str(exc))
            what, code = "cannot start", 2
        else:
            log.exception("service failed")
            what, code = "failed", 1
        print(f"grasp-service: {what}: {exc}", file=sys.stderr, flush=True)
        try:
            svc.pool.close(0.1)
        except Exception:
            pass
        return code
