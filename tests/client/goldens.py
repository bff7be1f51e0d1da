"""The golden wire messages under tests/data/golden/, and how they are made.

Regenerate (only when the schema changes on purpose)::

    .venv/bin/python -m tests.client.goldens

``plan_request_64x48.{json,bin}``: the synthetic table+bar scene at 64x48
(fx = fy = 200 px), with its background frame (Eq. 2-3 path), explicit
default gripper, deadline 5 s. ``plan_response_handmade.{json,bin}``: a
hand-written response of the expected shape (one viable grasp across the
bar, one candidate rejected by the width rule) — the service helper adds
``plan_response_64x48.json`` once the planner answers the request golden.
``error_invalid_field.json``: an error body.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fuzzygrasp.client.schema import (
    CandidateInfo,
    ErrorInfo,
    GraspInfo,
    GripperSpec,
    Image,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
    encode_error,
    encode_request,
    encode_response,
)
from fuzzygrasp.client.synthetic import synthetic_scene

GOLDEN_DIR = Path(__file__).resolve().parents[1] / "data" / "golden"


def golden_request() -> PlanRequest:
    s = synthetic_scene(64, 48, fx=200.0, fy=200.0)
    return PlanRequest(
        request_id="golden-64x48",
        rgb=Image.from_array(s.rgb),
        depth=Image.from_array(s.depth_m),
        intrinsics=s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(s.background_depth_m),
        gripper=GripperSpec(),
        params={},
        deadline_ms=5000.0,
    )


def _quat_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[float, float, float, float]:
    m = np.stack([x, y, z], axis=1)
    w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    q = (
        (m[2, 1] - m[1, 2]) / (4 * w),
        (m[0, 2] - m[2, 0]) / (4 * w),
        (m[1, 0] - m[0, 1]) / (4 * w),
        w,
    )
    return tuple(round(float(c), 12) + 0.0 for c in q)  # type: ignore[return-value]


def handmade_response() -> PlanResponse:
    s = synthetic_scene(64, 48, fx=200.0, fy=200.0)
    box = s.objects[0]
    top_depth_m = s.table_plane[3] - box.size_m[2]  # the box's top face, centred on the optical axis
    top_center_px = (s.intrinsics.cx, s.intrinsics.cy)
    a = box.yaw_rad + math.pi / 2  # opening across the bar's short side
    a = (a + math.pi / 2) % math.pi - math.pi / 2
    x = np.array([math.cos(a), math.sin(a), 0.0])
    z = np.array([0.0, 0.0, 1.0])  # approach along the optical axis, into the table
    q = _quat_from_axes(x, np.cross(z, x), z)
    width_px = 2.5 * 0.04 / math.sqrt(12) * 200.0 / top_depth_m
    rect = RectPx(top_center_px, a, round(width_px, 6), round(width_px * 0.5, 6))
    long_rect = RectPx(top_center_px, box.yaw_rad, round(width_px * 3, 6), round(width_px * 1.5, 6))
    grasp = GraspInfo((0.0, 0.0, round(top_depth_m, 6)), q, 0.0433, 0.97, 1, True, rect, 2, 0)
    return PlanResponse(
        request_id="golden-64x48",
        grasps=(grasp,),
        candidates=(
            CandidateInfo(rect, 0.97, 2, 0, 1, 0.0433),
            CandidateInfo(
                long_rect,
                0.91,
                1,
                0,
                1,
                0.13,
                (RuleFailureInfo("width", 0.13, 0.085, "opening 0.130 m exceeds the gripper's 0.085 m"),),
            ),
        ),
        k_chosen={1: 2},
        em_iterations={1: {1: 0, 2: 17}},
        timings_ms={"segment": 0.3, "fit": 1.1, "rectangles": 0.2, "plan": 1.8},
        n_objects=1,
        message="",
        replica_id="golden",
    )


def golden_error() -> ErrorInfo:
    return ErrorInfo("invalid_field", "must be > 0, got 0.0", "intrinsics.fx")


def golden_bytes() -> dict[str, bytes]:
    req, resp = golden_request(), handmade_response()
    return {
        "plan_request_64x48.json": encode_request(req, binary=False),
        "plan_request_64x48.bin": encode_request(req, binary=True),
        "plan_response_handmade.json": encode_response(resp, binary=False),
        "plan_response_handmade.bin": encode_response(resp, binary=True),
        "error_invalid_field.json": encode_error(golden_error()),
    }


def main() -> None:
    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    for name, data in golden_bytes().items():
        (GOLDEN_DIR / name).write_bytes(data)
        print(f"wrote {GOLDEN_DIR / name} ({len(data)} bytes)")


if __name__ == "__main__":
    main()
