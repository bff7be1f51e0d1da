"""The zenoh transport against real zenoh sessions on loopback (stand-in replicas in subprocesses)."""

from __future__ import annotations

import asyncio
import collections
import time

import pytest

from fuzzygrasp.client import AsyncGraspClient, ConnectionError_, GraspClient, InvalidRequest, PlanningError, Timeout
from tests.client.helpers import free_port, wait_for


def _url(*reps) -> str:
    return "zenoh://" + ",".join(r.endpoint for r in reps)


def _plan(gc, s, **kw):
    return gc.plan(
        s.rgb, s.depth_m, s.intrinsics, background_rgb=s.background_rgb, background_depth_m=s.background_depth_m, **kw
    )


@pytest.mark.parametrize("binary", [True, False])
def test_plan_over_zenoh_discovers_and_answers(replicas, small_scene, binary):
    a = replicas("A")
    with GraspClient(_url(a), binary=binary, timeout_s=5) as gc:
        assert wait_for(lambda: gc.replicas() == ["A"]), gc.replicas()
        resp = _plan(gc, small_scene, request_id="req-1")
    assert resp.request_id == "req-1" and resp.replica_id == "A"
    assert resp.best is not None and resp.best.viable and resp.timings_ms["plan"] == 1.25


def test_shared_key_when_no_replica_known_yet(replicas, small_scene):
    a = replicas("A")
    with GraspClient(_url(a), timeout_s=5) as gc:
        gc._t._live.clear()  # as if liveliness had not arrived: the shared key must still work
        gc._t._sub.undeclare()
        assert gc.replicas() == []
        assert _plan(gc, small_scene).replica_id == "A"


def test_error_reply_is_a_planning_error(replicas, small_scene):
    a = replicas("A")
    with GraspClient(_url(a), timeout_s=5) as gc:
        with pytest.raises(PlanningError) as e:
            _plan(gc, small_scene, params={"fail": "invalid"})
    assert e.value.error.code == "invalid_field" and e.value.error.field == "params.k_max"
    assert e.value.replica_id == "A"
    assert "k_max" in str(e.value)


def test_round_robin_spreads_requests(replicas, small_scene):
    a, b = replicas("A"), replicas("B")
    with GraspClient(_url(a, b), timeout_s=5) as gc:
        assert wait_for(lambda: gc.replicas() == ["A", "B"]), gc.replicas()
        counts = collections.Counter(_plan(gc, small_scene).replica_id for _ in range(10))
    assert counts == {"A": 5, "B": 5}


def test_replica_vanishing_mid_call_is_retried_on_another(replicas, small_scene):
    good, dying = replicas("S"), replicas("V", "die")
    with GraspClient(_url(good, dying), timeout_s=5) as gc:
        assert wait_for(lambda: gc.replicas() == ["S", "V"]), gc.replicas()
        answered, deadlines = [], []
        for _ in range(4):  # round robin sends one of the first two to V, which dies inside the call
            t0 = time.monotonic()
            resp = _plan(gc, small_scene, deadline_s=3.0)
            assert time.monotonic() - t0 < 3.0
            answered.append(resp.replica_id)
            deadlines.append(float(resp.message.split("=")[1]))
        assert wait_for(lambda: gc.replicas() == ["S"])
    assert answered == ["S"] * 4
    # the retried request said how much of its deadline was left; the others carried the full 3 s
    assert sum(d < 3000.0 for d in deadlines) == 1 and deadlines.count(3000.0) == 3, deadlines
    assert dying.proc.wait(5) == 3  # it really took a request and died inside it


def test_hung_replica_times_out_and_the_call_moves_on(replicas, small_scene):
    good, hung = replicas("S"), replicas("H", "hang")
    with GraspClient(_url(good, hung), timeout_s=5) as gc:
        assert wait_for(lambda: gc.replicas() == ["H", "S"]), gc.replicas()
        t0 = time.monotonic()
        ids = [_plan(gc, small_scene, deadline_s=2.0).replica_id for _ in range(3)]
        took = time.monotonic() - t0
    assert ids == ["S", "S", "S"]
    assert 0.9 < took < 2.5  # one attempt waited half the deadline on H, then H was benched


def test_unavailable_replica_is_skipped(replicas, small_scene):
    good, closing = replicas("S"), replicas("U", "unavailable")
    with GraspClient(_url(good, closing), timeout_s=5) as gc:
        assert wait_for(lambda: gc.replicas() == ["S", "U"])
        assert [_plan(gc, small_scene).replica_id for _ in range(4)] == ["S"] * 4


def test_only_a_hung_replica_gives_timeout_within_the_deadline(replicas, small_scene):
    hung = replicas("H", "hang")
    with GraspClient(_url(hung), timeout_s=5) as gc:
        assert wait_for(lambda: gc.replicas() == ["H"])
        t0 = time.monotonic()
        with pytest.raises(Timeout):
            _plan(gc, small_scene, deadline_s=0.6)
        took = time.monotonic() - t0
    assert 0.5 < took < 1.5


