"""Cost of the binary encoding for a 640x480 rgb8 + 32FC1 request (target: encode+decode well under 0.3 ms).

The assertion is deliberately loose (shared CI cores); the measured figure goes in the README.
Run `python -m tests.client.test_perf` for the numbers.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, Image, Intrinsics, PlanRequest, decode_request, encode_request


def _request() -> PlanRequest:
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    depth = rng.uniform(0.3, 1.0, (480, 640)).astype(np.float32)
    return PlanRequest("perf", Image.from_array(rgb), Image.from_array(depth),
                       Intrinsics(615.0, 615.0, 319.5, 239.5, 640, 480), params={"k_max": 4})


def measure(reps: int = 300, rounds: int = 5) -> dict[str, float]:
    req = _request()
    wire = encode_request(req, True)
    enc, dec = [], []
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(reps):
            encode_request(req, True)
        enc.append((time.perf_counter() - t) / reps * 1e3)
        t = time.perf_counter()
        for _ in range(reps):
            decode_request(wire, CONTENT_TYPE_BINARY)
        dec.append((time.perf_counter() - t) / reps * 1e3)
    e, d = min(enc), min(dec)  # best round: the machine's cost without neighbours' noise
    return {"encode_ms": e, "decode_ms": d, "total_ms": e + d, "encode_ms_median": statistics.median(enc),
            "decode_ms_median": statistics.median(dec), "bytes": len(wire)}


def test_binary_encode_decode_is_cheap():
    m = measure(reps=50, rounds=3)
    assert m["bytes"] == 921600 + 1228800 + 448 or m["bytes"] < 921600 + 1228800 + 4096
    assert m["decode_ms"] < 0.5, m  # zero-copy: independent of the image size
    assert m["total_ms"] < 3.0, m  # generous: one 2 MB memcpy plus headers


if __name__ == "__main__":
    for k, v in measure().items():
        print(f"{k}: {v:.4f}" if isinstance(v, float) else f"{k}: {v}")


def test_parts_are_the_same_bytes_without_copying_images():
    from fuzzygrasp.client.schema import encode_request_parts

    req = _request()
    parts = encode_request_parts(req)
    assert b"".join(parts) == encode_request(req, True)
    assert any(p is req.depth.data for p in parts)  # the image buffer itself, not a copy
