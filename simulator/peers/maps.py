"""scikit-image's ``filters.gaussian`` and ``feature.peak_local_max``, in numpy and OpenCV.

The learned peers' published post-processing calls these two; the simulator does
not depend on scikit-image, so they are re-implemented here to its defaults:
the Gaussian is ``scipy.ndimage.gaussian_filter`` with ``mode="nearest"`` and
``truncate=4.0`` (radius ``int(4 sigma + 0.5)``, weights ``exp(-x^2 / 2 sigma^2)``
normalised, separable); the peaks are the pixels equal to the maximum of their
``(2 d + 1)^2`` window, strictly above the threshold, at least ``d`` pixels from
every border, ranked by value (ties in row-major order), and greedily kept at
Chebyshev distance >= ``d`` from every stronger kept peak (``ensure_spacing``,
``p_norm=inf``). A constant image has no peak.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["gaussian_kernel", "gaussian_nearest", "peak_local_max"]


def gaussian_kernel(sigma: float, truncate: float = 4.0) -> np.ndarray:
    """The 1-D kernel ``scipy.ndimage.gaussian_filter`` uses: radius ``int(truncate * sigma + 0.5)``, sum 1."""
    if not (math.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma: must be a finite number > 0, got {sigma!r}")
    if not (math.isfinite(truncate) and truncate > 0):
        raise ValueError(f"truncate: must be a finite number > 0, got {truncate!r}")
    r = int(truncate * sigma + 0.5)
    x = np.arange(-r, r + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / sigma) ** 2)
    return k / k.sum()


def gaussian_nearest(image: np.ndarray, sigma: float, truncate: float = 4.0) -> np.ndarray:
    """Separable Gaussian blur of a 2-D map with edge replication (skimage's default), float64 out."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 2 or img.size == 0:
        raise ValueError(f"image: must be a non-empty 2-D map, got shape {img.shape}")
    k = gaussian_kernel(sigma, truncate)
    return cv2.sepFilter2D(img, cv2.CV_64F, k, k, borderType=cv2.BORDER_REPLICATE)


def peak_local_max(
    image: np.ndarray, min_distance: int, threshold_abs: float, num_peaks: int | None = None
) -> np.ndarray:
    """(row, col) of the local maxima, strongest first, as an ``(n, 2)`` int array (module doc).

    ``exclude_border`` is skimage's default (``True``: a band of ``min_distance``
    pixels); ``num_peaks=None`` keeps every peak.
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 2 or img.size == 0:
        raise ValueError(f"image: must be a non-empty 2-D map, got shape {img.shape}")
    if int(min_distance) != min_distance or min_distance < 1:
        raise ValueError(f"min_distance: must be an integer >= 1, got {min_distance!r}")
    if num_peaks is not None and (int(num_peaks) != num_peaks or num_peaks < 1):
        raise ValueError(f"num_peaks: must be an integer >= 1 or None, got {num_peaks!r}")
    d = int(min_distance)
    size = 2 * d + 1
    # the window's maximum; replicated borders change nothing for a maximum
    window_max = cv2.dilate(img, np.ones((size, size), np.uint8), borderType=cv2.BORDER_REPLICATE)
    mask = img == window_max
    if mask.all():
        return np.zeros((0, 2), dtype=np.int64)
    mask &= img > threshold_abs
    mask[:d] = False
    mask[-d:] = False
    mask[:, :d] = False
    mask[:, -d:] = False
    rows, cols = np.nonzero(mask)
    order = np.argsort(-img[rows, cols], kind="stable")
    kept: list[tuple[int, int]] = []
    for r, c in zip(rows[order].tolist(), cols[order].tolist(), strict=True):
        if all(max(abs(r - kr), abs(c - kc)) >= d for kr, kc in kept):
            kept.append((r, c))
            if num_peaks is not None and len(kept) >= num_peaks:
                break
    return np.asarray(kept, dtype=np.int64).reshape(-1, 2)
