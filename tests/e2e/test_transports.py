"""End to end through a real service subprocess: HTTP (uvicorn) and Zenoh (real sessions) on loopback.

The same golden request must give identical grasps over HTTP (both
encodings), Zenoh (both keys) and the in-process handler; every bad input
must be a 4xx / reply_err with the error body, and the service must answer
the next good request.
"""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from fuzzygrasp.client import GraspClient, PlanningError
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    Image,
    PlanRequest,
    decode_error,
    decode_response,
    encode_request,
)
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess
from fuzzygrasp.service.request.handler import plan_bytes
from tests.service.e2e_helpers import (
    RUNAWAY_BUDGET,
    RUNAWAY_PARAMS,
    bad_inputs,
    golden_bytes,
    grasp_key,
    zenoh_call,
    zenoh_session,
)

pytestmark = [pytest.mark.slow, pytest.mark.timeout(240)]

MAX_BODY = 8 * 1024 * 1024


@pytest.fixture(scope="module")
def svc():
    with ServiceProcess(workers=2, extra_args=["--max-body-bytes", str(MAX_BODY)], replica_id="e2e-a") as s:
        yield s


@pytest.fixture(scope="module")
def http(svc):
    with httpx.Client(base_url=svc.http_url, timeout=30) as c:
        yield c


@pytest.fixture(scope="module")
def zs(svc):
    s = zenoh_session(svc.zenoh_endpoint)
    time.sleep(0.5)  # let the queryable declarations reach us
    yield s
    s.close()


@pytest.fixture(scope="module")
def in_process():
    r = plan_bytes(golden_bytes("bin"), CONTENT_TYPE_BINARY, None, {})
    assert r.ok, r.body
    return decode_response(r.body, r.content_type)


def _http_plan(http, body: bytes, ct: str | None, accept: str | None = None) -> httpx.Response:
    headers = {}
    if ct is not None:
        headers["content-type"] = ct
    if accept:
        headers["accept"] = accept
    return http.post("/v1/plan", content=body, headers=headers)


def _good_http(http) -> None:
    r = _http_plan(http, golden_bytes("bin"), CONTENT_TYPE_BINARY)
    assert r.status_code == 200, r.text
    assert decode_response(r.content, r.headers["content-type"]).grasps


def _good_zenoh(zs) -> None:
    rep = zenoh_call(zs, "grasp/v1/plan", golden_bytes("bin"), CONTENT_TYPE_BINARY)
    assert rep.ok, rep.error
    assert rep.response.grasps


def test_ready_line_and_probes(svc, http):
    assert svc.ready_line.startswith("ready replica_id=e2e-a")
    assert f"http=http://127.0.0.1:{svc.http_port}" in svc.ready_line
    assert svc.zenoh_endpoint in svc.ready_line
    assert http.get("/healthz").json()["status"] == "ok"
    r = http.get("/readyz")
    assert r.status_code == 200 and r.json()["status"] == "ready" and r.json()["workers"] == 2


def test_identical_grasps_on_every_transport(svc, http, zs, in_process):
    assert in_process.grasps and in_process.grasps[0].viable
    want = grasp_key(in_process)
    got = {}
    for ext, ct in (("bin", CONTENT_TYPE_BINARY), ("json", CONTENT_TYPE_JSON)):
        r = _http_plan(http, golden_bytes(ext), ct)
        assert r.status_code == 200, r.text
        assert r.headers["content-type"].startswith(ct)
        resp = decode_response(r.content, r.headers["content-type"])
        assert resp.replica_id == "e2e-a"
        got[f"http_{ext}"] = grasp_key(resp)
        for key in ("grasp/v1/plan", "grasp/v1/replica/e2e-a/plan"):
            rep = zenoh_call(zs, key, golden_bytes(ext), ct)
            assert rep.ok, rep.error
            assert rep.n_replies == 1
            got[f"zenoh_{ext}_{key}"] = grasp_key(rep.response)
    for name, k in got.items():
        assert k == want, f"{name} differs from in-process plan()"


