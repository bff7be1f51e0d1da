"""The HTTP transport's error mapping, with httpx's in-process MockTransport standing in for the network."""

from __future__ import annotations

import asyncio

import httpx
import numpy as np
import pytest

from fuzzygrasp.client import AsyncGraspClient, ConnectionError_, GraspClient, PlanningError, Timeout
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    ErrorInfo,
    PlanResponse,
    decode_request,
    encode_error,
    encode_response,
)
from tests.client.helpers import free_port

seen: list[httpx.Request] = []


def _service(request: httpx.Request) -> httpx.Response:
    """A stand-in for POST /v1/plan: decodes with the real schema, answers by the request's params."""
    seen.append(request)
    assert request.url.path == "/v1/plan"
    ct = request.headers["content-type"]
    req = decode_request(request.content, ct)
    mode = req.params.get("mode", "ok")
    if mode == "ok":
        binary = ct == CONTENT_TYPE_BINARY
        return httpx.Response(
            200,
            content=encode_response(PlanResponse(req.request_id, replica_id="h1"), binary),
            headers={"content-type": ct},
        )
    if mode == "error":
        body = encode_error(ErrorInfo("invalid_field", "must be > 0", "intrinsics.fx"))
        return httpx.Response(422, content=body, headers={"content-type": CONTENT_TYPE_JSON})
    if mode == "fastapi422":
        return httpx.Response(422, json={"detail": [{"loc": ["body"], "msg": "field required"}]})
    if mode == "proxy502":
        return httpx.Response(502, text="<html>Bad gateway</html>", headers={"content-type": "text/html"})
    if mode == "413":
        return httpx.Response(413, text="too big")
    if mode == "timeout":
        raise httpx.ReadTimeout("slow", request=request)
    if mode == "refused":
        raise httpx.ConnectError("refused", request=request)
    if mode == "garbage200":
        return httpx.Response(200, content=b"\x00garbage", headers={"content-type": CONTENT_TYPE_BINARY})
    raise AssertionError(mode)


def _client(binary=True, token=None) -> GraspClient:
    return GraspClient(
        "http://127.0.0.1:8000", binary=binary, token=token, timeout_s=2, http_transport=httpx.MockTransport(_service)
    )


def _plan(gc, s, **kw):
    return gc.plan(s.rgb, s.depth_m, s.intrinsics, **kw)


@pytest.mark.parametrize("binary", [True, False])
def test_ok_both_encodings_and_headers(small_scene, binary):
    seen.clear()
    with _client(binary, token="s3cret") as gc:
        resp = _plan(gc, small_scene, request_id="h-1")
    assert resp.request_id == "h-1" and resp.replica_id == "h1"
    r = seen[-1]
    assert r.headers["content-type"] == (CONTENT_TYPE_BINARY if binary else CONTENT_TYPE_JSON)
    assert r.headers["authorization"] == "Bearer s3cret"
    sent = decode_request(r.content, r.headers["content-type"])
    assert sent.deadline_ms == 2000.0  # the per-call deadline travels with the request
    assert np.array_equal(sent.depth.to_array(), small_scene.depth_m)


def test_no_token_no_header(small_scene):
    seen.clear()
    with _client() as gc:
        _plan(gc, small_scene)
    assert "authorization" not in seen[-1].headers


@pytest.mark.parametrize(
    "mode,exc,code",
    [
        ("error", PlanningError, "invalid_field"),
        ("fastapi422", PlanningError, "invalid_field"),
        ("proxy502", PlanningError, "internal"),
        ("413", PlanningError, "too_large"),
        ("timeout", Timeout, None),
        ("refused", ConnectionError_, None),
    ],
)
def test_error_mapping(small_scene, mode, exc, code):
    with _client() as gc:
        with pytest.raises(exc) as e:
            _plan(gc, small_scene, params={"mode": mode})
    if code is not None:
        assert e.value.error.code == code
    if mode == "error":
        assert e.value.error.field == "intrinsics.fx"
    if mode == "proxy502":
        assert "Bad gateway" in e.value.error.message and "502" in e.value.error.message


def test_garbage_success_body_is_a_schema_error(small_scene):
    from fuzzygrasp.client import SchemaError

    with _client() as gc:
        with pytest.raises(SchemaError):
            _plan(gc, small_scene, params={"mode": "garbage200"})


def test_async_http(small_scene):
    async def main():
        async with AsyncGraspClient(
            "http://127.0.0.1:8000", timeout_s=2, http_async_transport=httpx.MockTransport(_service)
        ) as gc:
            ok = await gc.plan(small_scene.rgb, small_scene.depth_m, small_scene.intrinsics, request_id="a1")
            with pytest.raises(PlanningError):
                await gc.plan(small_scene.rgb, small_scene.depth_m, small_scene.intrinsics, params={"mode": "error"})
            return ok

    assert asyncio.run(main()).request_id == "a1"


def test_real_refused_connection(small_scene):
    """No mock: a loopback port with nothing listening."""
    with GraspClient(f"http://127.0.0.1:{free_port()}", timeout_s=2) as gc:
        with pytest.raises(ConnectionError_, match="grasp-service"):
            _plan(gc, small_scene)


def test_deadline_already_passed_is_timeout(small_scene):
    with _client() as gc:
        with pytest.raises(Timeout):
            gc._t.request(b"", CONTENT_TYPE_BINARY, deadline=0.0)
