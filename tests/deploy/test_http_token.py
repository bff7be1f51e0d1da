"""The HTTP bearer token (GRASP_AUTH_TOKEN) on a real replica: no token, no information."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterator

import httpx
import pytest

from fuzzygrasp.client import GraspClient
from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, encode_request
from fuzzygrasp.deploy.topology import Proc, free_port

from .conftest import make_request

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

TOKEN = "s3cret-token-for-tests"


@pytest.fixture(scope="module")
def http_replica() -> Iterator[str]:
    port = free_port()
    argv = [
        sys.executable,
        "-m",
        "fuzzygrasp.service",
        "--no-zenoh",
        "--http-host",
        "127.0.0.1",
        "--http-port",
        str(port),
        "--workers",
        "1",
        "--replica-id",
        "tok1",
        "--log-level",
        "warning",
    ]
    env = dict(os.environ, GRASP_AUTH_TOKEN=TOKEN)  # the env var, as a container would set it
    proc = Proc("http-token", argv, env=env).start(90)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        proc.stop()


def _bodies() -> list[tuple[bytes, str]]:
    good = encode_request(make_request(), binary=True)
    return [(good, CONTENT_TYPE_BINARY), (b"\x00garbage", CONTENT_TYPE_BINARY), (b"{}", "application/json")]


@pytest.mark.parametrize("auth", [None, "Bearer wrong-token", "Basic dXNlcjpwYXNz", f"Token {TOKEN}", "Bearer", TOKEN])
def test_plan_without_the_token_is_401_and_says_nothing_else(http_replica: str, auth: str | None) -> None:
    headers = {} if auth is None else {"Authorization": auth}
    seen = set()
    for body, ct in _bodies():
        r = httpx.post(f"{http_replica}/v1/plan", content=body, headers={**headers, "Content-Type": ct}, timeout=5)
        assert r.status_code == 401
        err = r.json()
        assert err["code"] == "unauthorized"
        assert set(err) <= {"code", "message", "field"}
        text = r.text.lower()
        # no replica id, no validation detail of the (garbage) body, no version
        assert "tok1" not in text and "field" not in (err.get("message") or "")
        assert not any(h.lower().startswith("x-") for h in r.headers if h.lower() != "x-request-id")
        seen.add(r.text)
    assert len(seen) == 1  # the same answer whatever the body: the body is never looked at


def test_metrics_need_the_token_probes_do_not(http_replica: str) -> None:
    assert httpx.get(f"{http_replica}/metrics", timeout=5).status_code == 401
    assert (
        httpx.get(f"{http_replica}/metrics", headers={"Authorization": f"Bearer {TOKEN}"}, timeout=5).status_code == 200
    )
    assert httpx.get(f"{http_replica}/healthz", timeout=5).status_code == 200
    assert httpx.get(f"{http_replica}/readyz", timeout=5).status_code == 200


def test_with_the_token_the_sdk_plans(http_replica: str) -> None:
    with GraspClient(http_replica, token=TOKEN, timeout_s=5) as c:
        resp = c.plan_request(make_request())
    assert resp.replica_id == "tok1"
    r = httpx.post(
        f"{http_replica}/v1/plan",
        content=_bodies()[0][0],
        headers={"Content-Type": CONTENT_TYPE_BINARY, "Authorization": f"Bearer {TOKEN}", "Accept": "application/json"},
        timeout=5,
    )
    assert r.status_code == 200 and json.loads(r.text)["replica_id"] == "tok1"
