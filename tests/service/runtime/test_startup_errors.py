"""A replica that cannot start says why and exits non-zero (no half-started service)."""

from __future__ import annotations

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
        r = subprocess.run([sys.executable, "-m", "fuzzygrasp.service", "--workers", "1", *args],
                           capture_output=True, text=True, timeout=90)
    assert r.returncode == 2, r.stderr[-2000:]
    assert "ready" not in r.stdout
    assert "cannot" in r.stderr and str(port) in r.stderr
