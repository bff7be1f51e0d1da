"""Size of the binary encoding, and a benchmark of the codec's hot path (no timing asserts).

``python -m tests.client.test_perf`` prints the best-of-rounds cost of encoding and decoding a
640x480 binary request (rgb8 + 32FC1 + background) and a response of 5 grasps and 20
candidates with failures, binary and JSON (the response decode runs on every SDK round trip).
"""

from __future__ import annotations

import math
import time

import numpy as np

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    CandidateInfo,
    GraspInfo,
    Image,
    Intrinsics,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
    decode_request,
    decode_response,
    encode_request,
    encode_response,
)


def _request(background: bool = False) -> PlanRequest:
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    depth = rng.uniform(0.3, 1.0, (480, 640)).astype(np.float32)
    bg = {}
    if background:
        bg = {
            "background_rgb": Image.from_array(rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)),
            "background_depth": Image.from_array(rng.uniform(0.3, 1.0, (480, 640)).astype(np.float32)),
        }
    return PlanRequest(
        "perf",
        Image.from_array(rgb),
        Image.from_array(depth),
        Intrinsics(615.0, 615.0, 319.5, 239.5, 640, 480),
        params={"k_max": 4},
        **bg,
    )


def _response() -> PlanResponse:
    grasps = tuple(
        GraspInfo(
            (0.01 * i, -0.02, 0.7 + 0.01 * i),
            (0.0, 0.0, math.sin(0.15 * i), math.cos(0.15 * i)),
            0.043 + 0.001 * i,
            0.9 - 0.01 * i,
            1 + i % 2,
            i < 3,
            RectPx((100.0 + i, 200.5 + i), 0.3 * i, 30.25 + i, 15.125),
            2,
            i % 2,
        )
        for i in range(5)
    )
    rules = [
        (),
        (RuleFailureInfo("width", 0.131, 0.085, "opening exceeds the gripper"),),
        (RuleFailureInfo("collision", 0.004, 0.0, "plate collides"), RuleFailureInfo("quality", 0.2, 0.5, "S(R) low")),
        (RuleFailureInfo("depth", None, None, "no depth under the rectangle"),),
    ]
    cands = tuple(
        CandidateInfo(
            RectPx((50.0 + i, 60.0 + 2 * i), 0.1 * i, 20.0 + i, 10.0),
            None if i % 4 == 3 else 0.8 - 0.01 * i,
            1 + i % 3,
            i % 3,
            1 + i % 2,
            None if i % 4 == 3 else 0.05 + 0.001 * i,
            rules[i % 4],
        )
        for i in range(20)
    )
    return PlanResponse(
        "perf",
        grasps=grasps,
        candidates=cands,
        k_chosen={1: 2, 2: 3},
        em_iterations={1: {1: 0, 2: 17}, 2: {1: 0, 2: 9}},
        timings_ms={"segment": 0.3, "fit": 1.1, "rectangles": 0.2, "plan": 1.8},
        n_objects=2,
    )


def measure(reps: int = 300, rounds: int = 5) -> dict[str, float]:
    """Best round's cost per call in ms (the machine's cost without neighbours' noise), and sizes."""
    req, resp = _request(background=True), _response()
    req_wire, resp_bin, resp_json = encode_request(req, True), encode_response(resp, True), encode_response(resp, False)
    ops = {
        "encode_request_ms": lambda: encode_request(req, True),
        "decode_request_ms": lambda: decode_request(req_wire, CONTENT_TYPE_BINARY),
        "encode_response_bin_ms": lambda: encode_response(resp, True),
        "decode_response_bin_ms": lambda: decode_response(resp_bin, CONTENT_TYPE_BINARY),
        "encode_response_json_ms": lambda: encode_response(resp, False),
        "decode_response_json_ms": lambda: decode_response(resp_json, CONTENT_TYPE_JSON),
    }
    out: dict[str, float] = {}
    for name, fn in ops.items():
        best = math.inf
        for _ in range(rounds):
            t = time.perf_counter()
            for _ in range(reps):
                fn()
            best = min(best, (time.perf_counter() - t) / reps * 1e3)
        out[name] = best
    out.update(request_bytes=len(req_wire), response_bin_bytes=len(resp_bin), response_json_bytes=len(resp_json))
    return out


def test_binary_request_is_the_images_plus_a_small_header():
    n = len(encode_request(_request(), True))
    assert n == 921600 + 1228800 + 448 or n < 921600 + 1228800 + 4096


def test_parts_are_the_same_bytes_without_copying_images():
    from fuzzygrasp.client.schema import encode_request_parts

    req = _request()
    parts = encode_request_parts(req)
    assert b"".join(parts) == encode_request(req, True)
    assert any(p is req.depth.data for p in parts)  # the image buffer itself, not a copy


def test_benchmark_messages_round_trip():
    resp = _response()
    assert decode_response(encode_response(resp, True), CONTENT_TYPE_BINARY) == resp
    assert sum(len(c.failures) for c in resp.candidates) == 20 and len(resp.grasps) == 5


if __name__ == "__main__":
    for k, v in measure().items():
        print(f"{k}: {v:.4f}" if isinstance(v, float) else f"{k}: {v}")
