"""Per-object precomputation shared by rectangles, quality and pose (speed only, no method decisions).

``ObjectView`` holds one object's full-frame mask, the mask the plates must
avoid (the union of all objects), the depth image, the object's pixel
coordinates, and the outward outline normals of its mask on a small crop
(computed once per object with a separable 7x7 filter, so S(R) needs only
look-ups at its contacts). All look-ups clip coordinates into the image: a
point beyond the image reads the border pixel, i.e. an object cut by the
border is assumed to continue beyond it (conservative for the plates).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ObjectView", "unit_grid", "NORMAL_RADIUS_PX"]

NORMAL_RADIUS_PX = 3
_KX = np.arange(-NORMAL_RADIUS_PX, NORMAL_RADIUS_PX + 1, dtype=np.float32)
_KONE = np.ones(2 * NORMAL_RADIUS_PX + 1, np.float32)
_GRIDS: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def unit_grid(ns: int, nt: int) -> tuple[np.ndarray, np.ndarray]:
    """Flattened ns x nt grid coordinates (s, t), each in [-0.5, 0.5]; cached."""
    key = (ns, nt)
    g = _GRIDS.get(key)
    if g is None:
        s = np.linspace(-0.5, 0.5, ns)
        t = np.linspace(-0.5, 0.5, nt)
        g = (np.repeat(s, nt), np.tile(t, ns))
        _GRIDS[key] = g
    return g


class ObjectView:
    """One object of one frame, ready for fast look-ups (see module doc)."""

    def __init__(self, mask: np.ndarray, depth_m: np.ndarray, collide_mask: np.ndarray | None = None):
        self.mask = mask
        self.depth = depth_m
        self.collide = mask if collide_mask is None else collide_mask
        self.h, self.w = mask.shape
        self.flat = np.flatnonzero(mask)
        self.mask_flat = mask.reshape(-1)
        self.depth_flat = depth_m.reshape(-1)
        self.collide_flat = self.collide.reshape(-1)
        self._grad = None

    # -- look-ups -------------------------------------------------------------
    def index(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest pixel indices (iu, iv), clipped into the image."""
        iu = (np.minimum(np.maximum(u, 0.0), self.w - 1) + 0.5).astype(np.intp)
        iv = (np.minimum(np.maximum(v, 0.0), self.h - 1) + 0.5).astype(np.intp)
        return iu, iv

    def flat_index(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Row-major flat index of the nearest pixel, clipped into the image."""
        iu = (np.minimum(np.maximum(u, 0.0), self.w - 1) + 0.5).astype(np.intp)
        iv = (np.minimum(np.maximum(v, 0.0), self.h - 1) + 0.5).astype(np.intp)
        iv *= self.w
        iv += iu
        return iv

    def outline_normals(self, iu: np.ndarray, iv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Outward outline normal (nu, nv) at integer pixels, and a validity flag.

        The normal is minus the sum of the offsets to the object pixels in the
        (2r+1)^2 window (the direction away from the local centroid), r = 3.
        """
        if self._grad is None:
            self._build_grad()
        x0, y0, gx, gy = self._grad
        cu = np.minimum(np.maximum(iu - x0, 0), gx.shape[1] - 1)
        cv = np.minimum(np.maximum(iv - y0, 0), gx.shape[0] - 1)
        a = gx[cv, cu].astype(np.float64)
        b = gy[cv, cu].astype(np.float64)
        n = np.sqrt(a * a + b * b)
        ok = n > 1e-6
        inv = np.where(ok, -1.0 / np.where(ok, n, 1.0), 0.0)
        return a * inv, b * inv, ok

    def _build_grad(self) -> None:
        import cv2

        v, u = np.divmod(self.flat, self.w)
        r = NORMAL_RADIUS_PX + 1
        x0, x1 = max(int(u.min()) - r, 0), min(int(u.max()) + r + 1, self.w)
        y0, y1 = max(int(v.min()) - r, 0), min(int(v.max()) + r + 1, self.h)
        crop = self.mask[y0:y1, x0:x1].astype(np.float32)
        gx = cv2.sepFilter2D(crop, cv2.CV_32F, _KX, _KONE, borderType=cv2.BORDER_REPLICATE)
        gy = cv2.sepFilter2D(crop, cv2.CV_32F, _KONE, _KX, borderType=cv2.BORDER_REPLICATE)
        self._grad = (x0, y0, gx, gy)
