"""The generated JSON Schemas (OpenAPI) agree with the dataclasses and with the decoder."""

from __future__ import annotations

import copy
import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings

from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_JSON,
    CandidateInfo,
    DiagnosticsInfo,
    DiagnosticsOptions,
    ErrorInfo,
    GaussianInfo,
    GraspInfo,
    GripperSpec,
    Image,
    Intrinsics,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
    decode_request,
    decode_response,
    encode_error,
    encode_request,
    encode_response,
    json_schema,
)
from fuzzygrasp.service.transports import openapi
from tests.client.goldens import GOLDEN_DIR, golden_request
from tests.client.strategies import error_infos, plan_requests, plan_responses

jsonschema = pytest.importorskip("jsonschema")

WIRE_CLASSES = {
    c.__name__: c
    for c in (
        Intrinsics,
        Image,
        GripperSpec,
        PlanRequest,
        RectPx,
        RuleFailureInfo,
        GraspInfo,
        CandidateInfo,
        PlanResponse,
        ErrorInfo,
        DiagnosticsOptions,
        GaussianInfo,
        DiagnosticsInfo,
    )
}
ENVELOPE = {"PlanRequest": {"schema_version"}}  # wire-only keys (PlanResponse has schema_version as a field)


def _objects(schema, where="$"):
    """Every object schema (with a title) inside ``schema``, with where it is."""
    if isinstance(schema, dict):
        if schema.get("type") == "object" and "title" in schema:
            yield where, schema
        for k, v in schema.items():
            yield from _objects(v, f"{where}.{k}")
    elif isinstance(schema, list):
        for i, v in enumerate(schema):
            yield from _objects(v, f"{where}[{i}]")


def _validator(schema):
    return jsonschema.Draft202012Validator(schema, format_checker=jsonschema.Draft202012Validator.FORMAT_CHECKER)


def test_openapi_schemas_list_exactly_the_dataclass_fields():
    doc = openapi.plan_openapi()
    request = doc["requestBody"]["content"][CONTENT_TYPE_JSON]["schema"]
    response = doc["responses"]["200"]["content"][CONTENT_TYPE_JSON]["schema"]
    error = doc["responses"]["422"]["content"][CONTENT_TYPE_JSON]["schema"]
    seen = set()
    for top in (request, response, error):
        for where, s in _objects(top):
            cls = WIRE_CLASSES[s["title"]]
            want = {f.name for f in dataclasses.fields(cls)} | ENVELOPE.get(cls.__name__, set())
            assert set(s["properties"]) == want, where
            assert s["additionalProperties"] is False, where  # the decoder refuses unknown keys
            seen.add(cls.__name__)
    assert seen == set(WIRE_CLASSES)
    assert request["title"] == "PlanRequest" and response["title"] == "PlanResponse" and error["title"] == "ErrorInfo"


def test_required_keys_are_the_decoders():
    req = json_schema(PlanRequest)
    assert req["required"] == ["request_id", "rgb", "depth", "intrinsics"]
    # what the service sends: every key, always, but diagnostics only when the request asked for them
    resp = json_schema(PlanResponse, sent=True)
    assert set(resp["required"]) == {f.name for f in dataclasses.fields(PlanResponse)} - {"diagnostics"}
    d = json.loads(encode_response(PlanResponse("r"), False))
    for k in set(json_schema(PlanResponse)["properties"]) - set(json_schema(PlanResponse)["required"]):
        d.pop(k, None)
    assert decode_response(json.dumps(d).encode(), CONTENT_TYPE_JSON) == PlanResponse("r")  # the rest may be omitted
    with pytest.raises(SchemaError) as e:
        decode_response(b'{"schema_version": "1", "grasps": [], "candidates": []}', CONTENT_TYPE_JSON)
    assert e.value.field == "request_id" and "missing" in e.value.message


def test_schemas_are_valid_json_schema():
    for cls in WIRE_CLASSES.values():
        for sent in (False, True):
            jsonschema.Draft202012Validator.check_schema(json_schema(cls, sent))
    assert json_schema(PlanRequest) == json_schema(PlanRequest) and json_schema(PlanRequest) is not json_schema(
        PlanRequest
    )


