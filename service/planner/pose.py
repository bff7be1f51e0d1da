"""Eq. 1 back-projection and rectangle -> 7-D gripper configuration.

Frame: the camera optical frame (x right, y down, z forward), metres; quaternions
(x, y, z, w). Gripper axes (columns of its rotation): x = opening direction (plate
to plate), y = along the plates, z = approach, pointing into the object; the origin
is midway between the finger tips. Where the paper is silent: with a support plane
the gripper comes down along the support's normal (as S(R) and the reachable top
assume), else along minus the top surface's normal (else the optical axis); the
tips go ``gripper.finger_depth_m`` below the object's top, or, when the support is
within that reach, :data:`SUPPORT_PRESS_M` into the support: a flat object is gripped
only from the support up and no hand-eye calibration is good to a few millimetres,
so the pose leaves the last millimetres to the controller's force-guarded descent,
which stops on the support. The tips are under the point where the centre pixel's
ray meets the top, re-centred across the closing line on the object's 3-D extent and,
with a support, along the plates on its top's extent (the mask's centroid, pulled toward
the camera by the visible side faces, would close the plates on a standing cylinder's rim);
the opening is the rectangle's width on the top, capped at the gripper's maximum.
:func:`held_extents` gives the width of the part a pose's plates can hold, in 3-D (the
pipeline refuses what is thinner than the gripper's closed gap). See docs/decisions.md,
"Grasp pose".
"""

from __future__ import annotations

import math

import numpy as np

from ._plane import up_and_offset
from ._quantile import percentiles as _percentiles
from .objectview import ObjectView, unit_grid2
from .rectangles import fast_median, metric_width
from .types import CameraIntrinsics, GraspRectangle, GripperSpec

__all__ = [
    "SURFACE_TOLERANCE_M",
    "SUPPORT_PRESS_M",
    "back_project",
    "project",
    "surface_normal",
    "support_depth",
    "rotation_to_quaternion",
    "quaternion_to_rotation",
    "grasp_pose",
    "grasp_poses",
    "held_extents",
    "HELD_END_ON_RAD",
]

SURFACE_TOLERANCE_M = 0.01
#: How far into the support the tips aim when the support is within the fingers' reach (m).
SUPPORT_PRESS_M = 0.01
#: The object's top under a rectangle: this percentile of its heights above the support there.
_TOP_PERCENTILE = 90.0
#: The grid of object pixels whose 3-D extent across the closing line centres the grasp.
_EXTENT_NS, _EXTENT_NT = 31, 7
#: The grid whose 3-D extent along the plates centres the grasp there: between the plates, and along them
#: over the larger of the plates' length and 3x the opening.
_ALONG_NS, _ALONG_NT = 7, 81
_MIN_EXTENT_POINTS = 10
#: Fewer pixels than this in the plates' band above the held height: no width to judge.
_MIN_HELD_POINTS = 3
#: The plates take a held part by its ends when the closing line runs this close to its major axis.
HELD_END_ON_RAD = math.radians(30.0)


def back_project(u, v, d, intr: CameraIntrinsics) -> np.ndarray:
    """Eq. 1: pixel (u, v) at z-depth d -> (x, y, z) in the camera optical frame; broadcasts, last axis 3."""
    u, v, d = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float), np.asarray(d, float))
    return np.stack([d * (u - intr.cx) / intr.fx, d * (v - intr.cy) / intr.fy, d], axis=-1)


def project(p, intr: CameraIntrinsics) -> np.ndarray:
    """Inverse of Eq. 1: (x, y, z) -> (u, v)."""
    p = np.asarray(p, float)
    return np.stack([intr.fx * p[..., 0] / p[..., 2] + intr.cx, intr.fy * p[..., 1] / p[..., 2] + intr.cy], axis=-1)


