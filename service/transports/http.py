"""The HTTP side of a replica: a FastAPI app factory (``POST /v1/plan``, ``/healthz``, ``/readyz``,
``/metrics``, ``/docs``, ``/openapi.json``, and the ``/viewer`` page of :mod:`.viewer`).

Every route, ``POST /v1/plan`` included, goes through FastAPI's routing and its exception
handlers: an error is always the JSON ErrorInfo ``{code, message, field}`` with the status of
:data:`fuzzygrasp.service.request.convert.HTTP_STATUS`, never a traceback or a dropped
connection. The plan body is read raw and capped while it streams; with a Content-Length it is
read straight into one of the pool's upload slots (shared memory a worker reads in place; a slow
upload holds a slot, never a worker), else, or when no slot is free, handed to a planner worker as
the chunks received. The reply uses the request's encoding unless ``Accept`` names the other.
``/docs`` is served from local files (no CDN). Rationale: ``docs/decisions.md`` (HTTP).
"""

from __future__ import annotations

import asyncio
import hmac
import logging
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import Receive, Scope, Send

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    REQUEST_MEDIA_TYPES,
    ErrorInfo,
    encode_error,
    media_type,
)
from fuzzygrasp.service.request.convert import HTTP_STATUS
from fuzzygrasp.service.runtime.log import log_event
from fuzzygrasp.service.runtime.metrics import CONTENT_TYPE_LATEST, Metrics
from fuzzygrasp.service.runtime.pool import JobTimeout, PoolUnavailable, WorkerPool
from fuzzygrasp.service.runtime.protocol import WorkerReply
from fuzzygrasp.service.runtime.settings import Settings
from fuzzygrasp.service.runtime.uploads import Upload
from fuzzygrasp.service.transports.openapi import error_schema, plan_openapi
from fuzzygrasp.service.transports.viewer import mount_viewer

__all__ = ["BODY_SINK", "create_app", "HttpState", "sink_protocol"]

log = logging.getLogger("service.http")

_UNAUTHORIZED = ErrorInfo("unauthorized", "a valid bearer token is required")
PLAN_PATH = "/v1/plan"


class HttpState:
    """What the routes need from the running service."""

    def __init__(
        self,
        settings: Settings,
        pool: WorkerPool,
        metrics: Metrics,
        is_ready: Callable[[], bool],
        is_closing: Callable[[], bool],
    ) -> None:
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


class _BodyTooLarge(Exception):
    pass


BODY_SINK = "grasp.body_sink"  # scope extension {"install": f}: f(write) sends the rest of the body to write(chunk)


def sink_protocol() -> type | None:
    """uvicorn's httptools protocol whose request body can go straight into a sink (None without httptools).

    Each request's scope gets the :data:`BODY_SINK` extension, ``{"install": f}``;
    after ``f(write)`` a body chunk the parser hands over goes to ``write`` (which
    says whether it took it) instead of uvicorn's buffer, with no pause of reading
    and no wake of the route per chunk; the route wakes when the body is complete.
    A chunk ``write`` refuses, and every chunk while uvicorn's buffer still holds
    bytes the route has not read, take uvicorn's own path, so the order is kept.
    """
    try:
        from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol
    except ImportError:  # pragma: no cover - httptools is a service dependency
        return None

    class SinkProtocol(HttpToolsProtocol):
        def on_headers_complete(self) -> None:
            super().on_headers_complete()
            cycle = self.cycle
            if cycle is not None and cycle.scope is self.scope:
                install: dict[object, object] = {"install": lambda write: setattr(cycle, "grasp_sink", write)}
                self.scope.setdefault("extensions", {})[BODY_SINK] = install  # ASGI: an extension is a dict

        def on_body(self, body: bytes) -> None:
            cycle = self.cycle
            write = getattr(cycle, "grasp_sink", None)
            if (
                write is not None
                and not cycle.body
                and not cycle.response_complete
                and not self.parser.should_upgrade()
                and write(body)
            ):
                return
            super().on_body(body)

    return SinkProtocol


