"""The one settings object of the service, read from ``GRASP_*`` env vars and flags.

Precedence (decided here): built-in defaults < ``GRASP_*`` environment
variables < command-line flags. Every value is validated once, at start-up;
a bad value raises :class:`SettingsError` naming the variable/flag and the fix,
so a misconfigured replica fails loudly instead of serving on the wrong port.

Defaults are loopback-only on purpose (robots sit on a private network, and a
planner that accepts frames from anywhere is an open door): HTTP binds
127.0.0.1:8000, Zenoh listens on tcp/127.0.0.1:7447 in peer mode, multicast
scouting stays off unless ``--zenoh-multicast`` / ``GRASP_ZENOH_MULTICAST=1``.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import re
import secrets
from dataclasses import dataclass, fields
from typing import Mapping, Sequence

__all__ = ["Settings", "SettingsError", "build_parser", "load_settings"]

_LOG_LEVELS = ("debug", "info", "warning", "error", "critical")
_ENDPOINT_RE = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/\S+$")
_REPLICA_RE = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


class SettingsError(ValueError):
    """A setting is invalid. ``name`` is the env var / flag; the message says the fix."""

    def __init__(self, name: str, message: str) -> None:
        super().__init__(f"{name}: {message}")
        self.name = name
        self.message = message


def _random_replica_id() -> str:
    return secrets.token_hex(4)


@dataclass(frozen=True)
class Settings:
    """Everything the service reads from its environment (see the module docstring).

    ``http_port`` 0 disables HTTP; ``zenoh_enabled`` False disables Zenoh.
    ``zenoh_listen`` / ``zenoh_connect`` are tuples of Zenoh endpoints.
    ``zenoh_direct``: each planner worker opens its own Zenoh session and
    answers its own key (see :mod:`service.zenoh_server`); the replica keys
    stay on the I/O process either way. ``zenoh_shm_ref``: a worker also reads
    a request that a same-host SDK left in shared memory (the query carries
    only a reference). ``auth_token`` empty = auth off. ``request_timeout_s`` is the service-side
    cap on one request (queue + plan) when the request carries no deadline.
    ``work_budget`` scales the per-request planner work limits of :mod:`service.limits`
    (1 = the documented defaults). ``worker_threads``: threads of each worker's OpenCV and
    BLAS/OpenMP pools; 0 = the cores this process may use divided by ``workers`` (at least 1).
    """

    http_host: str = "127.0.0.1"
    http_port: int = 8000
    zenoh_enabled: bool = True
    zenoh_mode: str | None = None
    zenoh_listen: tuple[str, ...] | None = None
    zenoh_connect: tuple[str, ...] = ()
    zenoh_config: str = ""
    zenoh_multicast: bool = False
    workers: int = 2
    replica_id: str = ""
    auth_token: str = ""
    max_body_bytes: int = 33_554_432
    log_level: str = "info"
    log_format: str = "json"
    request_timeout_s: float = 30.0
    max_queue: int = 64
    shutdown_grace_s: float = 20.0
    event_loop: str = "auto"
    zenoh_direct: bool = True
    zenoh_shm_ref: bool = True
    work_budget: float = 1.0
    worker_threads: int = 0

    def __post_init__(self) -> None:
        if not self.replica_id:
            object.__setattr__(self, "replica_id", _random_replica_id())
        if not _REPLICA_RE.match(self.replica_id):
            raise SettingsError("GRASP_REPLICA_ID", f"{self.replica_id!r} must be 1-64 chars of [A-Za-z0-9_.-] (it is a key-expression chunk)")
        try:
            ipaddress.ip_address(self.http_host)
        except ValueError:
            if self.http_host != "localhost":
                raise SettingsError("GRASP_HTTP_HOST", f"{self.http_host!r} is not an IP address; use e.g. 127.0.0.1 or 0.0.0.0") from None
        if not isinstance(self.http_port, int) or not (0 <= self.http_port <= 65535):
            raise SettingsError("GRASP_HTTP_PORT", f"must be 0..65535 (0 disables HTTP), got {self.http_port!r}")
        if self.zenoh_mode is not None and self.zenoh_mode not in ("peer", "client"):
            raise SettingsError("GRASP_ZENOH_MODE", f"must be 'peer' or 'client', got {self.zenoh_mode!r}")
        for name, eps in (("GRASP_ZENOH_LISTEN", self.zenoh_listen or ()), ("GRASP_ZENOH_CONNECT", self.zenoh_connect)):
            for ep in eps:
                if not _ENDPOINT_RE.match(ep):
                    raise SettingsError(name, f"{ep!r} is not a Zenoh endpoint; write e.g. tcp/127.0.0.1:7447")
        if self.zenoh_enabled and self.zenoh_mode == "client" and not self.zenoh_connect and not self.zenoh_config:
            raise SettingsError("GRASP_ZENOH_CONNECT", "client mode needs a router to connect to, e.g. tcp/127.0.0.1:7447")
        if self.zenoh_config and not os.path.isfile(self.zenoh_config):
            raise SettingsError("GRASP_ZENOH_CONFIG", f"no such file {self.zenoh_config!r}")
        if not isinstance(self.workers, int) or not (1 <= self.workers <= 64):
            raise SettingsError("GRASP_WORKERS", f"must be an integer 1..64, got {self.workers!r}")
        if not isinstance(self.max_body_bytes, int) or not (1024 <= self.max_body_bytes <= 1 << 30):
            raise SettingsError("GRASP_MAX_BODY_BYTES", f"must be 1024..{1 << 30} bytes, got {self.max_body_bytes!r}")
        if self.log_level not in _LOG_LEVELS:
            raise SettingsError("GRASP_LOG_LEVEL", f"must be one of {', '.join(_LOG_LEVELS)}, got {self.log_level!r}")
        if self.log_format not in ("json", "kv"):
            raise SettingsError("GRASP_LOG_FORMAT", f"must be 'json' or 'kv', got {self.log_format!r}")
        for name in ("request_timeout_s", "shutdown_grace_s"):
            v = getattr(self, name)
            if not (0 < v <= 3600):
                raise SettingsError(f"GRASP_{name.upper()}", f"must be in (0, 3600] seconds, got {v!r}")
        if self.event_loop not in ("auto", "asyncio", "uvloop"):
            raise SettingsError("GRASP_EVENT_LOOP", f"must be auto, asyncio or uvloop, got {self.event_loop!r}")
        if not (0.01 <= self.work_budget <= 1000):
            raise SettingsError("GRASP_WORK_BUDGET", f"must be in 0.01..1000 (1 = the documented limits), got {self.work_budget!r}")
        if not isinstance(self.worker_threads, int) or not (0 <= self.worker_threads <= 256):
            raise SettingsError("GRASP_WORKER_THREADS", f"must be an integer 0..256 (0 = cores / workers), got {self.worker_threads!r}")
        if not (1 <= self.max_queue <= 100_000):
            raise SettingsError("GRASP_MAX_QUEUE", f"must be 1..100000, got {self.max_queue!r}")

    @property
    def http_enabled(self) -> bool:
        return self.http_port != 0

    @property
    def effective_zenoh_mode(self) -> str | None:
        """The mode to force: the flag/env value, else "peer" -- or the config file's when one is given."""
        if self.zenoh_mode is not None:
            return self.zenoh_mode
        return None if self.zenoh_config else "peer"

    @property
    def effective_zenoh_listen(self) -> tuple[str, ...] | None:
        """Endpoints to force: the flag/env value, else tcp/127.0.0.1:7447 -- or the config file's when one is given."""
        if self.zenoh_listen is not None:
            return self.zenoh_listen
        return None if self.zenoh_config else ("tcp/127.0.0.1:7447",)

    def endpoints_text(self, http_port: int | None = None) -> str:
        """A one-line human description of where this replica serves."""
        parts = []
        if self.http_enabled:
            parts.append(f"http=http://{self.http_host}:{http_port or self.http_port}")
        if self.zenoh_enabled:
            parts.append(f"zenoh_mode={self.effective_zenoh_mode or 'from-config'}")
            listen = self.effective_zenoh_listen
            parts.append(f"zenoh_listen={'from-config' if listen is None else (','.join(listen) or '-')}")
            if self.zenoh_connect:
                parts.append(f"zenoh_connect={','.join(self.zenoh_connect)}")
        return " ".join(parts)


