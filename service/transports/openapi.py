"""The OpenAPI description of ``POST /v1/plan`` (``/openapi.json``, ``/docs``).

The JSON Schemas are generated from the wire dataclasses' field specs
(:func:`fuzzygrasp.client.schema.json_schema`), so the document lists exactly the fields,
bounds, enums and required keys that the decoder enforces; the binary encoding is an opaque
byte string. The request schema is what the service accepts, the response and error schemas
what it sends. Validation itself is :func:`~fuzzygrasp.client.schema.decode_request`, which is
stricter (image sizes must match the intrinsics, etc.).
"""

from __future__ import annotations

import copy
from typing import Any

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    ErrorInfo,
    PlanRequest,
    PlanResponse,
    json_schema,
)

PLAN_REQUEST = json_schema(PlanRequest)
PLAN_RESPONSE = json_schema(PlanResponse, sent=True)
ERROR = json_schema(ErrorInfo, sent=True)
_BINARY = {"type": "string", "format": "binary"}


def _error_response(description: str) -> dict[str, Any]:
    return {"description": description, "content": {CONTENT_TYPE_JSON: {"schema": copy.deepcopy(ERROR)}}}


def example_request() -> dict[str, Any]:
    """A small valid request (32×24 synthetic scene with background), for /docs and schemathesis."""
    import json

    from fuzzygrasp.client.schema import Image, encode_request
    from fuzzygrasp.client.synthetic import synthetic_scene

    sc = synthetic_scene(32, 24, fx=100.0, fy=100.0)
    req = PlanRequest(
        "example-32x24",
        Image.from_array(sc.rgb),
        Image.from_array(sc.depth_m),
        sc.intrinsics,
        background_rgb=Image.from_array(sc.background_rgb),
        background_depth=Image.from_array(sc.background_depth_m),
    )
    return json.loads(encode_request(req, binary=False))


def plan_openapi() -> dict[str, Any]:
    """A fresh copy (FastAPI edits the dicts it is given, so each use needs its own)."""
    d = copy.deepcopy(_plan_openapi())
    d["requestBody"]["content"][CONTENT_TYPE_JSON]["example"] = example_request()
    return d


def error_schema() -> dict[str, Any]:
    return copy.deepcopy(ERROR)


def _plan_openapi() -> dict[str, Any]:
    return {
        "requestBody": {
            "required": True,
            "description": f"A PlanRequest: JSON ({CONTENT_TYPE_JSON}, images base64) or binary ({CONTENT_TYPE_BINARY}).",
            "content": {
                CONTENT_TYPE_JSON: {"schema": PLAN_REQUEST},
                CONTENT_TYPE_BINARY: {"schema": _BINARY},
            },
        },
        "responses": {
            "200": {
                "description": "The plan, in the request's encoding (or the one asked for by Accept).",
                "content": {CONTENT_TYPE_JSON: {"schema": PLAN_RESPONSE}, CONTENT_TYPE_BINARY: {"schema": _BINARY}},
            },
            "400": _error_response("bad_request: the body does not decode"),
            "401": _error_response("unauthorized: missing or wrong bearer token (only when auth is on)"),
            "413": _error_response("too_large: the body exceeds the size cap"),
            "415": _error_response("bad_request: unsupported Content-Type"),
            "422": _error_response("invalid_field: a field is invalid; `field` names it"),
            "408": _error_response(
                "deadline_exceeded: the request's own deadline_ms passed before it could be planned"
            ),
            "500": _error_response("internal: a bug; the service logged it with the request id"),
            "503": _error_response("unavailable: shutting down or overloaded; retry elsewhere"),
            "504": _error_response("deadline_exceeded: the service's own time limit (request_timeout_s) passed"),
        },
    }
