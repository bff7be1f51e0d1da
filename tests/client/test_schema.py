"""Round-trips and validation of the wire schema, both encodings."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    ErrorInfo,
    GraspInfo,
    GripperSpec,
    Image,
    Intrinsics,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
    check_request,
    decode_error,
    decode_request,
    decode_response,
    encode_error,
    encode_request,
    encode_response,
)
from tests.client.strategies import error_infos, plan_requests, plan_responses

CT = {True: CONTENT_TYPE_BINARY, False: CONTENT_TYPE_JSON}


def _req(w=16, h=12, request_id="r1", **kw) -> PlanRequest:
    rgb = np.arange(w * h * 3, dtype=np.uint8).reshape(h, w, 3)
    depth = np.full((h, w), 0.5, np.float32)
    return PlanRequest(
        request_id, Image.from_array(rgb), Image.from_array(depth), Intrinsics(50.0, 50.0, w / 2, h / 2, w, h), **kw
    )


@settings(max_examples=60, deadline=None)
@given(plan_requests())
def test_request_round_trip_both_encodings(req):
    for binary in (True, False):
        wire = encode_request(req, binary)
        assert decode_request(wire, CT[binary]) == req
        assert decode_request(wire, None) == req  # sniffed


@settings(max_examples=60, deadline=None)
@given(plan_responses)
def test_response_round_trip_both_encodings(resp):
    for binary in (True, False):
        assert decode_response(encode_response(resp, binary), CT[binary]) == resp


@settings(max_examples=40, deadline=None)
@given(error_infos)
def test_error_round_trip(err):
    assert decode_error(encode_error(err), CONTENT_TYPE_JSON) == err
    assert decode_error(encode_error(err, binary=True), CONTENT_TYPE_BINARY) == err


def test_content_type_parameters_and_case_are_ignored():
    req = _req()
    assert decode_request(encode_request(req, False), "Application/JSON; charset=utf-8") == req
    with pytest.raises(SchemaError) as e:
        decode_request(encode_request(req, False), "image/png")
    assert e.value.field == "content_type" and "application/x-grasp-v1" in e.value.message


def test_binary_decode_is_zero_copy_and_read_only():
    req = _req()
    wire = encode_request(req, True)
    out = decode_request(wire, CONTENT_TYPE_BINARY)
    d = out.depth.to_array()
    assert np.shares_memory(d, np.frombuffer(wire, np.uint8))
    assert not d.flags.writeable
    assert d.dtype == np.float32 and d.shape == (12, 16) and float(d[0, 0]) == 0.5
    assert (out.rgb.to_array() == req.rgb.to_array()).all()


def test_binary_buffers_are_aligned():
    wire = encode_request(_req(w=15, h=7), True)
    hlen = int.from_bytes(wire[8:12], "little")
    header = json.loads(wire[12 : 12 + hlen])
    assert (12 + hlen) % 64 == 0
    assert header["rgb"]["offset"] % 64 == 0 and header["depth"]["offset"] % 64 == 0


def test_from_array_picks_encodings_and_copies_by_default():
    h, w = 4, 5
    cases = {
        "rgb8": np.zeros((h, w, 3), np.uint8),
        "mono8": np.zeros((h, w), np.uint8),
        "16UC1": np.zeros((h, w), np.uint16),
        "32FC1": np.zeros((h, w), np.float64),
    }
    for enc, arr in cases.items():
        img = Image.from_array(arr)
        assert img.encoding == enc and (img.width, img.height) == (w, h)
        arr[...] = 7
        assert not img.to_array().any()  # a copy: later mutation does not leak in
    shared = np.zeros((h, w), np.float32)
    img = Image.from_array(shared, copy=False)
    shared[0, 0] = 3.0
    assert img.to_array()[0, 0] == 3.0
    assert Image.from_array(np.zeros((h, w), ">u2")).to_array().dtype == np.dtype("<u2")
    assert Image.from_array(np.ones((h, w), bool)).to_array().max() == 255
    bgr = Image.from_array(np.zeros((h, w, 3), np.uint8), "bgr8")
    assert bgr.encoding == "bgr8"


@pytest.mark.parametrize(
    "arr,enc,msg",
    [
        (np.zeros((4, 5), np.int16), None, "cannot pick an encoding"),
        (np.zeros((4, 5, 4), np.uint8), None, "cannot pick an encoding"),
        (np.zeros((4, 5), np.uint8), "rgb8", "HxWx3"),
        (np.zeros((4, 5), np.float32), "16UC1", "dtype uint16"),
        (np.zeros((4, 5), np.uint8), "png", "raw encoding"),
        ([[1, 2]], None, "numpy array"),
    ],
)
def test_from_array_rejects(arr, enc, msg):
    with pytest.raises(SchemaError, match=msg):
        Image.from_array(arr, enc)


@pytest.mark.parametrize(
    "make,field,msg",
    [
        (lambda: Intrinsics(0, 50, 8, 6, 16, 12), "intrinsics.fx", "> 0"),
        (lambda: Intrinsics(float("nan"), 50, 8, 6, 16, 12), "intrinsics.fx", "finite"),
        (lambda: Intrinsics(50, 50, 8, 6, 16.0, 12), "intrinsics.width", "integer"),
        (lambda: Intrinsics(50, 50, 800, 6, 16, 12), "intrinsics.cx", "pixels"),
        (lambda: Intrinsics(True, 50, 8, 6, 16, 12), "intrinsics.fx", "number"),
        (lambda: Image("rgb16", 2, 2, b""), "image.encoding", "unknown encoding"),
        (lambda: Image("rgb8", 2, 2, b"\0" * 11), "image.data", "needs 12 bytes"),
        (lambda: Image("png", 2, 2, b"GIF89a"), "image.data", "PNG"),
        (lambda: Image("tiff", 2, 2, b"\0\0\0\0"), "image.data", "TIFF"),
        (lambda: Image("mono8", 0, 2, b""), "image.width", "1..16384"),
        (lambda: Image("mono8", 1, 1, "x"), "image.data", "bytes"),
        (lambda: GripperSpec(max_opening_m=85.0), "gripper.max_opening_m", "metres"),
        (lambda: GripperSpec(plate_width_m=-1), "gripper.plate_width_m", "> 0"),
        (lambda: _req(request_id=""), "request_id", "empty"),
        (lambda: _req(request_id="x" * 300), "request_id", "limit"),
        (lambda: _req(deadline_ms=0), "deadline_ms", "> 0"),
        (lambda: _req(deadline_ms=float("inf")), "deadline_ms", "finite"),
        (lambda: _req(depth_scale_m=float("nan")), "depth_scale_m", "finite"),
        (lambda: _req(params={"k_max": float("nan")}), "params.k_max", "finite"),
        (lambda: _req(params={"k_max": True}), "params.k_max", "number or a string"),
        (lambda: _req(params={"k_max": [1]}), "params.k_max", "number or a string"),
        (lambda: _req(params={"": 1}), "params", "non-empty"),
        (lambda: _req(params=[1]), "params", "mapping"),
        (lambda: _req(gripper={"max_opening_m": 1}), "gripper", "GripperSpec"),
        (
            lambda: _req(background_rgb=Image.from_array(np.zeros((12, 16, 3), np.uint8))),
            "background_depth",
            "together",
        ),
        (lambda: _req(mask=Image.from_array(np.zeros((12, 15), np.uint8))), "mask", "15x12"),
        (lambda: _req(mask=Image.from_array(np.zeros((12, 16), np.float32))), "mask.encoding", "mono8"),
        (
            lambda: GraspInfo((0, 0, 1), (0, 0, 0, 2), 0.01, 0.9, 1, True, RectPx((1, 1), 0, 1, 1), 1, 0),
            "grasp.quaternion_xyzw",
            "unit",
        ),
        (
            lambda: GraspInfo((0, 0, float("nan")), (0, 0, 0, 1), 0.01, 0.9, 1, True, RectPx((1, 1), 0, 1, 1), 1, 0),
            "grasp.position_m[2]",
            "finite",
        ),
        (lambda: RectPx((1,), 0, 1, 1), "rect.center_px", "2 numbers"),
        (lambda: PlanResponse("r", schema_version="2"), "schema_version", "speaks"),
        (lambda: PlanResponse("r", timings_ms={"plan": -1.0}), "timings_ms.plan", ">= 0"),
        (lambda: PlanResponse("r", k_chosen={1: 0}), "k_chosen[1]", "1..1024"),
        (lambda: ErrorInfo("oops", "m"), "code", "unknown error code"),
    ],
)
def test_construction_validation_names_the_field(make, field, msg):
    with pytest.raises(SchemaError) as e:
        make()
    if field is not None:
        assert e.value.field == field, e.value
        assert msg in e.value.message, e.value
    assert isinstance(e.value, ValueError)


def test_request_wrong_sizes_name_the_image():
    rgb = Image.from_array(np.zeros((12, 16, 3), np.uint8))
    depth = Image.from_array(np.zeros((12, 16), np.float32))
    with pytest.raises(SchemaError) as e:
        PlanRequest("r", rgb, depth, Intrinsics(50, 50, 8, 6, 32, 24))
    assert e.value.field == "rgb" and "32x24" in e.value.message
    with pytest.raises(SchemaError) as e:
        PlanRequest("r", depth, rgb, Intrinsics(50, 50, 8, 6, 16, 12))
    assert e.value.field == "rgb.encoding"


def test_rule_failure_non_finite_becomes_none():
    f = RuleFailureInfo("depth", float("nan"), float("inf"), "no depth")
    assert f.value is None and f.limit is None
    assert RuleFailureInfo("width", 0.1, 0.085, "").value == 0.1


def test_check_request_depth_pixels():
    check_request(_req())
    d = np.full((12, 16), np.nan, np.float32)
    d[0, 0] = 0.0
    bad_cases = [
        ("no valid pixel", d),
        ("no valid pixel", np.full((12, 16), np.inf, np.float32)),
        ("negative", np.full((12, 16), -0.5, np.float32)),
        ("negative", np.full((12, 16), -np.inf, np.float32)),
    ]
    for msg, arr in bad_cases:
        req = PlanRequest("r", _req().rgb, Image.from_array(arr), _req().intrinsics)
        with pytest.raises(SchemaError, match=msg) as e:
            check_request(req)
        assert e.value.field == "depth"
    partly = np.full((12, 16), np.nan, np.float32)
    partly[3, 3] = 0.7
    check_request(PlanRequest("r", _req().rgb, Image.from_array(partly), _req().intrinsics))
    zeros16 = PlanRequest("r", _req().rgb, Image.from_array(np.zeros((12, 16), np.uint16)), _req().intrinsics)
    with pytest.raises(SchemaError, match="no valid pixel"):
        check_request(zeros16)


# float32 values that sit on the check's edges: both zeros, both NaNs, both infinities, the
# smallest subnormal and normal, the largest finite, and ordinary depths of both signs
_EDGE_F32 = np.array(
    [0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 1e-45, -1e-45, 1.2e-38, 3.4e38, -3.4e38, 0.5, -0.5, 2.0],
    np.float32,
)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.integers(0, len(_EDGE_F32) - 1), min_size=1, max_size=40),
    st.sampled_from(["depth", "background_depth"]),
)
def test_check_request_depth_f32_matches_the_definition(picks, path):
    """Refused iff a pixel is < 0 (negative) or none is finite and > 0 (no valid pixel), naming the image."""
    vals = _EDGE_F32[picks]
    d = np.resize(vals, (12, 16)) if len(vals) > 1 else np.full((12, 16), vals[0], np.float32)
    d = np.ascontiguousarray(d, np.float32)
    good = np.full((12, 16), 0.5, np.float32)
    base = _req()
    imgs = {"depth": good, "background_depth": good, path: d}
    req = PlanRequest(
        "r",
        base.rgb,
        Image.from_array(imgs["depth"]),
        base.intrinsics,
        background_rgb=base.rgb,
        background_depth=Image.from_array(imgs["background_depth"]),
    )
    with np.errstate(invalid="ignore"):
        negative = bool((d < 0).any())
        valid = bool((np.isfinite(d) & (d > 0)).any())
    if negative or not valid:
        with pytest.raises(SchemaError, match="negative" if negative else "no valid pixel") as e:
            check_request(req)
        assert e.value.field == path
    else:
        check_request(req)


def _json_req() -> dict:
    return json.loads(encode_request(_req(), False))


@pytest.mark.parametrize(
    "mutate,field,msg",
    [
        (lambda d: d.pop("intrinsics"), "intrinsics", "missing"),
        (lambda d: d["intrinsics"].pop("fy"), "intrinsics.fy", "missing"),
        (lambda d: d["intrinsics"].update(fx=0), "intrinsics.fx", "> 0"),
        (lambda d: d["intrinsics"].update(fx="615"), "intrinsics.fx", "number"),
        (lambda d: d.update(extra=1), "extra", "unknown field"),
        (lambda d: d["rgb"].update(encoding="jpeg"), "rgb.encoding", "unknown encoding"),
        (lambda d: d["rgb"].update(data="***"), "rgb.data", "base64"),
        (lambda d: d["rgb"].update(data=12), "rgb.data", "base64 string"),
        (lambda d: d["rgb"].update(data=d["rgb"]["data"][:-8]), "rgb.data", "needs"),
        (lambda d: d["depth"].update(width=17), "depth.data", "needs"),
        (lambda d: d.update(schema_version="9"), "schema_version", "speaks"),
        (lambda d: d.update(request_id=5), "request_id", "string"),
        (lambda d: d.update(rgb=[1, 2]), "rgb", "JSON object"),
        (lambda d: d.update(params={"k": None}), "params.k", "number or a string"),
        (lambda d: d.update(gripper={"max_opening_m": 0.1, "finger": 1}), "gripper.finger", "unknown field"),
    ],
)
def test_json_decode_names_the_field(mutate, field, msg):
    d = _json_req()
    mutate(d)
    with pytest.raises(SchemaError) as e:
        decode_request(json.dumps(d).encode(), CONTENT_TYPE_JSON)
    assert e.value.field == field, e.value
    assert msg in e.value.message, e.value


def test_json_optional_fields_may_be_omitted_or_null():
    d = _json_req()
    for k in ("schema_version", "params", "deadline_ms", "depth_scale_m"):
        d.pop(k)
    d["mask"] = None
    d["gripper"] = {"max_opening_m": 0.05}
    req = decode_request(json.dumps(d).encode(), CONTENT_TYPE_JSON)
    assert req.gripper == GripperSpec(max_opening_m=0.05) and req.depth_scale_m == 0.001 and req.mask is None


@pytest.mark.parametrize(
    "body,field",
    [
        (b'{"request_id": NaN}', "body"),
        (b'{"a": Infinity}', "body"),
        (b'{"a": 1, "a": 2}', "a"),
        (b"[" * 100000, "body"),
        (b'{"request_id":"r","width":' + b"9" * 5000 + b"}", "body"),
        (b"\xff\xfe", "body"),
        (b"", "body"),
        (b"42", "body"),
    ],
)
def test_garbage_json(body, field):
    with pytest.raises(SchemaError) as e:
        decode_request(body, CONTENT_TYPE_JSON)
    assert e.value.field == field


def test_binary_malformed_messages():
    wire = encode_request(_req(), True)
    hlen = int.from_bytes(wire[8:12], "little")
    cases = {
        "bad magic": b"XXXX" + wire[4:],
        "format_version": wire[:4] + b"\x02\x00" + wire[6:],
        "kind": wire[:6] + b"\x02" + wire[7:],
        "flags": wire[:7] + b"\x01" + wire[8:],
        "header_length": wire[:8] + (10**8).to_bytes(4, "little") + wire[12:],
        "truncated": wire[:-1],
        "trailing": wire + b"\0",
    }
    for name, body in cases.items():
        with pytest.raises(SchemaError) as e:
            decode_request(body, CONTENT_TYPE_BINARY)
        assert e.value.field in ("body", "format_version", "kind", "flags", "header_length", "buffers_length"), name
    header = json.loads(wire[12 : 12 + hlen])
    header["depth"]["offset"] = header["buffers_length"]
    h = json.dumps(header).encode()
    body = wire[:8] + len(h).to_bytes(4, "little") + h + wire[12 + hlen :]
    with pytest.raises(SchemaError) as e:
        decode_request(body, CONTENT_TYPE_BINARY)
    assert e.value.field == "depth.length" and "run past" in e.value.message
    header["depth"]["offset"] = -1
    h = json.dumps(header).encode()
    with pytest.raises(SchemaError) as e:
        decode_request(wire[:8] + len(h).to_bytes(4, "little") + h + wire[12 + hlen :], CONTENT_TYPE_BINARY)
    assert e.value.field == "depth.offset"
    with pytest.raises(SchemaError) as e:
        decode_response(wire, CONTENT_TYPE_BINARY)
    assert e.value.field == "kind" and "response" in e.value.message


def test_response_json_keys_and_nested_field_paths():
    g = GraspInfo((0, 0, 0.5), (0, 0, 0, 1), 0.03, 0.9, 1, True, RectPx((3, 4), 0.1, 10, 5), 2, 0)
    resp = PlanResponse("r1", grasps=(g,), k_chosen={1: 2}, em_iterations={1: {2: 12}}, timings_ms={"plan": 1.5})
    d = json.loads(encode_response(resp, False))
    assert d["k_chosen"] == {"1": 2} and d["em_iterations"] == {"1": {"2": 12}}
    assert d["grasps"][0]["quaternion_xyzw"] == [0, 0, 0, 1]
    d["grasps"][0]["rect"]["width_px"] = -3
    with pytest.raises(SchemaError) as e:
        decode_response(json.dumps(d).encode(), CONTENT_TYPE_JSON)
    assert e.value.field == "grasps[0].rect.width_px"
    d = json.loads(encode_response(resp, False))
    d["k_chosen"] = {"one": 2}
    with pytest.raises(SchemaError) as e:
        decode_response(json.dumps(d).encode(), CONTENT_TYPE_JSON)
    assert e.value.field == "k_chosen"
    d = json.loads(encode_response(resp, False))
    del d["grasps"][0]["viable"]
    with pytest.raises(SchemaError) as e:
        decode_response(json.dumps(d).encode(), CONTENT_TYPE_JSON)
    assert e.value.field == "grasps[0].viable"


def test_encode_rejects_wrong_types():
    with pytest.raises(SchemaError):
        encode_request("nope", True)  # type: ignore[arg-type]
    with pytest.raises(SchemaError):
        encode_response(ErrorInfo("internal", "x"), True)  # type: ignore[arg-type]
    with pytest.raises(SchemaError):
        decode_request(12345)  # type: ignore[arg-type]


def test_images_repr_is_short_and_equality_is_by_content():
    req = _req()
    assert len(repr(req)) < 800
    wire = encode_request(req, True)
    assert decode_request(wire) == decode_request(bytes(wire))
    assert math.isclose(decode_request(wire).intrinsics.fx, 50.0)


def test_pickle_and_copy_even_with_zero_copy_views():
    import copy
    import pickle

    req = decode_request(encode_request(_req(), True))  # images are memoryviews into the message
    assert isinstance(req.rgb.data, memoryview)
    assert pickle.loads(pickle.dumps(req)) == req
    assert copy.deepcopy(req) == req


def test_content_type_mismatch_is_named():
    req = _req()
    with pytest.raises(SchemaError) as e:
        decode_request(encode_request(req, True), CONTENT_TYPE_JSON)
    assert e.value.field == "content_type" and CONTENT_TYPE_BINARY in e.value.message
    with pytest.raises(SchemaError) as e:
        decode_request(encode_request(req, False), CONTENT_TYPE_BINARY)
    assert e.value.field == "content_type" and "looks like JSON" in e.value.message
