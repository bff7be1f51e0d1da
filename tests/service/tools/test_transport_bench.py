"""The transport bench runs end to end (tiny counts) and reports every path it promises, for both payloads."""

from __future__ import annotations

import math

import pytest

from fuzzygrasp.service.tools.transport_bench import (
    BARE,
    CLIENT_STEPS,
    HTTP_BARE,
    HTTP_PARTS,
    _alternating,
    _http_split,
    measure_latency,
    summary,
)

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]


def test_latency_bench_reports_every_path_for_both_payloads():
    out = measure_latency(1, payloads=("kinect", "background"))
    assert out["bytes_binary"] == 1536384 and out["payloads"]["background"]["bytes_binary"] == 4301376
    for name, d in out["payloads"].items():
        for path in ("zenoh", "zenoh_shm", "zenoh_direct", "zenoh_direct_shm", "zenoh_direct_shmref", "http_binary"):
            r = d[path]
            assert r["n"] == 1 and r["rtt_ms_p50"] > r["plan_ms_p50"] > 0, (name, path, r)
            assert math.isclose(r["overhead_ms_p50"], r["rtt_ms_p50"] - r["plan_ms_p50"], rel_tol=1e-6)
            assert r["decode_ms_p50"] > 0 and "loadavg_1m" in r
        assert d["zenoh_direct_shmref"]["shm_ref_used"] >= 4
        assert d["sdk"]["rtt_ms_p50"] > d["sdk"]["plan_ms_p50"] > 0 and d["sdk"]["worker_calls"] >= 4
        echo = d["bare_echo"]  # the reference: a plain zenoh query/reply of the same bytes, nothing planned
        assert echo["n"] == 1 and echo["plan_ms_p50"] == 0 and echo["overhead_ms_p50"] == echo["rtt_ms_p50"] > 0
        ratios = d["ratio_to_bare_echo"]
        assert BARE not in ratios and ratios["zenoh"] == pytest.approx(
            d["zenoh"]["overhead_ms_p50"] / echo["rtt_ms_p50"]
        )
    for name in ("kinect", "background"):
        paths = out["sdk_paths"][name]
        calls = ("reference", "zenoh_shm", "bytes")
        assert set(paths) == {BARE, *calls, *CLIENT_STEPS}
        assert all(paths[k]["rtt_ms_p50"] > paths[k]["plan_ms_p50"] > 0 for k in calls)
        for k in CLIENT_STEPS:  # the SDK's own steps, timed alone: nothing planned, all of it overhead
            assert paths[k]["plan_ms_p50"] == 0 and paths[k]["overhead_ms_p50"] == paths[k]["rtt_ms_p50"] > 0
        ratios = out["sdk_ratio_to_bare_echo"][name]
        assert set(ratios) == set(calls) and all(v > 0 for v in ratios.values())
        d = out["payloads"][name]
        floor = d[HTTP_BARE]  # the HTTP reference: a bare uvicorn echo of the same body
        assert floor["n"] == 1 and floor["plan_ms_p50"] == 0 and floor["rtt_ms_p50"] > 0
        assert d["http_ratio_to_echo"] == pytest.approx(d["http_binary"]["overhead_ms_p50"] / floor["rtt_ms_p50"])
        hb = d["http_binary"]  # where HTTP's overhead went, from the service's Server-Timing
        assert all(hb[f"{k}_ms_p50"] == hb[f"{k}_ms_p50"] for k in HTTP_PARTS), hb  # present, not NaN
        assert hb["http_body_read_ms_p50"] > 0 and hb["http_outside_route_ms_p50"] > 0
        assert hb["http_body_read_ms_p50"] + hb["http_outside_route_ms_p50"] < hb["overhead_ms_p50"]
    assert "http_json" in out and out["zenoh"] == out["payloads"]["kinect"]["zenoh"]  # first payload on top
    lines = summary(out)  # what grasp-transport-bench prints beside the JSON
    assert len(lines) == 2 and lines[0].startswith("kinect: SDK zenoh overhead p50 reference ")
    assert "bare zenoh query/reply" in lines[1] and "http_binary overhead" in lines[1]
    assert "body_read " in lines[1] and "outside_route " in lines[1] and "bare uvicorn echo " in lines[1]
    assert "SDK steps client_encode " not in lines[1] and "SDK steps encode " in lines[1]


def test_alternating_rotates_the_order_and_counts_nothing_planned_as_overhead():
    """Round i starts with call i mod k, so no call always follows the same one; the echoes plan nothing."""
    seen: list[str] = []

    def call(name: str):
        return lambda: seen.append(name)

    res = _alternating({BARE: call("a"), HTTP_BARE: call("b"), CLIENT_STEPS[0]: call("c")}, 3)
    assert seen == list("abcbcacababcbcacab")  # 3 warm-up rounds, then 3 timed
    for r in res.values():
        assert r["n"] == 3 and r["plan_ms_p50"] == 0 and r["overhead_ms_p50"] == r["rtt_ms_p50"] > 0


def test_http_split_from_server_timing():
    """The route's read and total against the worker's own timings; nothing when the header says nothing."""
    tm = {"queue": 0.1, "decode": 1.0, "plan": 5.0, "encode": 0.5}
    got = _http_split(12.0, tm, "read;dur=2.000, total;dur=9.500, decode;dur=1.000")
    assert got == pytest.approx({"http_body_read": 2.0, "http_to_worker": 1.0, "http_outside_route": 2.5})
    assert _http_split(12.0, tm, None) == {}
    assert _http_split(12.0, tm, "read;dur=2.0") == {}  # no total
    assert _http_split(12.0, tm, "read;dur=x, total;dur=9.5") == {}  # unreadable read
