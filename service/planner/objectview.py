"""Per-object precomputation shared by rectangles, quality and pose (speed only, no method decisions).

:class:`ObjectView` holds one object's mask (also as uint8 for ``cv2.remap``),
the mask the plates must avoid (the union of all objects, or every raised surface),
what else lies where the gripper closes, the depth image, the
object's pixel indices and, once built, its outward outline-normal field (one
separable 7x7 filter over the object's crop). Every look-up clips into the
image: a point beyond it reads the border pixel, i.e. an object cut by the
border is assumed to continue beyond it (conservative for the plates).
"""

from __future__ import annotations

import numpy as np

from ._cache import BoundedCache

__all__ = ["ObjectView", "flat_in_box", "unit_grid", "NORMAL_RADIUS_PX"]

NORMAL_RADIUS_PX = 3
_KX = np.arange(-NORMAL_RADIUS_PX, NORMAL_RADIUS_PX + 1, dtype=np.float32)
_KONE = np.ones(2 * NORMAL_RADIUS_PX + 1, np.float32)
_GRIDS: BoundedCache[tuple[int, int], tuple[np.ndarray, np.ndarray]] = BoundedCache(256)
_GRIDS2: BoundedCache[tuple[int, int], np.ndarray] = BoundedCache(256)
_PLATE_GRIDS: BoundedCache[tuple[int, int], np.ndarray] = BoundedCache(256)
_WDY, _WDX = (
    a.reshape(-1) for a in np.mgrid[-NORMAL_RADIUS_PX : NORMAL_RADIUS_PX + 1, -NORMAL_RADIUS_PX : NORMAL_RADIUS_PX + 1]
)
_DIRECT_MAX = 256  # up to this many pixels, windows are summed directly (one rectangle's contacts)
_WXY = np.stack([_WDX, _WDY], axis=1).astype(np.float64)  # window offsets (dx, dy) as the weights of gx, gy


