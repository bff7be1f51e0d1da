"""Two replicas on loopback under load; one is killed (SIGKILL) mid-run.

Every request must be answered or fail explicitly within its deadline --
none lost, none hanging -- and the client must keep going on the survivor.
"""

from __future__ import annotations

import threading
import time

import pytest

from fuzzygrasp.client import GraspClient, GraspError
from fuzzygrasp.client.loadtest import run_load
from fuzzygrasp.client.schema import Image, PlanRequest
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess

pytestmark = [pytest.mark.slow, pytest.mark.timeout(240)]

DEADLINE_S = 3.0


def _request(i: int) -> PlanRequest:
    s = synthetic_scene(160, 120, box_angle_rad=0.05 * (i % 20))
    return PlanRequest(
        f"kill-{i}",
        Image.from_array(s.rgb),
        Image.from_array(s.depth_m),
        s.intrinsics,
        background_rgb=Image.from_array(s.background_rgb),
        background_depth=Image.from_array(s.background_depth_m),
    )


@pytest.fixture()
def replicas():
    a = ServiceProcess(workers=1, http=False, replica_id="rep-a").start()
    try:
        b = ServiceProcess(workers=1, http=False, replica_id="rep-b", zenoh_connect=[a.zenoh_endpoint]).start()
    except Exception:
        a.kill()
        raise
    yield a, b
    a.kill()
    b.kill()


def test_load_tool_spreads_over_two_replicas(replicas):
    a, b = replicas
    rep = run_load(
        "zenoh",
        clients=2,
        requests=40,
        service=f"{a.zenoh_endpoint},{b.zenoh_endpoint}",
        deadline_s=DEADLINE_S,
        size=(160, 120),
        max_duration_s=60,
        warmup=4,
    )
    assert rep["ok"] == rep["requests"] == 40, rep
    assert rep["errors"] == 0 and rep["deadline_overruns"] == 0, rep
    assert set(rep["replicas"]) == {"rep-a", "rep-b"}, rep["replicas"]


def test_kill_one_replica_mid_run(replicas):
    a, b = replicas
    url = f"zenoh://{a.zenoh_endpoint},{b.zenoh_endpoint}"
    reqs = [_request(i) for i in range(20)]
    records: list[tuple[float, float, str, str]] = []  # (start, end, outcome, replica_or_error)
    lock = threading.Lock()
    stop_at = time.monotonic() + 9.0

    with GraspClient(url, timeout_s=DEADLINE_S) as warm:  # discovery of both replicas
        end = time.monotonic() + 10
        while len(warm.replicas()) < 2 and time.monotonic() < end:
            warm.plan_request(reqs[0])
            time.sleep(0.1)
        assert len(warm.replicas()) == 2, warm.replicas()

    def client_loop(w: int) -> None:
        with GraspClient(url, timeout_s=DEADLINE_S) as gc:
            i = 0
            while time.monotonic() < stop_at:
                req = reqs[(w * 7 + i) % len(reqs)]
                t = time.monotonic()
                try:
                    resp = gc.plan_request(req, deadline_s=DEADLINE_S)
                    rec = (t, time.monotonic(), "ok", resp.replica_id)
                except GraspError as e:
                    rec = (t, time.monotonic(), "error", type(e).__name__)
                with lock:
                    records.append(rec)
                i += 1

    threads = [threading.Thread(target=client_loop, args=(w,), daemon=True) for w in range(3)]
    for t in threads:
        t.start()
    time.sleep(3.0)
    t_kill = time.monotonic()
    a.kill()
    for t in threads:
        t.join(DEADLINE_S + 15)
    assert not any(t.is_alive() for t in threads), "a client call hung past its deadline"

    assert records, "no request completed"
    durations = [e - s for s, e, _, _ in records]
    assert max(durations) <= DEADLINE_S + 0.5, f"a call took {max(durations):.2f} s (deadline {DEADLINE_S} s)"
    before = [r for r in records if r[1] < t_kill]
    after = [r for r in records if r[0] > t_kill + 0.5]
    assert {r[3] for r in before if r[2] == "ok"} == {"rep-a", "rep-b"}, "load was not spread before the kill"
    assert len(after) >= 10, f"only {len(after)} requests after the kill"
    assert all(r[2] == "ok" and r[3] == "rep-b" for r in after), [r for r in after if r[2] != "ok" or r[3] != "rep-b"][
        :5
    ]
    errors = [r for r in records if r[2] == "error"]
    # Only calls in flight at the kill may fail, and they must fail explicitly (a GraspError), not hang.
    assert len(errors) <= len(threads), errors
    print(
        f"kill test: {len(records)} calls, {len(before)} before the kill, {len(after)} after, {len(errors)} explicit errors"
    )
