"""Scratch arrays of the single-frame segmentation, reused from one frame to the next.

Decision (speed only, same values): the per-pixel temporaries of a frame (float32 colour
planes, height terms, boolean tests) are written into arrays kept across calls instead of
fresh ones, so a frame neither allocates nor page-faults them anew. A call takes a
:class:`Scratch` from a free list and gives it back when done (``with scratch() as s``), so
plans running at the same time in several threads never share one; at most
:data:`MAX_KEPT` are kept. Each holds one array per name and dtype, grown to the largest
working grid seen (the segmentation decimates frames to about 640 px across). Nothing
written in one escapes the call that holds it. See docs/decisions.md, "Segmentation".
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MAX_KEPT", "Scratch", "scratch"]

MAX_KEPT = 4  # scratch sets kept for reuse (one per plan running at the same time)


class Scratch:
    """``array(name, shape, dtype)``: a C-contiguous array of that shape, its contents undefined."""

    def __init__(self) -> None:
        self._bufs: dict[tuple[str, np.dtype], np.ndarray] = {}

    def array(self, name: str, shape: tuple[int, ...], dtype: type | np.dtype) -> np.ndarray:
        dt = np.dtype(dtype)
        n = math.prod(shape)
        key = (name, dt)
        buf = self._bufs.get(key)
        if buf is None or buf.size < n:
            buf = self._bufs[key] = np.empty(n, dt)
        return buf[:n].reshape(shape)

    def __enter__(self) -> Scratch:
        return self

    def __exit__(self, *exc: object) -> None:
        if len(_FREE) < MAX_KEPT:
            _FREE.append(self)  # list.append and list.pop are atomic under the GIL


_FREE: list[Scratch] = []


def scratch() -> Scratch:
    """A scratch set for one call, given back on leaving its ``with`` block."""
    try:
        return _FREE.pop()
    except IndexError:
        return Scratch()
