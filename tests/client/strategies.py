"""Hypothesis strategies for the wire schema (shared by the client tests)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from fuzzygrasp.client.schema import (
    ERROR_CODES,
    RAW_ENCODINGS,
    CandidateInfo,
    ErrorInfo,
    GraspInfo,
    GripperSpec,
    Image,
    Intrinsics,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e6, max_value=1e6)
nonneg = st.floats(min_value=0.0, max_value=1e4, allow_nan=False)
text = st.text(max_size=40)
ident = st.text(st.characters(min_codepoint=0x21, max_codepoint=0x7E), min_size=1, max_size=30)  # a request id
param_name = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,19}", fullmatch=True)
sizes = st.tuples(st.integers(1, 12), st.integers(1, 10))


@st.composite
def raw_image(draw, w: int, h: int, encodings=tuple(RAW_ENCODINGS)) -> Image:
    enc = draw(st.sampled_from(encodings))
    ch, dt = RAW_ENCODINGS[enc]
    n = w * h * ch * np.dtype(dt).itemsize
    data = draw(st.binary(min_size=n, max_size=n))
    return Image(enc, w, h, data)


@st.composite
def intrinsics(draw, w: int, h: int) -> Intrinsics:
    f = draw(st.floats(0.5, 50.0 * max(w, h)))
    return Intrinsics(
        f, draw(st.floats(0.5, 50.0 * max(w, h))), draw(st.floats(-w, 2 * w)), draw(st.floats(-h, 2 * h)), w, h
    )


params = st.dictionaries(
    param_name,
    st.one_of(st.integers(-(2**53), 2**53), finite, st.text(max_size=20)),
    max_size=5,
)


@st.composite
def plan_requests(draw) -> PlanRequest:
    w, h = draw(sizes)
    bg = draw(st.booleans())
    return PlanRequest(
        request_id=draw(ident),
        rgb=draw(raw_image(w, h, ("rgb8", "bgr8"))),
        depth=draw(raw_image(w, h, ("32FC1", "16UC1"))),
        intrinsics=draw(intrinsics(w, h)),
        background_rgb=draw(raw_image(w, h, ("rgb8", "bgr8"))) if bg else None,
        background_depth=draw(raw_image(w, h, ("32FC1", "16UC1"))) if bg else None,
        mask=draw(st.none() | raw_image(w, h, ("mono8",))),
        gripper=draw(
            st.none() | st.builds(GripperSpec, st.floats(1e-3, 2.0), st.floats(1e-4, 1.0), st.floats(1e-4, 1.0))
        ),
        params=draw(params),
        deadline_ms=draw(st.none() | st.floats(0.01, 3.6e6)),
        depth_scale_m=draw(st.floats(1e-6, 10.0)),
    )


rects = st.builds(RectPx, st.tuples(finite, finite), finite, nonneg, nonneg)


@st.composite
def quaternions(draw):
    q = draw(st.tuples(*[st.floats(-1, 1)] * 4))
    n = math.sqrt(sum(x * x for x in q))
    if n < 1e-3:
        return (0.0, 0.0, 0.0, 1.0)
    return tuple(x / n for x in q)


grasps = st.builds(
    GraspInfo,
    st.tuples(finite, finite, finite),
    quaternions(),
    nonneg,
    st.floats(-1, 1),
    st.integers(0, 100),
    st.booleans(),
    rects,
    st.integers(1, 32),
    st.integers(0, 31),
    ident,
)
failures = st.builds(
    RuleFailureInfo,
    st.sampled_from(["width", "collision", "quality", "depth"]),
    st.none() | finite,
    st.none() | finite,
    text,
)
candidates = st.builds(
    CandidateInfo,
    rects,
    st.floats(-1, 1),
    st.integers(1, 32),
    st.integers(0, 31),
    st.integers(0, 100),
    nonneg,
    st.lists(failures, max_size=3).map(tuple),
)
small_int_map = st.dictionaries(st.integers(0, 1000), st.integers(1, 32), max_size=4)
plan_responses = st.builds(
    PlanResponse,
    request_id=st.one_of(st.just(""), ident),
    grasps=st.lists(grasps, max_size=3).map(tuple),
    candidates=st.lists(candidates, max_size=3).map(tuple),
    k_chosen=small_int_map,
    em_iterations=st.dictionaries(
        st.integers(0, 100), st.dictionaries(st.integers(0, 32), st.integers(0, 10000), max_size=3), max_size=3
    ),
    timings_ms=st.dictionaries(st.text(min_size=0, max_size=16), nonneg, max_size=5),
    n_objects=st.integers(0, 100),
    message=text,
    replica_id=st.text(max_size=20),
)
error_infos = st.builds(ErrorInfo, st.sampled_from(ERROR_CODES), text, st.none() | st.text(max_size=30))
