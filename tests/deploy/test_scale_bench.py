"""``python -m deploy.scale_bench`` end to end, short: one command, 1 and 2 replicas, a table."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_scale_bench_runs_counts_and_reports_ratios(tmp_path: Path) -> None:
    out = tmp_path / "scale.json"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "fuzzygrasp.deploy.scale_bench",
            "--duration",
            "1.5",
            "--counts",
            "1,2",
            "--size",
            "160x120",
            "--json",
            str(out),
            "--quiet",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=170,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "| replicas |" in r.stdout and "ratio to 1" in r.stdout
    res = json.loads(out.read_text())
    rows = res["rows"]
    assert [row["replicas"] for row in rows] == [1, 2]
    assert rows[0]["ratio_to_1"] == 1.0
    for row in rows:
        assert row["errors"] == 0, row["errors_by_kind"]
        assert row["throughput_rps"] > 0 and row["p50_ms"] <= row["p99_ms"]
        assert len(row["answers_by_replica"]) == row["replicas"]  # every replica took part
    assert res["request_bytes"] > 160 * 120 * 3


def test_scale_bench_rejects_bad_flags() -> None:
    for args in (["--duration", "0"], ["--counts", "0,1"], ["--size", "10"], ["--counts", "1,99"]):
        r = subprocess.run(
            [sys.executable, "-m", "fuzzygrasp.deploy.scale_bench", *args],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert r.returncode == 2, (args, r.stderr)
        assert "--" in r.stderr
