"""A hostile client, without the SDK: raw sockets for HTTP, bare zenoh sessions, hand-built messages.

Every attack ends in a 4xx / ``reply_err`` within a couple of seconds, no reply carries a byte of
what it pointed at, and the next good request is answered.
"""

from __future__ import annotations

import base64
import json
import os
import secrets
import socket
import struct
import time
import zlib

import pytest

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    SHM_REF_CONTENT_TYPE,
    decode_error,
    decode_response,
)
from fuzzygrasp.client.testing import ServiceProcess, _children
from tests.service.e2e_helpers import golden_bytes, zenoh_call, zenoh_session

pytestmark = [pytest.mark.slow, pytest.mark.timeout(240)]

SECRET = b"TOPSECRET-" + secrets.token_hex(8).encode()  # what a pointed-at file holds; no reply may carry it
SHM = "/dev/shm"


@pytest.fixture(scope="module")
def svc():
    with ServiceProcess(workers=1) as s:
        yield s


@pytest.fixture(scope="module")
def zs(svc):
    session = zenoh_session(svc.zenoh_endpoint)
    deadline = time.monotonic() + 20
    key = f"grasp/v1/alive/{svc.replica_id}/w0"
    while time.monotonic() < deadline:
        if any(
            str(r.ok.key_expr) == key
            for r in session.liveliness().get(f"grasp/v1/alive/{svc.replica_id}/**")
            if r.ok is not None
        ):
            break
        time.sleep(0.1)
    yield session
    session.close()


# ------------------------------------------------------------------ raw HTTP
def raw_http(
    port: int, body: bytes, headers: dict[str, str] | None = None, path: str = "/v1/plan", timeout: float = 10.0
) -> tuple[int, dict[str, str], bytes]:
    """One request on a fresh socket; the full response (status, headers, body)."""
    h = {"Host": "127.0.0.1", "Content-Length": str(len(body)), "Connection": "close", **(headers or {})}
    head = f"POST {path} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items()) + "\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(head.encode("latin-1") + body)
        data = b""
        while True:
            try:
                chunk = s.recv(65536)
            except TimeoutError:
                break
            if not chunk:
                break
            data += chunk
    assert data, "the server closed the connection without an answer"
    top, _, rest = data.partition(b"\r\n\r\n")
    lines = top.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    hdrs = {k.strip().lower(): v.strip() for k, v in (ln.split(":", 1) for ln in lines[1:] if ":" in ln)}
    n = int(hdrs.get("content-length", len(rest)))
    return status, hdrs, rest[:n]


def _golden_json() -> dict:
    return json.loads(golden_bytes("json"))


def _good_http(svc) -> None:
    status, _, body = raw_http(svc.http_port, golden_bytes("bin"), {"Content-Type": CONTENT_TYPE_BINARY})
    assert status == 200 and decode_response(body).grasps


