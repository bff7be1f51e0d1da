"""The compiled decoders (client/_fast.py) against the reference decoder (_plans._decode).

For any JSON object, valid or mutated, decoding through the compiled path gives the same object
(same types all the way down) or the same error (field and message) as the reference, and the
compiled decoder never edits its input.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import inspect
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzygrasp.client import _fast, _plans
from fuzzygrasp.client._codec import _fast_image_from_section, _image_from_section, _loads, _unframe
from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import (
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
    encode_error,
    encode_request,
    encode_response,
)
from tests.client.strategies import error_infos, plan_requests, plan_responses

SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# JSON values a mutation may put anywhere: the edges of each spec kind
json_values = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-3, 40),
        st.sampled_from([2**31, 2**31 + 1, 10**12, -1, 0]),
        st.floats(allow_nan=False, allow_infinity=False, min_value=-1e3, max_value=1e3),
        st.sampled_from([0.0, -0.0, 1.0, 0.5, 1e-300, 3_600_001.0, 11.0]),
        st.text(max_size=4),
        st.sampled_from(["", "1", "01", "x" * 300, "width", "camera_optical", "rgb8", "mono8", "png", "1.0"]),
    ),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=6,
)


def _paths(tree, prefix=()):
    """Every (container, key) in a JSON tree."""
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield tree, k
            yield from _paths(v)
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield tree, i
            yield from _paths(v)


def _mutate(tree, data):
    """Replace, delete or add one value somewhere in ``tree`` (in place)."""
    spots = list(_paths(tree))
    if not spots:
        return
    op = data.draw(st.sampled_from(["replace", "replace", "delete", "add", "rekey"]))
    id_keys = [(p, k) for p, k in spots if isinstance(k, str) and k.isdigit()]  # the int maps' keys
    parent, key = data.draw(st.sampled_from(id_keys if op == "rekey" and id_keys else spots))
    if op == "replace":
        parent[key] = data.draw(json_values)
    elif op == "delete":
        del parent[key]
    elif op == "add" and isinstance(parent, dict):
        parent[data.draw(st.sampled_from(["extra", "0", "1", "frame_id", "schema_version"]))] = data.draw(json_values)
    elif op == "add":
        parent.append(data.draw(json_values))
    elif op == "rekey" and isinstance(parent, dict):
        parent[data.draw(st.sampled_from(["01", "2", "00000000001", "9999999999", "-1", " 1"]))] = parent.pop(key)


def _same(a, b) -> bool:
    """Equal values of the same types, all the way down (0.0 vs 0, tuple vs list, memoryview bytes)."""
    if type(a) is not type(b):
        return False
    if dataclasses.is_dataclass(a):
        return set(vars(a)) == set(vars(b)) and all(_same(v, vars(b)[k]) for k, v in vars(a).items())
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return list(a) == list(b) and all(
            _same(v, b[k]) and type(k) is type(next(iter(b)) if b else k) for k, v in a.items()
        )
    if isinstance(a, float):
        return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))
    if isinstance(a, memoryview):
        return bytes(a) == bytes(b)
    return a == b


def _outcome(fn, cls, d, image_in):
    try:
        return "ok", fn(cls, d, image_in)
    except SchemaError as e:
        return "error", (e.field, e.message)


def _reference(cls, d, image_in):
    return _plans._decode(cls, d, "", image_in)


def _compare(cls, tree, image_ins):
    """``image_ins()``: a fresh (reference image_in, read-only image_in for the compiled path or None)."""
    before = copy.deepcopy(tree)
    fast = _outcome(lambda c, d, ii: _plans._decode_message(c, d, *ii), cls, copy.deepcopy(tree), image_ins())
    ref = _outcome(lambda c, d, ii: _reference(c, d, ii[0]), cls, copy.deepcopy(tree), image_ins())
    assert fast[0] == ref[0], (fast, ref)
    if fast[0] == "ok":
        assert _same(fast[1], ref[1]), (fast[1], ref[1])
    else:
        assert fast[1] == ref[1]
    # the compiled decoder alone: it returns the same object or asks for the reference, and reads only
    probe = copy.deepcopy(tree)
    image_in, fast_image_in = image_ins()
    try:
        out = _fast.fast_decoder(cls)(probe, fast_image_in or (lambda p, v: image_in(p, dict(v))))
    except (_fast.Slow, SchemaError):
        pass
    else:
        assert ref[0] == "ok" and _same(out, ref[1])
    assert probe == before


@SETTINGS
@given(plan_responses, st.data())
def test_response_fast_path_matches_reference(resp, data):
    tree = _loads(encode_response(resp, binary=False))
    _compare(PlanResponse, copy.deepcopy(tree), lambda: (_plans._image_from_json, None))
    for _ in range(data.draw(st.integers(1, 3))):
        _mutate(tree, data)
    _compare(PlanResponse, tree, lambda: (_plans._image_from_json, None))


@SETTINGS
@given(error_infos, st.data())
def test_error_fast_path_matches_reference(err, data):
    tree = _loads(encode_error(err))
    _compare(ErrorInfo, copy.deepcopy(tree), lambda: (_plans._no_images, None))
    _mutate(tree, data)
    _compare(ErrorInfo, tree, lambda: (_plans._no_images, None))


@SETTINGS
@given(plan_requests(), st.booleans(), st.data())
def test_request_fast_path_matches_reference(req, binary, data):
    if binary:
        header, section = _unframe(encode_request(req, binary=True), 1)
        tree = header

        def factory():
            image_in = _image_from_section(section)
            return image_in, _fast_image_from_section(section, image_in)
    else:
        tree, factory = _loads(encode_request(req, binary=False)), lambda: (_plans._image_from_json, None)
    _compare(PlanRequest, copy.deepcopy(tree), factory)
    for _ in range(data.draw(st.integers(1, 3))):
        _mutate(tree, data)
    _compare(PlanRequest, tree, factory)


def test_valid_values_take_the_compiled_path():
    """A message as the encoder writes it never needs the reference (else the fast path is dead code)."""
    resp = PlanResponse(
        "r1",
        grasps=(
            GraspInfo(
                (0.0, 0.1, 0.5), (0.0, 0.0, 0.0, 1.0), 0.04, None, 1, True, RectPx((4.0, 3.0), 0.2, 5.0, 2.5), 2, 1
            ),
        ),
        candidates=(
            CandidateInfo(
                RectPx((1.0, 2.0), 0.0, 1.0, 1.0), 0.5, 1, 0, 1, None, (RuleFailureInfo("width", None, 0.085, "m"),)
            ),
        ),
        k_chosen={1: 2},
        em_iterations={1: {1: 0, 2: 14}},
        timings_ms={"plan": 2.5},
        n_objects=1,
        diagnostics=DiagnosticsInfo(
            Image("mono8", 2, 1, b"\x00\x01"), (GaussianInfo(1, 2, 0, 0.5, (1.0, 2.0), (1.0, 0.0, 1.0)),), "plane"
        ),
    )
    tree = _loads(encode_response(resp, binary=False))
    out = _fast.fast_decoder(PlanResponse)(tree, _plans._image_from_json)
    assert out == resp


CHECK_ALL_ONLY = (
    PlanResponse,
    GraspInfo,
    RectPx,
    CandidateInfo,
    RuleFailureInfo,
    GaussianInfo,
    DiagnosticsInfo,
    ErrorInfo,
    DiagnosticsOptions,
)


def test_post_init_skipped_only_where_it_is_check_all():
    """The compiled decoder builds a class without ``__post_init__`` only when that is exactly ``check_all``
    (read here from the source, independently of the bytecode test the decoder uses)."""
    for cls in (*CHECK_ALL_ONLY, PlanRequest, Image, Intrinsics, GripperSpec):
        body = inspect.getsource(cls.__post_init__).strip().splitlines()[1:]
        one_line = [line.strip() for line in body] == [f"{cls.__name__}.__wire__.check_all(self)"]
        assert _fast._post_init_is_check_all(cls) == one_line == (cls in CHECK_ALL_ONLY), cls


def test_request_mirror_pinned_to_post_init():
    """The compiled request decoder mirrors ``PlanRequest.__post_init__`` (sizes, background pairs):
    a change there must be made in ``_fast._request_mirror`` too; then update this digest."""
    src = inspect.getsource(PlanRequest.__post_init__) + inspect.getsource(PlanRequest._check_image)
    assert hashlib.sha256(src.encode()).hexdigest()[:16] == "7031f1fb770e446f"
    assert _fast._MIRRORS == {PlanRequest: _fast._request_mirror}


def test_valid_request_takes_the_compiled_path():
    """A binary request as the encoder writes it is decoded by the compiled path, images included."""
    rgb = Image.from_array(np.zeros((6, 8, 3), np.uint8))
    depth = Image.from_array(np.full((6, 8), 0.5, np.float32))
    req = PlanRequest("r1", rgb, depth, Intrinsics(20.0, 20.0, 4.0, 3.0, 8, 6), rgb, depth, deadline_ms=500.0)
    header, section = _unframe(encode_request(req, binary=True), 1)
    out = _fast.fast_decoder(PlanRequest)(header, _fast_image_from_section(section, _image_from_section(section)))
    assert out == req and isinstance(out.depth.data, memoryview)
