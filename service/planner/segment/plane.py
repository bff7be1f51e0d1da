"""The one plane fit of the segmentation: RANSAC on a grid of depth samples, then least squares.

Decision: the empty table of a background frame and the support of a single frame
are fitted the same way -- back-projected samples on a regular pixel grid, three-point
hypotheses voted for by centre-weighted inliers (tolerance 4 mm + 0.8 % of the median
depth), planes more than ~70 degrees from the optical axis refused, the winner refitted
by least squares on its inliers. A :class:`RansacSpec` gives each caller its sample
count, hypotheses and scoring precision. See docs/decisions.md, "Segmentation".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._cache import BoundedCache
from ..types import CameraIntrinsics
from ._scratch import scratch

__all__ = [
    "MIN_NORMAL_Z",
    "RansacSpec",
    "GridSamples",
    "PlaneFit",
    "back_project",
    "sample_grid",
    "fit_plane",
    "refit_plane",
]

MIN_NORMAL_Z = 0.34  # |cos| of the angle between a plane's normal and the optical axis (~70 degrees)
_MIN_VALID_SAMPLES = 50
_MIN_INLIERS = 20


@dataclass(frozen=True)
class RansacSpec:
    """How one caller fits: about ``samples`` depth pixels on a grid, ``hypotheses`` three-point planes,
    residuals and votes computed in ``score_dtype`` (``np.float64`` or ``np.float32``)."""

    samples: int
    hypotheses: int
    score_dtype: type = np.float64

    def __post_init__(self) -> None:
        for name in ("samples", "hypotheses"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"RansacSpec.{name} must be an integer >= 1, got {getattr(self, name)!r}")
        if self.score_dtype not in (np.float64, np.float32):
            raise ValueError(f"RansacSpec.score_dtype must be np.float64 or np.float32, got {self.score_dtype!r}")


class GridSamples(NamedTuple):
    """The valid depth samples of a regular pixel grid.

    ``rows_px``/``cols_px``: the grid's image rows and columns (int); ``valid``: which grid
    pixels have depth (len(rows) x len(cols)); per valid sample, row-major: ``u_px``, ``v_px``
    (float64), ``points_m`` (N x 3, camera frame) and ``weights`` (centre weights, N).
    """

    rows_px: np.ndarray
    cols_px: np.ndarray
    valid: np.ndarray
    u_px: np.ndarray
    v_px: np.ndarray
    points_m: np.ndarray
    weights: np.ndarray


class PlaneFit(NamedTuple):
    """``plane`` (a, b, c, d): ``a x + b y + c z + d = 0`` in the camera frame, unit normal toward the
    camera (``d > 0``); the ``samples`` it was fitted to, the inlier tolerance ``tol_m`` and the
    RANSAC winner's ``inliers`` (bool over the samples)."""

    plane: tuple[float, float, float, float]
    samples: GridSamples
    tol_m: float
    inliers: np.ndarray


