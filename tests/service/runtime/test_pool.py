"""WorkerPool with real planner processes: results, spreading, overload, shutdown, a killed worker."""

from __future__ import annotations

import os
import signal
import time

import pytest

from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, Image, PlanRequest, decode_response, encode_request
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.service.runtime.pool import BLAS_SPIN, PoolUnavailable, WorkerPool
from tests.service.e2e_helpers import RUNAWAY_BUDGET, RUNAWAY_PARAMS, golden_bytes

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]


def _slow_body(i: int = 0) -> bytes:
    s = synthetic_scene(640, 480, box_angle_rad=0.1 * i)
    return encode_request(
        PlanRequest(f"slow-{i}", Image.from_array(s.rgb), Image.from_array(s.depth_m), s.intrinsics), True
    )


@pytest.fixture(scope="module")
def pool():
    p = WorkerPool(2, context={"replica_id": "pool-test", "log_level": "warning"})
    p.start()
    yield p
    p.close(5)


def test_results_and_both_workers_used(pool):
    r = pool.submit(golden_bytes("bin"), CONTENT_TYPE_BINARY).result(30)
    assert r.ok and r.request_id == "golden-64x48" and decode_response(r.body, r.content_type).replica_id == "pool-test"
    body = _slow_body()
    futs = [pool.submit(body, CONTENT_TYPE_BINARY) for _ in range(6)]
    replies = [f.result(60) for f in futs]
    assert all(x.ok for x in replies)
    assert {x.worker for x in replies} == {0, 1}
    assert all(x.timings_ms["queue"] >= 0 and x.timings_ms["plan"] > 0 for x in replies)


def test_response_encoding_follows_request_or_override(pool):
    r = pool.submit(golden_bytes("json"), "application/json").result(30)
    assert r.content_type == "application/json"
    r = pool.submit(golden_bytes("json"), "application/json", True).result(30)
    assert r.content_type == CONTENT_TYPE_BINARY and decode_response(r.body, CONTENT_TYPE_BINARY).grasps


