"""The HTTP side of a replica: a FastAPI app factory.

Routes: ``POST /v1/plan``, ``GET /healthz``, ``GET /readyz``, ``GET /metrics``,
``/docs`` and ``/openapi.json``.

Decided here:

* The body is read raw (no pydantic model): the encoding is picked by
  ``Content-Type`` (``application/json`` or ``application/x-grasp-v1``; none
  -> sniffed), and bytes go straight to a planner worker. The response uses
  the request's encoding unless ``Accept`` names exactly one of the two.
* Size cap: ``Content-Length`` over ``max_body_bytes`` is refused before
  reading; a chunked body is counted while streaming and refused as soon as
  it passes the cap (413, ``too_large``).
* Status codes by ErrorInfo code: bad_request 400 (415 for an unsupported
  Content-Type), invalid_field 422, too_large 413, unauthorized 401,
  deadline_exceeded 408 when the request's own ``deadline_ms`` passed before
  planning (a client-chosen limit, so a 4xx) and 504 when the service's own
  ``request_timeout_s`` fired, unavailable 503, internal 500. Every error body is
  the JSON ErrorInfo ``{code, message, field}`` -- also for 404/405.
* Auth (``auth_token`` set): ``Authorization: Bearer <token>`` compared with
  :func:`hmac.compare_digest`; /healthz and /readyz stay open (probes), /metrics
  and /v1/plan need the token. The 401 body says only that a valid token is
  needed.
"""

from __future__ import annotations

import asyncio
import hmac
import logging
import time
from typing import Any, Callable

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from client.schema import CONTENT_TYPE_BINARY, CONTENT_TYPE_JSON, ErrorInfo, encode_error, media_type

from .convert import HTTP_STATUS
from .log import log_event
from .metrics import CONTENT_TYPE_LATEST, Metrics
from .openapi_schemas import error_schema, plan_openapi
from .settings import Settings
from .workers import JobTimeout, PoolUnavailable, WorkerPool, WorkerReply

__all__ = ["create_app", "HttpState"]

log = logging.getLogger("service.http")

_ACCEPTED = (CONTENT_TYPE_JSON, CONTENT_TYPE_BINARY, "text/json", "text/plain")


class HttpState:
    """What the routes need from the running service."""

    def __init__(self, settings: Settings, pool: WorkerPool, metrics: Metrics, is_ready: Callable[[], bool], is_closing: Callable[[], bool]) -> None:
        self.settings = settings
        self.pool = pool
        self.metrics = metrics
        self.is_ready = is_ready
        self.is_closing = is_closing
        self.in_flight = 0


def _err(info: ErrorInfo, status: int | None = None, headers: dict[str, str] | None = None) -> Response:
    return Response(
        content=encode_error(info),
        status_code=status or HTTP_STATUS.get(info.code, 400),
        media_type=CONTENT_TYPE_JSON,
        headers=headers,
    )


def _want_binary(accept: str | None) -> bool | None:
    if not accept:
        return None
    types = {media_type(p) for p in accept.split(",")}
    has_b, has_j = CONTENT_TYPE_BINARY in types, CONTENT_TYPE_JSON in types
    if has_b and not has_j:
        return True
    if has_j and not has_b:
        return False
    return None


async def _read_capped(request: Request, cap: int) -> bytearray | None:
    """The body, or None as soon as it passes ``cap`` bytes (no final copy: the pool copies it once)."""
    buf = bytearray()
    async for chunk in request.stream():
        buf += chunk
        if len(buf) > cap:
            return None
    return buf


