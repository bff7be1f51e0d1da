"""The gripper's palm on the wire: optional fields, old clients' requests keep decoding, bad values name the field."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    GripperSpec,
    decode_request,
    encode_request,
)
from fuzzygrasp.service.planner.types import GripperSpec as PlannerGripper
from fuzzygrasp.service.request.convert import request_to_planner
from tests.client.goldens import GOLDEN_DIR, golden_request

_PALM_KEYS = ("finger_length_m", "palm_width_m", "palm_length_m", "min_opening_m")


def test_palm_defaults_are_the_planners():
    wire, planner = GripperSpec(), PlannerGripper()
    assert [getattr(wire, k) for k in _PALM_KEYS] == [getattr(planner, k) for k in _PALM_KEYS]


def test_a_request_without_the_palm_fields_decodes_to_the_defaults():
    """An old client's JSON (no palm keys in ``gripper``) is the same request as today's defaults."""
    doc = json.loads((GOLDEN_DIR / "plan_request_64x48.json").read_bytes())
    for k in _PALM_KEYS:
        del doc["gripper"][k]
    req = decode_request(json.dumps(doc).encode(), CONTENT_TYPE_JSON)
    assert req == golden_request() and req.gripper == GripperSpec()


def test_a_binary_request_without_the_palm_fields_decodes_to_the_defaults():
    """The binary header is JSON: blank the palm keys out (same length, offsets unchanged)."""
    data = encode_request(golden_request(), True)
    g = GripperSpec()
    tail = "".join(f',"{k}":{json.dumps(getattr(g, k))}' for k in _PALM_KEYS).encode()
    assert data.count(tail) == 1
    old = data.replace(tail, b" " * len(tail))
    assert decode_request(old, CONTENT_TYPE_BINARY) == golden_request()


def test_palm_fields_round_trip_and_reach_the_planner():
    spec = GripperSpec(max_opening_m=0.07, finger_length_m=0.06, palm_width_m=0.09, palm_length_m=0.05)
    req = dataclasses.replace(golden_request(), gripper=spec)
    for binary, ct in ((True, CONTENT_TYPE_BINARY), (False, CONTENT_TYPE_JSON)):
        back = decode_request(encode_request(req, binary), ct)
        assert back.gripper == spec
    g = request_to_planner(req).gripper
    assert (g.finger_length_m, g.palm_width_m, g.palm_length_m) == (0.06, 0.09, 0.05)
    assert g.max_opening_m == 0.07


@pytest.mark.parametrize(
    "field,value",
    [
        ("finger_length_m", 0.0),
        ("finger_length_m", -0.01),
        ("finger_length_m", math.nan),
        ("palm_width_m", -0.001),
        ("palm_length_m", 5.0),
        ("palm_width_m", "wide"),
    ],
)
def test_bad_palm_values_are_schema_errors_naming_the_field(field, value):
    with pytest.raises(SchemaError) as ei:
        GripperSpec(**{field: value})
    assert ei.value.field == f"gripper.{field}"


def test_bad_palm_value_on_the_wire_names_the_field():
    doc = json.loads((GOLDEN_DIR / "plan_request_64x48.json").read_bytes())
    doc["gripper"]["palm_width_m"] = -1
    with pytest.raises(SchemaError) as ei:
        decode_request(json.dumps(doc).encode(), CONTENT_TYPE_JSON)
    assert ei.value.field == "gripper.palm_width_m"


def test_zero_palm_turns_the_check_off():
    g = request_to_planner(dataclasses.replace(golden_request(), gripper=GripperSpec(palm_width_m=0.0))).gripper
    assert not g.has_palm


def test_min_opening_must_be_below_the_maximum():
    with pytest.raises(SchemaError) as ei:
        GripperSpec(max_opening_m=0.05, min_opening_m=0.05)
    assert ei.value.field == "gripper.min_opening_m"
    assert GripperSpec(max_opening_m=0.05, min_opening_m=0.006).min_opening_m == 0.006
