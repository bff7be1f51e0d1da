"""Helpers for the client tests: loopback ports, stand-in zenoh replicas in subprocesses, polling."""

from __future__ import annotations

import select
import subprocess
import sys
import time
from pathlib import Path

from fuzzygrasp.client.testing import free_port, wait_for  # noqa: F401 - re-exported for the tests

REPO = Path(__file__).resolve().parents[2]


class Replica:
    def __init__(self, replica_id: str, behaviour: str = "ok") -> None:
        self.id = replica_id
        self.port = free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "tests.client.zenoh_replica",
                "--listen",
                self.endpoint,
                "--id",
                replica_id,
                "--behaviour",
                behaviour,
                "--lifetime-s",
                "120",
            ],
            cwd=REPO,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            r, _, _ = select.select([self.proc.stdout], [], [], 0.2)
            if r and self.proc.stdout.readline().strip() == "ready":
                return
            if self.proc.poll() is not None:
                break
        self.stop()
        raise RuntimeError(f"replica {replica_id} did not start")

    def stop(self) -> int | None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(5)
            except Exception:
                self.proc.kill()
                self.proc.wait(5)
        return self.proc.returncode
