"""`import client` and encoding requests pull in none of the heavy or service-side modules."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FORBIDDEN = (
    "cv2",
    "open3d",
    "fastapi",
    "mujoco",
    "fuzzygrasp.service",
    "fuzzygrasp.simulator",
    "starlette",
    "uvicorn",
    "httpx",
    "zenoh",
    "tqdm",
    "client",
    "service",
)  # the last two: the pre-namespace top-level names

SCRIPT = """
import json, sys
import numpy as np
import fuzzygrasp.client
from fuzzygrasp.client import Image, Intrinsics, PlanRequest, GraspClient, AsyncGraspClient, build_request
from fuzzygrasp.client import StreamResult
from fuzzygrasp.client.schema import encode_request, decode_request, encode_response, decode_response, PlanResponse
from fuzzygrasp.client.synthetic import synthetic_scene
import fuzzygrasp.client.loadtest
s = synthetic_scene(64, 48, fx=200.0, fy=200.0)
req = build_request(s.rgb, s.depth_m, s.intrinsics, background_rgb=s.background_rgb,
                    background_depth_m=s.background_depth_m)
for b in (True, False):
    assert decode_request(encode_request(req, b)) == req
    assert decode_response(encode_response(PlanResponse("x"), b)).request_id == "x"
print(json.dumps(sorted({m.split(".")[0] for m in sys.modules}
                        | {".".join(m.split(".")[:2]) for m in sys.modules if m.startswith("fuzzygrasp.")})))
"""


def test_import_client_is_light():
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert "fuzzygrasp.client" in loaded and "numpy" in loaded
    bad = sorted(loaded & set(FORBIDDEN))
    assert not bad, f"import client pulled in {bad}"


def test_stream_classes_are_exported() -> None:
    """``fuzzygrasp.client`` names the stream classes; the two that need the Zenoh module load on first use."""
    script = """
import sys
import fuzzygrasp.client as c
lazy_loaded = "fuzzygrasp.client._framestream" in sys.modules
from fuzzygrasp.client import AsyncFrameStream, FrameStream, StreamResult
from fuzzygrasp.client import _framestream, stream
assert (FrameStream, AsyncFrameStream, StreamResult) == (_framestream.FrameStream, _framestream.AsyncFrameStream,
                                                         stream.StreamResult)
assert {"FrameStream", "AsyncFrameStream", "StreamResult"} <= set(c.__all__)
try:
    c.NoSuchName
except AttributeError:
    pass
else:
    raise SystemExit("no AttributeError")
print("ok", lazy_loaded)
"""
    out = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "ok False", out.stderr + out.stdout


def test_no_forbidden_imports_in_source():
    """Belt and braces: no module under client/ names a heavy library at import level."""
    for path in (REPO / "client").rglob("*.py"):
        for line in path.read_text().splitlines():
            s = line.strip()
            for mod in ("cv2", "open3d", "fastapi", "mujoco", "fuzzygrasp.service", "fuzzygrasp.simulator"):
                assert not s.startswith((f"import {mod}", f"from {mod} ", f"from {mod}.")), f"{path}: {s}"


def test_missing_transport_library_gives_the_install_hint():
    script = """
import sys
sys.modules['zenoh'] = None   # as if eclipse-zenoh / httpx were not installed
sys.modules['httpx'] = None
from fuzzygrasp.client import GraspClient
for url in ('zenoh', 'http://127.0.0.1:9'):
    try:
        GraspClient(url)
    except ImportError as e:
        assert 'pip install fuzzygrasp[client]' in str(e), e
    else:
        raise SystemExit('no ImportError for ' + url)
print('ok')
"""
    out = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
