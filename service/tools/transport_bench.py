"""``grasp-transport-bench``: transport overhead and worker scaling of the service.

Starts real replicas (subprocesses, loopback, free ports) and prints JSON; fixed
request counts and timeouts on everything. ``latency`` (:func:`measure_latency`):
per payload, the in-process handler and then sequential round trips with one
worker over every Zenoh path, the SDK and HTTP, alternating request by request;
overhead = round trip - the ``plan`` time the service reported for that same
request. The reference in the same series is ``bare_echo``: a plain zenoh
queryable in a process of its own (connected like a planner worker) that reads
the payload with ``to_bytes`` and replies at once with the response bytes the
service gave for it; each SDK overhead is also given as a ratio to its round
trip (:func:`ratios_to_echo`). HTTP's reference is ``http_echo``, a bare
raw-ASGI app on the service's HTTP stack (uvicorn, httptools, uvloop) that reads
the same body and replies the same bytes, interleaved with ``http_binary``; the
SDK's own steps (pixel check, encoding, response decode) are timed alone in the
SDK's series. ``throughput`` / ``throughput_sdk`` (:func:`measure_throughput`):
requests/s with 1 and 2 workers under 4 concurrent clients. The machine may be
shared: re-run for figures to quote.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    Image,
    PlanRequest,
    PlanResponse,
    decode_response,
    encode_request,
    encode_request_parts,
    encode_response,
)
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess, percentile

PAYLOADS = ("background", "kinect")


def _request(background: bool = True, rid: str = "bench", payload: str | None = None) -> PlanRequest:
    """``background``: rgb8 + 32FC1 depth + background rgb8 + 32FC1 (4.3 MB binary).
    ``kinect``: one frame as a Kinect driver sends it, rgb8 + 16UC1 depth in mm (1.5 MB)."""
    payload = payload or ("background" if background else "plain")
    s = synthetic_scene(640, 480)
    if payload == "kinect":
        mm = np.nan_to_num(s.depth_m * 1000.0, nan=0.0).round().astype(np.uint16)
        return PlanRequest(
            rid, Image.from_array(s.rgb), Image.from_array(mm, "16UC1"), s.intrinsics, depth_scale_m=0.001
        )
    kw: dict[str, Any] = {}
    if payload == "background":
        kw = {
            "background_rgb": Image.from_array(s.background_rgb),
            "background_depth": Image.from_array(s.background_depth_m),
        }
    return PlanRequest(rid, Image.from_array(s.rgb), Image.from_array(s.depth_m), s.intrinsics, **kw)


_FRAMES = {
    "background": "640x480 rgb8+32FC1 + background",
    "kinect": "640x480 rgb8+16UC1 (Kinect), no background",
    "plain": "640x480 rgb8+32FC1",
}


def _zenoh_session(endpoint: str):
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def _zenoh_call(session, key: str, body: Any, ct: str) -> tuple[bytes, str]:
    for r in session.get(key, payload=body, encoding=ct, timeout=10):
        if r.ok is not None:
            return r.ok.payload.to_bytes(), str(r.ok.encoding)
        raise RuntimeError(r.err.payload.to_bytes().decode())
    raise TimeoutError("no zenoh reply")


def _by_reference(session, key: str, refs, body: bytes) -> tuple[bytes, str]:
    """As the SDK does towards a worker key (``shm_ref=True``, its default): the bytes into a segment,
    the query names it."""
    from fuzzygrasp.client.schema import SHM_REF_CONTENT_TYPE

    got = refs.acquire(body, CONTENT_TYPE_BINARY)
    if got is None:
        raise RuntimeError(f"no shared-memory segment: {refs.reason}")
    ref, seg = got
    try:
        return _zenoh_call(session, key, ref, SHM_REF_CONTENT_TYPE)
    finally:
        refs.release(seg, True)


def _series(call: Callable[[], Any], n: int) -> dict[str, float]:
    return _alternating({"x": call}, n)["x"]


ECHO_KEY = "grasp/v1/bench/echo"
BARE = "bare_echo"  # the name of the bare zenoh query/reply in a series (nothing planned: overhead = round trip)


def _echo_config(endpoint: str) -> Any:
    """The echo's session, configured as a planner worker's (``worker_config``): a peer listening on a
    free loopback port, connected to the replica."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def _echo_serve(endpoint: str, replies_dir: str) -> int:
    """Run the bare echo until stdin closes: ``ECHO_KEY`` (complete), on zenoh's own thread, replies with
    the bytes of ``<replies_dir>/<request length>.bin`` (empty when there is none)."""
    import zenoh

    replies = {int(f.stem): f.read_bytes() for f in Path(replies_dir).glob("*.bin")}

    def on_query(q: Any) -> None:
        body = q.payload.to_bytes() if q.payload is not None else b""
        q.reply(ECHO_KEY, replies.get(len(body), b""), encoding=CONTENT_TYPE_BINARY)
        q.drop()

    with zenoh.open(_echo_config(endpoint)) as session:
        qa = session.declare_queryable(ECHO_KEY, zenoh.handlers.Callback(on_query, None, indirect=False), complete=True)
        print("ready", flush=True)
        sys.stdin.read()
        qa.undeclare()
    return 0


