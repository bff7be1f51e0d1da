"""Structured logging: one JSON object (or ``key=value`` line) per event, on stderr.

Decided here: logs go to stderr so stdout carries only the ``ready ...`` line
other processes wait for. Every record carries ``ts`` (UTC ISO-8601), ``level``,
``logger``, ``event`` (the message) and any ``extra={...}`` fields, e.g.
``request_id``, ``transport``, ``outcome``, ``ms``. Use :func:`log_event`.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from typing import Any

__all__ = ["setup_logging", "log_event", "get_logger"]

_STD = set(vars(logging.LogRecord("x", 0, "x", 0, "x", None, None))) | {
    "message",
    "asctime",
    "taskName",
    "color_message",
}


def _fields(record: logging.LogRecord) -> dict[str, Any]:
    out: dict[str, Any] = {
        "ts": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created)) + f".{int(record.msecs):03d}Z",
        "level": record.levelname.lower(),
        "logger": record.name,
        "event": record.getMessage(),
    }
    for k, v in vars(record).items():
        if k not in _STD and not k.startswith("_"):
            out[k] = v
    if record.exc_info and record.levelno >= logging.ERROR:
        # Tracebacks go to the log (for operators), never to a client.
        out["exc"] = logging.Formatter().formatException(record.exc_info)
    return out


class JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return json.dumps(_fields(record), default=str, ensure_ascii=False)


class KvFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        parts = []
        for k, v in _fields(record).items():
            s = str(v)
            if not s or any(c in s for c in ' "=\n'):
                s = json.dumps(s)
            parts.append(f"{k}={s}")
        return " ".join(parts)


def setup_logging(level: str = "info", fmt: str = "json") -> None:
    """Configure the root logger once (idempotent): stderr, structured."""
    root = logging.getLogger()
    for h in list(root.handlers):
        if getattr(h, "_grasp", False):
            root.removeHandler(h)
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(JsonFormatter() if fmt == "json" else KvFormatter())
    h._grasp = True  # type: ignore[attr-defined]
    root.addHandler(h)
    root.setLevel(level.upper())
    for noisy in ("uvicorn.access",):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    # uvicorn installs its own handlers unless told otherwise; route them to ours.
    for name in ("uvicorn", "uvicorn.error"):
        lg = logging.getLogger(name)
        lg.handlers = []
        lg.propagate = True


def get_logger(name: str) -> logging.Logger:
    return logging.getLogger(name)


def log_event(logger: logging.Logger, level: int, event: str, **fields: Any) -> None:
    """Log ``event`` with structured ``fields`` (request_id, transport, outcome, ...)."""
    safe = {(f"{k}_" if k in _STD else k): v for k, v in fields.items()}
    logger.log(level, event, extra=safe)
