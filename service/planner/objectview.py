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
_GRIDS2: dict[tuple[int, int], np.ndarray] = {}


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


def unit_grid2(ns: int, nt: int) -> np.ndarray:
    """:func:`unit_grid` as one (ns * nt, 2) array of (s, t) rows; cached."""
    key = (ns, nt)
    g = _GRIDS2.get(key)
    if g is None:
        g = _GRIDS2[key] = np.ascontiguousarray(np.stack(unit_grid(ns, nt), axis=1))
    return g


class ObjectView:
    """One object of one frame, ready for fast look-ups (see module doc)."""

    def __init__(self, mask: np.ndarray, depth_m: np.ndarray, collide_mask: np.ndarray | None = None):
        self.mask = mask
        self.depth = depth_m
        self.collide = mask if collide_mask is None else collide_mask
        self.h, self.w = mask.shape
        self.wh_max = np.array([self.w - 1, self.h - 1], np.float32)
        self.flat = np.flatnonzero(mask)
        self.mask_flat = mask.reshape(-1)
        self.depth_flat = depth_m.reshape(-1)
        self.collide_flat = self.collide.reshape(-1)
        self._grad = None
        self._mask_u8 = None
        self._collide_u8 = None
        self._depth_c = None

    @property
    def mask_u8(self) -> np.ndarray:
        """The object mask as a contiguous uint8 0/1 image (a view when the mask is a contiguous bool array)."""
        if self._mask_u8 is None:
            m = self.mask
            if m.dtype == np.bool_ and m.flags.c_contiguous:
                self._mask_u8 = m.view(np.uint8)
            else:
                self._mask_u8 = np.ascontiguousarray(m != 0, dtype=np.uint8)
        return self._mask_u8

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

    @property
    def collide_u8(self) -> np.ndarray:
        """The mask the plates must avoid, as a contiguous uint8 0/1 image."""
        if self.collide is self.mask:
            return self.mask_u8
        if self._collide_u8 is None:
            c = self.collide
            if c.dtype == np.bool_ and c.flags.c_contiguous:
                self._collide_u8 = c.view(np.uint8)
            else:
                self._collide_u8 = np.ascontiguousarray(c != 0, dtype=np.uint8)
        return self._collide_u8

    @property
    def depth_c(self) -> np.ndarray:
        """The depth image, contiguous float32/float64 (for ``cv2.remap``)."""
        if self._depth_c is None:
            d = self.depth
            if d.dtype not in (np.float32, np.float64):
                d = d.astype(np.float32)
            self._depth_c = np.ascontiguousarray(d)
        return self._depth_c

    def grid_map(self, center, c: float, s: float, s_range, t_range, ns: int, nt: int) -> np.ndarray:
        """Nearest pixels of an ns x nt grid as a (ns * nt, 1, 2) float32 map of integer (u, v), *not* clipped.

        s runs along the direction (c, s) over ``s_range``, t along (-s, c)
        over ``t_range`` (pixels), as :func:`rect_grid` of ``rectangles``;
        the pixel is ``floor(x + 0.5)``, and :meth:`lookup` clips it into the
        image (a point beyond the image reads the border pixel) -- exactly the
        pixels :meth:`flat_index` picks.
        """
        s0, s1 = s_range
        t0, t1 = t_range
        ms, ds = 0.5 * (s0 + s1), s1 - s0
        mt, dt = 0.5 * (t0 + t1), t1 - t0
        m = np.array([[ds * c, ds * s], [-dt * s, dt * c]])
        uv = np.dot(unit_grid2(ns, nt), m)
        uv += (center[0] + ms * c - mt * s + 0.5, center[1] + ms * s + mt * c + 0.5)
        np.floor(uv, out=uv)
        return uv.astype(np.float32).reshape(-1, 1, 2)

    @staticmethod
    def lookup(img: np.ndarray, pmap: np.ndarray) -> np.ndarray:
        """``img`` at the integer pixels of ``pmap`` (from :meth:`grid_map`), clipped into the image; flat."""
        import cv2

        return cv2.remap(img, pmap, None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE).reshape(-1)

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

    def outline_gradient(self, iu: np.ndarray, iv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Window offset sums (gx, gy), float32, at *object* pixels (inside the crop, so not clipped).

        Minus this is the outward outline normal, unnormalised; zero where it is undefined.
        """
        if self._grad is None:
            self._build_grad()
        x0, y0, gx, gy = self._grad
        cf = (iv - y0) * gx.shape[1] + (iu - x0)
        return gx.reshape(-1)[cf], gy.reshape(-1)[cf]

    def _build_grad(self) -> None:
        import cv2

        u = self.flat % self.w
        r = NORMAL_RADIUS_PX + 1
        x0, x1 = max(int(u.min()) - r, 0), min(int(u.max()) + r + 1, self.w)
        y0, y1 = max(int(self.flat[0]) // self.w - r, 0), min(int(self.flat[-1]) // self.w + r + 1, self.h)  # flat is sorted
        crop = self.mask_u8[y0:y1, x0:x1]  # 0/1; the filters output float32
        gx = cv2.sepFilter2D(crop, cv2.CV_32F, _KX, _KONE, borderType=cv2.BORDER_REPLICATE)
        gy = cv2.sepFilter2D(crop, cv2.CV_32F, _KONE, _KX, borderType=cv2.BORDER_REPLICATE)
        self._grad = (x0, y0, gx, gy)
