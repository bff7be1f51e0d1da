"""fuzzygrasp client SDK: plan grasps over Zenoh or HTTP from numpy RGB-D frames.

Imports only the standard library and numpy; the transports import httpx /
eclipse-zenoh lazily (``pip install fuzzygrasp[client]``). Example::

    from fuzzygrasp.client import GraspClient, Intrinsics
    with GraspClient("zenoh") as gc:            # or "http://127.0.0.1:8000"
        resp = gc.plan(rgb, depth_m, Intrinsics(615.0, 615.0, 319.5, 239.5, 640, 480))
        best = resp.best                        # GraspInfo | None, camera optical frame
"""

from __future__ import annotations

from typing import Any

from fuzzygrasp.client._client import AsyncGraspClient, GraspClient, build_request
from fuzzygrasp.client.errors import (
    ConnectionError_,
    GraspError,
    InvalidRequest,
    PlanningError,
    SchemaError,
    Timeout,
    TransportError,
)
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    SCHEMA_VERSION,
    CandidateInfo,
    ErrorInfo,
    GraspInfo,
    GripperSpec,
    Image,
    Intrinsics,
    PlanRequest,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
)
from fuzzygrasp.client.stream import StreamResult

__all__ = [
    "GraspClient",
    "AsyncGraspClient",
    "build_request",
    "SCHEMA_VERSION",
    "CONTENT_TYPE_JSON",
    "CONTENT_TYPE_BINARY",
    "Intrinsics",
    "Image",
    "GripperSpec",
    "PlanRequest",
    "RectPx",
    "RuleFailureInfo",
    "GraspInfo",
    "CandidateInfo",
    "PlanResponse",
    "ErrorInfo",
    "GraspError",
    "TransportError",
    "ConnectionError_",
    "Timeout",
    "PlanningError",
    "InvalidRequest",
    "SchemaError",
    "StreamResult",
    "FrameStream",
    "AsyncFrameStream",
]


def __getattr__(name: str) -> Any:
    """``FrameStream`` / ``AsyncFrameStream`` (what ``GraspClient.stream`` returns), loaded on first use:
    they need the Zenoh transport's module, which ``import fuzzygrasp.client`` does not load."""
    if name in ("FrameStream", "AsyncFrameStream"):
        from fuzzygrasp.client import _framestream  # noqa: PLC0415 - lazy on purpose: `import client` stays light

        return getattr(_framestream, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
