"""The direct Zenoh path (``--zenoh-direct``, the default): each planner worker answers its own key.

Real ``grasp-service`` subprocesses (real planner, real zenoh sessions on
loopback, multicast off). What is checked: the workers' tokens and keys, the
same answers as the replica key, the SDK choosing workers, bad input, a busy
worker refusing at once (so a slow request never holds up a quick one),
metrics, a killed worker, a runaway plan, shutdown, and the setting that
turns it off.
"""

from __future__ import annotations

import os
import re
import signal
import threading
import time

import httpx
import pytest

from fuzzygrasp.client import GraspClient
from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, Image, PlanRequest, decode_request, encode_request
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess, _children
from fuzzygrasp.service.tools.transport_bench import _cpu_s as _cpu  # utime + stime, seconds
from tests.client.helpers import wait_for
from tests.service.e2e_helpers import (
    RUNAWAY_BUDGET,
    RUNAWAY_PARAMS,
    bad_inputs,
    golden_bytes,
    grasp_key,
    zenoh_call,
    zenoh_session,
)

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]


def _wait(pred, timeout_s: float = 30.0) -> bool:
    """:func:`tests.client.helpers.wait_for` with a longer default (worker processes start in seconds)."""
    return wait_for(pred, timeout_s)


def _tokens(session, rid: str) -> set[str]:
    return {str(r.ok.key_expr) for r in session.liveliness().get(f"grasp/v1/alive/{rid}/**", timeout=1) if r.ok}


def _wkey(rid: str, i: int) -> str:
    return f"grasp/v1/replica/{rid}/w{i}/plan"


def _slow_body() -> bytes:
    """A request that plans for ~5 s here (many EM iterations), planned under RUNAWAY_BUDGET."""
    s = synthetic_scene(640, 480)
    req = PlanRequest(
        "slow",
        Image.from_array(s.rgb),
        Image.from_array(s.depth_m),
        s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(s.background_depth_m),
        params=RUNAWAY_PARAMS,
    )
    return encode_request(req, True)


def _worker_pids(svc: ServiceProcess) -> list[int]:
    out = []
    for pid in _children(svc.proc.pid):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if b"spawn_main" in f.read():
                    out.append(pid)
        except OSError:
            pass
    return out


def _busiest_worker(svc: ServiceProcess) -> int:
    pids = _worker_pids(svc)
    a = {p: _cpu(p) for p in pids}
    time.sleep(0.3)
    return max(pids, key=lambda p: _cpu(p) - a[p])


def _in_background(fn):
    box: dict = {}
    th = threading.Thread(target=lambda: box.setdefault("r", fn()), daemon=True)
    th.start()
    return th, box


def _ok_count(svc: ServiceProcess) -> float:
    text = httpx.get(svc.http_url + "/metrics", timeout=5).text
    m = re.search(r'grasp_requests_total\{outcome="ok",transport="zenoh"\} ([0-9.e+]+)', text)
    return float(m.group(1)) if m else 0.0


@pytest.fixture(scope="module")
def svc():
    with ServiceProcess(workers=2, extra_args=["--request-timeout-s", "20", "--work-budget", str(RUNAWAY_BUDGET)]) as s:
        yield s


@pytest.fixture(scope="module")
def session(svc):
    zs = zenoh_session(svc.zenoh_endpoint)
    assert _wait(
        lambda: (
            {f"grasp/v1/alive/{svc.replica_id}/w0", f"grasp/v1/alive/{svc.replica_id}/w1"}
            <= _tokens(zs, svc.replica_id)
        )
    )
    yield zs
    zs.close()