def _png_declaring(width: int, height: int, bits: int = 8) -> bytes:
    """A valid PNG of grey zeros declaring ``width`` x ``height`` (a decompression bomb: a small file)."""
    z = zlib.compressobj(9)
    row = b"\x00" + bytes((width * bits + 7) // 8)
    idat = b"".join(z.compress(row) for _ in range(height)) + z.flush()

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, bits, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def _tiff_declaring(width: int, height: int) -> bytes:
    """A little-endian TIFF header whose first directory declares ``width`` x ``height`` 8-bit RGB."""
    entries = [(256, 4, 1, width), (257, 4, 1, height), (258, 3, 1, 8), (277, 3, 1, 3), (259, 3, 1, 1)]
    ifd = struct.pack("<H", len(entries)) + b"".join(struct.pack("<HHII", *e) for e in entries) + b"\0\0\0\0"
    return b"II*\x00" + struct.pack("<I", 8) + ifd + bytes(64)


def _with_image(field: str, encoding: str, data: bytes, w: int, h: int) -> bytes:
    d = _golden_json()
    d[field] = {"encoding": encoding, "width": w, "height": h, "data": base64.b64encode(data).decode()}
    return json.dumps(d).encode()


def _timed_refusal(svc, body: bytes, ctype: str = CONTENT_TYPE_JSON, headers: dict[str, str] | None = None):
    t = time.monotonic()
    status, hdrs, reply = raw_http(svc.http_port, body, {"Content-Type": ctype, **(headers or {})})
    dt = time.monotonic() - t
    assert 400 <= status < 500, (status, reply[:200])
    assert dt < 2.0, f"took {dt:.2f} s to refuse"
    assert SECRET not in reply
    return status, decode_error(reply)


@pytest.mark.parametrize("rid", ["a\r\nX-Evil: 1", "a\nb", "tab\there", "nul\x00", "sp ace", "é", "x" * 257])
def test_http_request_id_with_control_characters_is_refused_not_dropped(svc, rid):
    d = _golden_json()
    d["request_id"] = rid
    status, err = _timed_refusal(svc, json.dumps(d).encode())
    assert status == 422 and err.code == "invalid_field" and err.field == "request_id", err
    assert rid not in err.message
    _good_http(svc)


def _peak_rss_mb(svc) -> float:
    """The largest peak resident size (VmHWM) among the service's processes, MB."""
    peak = 0
    for pid in [svc.proc.pid, *_children(svc.proc.pid)]:
        try:
            with open(f"/proc/{pid}/status") as f:
                peak = max(peak, next(int(ln.split()[1]) for ln in f if ln.startswith("VmHWM:")))
        except (OSError, StopIteration):
            pass
    return peak / 1024.0


def test_http_png_declaring_20000_px_is_refused_before_decoding(svc):
    bomb = _png_declaring(20000, 20000)  # 400 MB of 8-bit grey in a < 0.6 MB file
    assert len(bomb) < 600_000
    before = _peak_rss_mb(svc)
    status, err = _timed_refusal(svc, _with_image("rgb", "png", bomb, 64, 48))
    assert status == 422 and err.field == "rgb" and "20000x20000" in err.message, err
    assert _peak_rss_mb(svc) - before < 100, "the PNG was decoded before its size was checked"
    _good_http(svc)


def test_http_tiff_declaring_20000_px_is_refused_before_decoding(svc):
    status, err = _timed_refusal(svc, _with_image("depth", "tiff", _tiff_declaring(20000, 20000), 64, 48))
    assert status == 422 and err.field == "depth" and "20000x20000" in err.message, err
    _good_http(svc)


def test_http_images_that_decode_past_the_limit_are_refused(svc):
    d = _golden_json()
    w, h = 16000, 9000  # declared consistently everywhere: 144 Mpx of 1-byte grey decodes past 128 MiB
    bomb = base64.b64encode(_png_declaring(w, h, bits=1)).decode()
    for k in ("background_rgb", "background_depth", "mask"):
        d.pop(k, None)
    d["intrinsics"].update(width=w, height=h, cx=w / 2, cy=h / 2)
    d["rgb"] = {"encoding": "png", "width": w, "height": h, "data": bomb}
    d["depth"] = {"encoding": "png", "width": w, "height": h, "data": bomb}
    status, err = _timed_refusal(svc, json.dumps(d).encode())
    assert status == 400 and "decode to" in err.message and "limit" in err.message, err
    _good_http(svc)


@pytest.mark.parametrize(
    "params, field",
    [
        ({"k_max": 32}, "params.k_max"),
        ({"n_points": 1_000_000}, "params.n_points"),
        ({"em_max_iters": 100_000}, "params.em_max_iters"),
        ({"n_pairs": 100_000}, "params.n_pairs"),
        ({"k_max": 16, "n_points": 20000, "em_max_iters": 2000}, "params"),
        ({"n_pairs": 5000, "k_max": 16}, "params"),
    ],
)
def test_http_work_past_the_budget_is_refused_naming_the_limit(svc, params, field):
    d = _golden_json()
    d["params"] = params
    status, err = _timed_refusal(svc, json.dumps(d).encode())
    assert status == 422 and err.field == field and ("limit" in err.message or "at most" in err.message), err
    _good_http(svc)


@pytest.mark.parametrize("key", ["\u0000" + SECRET.decode(), SECRET.decode() + " x", "a.b"])
def test_http_unknown_keys_are_not_repeated(svc, key):
    d = _golden_json()
    d[key] = 1
    _, err = _timed_refusal(svc, json.dumps(d).encode())
    assert SECRET.decode() not in (err.field or "") + err.message


def test_http_bad_magic_and_content_type_are_not_repeated(svc):
    _, err = _timed_refusal(svc, SECRET + bytes(64), CONTENT_TYPE_BINARY)
    assert SECRET[:4].decode() not in err.message, err
    status, hdrs, reply = raw_http(svc.http_port, golden_bytes("bin"), {"Content-Type": "x/" + SECRET.decode()})
    assert status == 415 and SECRET not in reply
    _good_http(svc)


def test_http_header_lies_are_refused(svc):
    body = golden_bytes("bin")
    # Content-Length larger than the cap: refused before reading
    with socket.create_connection(("127.0.0.1", svc.http_port), timeout=5) as s:
        s.sendall(b"POST /v1/plan HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999\r\n\r\n")
        assert b" 413 " in s.recv(4096).split(b"\r\n", 1)[0] + b" "
    # a binary prefix whose header length runs past the body
    lie = body[:8] + struct.pack("<I", 10_000_000) + body[12:]
    status, err = _timed_refusal(svc, lie, CONTENT_TYPE_BINARY)
    assert err.field == "header_length"
    _good_http(svc)


# ------------------------------------------------------------------ raw zenoh
def _keys(svc) -> list[str]:
    rid = svc.replica_id
    return ["grasp/v1/plan", f"grasp/v1/replica/{rid}/plan", f"grasp/v1/replica/{rid}/w0/plan"]


def _zrefused(zs, key: str, body: bytes, ctype: str | None):
    t = time.monotonic()
    replies = list(zs.get(key, payload=body, encoding=ctype, timeout=10))
    dt = time.monotonic() - t
    assert replies and replies[0].err is not None, "expected reply_err"
    raw = replies[0].err.payload.to_bytes()
    assert SECRET not in raw
    assert dt < 2.0, f"took {dt:.2f} s to refuse"
    return decode_error(raw, CONTENT_TYPE_JSON)


def _good_zenoh(zs, key: str) -> None:
    r = zenoh_call(zs, key, golden_bytes("bin"), CONTENT_TYPE_BINARY)
    assert r.ok, r.error


@pytest.mark.parametrize("which", [0, 1, 2])
def test_zenoh_control_characters_and_budget_on_every_key(svc, zs, which):
    key = _keys(svc)[which]
    d = _golden_json()
    d["request_id"] = "r\r\n1"
    err = _zrefused(zs, key, json.dumps(d).encode(), CONTENT_TYPE_JSON)
    assert err.code == "invalid_field" and err.field == "request_id", err
    d = _golden_json()
    d["params"] = {"k_max": 16, "n_points": 20000, "em_max_iters": 2000}
    err = _zrefused(zs, key, json.dumps(d).encode(), CONTENT_TYPE_JSON)
    assert err.code == "invalid_field" and err.field == "params", err
    err = _zrefused(zs, key, _with_image("rgb", "png", _png_declaring(20000, 20000), 64, 48), CONTENT_TYPE_JSON)
    assert err.field == "rgb", err
    _good_zenoh(zs, key)


@pytest.fixture
def secret_file(tmp_path):
    p = tmp_path / "secret.bin"
    p.write_bytes(SECRET * 64)
    return p


def _ref(name: str, offset: int = 0, length: int = 64) -> bytes:
    return json.dumps({"name": name, "offset": offset, "length": length, "content_type": CONTENT_TYPE_BINARY}).encode()


def _shm_name() -> str:
    return f"grasp-hostile-{os.getpid()}-{secrets.token_hex(4)}"


@pytest.mark.skipif(not os.path.isdir(SHM), reason="no /dev/shm on this host")
def test_shm_reference_through_a_symlink_is_refused_and_leaks_nothing(svc, zs, secret_file):
    wkey = _keys(svc)[2]
    name = _shm_name()
    os.symlink(secret_file, os.path.join(SHM, name))
    try:
        for off in (0, 3, 10):
            err = _zrefused(zs, wkey, _ref(name, off), SHM_REF_CONTENT_TYPE)
            assert err.code == "bad_request" and err.field == "shm" and "symbolic link" in err.message, err
    finally:
        os.unlink(os.path.join(SHM, name))
    _good_zenoh(zs, wkey)


@pytest.mark.skipif(not os.path.isdir(SHM), reason="no /dev/shm on this host")
def test_shm_reference_hard_link_fifo_directory_and_path_tricks_are_refused(svc, zs):
    wkey = _keys(svc)[2]
    made: list[str] = []
    try:
        a, b = os.path.join(SHM, _shm_name()), os.path.join(SHM, _shm_name())
        with open(a, "wb") as f:
            f.write(SECRET * 64)
        os.link(a, b)
        made += [a, b]
        err = _zrefused(zs, wkey, _ref(os.path.basename(b)), SHM_REF_CONTENT_TYPE)
        assert err.field == "shm" and "links" in err.message, err
        fifo = os.path.join(SHM, _shm_name())
        os.mkfifo(fifo)
        made.append(fifo)
        err = _zrefused(zs, wkey, _ref(os.path.basename(fifo)), SHM_REF_CONTENT_TYPE)
        assert err.field == "shm" and "regular file" in err.message, err
        d = os.path.join(SHM, _shm_name())
        os.mkdir(d)
        try:
            err = _zrefused(zs, wkey, _ref(os.path.basename(d)), SHM_REF_CONTENT_TYPE)
            assert err.field == "shm", err
        finally:
            os.rmdir(d)
        for name in ("grasp-../../etc/passwd", "../etc/passwd", "/etc/passwd", "grasp-a/b", "grasp-\u0000x", "grasp-"):
            err = _zrefused(zs, wkey, _ref(name), SHM_REF_CONTENT_TYPE)
            assert err.field == "shm" and "must match" in err.message, (name, err)
        seg = os.path.join(SHM, _shm_name())
        with open(seg, "wb") as f:
            f.write(SECRET * 64)
        made.append(seg)
        err = _zrefused(zs, wkey, _ref(os.path.basename(seg), offset=10_000), SHM_REF_CONTENT_TYPE)
        assert err.field == "shm" and "past the end" in err.message, err
        err = _zrefused(zs, wkey, _ref(os.path.basename(seg)), SHM_REF_CONTENT_TYPE)  # not a request: no echo
        assert err.code == "bad_request", err
        for bad in (
            b"{",
            b"[]",
            b'{"name": 5, "offset": 0, "length": 1}',
            b'{"name": "grasp-x", "offset": -1, "length": 1}',
        ):
            assert _zrefused(zs, wkey, bad, SHM_REF_CONTENT_TYPE).field == "shm"
    finally:
        for p in made:
            os.unlink(p)
    _good_zenoh(zs, wkey)
