"""Graceful shutdown of a real service process: in-flight requests finish, new ones get ``unavailable``."""

from __future__ import annotations

import threading
import time

import httpx
import pytest

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    Image,
    PlanRequest,
    decode_error,
    decode_response,
    encode_request,
)
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess
from tests.service.e2e_helpers import golden_bytes, zenoh_call, zenoh_session

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]


def _slow_body(i: int) -> bytes:
    # 640x480 without background, and every K up to 4 fitted to 4000 points to a tight tolerance (no
    # rectangle is proper at S(R) > 1): ~0.2 s per plan here, so that all six are in flight together.
    # (The plain frame plans in ~30 ms: the first answer could leave before the last request came.)
    s = synthetic_scene(640, 480, box_angle_rad=0.1 * i)
    params = {
        "n_points": 4000,
        "em_tol": 1e-12,
        "em_max_iters": 2000,
        "k_max": 4,
        "quality_threshold": 1.0,
        "max_objects": 1,
    }
    return encode_request(
        PlanRequest(f"slow-{i}", Image.from_array(s.rgb), Image.from_array(s.depth_m), s.intrinsics, params=params),
        True,
    )


def test_sigterm_drains_in_flight_and_refuses_new():
    bodies = [_slow_body(i) for i in range(6)]
    svc = ServiceProcess(workers=1).start()
    try:
        zs = zenoh_session(svc.zenoh_endpoint)
        time.sleep(0.5)
        assert zenoh_call(zs, "grasp/v1/plan", golden_bytes("bin"), CONTENT_TYPE_BINARY).ok
        results: dict[str, tuple[int, bytes]] = {}
        zres: dict[str, bool] = {}

        def post(i: int) -> None:
            with httpx.Client(timeout=60) as c:
                r = c.post(svc.http_url + "/v1/plan", content=bodies[i], headers={"content-type": CONTENT_TYPE_BINARY})
                results[f"h{i}"] = (r.status_code, r.content)

        def query(i: int) -> None:
            rep = zenoh_call(zs, "grasp/v1/plan", bodies[i], CONTENT_TYPE_BINARY, timeout=60)
            zres[f"z{i}"] = rep.ok

        threads = [threading.Thread(target=post, args=(i,)) for i in range(4)]
        threads += [threading.Thread(target=query, args=(i,)) for i in (4, 5)]
        for t in threads:
            t.start()
        # wait until the service has them all (metrics: in flight == 6), bounded
        end = time.monotonic() + 10
        all_in = False
        with httpx.Client(timeout=5) as c:
            while not all_in and time.monotonic() < end:
                text = c.get(svc.http_url + "/metrics").text
                line = [ln for ln in text.splitlines() if ln.startswith("grasp_in_flight ")]
                all_in = bool(line) and float(line[0].split()[1]) >= 6
                if not all_in:
                    time.sleep(0.005)
            t_term = time.monotonic()
            svc.proc.send_signal(15)
            time.sleep(0.05)
            late = c.post(
                svc.http_url + "/v1/plan", content=golden_bytes("bin"), headers={"content-type": CONTENT_TYPE_BINARY}
            )
        late_z = zenoh_call(
            zs, "grasp/v1/replica/" + svc.replica_id + "/plan", golden_bytes("bin"), CONTENT_TYPE_BINARY, timeout=5
        )
        for t in threads:
            t.join(60)
        code = svc.proc.wait(30)
        shutdown_s = time.monotonic() - t_term
        zs.close()
    finally:
        svc.kill()
    assert all_in, "the six requests were never in flight together: the test would not exercise the drain"
    assert code == 0, "\n".join(svc.stderr)
    assert late.status_code == 503 and decode_error(late.content).code == "unavailable"
    assert not late_z.ok and late_z.error.code == "unavailable"
    assert len(results) == 4 and len(zres) == 2, (results.keys(), zres)
    for name, (status, body) in results.items():
        assert status == 200, (name, body[:200])
        assert decode_response(body, CONTENT_TYPE_BINARY).request_id.startswith("slow-")
    assert all(zres.values()), zres
    assert shutdown_s < 30
    assert any('"stopped"' in ln for ln in svc.stderr) or code == 0
