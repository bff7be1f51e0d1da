"""The client's one exception tree.

::

    GraspError
    ├── TransportError            the request did not get an answer
    │   ├── ConnectionError_      no service reachable (refused, no replica, closed session)
    │   └── Timeout               no answer within the per-call deadline
    ├── PlanningError             the service answered with an error body (``.error``: ErrorInfo)
    ├── InvalidRequest            caught client-side before sending (``.field``)
    └── SchemaError               bytes that do not decode to the wire schema (``.field``)

``InvalidRequest`` and ``SchemaError`` are also ``ValueError``, ``Timeout`` a
``TimeoutError``; ``ConnectionError_`` derives from the builtin
``ConnectionError`` without shadowing its name. Example::

    from fuzzygrasp.client import GraspClient, PlanningError, Timeout
    try:
        resp = client.plan(rgb, depth_m, intrinsics)
    except PlanningError as e:
        print(e.error.code, e.error.field, e.error.message)
"""

from __future__ import annotations

import builtins
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover - typing only (schema imports this module)
    from fuzzygrasp.client.schema import ErrorInfo

__all__ = [
    "GraspError",
    "TransportError",
    "ConnectionError_",
    "Timeout",
    "PlanningError",
    "InvalidRequest",
    "SchemaError",
]


class GraspError(Exception):
    """Base of every error the client raises on purpose."""


class TransportError(GraspError):
    """The request could not be delivered or no answer came back."""


class ConnectionError_(TransportError, builtins.ConnectionError):
    """No service is reachable (connection refused, no replica, session closed)."""


class Timeout(TransportError, builtins.TimeoutError):
    """No answer arrived within the per-call deadline."""


class PlanningError(GraspError):
    """The service refused or failed the request; ``error`` is its :class:`ErrorInfo` body.

    ``replica_id``: the zenoh replica that answered ("" over HTTP or the shared key).
    ``code`` is one of ``bad_request``, ``invalid_field``, ``too_large``,
    ``unauthorized``, ``deadline_exceeded``, ``unavailable``, ``internal``.
    """

    def __init__(self, error: ErrorInfo, replica_id: str = "") -> None:
        where = f" [{error.field}]" if error.field else ""
        super().__init__(f"{error.code}{where}: {error.message}")
        self.error = error
        self.replica_id = replica_id

    @property
    def code(self) -> str:
        return self.error.code

    @property
    def field(self) -> str | None:
        return self.error.field


class _FieldError(GraspError, ValueError):
    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.field, self.message))


class InvalidRequest(_FieldError):
    """A request failed client-side validation; nothing was sent. ``field`` names the culprit."""


class SchemaError(_FieldError):
    """Bytes or values that do not fit the wire schema. ``field`` names the culprit, the message the fix."""
