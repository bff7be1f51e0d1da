"""The benchmark runs and reports the documented JSON (tiny run counts: this checks the tool, not the speed)."""

import json
from pathlib import Path

import pytest

from fuzzygrasp.service.tools.bench import DEFAULT_DATA_DIR, main, run_bench

HAVE_CORNELL = (DEFAULT_DATA_DIR / "cornell").is_dir()


def _peer_available() -> bool:
    try:
        import onnxruntime  # noqa: F401

        from fuzzygrasp.simulator.peers.grconvnet import model_path

        model_path()
    except Exception:
        return False
    return True


def test_run_bench_structure():
    rep = run_bench(runs=3, sk_runs=2, fit_samples=3, with_normals=False, single_runs=0, peer_every=0)
    names = [c["name"] for c in rep["cases"]]
    assert names == ["bar", "T", "ring"]
    for c in rep["cases"]:
        for key in ("name", "K", "plan_ms_p50", "plan_ms_p90", "stages_ms", "em_iters", "fuzzy_iters", "sklearn_ratio"):
            assert key in c
        assert c["plan_ms_p50"] > 0 and c["plan_ms_p90"] >= c["plan_ms_p50"]
        assert set(c["stages_ms"]) == {"segment", "fit", "rectangles", "quality", "pose", "total"}
        assert c["sklearn_ratio"] > 0  # the ratio itself is a benchmark figure, not a test
        assert "peer_ratio" not in c
    assert rep["cases"][0]["K"] == 1 and rep["cases"][1]["K"] == 1  # the T's handle fits between its contacts
    assert rep["single_frame_cases"] == [] and set(rep["single_frame_skipped"]) == {"cornell", "sim"}
    assert "skipped" in rep["peer"]


@pytest.mark.skipif(not HAVE_CORNELL, reason="needs ../shared/data/cornell")
def test_single_frame_cases_and_the_peer_in_the_same_run():
    rep = run_bench(
        runs=2,
        sk_runs=1,
        fit_samples=2,
        with_normals=False,
        single_runs=4,
        cornell_limit=2,
        sim_objects=1,
        peer_every=2,
    )
    single = {c["name"]: c for c in rep["single_frame_cases"]}
    assert single["cornell"]["frames"] == 2 and single["cornell"]["runs"] == 4
    assert set(single["cornell"]["stages_ms"]) == {"segment", "fit", "rectangles", "quality", "pose", "total"}
    if "sim" in rep["single_frame_skipped"]:  # no GL backend here: said why
        assert rep["single_frame_skipped"]["sim"]
    else:
        assert single["sim"]["frames"] == 1
    if not _peer_available():
        assert rep["peer"]["skipped"]
        return
    assert rep["peer"]["model"].endswith(".onnx") and rep["peer"]["threads"] == 1
    assert rep["peer"]["runs"] == sum(c.get("peer_forward_runs", 0) for c in rep["cases"] + rep["single_frame_cases"])
    for c in rep["cases"] + rep["single_frame_cases"]:
        assert c["peer_forward_runs"] == c.get("runs", 2) // 2
        assert c["peer_ratio"] == pytest.approx(c["peer_forward_ms_p50"] / c["plan_ms_p50"])
        assert c["peer_cpu_ratio"] > 0


def test_missing_data_skips_the_cornell_case(tmp_path: Path):
    rep = run_bench(
        runs=1, sk_runs=0, fit_samples=2, with_normals=False, data_dir=tmp_path, sim_objects=0, peer_every=0
    )
    assert rep["single_frame_cases"] == []
    assert "cornell" in rep["single_frame_skipped"] and rep["single_frame_skipped"]["sim"] == "--sim 0"


def test_main_writes_json(tmp_path, capsys):
    out = tmp_path / "b.json"
    args = ["--json", str(out), "--runs", "2", "--sklearn-runs", "1", "--no-normals", "--sim", "0"]
    assert main(args + ["--single-runs", "2", "--cornell-frames", "1", "--peer-every", "0"]) == 0
    rep = json.loads(out.read_text())
    assert len(rep["cases"]) == 3
    text = capsys.readouterr().out
    assert "plan p50" in text and "peer: skipped" in text
    timed = [line for line in text.splitlines() if line.startswith("cornell ") and "skipped" not in line]
    assert len(timed) == int(HAVE_CORNELL)


def test_main_refuses_negative_counts(capsys):
    with pytest.raises(SystemExit):
        main(["--json", "x.json", "--sim", "-1"])
    assert "--sim must be >= 0" in capsys.readouterr().err
