"""Upload slots: shared memory an HTTP body is read into as it arrives, then handed to a worker by index.

Decided here:

* A pool of slots of its own, apart from the workers' slots: a slow upload
  holds an upload slot, never a worker. When none is free (or the body is
  bigger than a slot) the request takes the copying path (its chunks are
  copied into the worker's slot at dispatch): slower, not refused.
* Anonymous memory (``memfd_create``), never a name in ``/dev/shm``: the
  descriptors go to each worker over its pipe (``SCM_RIGHTS``) when it is
  ready, so nothing is left behind when the service is killed, and a
  restarted worker gets them again.
* The pages are touched once when a slot is made, so no upload pays the
  first-touch faults.
* A slot is free again when its request's future is done (the reply came, the
  worker died, the watchdog stopped it, or shutdown): the worker reads its
  request only before it replies.
"""

from __future__ import annotations

import mmap
import os
import threading
from typing import Any

__all__ = ["Upload", "UploadSlots"]


class Upload:
    """One slot taken for one body: :meth:`write` the chunks in order, then submit it to the pool."""

    __slots__ = ("index", "nbytes", "_buf", "_slots")

    _slots: UploadSlots | None

    def __init__(self, slots: UploadSlots, index: int, buf: memoryview) -> None:
        self._slots = slots
        self.index = index
        self._buf = buf
        self.nbytes = 0

    def write(self, chunk: bytes) -> bool:
        """Append ``chunk``; False (nothing written) when it does not fit."""
        end = self.nbytes + len(chunk)
        if end > len(self._buf):
            return False
        self._buf[self.nbytes : end] = chunk
        self.nbytes = end
        return True

    def view(self) -> memoryview:
        """The bytes written so far (valid until :meth:`release`)."""
        return self._buf[: self.nbytes]

    def release(self) -> None:
        """Give the slot back (idempotent); this object cannot write any more."""
        slots, self._slots = self._slots, None
        if slots is not None:
            try:
                self._buf.release()
            except BufferError:  # a view() still alive (the copying path): it dies with its job
                pass
            slots._give_back(self.index)

    def done_with(self, _future: Any) -> None:
        """A future's done callback: release the slot."""
        self.release()


class UploadSlots:
    """``count`` anonymous shared-memory slots of ``size`` bytes each.

    :meth:`take` never raises: None means "copy the body instead".
    """

    def __init__(self, count: int, size: int) -> None:
        self.size = size
        self._fds: list[int] = []
        self._maps: list[mmap.mmap] = []
        self._free: list[int] = []
        self._lock = threading.Lock()
        self.disabled = ""  # why no slot could be made ("" when they were)
        try:
            for i in range(count):
                fd = os.memfd_create(f"grasp-upload-{i}", os.MFD_CLOEXEC)
                self._fds.append(fd)
                os.ftruncate(fd, size)
                m = mmap.mmap(fd, size)
                m.write(bytes(size))  # touch every page once
                self._maps.append(m)
                self._free.append(i)
        except (OSError, AttributeError) as e:  # no memfd on this system, no memory: the copying path serves
            self.close()
            self.disabled = f"{type(e).__name__}: {e}"

    @property
    def fds(self) -> list[int]:
        """The slots' descriptors, in index order (what a worker maps)."""
        return list(self._fds)

    def take(self, nbytes: int) -> Upload | None:
        """A free slot for a body of ``nbytes``, or None (too big, none free, closed)."""
        if nbytes > self.size:
            return None
        with self._lock:
            if not self._free:
                return None
            i = self._free.pop()
        return Upload(self, i, memoryview(self._maps[i]))

    def free_count(self) -> int:
        with self._lock:
            return len(self._free)

    def _give_back(self, index: int) -> None:
        with self._lock:
            if index < len(self._maps) and index not in self._free:
                self._free.append(index)

    def close(self) -> None:
        with self._lock:
            self._free.clear()
            maps, self._maps = self._maps, []
            fds, self._fds = self._fds, []
        for m in maps:
            try:
                m.close()
            except BufferError:  # an Upload's view is still alive: the mapping goes with it
                pass
        for fd in fds:
            os.close(fd)