def surface_normal(
    rect: GraspRectangle, view: ObjectView, intr: CameraIntrinsics, ref_depth_m: float
) -> np.ndarray | None:
    """Unit normal (towards the camera) of the object's top under the rectangle, or None.

    Least-squares plane ``z = a x + b y + c`` through the back-projected
    samples (the top of an object seen by the camera faces it, so z is a
    function of x, y there); normal ``(a, b, -1)`` normalised.
    """
    c, s = math.cos(rect.angle_rad), math.sin(rect.angle_rad)
    fi = view.grid_index(
        rect.center_px, c, s, (-rect.width_px / 2, rect.width_px / 2), (-rect.height_px / 2, rect.height_px / 2), 11, 11
    )
    d = view.depth_flat[fi]
    sel = view.mask_flat[fi] & (np.abs(d - ref_depth_m) <= SURFACE_TOLERANCE_M)
    n = int(np.count_nonzero(sel))
    if n < 6:
        return None
    iv, iu = np.divmod(fi[sel], view.w)
    p = np.empty((3, n))  # rows x, y, z (Eq. 1), then centred
    p[2] = d[sel]
    np.multiply(iu - intr.cx, 1.0 / intr.fx, out=p[0])
    np.multiply(iv - intr.cy, 1.0 / intr.fy, out=p[1])
    p[:2] *= p[2]
    p -= np.add.reduce(p, 1)[:, None] * (1.0 / n)
    (sxx, sxy, sxz), (_, syy, syz), _ = np.dot(p, p.T).tolist()
    det = sxx * syy - sxy * sxy
    if det <= 1e-14 * max(sxx * syy, 1e-30):  # collinear samples: the plane is undetermined
        return None
    a = (syy * sxz - sxy * syz) / det
    b = (sxx * syz - sxy * sxz) / det
    k = 1.0 / math.sqrt(a * a + b * b + 1.0)
    return np.array([a * k, b * k, -k])


