"""One request, start to end, inside a planner worker: bytes in, bytes out.

:func:`handle` never raises: every outcome is a
:class:`~fuzzygrasp.service.runtime.protocol.WorkerReply` carrying an encoded
PlanResponse or an encoded ErrorInfo (JSON). Decided here: the response's
encoding follows the request's unless the transport says otherwise (HTTP
``Accept``); ``deadline_ms`` counts from the service's receipt, so a request
that waited past it in the queue is answered ``deadline_exceeded`` unplanned,
while one whose planning overruns still gets its answer. See
docs/decisions.md, "Request handling".
"""

from __future__ import annotations

import logging
import time
from typing import Any

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    ErrorInfo,
    check_request,
    decode_request,
    encode_error,
    encode_response,
    media_type,
)
from fuzzygrasp.service.request.convert import (
    ServiceError,
    error_from_exception,
    request_to_planner,
    result_to_response,
)
from fuzzygrasp.service.runtime.protocol import WorkerReply

__all__ = ["handle", "warm_up", "plan_bytes", "release"]

log = logging.getLogger("service.handler")
_plan = None
_held: list[Any] = []  # the last request's objects, until :func:`release`


def _planner():
    global _plan
    if _plan is None:
        from fuzzygrasp.service.planner import plan

        _plan = plan
    return _plan


def warm_up(context: dict[str, Any]) -> None:
    """Import the planner (numpy, OpenCV) and set up logging before the worker says ready."""
    from fuzzygrasp.service.runtime.log import setup_logging

    setup_logging(context.get("log_level", "info"), context.get("log_format", "json"))
    try:
        _planner()
    except ImportError as exc:  # the planner is being written; requests will say so
        log.warning("planner not importable yet: %s", exc)


def _error(info: ErrorInfo, request_id: str, timings: dict[str, float]) -> WorkerReply:
    return WorkerReply(
        ok=False,
        body=encode_error(info),
        content_type=CONTENT_TYPE_JSON,
        code=info.code,
        request_id=request_id,
        message=info.message,
        timings_ms=timings,
    )


def release() -> None:
    """Free what the last :func:`handle` call kept (its planner arrays, its views into the slot)."""
    _held.clear()


def plan_bytes(
    data: Any,
    content_type: str | None,
    want_binary: bool | None,
    context: dict[str, Any],
    queued_ms: float = 0.0,
    *,
    hold: bool = False,
) -> WorkerReply:
    """Decode, validate, convert, plan, encode; never raises.

    Parameters
    ----------
    data : bytes-like
        The encoded request (binary or JSON).
    content_type : str or None
        Its media type; None: sniffed from the binary magic.
    want_binary : bool or None
        The response's encoding; None: the request's.
    context : dict
        The worker's context (``replica_id``, ``work_budget``, ...).
    queued_ms : float, default 0.0
        How long the request waited for a worker.
    hold : bool, default False
        Keep the request's objects alive until :func:`release`, so the worker
        sends the reply before it frees them.

    Returns
    -------
    WorkerReply
        The encoded response or error; ``timings_ms`` holds ``queue``,
        ``decode``, ``plan`` and ``encode`` (the response body has all but
        ``encode``, which is timed after it is built).
    """
    timings: dict[str, float] = {"queue": queued_ms}
    request_id = ""
    try:
        t0 = time.perf_counter()
        req = decode_request(data, content_type)
        request_id = req.request_id
        mt = media_type(content_type)
        binary_in = mt == CONTENT_TYPE_BINARY or (mt is None and bytes(data[:4]) == b"GRSP")
        binary_out = binary_in if want_binary is None else want_binary
        if req.deadline_ms is not None and queued_ms > req.deadline_ms:
            raise ServiceError(
                "deadline_exceeded",
                f"request waited {queued_ms:.1f} ms for a planner, past its deadline of {req.deadline_ms:.1f} ms; "
                "retry with a longer deadline or on another replica",
                "deadline_ms",
            )
        check_request(req)
        inputs = request_to_planner(req, float(context.get("work_budget", 1.0)))
        t1 = time.perf_counter()
        timings["decode"] = (t1 - t0) * 1e3
        result = _planner()(**inputs.as_kwargs())
        t2 = time.perf_counter()
        timings["plan"] = (t2 - t1) * 1e3
        resp = result_to_response(
            request_id,
            result,
            replica_id=context.get("replica_id", ""),
            extra_timings_ms=timings,
            diagnostics=req.diagnostics,
        )
        body = encode_response(resp, binary=binary_out)
        timings["encode"] = (time.perf_counter() - t2) * 1e3
        if hold:
            _held.append((inputs, result, req))  # freed by release(), after the reply is on its way
        del inputs, result, req
        return WorkerReply(
            ok=True,
            body=body,
            content_type=CONTENT_TYPE_BINARY if binary_out else CONTENT_TYPE_JSON,
            code="ok",
            request_id=request_id,
            message=resp.message,
            timings_ms=timings,
        )
    except Exception as exc:  # every outcome must become a reply
        info = error_from_exception(exc, request_id)
        return _error(info, request_id, timings)


def handle(
    view: memoryview, content_type: str, want_binary: bool | None, context: dict[str, Any], queued_ms: float
) -> WorkerReply:
    """The worker entry point (:mod:`fuzzygrasp.service.runtime.worker`); it calls :func:`release` after replying."""
    return plan_bytes(view, content_type, want_binary, context, queued_ms, hold=True)
