"""HTTP bodies read into upload slots: a slow upload holds a slot, never the only worker; slots run out gracefully."""

from __future__ import annotations

import socket
import time
from urllib.parse import urlparse

import httpx
import pytest

from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, decode_response
from fuzzygrasp.client.testing import ServiceProcess
from tests.service.e2e_helpers import golden_bytes

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]


@pytest.fixture(scope="module")
def svc():
    with ServiceProcess(workers=1) as s:  # two upload slots (2 x workers)
        yield s


def _stalled_upload(url: str, body: bytes, sent: int) -> socket.socket:
    """A POST whose Content-Length is the whole body but which sends only ``sent`` bytes of it, for now."""
    u = urlparse(url)
    sock = socket.create_connection((u.hostname, u.port), timeout=30)
    head = (
        f"POST /v1/plan HTTP/1.1\r\nHost: {u.hostname}\r\nContent-Type: {CONTENT_TYPE_BINARY}\r\n"
        f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n"
    ).encode()
    sock.sendall(head + body[:sent])
    return sock


def _finish(sock: socket.socket, rest: bytes) -> bytes:
    sock.sendall(rest)
    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    sock.close()
    return data


def _plan(url: str, body: bytes) -> httpx.Response:
    return httpx.post(url + "/v1/plan", content=body, headers={"content-type": CONTENT_TYPE_BINARY}, timeout=30)


def test_slow_uploads_hold_slots_not_the_worker_and_all_are_answered(svc):
    body = golden_bytes("bin")
    ref = _plan(svc.http_url, body)
    assert ref.status_code == 200
    want = [g.position_m for g in decode_response(ref.content, ref.headers["content-type"]).grasps]
    half = len(body) // 2
    stalled = [_stalled_upload(svc.http_url, body, half) for _ in range(3)]  # more than the slots
    try:
        time.sleep(0.3)
        t = time.monotonic()
        quick = _plan(svc.http_url, body)  # the one worker is free: the stalled uploads hold no worker
        assert quick.status_code == 200 and time.monotonic() - t < 10
        got = [g.position_m for g in decode_response(quick.content, quick.headers["content-type"]).grasps]
        assert got == want
    finally:
        answers = [_finish(s, body[half:]) for s in stalled]
    for a in answers:
        head, _, rest = a.partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 200"), head[:80]
        assert [g.position_m for g in decode_response(rest, CONTENT_TYPE_BINARY).grasps] == want


def test_a_disconnect_mid_body_is_survived(svc):
    body = golden_bytes("bin")
    for _ in range(4):
        s = _stalled_upload(svc.http_url, body, 1000)
        time.sleep(0.05)
        s.close()
    r = _plan(svc.http_url, body)
    assert r.status_code == 200 and decode_response(r.content, r.headers["content-type"]).grasps


@pytest.fixture(scope="module")
def handler():
    """The plan route's handler on a real one-worker pool with one upload slot (no server around it)."""
    from fuzzygrasp.service.runtime.metrics import Metrics
    from fuzzygrasp.service.runtime.pool import WorkerPool
    from fuzzygrasp.service.runtime.settings import Settings
    from fuzzygrasp.service.transports.http import HttpState, _PlanHandler

    pool = WorkerPool(1, context={"log_level": "warning"}, upload_slots=1)
    pool.start()
    state = HttpState(Settings(), pool, Metrics(), lambda: True, lambda: False)
    yield _PlanHandler(state, lambda _h: True), pool
    pool.close(5)


def _scope(n: int) -> dict:
    headers = [(b"content-type", CONTENT_TYPE_BINARY.encode()), (b"content-length", str(n).encode())]
    return {"type": "http", "method": "POST", "path": "/v1/plan", "headers": headers}


def _receiver(messages: list[dict]):
    async def receive() -> dict:
        return messages.pop(0)

    return receive