class EchoProcess:
    """A bare echo in a subprocess: zenoh's (:func:`_echo_serve`, ``endpoint``) or, with ``http=True``,
    uvicorn's (:func:`_http_echo_serve`, on ``port``); ``replies``: request length -> reply bytes."""

    def __init__(
        self, endpoint: str, replies: dict[int, bytes], timeout_s: float = 30.0, *, http: bool = False
    ) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix="grasp-echo-")
        for n, body in replies.items():
            Path(self._dir.name, f"{n}.bin").write_bytes(body)
        self.port = 0
        cmd = [sys.executable, "-m", "fuzzygrasp.service.tools.transport_bench"]
        cmd += ["--http-echo-serve"] if http else ["--echo-serve", endpoint]
        self.proc = subprocess.Popen(
            [*cmd, "--echo-replies", self._dir.name], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        assert self.proc.stdout is not None
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and self.proc.poll() is None:
            if select.select([self.proc.stdout], [], [], 0.2)[0]:
                word, _, port = self.proc.stdout.readline().strip().partition(" ")
                if word == "ready":
                    self.port = int(port or 0)
                    return
        self.close()
        raise RuntimeError(f"the bare {'uvicorn' if http else 'zenoh'} echo did not start within {timeout_s} s")

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                assert self.proc.stdin is not None
                self.proc.stdin.close()
                self.proc.wait(10)
            except Exception:
                self.proc.kill()
                self.proc.wait(10)
        self._dir.cleanup()


HTTP_BARE = "http_echo"  # a bare uvicorn echo of the same body (nothing planned: overhead = round trip)


def _http_echo_serve(replies_dir: str) -> int:
    """Serve a bare raw-ASGI echo until stdin closes, on the service's HTTP stack (uvicorn with httptools,
    uvloop when installed, glibc tuned as in the service, a TCP_NODELAY listener on 127.0.0.1:0): read
    the whole body, reply with ``<replies_dir>/<body length>.bin``. Prints ``ready <port>``."""
    import asyncio
    import socket

    import uvicorn

    from fuzzygrasp.service.runtime.malloc import tune_malloc

    tune_malloc()
    replies = {int(f.stem): f.read_bytes() for f in Path(replies_dir).glob("*.bin")}

    async def app(scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            return
        n, more = 0, True
        while more:
            msg = await receive()
            if msg["type"] != "http.request":
                return
            n += len(msg.get("body", b""))
            more = msg.get("more_body", False)
        body = replies.get(n, b"")
        headers = [(b"content-type", CONTENT_TYPE_BINARY.encode()), (b"content-length", str(len(body)).encode())]
        await send({"type": "http.response.start", "status": 200, "headers": headers})
        await send({"type": "http.response.body", "body": body})

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    sock.bind(("127.0.0.1", 0))
    sock.listen(64)  # connections wait in the backlog until uvicorn serves them
    server = uvicorn.Server(uvicorn.Config(app, log_config=None, access_log=False, lifespan="off"))

    def stop_on_eof() -> None:
        sys.stdin.read()
        server.should_exit = True

    threading.Thread(target=stop_on_eof, daemon=True).start()
    print(f"ready {sock.getsockname()[1]}", flush=True)
    try:
        import uvloop

        uvloop.run(server.serve(sockets=[sock]))
    except ImportError:
        asyncio.run(server.serve(sockets=[sock]))
    return 0


def _wait_echo(session: Any, timeout_s: float = 20.0) -> None:
    """Until a query on ``ECHO_KEY`` is answered (the echo's queryable has reached this session)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if any(r.ok is not None for r in session.get(ECHO_KEY, payload=b"", timeout=1)):
            return
        time.sleep(0.05)
    raise RuntimeError(f"the bare zenoh echo did not answer within {timeout_s} s")


# The SDK's own steps, timed alone inside its series (nothing planned): the binary encoding
# ``plan_request`` runs before sending and the response decode after the reply (the pixel-level
# depth checks are the service's: docs/decisions.md, "SDK").
CLIENT_STEPS = ("client_encode", "client_decode")
NOTHING_PLANNED = frozenset({BARE, HTTP_BARE, *CLIENT_STEPS})


def ratios_to_echo(series: dict[str, dict[str, Any]], ref: str = BARE) -> dict[str, float]:
    """Each path's overhead p50 over the round trip p50 of the bare echo ``ref`` in the same series."""
    echo = series[ref]["rtt_ms_p50"]
    return {k: v["overhead_ms_p50"] / echo for k, v in series.items() if k not in NOTHING_PLANNED}


def summary(lat: dict[str, Any]) -> list[str]:
    """One line per payload: the SDK's Zenoh overhead, the bare query/reply of the same bytes, their ratio
    (target <= 1.25x), and HTTP binary's overhead (target <= 5 ms); from :func:`measure_latency`'s result."""
    out = []
    for p, d in lat.get("payloads", {}).items():
        sdk = lat.get("sdk_paths", {}).get(p, {})
        ratios = lat.get("sdk_ratio_to_bare_echo", {}).get(p, {})
        if BARE not in sdk:
            continue
        paths = ", ".join(f"{k} {sdk[k]['overhead_ms_p50']:.2f} ms ({ratios[k]:.2f}x)" for k in ratios)
        steps = ", ".join(f"{k[7:]} {sdk[k]['rtt_ms_p50']:.2f}" for k in CLIENT_STEPS if k in sdk)
        hb = d.get("http_binary", {})
        http = hb.get("overhead_ms_p50", float("nan"))
        split = ", ".join(f"{k[5:]} {hb[k + '_ms_p50']:.2f}" for k in HTTP_PARTS if k + "_ms_p50" in hb)
        floor = d.get(HTTP_BARE, {}).get("rtt_ms_p50", float("nan"))
        out.append(
            f"{p}: SDK zenoh overhead p50 {paths}; bare zenoh query/reply {sdk[BARE]['rtt_ms_p50']:.2f} ms "
            f"(target <= 1.25x){'; SDK steps ' + steps + ' ms' if steps else ''}; http_binary overhead "
            f"{http:.2f} ms (target <= 5 ms{'; ' + split if split else ''}; bare uvicorn echo {floor:.2f} ms)"
        )
    return out


def _alternating(calls: dict[str, Callable[[], Any]], n: int) -> dict[str, dict[str, Any]]:
    """``n`` timed round trips of each call (after 3 warm-ups), interleaved request by request.

    The order rotates by one call each round, so that no call always runs right
    after the same other one (on a shared 2-core machine the previous call's tail,
    a worker freeing its arrays say, lands on whichever call comes next).
    The round trip ends when the reply's bytes are in hand (decoding the response
    is not timed), except for a call that returns a decoded :class:`PlanResponse`
    (the SDK), whose decode is inside; ``loadavg_1m`` is the 1-minute load average
    at the end of the series (the machine may be shared). The calls named in
    :data:`NOTHING_PLANNED` (the bare echoes, the SDK's own steps) plan nothing:
    their plan and decode count 0, their overhead is their time.
    A call that also returns the reply's ``Server-Timing`` header (HTTP) gets
    :func:`_http_split` of it too.
    """
    acc: dict[str, tuple[list[float], ...]] = {k: ([], [], [], [], []) for k in calls}
    http: dict[str, dict[str, list[float]]] = {}
    names = list(calls)
    for i in range(n + 3):
        for name in names[i % len(names) :] + names[: i % len(names)]:
            t = time.perf_counter()
            got = calls[name]()
            dt = (time.perf_counter() - t) * 1e3
            if i < 3:
                continue  # warm-up
            if name in NOTHING_PLANNED:
                tm = {"plan": 0.0, "decode": 0.0}
            else:
                tm = (got if isinstance(got, PlanResponse) else decode_response(got[0], got[1])).timings_ms
            if isinstance(got, tuple) and len(got) == 3:
                for k, v in _http_split(dt, tm, got[2]).items():
                    http.setdefault(name, {}).setdefault(k, []).append(v)
            p = tm.get("plan", float("nan"))
            rtt, plan, over, dec, wire = acc[name]
            rtt.append(dt)
            plan.append(p)
            over.append(dt - p)
            dec.append(tm.get("decode", float("nan")))
            wire.append(dt - p - tm.get("decode", 0.0))
    load = os.getloadavg()[0]
    # decode: the worker's wire bytes -> planner inputs, checks included (the response carries no "encode":
    # it is timed after the body is built); transport_ms: the rest of the overhead (copies, zenoh,
    # hand-offs, encoding the response, the reply's way back).
    return {
        k: {
            "n": n,
            "rtt_ms_p50": percentile(rtt, 50),
            "plan_ms_p50": percentile(plan, 50),
            "overhead_ms_p50": percentile(over, 50),
            "overhead_ms_p90": percentile(over, 90),
            "decode_ms_p50": percentile(dec, 50),
            "transport_ms_p50": percentile(wire, 50),
            "loadavg_1m": load,
            **{f"{part}_ms_p50": percentile(xs, 50) for part, xs in http.get(k, {}).items()},
        }
        for k, (rtt, plan, over, dec, wire) in acc.items()
    }


HTTP_PARTS = ("http_body_read", "http_to_worker", "http_outside_route")


def _http_split(rtt_ms: float, timings_ms: dict[str, float], server_timing: str | None) -> dict[str, float]:
    """Where an HTTP round trip's overhead went, from the service's ``Server-Timing`` (``read``, ``total``).

    ``http_body_read``: the route reading the body; ``http_to_worker``: the rest of the route's time
    less the worker's decode, plan and encode (the pool's hand-over both ways); ``http_outside_route``:
    the round trip less the route's total (the client's send and receive, the server's HTTP parsing
    and response writing). {} when the header is missing or unreadable.
    """
    st: dict[str, float] = {}
    for item in (server_timing or "").split(","):
        name, _, dur = item.strip().partition(";dur=")
        try:
            st[name] = float(dur)
        except ValueError:
            continue
    if "read" not in st or "total" not in st:
        return {}
    worker = sum(timings_ms.get(k, 0.0) for k in ("decode", "plan", "encode"))
    return dict(zip(HTTP_PARTS, (st["read"], st["total"] - st["read"] - worker, rtt_ms - st["total"]), strict=True))


def _wait_direct(session, replica_id: str, workers: int, timeout: float = 20.0) -> list[str]:
    """Wait until the workers' liveliness tokens are visible; their keys."""
    end = time.monotonic() + timeout
    want = [f"grasp/v1/alive/{replica_id}/w{i}" for i in range(workers)]
    while time.monotonic() < end:
        seen = {
            str(r.ok.key_expr) for r in session.liveliness().get(f"grasp/v1/alive/{replica_id}/*", timeout=1) if r.ok
        }
        if all(w in seen for w in want):
            return [f"grasp/v1/replica/{replica_id}/w{i}/plan" for i in range(workers)]
        time.sleep(0.05)
    raise RuntimeError(f"the workers' zenoh keys did not appear within {timeout} s (is --zenoh-direct on?)")


def _in_process(body: bytes, n: int) -> tuple[dict[str, float], bytes]:
    """The handler in this process: its p50 and the plan's, and the response bytes (the echo's reply)."""
    from fuzzygrasp.service.request.handler import plan_bytes

    tot, pl = [], []
    reply = b""
    for i in range(n + 3):
        t = time.perf_counter()
        r = plan_bytes(body, CONTENT_TYPE_BINARY, None, {})
        if i >= 3:
            tot.append((time.perf_counter() - t) * 1e3)
            pl.append(r.timings_ms["plan"])
        reply = bytes(r.body)
    return {"handler_ms_p50": percentile(tot, 50), "plan_ms_p50": percentile(pl, 50)}, reply


def measure_latency(n: int = 60, background: bool = True, payloads: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Per payload: in-process, then the Zenoh paths alternating request by request, then HTTP.

    Parameters
    ----------
    n : int, default 60
        Timed round trips per path and payload (after 3 warm-ups).
    background : bool, default True
        Without ``payloads``: the ``background`` payload, else ``plain``.
    payloads : tuple of str or None
        Of ``background`` (640x480 rgb8 + 32FC1 and the empty table's rgb8 + 32FC1,
        4.3 MB: the Eq. 2-3 path), ``kinect`` (rgb8 + 16UC1 in mm, no background,
        1.5 MB: what a Kinect driver sends) and ``plain`` (rgb8 + 32FC1).

    Returns
    -------
    dict
        Under ``payloads``, per payload: ``in_process`` (:func:`plan_bytes` in this
        process, and the planner's own ``plan`` time); ``bare_echo`` (the bare zenoh
        query/reply of the same payload, the reference: nothing planned, its overhead
        is its round trip); ``zenoh`` / ``zenoh_shm`` on
        ``grasp/v1/plan`` (I/O process -> pool -> worker); ``zenoh_direct`` /
        ``zenoh_direct_shm`` on the worker's own key (``--zenoh-direct``: no I/O
        process, no slot copy, no pipe); ``zenoh_direct_shmref`` (the request in a
        POSIX shared-memory segment, only its name over Zenoh, as the SDK sends to a
        worker key on the same host; the copy is timed); ``*_shm`` put the request
        into a Zenoh SHM buffer first (the SDK's opt-in ``zenoh_shm=True``; timed
        too); ``sdk`` (the SDK's Zenoh transport with its defaults, encoded request
        to *decoded* response); ``http_binary`` and, for the first payload,
        ``http_json``. Each path: ``rtt_ms_p50``, ``plan_ms_p50``,
        ``overhead_ms_p50/p90``, ``decode_ms_p50`` (the worker's decode and checks),
        ``transport_ms_p50`` (the rest of the overhead, encoding the response
        included) and ``loadavg_1m``; HTTP paths also ``http_body_read_ms_p50``,
        ``http_to_worker_ms_p50`` and ``http_outside_route_ms_p50`` (:func:`_http_split`).
        ``http_echo``: a bare uvicorn echo of the same body (the HTTP reference,
        in ``http_binary``'s series); ``http_ratio_to_echo``: ``http_binary``'s
        overhead p50 over its round trip p50. ``ratio_to_bare_echo``: each Zenoh path's
        overhead p50 over ``bare_echo``'s round trip p50. ``sdk_paths``: the whole
        ``GraspClient.plan_request`` by reference, by Zenoh's shared memory and by
        plain bytes, with its own ``bare_echo`` series and the SDK's own steps
        (:data:`CLIENT_STEPS`, each timed alone); ``sdk_ratio_to_bare_echo`` the
        three calls' ratios. The first payload's figures are also at the top level. Plain
        ``zenoh`` already travels over shared memory on loopback (Zenoh's default
        ``transport_optimization``).
    """
    import httpx

    payloads = payloads or (("background",) if background else ("plain",))
    bodies = {p: encode_request(_request(payload=p), True) for p in payloads}
    out: dict[str, Any] = {"payloads": {}}
    replies: dict[int, bytes] = {}
    for p, b in bodies.items():
        in_process, replies[len(b)] = _in_process(b, n)
        out["payloads"][p] = {"frame": _FRAMES[p], "bytes_binary": len(b), "in_process": in_process}
    with ServiceProcess(workers=1, extra_args=["--zenoh-direct"]) as svc:
        import zenoh

        from fuzzygrasp.client.transport import ShmRefWriter, ShmWriter, ZenohTransport

        echo = EchoProcess(svc.zenoh_endpoint, replies)
        zs = _zenoh_session(svc.zenoh_endpoint)
        shm = ShmWriter(zenoh)
        refs = ShmRefWriter()
        sdk = ZenohTransport([svc.zenoh_endpoint])  # the SDK's defaults: worker keys, same-host references
        try:
            wkey = _wait_direct(zs, svc.replica_id, 1)[0]
            _wait_echo(zs)
            end = time.monotonic() + 10
            while not sdk.workers(svc.replica_id) and time.monotonic() < end:
                time.sleep(0.05)
            time.sleep(0.3)

            def zenoh_calls(b: bytes) -> dict[str, Callable[[], Any]]:
                return {
                    BARE: _echo_call(zs, b),
                    "zenoh": lambda: _zenoh_call(zs, "grasp/v1/plan", b, CONTENT_TYPE_BINARY),
                    "zenoh_shm": lambda: _zenoh_call(zs, "grasp/v1/plan", shm.payload(b), CONTENT_TYPE_BINARY),
                    "zenoh_direct": lambda: _zenoh_call(zs, wkey, b, CONTENT_TYPE_BINARY),
                    "zenoh_direct_shm": lambda: _zenoh_call(zs, wkey, shm.payload(b), CONTENT_TYPE_BINARY),
                    "zenoh_direct_shmref": lambda: _by_reference(zs, wkey, refs, b),
                    "sdk": lambda: sdk.request(b, CONTENT_TYPE_BINARY, time.monotonic() + 10),
                }

            for p, b in bodies.items():
                res = _alternating(zenoh_calls(b), n)
                res["zenoh_direct_shmref"]["shm_ref_used"] = refs.used
                res["zenoh_shm"].update(shm_used=shm.used, shm_fallbacks=shm.fallbacks, shm_reason=shm.reason)
                out["payloads"][p].update(res)
                out["payloads"][p]["ratio_to_bare_echo"] = ratios_to_echo(res)
            for p in bodies:
                out["payloads"][p]["sdk"]["worker_calls"] = sdk.worker_calls
            out["sdk_paths"] = _sdk_paths(svc, payloads, n, zs)
            out["sdk_ratio_to_bare_echo"] = {p: ratios_to_echo(v) for p, v in out["sdk_paths"].items()}
        finally:
            refs.close()
            sdk.close()
            zs.close()
            echo.close()
        with httpx.Client(base_url=svc.http_url, timeout=10) as hc:

            def http(body: bytes, ct: str) -> Callable[[], tuple[bytes, str, str | None]]:
                def call() -> tuple[bytes, str, str | None]:
                    r = hc.post("/v1/plan", content=body, headers={"content-type": ct})
                    r.raise_for_status()
                    return r.content, r.headers["content-type"], r.headers.get("server-timing")

                return call

            http_echo = EchoProcess("", replies, http=True)
            try:
                with httpx.Client(base_url=f"http://127.0.0.1:{http_echo.port}", timeout=10) as ec:

                    def echo_call(body: bytes) -> Callable[[], tuple[bytes, str]]:
                        def call() -> tuple[bytes, str]:
                            r = ec.post("/", content=body, headers={"content-type": CONTENT_TYPE_BINARY})
                            r.raise_for_status()
                            return r.content, r.headers["content-type"]

                        return call

                    for p, b in bodies.items():
                        res = _alternating({HTTP_BARE: echo_call(b), "http_binary": http(b, CONTENT_TYPE_BINARY)}, n)
                        out["payloads"][p].update(res)
                        out["payloads"][p]["http_ratio_to_echo"] = ratios_to_echo(res, HTTP_BARE)["http_binary"]
            finally:
                http_echo.close()
            first = payloads[0]
            b_json = encode_request(_request(payload=first), False)
            out["bytes_json"] = len(b_json)
            out["payloads"][first]["http_json"] = _series(http(b_json, CONTENT_TYPE_JSON), max(10, n // 3))
    out.update(out["payloads"][payloads[0]])
    return out


def _echo_call(session: Any, body: bytes) -> Callable[[], tuple[bytes, str]]:
    """The bare echo of ``body`` as a call of no arguments."""
    return lambda: _zenoh_call(session, ECHO_KEY, body, CONTENT_TYPE_BINARY)


def _plan_call(client: Any, req: Any) -> Callable[[], Any]:
    """``client.plan_request(req)`` as a call of no arguments."""
    return lambda: client.plan_request(req)


def _client_steps(req: PlanRequest, reply: bytes) -> tuple[Callable[[], Any], ...]:
    """The SDK's own work in ``plan_request`` as calls of no arguments (:data:`CLIENT_STEPS`): the binary
    encoding (as parts, as it sends to a worker on this host) and the response decode."""
    return (
        lambda: encode_request_parts(req),
        lambda: decode_response(reply, CONTENT_TYPE_BINARY),
    )


def _sdk_paths(svc: ServiceProcess, payloads: tuple[str, ...], n: int, zs: Any) -> dict[str, Any]:
    """The whole SDK call (a PlanRequest to its decoded response) three ways, alternating request by
    request with the bare echo (``zs``: a plain session) of the same bytes: its defaults (the same-host
    reference), zenoh's own shared memory, and plain bytes; and the SDK's own steps alone
    (:func:`_client_steps`), in the same series."""
    from fuzzygrasp.client import GraspClient

    url = f"zenoh://{svc.zenoh_endpoint}"
    clients = {
        "reference": GraspClient(url, timeout_s=10),
        "zenoh_shm": GraspClient(url + "?shm_ref=0&shm=1", timeout_s=10),
        "bytes": GraspClient(url + "?shm_ref=0", timeout_s=10),
    }
    try:
        time.sleep(0.5)
        out: dict[str, Any] = {}
        for p in payloads:
            req = _request(payload=p)
            reply = encode_response(clients["reference"].plan_request(req), True)
            calls: dict[str, Callable[[], Any]] = {BARE: _echo_call(zs, encode_request(req, True))}
            calls.update({k: _plan_call(c, req) for k, c in clients.items()})
            calls.update(zip(CLIENT_STEPS, _client_steps(req, reply), strict=True))
            out[p] = _alternating(calls, n)
        return out
    finally:
        for c in clients.values():
            c.close()


def _cpu_s(pid: int) -> float:
    """utime + stime of one process (all its threads), seconds; 0 when unreadable."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def measure_throughput(
    workers: int, requests: int = 80, clients: int = 4, background: bool = False, sdk: bool = False
) -> dict[str, Any]:
    """Requests/s under ``clients`` concurrent Zenoh clients, plus where the CPU went.

    The default frame is the heavier one without background (plane fit), so that
    planning, not the load generator, is what is measured. ``sdk`` False: raw
    sessions on ``grasp/v1/plan`` (the I/O process and the pool's central queue).
    ``sdk`` True: one :class:`fuzzygrasp.client.transport.ZenohTransport` per
    client, which sends to the workers' own keys (``--zenoh-direct``) and falls
    back to the replica key when the worker it chose is busy; ``worker_calls`` /
    ``worker_retries`` count those. ``main_cpu_ms_per_req``: CPU of the service's
    I/O process (Zenoh threads, dispatcher, reply path) per request; it must stay
    far below the plan time or it, not the planners, caps the throughput.
    ``worker_ms_p50``: the workers' decode+plan+encode per request (it grows when
    other jobs take a core); ``worker_busy``: the fraction of the wall time they
    spent in it.
    """
    from fuzzygrasp.client.testing import _children

    body = encode_request(_request(background), True)
    with ServiceProcess(workers=workers, http=False) as svc:
        if sdk:
            from fuzzygrasp.client.transport import ZenohTransport

            ts = [ZenohTransport([svc.zenoh_endpoint]) for _ in range(clients)]
            end = time.monotonic() + 20
            while time.monotonic() < end and not all(len(t.workers(svc.replica_id)) == workers for t in ts):
                time.sleep(0.05)

            def call(peer: Any) -> dict[str, float]:
                return peer.request(body, CONTENT_TYPE_BINARY, time.monotonic() + 30).timings_ms

            sessions: list[Any] = ts
        else:
            sessions = [_zenoh_session(svc.zenoh_endpoint) for _ in range(clients)]

            def call(peer: Any) -> dict[str, float]:
                b, ct = _zenoh_call(peer, "grasp/v1/plan", body, CONTENT_TYPE_BINARY)
                return decode_response(b, ct).timings_ms

        try:
            time.sleep(0.5)
            for s in sessions:
                call(s)
            left = [requests]
            lock = threading.Lock()
            errors = [0]
            work: list[float] = []

            def run(s) -> None:
                while True:
                    with lock:
                        if left[0] <= 0:
                            return
                        left[0] -= 1
                    try:
                        tm = call(s)
                        with lock:
                            work.append(tm.get("decode", 0.0) + tm.get("plan", 0.0) + tm.get("encode", 0.0))
                    except Exception:
                        errors[0] += 1

            assert svc.proc is not None  # the context manager started it
            pid = svc.proc.pid
            kids = _children(pid)
            c_main, c_kids = _cpu_s(pid), sum(_cpu_s(k) for k in kids)
            t = time.perf_counter()
            th = [threading.Thread(target=run, args=(s,)) for s in sessions]
            for x in th:
                x.start()
            for x in th:
                x.join(300)
            dt = time.perf_counter() - t
            main_cpu = _cpu_s(pid) - c_main
            kids_cpu = sum(_cpu_s(k) for k in kids) - c_kids
            extra: dict[str, Any] = {}
            if sdk:
                extra = {
                    "worker_calls": sum(x.worker_calls for x in sessions),
                    "worker_retries": sum(x.worker_retries for x in sessions),
                }
        finally:
            for s in sessions:
                s.close()
    return {
        "workers": workers,
        "requests": requests,
        "clients": clients,
        "seconds": dt,
        "throughput_rps": requests / dt,
        "errors": errors[0],
        "frame": "640x480 " + ("with" if background else "no") + " background",
        "path": "sdk (worker keys)" if sdk else "grasp/v1/plan (pool)",
        "worker_ms_p50": percentile(work, 50),
        "worker_busy": sum(work) / 1e3 / dt / workers,
        "main_cpu_ms_per_req": main_cpu * 1e3 / requests,
        "workers_cpu_ms_per_req": kids_cpu * 1e3 / requests,
        "loadavg_1m": os.getloadavg()[0],
        **extra,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="grasp-transport-bench")
    ap.add_argument("--n", type=int, default=60, help="sequential requests per path and payload")
    ap.add_argument("--throughput-requests", type=int, default=60)
    ap.add_argument("--skip-latency", action="store_true")
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument(
        "--payloads",
        default=",".join(PAYLOADS),
        help=f"latency payloads, comma list of {', '.join(PAYLOADS)}, plain (the first one's figures are the top-level keys)",
    )
    ap.add_argument(
        "--no-background", action="store_true", help="latency: colour + depth only (2.1 MB), same as --payloads plain"
    )
    ap.add_argument("--json", help="write the results here too")
    ap.add_argument("--echo-serve", metavar="ENDPOINT", help=argparse.SUPPRESS)  # the bare echo's own process
    ap.add_argument("--echo-replies", metavar="DIR", help=argparse.SUPPRESS)
    ap.add_argument("--http-echo-serve", action="store_true", help=argparse.SUPPRESS)  # the HTTP floor's process
    a = ap.parse_args(argv)
    if a.echo_serve:
        return _echo_serve(a.echo_serve, a.echo_replies or ".")
    if a.http_echo_serve:
        return _http_echo_serve(a.echo_replies or ".")
    payloads = ("plain",) if a.no_background else tuple(p.strip() for p in a.payloads.split(",") if p.strip())
    bad = [p for p in payloads if p not in _FRAMES]
    if bad:
        ap.error(f"unknown payload(s) {bad}; use {', '.join(_FRAMES)}")
    res: dict[str, Any] = {"loadavg_before": list(os.getloadavg())}
    if not a.skip_latency:
        res["latency"] = measure_latency(a.n, payloads=payloads)
    if not a.skip_throughput:
        one = measure_throughput(1, a.throughput_requests)
        two = measure_throughput(2, a.throughput_requests)
        res["throughput"] = {"one": one, "two": two, "speedup": two["throughput_rps"] / one["throughput_rps"]}
        one_d = measure_throughput(1, a.throughput_requests, sdk=True)
        two_d = measure_throughput(2, a.throughput_requests, sdk=True)
        res["throughput_sdk"] = {
            "one": one_d,
            "two": two_d,
            "speedup": two_d["throughput_rps"] / one_d["throughput_rps"],
        }
    res["loadavg_after"] = list(os.getloadavg())  # other jobs on the 2 cores: scaling needs a quiet machine
    text = json.dumps(res, indent=2)
    print(text)
    if "latency" in res:
        print("\n".join(summary(res["latency"])), file=sys.stderr)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
