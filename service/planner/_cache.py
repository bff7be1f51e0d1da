"""A bounded least-recently-used mapping: the one cache type of the planner.

Decision (hardening): every cache keyed by request values (intrinsics, image
sizes, weights, ``n_pairs``...) holds at most ``maxsize`` entries, so a
long-lived worker fed varying cameras and parameters stays the same size.
Values are treated as read-only by their users.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Hashable
from typing import Generic, TypeVar

__all__ = ["BoundedCache"]

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class BoundedCache(Generic[K, V]):
    """``get`` / ``[key] = value`` / ``in`` / ``len``; the least recently used entry goes first when full."""

    def __init__(self, maxsize: int) -> None:
        if maxsize < 1:
            raise ValueError("maxsize must be >= 1")
        self.maxsize = maxsize
        self._d: OrderedDict[K, V] = OrderedDict()

    def get(self, key: K, default: V | None = None) -> V | None:
        d = self._d
        if key in d:
            d.move_to_end(key)
            return d[key]
        return default

    def __getitem__(self, key: K) -> V:
        v = self._d[key]
        self._d.move_to_end(key)
        return v

    def __setitem__(self, key: K, value: V) -> None:
        d = self._d
        d[key] = value
        d.move_to_end(key)
        while len(d) > self.maxsize:
            d.popitem(last=False)

    def __contains__(self, key: object) -> bool:
        return key in self._d

    def __len__(self) -> int:
        return len(self._d)

    def clear(self) -> None:
        self._d.clear()