def test_payload_as_a_list_of_chunks_is_the_same_request(pool):
    """HTTP hands the body over as the chunks it received; the pool writes them into the slot in order."""
    body = golden_bytes("bin")
    whole = pool.submit(body, CONTENT_TYPE_BINARY).result(30)
    cuts = [0, 1, 13, 4096, 4097, len(body) // 2, len(body)]
    parts = [body[a:b] for a, b in zip(cuts, cuts[1:])]
    parts = [parts[0], memoryview(parts[1]), bytearray(parts[2])] + parts[3:]
    split = pool.submit(parts, CONTENT_TYPE_BINARY).result(30)
    assert whole.ok and split.ok and split.request_id == whole.request_id
    a, b = decode_response(whole.body, whole.content_type), decode_response(split.body, split.content_type)
    assert [g.position_m for g in a.grasps] == [g.position_m for g in b.grasps]
    # a list whose total is truncated is a typed error, not a crash
    bad = pool.submit(parts[:-1], CONTENT_TYPE_BINARY).result(30)
    assert not bad.ok and bad.code == "invalid_field" and "truncated" in bad.message


def test_tune_malloc_applies_on_glibc():
    import platform

    from fuzzygrasp.service.runtime.malloc import tune_malloc

    assert tune_malloc() is (platform.system() == "Linux" and platform.libc_ver()[0] == "glibc")


def test_every_pipe_message_kind_survives_a_real_pipe_with_its_fields():
    import dataclasses
    import multiprocessing as mp

    from fuzzygrasp.service.runtime import protocol as pr
    from fuzzygrasp.service.runtime.settings import Settings

    reply = pr.WorkerReply(True, b"\x00body", CONTENT_TYPE_BINARY, "ok", "r-1", "", {"plan": 1.5}, 3)
    samples = [
        pr.Job(7, 1 << 20, None, CONTENT_TYPE_BINARY, None, 0.25),
        pr.Job(8, 3, b"abc", "", True, 0.0),
        pr.Job(9, 4096, None, CONTENT_TYPE_BINARY, False, 0.5, 1),
        pr.Uploads(3),
        pr.ServeDirect(Settings(), 30.0),
        pr.Closing(),
        pr.Stop(),
        pr.Ready(1, 4242, {"opencv": 2}),
        pr.Done(7, reply),
        pr.Bounce(7),
        pr.DirectBusy(12.5, 3),
        pr.DirectDone(3, "ok", 0.01, {"plan": 2.0}, "r"),
        pr.DirectDone(4, "internal", 0.5, None, ""),
        pr.DirectTimeout(),
        pr.DirectReady("grasp/v1/replica/x/w0/plan"),
        pr.DirectFailed("OSError('no')"),
    ]
    kinds = {c for c in vars(pr).values() if isinstance(c, type) and issubclass(c, pr.Message)} - {
        pr.Message,
        pr.WorkerReply,
    }
    assert {type(m) for m in samples} == kinds  # every kind is covered here
    a, b = mp.Pipe(duplex=True)
    try:
        for msg in samples:
            a.send(pr.encode(msg))
            got = pr.decode(b.recv())
            assert type(got) is type(msg) and dataclasses.astuple(got) == dataclasses.astuple(msg), msg
            for f in dataclasses.fields(got):
                with pytest.raises(dataclasses.FrozenInstanceError):
                    setattr(got, f.name, None)
    finally:
        a.close()
        b.close()
    assert pr.decode(pr.encode(pr.Done(7, reply))).reply == reply


def test_payload_bigger_than_slot_goes_inline():
    p = WorkerPool(1, slot_bytes=16 * 1024, context={"log_level": "warning"})
    p.start()
    try:
        data = golden_bytes("bin")
        assert len(data) > 16 * 1024
        r = p.submit(data, CONTENT_TYPE_BINARY).result(30)
        assert r.ok and decode_response(r.body, r.content_type).grasps
        r2 = p.submit([data[:1000], data[1000:]], CONTENT_TYPE_BINARY).result(30)  # chunks, joined for the pipe
        assert r2.ok
        pos = [g.position_m for g in decode_response(r.body, r.content_type).grasps]
        assert [g.position_m for g in decode_response(r2.body, r2.content_type).grasps] == pos
    finally:
        p.close(5)


def test_overload_and_shutdown_refuse_explicitly():
    p = WorkerPool(1, max_queue=1, context={"log_level": "warning"})
    p.start()
    body = _slow_body()
    first = p.submit(body, CONTENT_TYPE_BINARY)
    second = p.submit(body, CONTENT_TYPE_BINARY)
    with pytest.raises(PoolUnavailable) as ei:
        p.submit(body, CONTENT_TYPE_BINARY)
    assert "overloaded" in ei.value.reason
    p.begin_shutdown()
    with pytest.raises(PoolUnavailable) as ei:
        p.submit(body, CONTENT_TYPE_BINARY)
    assert "shutting down" in ei.value.reason
    p.close(30)  # in-flight and queued work still finishes
    assert first.result(1).ok and second.result(1).ok
    assert not p.ready


def test_killed_worker_fails_its_request_and_is_restarted():
    p = WorkerPool(1, context={"log_level": "warning"})
    p.start()
    try:
        pid = p.worker_pids()[0]
        fut = p.submit(_slow_body(), CONTENT_TYPE_BINARY)
        time.sleep(0.01)
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(RuntimeError, match="died"):
            fut.result(30)
        end = time.monotonic() + 60
        while not p.ready and time.monotonic() < end:
            time.sleep(0.05)
        assert p.ready and p.restarts == 1 and p.worker_pids()[0] != pid
        assert p.submit(golden_bytes("bin"), CONTENT_TYPE_BINARY).result(30).ok
    finally:
        p.close(5)


def _expensive_body() -> bytes:
    # Legal parameters (with a raised work budget) that ask for ~5 s of EM.
    s = synthetic_scene(640, 480)
    req = PlanRequest(
        "expensive",
        Image.from_array(s.rgb),
        Image.from_array(s.depth_m),
        s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(s.background_depth_m),
        params=RUNAWAY_PARAMS,
    )
    return encode_request(req, True)


def test_watchdog_stops_a_runaway_plan_and_the_pool_recovers():
    from fuzzygrasp.service.runtime.pool import JobTimeout

    p = WorkerPool(1, job_timeout_s=1.0, context={"log_level": "error", "work_budget": RUNAWAY_BUDGET})
    p.start()
    try:
        t = time.monotonic()
        fut = p.submit(_expensive_body(), CONTENT_TYPE_BINARY)
        queued = p.submit(golden_bytes("bin"), CONTENT_TYPE_BINARY)  # waits behind the runaway one
        with pytest.raises(JobTimeout):
            fut.result(20)
        assert time.monotonic() - t < 5
        assert queued.result(60).ok  # served by the restarted worker
        assert p.timeouts == 1 and p.restarts == 1
    finally:
        p.close(5)


def test_slots_leave_no_name_in_dev_shm_once_workers_are_up_and_a_restart_gets_a_new_slot():
    """A service killed with SIGKILL cannot unlink its slots: so their names are gone as soon as the workers
    have mapped them. The memory stays shared (jobs still run), and a restarted worker gets a fresh slot."""
    p = WorkerPool(1, context={"replica_id": "shm-test", "log_level": "warning"})
    try:
        w = p._workers[0]
        first = w.shm.name
        assert os.path.exists(f"/dev/shm/{first.lstrip('/')}")  # the worker still has to attach by name
        p.start()
        assert w.ready.wait(60)
        assert not os.path.exists(f"/dev/shm/{first.lstrip('/')}")
        assert p.submit(_slow_body(), CONTENT_TYPE_BINARY).result(60).ok  # through the unlinked slot
        os.kill(w.pid, signal.SIGKILL)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and (w.shm.name == first or not w.ready.is_set()):
            time.sleep(0.05)
        assert w.shm.name != first and w.ready.is_set()
        assert not os.path.exists(f"/dev/shm/{w.shm.name.lstrip('/')}")
        assert p.submit(_slow_body(1), CONTENT_TYPE_BINARY).result(60).ok
    finally:
        p.close(5)


@pytest.mark.parametrize("threads", [1, 2])
def test_a_worker_runs_its_thread_pools_at_the_size_it_was_given(threads):
    p = WorkerPool(1, threads=threads, context={"log_level": "warning"})
    p.start()
    try:
        sizes = p.pool_sizes[0]
        assert sizes.get("opencv") == threads, sizes
        native = {k: v for k, v in sizes.items() if k != "opencv"}
        assert native and all(v == threads for v in native.values()), sizes  # BLAS and OpenMP pools
        assert p.submit(golden_bytes("bin"), CONTENT_TYPE_BINARY).result(30).ok
    finally:
        p.close(5)


def test_a_worker_is_spawned_with_short_blas_spinning_and_an_operators_value_wins(monkeypatch):
    """OpenBLAS reads OPENBLAS_THREAD_TIMEOUT when it loads: the worker's own environment must carry it."""

    def environ(pid: int) -> dict[str, str]:
        with open(f"/proc/{pid}/environ", "rb") as f:
            items = (kv.partition(b"=") for kv in f.read().split(b"\0") if kv)
        return {k.decode(): v.decode() for k, _, v in items}

    for given, want in ((None, BLAS_SPIN[1]), ("9", "9")):
        if given is None:
            monkeypatch.delenv(BLAS_SPIN[0], raising=False)
        else:
            monkeypatch.setenv(BLAS_SPIN[0], given)
        p = WorkerPool(1, context={"log_level": "warning"})
        p.start()
        try:
            env = environ(p.worker_pids()[0])
            assert env[BLAS_SPIN[0]] == want and env["OPENBLAS_NUM_THREADS"] == str(p.threads)
            assert os.environ.get(BLAS_SPIN[0]) == given  # the I/O process's own environment is left alone
            assert p.submit(golden_bytes("bin"), CONTENT_TYPE_BINARY).result(30).ok
        finally:
            p.close(5)


def test_default_threads_share_the_cores_out():
    from fuzzygrasp.service.runtime.pool import default_threads, usable_cores

    assert default_threads(1) == usable_cores()
    assert default_threads(usable_cores() * 4) == 1
    p = WorkerPool(2)
    try:
        assert p.threads == max(1, usable_cores() // 2) and p.spawn_env["OMP_NUM_THREADS"] == str(p.threads)
    finally:
        p.close(0)  # never started: only its shared-memory slots to release
