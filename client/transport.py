"""The transports behind :class:`fuzzygrasp.client.GraspClient`, for benchmarks and custom clients.

Most code wants :class:`~fuzzygrasp.client.GraspClient`. These take already encoded request
bytes (:func:`fuzzygrasp.client.schema.encode_request`) and a monotonic deadline.
"""

from __future__ import annotations

from fuzzygrasp.client._http import HttpTransport
from fuzzygrasp.client._zenoh import ShmRefWriter, ShmWriter, ZenohTransport

__all__ = ["HttpTransport", "ShmRefWriter", "ShmWriter", "ZenohTransport"]
