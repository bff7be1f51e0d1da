"""Start the planning service as a subprocess on free loopback ports (demo and tests).

The service prints a line starting with ``ready`` on stdout once both transports serve; we wait
for it (bounded), then hand back the Zenoh and HTTP addresses. ``stop()`` sends SIGTERM and waits
(graceful shutdown), killing only this process if it does not exit in time.
"""

from __future__ import annotations

import importlib.util
import os
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field


class ServiceStartError(RuntimeError):
    pass


def service_available() -> bool:
    return importlib.util.find_spec("service") is not None and importlib.util.find_spec("service.__main__") is not None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class ServiceProcess:
    http_port: int
    zenoh_port: int
    proc: subprocess.Popen
    ready_line: str
    log: list[str] = field(default_factory=list)

    @property
    def http_url(self) -> str:
        return f"http://127.0.0.1:{self.http_port}"

    @property
    def zenoh_url(self) -> str:
        return f"zenoh://tcp/127.0.0.1:{self.zenoh_port}"

    def stop(self, timeout_s: float = 15.0) -> int | None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        return self.proc.returncode

    def __enter__(self) -> "ServiceProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def start_service(timeout_s: float = 90.0, workers: int = 1, extra_args: tuple[str, ...] = ()) -> ServiceProcess:
    """``python -m service --http-port P --zenoh-listen tcp/127.0.0.1:Q`` and wait for ``ready``."""
    if not service_available():
        raise ServiceStartError("the service package is not installed (python -m service not found)")
    http_port, zenoh_port = free_port(), free_port()
    while zenoh_port == http_port:
        zenoh_port = free_port()
    cmd = [sys.executable, "-m", "service", "--http-host", "127.0.0.1", "--http-port", str(http_port),
           "--zenoh-listen", f"tcp/127.0.0.1:{zenoh_port}", "--workers", str(workers), *extra_args]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    log: list[str] = []
    ready: list[str] = []
    done = threading.Event()

    def read_stdout() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            log.append(line.rstrip())
            if line.startswith("ready") and not ready:
                ready.append(line.strip())
                done.set()
        done.set()

    def read_stderr() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            log.append(line.rstrip())
            if len(log) > 2000:
                del log[:1000]

    threading.Thread(target=read_stdout, daemon=True).start()
    threading.Thread(target=read_stderr, daemon=True).start()
    t0 = time.monotonic()
    while not done.wait(0.1):
        if time.monotonic() - t0 > timeout_s:
            break
    if not ready:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
        tail = "\n".join(log[-20:])
        raise ServiceStartError(f"the service did not print 'ready' within {timeout_s:.0f} s "
                                f"(exit code {proc.returncode}); last output:\n{tail}")
    return ServiceProcess(http_port, zenoh_port, proc, ready[0], log)
