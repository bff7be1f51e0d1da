"""A replica that cannot start says why and exits non-zero (no half-started service)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.timeout(120)]


@pytest.mark.parametrize("transport", ["http", "zenoh"])
def test_port_in_use_exits_2_with_a_clear_message(transport):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        if transport == "http":
            args = ["--http-port", str(port), "--no-zenoh"]
        else:
            args = ["--http-port", "0", "--zenoh-listen", f"tcp/127.0.0.1:{port}"]
        r = subprocess.run(
            [sys.executable, "-m", "fuzzygrasp.service", "--workers", "1", *args],
            check=False,
            capture_output=True,
            text=True,
            timeout=90,
        )
    assert r.returncode == 2, r.stderr[-2000:]
    assert "ready" not in r.stdout
    assert "cannot" in r.stderr and str(port) in r.stderr


def test_a_bad_env_setting_exits_2_naming_the_variable_before_anything_starts():
    env = {**os.environ, "GRASP_WORKERS": "0"}
    r = subprocess.run(
        [sys.executable, "-m", "fuzzygrasp.service", "--no-zenoh", "--http-port", "0"],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert r.returncode == 2 and "ready" not in r.stdout
    assert "GRASP_WORKERS: must be an integer 1..64, got '0'" in r.stderr, r.stderr[-2000:]


def test_help_exits_0_listing_every_setting():
    from fuzzygrasp.service.runtime.settings import Settings, env_var, opt_of

    r = subprocess.run(
        [sys.executable, "-m", "fuzzygrasp.service", "--help"], check=False, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr[-2000:]
    for name in Settings.model_fields:
        assert env_var(name) in r.stdout and all(f in r.stdout for f in opt_of(name).flags), name
