"""The transport bench runs end to end (tiny counts) and reports every path it promises, for both payloads."""

from __future__ import annotations

import math

import pytest

from fuzzygrasp.service.tools.transport_bench import measure_latency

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
    for name in ("kinect", "background"):
        assert set(out["sdk_paths"][name]) == {"reference", "zenoh_shm", "bytes"}
        assert all(r["rtt_ms_p50"] > r["plan_ms_p50"] > 0 for r in out["sdk_paths"][name].values())
    assert "http_json" in out and out["zenoh"] == out["payloads"]["kinect"]["zenoh"]  # first payload on top
