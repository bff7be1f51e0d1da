"""schemathesis (its CLI, 4.x) against the live service's own OpenAPI schema.

Checks: no 5xx, documented status codes, content types, headers and response
schemas. The run is seeded and bounded (``--max-examples`` per operation,
``--max-time`` 50 s, within which fuzzing repeats); the test asserts that at least 500 cases were generated.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fuzzygrasp.client.testing import ServiceProcess

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

CHECKS = "not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance,response_headers_conformance"
MIN_CASES = 500


def test_schemathesis_no_5xx_no_schema_violation(tmp_path: Path):
    st = Path(sys.executable).with_name("schemathesis")
    if not st.exists():
        pytest.skip("schemathesis CLI not installed in this environment")
    report = tmp_path / "schemathesis.json"
    with ServiceProcess(workers=2, zenoh=False) as svc:
        cmd = [
            str(st),
            "run",
            f"{svc.http_url}/openapi.json",
            "--checks",
            CHECKS,
            "--max-examples",
            os.environ.get("GRASP_SCHEMATHESIS_EXAMPLES", "120"),
            "--seed",
            "20261213",
            "--workers",
            "2",
            "--request-timeout",
            "20",
            "--max-time",
            "50",
            "--report",
            "json",
            "--report-json-path",
            str(report),
            "--warnings",
            "off",
        ]
        run = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=240)
        health = svc.proc.poll()
    out = run.stdout[-6000:] + run.stderr[-2000:]
    assert health is None, "the service died during the schemathesis run"
    assert report.exists(), out
    rep = json.loads(report.read_text())
    cases = rep["test_cases"]
    print(f"schemathesis: {cases['generated']} cases generated, {cases['with_failures']} with failures")
    assert cases["with_failures"] == 0 and not rep["failures"], out
    assert cases["errored"] == 0 and not rep["errors"], out
    assert rep["exit_code"] == 0, out
    assert cases["generated"] >= MIN_CASES, f"only {cases['generated']} cases generated"