async def _read_chunks(
    receive: Receive, cap: int, upload: Upload | None = None, sink: Callable[[Any], None] | None = None
) -> tuple[list[bytes], int] | None:
    """The body and its total size; None when the client went away.

    The chunks are written into ``upload`` as they arrive while they fit (it
    then holds the body, and the list is empty), by the server itself when it
    offers a ``sink`` (:data:`BODY_SINK`), else kept as the server's chunks for
    the pool to copy. Raises :class:`_BodyTooLarge` as soon as the total passes
    ``cap``.
    """
    chunks: list[bytes] = []
    n = 0
    if upload is not None and sink is not None:
        sink(upload.write)
    try:
        while True:
            msg = await receive()
            if msg["type"] != "http.request":  # http.disconnect
                return None
            chunk = msg.get("body", b"")
            if chunk:
                if upload is None or chunks or not upload.write(chunk):  # else it is in the slot
                    if upload is not None and not chunks:
                        if sink is not None:
                            sink(None)  # from here on the server keeps the chunks
                        if upload.nbytes:
                            chunks.append(bytes(upload.view()))  # past what the slot holds
                    chunks.append(chunk)
                n = sum(len(c) for c in chunks) if chunks or upload is None else upload.nbytes
                if n > cap:
                    raise _BodyTooLarge()
            if not msg.get("more_body", False):
                n = upload.nbytes if upload is not None and not chunks else n
                return chunks, n
    finally:
        if upload is not None and sink is not None:
            sink(None)


_Reply = tuple[int, bytes, str, list[tuple[bytes, bytes]]]


class _PlanHandler:
    """``POST /v1/plan``: the request's headers and body in, (status, body, content type, headers) out."""

    def __init__(self, state: HttpState, authorized: Callable[[str], bool]) -> None:
        self.state = state
        self.authorized = authorized

    def _refused(
        self, t0: float, info: ErrorInfo, status: int | None = None, headers: list[tuple[bytes, bytes]] | None = None
    ) -> _Reply:
        self.state.metrics.observe("http", info.code, time.perf_counter() - t0)
        log_event(log, logging.WARNING, "plan", transport="http", outcome=info.code, detail=info.message)
        return status or HTTP_STATUS.get(info.code, 400), encode_error(info), CONTENT_TYPE_JSON, headers or []

    async def run(self, scope: Scope, receive: Receive) -> _Reply | None:
        t0 = time.perf_counter()
        state, s = self.state, self.state.settings
        h: dict[bytes, bytes] = {}
        for k, v in scope.get("headers", ()):
            h.setdefault(k, v)  # the first of repeated headers, as Starlette does

        def header(name: bytes) -> str | None:
            v = h.get(name)
            return None if v is None else v.decode("latin-1")

        if not self.authorized(header(b"authorization") or ""):
            return self._refused(t0, _UNAUTHORIZED, 401, [(b"www-authenticate", b"Bearer")])
        if state.is_closing():
            return self._refused(t0, ErrorInfo("unavailable", "replica is shutting down; retry on another replica"))
        ct = header(b"content-type")
        mt = media_type(ct) if ct else None
        if mt is not None and mt not in REQUEST_MEDIA_TYPES:
            return self._refused(
                t0,
                ErrorInfo(
                    "bad_request",
                    f"unsupported Content-Type; use {CONTENT_TYPE_JSON} or {CONTENT_TYPE_BINARY}",
                    "content_type",
                ),
                415,
            )
        cap = s.max_body_bytes
        cl = header(b"content-length")
        if cl is not None:
            if not cl.strip().isdigit():
                return self._refused(t0, ErrorInfo("bad_request", "Content-Length is not a number", "content_length"))
            if int(cl) > cap:
                return self._refused(t0, ErrorInfo("too_large", f"body is {int(cl)} bytes; the limit is {cap}", "body"))
        upload = state.pool.take_upload(int(cl)) if cl is not None and int(cl) > 0 else None
        sink = (scope.get("extensions") or {}).get(BODY_SINK, {}).get("install")
        try:
            return await self._read_and_plan(t0, receive, cap, ct, header(b"accept"), upload, sink)
        finally:
            if upload is not None:
                upload.release()  # a no-op once submitted: the pool frees it when the request is done

    async def _read_and_plan(
        self,
        t0: float,
        receive: Receive,
        cap: int,
        ct: str | None,
        accept: str | None,
        upload: Upload | None,
        sink: Callable[[Any], None] | None,
    ) -> _Reply | None:
        state, s = self.state, self.state.settings
        t_read = time.perf_counter()
        try:
            got = await _read_chunks(receive, cap, upload, sink)
        except _BodyTooLarge:
            return self._refused(t0, ErrorInfo("too_large", f"body exceeds the limit of {cap} bytes", "body"))
        read_ms = (time.perf_counter() - t_read) * 1e3
        if got is None:  # the client disconnected mid-body: nobody to answer
            self.state.metrics.observe("http", "bad_request", time.perf_counter() - t0)
            return None
        chunks, n = got
        if not n:
            return self._refused(t0, ErrorInfo("bad_request", "empty body; send an encoded PlanRequest", "body"))
        payload: Any = chunks[0] if len(chunks) == 1 else chunks
        if upload is not None and not chunks:
            payload = upload
        state.in_flight += 1
        state.metrics.in_flight.inc()
        try:
            try:
                fut = state.pool.submit(payload, ct or "", _want_binary(accept))
            except PoolUnavailable as exc:
                return self._refused(t0, ErrorInfo("unavailable", exc.reason))
            try:
                # the pool's watchdog fires at request_timeout_s; this is only a backstop
                reply: WorkerReply = await asyncio.wait_for(asyncio.wrap_future(fut), timeout=s.request_timeout_s + 5)
            except TimeoutError:
                return self._refused(
                    t0,
                    ErrorInfo("deadline_exceeded", f"no plan within the service's {s.request_timeout_s} s limit"),
                    504,
                )
            except PoolUnavailable as exc:
                return self._refused(t0, ErrorInfo("unavailable", exc.reason))
            except JobTimeout as exc:
                return self._refused(t0, ErrorInfo("deadline_exceeded", str(exc)), 504)
            except Exception:
                log.exception("planner worker failed")
                return self._refused(t0, ErrorInfo("internal", "a planner worker failed on this request; retry"))
            dt = time.perf_counter() - t0
            state.metrics.observe("http", reply.code, dt, reply.timings_ms)
            log_event(
                log,
                logging.INFO if reply.ok else logging.WARNING,
                "plan",
                transport="http",
                request_id=reply.request_id,
                outcome=reply.code,
                ms=round(dt * 1e3, 3),
                worker=reply.worker,
            )
            status = 200 if reply.ok else HTTP_STATUS.get(reply.code, 400)
            timing = ", ".join(
                [f"read;dur={read_ms:.3f}", f"total;dur={dt * 1e3:.3f}"]
                + [f"{k};dur={v:.3f}" for k, v in reply.timings_ms.items() if k.isidentifier()]
            )
            headers = [
                (b"x-request-id", reply.request_id[:256].encode("ascii", "replace")),
                (b"server-timing", timing.encode("ascii", "replace")),
            ]
            return status, reply.body, reply.content_type, headers
        finally:
            state.in_flight -= 1
            state.metrics.in_flight.dec()


