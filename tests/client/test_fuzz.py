"""Fuzz the decoders: whatever the bytes, the result is a value or a SchemaError — nothing else."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    ErrorInfo,
    GraspInfo,
    Image,
    Intrinsics,
    PlanRequest,
    PlanResponse,
    RectPx,
    decode_error,
    decode_request,
    decode_response,
    encode_error,
    encode_request,
    encode_response,
)

_REQ = PlanRequest(
    "fuzz",
    Image.from_array(np.arange(8 * 6 * 3, dtype=np.uint8).reshape(6, 8, 3)),
    Image.from_array(np.linspace(0.3, 0.9, 48, dtype=np.float32).reshape(6, 8)),
    Intrinsics(20.0, 20.0, 4.0, 3.0, 8, 6),
    mask=Image.from_array(np.ones((6, 8), np.uint8)),
    params={"k_max": 3, "em_variant": "fuzzy"},
    deadline_ms=500.0,
)
_RESP = PlanResponse(
    "fuzz",
    grasps=(
        GraspInfo((0.0, 0.01, 0.5), (0.0, 0.0, 0.0, 1.0), 0.04, 0.93, 1, True, RectPx((4.0, 3.0), 0.2, 5.0, 2.5), 2, 1),
    ),
    k_chosen={1: 2},
    em_iterations={1: {1: 0, 2: 14}},
    timings_ms={"plan": 2.5},
    n_objects=1,
)
_ERR = ErrorInfo("invalid_field", "fx must be > 0", "intrinsics.fx")

MESSAGES = {
    "request": (decode_request, encode_request(_REQ, True), encode_request(_REQ, False)),
    "response": (decode_response, encode_response(_RESP, True), encode_response(_RESP, False)),
    "error": (decode_error, encode_error(_ERR, True), encode_error(_ERR, False)),
}
CTS = st.sampled_from(
    [CONTENT_TYPE_BINARY, CONTENT_TYPE_JSON, None, "application/json; charset=utf-8", "text/html", ""]
)
KINDS = st.sampled_from(sorted(MESSAGES))
FUZZ = settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _only_schema_errors(decode, data, ct):
    try:
        out = decode(data, ct)
    except SchemaError as e:
        assert e.field and e.message
        # the decoders' last-resort guard turns unexpected exceptions into "undecodable ...":
        # the fuzz must never reach it, i.e. every failure is an anticipated, named one
        assert "undecodable" not in e.message, e
        return None
    return out


@FUZZ
@given(KINDS, st.binary(max_size=600), CTS)
@example("request", b"GRSP\x01\x00\x01\x00\x02\x00\x00\x00{}", CONTENT_TYPE_BINARY)
@example("request", b"GRSP\x01\x00\x01\x00\xff\xff\xff\xff", None)
def test_random_bytes(kind, data, ct):
    decode = MESSAGES[kind][0]
    _only_schema_errors(decode, data, ct)
    _only_schema_errors(decode, b"GRSP\x01\x00" + data, ct)  # past the magic check


@FUZZ
@given(KINDS, st.booleans(), st.data())
def test_truncations(kind, binary, data):
    decode, b, j = MESSAGES[kind]
    wire = b if binary else j
    cut = data.draw(st.integers(0, len(wire) - 1))
    ct = CONTENT_TYPE_BINARY if binary else CONTENT_TYPE_JSON
    assert _only_schema_errors(decode, wire[:cut], ct) is None  # a prefix never decodes


@FUZZ
@given(KINDS, st.booleans(), st.data())
def test_bit_flips(kind, binary, data):
    decode, b, j = MESSAGES[kind]
    wire = bytearray(b if binary else j)
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(wire) - 1))
        wire[i] ^= 1 << data.draw(st.integers(0, 7))
    _only_schema_errors(decode, bytes(wire), CONTENT_TYPE_BINARY if binary else CONTENT_TYPE_JSON)


@FUZZ
@given(st.booleans(), st.data())
def test_splices_of_header_bytes(binary, data):
    """Overwrite a run of the (JSON) header with random printable text: structure-aware garbage."""
    _, b, j = MESSAGES["request"]
    wire = bytearray(b if binary else j)
    end = min(len(wire), 600)
    i = data.draw(st.integers(0, end - 1))
    junk = data.draw(st.text(alphabet='{}[]":,0123456789.-eE nulltruefalseNaN', max_size=20)).encode()
    wire[i : i + len(junk)] = junk
    _only_schema_errors(decode_request, bytes(wire), CONTENT_TYPE_BINARY if binary else CONTENT_TYPE_JSON)


def test_valid_messages_still_decode():
    """The fuzz seeds are themselves valid (so the tests above fuzz real messages)."""
    for kind, (decode, b, j) in MESSAGES.items():
        assert decode(b, CONTENT_TYPE_BINARY) == decode(j, CONTENT_TYPE_JSON), kind
