"""Helpers shared by the tests, the benchmarks and the simulator's demo (one copy each).

:class:`ServiceProcess` starts ``python -m fuzzygrasp.service`` as a real subprocess on free
loopback ports and waits for its ``ready`` line; :func:`free_port`, :func:`wait_for` and
:func:`percentile`. Nothing here imports the service: it is only launched. Everything is
bounded: start-up, the ready wait and the stop have timeouts; a process that will not stop on
SIGTERM is killed.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence

__all__ = ["ServiceProcess", "ServiceStartError", "free_port", "percentile", "service_available", "wait_for"]


class ServiceStartError(RuntimeError):
    """The service exited or printed no ``ready`` line in time; the message holds its stderr tail."""


def service_available() -> bool:
    """Whether ``python -m fuzzygrasp.service`` can run here (the service extra is installed)."""
    import importlib.util

    try:
        return (
            importlib.util.find_spec("fuzzygrasp.service.runtime.service") is not None
            and importlib.util.find_spec("fastapi") is not None
        )
    except ModuleNotFoundError:
        return False


def wait_for(pred, timeout_s: float = 5.0, interval_s: float = 0.02) -> bool:
    """Poll ``pred()`` until it is true or ``timeout_s`` passed; its last value."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(interval_s)
    return bool(pred())


def percentile(xs, q: float) -> float:
    """The ``q``-th percentile of ``xs`` (linear interpolation, numpy's default); NaN when empty."""
    import numpy as np

    return float(np.percentile(np.asarray(list(xs), float), q)) if len(xs) else float("nan")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (bind port 0, read it, close)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServiceProcess:
    """One replica in a subprocess. ``http_url`` / ``zenoh_endpoint`` once started.

    Example::

        with ServiceProcess(workers=1) as svc:
            httpx.get(svc.http_url + "/healthz")
    """

    def __init__(
        self,
        *,
        workers: int = 1,
        http: bool = True,
        zenoh: bool = True,
        replica_id: str | None = None,
        extra_args: Sequence[str] = (),
        env: dict[str, str] | None = None,
        zenoh_connect: Sequence[str] = (),
    ) -> None:
        self.http_port = free_port() if http else 0
        self.zenoh_port = free_port() if zenoh else 0
        self.replica_id = replica_id or f"t{os.getpid()}-{self.http_port or self.zenoh_port}"
        args = [
            sys.executable,
            "-m",
            "fuzzygrasp.service",
            "--workers",
            str(workers),
            "--replica-id",
            self.replica_id,
            "--http-port",
            str(self.http_port),
            "--log-level",
            "warning",
        ]
        if zenoh:
            args += ["--zenoh-listen", f"tcp/127.0.0.1:{self.zenoh_port}"]
            if zenoh_connect:
                args += ["--zenoh-connect", ",".join(zenoh_connect)]
        else:
            args += ["--no-zenoh"]
        self.args = args + list(extra_args)
        self.env = {**os.environ, **(env or {})}
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self.proc: subprocess.Popen | None = None
        self.ready_line = ""
        self.stdout: deque[str] = deque(maxlen=200)
        self.stderr: deque[str] = deque(maxlen=400)
        self._ready = threading.Event()

    @property
    def http_url(self) -> str:
        return f"http://127.0.0.1:{self.http_port}"

    @property
    def zenoh_url(self) -> str:
        return f"zenoh://{self.zenoh_endpoint}"

    @property
    def zenoh_endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.zenoh_port}"

    def _pump(self, stream, sink: deque, watch_ready: bool) -> None:
        for line in iter(stream.readline, ""):
            sink.append(line.rstrip("\n"))
            if watch_ready and line.startswith("ready"):
                self.ready_line = line.strip()
                self._ready.set()
        stream.close()

    def start(self, timeout: float = 90.0) -> ServiceProcess:
        self.proc = subprocess.Popen(
            self.args,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=self.env,
        )
        threading.Thread(target=self._pump, args=(self.proc.stdout, self.stdout, True), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.proc.stderr, self.stderr, False), daemon=True).start()
        end = time.monotonic() + timeout
        while not self._ready.wait(0.05):
            if self.proc.poll() is not None:
                raise ServiceStartError(
                    f"service exited with {self.proc.returncode} before ready:\n" + "\n".join(self.stderr)
                )
            if time.monotonic() > end:
                self.kill()
                raise ServiceStartError(f"service not ready within {timeout} s:\n" + "\n".join(self.stderr))
        return self

    def terminate(self, timeout: float = 30.0) -> int:
        """SIGTERM and wait; kill if it does not exit in ``timeout``. Returns the exit code."""
        if self.proc is None:
            return 0
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
        return self.proc.returncode

    stop = terminate

    def kill(self) -> None:
        """SIGKILL the service and its worker processes (its whole process group is not ours to kill)."""
        if self.proc is None or self.proc.poll() is not None:
            return
        children = _children(self.proc.pid)
        self.proc.kill()
        self.proc.wait(10)
        for pid in children:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def __enter__(self) -> ServiceProcess:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.terminate()


def _children(pid: int) -> list[int]:
    out = []
    try:
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            if ppid == pid:
                out.append(int(entry))
    except OSError:
        pass
    return out