def test_golden_files_and_the_example_fit_the_schemas():
    _validator(openapi.PLAN_REQUEST).validate(openapi.example_request())
    _validator(openapi.PLAN_REQUEST).validate(json.loads((GOLDEN_DIR / "plan_request_64x48.json").read_bytes()))
    _validator(openapi.PLAN_RESPONSE).validate(json.loads((GOLDEN_DIR / "plan_response_handmade.json").read_bytes()))
    _validator(openapi.ERROR).validate(json.loads((GOLDEN_DIR / "error_invalid_field.json").read_bytes()))


@settings(max_examples=40, deadline=None)
@given(plan_requests(), plan_responses, error_infos)
def test_everything_the_encoder_writes_fits_the_schemas(req, resp, err):
    _validator(openapi.PLAN_REQUEST).validate(json.loads(encode_request(req, False)))
    _validator(openapi.PLAN_RESPONSE).validate(json.loads(encode_response(resp, False)))
    _validator(openapi.ERROR).validate(json.loads(encode_error(err)))


def _leaves(schema, path=()):
    """(path, numeric/string schema) of every bounded scalar property, through objects (not arrays)."""
    if "anyOf" in schema:
        schema = schema["anyOf"][0]
    if schema.get("type") == "object":
        for k, v in schema.get("properties", {}).items():
            yield from _leaves(v, path + (k,))
    elif any(b in schema for b in ("minimum", "maximum", "exclusiveMinimum", "enum", "maxLength", "minLength")):
        yield path, schema


def _violations(s):
    if "exclusiveMinimum" in s:
        yield s["exclusiveMinimum"] - (1 if s["type"] == "integer" else 0)
    if "minimum" in s:
        yield s["minimum"] - 1
    if "maximum" in s:
        yield s["maximum"] + 1
    if "enum" in s:
        yield "not-one-of-them"
    if "maxLength" in s:
        yield "x" * (s["maxLength"] + 1)
    if s.get("minLength") == 1:
        yield ""


def test_every_bound_in_the_request_schema_is_the_decoders():
    """Break each bounded field of a valid request the way its schema says: schema and decoder both refuse it."""
    req = golden_request()
    req = dataclasses.replace(
        req, mask=Image.from_array(np.ones((req.intrinsics.height, req.intrinsics.width), np.uint8))
    )
    base = json.loads(encode_request(req, False))
    v = _validator(openapi.PLAN_REQUEST)
    n = 0
    for path, s in _leaves(openapi.PLAN_REQUEST):
        for bad in _violations(s):
            d = copy.deepcopy(base)
            o = d
            for k in path[:-1]:
                o = o[k]
            o[path[-1]] = bad
            assert not v.is_valid(d), (path, bad)
            with pytest.raises(SchemaError) as e:
                decode_request(json.dumps(d).encode(), CONTENT_TYPE_JSON)
            assert e.value.field in (".".join(path), path[0]), (path, bad, e.value)
            n += 1
    assert n >= 25


def test_every_bound_in_the_response_schema_is_the_dataclasses():
    base = json.loads((GOLDEN_DIR / "plan_response_handmade.json").read_bytes())
    v = _validator(openapi.PLAN_RESPONSE)
    item = {"grasps": base["grasps"][0], "candidates": base["candidates"][0]}
    n = 0
    for top in ("grasps", "candidates"):
        for path, s in _leaves(openapi.PLAN_RESPONSE["properties"][top]["items"]):
            for bad in _violations(s):
                d = copy.deepcopy(base)
                o = d[top][0] = copy.deepcopy(item[top])
                for k in path[:-1]:
                    o = o[k]
                o[path[-1]] = bad
                assert not v.is_valid(d), (top, path, bad)
                with pytest.raises(SchemaError) as e:
                    decode_response(json.dumps(d).encode(), CONTENT_TYPE_JSON)
                assert e.value.field == ".".join((f"{top}[0]",) + path), (path, bad, e.value)
                n += 1
    assert n >= 15
