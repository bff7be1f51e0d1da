"""Fixtures for the loopback topology tests: certificates, requests, clean process teardown."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from fuzzygrasp.client import PlanRequest
from fuzzygrasp.client._client import build_request
from fuzzygrasp.client.synthetic import synthetic_scene

ROOT = Path(__file__).resolve().parents[2]
MAKE_CERTS = ROOT / "deploy" / "zenoh" / "make-certs.sh"

# Small frames: the topology tests measure routing and failover, not planning.
FRAME_W, FRAME_H = 160, 120


def _make_certs(tmp_path_factory: pytest.TempPathFactory, name: str) -> Path:
    """A fresh CA and its router/planner/robot certificates, made by deploy/zenoh/make-certs.sh."""
    out = tmp_path_factory.mktemp(name) / "certs"
    r = subprocess.run(["bash", str(MAKE_CERTS), str(out)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="session")
def certs_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A dev CA + router/planner/robot certificates made by deploy/zenoh/make-certs.sh."""
    return _make_certs(tmp_path_factory, "certs")


@pytest.fixture(scope="session")
def other_ca_certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Certificates with the right common names, signed by a CA the router does not trust."""
    return _make_certs(tmp_path_factory, "rogue")


def make_request(deadline_s: float = 3.0, seed: int = 0) -> PlanRequest:
    s = synthetic_scene(FRAME_W, FRAME_H, seed=seed)
    return build_request(
        s.rgb,
        s.depth_m,
        s.intrinsics,
        background_rgb=s.background_rgb,
        background_depth_m=s.background_depth_m,
        deadline_s=deadline_s,
    )


@pytest.fixture()
def plan_request() -> PlanRequest:
    return make_request()
