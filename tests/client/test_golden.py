"""Golden files: stable bytes, both encodings decode to the same request."""

from __future__ import annotations

import pytest

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    decode_error,
    decode_request,
    decode_response,
    encode_error,
    encode_request,
    encode_response,
)
from tests.client.goldens import GOLDEN_DIR, golden_bytes, golden_error, golden_request, handmade_response

_DECODE = {"plan_request": decode_request, "plan_response": decode_response, "error": decode_error}
_ENCODE = {"plan_request": encode_request, "plan_response": encode_response, "error": encode_error}


@pytest.mark.parametrize("name", sorted(golden_bytes()))
def test_golden_files_reencode_to_the_same_bytes(name):
    """decode → encode reproduces each file byte for byte: the wire format has not moved."""
    path = GOLDEN_DIR / name
    assert path.exists(), f"{path} missing; run .venv/bin/python -m tests.client.goldens"
    kind = next(k for k in _DECODE if name.startswith(k))
    binary = name.endswith(".bin")
    data = path.read_bytes()
    msg = _DECODE[kind](data, CONTENT_TYPE_BINARY if binary else CONTENT_TYPE_JSON)
    assert _ENCODE[kind](msg, binary) == data


def test_goldens_are_what_the_generator_makes():
    """The generator is integer-deterministic, so regenerating changes nothing."""
    for name, data in golden_bytes().items():
        assert (GOLDEN_DIR / name).read_bytes() == data, name


def test_golden_request_both_encodings_agree():
    j = decode_request((GOLDEN_DIR / "plan_request_64x48.json").read_bytes(), CONTENT_TYPE_JSON)
    b = decode_request((GOLDEN_DIR / "plan_request_64x48.bin").read_bytes(), CONTENT_TYPE_BINARY)
    assert j == b == golden_request()
    assert j.rgb.to_array().shape == (48, 64, 3) and j.depth.to_array().shape == (48, 64)
    assert (j.rgb.to_array() != j.background_rgb.to_array()).any(axis=2).sum() > 80  # the bar is visible


def test_golden_response_and_error():
    j = decode_response((GOLDEN_DIR / "plan_response_handmade.json").read_bytes(), CONTENT_TYPE_JSON)
    b = decode_response((GOLDEN_DIR / "plan_response_handmade.bin").read_bytes(), CONTENT_TYPE_BINARY)
    assert j == b == handmade_response()
    assert j.best is not None and j.best.viable and j.candidates[1].failures[0].rule == "width"
    assert decode_error((GOLDEN_DIR / "error_invalid_field.json").read_bytes()) == golden_error()
