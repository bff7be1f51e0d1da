"""Frames from three topics: colour and depth paired by header stamp, camera info alongside; latest frame wins.

:class:`StampPairer` keeps the newest ``keep`` colour and depth messages; a colour and a depth whose
stamps differ by at most ``slop_ns`` (0: equal, as the RealSense driver stamps an aligned pair) make a
frame with a camera info: once one camera info has carried a colour image's stamp (the camera stamps
them together, as the RealSense driver does), each pair waits for the info of its own stamp (zenoh
may deliver the three topics in any order, and a frame never gets another frame's intrinsics);
until then, the newest info serves (a camera that publishes its info on its own clock). Emitting
the newest complete pair discards every older colour and depth, so a late message never makes a
stale frame. With ``needs_info=False`` it pairs colour and depth alone (the empty-table images).
:class:`LatestSlot` hands frames to the planner: a new frame replaces one not yet taken (counted in
``dropped``), so planning always starts on the newest.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

__all__ = ["Paired", "StampPairer", "LatestSlot"]

T = TypeVar("T")


@dataclass(frozen=True)
class Paired:
    """A colour and depth pair (stamps in ns) with the camera info to plan it with."""

    stamp_ns: int
    color: Any
    depth: Any
    camera_info: Any


class StampPairer:
    """Thread-safe; ``add_*`` return a :class:`Paired` when the message completes one, else None."""

    def __init__(self, slop_ns: int = 0, keep: int = 8, *, needs_info: bool = True) -> None:
        if slop_ns < 0 or keep < 1:
            raise ValueError(f"slop_ns must be >= 0 and keep >= 1, got {slop_ns}, {keep}")
        self.slop_ns, self.keep, self.needs_info = int(slop_ns), int(keep), bool(needs_info)
        self._color: OrderedDict[int, Any] = OrderedDict()
        self._depth: OrderedDict[int, Any] = OrderedDict()
        self._info: OrderedDict[int, Any] = OrderedDict()
        self._info_stamped = False  # a camera info has carried a colour image's stamp
        self._lock = threading.Lock()

    def _store(self, buf: OrderedDict[int, Any], stamp_ns: int, msg: Any) -> None:
        buf[stamp_ns] = msg
        buf.move_to_end(stamp_ns)
        while len(buf) > self.keep:
            buf.popitem(last=False)

    def add_color(self, stamp_ns: int, msg: Any) -> Paired | None:
        with self._lock:
            self._store(self._color, stamp_ns, msg)
            return self._match()

    def add_depth(self, stamp_ns: int, msg: Any) -> Paired | None:
        with self._lock:
            self._store(self._depth, stamp_ns, msg)
            return self._match()

    def add_camera_info(self, stamp_ns: int, msg: Any) -> Paired | None:
        with self._lock:
            self._store(self._info, stamp_ns, msg)
            return self._match()

    def _match(self) -> Paired | None:
        if self.needs_info and not self._info:
            return None
        for c in sorted(self._color, reverse=True):
            d = min(self._depth, key=lambda s: abs(s - c), default=None)
            if d is None or abs(d - c) > self.slop_ns:
                continue
            info = self._info.get(c)
            if info is not None:
                self._info_stamped = True
            elif self.needs_info:
                if self._info_stamped:
                    continue  # its own info is on the way
                info = self._info[next(reversed(self._info))]
            out = Paired(c, self._color[c], self._depth[d], info)
            newest = max(c, d)
            for buf in (self._color, self._depth):
                for s in [s for s in buf if s <= newest]:
                    del buf[s]
            return out
        return None


class LatestSlot(Generic[T]):
    """A one-item mailbox: ``put`` replaces what is waiting; ``take`` blocks until an item or ``close``."""

    def __init__(self) -> None:
        self._item: T | None = None
        self._cond = threading.Condition()
        self._closed = False
        self.dropped = 0

    def put(self, item: T) -> bool:
        """Offer ``item``; True when it replaced one that was never taken."""
        with self._cond:
            replaced = self._item is not None
            if replaced:
                self.dropped += 1
            self._item = item
            self._cond.notify()
            return replaced

    def take(self, timeout_s: float | None = None) -> T | None:
        """The waiting item, or None after ``timeout_s`` or once closed."""
        with self._cond:
            self._cond.wait_for(lambda: self._item is not None or self._closed, timeout_s)
            item, self._item = self._item, None
            return item

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()
