"""The messages between the worker pool (I/O process) and a planner worker, over the worker's pipe.

One frozen dataclass per message kind, imported by both sides; neither side
imports the other's code. On the pipe a message travels as a plain tuple
(:func:`encode`/:func:`decode`: its kind's number, then its field values in
order), never as a pickled class: no class lookup, no field names, no state
dict, so a message costs what the tuples of an untyped protocol would.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fuzzygrasp.service.transports.zenoh_common import ZenohSettings

__all__ = [
    "Bounce",
    "Closing",
    "DirectBusy",
    "DirectDone",
    "DirectFailed",
    "DirectReady",
    "DirectTimeout",
    "Done",
    "FromWorker",
    "Job",
    "Message",
    "Ready",
    "ServeDirect",
    "Stop",
    "ToWorker",
    "Uploads",
    "WorkerReply",
    "decode",
    "encode",
    "resolve",
]


class Message:
    """Base of the pipe messages: :meth:`values` and :meth:`from_values` are what :func:`encode` sends."""

    __slots__ = ()

    def values(self) -> tuple[Any, ...]:
        return tuple([getattr(self, name) for name in self.__match_args__])  # type: ignore[attr-defined]

    @classmethod
    def from_values(cls, values: tuple[Any, ...]) -> Message:
        return cls(*values)


@dataclass(frozen=True, slots=True)
class WorkerReply(Message):
    """What a worker returns for one request, already encoded for the wire.

    ``ok``: ``body`` is an encoded PlanResponse, else an encoded ErrorInfo
    (JSON). ``code``: "ok" or the ErrorInfo code. ``timings_ms``: stage -> ms
    (queue, decode, the planner's stages, encode). ``worker``: the index of
    the worker that planned it (set by the pool).
    """

    ok: bool
    body: bytes
    content_type: str
    code: str
    request_id: str = ""
    message: str = ""
    timings_ms: dict[str, float] = field(default_factory=dict)
    worker: int = -1


# ------------------------------------------------------------ pool -> worker
@dataclass(frozen=True, slots=True)
class Job(Message):
    """Plan one request: the first ``nbytes`` of the worker's slot, of upload slot ``upload`` (>= 0),
    or ``inline`` when it did not fit."""

    job_id: int
    nbytes: int
    inline: bytes | None
    content_type: str
    want_binary: bool | None
    queued_ms: float
    upload: int = -1


@dataclass(frozen=True, slots=True)
class Uploads(Message):
    """The descriptors of ``count`` upload slots follow on the pipe (``SCM_RIGHTS``), in index order."""

    count: int


@dataclass(frozen=True, slots=True)
class ServeDirect(Message):
    """Open this worker's own Zenoh session and key, configured from the service's ``settings``."""

    settings: ZenohSettings
    timeout_s: float


@dataclass(frozen=True, slots=True)
class Closing(Message):
    """Shutdown has begun: withdraw the worker's own Zenoh key."""


@dataclass(frozen=True, slots=True)
class Stop(Message):
    """Leave the main loop and exit."""


ToWorker = Job | Uploads | ServeDirect | Closing | Stop


# ------------------------------------------------------------ worker -> pool
@dataclass(frozen=True, slots=True)
class Ready(Message):
    """Warmed up and waiting for jobs; ``pools``: thread-pool sizes in effect (library -> threads)."""

    index: int
    pid: int
    pools: dict[str, Any]


@dataclass(frozen=True, slots=True)
class Done(Message):
    """Job ``job_id`` is planned."""

    job_id: int
    reply: WorkerReply

    def values(self) -> tuple[Any, ...]:
        return self.job_id, self.reply.values()

    @classmethod
    def from_values(cls, values: tuple[Any, ...]) -> Done:
        return cls(values[0], WorkerReply(*values[1]))


@dataclass(frozen=True, slots=True)
class Bounce(Message):
    """Job ``job_id`` found the worker taken by a direct query: give it to another worker."""

    job_id: int


@dataclass(frozen=True, slots=True)
class DirectBusy(Message):
    """Took direct query ``seq`` at ``started_s`` (``time.perf_counter``: CLOCK_MONOTONIC, one clock per host)."""

    started_s: float
    seq: int


@dataclass(frozen=True, slots=True)
class DirectDone(Message):
    """Answered direct query ``seq`` (may arrive before its :class:`DirectBusy`)."""

    seq: int
    code: str
    elapsed_s: float
    timings_ms: dict[str, float] | None
    request_id: str


@dataclass(frozen=True, slots=True)
class DirectTimeout(Message):
    """A direct query ran past the limit: the worker answered it and is exiting."""


@dataclass(frozen=True, slots=True)
class DirectReady(Message):
    """The worker serves ``key`` itself now."""

    key: str


@dataclass(frozen=True, slots=True)
class DirectFailed(Message):
    """The worker's own Zenoh session did not start (``error``: why); the pool path still serves."""

    error: str


FromWorker = Ready | Done | Bounce | DirectBusy | DirectDone | DirectTimeout | DirectReady | DirectFailed

_KINDS: tuple[type[Message], ...] = (
    Job,
    Done,
    ServeDirect,
    Closing,
    Stop,
    Ready,
    Bounce,
    DirectBusy,
    DirectDone,
    DirectTimeout,
    DirectReady,
    DirectFailed,
    Uploads,
)
_NUMBER = {kind: i for i, kind in enumerate(_KINDS)}


def encode(msg: Message) -> tuple[Any, ...]:
    """The tuple that goes on the pipe for ``msg``: ``(kind number, *field values)``."""
    return (_NUMBER[type(msg)], *msg.values())


def decode(wire: tuple[Any, ...]) -> Message:
    """The message :func:`encode` made ``wire`` from."""
    return _KINDS[wire[0]].from_values(wire[1:])


def resolve(spec: str) -> Callable[..., Any]:
    """The function a ``"module:function"`` spec names (the worker's entry point, a request handler)."""
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)
