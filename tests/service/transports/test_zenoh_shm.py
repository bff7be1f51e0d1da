"""The SDK's opt-in zenoh shared-memory payload against a real replica: same answers, clean fallback.

A real ``grasp-service`` subprocess (real planner, one worker) on loopback;
the requests are a 160x120 synthetic frame with background (~270 kB, above
the writer's 64 KiB threshold so the SHM path is really taken). These go to
the replica key (``direct`` off): towards a worker's own key the SDK sends a
shared-memory reference instead (tests/service/test_zenoh_direct.py).
"""

from __future__ import annotations

import dataclasses

import pytest

from fuzzygrasp.client import GraspClient
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess


def _plan(gc, s, rid):
    return gc.plan(
        s.rgb,
        s.depth_m,
        s.intrinsics,
        background_rgb=s.background_rgb,
        background_depth_m=s.background_depth_m,
        request_id=rid,
    )


def _comparable(resp):
    return dataclasses.replace(resp, timings_ms={})


@pytest.fixture(scope="module")
def service():
    with ServiceProcess(workers=1, http=False) as svc:
        yield svc


def test_shm_and_plain_give_identical_plans(service):
    s = synthetic_scene(160, 120)
    url = f"zenoh://{service.zenoh_endpoint}"
    with GraspClient(url, timeout_s=10) as plain, GraspClient(url, timeout_s=10, zenoh_shm=True) as fast:
        fast._t.direct = False  # the replica key: zenoh SHM (worker keys take a reference, test_zenoh_direct)
        shm_before = fast._t.shm.used
        for i in range(3):
            a, b = _plan(plain, s, f"r{i}"), _plan(fast, s, f"r{i}")
            assert _comparable(a) == _comparable(b)
            assert a.grasps and a.request_id == f"r{i}"
        assert fast._t.shm.used - shm_before == 3, fast._t.shm.reason
        assert fast._t.shm.fallbacks == 0


def test_shm_fallback_is_invisible_to_the_caller(service):
    from fuzzygrasp.client._zenoh import ShmWriter

    s = synthetic_scene(160, 120)
    url = f"zenoh://{service.zenoh_endpoint}?shm=1"
    with GraspClient(url, timeout_s=10) as gc:
        gc._t.direct = False
        ref = _plan(gc, s, "x")
        assert gc._t.shm.used == 1
        gc._t.shm = ShmWriter(gc._t._zenoh, pool_bytes=64 * 1024)  # smaller than the request
        small = _plan(gc, s, "x")
        assert gc._t.shm.used == 0 and gc._t.shm.fallbacks == 1
    assert _comparable(small) == _comparable(ref)


def test_async_client_with_shm(service):
    import asyncio

    from fuzzygrasp.client import AsyncGraspClient

    s = synthetic_scene(160, 120)
    url = f"zenoh://{service.zenoh_endpoint}"

    async def go():
        async with AsyncGraspClient(url, timeout_s=10, zenoh_shm=True) as fast:
            fast._t.direct = False
            rs = await asyncio.gather(
                *(
                    fast.plan(
                        s.rgb,
                        s.depth_m,
                        s.intrinsics,
                        background_rgb=s.background_rgb,
                        background_depth_m=s.background_depth_m,
                        request_id=f"a{i}",
                    )
                    for i in range(3)
                )
            )
            return rs, fast._t.shm.used

    rs, used = asyncio.run(go())
    with GraspClient(url, timeout_s=10) as plain:
        ref = _plan(plain, s, "a0")
    assert used == 3
    assert [r.request_id for r in rs] == ["a0", "a1", "a2"]
    assert _comparable(rs[0]) == _comparable(ref)
    assert all(_comparable(dataclasses.replace(r, request_id="a0")) == _comparable(ref) for r in rs)
