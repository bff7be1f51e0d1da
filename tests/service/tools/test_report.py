"""docs/benchmarks.md is rendered from the benchmarks' JSON, and its hand-written tail survives a rerun."""

from __future__ import annotations

import json

import pytest

from fuzzygrasp.service.tools.report import MARKER, main, render

PLANNER = {
    "runs": 3,
    "one_core": True,
    "cases": [
        {
            "name": "bar",
            "K": 1,
            "K_hist": {"1": 3},
            "plan_ms_p50": 1.5,
            "plan_ms_p90": 1.7,
            "stages_ms": {s: {"p50": 0.1} for s in ("segment", "fit", "rectangles", "quality", "pose", "total")},
            "em_K": 2,
            "em_iters": 15.0,
            "fuzzy_iters": 12.5,
            "sklearn_ratio": 60.0,
        }
    ],
}
EVAL = {"dataset": "cornell", "n": 50, "correct": 45, "accuracy": 0.9, "per_frame": []}
SCALE = {
    "workers_per_replica": 1,
    "clients": 6,
    "frame_size": [640, 480],
    "machine": {"cpus": 2},
    "rows": [
        {
            "replicas": 1,
            "requests": 10,
            "errors": 0,
            "throughput_rps": 5.0,
            "p50_ms": 1.0,
            "p99_ms": 2.0,
            "ratio_to_1": 1.0,
        }
    ],
}
TRANSPORT = {
    "latency": {
        "payloads": {"kinect": {"frame": "640x480", "zenoh": {"overhead_ms_p50": 2.0, "overhead_ms_p90": 3.0}}},
        "sdk_paths": {"kinect": {"reference": {"overhead_ms_p50": 1.0, "overhead_ms_p90": 1.5}}},
    },
    "throughput": {"one": {"throughput_rps": 40.0, "frame": "f"}, "two": {"throughput_rps": 78.0}, "speedup": 1.95},
}


def test_every_kind_renders_with_its_reference(tmp_path):
    files = []
    for name, d in (("bench", PLANNER), ("cornell", EVAL), ("scale", SCALE), ("transport", TRANSPORT)):
        f = tmp_path / f"{name}.json"
        f.write_text(json.dumps(d))
        files.append(f)
    text = render(files)
    assert "| bar | 1 (K=1: 3) | **1.50** |" in text and "60×" in text
    assert "**90.0 %** (45/50)" in text
    assert "| 1 | 10 | 0 | 5.0 |" in text and "640×480" in text
    assert "| `zenoh` | 2.00 / 3.00 |" in text and "**1.95×**" in text
    assert (
        text.index("## Planner") < text.index("## Real frames") < text.index("## Transports") < text.index("## Scale")
    )


def test_the_hand_written_tail_is_kept_and_unknown_files_refused(tmp_path):
    f = tmp_path / "bench.json"
    f.write_text(json.dumps(PLANNER))
    out = tmp_path / "benchmarks.md"
    out.write_text("old generated part\n" + MARKER + "\n## Comparisons\nkept text\n")
    assert main([str(f), "--out", str(out)]) == 0
    text = out.read_text()
    assert "old generated part" not in text and text.endswith("## Comparisons\nkept text\n") and "## Planner" in text
    bad = tmp_path / "x.json"
    bad.write_text("{}")
    assert main([str(bad), "--out", str(out)]) == 2


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__])
