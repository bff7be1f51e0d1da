"""Shared pieces of the service's end-to-end tests: real zenoh sessions, the bad-input catalogue."""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    ErrorInfo,
    Image,
    PlanRequest,
    PlanResponse,
    decode_error,
    decode_response,
    encode_request,
)

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden"

# Parameters within every single-parameter cap that ask for ~5 s of EM on the synthetic 640x480 scene
# (all K up to 16, 2000 iterations each, nothing good enough): past service.limits' total, so a service
# plans them only with a raised work budget (RUNAWAY_BUDGET) -- what the watchdog tests need.
RUNAWAY_PARAMS = {
    "k_max": 16,
    "em_max_iters": 2000,
    "em_tol": 1e-12,
    "n_points": 20000,
    "max_objects": 1,
    "quality_threshold": 1.0,
}
RUNAWAY_BUDGET = 100.0


def golden_bytes(ext: str) -> bytes:
    return (GOLDEN / f"plan_request_64x48.{ext}").read_bytes()


def golden_request() -> PlanRequest:
    from fuzzygrasp.client.schema import decode_request

    return decode_request(golden_bytes("bin"), CONTENT_TYPE_BINARY)


def zenoh_session(*endpoints: str):
    """A real peer session connected to ``endpoints`` on loopback, no multicast, listening nowhere."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps(list(endpoints)))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


@dataclass
class ZReply:
    ok: bool
    response: PlanResponse | None = None
    error: ErrorInfo | None = None
    n_replies: int = 0


def zenoh_call(session, key: str, body: bytes, content_type: str | None, timeout: float = 10.0) -> ZReply:
    kw = {"payload": body, "timeout": timeout}
    if content_type:
        kw["encoding"] = content_type
    replies = list(session.get(key, **kw))
    if not replies:
        raise TimeoutError(f"no zenoh reply on {key} within {timeout} s")
    r = replies[0]
    if r.ok is not None:
        return ZReply(
            True, response=decode_response(r.ok.payload.to_bytes(), str(r.ok.encoding)), n_replies=len(replies)
        )
    return ZReply(False, error=decode_error(r.err.payload.to_bytes(), CONTENT_TYPE_JSON), n_replies=len(replies))


def grasp_key(resp: PlanResponse) -> tuple:
    """What must be identical across transports: the grasps, candidates, K chosen (not timings/replica)."""
    return (
        resp.request_id,
        resp.grasps,
        resp.candidates,
        resp.k_chosen,
        resp.em_iterations,
        resp.n_objects,
        resp.message,
    )


def _json_golden() -> dict:
    return json.loads(golden_bytes("json"))


def _dumps(d: dict) -> bytes:
    return json.dumps(d).encode()


def bad_inputs() -> list[tuple[str, bytes, str | None, set[str], str | None]]:
    """(name, body, content type, acceptable ErrorInfo codes, expected field prefix or None)."""
    out: list[tuple[str, bytes, str | None, set[str], str | None]] = []
    b, j = golden_bytes("bin"), golden_bytes("json")
    out.append(("truncated_binary", b[: len(b) // 2], CONTENT_TYPE_BINARY, {"bad_request", "invalid_field"}, None))
    out.append(("truncated_binary_header", b[:10], CONTENT_TYPE_BINARY, {"bad_request", "invalid_field"}, None))
    out.append(("truncated_json", j[: len(j) // 2], CONTENT_TYPE_JSON, {"bad_request"}, None))
    out.append(("garbage_json", b"{not json at all", CONTENT_TYPE_JSON, {"bad_request"}, None))
    out.append(("json_array", b"[1, 2, 3]", CONTENT_TYPE_JSON, {"bad_request", "invalid_field"}, None))
    out.append(("random_bytes", bytes(range(256)) * 4, CONTENT_TYPE_BINARY, {"bad_request", "invalid_field"}, None))
    d = _json_golden()
    d["intrinsics"]["width"] = 65
    out.append(("wrong_size_vs_intrinsics", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "rgb"))
    d = _json_golden()
    d["rgb"]["data"] = base64.b64encode(base64.b64decode(d["rgb"]["data"])[:-7]).decode()
    out.append(("wrong_buffer_length", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "rgb"))
    d = _json_golden()
    d["rgb"]["encoding"] = "yuv422"
    out.append(("unknown_encoding", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "rgb"))
    d = _json_golden()
    d["depth"]["encoding"] = "rgb8"
    out.append(("wrong_encoding_for_depth", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "depth"))
    d = _json_golden()
    d["rgb"] = {
        "encoding": "png",
        "width": 64,
        "height": 48,
        "data": base64.b64encode(b"\x89PNG\r\n\x1a\n" + b"junk" * 10).decode(),
    }
    out.append(("corrupt_png", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "rgb"))
    d = _json_golden()
    ok, png = cv2.imencode(".png", np.zeros((10, 10, 3), np.uint8))
    d["rgb"] = {"encoding": "png", "width": 64, "height": 48, "data": base64.b64encode(png.tobytes()).decode()}
    out.append(("png_wrong_size", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "rgb"))
    req = golden_request()
    nan = np.full((req.intrinsics.height, req.intrinsics.width), np.nan, np.float32)
    bad = PlanRequest(req.request_id, req.rgb, Image.from_array(nan), req.intrinsics)
    out.append(("all_nan_depth", encode_request(bad, True), CONTENT_TYPE_BINARY, {"invalid_field"}, "depth"))
    neg = np.full((req.intrinsics.height, req.intrinsics.width), -0.5, np.float32)
    bad = PlanRequest(req.request_id, req.rgb, Image.from_array(neg), req.intrinsics)
    out.append(("negative_depth", encode_request(bad, True), CONTENT_TYPE_BINARY, {"invalid_field"}, "depth"))
    d = _json_golden()
    del d["intrinsics"]
    out.append(("missing_intrinsics", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field", "bad_request"}, "intrinsics"))
    d = _json_golden()
    d["intrinsics"]["fx"] = 0.0
    out.append(("zero_focal_length", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "intrinsics.fx"))
    d = _json_golden()
    d["params"] = {"no_such_param": 1}
    out.append(("unknown_param", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "params.no_such_param"))
    d = _json_golden()
    d["params"] = {"k_max": "many"}
    out.append(("wrong_param_type", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "params.k_max"))
    d = _json_golden()
    d["params"] = {"fuzziness": 0.5}
    out.append(("param_out_of_range", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "params.fuzziness"))
    d = _json_golden()
    d["gripper"] = {"max_opening_m": -1}
    out.append(("negative_gripper", _dumps(d), CONTENT_TYPE_JSON, {"invalid_field"}, "gripper"))
    out.append(("empty_body", b"", CONTENT_TYPE_JSON, {"bad_request"}, None))
    out.append(("wrong_content_type", j, "text/xml", {"bad_request"}, "content_type"))
    return out