def test_nothing_listening_is_a_connection_error(small_scene):
    with GraspClient(f"zenoh://tcp/127.0.0.1:{free_port()}", timeout_s=5) as gc:
        t0 = time.monotonic()
        with pytest.raises(ConnectionError_, match="grasp-service"):
            _plan(gc, small_scene)
        assert time.monotonic() - t0 < 3.0  # the connect grace, not the whole deadline


def test_client_mode_to_nothing_fails_at_construction():
    with pytest.raises(ConnectionError_):
        GraspClient(f"zenoh://tcp/127.0.0.1:{free_port()}?mode=client")


def test_async_client_over_zenoh(replicas, small_scene):
    a, b = replicas("A"), replicas("B")

    async def main():
        async with AsyncGraspClient(_url(a, b), timeout_s=5) as gc:
            assert wait_for(lambda: len(gc.replicas()) == 2)
            s = small_scene
            rs = await asyncio.gather(*[gc.plan(s.rgb, s.depth_m, s.intrinsics, request_id=f"r{i}") for i in range(6)])
            return rs

    rs = asyncio.run(main())
    assert [r.request_id for r in rs] == [f"r{i}" for i in range(6)]
    assert {r.replica_id for r in rs} == {"A", "B"}


def test_validation_happens_before_sending(small_scene):
    with GraspClient(f"zenoh://tcp/127.0.0.1:{free_port()}", timeout_s=5) as gc:
        t0 = time.monotonic()
        with pytest.raises(InvalidRequest) as e:
            gc.plan(small_scene.rgb, small_scene.depth_m[:-1], small_scene.intrinsics)
        assert e.value.field == "depth_m" and "intrinsics" in e.value.message
        assert time.monotonic() - t0 < 0.5  # no network wait: rejected locally


# ------------------------------------------------------------ opt-in zenoh shared memory (unstable zenoh.shm)
def test_shm_option_from_url_and_keyword(replicas):
    a = replicas("A")
    with GraspClient(_url(a) + "?shm=1", timeout_s=5) as gc:
        assert gc._t.shm is not None
    with GraspClient(_url(a), timeout_s=5, zenoh_shm=True) as gc:
        assert gc._t.shm is not None
    with GraspClient(_url(a), timeout_s=5) as gc:
        assert gc._t.shm is None
    with pytest.raises(InvalidRequest) as e:
        GraspClient(_url(a) + "?shm=yes")
    assert e.value.field == "url" and "shm must be 0 or 1" in str(e.value)


def test_shm_payload_gives_the_same_answer(replicas, small_scene):
    a = replicas("A")
    with GraspClient(_url(a), timeout_s=5) as plain, GraspClient(_url(a), timeout_s=5, zenoh_shm=True) as fast:
        fast._t.shm.min_bytes = 0  # the 64x48 frame is below the default threshold
        r_plain = _plan(plain, small_scene, request_id="same")
        r_fast = _plan(fast, small_scene, request_id="same")
        assert fast._t.shm.used == 1 and fast._t.shm.fallbacks == 0, fast._t.shm.reason
    assert r_fast == r_plain


def test_shm_falls_back_to_the_plain_payload(replicas, small_scene):
    from fuzzygrasp.client._zenoh import ShmWriter

    a = replicas("A")
    with GraspClient(_url(a), timeout_s=5, zenoh_shm=True) as gc:
        # a pool that /dev/shm cannot hold: the writer refuses to create it and every request goes plain
        gc._t.shm = ShmWriter(gc._t._zenoh, pool_bytes=1 << 50, min_bytes=0)
        r1 = _plan(gc, small_scene, request_id="fb")
        r2 = _plan(gc, small_scene, request_id="fb")
        assert gc._t.shm.disabled and "free" in gc._t.shm.reason
        assert gc._t.shm.used == 0 and gc._t.shm.fallbacks == 2
        # a body larger than the pool: plain payload for that request, no error
        gc._t.shm = ShmWriter(gc._t._zenoh, pool_bytes=4096, min_bytes=0)
        r3 = _plan(gc, small_scene, request_id="fb")
        assert gc._t.shm.used == 0 and gc._t.shm.fallbacks == 1
    assert r1 == r2 == r3 and r1.request_id == "fb"


def test_shm_url_option_parsing():
    from fuzzygrasp.client._client import _parse_url

    assert _parse_url("zenoh://tcp/127.0.0.1:7447?shm=1")[1]["shm"] is True
    assert _parse_url("zenoh://tcp/127.0.0.1:7447?shm=0&mode=client")[1]["shm"] is False
    assert "shm" not in _parse_url("zenoh")[1]
    o = _parse_url("zenoh://tcp/127.0.0.1:7447?direct=0&shm_ref=0")[1]
    assert o["direct"] is False and o["shm_ref"] is False and "direct" not in _parse_url("zenoh")[1]
    with pytest.raises(InvalidRequest, match="direct must be 0 or 1"):
        _parse_url("zenoh://tcp/127.0.0.1:7447?direct=yes")
