"""Fuzz the worker-side handler with mutated golden requests: never an exception, never `internal`."""

from __future__ import annotations

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, CONTENT_TYPE_JSON, decode_error, decode_response
from fuzzygrasp.service.request.handler import plan_bytes
from tests.service.e2e_helpers import golden_bytes

GOLD_BIN = golden_bytes("bin")
GOLD_JSON = json.loads(golden_bytes("json"))
OK_CODES = {"bad_request", "invalid_field", "deadline_exceeded"}


def _check(body: bytes, ct: str) -> None:
    r = plan_bytes(body, ct, None, {})
    if r.ok:
        assert decode_response(r.body, r.content_type).request_id
    else:
        assert r.code in OK_CODES, (r.code, r.body[:300])
        assert decode_error(r.body).message


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_binary_requests(data):
    buf = bytearray(GOLD_BIN)
    for _ in range(data.draw(st.integers(1, 8))):
        i = data.draw(st.integers(0, len(buf) - 1))
        buf[i] = data.draw(st.integers(0, 255))
    if data.draw(st.booleans()):
        buf = buf[: data.draw(st.integers(0, len(buf)))]
    _check(bytes(buf), CONTENT_TYPE_BINARY)


_json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**40), 2**40)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(
        [
            "request_id",
            "intrinsics",
            "rgb",
            "depth",
            "params",
            "gripper",
            "deadline_ms",
            "depth_scale_m",
            "mask",
            "background_rgb",
            "schema_version",
        ]
    ),
    st.sampled_from([None, "fx", "width", "encoding", "data", "k_max", "max_opening_m", "height"]),
    _json_values,
)
def test_mutated_json_fields(key, sub, value):
    d = json.loads(json.dumps(GOLD_JSON))
    if sub is not None and isinstance(d.get(key), dict):
        d[key][sub] = value
    else:
        d[key] = value
    _check(json.dumps(d).encode(), CONTENT_TYPE_JSON)