def _split(value: str) -> tuple[str, ...]:
    return tuple(p.strip() for p in value.split(",") if p.strip())


def _bool(name: str, value: str) -> bool:
    v = value.strip().lower()
    if v in ("1", "true", "yes", "on"):
        return True
    if v in ("0", "false", "no", "off", ""):
        return False
    raise SettingsError(name, f"must be 0/1/true/false, got {value!r}")


def _int(name: str, value: str) -> int:
    try:
        return int(value.strip())
    except ValueError:
        raise SettingsError(name, f"must be an integer, got {value!r}") from None


def _float(name: str, value: str) -> float:
    try:
        return float(value.strip())
    except ValueError:
        raise SettingsError(name, f"must be a number, got {value!r}") from None


# field -> (env var, parser)
_ENV: dict[str, tuple[str, object]] = {
    "http_host": ("GRASP_HTTP_HOST", lambda n, v: v.strip()),
    "http_port": ("GRASP_HTTP_PORT", _int),
    "zenoh_enabled": ("GRASP_ZENOH", _bool),
    "zenoh_mode": ("GRASP_ZENOH_MODE", lambda n, v: v.strip()),
    "zenoh_listen": ("GRASP_ZENOH_LISTEN", lambda n, v: _split(v)),
    "zenoh_connect": ("GRASP_ZENOH_CONNECT", lambda n, v: _split(v)),
    "zenoh_config": ("GRASP_ZENOH_CONFIG", lambda n, v: v.strip()),
    "zenoh_multicast": ("GRASP_ZENOH_MULTICAST", _bool),
    "workers": ("GRASP_WORKERS", _int),
    "replica_id": ("GRASP_REPLICA_ID", lambda n, v: v.strip()),
    "auth_token": ("GRASP_AUTH_TOKEN", lambda n, v: v.strip()),
    "max_body_bytes": ("GRASP_MAX_BODY_BYTES", _int),
    "log_level": ("GRASP_LOG_LEVEL", lambda n, v: v.strip().lower()),
    "log_format": ("GRASP_LOG_FORMAT", lambda n, v: v.strip().lower()),
    "request_timeout_s": ("GRASP_REQUEST_TIMEOUT_S", _float),
    "max_queue": ("GRASP_MAX_QUEUE", _int),
    "shutdown_grace_s": ("GRASP_SHUTDOWN_GRACE_S", _float),
    "event_loop": ("GRASP_EVENT_LOOP", lambda n, v: v.strip().lower()),
    "zenoh_direct": ("GRASP_ZENOH_DIRECT", _bool),
    "zenoh_shm_ref": ("GRASP_ZENOH_SHM_REF", _bool),
    "work_budget": ("GRASP_WORK_BUDGET", _float),
    "worker_threads": ("GRASP_WORKER_THREADS", _int),
}


