"""Local topology on loopback: a router process and N service replicas in client mode.

Used by tests/deploy and ``grasp-scale-bench``. Every process is started with a
bounded wait for its ``ready`` line and killed on teardown, also when a test
fails or the caller is interrupted (:class:`Topology` is a context manager;
:meth:`Proc.stop` escalates SIGTERM -> SIGKILL). Ports come from the OS (a small
race with other programs is accepted; :func:`start_router` retries once);
replicas start from ``deploy/zenoh/dev-client.json5``; a child's stdout is read
by a thread, its stderr goes to a file. See docs/decisions.md, "Local topology".
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from fuzzygrasp.client.testing import free_port

ROOT = Path(__file__).resolve().parents[1]
DEV_CLIENT_CONFIG = ROOT / "deploy" / "zenoh" / "dev-client.json5"
READY_RE = re.compile(r"^ready\b")


class ProcessStartError(RuntimeError):
    """A child did not print its ready line in time (or exited); carries its stderr tail."""


@dataclass
class Proc:
    """One child process with a ready-line wait and a teardown that always kills."""

    name: str
    argv: list[str]
    env: dict[str, str] | None = None
    lines: list[str] = field(default_factory=list)
    popen: subprocess.Popen[str] | None = None
    stderr_path: Path | None = None
    _ready: threading.Event = field(default_factory=threading.Event)

    def start(self, ready_timeout_s: float = 60.0) -> Proc:
        fd, path = tempfile.mkstemp(prefix=f"{self.name}-", suffix=".stderr")
        self.stderr_path = Path(path)
        err = os.fdopen(fd, "w")
        env = dict(os.environ if self.env is None else self.env)
        env.setdefault("PYTHONUNBUFFERED", "1")
        self.popen = subprocess.Popen(
            self.argv,
            cwd=ROOT,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
            bufsize=1,
            start_new_session=True,
        )
        err.close()
        threading.Thread(target=self._read, name=f"{self.name}-stdout", daemon=True).start()
        deadline = time.monotonic() + ready_timeout_s
        while not self._ready.wait(0.05):
            if self.popen.poll() is not None or time.monotonic() > deadline:
                why = (
                    f"exited with {self.popen.returncode}"
                    if self.popen.poll() is not None
                    else f"no ready line within {ready_timeout_s:.0f} s"
                )
                tail = self.stderr_tail()
                self.stop()
                raise ProcessStartError(f"{self.name} {why}; stderr tail:\n{tail}")
        return self

    def _read(self) -> None:
        assert self.popen is not None and self.popen.stdout is not None
        for line in self.popen.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if READY_RE.match(line):
                self._ready.set()

    @property
    def pid(self) -> int:
        assert self.popen is not None
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def stderr_tail(self, n: int = 4000) -> str:
        if self.stderr_path is None or not self.stderr_path.exists():
            return ""
        return self.stderr_path.read_text(errors="replace")[-n:]

    def kill(self) -> None:
        """SIGKILL now (a crash, not a graceful stop)."""
        if self.alive():
            assert self.popen is not None
            self.popen.kill()
            self.popen.wait(10)

    def stop(self, grace_s: float = 5.0) -> int | None:
        """SIGTERM, wait ``grace_s``, then SIGKILL; returns the exit code."""
        if self.popen is None:
            return None
        if self.popen.poll() is None:
            try:
                self.popen.send_signal(signal.SIGTERM)
                self.popen.wait(grace_s)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(10)
        # children of the replica (planner worker processes) share its session id
        try:
            os.killpg(self.popen.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return self.popen.returncode


def start_router(
    port: int | None = None,
    *,
    config: Path | None = None,
    protocol: str = "tcp",
    extra: Sequence[str] = (),
    ready_timeout_s: float = 20.0,
) -> tuple[Proc, int]:
    """``python -m fuzzygrasp.deploy.router`` on 127.0.0.1:``port`` (a free one when None)."""
    last: Exception | None = None
    for _ in range(2):
        p = port or free_port()
        argv = [sys.executable, "-m", "fuzzygrasp.deploy.router", "--listen", f"{protocol}/127.0.0.1:{p}", *extra]
        if config is not None:
            argv += ["--config", str(config)]
        try:
            return Proc(f"router-{p}", argv).start(ready_timeout_s), p
        except ProcessStartError as e:
            last = e
            if port is not None:
                break
    raise last  # type: ignore[misc]


def replica_argv(
    router_endpoint: str,
    replica_id: str,
    *,
    workers: int = 1,
    zenoh_config: Path | None = DEV_CLIENT_CONFIG,
    extra: Sequence[str] = (),
) -> list[str]:
    argv = [
        sys.executable,
        "-m",
        "fuzzygrasp.service",
        "--zenoh-mode",
        "client",
        "--zenoh-connect",
        router_endpoint,
        "--zenoh-listen",
        "",
        "--http-port",
        "0",
        "--workers",
        str(workers),
        "--replica-id",
        replica_id,
        "--log-level",
        "warning",
    ]
    if zenoh_config is not None:
        argv += ["--zenoh-config", str(zenoh_config)]
    return argv + list(extra)


def start_replica(
    router_endpoint: str,
    replica_id: str,
    *,
    workers: int = 1,
    env: dict[str, str] | None = None,
    zenoh_config: Path | None = DEV_CLIENT_CONFIG,
    extra: Sequence[str] = (),
    ready_timeout_s: float = 90.0,
) -> Proc:
    argv = replica_argv(router_endpoint, replica_id, workers=workers, zenoh_config=zenoh_config, extra=extra)
    return Proc(f"replica-{replica_id}", argv, env=env).start(ready_timeout_s)


class Topology:
    """A router plus replicas r1..rN on loopback; ``with Topology(3) as t: t.endpoint``."""

    def __init__(self, replicas: int = 3, *, workers: int = 1, router_port: int | None = None) -> None:
        self.n = replicas
        self.workers = workers
        self.router_port = router_port
        self.router: Proc | None = None
        self.replicas: dict[str, Proc] = {}

    @property
    def endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.router_port}"

    @property
    def client_url(self) -> str:
        """The SDK URL: client mode through the router, with the dev config's short retry."""
        return f"zenoh://{self.endpoint}?mode=client&config={DEV_CLIENT_CONFIG}"

    def __enter__(self) -> Topology:
        try:
            self.start_router()
            for i in range(1, self.n + 1):
                self.add_replica(f"r{i}")
        except BaseException:
            self.close()
            raise
        return self

    def start_router(self) -> Proc:
        self.router, self.router_port = start_router(self.router_port)
        return self.router

    def add_replica(self, replica_id: str, **kw: object) -> Proc:
        self.replicas[replica_id] = start_replica(self.endpoint, replica_id, workers=self.workers, **kw)  # type: ignore[arg-type]
        return self.replicas[replica_id]

    def close(self) -> None:
        procs = list(self.replicas.values()) + ([self.router] if self.router else [])
        stoppers = [threading.Thread(target=p.stop, daemon=True) for p in procs]
        for t in stoppers:
            t.start()
        for t in stoppers:
            t.join(15)

    def __exit__(self, *exc: object) -> None:
        self.close()
