"""grasp-sim without a service: the random baseline runs client-side; bad flags are refused."""

import json
import shutil

import pytest

from fuzzygrasp.simulator.__main__ import main
from fuzzygrasp.simulator.trial import TrialConfig


@pytest.mark.slow
def test_random_baseline_runs_without_service(tmp_path, box_xml):
    objs = tmp_path / "objs"
    objs.mkdir()
    shutil.copy(box_xml, objs / "box.xml")
    out = tmp_path / "o.json"
    assert (
        main(
            [
                "trials",
                "--objects",
                str(objs),
                "--trials",
                "2",
                "--planner",
                "random",
                "--json",
                str(out),
                "--report",
                str(tmp_path / "rep"),
                "--quiet",
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    po = data["per_object"]["box"]
    assert po["trials"] == 2
    assert all(r in ("no_grasp", "ik", "collision", "slip", "missed", "service_error") for r in po["failures"])
    assert (tmp_path / "rep" / "report.md").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["trials", "--calib-error", "0.005"],
        ["trials", "--calib-error", "-1,2"],
        ["trials", "--planner", "magic"],
        ["trials", "--transport", "carrier-pigeon"],
    ],
)
def test_bad_flags_exit_with_usage(argv):
    with pytest.raises(SystemExit) as ei:
        main(argv)
    assert ei.value.code == 2


def test_trial_config_validates():
    with pytest.raises(ValueError, match="planner"):
        TrialConfig(planner="nope")
    with pytest.raises(ValueError, match="calib"):
        TrialConfig(calib_t_m=-1)
