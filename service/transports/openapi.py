"""JSON Schemas of the wire encoding for the OpenAPI document (``/openapi.json``).

Hand-written from :mod:`client._codec` (the JSON encoding) so that the docs
and schemathesis see the real body: images are objects with a base64
``data``; the binary encoding is documented as an opaque byte string. These
schemas describe what the service *accepts and sends*; validation itself is
done by :func:`client.schema.decode_request`, which is stricter (sizes must
match the intrinsics, etc.).
"""

from __future__ import annotations

import copy
from typing import Any

from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, CONTENT_TYPE_JSON, ENCODINGS, ERROR_CODES

_num = {"type": "number"}
_vec2 = {"type": "array", "items": _num, "minItems": 2, "maxItems": 2}
_vec3 = {"type": "array", "items": _num, "minItems": 3, "maxItems": 3}
_vec4 = {"type": "array", "items": _num, "minItems": 4, "maxItems": 4}

IMAGE = {
    "type": "object",
    "description": "An image: raw encodings are tightly packed little-endian rows; png/tiff carry the file bytes.",
    "required": ["encoding", "width", "height", "data"],
    "additionalProperties": False,
    "properties": {
        "encoding": {"type": "string", "enum": list(ENCODINGS)},
        "width": {"type": "integer", "minimum": 1, "maximum": 16384},
        "height": {"type": "integer", "minimum": 1, "maximum": 16384},
        "data": {"type": "string", "format": "byte", "description": "base64 of the image bytes"},
    },
}

INTRINSICS = {
    "type": "object",
    "description": "Pinhole intrinsics in pixels.",
    "required": ["fx", "fy", "cx", "cy", "width", "height"],
    "additionalProperties": False,
    "properties": {
        "fx": {"type": "number", "exclusiveMinimum": 0},
        "fy": {"type": "number", "exclusiveMinimum": 0},
        "cx": _num,
        "cy": _num,
        "width": {"type": "integer", "minimum": 1, "maximum": 16384},
        "height": {"type": "integer", "minimum": 1, "maximum": 16384},
    },
}

GRIPPER = {
    "type": "object",
    "additionalProperties": False,
    "properties": {
        "max_opening_m": {"type": "number", "exclusiveMinimum": 0},
        "plate_width_m": {"type": "number", "exclusiveMinimum": 0},
        "plate_length_m": {"type": "number", "exclusiveMinimum": 0},
        "finger_depth_m": {"type": "number", "exclusiveMinimum": 0},
        "clearance_m": {"type": "number", "minimum": 0},
    },
}


def _nullable(s: dict[str, Any]) -> dict[str, Any]:
    return {"anyOf": [s, {"type": "null"}]}


PLAN_REQUEST = {
    "type": "object",
    "title": "PlanRequest",
    "description": "One planning request (JSON encoding). The same fields travel in the binary encoding's header.",
    "required": ["request_id", "rgb", "depth", "intrinsics"],
    "additionalProperties": False,
    "properties": {
        "schema_version": {"type": "string", "enum": ["1"]},
        "request_id": {"type": "string", "minLength": 1, "maxLength": 256},
        "rgb": IMAGE,
        "depth": IMAGE,
        "intrinsics": INTRINSICS,
        "background_rgb": _nullable(IMAGE),
        "background_depth": _nullable(IMAGE),
        "mask": _nullable(IMAGE),
        "gripper": _nullable(GRIPPER),
        "params": _nullable({"type": "object", "additionalProperties": {"anyOf": [{"type": "number"}, {"type": "string"}]}}),
        "deadline_ms": _nullable({"type": "number", "exclusiveMinimum": 0}),
        "depth_scale_m": _nullable({"type": "number", "exclusiveMinimum": 0}),
    },
}

RECT = {
    "type": "object",
    "required": ["center_px", "angle_rad", "width_px", "height_px"],
    "properties": {"center_px": _vec2, "angle_rad": _num, "width_px": _num, "height_px": _num},
}

GRASP = {
    "type": "object",
    "required": ["position_m", "quaternion_xyzw", "width_m", "quality", "object_id", "viable", "rect", "k", "component", "frame_id"],
    "properties": {
        "position_m": _vec3,
        "quaternion_xyzw": _vec4,
        "width_m": _num,
        "quality": _nullable(_num),
        "object_id": {"type": "integer"},
        "viable": {"type": "boolean"},
        "rect": RECT,
        "k": {"type": "integer"},
        "component": {"type": "integer"},
        "frame_id": {"type": "string"},
    },
}

CANDIDATE = {
    "type": "object",
    "required": ["rect", "quality", "k", "component", "object_id", "width_m", "failures"],
    "properties": {
        "rect": RECT,
        "quality": _nullable(_num),
        "k": {"type": "integer"},
        "component": {"type": "integer"},
        "object_id": {"type": "integer"},
        "width_m": _nullable(_num),
        "failures": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["rule", "value", "limit", "message"],
                "properties": {
                    "rule": {"type": "string"},
                    "value": {"anyOf": [_num, {"type": "null"}]},
                    "limit": {"anyOf": [_num, {"type": "null"}]},
                    "message": {"type": "string"},
                },
            },
        },
    },
}

PLAN_RESPONSE = {
    "type": "object",
    "title": "PlanResponse",
    "required": ["schema_version", "request_id", "grasps", "candidates", "k_chosen", "em_iterations", "timings_ms", "n_objects", "message", "replica_id"],
    "properties": {
        "schema_version": {"type": "string"},
        "request_id": {"type": "string"},
        "grasps": {"type": "array", "items": GRASP},
        "candidates": {"type": "array", "items": CANDIDATE},
        "k_chosen": {"type": "object", "additionalProperties": {"type": "integer"}},
        "em_iterations": {"type": "object", "additionalProperties": {"type": "object", "additionalProperties": {"type": "integer"}}},
        "timings_ms": {"type": "object", "additionalProperties": _num},
        "n_objects": {"type": "integer"},
        "message": {"type": "string"},
        "replica_id": {"type": "string"},
    },
}

ERROR = {
    "type": "object",
    "title": "ErrorInfo",
    "required": ["code", "message", "field"],
    "additionalProperties": False,
    "properties": {
        "code": {"type": "string", "enum": list(ERROR_CODES)},
        "message": {"type": "string"},
        "field": {"anyOf": [{"type": "string"}, {"type": "null"}]},
    },
}

_BINARY = {"type": "string", "format": "binary"}


def _error_response(description: str) -> dict[str, Any]:
    return {"description": description, "content": {CONTENT_TYPE_JSON: {"schema": copy.deepcopy(ERROR)}}}


def example_request() -> dict[str, Any]:
    """A small valid request (32×24 synthetic scene with background), for /docs and schemathesis."""
    import json

    from fuzzygrasp.client.schema import Image, PlanRequest, encode_request
    from fuzzygrasp.client.synthetic import synthetic_scene

    sc = synthetic_scene(32, 24, fx=100.0, fy=100.0)
    req = PlanRequest(
        "example-32x24", Image.from_array(sc.rgb), Image.from_array(sc.depth_m), sc.intrinsics,
        background_rgb=Image.from_array(sc.background_rgb), background_depth=Image.from_array(sc.background_depth_m),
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
            "408": _error_response("deadline_exceeded: the request's own deadline_ms passed before it could be planned"),
        "500": _error_response("internal: a bug; the service logged it with the request id"),
            "503": _error_response("unavailable: shutting down or overloaded; retry elsewhere"),
            "504": _error_response("deadline_exceeded: the service's own time limit (request_timeout_s) passed"),
        },
    }
