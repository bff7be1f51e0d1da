"""The one wire schema of the grasp service, shared by client and service.

Types are frozen, validated dataclasses whose every field is defined once, by
the spec in its metadata (see :mod:`._types` for the decisions, :mod:`._fields`
for the specs); two encodings (see :mod:`._codec` for the byte layout): JSON
(``application/json``, images base64 — easy with curl) and binary
(``application/x-grasp-v1``: prefix + JSON header + raw buffers, no base64).
:func:`json_schema` gives a type's JSON Schema (the service's OpenAPI document).
Every decoding failure raises :class:`~fuzzygrasp.client.errors.SchemaError`
naming the field and the fix; constructing a type with a bad value raises it too.

Example::

    import numpy as np
    from fuzzygrasp.client.schema import Image, Intrinsics, PlanRequest, encode_request, decode_request, CONTENT_TYPE_BINARY
    req = PlanRequest("r1", Image.from_array(rgb), Image.from_array(depth_m.astype(np.float32)),
                      Intrinsics(615.0, 615.0, 320.0, 240.0, 640, 480))
    wire = encode_request(req, binary=True)
    assert decode_request(wire, CONTENT_TYPE_BINARY) == req
"""

from __future__ import annotations

from fuzzygrasp.client._codec import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    FORMAT_VERSION,
    MAGIC,
    REQUEST_MEDIA_TYPES,
    SHM_REF_CONTENT_TYPE,
    SHM_REF_NAME_RE,
    decode_error,
    decode_request,
    decode_response,
    encode_error,
    encode_request,
    encode_request_parts,
    encode_response,
    media_type,
)
from fuzzygrasp.client._fields import json_schema
from fuzzygrasp.client._types import (
    COMPRESSED_ENCODINGS,
    DEPTH_ENCODINGS,
    ENCODINGS,
    ERROR_CODES,
    MASK_ENCODINGS,
    MAX_ID_CHARS,
    RAW_ENCODINGS,
    REQUEST_ID_RE,
    RGB_ENCODINGS,
    SCHEMA_VERSION,
    CandidateInfo,
    DiagnosticsInfo,
    DiagnosticsOptions,
    ErrorInfo,
    GaussianInfo,
    GraspInfo,
    GripperSpec,
    Image,
    Intrinsics,
    ParamValue,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
    check_request,
    describe,
)
from fuzzygrasp.client.errors import SchemaError

__all__ = [
    "SCHEMA_VERSION",
    "FORMAT_VERSION",
    "MAGIC",
    "CONTENT_TYPE_JSON",
    "CONTENT_TYPE_BINARY",
    "REQUEST_MEDIA_TYPES",
    "SHM_REF_CONTENT_TYPE",
    "SHM_REF_NAME_RE",
    "ENCODINGS",
    "RAW_ENCODINGS",
    "COMPRESSED_ENCODINGS",
    "RGB_ENCODINGS",
    "DEPTH_ENCODINGS",
    "MASK_ENCODINGS",
    "ERROR_CODES",
    "MAX_ID_CHARS",
    "REQUEST_ID_RE",
    "Intrinsics",
    "Image",
    "GripperSpec",
    "ParamValue",
    "PlanRequest",
    "RectPx",
    "RuleFailureInfo",
    "GraspInfo",
    "CandidateInfo",
    "DiagnosticsOptions",
    "GaussianInfo",
    "DiagnosticsInfo",
    "PlanResponse",
    "ErrorInfo",
    "SchemaError",
    "check_request",
    "describe",
    "json_schema",
    "encode_request",
    "encode_request_parts",
    "decode_request",
    "encode_response",
    "decode_response",
    "encode_error",
    "decode_error",
    "media_type",
]
