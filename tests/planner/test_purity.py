"""The planner is a pure library: importing it pulls in no web or messaging stack."""

import subprocess
import sys


def test_planner_imports_no_transport():
    code = ("import sys, service.planner, service.planner.overlay, service.planner.synthetic, service.cli, service.bench; "
            "bad = [m for m in ('fastapi', 'zenoh', 'uvicorn', 'starlette', 'httpx') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