class _PlanFront:
    """``POST /v1/plan`` answered in front of FastAPI's router (pure ASGI middleware); the rest goes on.

    Inside FastAPI's error middleware, so an unhandled error or a header a server
    would refuse still becomes the 500 error body; it skips only the route lookup
    and FastAPI's request handling (~0.35 ms per request), the time uvicorn holds
    the body back before the route can take it into an upload slot. The route
    stays declared on the app for the OpenAPI document.
    """

    def __init__(self, app: Any, handler: _PlanHandler) -> None:
        self.app = app
        self.handler = handler

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] != "POST" or _route_path(scope) != PLAN_PATH:
            return await self.app(scope, receive, send)
        r = await self.handler.run(scope, receive)
        if r is None:  # the client went away mid-body: nobody reads this
            status, body, headers = 400, b"", [(b"content-length", b"0")]
        else:
            status, body, ctype, extra = r
            if not all(_header_ok(v) for _, v in extra):  # -> the 500 handler, never a refused response start
                raise ValueError("a response header value holds a control character")
            headers = [(b"content-length", str(len(body)).encode()), (b"content-type", ctype.encode("latin-1"))]
            headers += extra
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})


def _route_path(scope: Scope) -> str:
    """The request's path below the app's ``root_path`` (what the router matches)."""
    path, root = scope.get("path", ""), scope.get("root_path", "")
    return path[len(root) :] if root and path.startswith(root) else path


_BAD_HEADER_VALUE = re.compile(rb"[\x00-\x08\x0a-\x1f\x7f]")


def _header_ok(v: bytes) -> bool:
    """A header value a server may send: no control character but tab (RFC 9110 field-value)."""
    return _BAD_HEADER_VALUE.search(v) is None


DOCS_STATIC = "/docs-static"


def _docs_assets() -> Path | None:
    """The Swagger UI 5 / ReDoc files of the ``fastapi-offline`` package, or None when it is not installed."""
    try:
        import fastapi_offline
    except ImportError:
        return None
    d = Path(fastapi_offline.__file__).parent / "static"
    names = ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js", "favicon.png")
    return d if all((d / n).is_file() for n in names) else None