def flat_in_box(mask: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """``np.flatnonzero(mask)`` when every True pixel lies in ``box`` = (y0, y1, x0, x1), half-open (sorted, intp)."""
    y0, y1, x0, x1 = box
    nz = np.flatnonzero(mask[y0:y1, x0:x1])
    if x1 - x0 == mask.shape[1]:
        return nz + y0 * mask.shape[1]
    r, c = np.divmod(nz, x1 - x0)
    r += y0
    r *= mask.shape[1]
    r += c
    r += x0
    return r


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

    def __init__(
        self,
        mask: np.ndarray,
        depth_m: np.ndarray,
        collide_mask: np.ndarray | None = None,
        flat: np.ndarray | None = None,
        box: tuple[int, int, int, int] | None = None,
        others: np.ndarray | None = None,
    ):
        """``flat``: the mask's sorted row-major pixel indices when the caller has them (else computed);
        ``box``: (y0, y1, x0, x1), half-open, a box holding every mask pixel: ``flat`` is then found in it;
        ``others``: what is not this object but stands where the gripper closes (``obstacles``), or None."""
        self.mask = mask
        self.depth = depth_m
        self.collide = mask if collide_mask is None else collide_mask
        self.h, self.w = mask.shape
        self.wh_max = np.array([self.w - 1, self.h - 1], np.float32)
        self._wh_max64 = np.array([self.w - 1.0, self.h - 1.0])
        self._flat_w = np.array([1.0, float(self.w)])
        if flat is None:
            flat = np.flatnonzero(mask) if box is None else flat_in_box(mask, box)
        self.flat = flat
        self.mask_flat = mask.reshape(-1)
        self.depth_flat = depth_m.reshape(-1)
        self.collide_flat = self.collide.reshape(-1)
        self.others_flat = None if others is None else others.reshape(-1)
        self._grad: tuple[int, int, np.ndarray, np.ndarray] | None = None
        self._mask_u8: np.ndarray | None = None

    @property
    def mask_u8(self) -> np.ndarray:
        """The object mask as a contiguous uint8 0/1 image (a view when the mask is a contiguous bool array)."""
        m8 = self._mask_u8
        if m8 is None:
            m = self.mask
            if m.dtype == np.bool_ and m.flags.c_contiguous:
                m8 = m.view(np.uint8)
            else:
                m8 = np.ascontiguousarray(m != 0, dtype=np.uint8)
            self._mask_u8 = m8
        return m8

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

    def grid_index(self, center, c: float, s: float, s_range, t_range, ns: int, nt: int) -> np.ndarray:
        """Flat (row-major) indices of the nearest pixels of an ns x nt grid, clipped into the image.

        s runs along the direction (c, s) over ``s_range``, t along (-s, c)
        over ``t_range`` (pixels), as :func:`rect_grid` of ``rectangles``;
        the pixel is ``floor(x + 0.5)`` clipped into the image (a point
        beyond the image reads the border pixel) -- the pixels
        :meth:`flat_index` picks, with one (n, 2) x (2, 2) product instead of
        per-coordinate arithmetic.
        """
        s0, s1 = s_range
        t0, t1 = t_range
        ms, ds = 0.5 * (s0 + s1), s1 - s0
        mt, dt = 0.5 * (t0 + t1), t1 - t0
        m = np.array([[ds * c, ds * s], [-dt * s, dt * c]])
        uv = np.dot(unit_grid2(ns, nt), m)
        uv += (center[0] + ms * c - mt * s + 0.5, center[1] + ms * s + mt * c + 0.5)
        np.floor(uv, out=uv)
        np.maximum(uv, 0.0, out=uv)
        np.minimum(uv, self._wh_max64, out=uv)
        return np.dot(uv, self._flat_w).astype(np.intp)

    def plates_index(
        self, center, c: float, s: float, half_width: float, thickness: float, length: float, ns: int, nt: int
    ) -> np.ndarray:
        """:meth:`grid_index` of both plates' footprints at once, shape (2, ns * nt): the -opening plate, then +.

        Plate ``sgn``: s over ``sgn * (half_width .. half_width + thickness)``,
        t over ``-length/2 .. length/2`` -- the grids ``plate_overlap`` samples.
        """
        key = (ns, nt)
        g = _PLATE_GRIDS.get(key)
        if g is None:
            gs, gt = unit_grid(ns, nt)
            one = np.ones_like(gs)
            g = _PLATE_GRIDS[key] = np.concatenate([np.stack([-gs, gt, -one], axis=1), np.stack([gs, gt, one], axis=1)])
        mid = half_width + 0.5 * thickness
        m = np.array([[thickness * c, thickness * s], [-length * s, length * c], [mid * c, mid * s]])
        uv = np.dot(g, m)
        uv += (center[0] + 0.5, center[1] + 0.5)
        np.floor(uv, out=uv)
        np.maximum(uv, 0.0, out=uv)
        np.minimum(uv, self._wh_max64, out=uv)
        return np.dot(uv, self._flat_w).astype(np.intp).reshape(2, -1)

    def outline_normals(self, iu: np.ndarray, iv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Outward outline normal (nu, nv) at integer pixels, and a validity flag.

        The normal is minus the sum of the offsets to the object pixels in the
        (2r+1)^2 window (the direction away from the local centroid), r = 3.
        """
        x0, y0, gx, gy = self._grad if self._grad is not None else self._build_grad()
        cu = np.minimum(np.maximum(iu - x0, 0), gx.shape[1] - 1)
        cv = np.minimum(np.maximum(iv - y0, 0), gx.shape[0] - 1)
        a = gx[cv, cu].astype(np.float64)
        b = gy[cv, cu].astype(np.float64)
        n = np.sqrt(a * a + b * b)
        ok = n > 1e-6
        inv = np.where(ok, -1.0 / np.where(ok, n, 1.0), 0.0)
        return a * inv, b * inv, ok

    def outline_gradient(self, iu: np.ndarray, iv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Window offset sums (gx, gy), float64, at integer pixels: the field :meth:`outline_normals` uses.

        Minus this is the outward outline normal, unnormalised; zero where it
        is undefined. Computed directly from the (2r+1)^2 windows of the
        requested pixels (a window beyond the image reads the border pixel,
        as the filter's replicated border does) when there are few of them,
        so S(R) of one rectangle need not filter the whole object crop; from
        the filtered crop otherwise. The same integers either way.
        """
        if self._grad is not None or iu.size > _DIRECT_MAX:  # many pixels: filter the crop once, then look up
            x0, y0, gx, gy = self._grad if self._grad is not None else self._build_grad()
            cu = np.minimum(np.maximum(iu - x0, 0), gx.shape[1] - 1)
            cv = np.minimum(np.maximum(iv - y0, 0), gx.shape[0] - 1)
            cf = cv * gx.shape[1] + cu
            return gx.reshape(-1)[cf].astype(np.float64), gy.reshape(-1)[cf].astype(np.float64)
        r = NORMAL_RADIUS_PX
        if int(iu.min()) < r or int(iv.min()) < r or int(iu.max()) > self.w - 1 - r or int(iv.max()) > self.h - 1 - r:
            u = np.minimum(np.maximum(iu[:, None] + _WDX, 0), self.w - 1)
            v = np.minimum(np.maximum(iv[:, None] + _WDY, 0), self.h - 1)
            idx = v * self.w + u
        else:
            idx = (iv * self.w + iu)[:, None] + (_WDY * self.w + _WDX)
        g = np.dot(self.mask_u8.reshape(-1)[idx].astype(np.float64), _WXY)
        return g[:, 0], g[:, 1]

    def _build_grad(self) -> tuple[int, int, np.ndarray, np.ndarray]:
        import cv2

        u = self.flat % self.w
        r = NORMAL_RADIUS_PX + 1
        x0, x1 = max(int(u.min()) - r, 0), min(int(u.max()) + r + 1, self.w)
        y0, y1 = (
            max(int(self.flat[0]) // self.w - r, 0),
            min(int(self.flat[-1]) // self.w + r + 1, self.h),
        )  # flat is sorted
        crop = self.mask_u8[y0:y1, x0:x1]  # 0/1; the filters output float32
        gx = cv2.sepFilter2D(crop, cv2.CV_32F, _KX, _KONE, borderType=cv2.BORDER_REPLICATE)
        gy = cv2.sepFilter2D(crop, cv2.CV_32F, _KONE, _KX, borderType=cv2.BORDER_REPLICATE)
        self._grad = (x0, y0, gx, gy)
        return self._grad