def test_workers_announce_tokens_and_answer_like_the_replica_key(svc, session):
    rid = svc.replica_id
    assert _tokens(session, rid) >= {f"grasp/v1/alive/{rid}", f"grasp/v1/alive/{rid}/w0", f"grasp/v1/alive/{rid}/w1"}
    body = golden_bytes("bin")
    ref = zenoh_call(session, f"grasp/v1/replica/{rid}/plan", body, CONTENT_TYPE_BINARY)
    assert ref.ok and ref.response.grasps
    for i in (0, 1):
        r = zenoh_call(session, _wkey(rid, i), body, CONTENT_TYPE_BINARY)
        assert r.ok and r.n_replies == 1, r.error
        assert grasp_key(r.response) == grasp_key(ref.response)
        assert r.response.replica_id == rid and r.response.timings_ms["plan"] > 0
    j = zenoh_call(session, _wkey(rid, 1), golden_bytes("json"), "application/json")
    assert j.ok and grasp_key(j.response) == grasp_key(ref.response)


def test_sdk_sends_to_idle_workers_with_identical_results(svc, session):
    req = decode_request(golden_bytes("bin"), CONTENT_TYPE_BINARY)
    url = f"zenoh://{svc.zenoh_endpoint}"
    with GraspClient(url, timeout_s=10) as gc:
        assert _wait(lambda: gc._t.workers(svc.replica_id) == ["w0", "w1"], 10), gc._t.workers(svc.replica_id)
        got = [gc.plan_request(req) for _ in range(4)]
        assert gc._t.worker_calls == 4 and gc._t.worker_retries == 0
    with GraspClient(url + "?direct=0", timeout_s=10) as gc:  # replica keys only: I/O process and pool
        ref = gc.plan_request(req)
        assert gc._t.worker_calls == 0 and gc._t.shm_ref is None
    with GraspClient(url + "?shm_ref=0", timeout_s=10) as gc:  # worker keys, the bytes through zenoh
        assert _wait(lambda: gc._t.workers(svc.replica_id) == ["w0", "w1"], 10)
        by_bytes = gc.plan_request(req)
        assert gc._t.worker_calls == 1 and gc._t.shm_ref is None
    assert all(grasp_key(g) == grasp_key(ref) for g in got + [by_bytes])


def test_bad_input_on_a_worker_key_is_reply_err_and_the_worker_goes_on(svc, session):
    key = _wkey(svc.replica_id, 0)
    for name, body, ct, codes, field in bad_inputs():
        r = zenoh_call(session, key, body, ct)
        assert not r.ok, name
        assert r.error.code in codes, (name, r.error)
        if field:
            assert (r.error.field or "").startswith(field), (name, r.error)
    assert zenoh_call(session, key, golden_bytes("bin"), CONTENT_TYPE_BINARY).ok


def test_a_busy_worker_refuses_at_once_and_the_sdk_goes_around_it(svc, session):
    rid = svc.replica_id
    slow = _slow_body()
    th, box = _in_background(lambda: zenoh_call(session, _wkey(rid, 0), slow, CONTENT_TYPE_BINARY, timeout=60))
    time.sleep(0.3)
    t = time.monotonic()
    busy = zenoh_call(session, _wkey(rid, 0), golden_bytes("bin"), CONTENT_TYPE_BINARY)
    assert not busy.ok and busy.error.code == "unavailable" and busy.error.field == "worker", busy.error
    assert time.monotonic() - t < 1.0
    req = decode_request(golden_bytes("bin"), CONTENT_TYPE_BINARY)
    with GraspClient(f"zenoh://{svc.zenoh_endpoint}", timeout_s=10) as gc:
        assert _wait(lambda: gc._t.workers(rid) == ["w0", "w1"], 10)
        for _ in range(4):  # round robin: w0 (busy -> replica queue -> w1) and w1 directly
            t = time.monotonic()
            assert gc.plan_request(req).grasps
            assert time.monotonic() - t < 1.0, "a quick request waited behind the slow one"
        assert th.is_alive(), "the slow request finished too early to show anything"
        assert gc._t.worker_calls >= 4 and gc._t.worker_retries >= 1
    th.join(60)
    assert box["r"].ok and box["r"].response.request_id == "slow"


