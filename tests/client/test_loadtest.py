"""The load tool: bounded runs against stand-in zenoh replicas, loopback policy, .npz frames;
``--stream`` against a real service (the stand-ins plan no streams)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fuzzygrasp.client.loadtest import is_loopback, load_frames, main, run_load, run_stream
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess
from tests.client.helpers import REPO


def test_bounded_by_requests_and_spreads_over_replicas(replicas, tmp_path):
    a, b = replicas("A"), replicas("B")
    out = tmp_path / "r.json"
    rc = main(
        [
            "--transport",
            "zenoh",
            "--clients",
            "2",
            "--requests",
            "20",
            "--size",
            "64x48",
            "--service",
            f"{a.endpoint},{b.endpoint}",
            "--json",
            str(out),
            "--quiet",
            "--warmup",
            "2",
        ]
    )
    assert rc == 0
    r = json.loads(out.read_text())
    for k in ("transport", "requests", "errors", "throughput_rps", "latency_ms", "plan_ms_p50"):
        assert k in r
    assert r["transport"] == "zenoh" and r["requests"] == 20 and r["errors"] == 0
    assert set(r["latency_ms"]) >= {"p50", "p95", "p99"} and r["latency_ms"]["p50"] > 0
    assert r["plan_ms_p50"] == 1.25  # the stand-in's timings_ms["plan"]
    assert r["replicas"].keys() == {"A", "B"} and sum(r["replicas"].values()) == 20


def test_bounded_by_duration(replicas):
    a = replicas("A")
    r = run_load("zenoh", clients=1, duration_s=0.5, frames="synthetic", size=(64, 48), service=a.endpoint)
    assert 0.4 < r["duration_s"] < 1.5 and r["requests"] > 0 and r["errors"] == 0


def test_errors_are_counted_by_kind(replicas):
    u = replicas("U", "unavailable")
    r = run_load("zenoh", requests=3, size=(64, 48), service=u.endpoint, deadline_s=0.5, warmup=0)
    assert r["requests"] == 3 and r["ok"] == 0 and r["errors"] == 3
    assert set(r["errors_by_kind"]) <= {"PlanningError:unavailable", "Timeout", "ConnectionError_"}


@pytest.mark.parametrize(
    "host,ok",
    [
        ("127.0.0.1", True),
        ("127.3.4.5", True),
        ("localhost", True),
        ("::1", True),
        ("[::1]", True),
        ("10.0.0.1", False),
        ("example.com", False),
        ("0.0.0.0", False),
    ],
)
def test_is_loopback(host, ok):
    assert is_loopback(host) is ok


def test_refuses_remote_addresses():
    with pytest.raises(SystemExit, match="allow-remote"):
        run_load("http", requests=1, service="http://10.1.2.3:8000")
    with pytest.raises(SystemExit, match="allow-remote"):
        run_load("zenoh", requests=1, service="tcp/127.0.0.1:7447,tcp/192.168.1.5:7447")
    with pytest.raises(SystemExit, match="--duration"):
        run_load("zenoh", duration_s=1e9)


def test_npz_frames(tmp_path):
    s = synthetic_scene(64, 48, fx=200.0, fy=200.0)
    i = s.intrinsics
    np.savez(tmp_path / "f1.npz", rgb=s.rgb, depth_m=s.depth_m, fx=i.fx, fy=i.fy, cx=i.cx, cy=i.cy, mask=s.mask)
    reqs = load_frames(str(tmp_path))
    assert len(reqs) == 1 and reqs[0].mask is not None and reqs[0].intrinsics == i
    np.savez(tmp_path / "f2.npz", rgb=s.rgb, fx=1.0)
    with pytest.raises(SystemExit, match="depth_m"):
        load_frames(str(tmp_path))
    with pytest.raises(SystemExit, match="neither"):
        load_frames(str(tmp_path / "nope"))


def test_synthetic_frames_are_valid_640x480():
    reqs = load_frames("synthetic")
    assert len(reqs) == 4 and all(r.background_rgb is not None for r in reqs)
    assert (reqs[0].intrinsics.width, reqs[0].intrinsics.height) == (640, 480)


def test_cli_help_runs():
    out = subprocess.run(
        [sys.executable, "-m", "fuzzygrasp.client.loadtest", "--help"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and "--transport" in out.stdout and "--allow-remote" in out.stdout


STREAM_KEYS = {"rate_hz_sent", "rate_hz_planned", "frames_sent", "frames_planned", "dropped", "errors", "latency_ms"}


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_stream_mode_reports_rates_drops_and_latency(tmp_path):
    out = tmp_path / "stream.json"
    with ServiceProcess(workers=1, http=False) as svc:
        rc = main(
            [
                "--stream",
                "--rate",
                "20",
                "--duration",
                "1.5",
                "--size",
                "64x48",
                "--service",
                svc.zenoh_endpoint,
                "--json",
                str(out),
                "--quiet",
            ]
        )
        r2 = run_stream(rate_hz=200, duration_s=0.5, size=(160, 120), service=svc.zenoh_endpoint, camera="fast")
    assert rc == 0
    r = json.loads(out.read_text())
    assert STREAM_KEYS <= set(r) and set(r["latency_ms"]) >= {"p50", "p99"}
    assert r["frame_size"] == [64, 48] and r["background"] is True and r["errors"] == 0
    assert 20 <= r["frames_sent"] <= 31 and 10 < r["rate_hz_sent"] <= 21
    assert 0 < r["frames_planned"] <= r["frames_sent"]
    assert r["dropped"] == r["frames_sent"] - r["frames_planned"] - r["errors"]
    assert 0 < r["latency_ms"]["p50"] <= r["latency_ms"]["p99"] < 1000
    assert r["replicas"] == {svc.replica_id: r["frames_planned"]}
    # every frame the service did not plan is either reported by a later result or one of the tail's
    for rep in (r, r2):
        assert rep["dropped_reported"] <= rep["dropped"]
    assert r2["camera"] == "fast" and r2["frames_planned"] > 0 and r2["errors"] == 0


def test_stream_mode_refuses_bad_arguments():
    with pytest.raises(SystemExit):
        run_stream(service="tcp/10.1.2.3:7447")
    with pytest.raises(SystemExit):
        run_stream(rate_hz=0)
    with pytest.raises(SystemExit):
        main(["--stream", "--transport", "http"])
