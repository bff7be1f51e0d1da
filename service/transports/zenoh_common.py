"""What both Zenoh sides of a replica share: the key scheme, the session config, query checks and replies.

The I/O process (:mod:`.zenoh_server`) and each planner worker
(:mod:`fuzzygrasp.service.runtime.worker_zenoh`) import this module and
never each other. Keys:

* ``grasp/v1/plan`` -- any replica may answer (Zenoh picks one);
* ``grasp/v1/replica/<replica_id>/plan`` -- this replica's central queue;
* ``grasp/v1/replica/<replica_id>/w<i>/plan`` -- planner worker ``i`` itself;
* ``grasp/v1/alive/<replica_id>`` and ``.../w<i>`` -- liveliness tokens
  (``grasp/v1/alive/*`` sees only replicas).

A query's payload is the encoded request; its content type is the query's
encoding, or the attachment when the encoding is zenoh's default, or none
(the decoder sniffs the binary magic). A reply is the encoded PlanResponse,
or ``reply_err`` with the encoded ErrorInfo (JSON). The session config is
zenoh's defaults (or ``--zenoh-config``) plus mode, endpoints and scouting.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import zenoh

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    REQUEST_MEDIA_TYPES,
    ErrorInfo,
    encode_error,
    media_type,
)
from fuzzygrasp.service.runtime.log import log_event

if TYPE_CHECKING:
    from fuzzygrasp.service.runtime.settings import Settings

__all__ = [
    "PLAN_KEY",
    "ZenohSettings",
    "alive_key",
    "answer",
    "build_config",
    "check_query",
    "dispose",
    "replica_key",
    "reply_err",
    "worker_alive_key",
    "worker_key",
]

log = logging.getLogger("service.zenoh")

PLAN_KEY = "grasp/v1/plan"


def replica_key(replica_id: str) -> str:
    return f"grasp/v1/replica/{replica_id}/plan"


def alive_key(replica_id: str) -> str:
    return f"grasp/v1/alive/{replica_id}"


def worker_key(replica_id: str, index: int) -> str:
    return f"grasp/v1/replica/{replica_id}/w{index}/plan"


def worker_alive_key(replica_id: str, index: int) -> str:
    return f"grasp/v1/alive/{replica_id}/w{index}"


@dataclass(frozen=True)
class ZenohSettings:
    """The settings a Zenoh session of this replica needs, as plain values.

    Planner workers get this rather than :class:`~fuzzygrasp.service.runtime.settings.Settings`:
    unpickling the settings class would load pydantic into every worker (~17 MB, ~0.4 s).
    Attribute names match ``Settings``' so either can configure a session.
    """

    replica_id: str
    zenoh_config: str
    effective_zenoh_mode: str | None
    effective_zenoh_listen: tuple[str, ...] | None
    zenoh_connect: tuple[str, ...]
    zenoh_multicast: bool
    max_body_bytes: int
    zenoh_shm_ref: bool

    @classmethod
    def of(cls, s: Settings) -> ZenohSettings:
        return cls(
            s.replica_id,
            s.zenoh_config,
            s.effective_zenoh_mode,
            s.effective_zenoh_listen,
            tuple(s.zenoh_connect),
            bool(s.zenoh_multicast),
            int(s.max_body_bytes),
            bool(s.zenoh_shm_ref),
        )


def build_config(settings: Settings | ZenohSettings) -> zenoh.Config:
    """The session config: the config file (if any), then mode/endpoints/scouting from settings."""
    conf = zenoh.Config.from_file(settings.zenoh_config) if settings.zenoh_config else zenoh.Config()
    mode = settings.effective_zenoh_mode
    if mode is not None:
        conf.insert_json5("mode", json.dumps(mode))
    listen = settings.effective_zenoh_listen
    if listen is not None:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if settings.zenoh_connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(settings.zenoh_connect)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(settings.zenoh_multicast)))
    return conf


def dispose(x: Any, method: str) -> None:
    """``x.<method>()`` if there is an ``x`` (undeclare a token or queryable, close a session, drop a
    query), ignoring errors: the session may already be gone."""
    if x is not None:
        try:
            getattr(x, method)()
        except Exception:
            pass
    return None


def answer(query: Any, key: str, ok: bool, body: bytes, content_type: str, request_id: str = "") -> None:
    """Reply (``ok``: the encoded response; else ``reply_err`` with the error body), then drop the query.

    Never raises (a client that went away is logged, not an error of ours).
    """
    try:
        if ok:
            query.reply(key, body, encoding=content_type)
        else:
            query.reply_err(body, encoding=CONTENT_TYPE_JSON)
    except Exception as exc:
        log_event(log, logging.WARNING, "zenoh reply failed", request_id=request_id, error=repr(exc))
    finally:
        dispose(query, "drop")


def reply_err(query: Any, info: ErrorInfo) -> None:
    """``reply_err`` with the error body, then drop the query; never raises."""
    answer(query, "", False, encode_error(info), CONTENT_TYPE_JSON)


def _content_type(query: zenoh.Query) -> str | None:
    enc = query.encoding
    ct = str(enc) if enc is not None else ""
    if ct and not ct.startswith("zenoh/"):
        return ct
    att = query.attachment
    if att is not None:
        try:
            s = att.to_string().strip()
        except Exception:
            s = ""
        if s:
            return s
    return None


def check_query(
    query: Any, max_bytes: int, accepted: tuple[str, ...] = REQUEST_MEDIA_TYPES
) -> tuple[ErrorInfo | None, str]:
    """(why to refuse ``query`` before reading its body -- no payload, over ``max_bytes``, a media type
    not in ``accepted`` -- or None; its content type, "" when it states none)."""
    payload = query.payload
    if payload is None:
        return ErrorInfo("bad_request", "the query has no payload; send an encoded PlanRequest", "body"), ""
    n = len(payload)
    if n > max_bytes:
        return ErrorInfo("too_large", f"request is {n} bytes; the limit is {max_bytes}", "body"), ""
    ct = _content_type(query) or ""
    mt = media_type(ct) if ct else None
    if mt is not None and mt not in accepted:
        return ErrorInfo(
            "bad_request", f"unsupported content type; use {CONTENT_TYPE_BINARY} or {CONTENT_TYPE_JSON}", "content_type"
        ), ct
    return None, ct