def test_direct_queries_are_counted_in_the_metrics(svc, session):
    before = _ok_count(svc)
    for i in (0, 1):
        assert zenoh_call(session, _wkey(svc.replica_id, i), golden_bytes("bin"), CONTENT_TYPE_BINARY).ok
    assert _wait(lambda: _ok_count(svc) >= before + 2, 5), (before, _ok_count(svc))


def test_a_killed_worker_is_replaced_and_the_sdk_call_still_succeeds(svc, session):
    rid = svc.replica_id
    slow = decode_request(_slow_body(), CONTENT_TYPE_BINARY)
    with GraspClient(f"zenoh://{svc.zenoh_endpoint}", timeout_s=60) as gc:
        assert _wait(lambda: gc._t.workers(rid) == ["w0", "w1"], 10)
        th, box = _in_background(lambda: gc.plan_request(slow))
        time.sleep(0.3)
        victim = _busiest_worker(svc)
        os.kill(victim, signal.SIGKILL)
        th.join(90)
        assert box["r"].request_id == "slow"  # retried on the replica key, planned by a live worker
        assert gc._t.worker_retries >= 1
    assert _wait(lambda: victim not in _worker_pids(svc) and len(_worker_pids(svc)) == 2, 30)
    assert _wait(lambda: {f"grasp/v1/alive/{rid}/w0", f"grasp/v1/alive/{rid}/w1"} <= _tokens(session, rid), 30)
    for i in (0, 1):
        r = zenoh_call(session, _wkey(rid, i), golden_bytes("bin"), CONTENT_TYPE_BINARY)
        assert r.ok, r.error


def test_a_runaway_direct_plan_is_stopped_answered_and_its_worker_restarted():
    body = _slow_body()  # ~5 s of EM: far past the 1.5 s limit
    with ServiceProcess(
        workers=1, http=False, extra_args=["--request-timeout-s", "1.5", "--work-budget", str(RUNAWAY_BUDGET)]
    ) as svc:
        zs = zenoh_session(svc.zenoh_endpoint)
        try:
            rid = svc.replica_id
            assert _wait(lambda: f"grasp/v1/alive/{rid}/w0" in _tokens(zs, rid))
            t = time.monotonic()
            r = zenoh_call(zs, _wkey(rid, 0), body, CONTENT_TYPE_BINARY, timeout=30)
            assert not r.ok and r.error.code == "deadline_exceeded", r.error
            assert time.monotonic() - t < 10
            assert _wait(
                lambda: (
                    f"grasp/v1/alive/{rid}/w0" in _tokens(zs, rid)
                    and zenoh_call(zs, _wkey(rid, 0), golden_bytes("bin"), CONTENT_TYPE_BINARY).ok
                ),
                30,
            )
        finally:
            zs.close()


def test_shutdown_finishes_direct_work_in_flight_and_refuses_new():
    svc = ServiceProcess(workers=2, http=False, extra_args=["--work-budget", str(RUNAWAY_BUDGET)]).start()
    zs = zenoh_session(svc.zenoh_endpoint)
    try:
        rid = svc.replica_id
        assert _wait(lambda: {f"grasp/v1/alive/{rid}/w0", f"grasp/v1/alive/{rid}/w1"} <= _tokens(zs, rid))
        th, box = _in_background(lambda: zenoh_call(zs, _wkey(rid, 0), _slow_body(), CONTENT_TYPE_BINARY, timeout=60))
        time.sleep(0.3)
        svc.proc.send_signal(signal.SIGTERM)
        assert _wait(lambda: f"grasp/v1/alive/{rid}/w1" not in _tokens(zs, rid), 10)  # withdrawn first
        try:
            late = zenoh_call(zs, _wkey(rid, 1), golden_bytes("bin"), CONTENT_TYPE_BINARY, timeout=5)
            assert not late.ok and late.error.code == "unavailable", late.error
        except TimeoutError:  # the key is already gone: refused all the same
            pass
        th.join(60)
        assert box["r"].ok and box["r"].response.request_id == "slow"
        assert svc.proc.wait(30) == 0
    finally:
        zs.close()
        svc.terminate()


