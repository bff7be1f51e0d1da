"""Percentiles of small arrays: numpy's default (linear) method by one partition.

Decision (speed only, same values): ``np.percentile``'s general machinery costs tens of
microseconds a call, more than the partition it needs, and the planner takes a few
percentiles per object and per grasp. :func:`percentiles` gives the same floats, in
the array's dtype (float32 arithmetic for float32 heights, as numpy's).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["percentiles"]


def percentiles(x: np.ndarray, qs: tuple[float, ...]) -> list[np.floating]:
    """``np.percentile(x, q)`` for each ``q`` of ``qs`` (0..100) of a non-empty 1-D array without NaN,
    bit for bit, as numpy scalars of ``x``'s dtype."""
    n = x.size
    spots = []
    for q in qs:
        vi = (n - 1) * (q / 100)
        lo = min(math.floor(vi), n - 1)
        spots.append((vi, lo, min(lo + 1, n - 1)))
    p = np.partition(x, sorted({k for _, lo, hi in spots for k in (lo, hi)}))
    out = []
    for vi, lo, hi in spots:
        a, b = p[lo], p[hi]
        g = vi - lo
        out.append(b - (b - a) * (1 - g) if g >= 0.5 else a + (b - a) * g)
    return out