def build_parser() -> argparse.ArgumentParser:
    """The ``grasp-service`` command line (every flag overrides its ``GRASP_*`` variable)."""
    p = argparse.ArgumentParser(
        prog="grasp-service",
        description="Grasp-planning service: HTTP (FastAPI) and Zenoh in one process. "
        "Every flag overrides the GRASP_* environment variable of the same name.",
    )
    a = p.add_argument
    a("--http-host", dest="http_host", help="HTTP bind address (GRASP_HTTP_HOST, default 127.0.0.1)")
    a("--http-port", dest="http_port", type=int, help="HTTP port, 0 disables HTTP (GRASP_HTTP_PORT, default 8000)")
    a("--no-zenoh", dest="zenoh_enabled", action="store_const", const=False, help="disable Zenoh (GRASP_ZENOH=0)")
    a("--zenoh-mode", dest="zenoh_mode", choices=("peer", "client"), help="Zenoh mode (GRASP_ZENOH_MODE, default peer)")
    a("--zenoh-listen", dest="zenoh_listen", help="comma list of endpoints, '' = none (GRASP_ZENOH_LISTEN, default tcp/127.0.0.1:7447)")
    a("--zenoh-connect", dest="zenoh_connect", help="comma list of endpoints/routers (GRASP_ZENOH_CONNECT)")
    a("--zenoh-config", dest="zenoh_config", help="zenoh json5 config file to start from (GRASP_ZENOH_CONFIG)")
    a("--zenoh-multicast", dest="zenoh_multicast", action="store_const", const=True, help="enable multicast scouting (off by default)")
    a("--workers", dest="workers", type=int, help="planner worker processes (GRASP_WORKERS, default 2)")
    a("--replica-id", dest="replica_id", help="replica id used in Zenoh keys (GRASP_REPLICA_ID, default random)")
    a("--auth-token", dest="auth_token", help="bearer token required on HTTP, '' = off (GRASP_AUTH_TOKEN; prefer the env var: flags show in ps)")
    a("--max-body-bytes", dest="max_body_bytes", type=int, help="request size cap (GRASP_MAX_BODY_BYTES, default 32 MiB)")
    a("--log-level", dest="log_level", choices=_LOG_LEVELS, help="GRASP_LOG_LEVEL, default info")
    a("--log-format", dest="log_format", choices=("json", "kv"), help="GRASP_LOG_FORMAT, default json")
    a("--request-timeout-s", dest="request_timeout_s", type=float, help="cap on one request without deadline (default 30)")
    a("--shutdown-grace-s", dest="shutdown_grace_s", type=float, help="time in-flight requests get on shutdown (default 20)")
    a("--event-loop", dest="event_loop", choices=("auto", "asyncio", "uvloop"),
      help="auto = uvloop when installed (GRASP_EVENT_LOOP)")
    a("--zenoh-direct", dest="zenoh_direct", action="store_const", const=True,
      help="each planner worker also serves Zenoh queries itself on grasp/v1/replica/<id>/w<i>/plan (GRASP_ZENOH_DIRECT, default on)")
    a("--no-zenoh-direct", dest="zenoh_direct", action="store_const", const=False,
      help="Zenoh queries go only through the replica's I/O process and the worker pool (GRASP_ZENOH_DIRECT=0)")
    a("--no-zenoh-shm-ref", dest="zenoh_shm_ref", action="store_const", const=False,
      help="workers refuse same-host shared-memory references and take only request bytes (GRASP_ZENOH_SHM_REF=0)")
    a("--work-budget", dest="work_budget", type=float,
      help="scale of the per-request planner work limits, 1 = documented (GRASP_WORK_BUDGET)")
    a("--worker-threads", dest="worker_threads", type=int,
      help="threads per worker's OpenCV/BLAS pools, 0 = cores / workers (GRASP_WORKER_THREADS)")
    return p


def load_settings(argv: Sequence[str] | None = None, env: Mapping[str, str] | None = None) -> Settings:
    """Defaults, then ``GRASP_*`` from ``env`` (default ``os.environ``), then flags from ``argv``."""
    env = os.environ if env is None else env
    values: dict[str, object] = {}
    for fname, (var, parse) in _ENV.items():
        if var in env:
            values[fname] = parse(var, env[var])  # type: ignore[operator]
    if argv is not None:
        ns = build_parser().parse_args(list(argv))
        for f in fields(Settings):
            v = getattr(ns, f.name, None)
            if v is None:
                continue
            if f.name in ("zenoh_listen", "zenoh_connect"):
                v = _split(v)
            values[f.name] = v
    return Settings(**values)  # type: ignore[arg-type]
