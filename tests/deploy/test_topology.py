"""The scale-out topology on loopback: a router, replicas in client mode, SDK clients.

Real processes (``python -m deploy.router``, ``python -m service``), real zenoh sessions; every
test is bounded in calls and time, and the Topology context manager kills every process it
started, also on failure.
"""

from __future__ import annotations

import time

import pytest

from fuzzygrasp.client import GraspClient, GraspError
from fuzzygrasp.client.loadtest import run_load
from fuzzygrasp.deploy.topology import Topology, start_router

from .conftest import FRAME_H, FRAME_W, make_request
from .loadgen import Load

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]


def test_load_spreads_across_three_replicas() -> None:
    with Topology(3) as t:
        report = run_load(
            "zenoh",
            clients=3,
            requests=120,
            service=t.client_url,
            size=(FRAME_W, FRAME_H),
            deadline_s=3.0,
            warmup=3,
            max_duration_s=60,
            quiet=True,
        )
    assert report["errors"] == 0, report["errors_by_kind"]
    by = report["replicas"]
    assert set(by) == {"r1", "r2", "r3"}, by
    total = sum(by.values())
    assert total >= 120
    for rid, n in by.items():
        # a fair share is 1/3; allow scheduling noise but not a starved replica
        assert n / total >= 0.25, f"{rid} answered {n}/{total}: {by}"


@pytest.mark.parametrize("how", ["sigkill", "sigterm"])
def test_killing_a_replica_mid_load_loses_no_request(how: str) -> None:
    """SIGKILL is a crash; SIGTERM is a rolling update (the replica withdraws, drains, exits)."""
    deadline_s = 3.0
    with Topology(3) as t, Load(t.client_url, clients=3, deadline_s=deadline_s) as load:
        load.wait_for(30, timeout_s=30)
        assert len(load.answered_by()) == 3, load.answered_by()
        if how == "sigkill":
            t.replicas["r2"].kill()
        else:
            assert t.replicas["r2"].stop(grace_s=10) == 0  # graceful: exits 0 within its grace
        killed_at = time.monotonic()
        time.sleep(3.0)
        load.stop()
    assert not load.unexpected, load.unexpected
    calls = load.calls
    assert len(calls) >= 90
    for c in calls:
        # every call ended: answered, or failed explicitly, within its deadline (+ scheduling slack)
        assert c.elapsed_s <= deadline_s + 0.5, c
        assert (c.replica_id is None) != (c.error is None), c
    failed = [c for c in calls if c.error]
    assert not failed, f"{len(failed)} of {len(calls)} calls failed: {failed[:3]}"
    after = load.answered_by(since_s=killed_at + 0.5)
    print(f"{how}: {len(calls)} calls, 0 failed, max {max(c.elapsed_s for c in calls):.3f} s, after the kill {after}")
    assert set(after) == {"r1", "r3"}, after
    assert sum(after.values()) >= 40


def test_router_restart_clients_and_replicas_serve_again_within_2s() -> None:
    with Topology(3) as t, GraspClient(t.client_url, timeout_s=2.0) as client:
        req = make_request(deadline_s=2.0)
        seen = {client.plan_request(req).replica_id for _ in range(9)}
        assert seen == {"r1", "r2", "r3"}
        assert t.router is not None
        t.router.kill()
        time.sleep(1.0)
        with pytest.raises(GraspError):  # no router: an explicit failure, not a hang
            client.plan_request(make_request(deadline_s=0.5))
        t.router, _ = start_router(t.router_port)
        back_at = time.monotonic()
        served: dict[str, float] = {}
        while len(served) < 3 and time.monotonic() - back_at < 10:
            try:
                rid = client.plan_request(make_request(deadline_s=0.5)).replica_id
                served.setdefault(rid, time.monotonic() - back_at)
            except GraspError:
                time.sleep(0.02)
        # all three replicas answered again through the new router, each within 2 s of its return
        print(f"router restart: first answer per replica after the router's return (s): {served}")
        assert set(served) == {"r1", "r2", "r3"}, served
        assert max(served.values()) <= 2.0, served


def test_replica_started_after_load_began_is_discovered_and_used() -> None:
    with Topology(2) as t, Load(t.client_url, clients=3, deadline_s=3.0) as load:
        load.wait_for(20, timeout_s=30)
        assert set(load.answered_by()) == {"r1", "r2"}
        t.add_replica("r3")
        ready_at = time.monotonic()
        time.sleep(3.0)
        load.stop()
    assert not load.unexpected, load.unexpected
    assert not [c for c in load.calls if c.error]
    after = load.answered_by(since_s=ready_at + 1.0)
    print(f"late replica: answers from 1 s after r3 was ready: {after}")
    assert "r3" in after, after
    assert after["r3"] / sum(after.values()) >= 0.2, after


def test_simulator_plans_through_the_router(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The MuJoCo simulator as one more zenoh client of the router (one trial per built-in object)."""
    import json
    import os
    import subprocess
    import sys

    out = tmp_path / "sim.json"
    with Topology(2) as t:
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "fuzzygrasp.simulator",
                "trials",
                "--transport",
                "zenoh",
                "--service",
                t.client_url,
                "--trials",
                "1",
                "--quiet",
                "--no-standard-compare",
                "--json",
                str(out),
            ],
            capture_output=True,
            text=True,
            timeout=150,
            env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
        )
    assert r.returncode == 0, r.stderr[-3000:]
    log = json.loads(out.read_text())["trial_log"]
    assert len(log) >= 5
    transport_failures = [
        x for x in log if any(w in (x.get("message") or "") for w in ("ConnectionError", "Timeout", "unavailable"))
    ]
    assert not transport_failures, transport_failures[:2]
    assert sum(1 for x in log if x.get("roundtrip_ms") is not None) >= len(log) // 2