def test_accept_header_picks_response_encoding(http):
    r = _http_plan(http, golden_bytes("json"), CONTENT_TYPE_JSON, accept=CONTENT_TYPE_BINARY)
    assert r.status_code == 200 and r.headers["content-type"].startswith(CONTENT_TYPE_BINARY)
    r = _http_plan(http, golden_bytes("bin"), CONTENT_TYPE_BINARY, accept=CONTENT_TYPE_JSON)
    assert r.status_code == 200 and r.headers["content-type"].startswith(CONTENT_TYPE_JSON)
    assert decode_response(r.content, CONTENT_TYPE_JSON).grasps


def test_full_size_frame_other_encodings(http, zs):
    """640x480 with bgr8 colour and 16UC1 millimetre depth: same grasps as rgb8 + 32FC1 metres."""
    s = synthetic_scene(640, 480)
    mm = np.round(s.depth_m * 1000).astype(np.uint16)
    bg_mm = np.round(s.background_depth_m * 1000).astype(np.uint16)
    a = PlanRequest(
        "full-a",
        Image.from_array(s.rgb),
        Image.from_array(mm.astype(np.float32) / 1000),
        s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(bg_mm.astype(np.float32) / 1000),
    )
    b = PlanRequest(
        "full-a",
        Image.from_array(np.ascontiguousarray(s.rgb[:, :, ::-1]), "bgr8"),
        Image.from_array(mm),
        s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(bg_mm),
        depth_scale_m=0.001,
    )
    ra = _http_plan(http, encode_request(a, True), CONTENT_TYPE_BINARY)
    assert ra.status_code == 200, ra.text
    rb = zenoh_call(zs, "grasp/v1/plan", encode_request(b, True), CONTENT_TYPE_BINARY, timeout=30)
    assert rb.ok, rb.error
    resp_a = decode_response(ra.content, CONTENT_TYPE_BINARY)
    assert resp_a.grasps and resp_a.grasps[0].viable
    ga, gb = resp_a.grasps[0], rb.response.grasps[0]
    assert np.allclose(ga.position_m, gb.position_m, atol=1e-6) and ga.width_m == pytest.approx(gb.width_m, abs=1e-6)


@pytest.mark.parametrize("case", bad_inputs(), ids=lambda c: c[0])
def test_bad_input_http(http, case):
    name, body, ct, codes, field = case
    r = _http_plan(http, body, ct)
    assert 400 <= r.status_code < 500, (r.status_code, r.text)
    assert r.headers["content-type"].startswith(CONTENT_TYPE_JSON)
    err = decode_error(r.content, CONTENT_TYPE_JSON)
    assert err.code in codes, err
    assert err.message and "Traceback" not in err.message
    if field is not None:
        assert err.field is not None and err.field.startswith(field), err
    _good_http(http)


@pytest.mark.parametrize("case", bad_inputs(), ids=lambda c: c[0])
def test_bad_input_zenoh(zs, case):
    name, body, ct, codes, field = case
    rep = zenoh_call(zs, "grasp/v1/plan", body, ct)
    assert not rep.ok, f"{name} was accepted"
    assert rep.error.code in codes, rep.error
    assert rep.error.message and "Traceback" not in rep.error.message
    if field is not None:
        assert rep.error.field is not None and rep.error.field.startswith(field), rep.error
    _good_zenoh(zs)


@pytest.mark.parametrize("transport", ["zenoh", "http"])
@pytest.mark.parametrize(
    "depth_m,msg",
    [
        (np.zeros((48, 64), np.float32), "no valid pixel"),
        (np.full((48, 64), np.nan, np.float32), "no valid pixel"),
        (-np.ones((48, 64), np.float32), "negative"),
    ],
    ids=["zeros", "nan", "negative"],
)
def test_sdk_pixel_errors_come_from_the_service(svc, transport, depth_m, msg):
    """GraspClient leaves the pixel-level depth checks to the service: a typed error naming the field."""
    s = synthetic_scene(64, 48, fx=200.0, fy=200.0)
    url = f"zenoh://{svc.zenoh_endpoint}" if transport == "zenoh" else svc.http_url
    with GraspClient(url, timeout_s=10) as gc:
        with pytest.raises(PlanningError) as e:
            gc.plan(s.rgb, depth_m, s.intrinsics)
        assert e.value.code == "invalid_field" and e.value.field == "depth", e.value
        assert msg in e.value.error.message
        assert gc.plan(s.rgb, s.depth_m, s.intrinsics).request_id  # the next good frame is planned


