"""The planner is a pure library: importing it pulls in no web or messaging stack, and it imports
nothing of the service around it (no transport, no runtime, no wire schema)."""

import ast
import subprocess
import sys
from pathlib import Path

PLANNER = Path(__file__).resolve().parents[3] / "service" / "planner"


def test_planner_imports_no_transport():
    code = (
        "import sys, fuzzygrasp.service.planner, fuzzygrasp.service.planner.overlay, "
        "fuzzygrasp.service.tools.plan, fuzzygrasp.service.tools.bench; "
        "bad = [m for m in ('fastapi', 'zenoh', 'uvicorn', 'starlette', 'httpx') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_planner_source_imports_only_itself_numpy_and_opencv():
    allowed = {
        "numpy",
        "cv2",
        "__future__",
        "math",
        "dataclasses",
        "typing",
        "collections",
        "functools",
        "itertools",
        "time",
        "weakref",
        "warnings",
        "os",
        "typing_extensions",
    }
    for path in PLANNER.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            else:
                continue
            for n in names:
                top = n.split(".")[0]
                assert top in allowed or n.startswith("fuzzygrasp.service.planner"), f"{path.name} imports {n}"