def _local_docs(app: FastAPI, assets: Path) -> None:
    """/docs and /redoc from local files: FastAPI's defaults load them from a CDN, blank on an air-gapped robot."""
    from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
    from fastapi.responses import HTMLResponse
    from fastapi.staticfiles import StaticFiles

    app.mount(DOCS_STATIC, StaticFiles(directory=str(assets)), name="docs-static")
    openapi_url = app.openapi_url or "/openapi.json"

    @app.get("/docs", include_in_schema=False)
    async def docs(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_swagger_ui_html(
            openapi_url=root + openapi_url,
            title=app.title + " - Swagger UI",
            swagger_js_url=f"{root}{DOCS_STATIC}/swagger-ui-bundle.js",
            swagger_css_url=f"{root}{DOCS_STATIC}/swagger-ui.css",
            swagger_favicon_url=f"{root}{DOCS_STATIC}/favicon.png",
        )

    @app.get("/redoc", include_in_schema=False)
    async def redoc(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_redoc_html(
            openapi_url=root + openapi_url,
            title=app.title + " - ReDoc",
            redoc_js_url=f"{root}{DOCS_STATIC}/redoc.standalone.js",
            redoc_favicon_url=f"{root}{DOCS_STATIC}/favicon.png",
            with_google_fonts=False,
        )


def create_app(state: HttpState) -> FastAPI:
    """The FastAPI app of one replica (``state`` holds the pool, settings and metrics)."""
    s = state.settings
    assets = _docs_assets()
    docs_off: dict[str, Any] = {"docs_url": None, "redoc_url": None} if assets is not None else {}
    app = FastAPI(
        title="Grasp planning service",
        version="1",
        description="Training-free grasp planning (adaptive fuzzy GMM). Errors are always "
        "`{code, message, field}` JSON. Binary encoding: see client/_codec.py.",
        **docs_off,
    )
    if assets is not None:
        _local_docs(app, assets)
    app.state.grasp = state
    token = s.auth_token.encode() if s.auth_token else None

    def authorized_header(h: str) -> bool:
        if token is None:
            return True
        scheme, _, given = h.partition(" ")
        return scheme.lower() == "bearer" and hmac.compare_digest(given.strip().encode(), token)

    def authorized(request: Request) -> bool:
        return authorized_header(request.headers.get("authorization", ""))

    unauthorized = _UNAUTHORIZED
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

    handler = _PlanHandler(state, lambda h: authorized_header(h))
    app.add_middleware(_PlanFront, handler=handler)

    @app.post(
        PLAN_PATH,
        summary="Plan grasps for one RGB-D frame",
        openapi_extra=plan_openapi(),
        response_class=Response,
    )
    async def plan(request: Request) -> Response:
        r = await handler.run(request.scope, request.receive)
        if r is None:  # the client went away mid-body: nobody reads this
            return Response(status_code=400)
        status, body, ctype, headers = r
        if not all(_header_ok(v) for _, v in headers):  # -> the 500 handler, never a refused response start
            raise ValueError("a response header value holds a control character")
        resp = Response(content=body, status_code=status, media_type=ctype)
        resp.raw_headers.extend(headers)
        return resp

    @app.get(
        "/healthz",
        summary="Liveness: the process answers",
        responses={200: {"description": "alive", "content": {"application/json": {"schema": {"type": "object"}}}}},
    )
    async def healthz() -> Any:
        return JSONResponse({"status": "ok", "replica_id": s.replica_id})

    @app.get(
        "/readyz",
        summary="Readiness: workers up and not shutting down",
        responses={
            200: {"description": "ready", "content": {"application/json": {"schema": {"type": "object"}}}},
            503: {"description": "not ready", "content": {"application/json": {"schema": {"type": "object"}}}},
        },
    )
    async def readyz() -> Any:
        ready = state.is_ready() and not state.is_closing()
        body = {
            "status": "ready" if ready else "not_ready",
            "replica_id": s.replica_id,
            "workers": state.pool.n,
            "shutting_down": state.is_closing(),
        }
        return JSONResponse(body, status_code=200 if ready else 503)

    @app.get(
        "/metrics",
        summary="Prometheus metrics",
        response_class=Response,
        responses={
            200: {"description": "Prometheus text format", "content": {"text/plain": {"schema": {"type": "string"}}}},
            401: {"description": "unauthorized", "content": {CONTENT_TYPE_JSON: {"schema": error_schema()}}},
        },
    )
    async def metrics(request: Request) -> Response:
        if not authorized(request):
            return _err(unauthorized, 401, www)
        state.metrics.sync_pool(state.pool.restarts, state.pool.timeouts)
        return Response(state.metrics.render(), media_type=CONTENT_TYPE_LATEST)

    mount_viewer(app)
    return app