def test_no_zenoh_direct_keeps_everything_in_the_io_process():
    with ServiceProcess(workers=1, http=False, extra_args=["--no-zenoh-direct"]) as svc:
        zs = zenoh_session(svc.zenoh_endpoint)
        try:
            rid = svc.replica_id
            assert _wait(lambda: f"grasp/v1/alive/{rid}" in _tokens(zs, rid), 10)
            r = zenoh_call(zs, f"grasp/v1/replica/{rid}/plan", golden_bytes("bin"), CONTENT_TYPE_BINARY)
            assert r.ok
            time.sleep(0.5)
            assert _tokens(zs, rid) == {f"grasp/v1/alive/{rid}"}
            with GraspClient(f"zenoh://{svc.zenoh_endpoint}", timeout_s=10) as gc:
                assert gc.plan_request(decode_request(golden_bytes("bin"), CONTENT_TYPE_BINARY)).grasps
                assert gc._t.worker_calls == 0
        finally:
            zs.close()


def test_sdk_sends_a_shared_memory_reference_to_worker_keys_with_identical_results(svc, session):
    s = synthetic_scene(160, 120)  # ~270 kB with background: above the 64 KiB threshold
    req = PlanRequest(
        "ref",
        Image.from_array(s.rgb),
        Image.from_array(s.depth_m),
        s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(s.background_depth_m),
    )
    url = f"zenoh://{svc.zenoh_endpoint}"
    with GraspClient(url, timeout_s=10) as gc:
        assert _wait(lambda: gc._t.workers(svc.replica_id) == ["w0", "w1"], 10)
        got = [gc.plan_request(req) for _ in range(5)]
        refs = gc._t.shm_ref
        assert refs.used == 5 and not refs.disabled, refs.reason
        assert gc._t.worker_calls == 5 and gc._t.worker_retries == 0
        names = [x.name for x in refs._free]
        assert names and all(os.path.exists(f"/dev/shm/{n.lstrip('/')}") for n in names)
    assert not any(os.path.exists(f"/dev/shm/{n.lstrip('/')}") for n in names)  # close() unlinks them
    with GraspClient(url, timeout_s=10) as gc:
        gc._t.shm_ref = None  # the bytes themselves
        ref = gc.plan_request(req)
    assert all(grasp_key(g) == grasp_key(ref) for g in got)


def test_bad_shared_memory_references_are_typed_errors_and_the_worker_goes_on(svc, session):
    import json

    from fuzzygrasp.client.schema import SHM_REF_CONTENT_TYPE

    key = _wkey(svc.replica_id, 1)
    body = golden_bytes("bin")
    bad = [
        b"not json",
        json.dumps({"name": "../etc/passwd", "offset": 0, "length": 10}).encode(),
        json.dumps({"name": "grasp-does-not-exist-here", "offset": 0, "length": 10}).encode(),
        json.dumps({"name": "grasp-x", "offset": -1, "length": 10}).encode(),
        json.dumps({"name": "grasp-x", "offset": 0, "length": 10**12}).encode(),
    ]
    from multiprocessing.shared_memory import SharedMemory

    seg = SharedMemory(name=f"grasp-test-{os.getpid()}", create=True, size=len(body))
    try:
        seg.buf[: len(body)] = body
        bad.append(
            json.dumps({"name": seg.name.lstrip("/"), "offset": 8, "length": len(body)}).encode()
        )  # past the end
        for ref in bad:
            r = zenoh_call(session, key, ref, SHM_REF_CONTENT_TYPE)
            assert not r.ok and r.error.code == "bad_request" and r.error.field == "shm", (ref, r.error)
        good = json.dumps(
            {"name": seg.name.lstrip("/"), "offset": 0, "length": len(body), "content_type": CONTENT_TYPE_BINARY}
        ).encode()
        r = zenoh_call(session, key, good, SHM_REF_CONTENT_TYPE)
        assert r.ok and r.response.request_id == "golden-64x48"
        seg.buf[:64] = bytes(64)  # garbage where the header was: a typed error, not a crash
        r = zenoh_call(session, key, good, SHM_REF_CONTENT_TYPE)
        assert not r.ok and r.error.code in ("bad_request", "invalid_field")
    finally:
        seg.close()
        seg.unlink()
    # the replica key (I/O process) does not take references at all
    r = zenoh_call(session, f"grasp/v1/replica/{svc.replica_id}/plan", good, SHM_REF_CONTENT_TYPE)
    assert not r.ok and r.error.code == "bad_request" and r.error.field == "content_type"
    assert zenoh_call(session, key, body, CONTENT_TYPE_BINARY).ok


