"""The benchmark runs and reports the documented JSON (tiny run counts: this checks the tool, not the speed)."""

import json

from fuzzygrasp.service.tools.bench import main, run_bench


def test_run_bench_structure():
    rep = run_bench(runs=3, sk_runs=2, fit_samples=3, with_normals=False)
    names = [c["name"] for c in rep["cases"]]
    assert names == ["bar", "T", "ring"]
    for c in rep["cases"]:
        for key in ("name", "K", "plan_ms_p50", "plan_ms_p90", "stages_ms", "em_iters", "fuzzy_iters", "sklearn_ratio"):
            assert key in c
        assert c["plan_ms_p50"] > 0 and c["plan_ms_p90"] >= c["plan_ms_p50"]
        assert set(c["stages_ms"]) == {"segment", "fit", "rectangles", "quality", "pose", "total"}
        assert c["sklearn_ratio"] > 0  # the ratio itself is a benchmark figure, not a test
    assert rep["cases"][0]["K"] == 1 and rep["cases"][1]["K"] == 2


def test_main_writes_json(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["--json", str(out), "--runs", "2", "--sklearn-runs", "1", "--no-normals"]) == 0
    rep = json.loads(out.read_text())
    assert len(rep["cases"]) == 3
    assert "plan p50" in capsys.readouterr().out