@pytest.mark.parametrize(
    "ending",
    ["disconnect", "too_large", "whole"],
)
def test_the_route_gives_its_upload_slot_back_however_the_body_ends(handler, ending):
    import asyncio

    h, pool = handler
    body = golden_bytes("bin")
    msgs: list[dict] = [{"type": "http.request", "body": body[:1000], "more_body": True}]
    if ending == "disconnect":
        msgs.append({"type": "http.disconnect"})
    elif ending == "too_large":  # more than Content-Length said, then past the service's cap
        msgs.append({"type": "http.request", "body": bytes(h.state.settings.max_body_bytes), "more_body": False})
    else:
        msgs.append({"type": "http.request", "body": body[1000:], "more_body": False})
    got = asyncio.run(h.run(_scope(len(body)), _receiver(msgs)))
    if ending == "disconnect":
        assert got is None
    elif ending == "too_large":
        assert got is not None and got[0] == 413
    else:
        assert got is not None and got[0] == 200 and decode_response(got[1], got[2]).request_id == "golden-64x48"
    end = time.monotonic() + 5
    while pool.uploads.free_count() != 1 and time.monotonic() < end:  # a submitted one: freed by its future
        time.sleep(0.01)
    assert pool.uploads.free_count() == 1


def test_the_sink_protocol_takes_the_body_in_order_as_it_arrives():
    """A real uvicorn with :func:`sink_protocol`: a body sent in pieces with pauses lands in the upload slot
    whole and in order, most of it written by the server itself (not through the route's receive)."""
    import asyncio
    import hashlib
    import threading

    import uvicorn

    from fuzzygrasp.service.runtime.uploads import UploadSlots
    from fuzzygrasp.service.transports.http import BODY_SINK, _read_chunks, sink_protocol

    slots = UploadSlots(1, 1 << 20)
    by_sink = [0]

    async def app(scope, receive, send):
        if scope["type"] != "http":
            return
        install = scope["extensions"][BODY_SINK]["install"]
        cl = int(dict(scope["headers"])[b"content-length"])
        up = slots.take(cl)
        assert up is not None

        def counting_install(write):  # the route's writer, counting what the server hands it
            def counted(chunk: bytes) -> bool:
                by_sink[0] += len(chunk)
                return write(chunk)

            install(None if write is None else counted)

        first = [True]

        async def late_receive():  # the route reads late: more body arrives while uvicorn still holds some
            if first[0]:
                first[0] = False
                await asyncio.sleep(0.1)
            return await receive()

        got = await _read_chunks(late_receive, 1 << 20, up, counting_install)
        assert got is not None
        chunks, n = got
        digest = hashlib.sha256(bytes(up.view()) if not chunks else b"".join(chunks)).hexdigest().encode()
        up.release()
        await send(
            {
                "type": "http.response.start",
                "status": 200,
                "headers": [(b"x-n", str(n).encode()), (b"content-length", b"64")],
            }
        )
        await send({"type": "http.response.body", "body": digest})

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(8)
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, http=sink_protocol(), log_config=None, lifespan="off"))
    th = threading.Thread(target=lambda: asyncio.run(server.serve(sockets=[sock])), daemon=True)
    th.start()
    try:
        end = time.monotonic() + 10
        while not server.started and time.monotonic() < end:
            time.sleep(0.01)
        body = bytes(range(256)) * 1200  # 300 KB
        c = socket.create_connection(("127.0.0.1", port), timeout=10)
        head = f"POST / HTTP/1.1\r\nHost: x\r\nContent-Length: {len(body)}\r\nConnection: close\r\n\r\n"
        c.sendall(head.encode() + body[:1000])
        for i in range(1000, len(body), 45_000):
            c.sendall(body[i : i + 45_000])
            time.sleep(0.02)
        data = b""
        while chunk := c.recv(65536):
            data += chunk
        c.close()
        head, _, digest = data.partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 200") and b"x-n: " + str(len(body)).encode() in head
        assert digest == hashlib.sha256(body).hexdigest().encode()
        assert by_sink[0] >= len(body) // 3  # the server wrote much of it into the slot itself
    finally:
        server.should_exit = True
        th.join(10)
        slots.close()