def support_depth(rect: GraspRectangle, view: ObjectView, intr: CameraIntrinsics, support_plane=None) -> float | None:
    """z-depth of the support under the rectangle's centre ray (plane if given, else surrounding pixels)."""
    u, v = rect.center_px
    if support_plane is not None:
        a, b, c, dd = support_plane
        rx, ry = (u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy
        den = a * rx + b * ry + c
        if abs(den) > 1e-9:
            t = -dd / den
            if t > 0:
                return float(t)
    c, s = math.cos(rect.angle_rad), math.sin(rect.angle_rad)
    fi = view.grid_index(
        rect.center_px, c, s, (-rect.width_px, rect.width_px), (-rect.height_px, rect.height_px), 13, 13
    )
    free = ~view.collide_flat[fi]
    if view.collide is not view.mask:  # the pipeline's collide mask contains the object; another caller's may not
        free &= ~view.mask_flat[fi]
    d = view.depth_flat[fi[free]]
    d = d[d > 0]
    if not d.size:
        return None
    return fast_median(d)


def rotation_to_quaternion(R) -> tuple[float, float, float, float]:
    """Rotation matrix -> unit quaternion (x, y, z, w) with w >= 0 (Python floats: a 3x3 needs no numpy)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = np.asarray(R, float).tolist()
    tr = m00 + m11 + m22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    nq = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0:
        nq = -nq
    return (x / nq, y / nq, z / nq, w / nq)


def quaternion_to_rotation(q) -> np.ndarray:
    """Unit quaternion (x, y, z, w) -> 3x3 rotation matrix."""
    x, y, z, w = (float(c) for c in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _ray(u: float, v: float, intr: CameraIntrinsics) -> np.ndarray:
    return np.array([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, 1.0])


def _on_plane(u: float, v: float, intr: CameraIntrinsics, n: np.ndarray, h: float) -> np.ndarray | None:
    """Where pixel (u, v)'s ray meets the plane ``n . X = h`` (None when it does not, in front of the camera)."""
    r = _ray(u, v, intr)
    den = float(n @ r)
    if abs(den) < 1e-9 or h / den <= 0:
        return None
    return r * (h / den)


def _object_points(rect: GraspRectangle, view: ObjectView, intr: CameraIntrinsics, dense: bool = False) -> np.ndarray:
    """3-D points (N x 3) of the object's valid pixels on a grid over the rectangle widened 1.5x along
    the opening: the band the plates close over (Eq. 1, as :func:`back_project`); ``dense``: over twice
    the rectangle's length (the grasp may have moved along the plates), on a grid of about one pixel's
    step (at most 128 x 64) instead of 31 x 7."""
    c, s = math.cos(rect.angle_rad), math.sin(rect.angle_rad)
    hw, hh = 0.75 * rect.width_px, 0.5 * rect.height_px
    ns, nt = _EXTENT_NS, _EXTENT_NT
    if dense:
        hh = rect.height_px
        ns, nt = min(int(math.ceil(2 * hw)) + 1, 128), min(int(math.ceil(2 * hh)) + 1, 64)
    fi = view.grid_index(rect.center_px, c, s, (-hw, hw), (-hh, hh), ns, nt)
    fi.sort()  # each pixel once (as np.unique, without its overhead)
    fi = fi[np.concatenate(([True], fi[1:] != fi[:-1]))]
    d = view.depth_flat[fi]
    sel = view.mask_flat[fi] & (d > 0)
    fi = fi[sel]
    d = d[sel].astype(float)
    iv, iu = np.divmod(fi, view.w)
    pts = np.empty((fi.size, 3))
    np.multiply(d, iu - intr.cx, out=pts[:, 0])
    pts[:, 0] /= intr.fx
    np.multiply(d, iv - intr.cy, out=pts[:, 1])
    pts[:, 1] /= intr.fy
    pts[:, 2] = d
    return pts


def _grids(ctr, c, s, ds, dt, ns: int, nt: int, view: ObjectView) -> tuple[np.ndarray, np.ndarray]:
    """Pixel columns and rows (each (n, ns * nt)) of n rectangles' ``ns x nt`` grids, ``ds`` px along the
    opening (c, s) by ``dt`` px along the plates around ``ctr``: ObjectView.grid_index's pixels, at once."""
    n = len(ctr)
    m = np.empty((n, 2, 2))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = ds * c, ds * s, -dt * s, dt * c
    uv = np.matmul(unit_grid2(ns, nt)[None], m)
    uv += (ctr + 0.5)[:, None, :]
    np.floor(uv, out=uv)
    np.maximum(uv, 0.0, out=uv)
    np.minimum(uv[..., 0], view.w - 1.0, out=uv[..., 0])
    np.minimum(uv[..., 1], view.h - 1.0, out=uv[..., 1])
    return uv[..., 0].astype(np.intp), uv[..., 1].astype(np.intp)


def _along_shifts(
    rects: list[GraspRectangle],
    tops: np.ndarray,
    ys: np.ndarray,
    view: ObjectView,
    intr: CameraIntrinsics,
    up: np.ndarray | None,
    d_sup: float,
    h_tops: np.ndarray,
) -> np.ndarray:
    """How far to move each top point ``tops[i]`` along ``ys[i]`` (the plates' direction) to the middle of
    the object's top there (2nd-98th percentile; 0 with too few points).

    The top: the object's 3-D points between the plates, along them over ``max(1.5 width, height / 2)``
    either side, within :data:`SURFACE_TOLERANCE_M` of the top's height above the support. The visible
    side faces would pull the middle toward the camera. An object that fills the window does not move
    the grasp; one that ends in it (a standing cylinder, a box's end) centres it. Without a support the
    top cannot be told from the sides: no move.
    """
    n = len(rects)
    if up is None:
        return np.zeros(n)
    ang = np.array([r.angle_rad for r in rects])
    wpx = np.array([r.width_px for r in rects])
    hpx = np.array([r.height_px for r in rects])
    ctr = np.array([r.center_px for r in rects])
    c, s = np.cos(ang), np.sin(ang)
    ds, dt = wpx, np.maximum(3.0 * wpx, hpx)
    iu, iv = _grids(ctr, c, s, ds, dt, _ALONG_NS, _ALONG_NT, view)
    fi = iv * view.w + iu
    d = view.depth_flat[fi].astype(float)
    ok = view.mask_flat[fi] & (d > 0)
    px = d * (iu - intr.cx) / intr.fx
    py = d * (iv - intr.cy) / intr.fy
    u0, u1, u2 = up.tolist()
    ok &= px * u0 + py * u1 + d * u2 + d_sup >= (h_tops - SURFACE_TOLERANCE_M)[:, None]
    proj = (px - tops[:, 0:1]) * ys[:, 0:1] + (py - tops[:, 1:2]) * ys[:, 1:2] + (d - tops[:, 2:3]) * ys[:, 2:3]
    proj = np.where(ok, proj, np.inf)
    proj.sort(axis=1)
    counts = np.count_nonzero(ok, axis=1)
    out = np.zeros(n)
    enough = counts >= _MIN_EXTENT_POINTS
    if enough.any():
        lo = _row_percentiles(proj[enough], counts[enough], 2.0)
        hi = _row_percentiles(proj[enough], counts[enough], 98.0)
        out[enough] = 0.5 * (lo + hi)
    return out


def _recentre(top: np.ndarray, x: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """``top`` moved along ``x`` to the middle of the points' extent along x (2nd-98th percentile)."""
    if len(pts) < _MIN_EXTENT_POINTS:
        return top
    lo, hi = (float(p) for p in _percentiles((pts - top) @ x, (2.0, 98.0)))
    return top + x * (0.5 * (lo + hi))


def _tips_below_top(support_below_top_m: float, reach_m: float) -> float:
    """How far below the top the tips go along the approach (module doc)."""
    if support_below_top_m <= reach_m:
        return max(support_below_top_m, 0.0) + SUPPORT_PRESS_M
    return reach_m


def grasp_pose(
    rect: GraspRectangle,
    ref_depth_m: float,
    view: ObjectView,
    intr: CameraIntrinsics,
    gripper: GripperSpec,
    support_plane=None,
):
    """Rectangle -> 7-D grasp in the camera optical frame (module doc).

    Parameters
    ----------
    rect : GraspRectangle
        The rectangle, in pixels.
    ref_depth_m : float
        The object's depth at the rectangle, metres (the top surface).
    view : ObjectView
        The object's mask and depth, and the mask of every object.
    intr : CameraIntrinsics
        The camera's intrinsics.
    gripper : GripperSpec
        For the maximum opening and the fingers' reach.
    support_plane : sequence of 4 floats or None, default None
        ``(a, b, c, d)`` of the support ``a x + b y + c z + d = 0``, camera frame.

    Returns
    -------
    position_m : tuple of 3 floats
        The point midway between the finger tips.
    quaternion_xyzw : tuple of 4 floats
        The gripper's orientation, ``w >= 0``.
    width_m : float
        The opening to command.
    rotation : ndarray of shape (3, 3)
        The same orientation as a matrix (columns: gripper x, y, z).
    """
    up, d_sup, h_top = None, 0.0, 0.0  # no support: no heights
    if support_plane is not None:
        up, d_sup = up_and_offset(support_plane)
    u, v = rect.center_px
    pts = _object_points(rect, view, intr)
    if up is not None:
        z = -up
        hs = pts @ up + d_sup
        h_top = (
            float(_percentiles(hs, (_TOP_PERCENTILE,))[0])
            if len(hs)
            else ref_depth_m * float(_ray(u, v, intr) @ up) + d_sup
        )
        top = _on_plane(u, v, intr, up, h_top - d_sup)
        if top is None:
            top = _ray(u, v, intr) * ref_depth_m
        depth_below_top = _tips_below_top(h_top, gripper.finger_depth_m)
    else:
        n = surface_normal(rect, view, intr, ref_depth_m)
        z = -n if n is not None else np.array([0.0, 0.0, 1.0])
        top = _ray(u, v, intr) * ref_depth_m
        z_sup = support_depth(rect, view, intr)
        # the support under the centre ray, measured along the approach; none found: the fingers' reach
        h = (z_sup - ref_depth_m) * float(_ray(u, v, intr) @ z) if z_sup is not None else math.inf
        depth_below_top = _tips_below_top(h, gripper.finger_depth_m)
    # the opening: the rectangle's short sides where their rays meet the plane of the top (normal z)
    o = rect.opening_dir
    half = 0.5 * rect.width_px
    k = float(z @ top)
    p0 = _on_plane(u - half * float(o[0]), v - half * float(o[1]), intr, z, k)
    p1 = _on_plane(u + half * float(o[0]), v + half * float(o[1]), intr, z, k)
    if p0 is not None and p1 is not None and float(np.linalg.norm(p1 - p0)) > 1e-9:
        x = p1 - p0
        width_m = float(np.linalg.norm(x))
    else:  # a short side's ray misses the plane: Eq. 1 at the object's depth
        x = np.array([float(o[0]) / intr.fx, float(o[1]) / intr.fy, 0.0])
        width_m = metric_width(rect, ref_depth_m, intr)
    x = x - float(x @ z) * z
    nx = float(np.linalg.norm(x))
    if nx < 1e-12:  # opening direction along the approach: pick any perpendicular
        x = np.array([z[2], 0.0, -z[0]]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        x = x - float(x @ z) * z
        nx = float(np.linalg.norm(x))
    x = x / nx
    R = _frame(x.tolist(), z.tolist())
    top = _recentre(top, x, pts)
    y = R[:, 1]
    top = top + y * float(_along_shifts([rect], top[None], y[None], view, intr, up, d_sup, np.array([h_top]))[0])
    pos = top + depth_below_top * z
    width_m = min(width_m, gripper.max_opening_m)
    return (float(pos[0]), float(pos[1]), float(pos[2])), rotation_to_quaternion(R), float(width_m), R


def _frame(x: tuple[float, float, float], z: tuple[float, float, float]) -> np.ndarray:
    """The rotation with columns x, z cross x (in np.cross's arithmetic) and z, for unit orthogonal x and z."""
    (x0, x1, x2), (z0, z1, z2) = x, z
    return np.array([[x0, z1 * x2 - z2 * x1, z0], [x1, z2 * x0 - z0 * x2, z1], [x2, z0 * x1 - z1 * x0, z2]])


def _row_percentiles(srt: np.ndarray, counts: np.ndarray, q: float) -> np.ndarray:
    """:func:`._quantile.percentiles` ``q`` of each row's first ``counts`` values (rows sorted ascending, counts >= 1)."""
    vi = (counts - 1) * (q / 100)
    lo = np.minimum(np.floor(vi), counts - 1).astype(np.intp)
    hi = np.minimum(lo + 1, counts - 1)
    rows = np.arange(srt.shape[0])
    a, b = srt[rows, lo], srt[rows, hi]
    g = vi - lo
    return np.where(g >= 0.5, b - (b - a) * (1 - g), a + (b - a) * g)


def grasp_poses(
    rects: list[GraspRectangle],
    ref_depths_m: list[float],
    view: ObjectView,
    intr: CameraIntrinsics,
    gripper: GripperSpec,
    support_plane=None,
) -> list[tuple[tuple[float, float, float], tuple[float, float, float, float], float, np.ndarray]]:
    """:func:`grasp_pose` of several rectangles of one object, the support-plane case in array passes.

    The same rules and arithmetic per rectangle; only dot products of 3-vectors are
    summed elementwise, which may round the last bit differently. Without a support
    plane (or with one rectangle) it is :func:`grasp_pose` per rectangle.
    """
    n = len(rects)
    if support_plane is None or n < 2:
        return [grasp_pose(r, d, view, intr, gripper, support_plane) for r, d in zip(rects, ref_depths_m)]
    up, d_sup = up_and_offset(support_plane)
    u0, u1, u2 = up.tolist()
    fx, fy, cx, cy = intr.fx, intr.fy, intr.cx, intr.cy
    ang = np.array([r.angle_rad for r in rects])
    wpx = np.array([r.width_px for r in rects])
    ctr = np.array([r.center_px for r in rects])
    ref = np.array(ref_depths_m, float)
    c, s = np.cos(ang), np.sin(ang)
    # the grid of _object_points (ObjectView.grid_index's pixels), every rectangle at once
    ds, dt = 1.5 * wpx, np.array([r.height_px for r in rects])
    iu, iv = _grids(ctr, c, s, ds, dt, _EXTENT_NS, _EXTENT_NT, view)
    fi = iv * view.w + iu
    order = np.argsort(fi, axis=1, kind="stable")
    fi = np.take_along_axis(fi, order, 1)
    ok = np.ones(fi.shape, bool)
    ok[:, 1:] = fi[:, 1:] != fi[:, :-1]  # each pixel once
    d = view.depth_flat[fi].astype(float)
    ok &= view.mask_flat[fi]
    ok &= d > 0
    iv, iu = np.divmod(fi, view.w)
    px = d * (iu - cx) / fx
    py = d * (iv - cy) / fy
    counts = np.count_nonzero(ok, axis=1)
    hs = np.where(ok, px * u0 + py * u1 + d * u2 + d_sup, np.inf)
    hs.sort(axis=1)
    has = counts > 0
    h_top = np.empty(n)
    if has.any():
        h_top[has] = _row_percentiles(hs[has], counts[has], _TOP_PERCENTILE)
    rx, ry = (ctr[:, 0] - cx) / fx, (ctr[:, 1] - cy) / fy  # the centre rays (rx, ry, 1)
    den_c = rx * u0 + ry * u1 + u2
    h_top[~has] = (ref * den_c + d_sup)[~has]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (h_top - d_sup) / den_c
    hit = (np.abs(den_c) >= 1e-9) & (t > 0)
    t = np.where(hit, t, ref)  # no meeting point in front of the camera: the ray at the object's depth
    top = np.stack([rx * t, ry * t, t], axis=1)
    z = -up
    z0, z1, z2 = z.tolist()
    k = top[:, 0] * z0 + top[:, 1] * z1 + top[:, 2] * z2
    half = 0.5 * wpx
    ends = []
    for sgn in (-1.0, 1.0):  # the short sides' rays where they meet the plane of the top
        eu, ev = ctr[:, 0] + sgn * half * c, ctr[:, 1] + sgn * half * s
        ex, ey = (eu - cx) / fx, (ev - cy) / fy
        den = ex * z0 + ey * z1 + z2
        with np.errstate(divide="ignore", invalid="ignore"):
            te = k / den
        ends.append((np.stack([ex * te, ey * te, te], axis=1), (np.abs(den) >= 1e-9) & (te > 0)))
    (p0, ok0), (p1, ok1) = ends
    xv = p1 - p0
    width = np.sqrt(np.einsum("ij,ij->i", xv, xv))
    out: list = [None] * n
    posed: list[tuple[int, np.ndarray, np.ndarray]] = []  # (i, rotation, top re-centred across)
    for i in range(n):
        if not (ok0[i] and ok1[i] and width[i] > 1e-9):
            out[i] = grasp_pose(rects[i], ref_depths_m[i], view, intr, gripper, support_plane)
            continue
        x = xv[i] - float(xv[i] @ z) * z
        nx = float(np.linalg.norm(x))
        if nx < 1e-12:
            out[i] = grasp_pose(rects[i], ref_depths_m[i], view, intr, gripper, support_plane)
            continue
        x = x / nx
        x0, x1, x2 = x.tolist()
        R = _frame((x0, x1, x2), (z0, z1, z2))
        tp = top[i]
        if counts[i] >= _MIN_EXTENT_POINTS:
            sel = ok[i]
            proj = (px[i][sel] - tp[0]) * x0 + (py[i][sel] - tp[1]) * x1 + (d[i][sel] - tp[2]) * x2
            lo, hi = (float(p) for p in _percentiles(proj, (2.0, 98.0)))
            tp = tp + x * (0.5 * (lo + hi))
        posed.append((i, R, tp))
    if posed:
        idx = [i for i, _, _ in posed]
        tops = np.array([tp for _, _, tp in posed])
        ys = np.array([R[:, 1] for _, R, _ in posed])
        along = _along_shifts([rects[i] for i in idx], tops, ys, view, intr, up, d_sup, h_top[idx])
        for (i, R, tp), a in zip(posed, along.tolist()):
            tp = tp + R[:, 1] * a
            pos = tp + _tips_below_top(float(h_top[i]), gripper.finger_depth_m) * z
            w_m = min(float(width[i]), gripper.max_opening_m)
            out[i] = ((float(pos[0]), float(pos[1]), float(pos[2])), rotation_to_quaternion(R), w_m, R)
    return out


def held_extents(
    rects: list[GraspRectangle],
    poses: list[tuple],
    view: ObjectView,
    intr: CameraIntrinsics,
    support_plane,
    length_m: float,
    min_height_m: float,
) -> np.ndarray:
    """For each rectangle and its grasp pose (``grasp_poses``' tuples: position, quaternion, width,
    rotation), the width of the part the plates can hold: the object's 3-D points between the plates,
    within ``length_m / 2`` of the grasp along them and at least ``min_height_m`` above the support,
    seen along the approach. Squeezed, a part turns until its faces lie on the plates, so its width is
    its narrowest extent (the minor axis of its points, 2nd-98th percentile), unless the closing line
    runs within :data:`HELD_END_ON_RAD` of its major axis (the plates take it by its ends: the extent
    along the closing line). In 3-D, not in the image: the side faces an oblique view adds to a thin
    part's outline lie where the part is. NaN without a support plane or with fewer than
    :data:`_MIN_HELD_POINTS` points there (no verdict)."""
    out = np.full(len(rects), np.nan)
    if support_plane is None:
        return out
    up, d_sup = up_and_offset(support_plane)
    for i, (rect, pose) in enumerate(zip(rects, poses)):
        pts = _object_points(rect, view, intr, dense=True)
        R = np.asarray(pose[3])
        st = (pts - np.asarray(pose[0])) @ R[:, :2]  # along the closing line, along the plates
        st = st[(pts @ up + d_sup >= min_height_m) & (np.abs(st[:, 1]) <= 0.5 * length_m)]
        if len(st) < _MIN_HELD_POINTS:
            continue
        c = st - st.mean(axis=0)
        sxx, sxy, syy = float(c[:, 0] @ c[:, 0]), float(c[:, 0] @ c[:, 1]), float(c[:, 1] @ c[:, 1])
        major = 0.5 * math.atan2(2.0 * sxy, sxx - syy)  # from the closing line
        axis = major if abs(major) <= HELD_END_ON_RAD else major + 0.5 * math.pi
        lo, hi = (float(p) for p in _percentiles(c @ np.array([math.cos(axis), math.sin(axis)]), (2.0, 98.0)))
        out[i] = hi - lo
    return out