def test_a_replica_that_cannot_read_references_gets_the_bytes():
    s = synthetic_scene(160, 120)
    req = PlanRequest(
        "noref",
        Image.from_array(s.rgb),
        Image.from_array(s.depth_m),
        s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(s.background_depth_m),
    )
    with ServiceProcess(workers=1, http=False, extra_args=["--no-zenoh-shm-ref"]) as svc:
        with GraspClient(f"zenoh://{svc.zenoh_endpoint}", timeout_s=10) as gc:
            assert _wait(lambda: gc._t.workers(svc.replica_id) == ["w0"], 10)
            a = gc.plan_request(req)  # refused as a reference, re-sent as bytes to the same worker
            b = gc.plan_request(req)  # bytes straight away
            assert svc.replica_id in gc._t._no_shm_ref and gc._t.shm_ref.used == 1
            assert gc._t.worker_calls == 3 and gc._t.worker_retries == 0
    assert grasp_key(a) == grasp_key(b) and a.grasps


def test_async_client_spreads_concurrent_calls_over_workers_and_the_queue(svc, session):
    import asyncio

    from fuzzygrasp.client import AsyncGraspClient

    req = decode_request(golden_bytes("bin"), CONTENT_TYPE_BINARY)

    async def go():
        async with AsyncGraspClient(f"zenoh://{svc.zenoh_endpoint}", timeout_s=10) as ac:
            for _ in range(100):
                if ac._t.workers(svc.replica_id) == ["w0", "w1"]:
                    break
                await asyncio.sleep(0.05)
            rs = await asyncio.gather(
                *(ac.plan_request(dataclasses.replace(req, request_id=f"c{i}")) for i in range(3))
            )
            return rs, ac._t.worker_calls, dict(ac._t._inflight)

    import dataclasses

    rs, calls, inflight = asyncio.run(go())
    assert [r.request_id for r in rs] == ["c0", "c1", "c2"] and all(r.grasps for r in rs)
    assert calls >= 2  # one on each worker (the third goes to the replica key while both are in flight)
    assert inflight == {}


def test_one_worker_four_clients_no_request_starves_behind_direct_queries():
    """A client the busy worker sent to the queue is served within a few others' requests, not after many.

    With one worker and four SDK clients in a loop, three keep winning the worker's own key while the
    fourth waits in the replica's queue; the pool must see the worker idle between direct queries to
    give it the queued one. Counted, not timed: for every request, how many other requests completed
    while it waited. FIFO service gives 3-4 (the other clients once each); a worker that never looked idle
    to the pool (its "ddone" held back until the next query) let one request wait through 28-35.
    """
    s = synthetic_scene(640, 480)
    with ServiceProcess(workers=1, http=False) as svc:
        url = f"zenoh://{svc.zenoh_endpoint}"
        lock = threading.Lock()
        done: list[int] = [0]
        waits: list[int] = []

        def client() -> None:
            with GraspClient(url, timeout_s=20) as c:
                for _ in range(40):
                    with lock:
                        before = done[0]
                    c.plan(s.rgb, s.depth_m, s.intrinsics)  # no background: ~20 ms plans
                    with lock:
                        waits.append(done[0] - before)
                        done[0] += 1

        threads = [threading.Thread(target=client, daemon=True) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        assert len(waits) == 160, "a client did not finish its requests"
        assert max(waits) <= 15, sorted(waits)[-5:]
