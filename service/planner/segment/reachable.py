"""What a top-down gripper reaches of an object: the band below its top.

Decision (beyond the paper, whose objects were flat): the plates come down along the
support's normal and reach ``finger_depth_m`` below the object's top (the 95th
percentile of its heights above the support), so only that band can be gripped, and
only things higher than the finger tips can hit a plate. See docs/decisions.md,
"Segmentation".
"""

from __future__ import annotations

import numpy as np

from .._quantile import percentiles

__all__ = ["reachable_top", "reachable_top_pixels"]


def reachable_top(
    mask: np.ndarray, height_m: np.ndarray | None, finger_depth_m: float, min_px: int, collide: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of an object a gripper coming down on it can reach, and what its plates can hit.

    Returns ``(band, collide_band)`` (H x W bool each) or ``None`` (use the whole mask).
    ``band``: the pixels of ``mask`` higher than ``top - finger_depth_m`` (``top``: the
    95th percentile of their heights ``height_m``, robust to a few flying pixels), plus
    its pixels of invalid depth (unknown: kept, as segmentation kept them); an upright
    box seen obliquely gives its top face and the side's top strip, not the whole side.
    ``collide_band``: the band plus the pixels of ``collide`` (all objects) outside
    ``mask`` that are not below the band's floor -- a neighbour lower than the finger
    tips is passed over. ``None`` when there are no heights, when the band is the whole
    object (a flat one) or has fewer than ``min_px`` pixels.
    """
    if height_m is None:
        return None
    hv = height_m[mask]
    ok = np.isfinite(hv)
    if np.count_nonzero(ok) < 10:
        return None
    floor = np.float32(percentiles(hv[ok], (95.0,))[0] - finger_depth_m)
    if not np.any(hv[ok] <= floor):
        return None
    band = mask & ~(height_m <= floor)  # NaN compares False: invalid depth stays
    if np.count_nonzero(band) < min_px:
        return None
    if collide is None or collide is mask:
        return band, band
    return band, (collide & ~mask & ~(height_m <= floor)) | band


def reachable_top_pixels(
    shape: tuple[int, int], flat: np.ndarray, hv: np.ndarray, finger_depth_m: float, min_px: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`reachable_top` of one object alone (nothing else to collide with), from its pixels' heights.

    ``flat``: the object's row-major pixel indices in an image of ``shape``;
    ``hv``: their heights (NaN = invalid depth). Returns ``(band, band_flat)``
    (H x W bool and its pixel indices) or ``None``, with the same rules as
    :func:`reachable_top`, at the cost of the object's pixels, not the frame's.
    """
    ok = hv[hv == hv]
    if ok.size < 10:
        return None
    if float(np.fmax.reduce(ok)) - float(np.fmin.reduce(ok)) <= finger_depth_m:
        return None  # flat: nothing can lie below the floor (the cheap common case)
    k = 0.95 * (ok.size - 1)  # np.percentile's linear 95th percentile, by partition
    k0 = int(k)
    k1 = min(k0 + 1, ok.size - 1)
    p = np.partition(ok, (k0, k1))
    floor = np.float32(float(p[k0]) + (k - k0) * (float(p[k1]) - float(p[k0])) - finger_depth_m)
    below = hv <= floor  # NaN compares False: invalid depth stays
    if not below.any():
        return None
    band_flat = flat[~below]
    if band_flat.size < min_px:
        return None
    band = np.zeros(shape[0] * shape[1], bool)
    band[band_flat] = True
    return band.reshape(shape), band_flat
