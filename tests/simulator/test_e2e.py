"""End to end: a real service subprocess, the real client, one full trial over Zenoh and one over HTTP."""

import json

import numpy as np
import pytest

from fuzzygrasp.client.testing import ServiceProcess, ServiceStartError, service_available
from fuzzygrasp.simulator.executor import RETHINK, commanded_tcp, pose_error
from fuzzygrasp.simulator.objects import BUILTIN_DIR
from fuzzygrasp.simulator.trial import TrialConfig, TrialRunner
from fuzzygrasp.simulator.world import make_world

pytestmark = pytest.mark.slow

if not service_available():  # pragma: no cover - only while the service package is missing
    pytest.skip("the service extra is not installed; end-to-end trials skipped", allow_module_level=True)


@pytest.fixture(scope="module")
def service():
    try:
        svc = ServiceProcess(workers=1).start(timeout=90)
    except ServiceStartError as exc:
        pytest.fail(f"python -m service did not start: {exc}")
    yield svc
    rc = svc.stop()
    assert rc == 0, "the service should shut down cleanly on SIGTERM"


@pytest.fixture(scope="module")
def mouse_runner():
    r = TrialRunner(make_world(BUILTIN_DIR / "mouse.xml"), "mouse")
    yield r
    r.close()


@pytest.mark.parametrize("transport", ["zenoh", "http"])
def test_full_trial_against_real_service(service, mouse_runner, transport):
    from fuzzygrasp.client import GraspClient

    url = service.zenoh_url if transport == "zenoh" else service.http_url
    with GraspClient(url, timeout_s=20) as client:
        rec = mouse_runner.run(client, np.random.default_rng([7, 0]), TrialConfig())
    assert rec.reason != "service_error", rec.message
    assert rec.plan_ms is not None and rec.plan_ms > 0
    assert rec.k == 1  # the paper's Table 1: the mouse is planned at K = 1
    assert rec.standard_plan_ms is not None
    assert rec.candidate is not None and rec.candidate.source == "service"
    assert rec.success, f"{rec.reason}: {rec.message}"
    assert rec.wall_s < 20
    # executed verbatim: the service's pose through the believed calibration and the TCP offset
    ex = rec.execution
    assert ex is not None and ex.grasp_camera == rec.candidate.grasp and ex.tcp_reached_base is not None
    want = commanded_tcp(ex.grasp_camera, rec.T_base_camera_est, RETHINK, ex.symmetric_flip)
    np.testing.assert_allclose(ex.tcp_commanded_base, want, atol=1e-9)
    a = want[:3, 2]
    off = ex.tcp_reached_base[:3, 3] - want[:3, 3]
    assert float(np.linalg.norm(off - (off @ a) * a)) <= 0.002  # on the approach line (a touch may stop it short)
    assert np.degrees(pose_error(ex.tcp_reached_base, want)[1]) <= 1.0


def test_trials_cli_over_zenoh_writes_json_and_report(service, tmp_path, box_xml):
    import shutil

    from fuzzygrasp.simulator.__main__ import main

    objs = tmp_path / "objs"
    objs.mkdir()
    shutil.copy(box_xml, objs / "box.xml")
    out = tmp_path / "out.json"
    rep = tmp_path / "report"
    rc = main(
        [
            "trials",
            "--objects",
            str(objs),
            "--trials",
            "2",
            "--seed",
            "1",
            "--transport",
            "zenoh",
            "--service",
            service.zenoh_url,
            "--calib-error",
            "0.005,2.0",
            "--json",
            str(out),
            "--report",
            str(rep),
            "--planner",
            "fuzzy,random",
            "--quiet",
        ]
    )
    assert rc == 0
    data = json.loads(out.read_text())
    assert set(data) >= {"overall_success", "per_object", "config"}
    po = data["per_object"]["box"]
    assert po["trials"] == 2 and set(po) >= {"trials", "successes", "failures", "plan_ms_p50", "K"}
    assert po["successes"] + sum(po["failures"].values()) == 2
    assert data["config"]["trial"]["calib_t_m"] == 0.005 and data["config"]["transport"] == "zenoh"
    assert "random" in data["baselines"]
    md = (rep / "report.md").read_text()
    assert "| box |" in md and "Table 1" in md and "Table 2" in md
    assert (rep / "success.png").stat().st_size > 1000
    assert len(list((rep / "overlays").glob("*.png"))) == 4
    html = (rep / "index.html").read_text()  # the tables, and each trial's thumbnail linking to its picture
    assert "Table 2" in html and "href='overlays/fuzzy_box_00.png'" in html and "overlays/random_box_01.png" in html


def test_scissors_trials_that_the_old_gripper_model_missed(service):
    """Seed 3's scissors trials 0, 7 and 9 (of ``grasp-sim trials --seed 3``, 5 mm / 2 deg
    calibration error) were 'missed' before issue #4's fixes (force-limited close, declared finger
    footprint): the pads closed short of a loop bar, or a finger bar came down on the loop."""
    from fuzzygrasp.client import GraspClient
    from fuzzygrasp.simulator.objects import discover

    objs = discover("builtin")
    j = [o.name for o in objs].index("scissors")
    runner = TrialRunner(make_world(objs[j].path), "scissors")
    try:
        with GraspClient(service.zenoh_url, timeout_s=20) as client:
            recs = [
                runner.run(client, np.random.default_rng([3, j, i]), TrialConfig(compare_standard=False))
                for i in (0, 7, 9)
            ]
    finally:
        runner.close()
    assert all(r.reason != "service_error" for r in recs), [r.message for r in recs]
    assert all(r.success for r in recs), [(r.reason, r.message) for r in recs]
    assert all(r.warnings == {} for r in recs)