def create_app(state: HttpState) -> FastAPI:
    """The FastAPI app of one replica (``state`` holds the pool, settings and metrics)."""
    s = state.settings
    app = FastAPI(
        title="Grasp planning service",
        version="1",
        description="Training-free grasp planning (adaptive fuzzy GMM). Errors are always "
        "`{code, message, field}` JSON. Binary encoding: see client/_codec.py.",
    )
    app.state.grasp = state
    token = s.auth_token.encode() if s.auth_token else None

    def authorized(request: Request) -> bool:
        if token is None:
            return True
        h = request.headers.get("authorization", "")
        scheme, _, given = h.partition(" ")
        return scheme.lower() == "bearer" and hmac.compare_digest(given.strip().encode(), token)

    unauthorized = ErrorInfo("unauthorized", "a valid bearer token is required")
    www = {"WWW-Authenticate": "Bearer"}

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> Response:
        code = {401: "unauthorized", 413: "too_large", 503: "unavailable"}.get(exc.status_code, "bad_request")
        return _err(ErrorInfo(code, str(exc.detail)), exc.status_code)

    @app.exception_handler(Exception)
    async def unexpected(request: Request, exc: Exception) -> Response:
        # A bug in a route: log it, answer with the error body, never a traceback.
        log.error("unhandled error in HTTP route", exc_info=exc, extra={"path": request.url.path})
        return _err(ErrorInfo("internal", "internal error; the service logged the details"), 500)

    @app.post(
        "/v1/plan",
        summary="Plan grasps for one RGB-D frame",
        openapi_extra=plan_openapi(),
        response_class=Response,
    )
    async def plan(request: Request) -> Response:
        t0 = time.perf_counter()

        def refused(info: ErrorInfo, status: int | None = None, headers: dict[str, str] | None = None) -> Response:
            state.metrics.observe("http", info.code, time.perf_counter() - t0)
            log_event(log, logging.WARNING, "plan", transport="http", outcome=info.code, detail=info.message)
            return _err(info, status, headers)

        if not authorized(request):
            return refused(unauthorized, 401, www)
        if state.is_closing():
            return refused(ErrorInfo("unavailable", "replica is shutting down; retry on another replica"))
        ct = request.headers.get("content-type")
        mt = media_type(ct) if ct else None
        if mt is not None and mt not in _ACCEPTED:
            return refused(
                ErrorInfo("bad_request", f"unsupported Content-Type {ct!r:.80}; use {CONTENT_TYPE_JSON} or {CONTENT_TYPE_BINARY}", "content_type"),
                415,
            )
        cap = s.max_body_bytes
        cl = request.headers.get("content-length")
        if cl is not None:
            if not cl.strip().isdigit():
                return refused(ErrorInfo("bad_request", "Content-Length is not a number", "content_length"))
            if int(cl) > cap:
                return refused(ErrorInfo("too_large", f"body is {int(cl)} bytes; the limit is {cap}", "body"))
        t_read = time.perf_counter()
        body = await _read_capped(request, cap)
        read_ms = (time.perf_counter() - t_read) * 1e3
        if body is None:
            return refused(ErrorInfo("too_large", f"body exceeds the limit of {cap} bytes", "body"))
        if not body:
            return refused(ErrorInfo("bad_request", "empty body; send an encoded PlanRequest", "body"))
        state.in_flight += 1
        state.metrics.in_flight.inc()
        try:
            try:
                fut = state.pool.submit(body, ct or "", _want_binary(request.headers.get("accept")))
            except PoolUnavailable as exc:
                return refused(ErrorInfo("unavailable", exc.reason))
            try:
                # the pool's watchdog fires at request_timeout_s; this is only a backstop
                reply: WorkerReply = await asyncio.wait_for(asyncio.wrap_future(fut), timeout=s.request_timeout_s + 5)
            except asyncio.TimeoutError:
                return refused(ErrorInfo("deadline_exceeded", f"no plan within the service's {s.request_timeout_s} s limit"), 504)
            except PoolUnavailable as exc:
                return refused(ErrorInfo("unavailable", exc.reason))
            except JobTimeout as exc:
                return refused(ErrorInfo("deadline_exceeded", str(exc)), 504)
            except Exception:
                log.exception("planner worker failed")
                return refused(ErrorInfo("internal", "a planner worker failed on this request; retry"))
            dt = time.perf_counter() - t0
            state.metrics.observe("http", reply.code, dt, reply.timings_ms)
            log_event(
                log, logging.INFO if reply.ok else logging.WARNING, "plan",
                transport="http", request_id=reply.request_id, outcome=reply.code, ms=round(dt * 1e3, 3), worker=reply.worker,
            )
            status = 200 if reply.ok else HTTP_STATUS.get(reply.code, 400)
            timing = ", ".join(
                [f"read;dur={read_ms:.3f}", f"total;dur={dt * 1e3:.3f}"]
                + [f"{k};dur={v:.3f}" for k, v in reply.timings_ms.items() if k.isidentifier()]
            )
            headers = {"X-Request-Id": reply.request_id[:256].encode("ascii", "replace").decode("ascii"), "Server-Timing": timing}
            return Response(content=reply.body, status_code=status, media_type=reply.content_type, headers=headers)
        finally:
            state.in_flight -= 1
            state.metrics.in_flight.dec()

    @app.get("/healthz", summary="Liveness: the process answers",
             responses={200: {"description": "alive", "content": {"application/json": {"schema": {"type": "object"}}}}})
    async def healthz() -> Any:
        return JSONResponse({"status": "ok", "replica_id": s.replica_id})

    @app.get("/readyz", summary="Readiness: workers up and not shutting down",
             responses={200: {"description": "ready", "content": {"application/json": {"schema": {"type": "object"}}}},
                        503: {"description": "not ready", "content": {"application/json": {"schema": {"type": "object"}}}}})
    async def readyz() -> Any:
        ready = state.is_ready() and not state.is_closing()
        body = {"status": "ready" if ready else "not_ready", "replica_id": s.replica_id, "workers": state.pool.n,
                "shutting_down": state.is_closing()}
        return JSONResponse(body, status_code=200 if ready else 503)

    @app.get("/metrics", summary="Prometheus metrics", response_class=Response,
             responses={200: {"description": "Prometheus text format", "content": {"text/plain": {"schema": {"type": "string"}}}},
                        401: {"description": "unauthorized", "content": {CONTENT_TYPE_JSON: {"schema": error_schema()}}}})
    async def metrics(request: Request) -> Response:
        if not authorized(request):
            return _err(unauthorized, 401, www)
        state.metrics.restarts.set(state.pool.restarts)
        state.metrics.timeouts.set(state.pool.timeouts)
        return Response(state.metrics.render(), media_type=CONTENT_TYPE_LATEST)

    return app