def test_oversized_bodies(svc, http, zs):
    big = b"\0" * (MAX_BODY + 1024)
    r = _http_plan(http, big, CONTENT_TYPE_BINARY)
    assert r.status_code == 413
    assert decode_error(r.content).code == "too_large"

    def chunks():
        for _ in range(MAX_BODY // 65536 + 4):
            yield b"\0" * 65536

    r = http.post("/v1/plan", content=chunks(), headers={"content-type": CONTENT_TYPE_BINARY})
    assert r.status_code == 413 and decode_error(r.content).code == "too_large"
    rep = zenoh_call(zs, "grasp/v1/plan", big, CONTENT_TYPE_BINARY)
    assert not rep.ok and rep.error.code == "too_large"
    _good_http(http)
    _good_zenoh(zs)


def test_chunked_upload_is_planned_like_a_sized_one(http, in_process):
    """A body without Content-Length reaches the worker as its chunks (scattered into shared memory)."""
    body = golden_bytes("bin")

    def chunks():
        for i in range(0, len(body), 7919):  # odd-sized chunks, unaligned with the 64-byte buffer offsets
            yield body[i : i + 7919]

    r = http.post("/v1/plan", content=chunks(), headers={"content-type": CONTENT_TYPE_BINARY})
    assert r.status_code == 200, r.text
    assert grasp_key(decode_response(r.content, r.headers["content-type"])) == grasp_key(in_process)
    assert "read;dur=" in r.headers["server-timing"] and r.headers["x-request-id"] == "golden-64x48"


def test_unknown_routes_use_the_error_body(http):
    r = http.get("/v1/nope")
    assert r.status_code == 404 and decode_error(r.content).code == "bad_request"
    r = http.get("/v1/plan")
    assert r.status_code == 405 and decode_error(r.content).code == "bad_request"


def test_metrics_count_outcomes_per_transport(http, zs):
    _good_http(http)
    _good_zenoh(zs)
    _http_plan(http, b"{", CONTENT_TYPE_JSON)
    text = http.get("/metrics").text
    assert 'grasp_requests_total{outcome="ok",transport="http"}' in text
    assert 'grasp_requests_total{outcome="ok",transport="zenoh"}' in text
    assert 'grasp_requests_total{outcome="bad_request",transport="http"}' in text
    assert 'grasp_stage_seconds_bucket{le="0.001",stage="plan"}' in text
    assert 'grasp_request_seconds_count{transport="zenoh"}' in text


def test_liveliness_token(zs):
    replies = list(zs.liveliness().get("grasp/v1/alive/**", timeout=3))
    keys = {str(r.ok.key_expr) for r in replies if r.ok is not None}
    assert "grasp/v1/alive/e2e-a" in keys


def test_openapi_describes_both_content_types(http):
    spec = http.get("/openapi.json").json()
    body = spec["paths"]["/v1/plan"]["post"]["requestBody"]["content"]
    assert set(body) == {CONTENT_TYPE_JSON, CONTENT_TYPE_BINARY}
    assert http.get("/docs").status_code == 200


def test_docs_pages_load_nothing_from_the_network(http):
    pytest.importorskip("fastapi_offline", reason="fastapi-offline (local Swagger UI files) is not installed")
    for page, asset in (("/docs", "/docs-static/swagger-ui-bundle.js"), ("/redoc", "/docs-static/redoc.standalone.js")):
        html = http.get(page)
        assert html.status_code == 200 and asset in html.text, page
        assert "https://" not in html.text.replace("https://github.com", ""), f"{page} still loads from a CDN"
        js = http.get(asset)
        assert js.status_code == 200 and len(js.content) > 100_000, asset
    assert http.get("/docs-static/swagger-ui.css").status_code == 200


def test_auth_token():
    with ServiceProcess(workers=1, zenoh=False, env={"GRASP_AUTH_TOKEN": "s3cret-token"}) as s:
        with httpx.Client(base_url=s.http_url, timeout=30) as c:
            for headers in ({}, {"authorization": "Bearer wrong"}, {"authorization": "Basic s3cret-token"}):
                r = c.post(
                    "/v1/plan", content=golden_bytes("bin"), headers={"content-type": CONTENT_TYPE_BINARY, **headers}
                )
                assert r.status_code == 401
                err = decode_error(r.content)
                assert err.code == "unauthorized" and "s3cret" not in r.text
            assert c.get("/metrics").status_code == 401
            assert c.get("/healthz").status_code == 200
            r = c.post(
                "/v1/plan",
                content=golden_bytes("bin"),
                headers={"content-type": CONTENT_TYPE_BINARY, "authorization": "Bearer s3cret-token"},
            )
            assert r.status_code == 200


def test_slow_query_does_not_block_a_fast_one(zs):
    """Planning runs off the zenoh callback thread: a quick query overtakes a slow one (2 workers)."""
    import threading

    s = synthetic_scene(640, 480)
    slow = encode_request(
        PlanRequest(
            "slow",
            Image.from_array(s.rgb),
            Image.from_array(s.depth_m),
            s.intrinsics,
            # quality_threshold 1.0: no fit is good enough, so every K up to
            # k_max is tried (~130 ms here, vs ~7 ms for the golden frame)
            params={"n_points": 4000, "k_max": 12, "quality_threshold": 1.0},
        ),
        True,
    )
    done: list[str] = []

    def ask(name: str, body: bytes) -> None:
        rep = zenoh_call(zs, "grasp/v1/plan", body, CONTENT_TYPE_BINARY, timeout=60)
        assert rep.ok, rep.error
        done.append(name)

    t_slow = threading.Thread(target=ask, args=("slow", slow))
    t_slow.start()
    time.sleep(0.02)
    ask("fast", golden_bytes("bin"))
    t_slow.join(60)
    assert done == ["fast", "slow"], done


def test_structured_logs_carry_the_request_id(svc, http):
    import json as _json

    body = _json.loads(golden_bytes("json"))
    body["request_id"] = "log-check-42"
    body["params"] = {"no_such_param": 1}
    r = _http_plan(http, _json.dumps(body).encode(), CONTENT_TYPE_JSON)
    assert r.status_code == 422
    end = time.monotonic() + 5
    while time.monotonic() < end:
        recs = []
        for line in list(svc.stderr):
            try:
                recs.append(_json.loads(line))
            except ValueError:
                continue
        hit = [x for x in recs if x.get("request_id") == "log-check-42"]
        if hit:
            break
        time.sleep(0.05)
    assert hit, list(svc.stderr)[-5:]
    assert hit[0]["event"] == "plan" and hit[0]["transport"] == "http" and hit[0]["outcome"] == "invalid_field"
    assert {"ts", "level", "logger"} <= set(hit[0])


def test_runaway_plan_is_stopped_at_the_service_limit():
    """Legal but huge parameters (tens of s of EM): the watchdog answers deadline_exceeded, the service recovers."""
    s = synthetic_scene(640, 480)
    req = PlanRequest(
        "runaway",
        Image.from_array(s.rgb),
        Image.from_array(s.depth_m),
        s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(s.background_depth_m),
        params=RUNAWAY_PARAMS,
    )
    body = encode_request(req, True)
    with ServiceProcess(
        workers=1, extra_args=["--request-timeout-s", "1", "--work-budget", str(RUNAWAY_BUDGET)]
    ) as svc:
        with httpx.Client(base_url=svc.http_url, timeout=30) as c:
            t = time.monotonic()
            r = c.post("/v1/plan", content=body, headers={"content-type": CONTENT_TYPE_BINARY})
            assert r.status_code == 504 and decode_error(r.content).code == "deadline_exceeded"
            assert time.monotonic() - t < 6
            zs = zenoh_session(svc.zenoh_endpoint)
            try:
                time.sleep(0.5)
                rep = zenoh_call(zs, "grasp/v1/plan", body, CONTENT_TYPE_BINARY, timeout=20)
                assert not rep.ok and rep.error.code == "deadline_exceeded"
                _good_zenoh(zs)
            finally:
                zs.close()
            _good_http(c)
            assert "grasp_worker_timeouts_total 2.0" in c.get("/metrics").text