def back_project(z_m: np.ndarray, u_px: np.ndarray, v_px: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
    """Camera-frame points (N x 3, float64) of pixels (u, v) at z-depth ``z_m`` (Eq. 1, pinhole)."""
    z = np.asarray(z_m, np.float64)
    pts = np.empty((z.size, 3))
    pts[:, 0] = z * (u_px - intr.cx) / intr.fx
    pts[:, 1] = z * (v_px - intr.cy) / intr.fy
    pts[:, 2] = z
    return pts


_GRIDS: BoundedCache = BoundedCache(16)  # keyed by image size and grid step
_DRAWS: BoundedCache = BoundedCache(64)  # keyed by sample count, hypotheses and seed


def _grid(h: int, w: int, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, u, v, centre weights) of the grid, the last three raveled row-major; cached."""
    key = (h, w, step)
    g = _GRIDS.get(key)
    if g is None:
        rows = np.arange(step // 2, h, step)
        cols = np.arange(step // 2, w, step)
        uo, vo = (a.ravel() for a in np.meshgrid(cols.astype(np.float64), rows.astype(np.float64)))
        wgt = np.exp(-0.5 * (((uo - w / 2) / (0.3 * w)) ** 2 + ((vo - h / 2) / (0.3 * h)) ** 2))
        g = _GRIDS[key] = (rows, cols, uo, vo, wgt)
    return g


def sample_grid(
    z: np.ndarray, intr: CameraIntrinsics, n_samples: int, valid: np.ndarray | None = None
) -> GridSamples | None:
    """About ``n_samples`` depth pixels of ``z`` on a regular grid (each ``step`` x ``step`` block's centre),
    back-projected with ``intr``; None with fewer than 50 valid. ``valid``: the image's valid-depth mask,
    else depth > 0 (NaN compares false)."""
    h, w = z.shape
    step = max(1, int(round(np.sqrt(h * w / n_samples))))
    off = step // 2
    rows, cols, u, v, wgt = _grid(h, w, step)
    zz = np.asarray(z[off::step, off::step], np.float64)
    ok = zz > 0 if valid is None else valid[off::step, off::step]
    n_ok = int(np.count_nonzero(ok))
    if n_ok < _MIN_VALID_SAMPLES:
        return None
    zs = zz.ravel()
    if n_ok < zs.size:
        sel = ok.ravel()
        zs, u, v, wgt = zs[sel], u[sel], v[sel], wgt[sel]
    return GridSamples(rows, cols, ok, u, v, back_project(zs, u, v, intr), wgt)


def _draws(n: int, hypotheses: int, seed: int) -> np.ndarray:
    """``hypotheses`` x 3 sample indices from ``default_rng(seed)``; cached (read-only)."""
    key = (n, hypotheses, seed)
    idx = _DRAWS.get(key)
    if idx is None:
        idx = np.random.default_rng(seed).integers(0, n, size=(hypotheses, 3))
        idx.setflags(write=False)
        _DRAWS[key] = idx
    return idx


def _best_inliers(
    pts: np.ndarray, wgt: np.ndarray, nrm: np.ndarray, dd: np.ndarray, tol: float, dtype: type
) -> np.ndarray:
    """The inliers (bool over the samples) of the hypothesis (unit normals ``nrm``, offsets ``dd``) with the
    most centre-weighted votes, the first of equals. float64: the N x hypotheses residuals by one matrix
    product; float32: written out per coordinate, without BLAS (on the larger grid its threads cost more
    than they give), in scratch arrays (:mod:`._scratch`)."""
    if dtype == np.float64:
        res = np.abs(pts @ nrm.T + dd[None, :])
        return res[:, int(np.argmax(wgt @ (res < tol)))] < tol
    p: np.ndarray = pts.astype(dtype)
    n: np.ndarray = nrm.astype(dtype)
    shape = (p.shape[0], n.shape[0])
    with scratch() as scr:  # the N x hypotheses arrays are reused from call to call
        res = np.multiply(p[:, 0:1], n[None, :, 0], out=scr.array("residuals", shape, dtype))
        tmp = scr.array("products", shape, dtype)
        res += np.multiply(p[:, 1:2], n[None, :, 1], out=tmp)
        res += np.multiply(p[:, 2:3], n[None, :, 2], out=tmp)
        res += dd[None, :].astype(dtype)
        np.abs(res, out=res)
        t = dtype(tol)
        np.copyto(tmp, np.less(res, t, out=scr.array("inliers", shape, bool)))
        votes = np.einsum("n,ni->i", wgt.astype(dtype), tmp)
        return res[:, int(np.argmax(votes))] < t


def refit_plane(points_m: np.ndarray) -> tuple[float, float, float, float] | None:
    """Least-squares plane of ``points_m`` (N x 3): the centroid and the scatter's smallest eigenvector,
    the normal turned toward the camera; None when it is more than ~70 degrees from the optical axis."""
    c = points_m.mean(axis=0)
    # two temporaries on purpose: ``q.T @ q`` of one array goes to BLAS's syrk, which rounds differently
    _, vec = np.linalg.eigh((points_m - c).T @ (points_m - c))
    n = vec[:, 0]  # the smallest eigenvalue's eigenvector
    d = -float(n @ c)
    if d < 0:
        n, d = -n, -d
    if abs(n[2]) < MIN_NORMAL_Z:
        return None
    return float(n[0]), float(n[1]), float(n[2]), d


def fit_plane(
    z: np.ndarray, intr: CameraIntrinsics, spec: RansacSpec, seed: int = 0, valid: np.ndarray | None = None
) -> PlaneFit | None:
    """The dominant plane of depth image ``z`` facing the camera, or None (too few samples or inliers).

    ``spec.hypotheses`` planes through three samples drawn by ``default_rng(seed)``; each sample
    within the tolerance votes with its centre weight; the winner's inliers are refitted by
    :func:`refit_plane`. Deterministic for a given ``seed``.
    """
    s = sample_grid(z, intr, spec.samples, valid)
    if s is None:
        return None
    pts = s.points_m
    srt = np.sort(pts[:, 2])
    m = srt.size // 2
    zmed = float(srt[m]) if srt.size % 2 else (float(srt[m - 1]) + float(srt[m])) / 2.0  # = np.median
    tol = 0.004 + 0.008 * zmed
    idx = _draws(len(pts), spec.hypotheses, seed)
    p0 = pts[idx[:, 0]]
    a = pts[idx[:, 1]] - p0
    b = pts[idx[:, 2]] - p0
    nrm = np.empty_like(a)  # a x b, the arithmetic of np.cross
    nrm[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    nrm[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    nrm[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    ln = np.linalg.norm(nrm, axis=1)
    good = ln > 1e-9
    nrm[good] /= ln[good, None]
    good &= np.abs(nrm[:, 2]) >= MIN_NORMAL_Z
    if not good.any():
        return None
    nrm = nrm[good]
    dd = -np.einsum("ij,ij->i", nrm, p0[good])
    inl = _best_inliers(pts, s.weights, nrm, dd, tol, spec.score_dtype)
    if np.count_nonzero(inl) < _MIN_INLIERS:
        return None
    plane = refit_plane(pts[inl])
    return None if plane is None else PlaneFit(plane, s, tol, inl)
