"""Eq. 1 back-projection and rectangle -> 7-D gripper configuration.

Frame: the camera optical frame (x right, y down, z forward), metres; quaternions
(x, y, z, w). Gripper axes (columns of its rotation): x = opening direction (plate
to plate), y = along the plates, z = approach, pointing into the object. Where the
paper is silent: the approach is minus the normal of the object's top under the
rectangle (else the support's normal, else the optical axis); the position is on
the centre pixel's ray at mid-height between the top and the support, no deeper
than ``gripper.finger_depth_m`` below the top; the opening is the rectangle's
width, capped at the gripper's maximum. See docs/decisions.md, "Grasp pose".
"""

from __future__ import annotations

import math

import numpy as np

from .objectview import ObjectView
from .rectangles import fast_median, metric_width
from .types import CameraIntrinsics, GraspRectangle, GripperSpec

__all__ = [
    "SURFACE_TOLERANCE_M",
    "back_project",
    "project",
    "surface_normal",
    "support_depth",
    "rotation_to_quaternion",
    "quaternion_to_rotation",
    "grasp_pose",
]

SURFACE_TOLERANCE_M = 0.01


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
        The point between the plates' centres.
    quaternion_xyzw : tuple of 4 floats
        The gripper's orientation, ``w >= 0``.
    width_m : float
        The opening to command.
    rotation : ndarray of shape (3, 3)
        The same orientation as a matrix (columns: gripper x, y, z).
    """
    n = surface_normal(rect, view, intr, ref_depth_m)
    if n is None and support_plane is not None:
        n = np.asarray(support_plane[:3], float)
        n = n / np.linalg.norm(n)
        if n[2] > 0:
            n = -n
    if n is None:
        n = np.array([0.0, 0.0, -1.0])
    zx, zy, zz = (-float(c) for c in n)
    u, v = rect.center_px
    o = rect.opening_dir
    # 3-D direction of the opening at the object's depth (Eq. 1, difference of two points), made perpendicular to z
    ax, ay = float(o[0]) / intr.fx, float(o[1]) / intr.fy
    dot = ax * zx + ay * zy
    xx, xy, xz = ax - dot * zx, ay - dot * zy, -dot * zz
    nx = math.sqrt(xx * xx + xy * xy + xz * xz)
    if nx < 1e-12:  # opening direction along the approach: pick any perpendicular
        xx, xy, xz = zz, 0.0, -zx  # a vector perpendicular to z
        nx = math.sqrt(xx * xx + xy * xy + xz * xz)
    xx, xy, xz = xx / nx, xy / nx, xz / nx
    # y = z x x
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    R = np.array([[xx, yx, zx], [xy, yy, zy], [xz, yz, zz]])
    z_top = ref_depth_m
    z_sup = support_depth(rect, view, intr, support_plane)
    z_grasp = z_top + 0.5 * (z_sup - z_top) if (z_sup is not None and z_sup - z_top >= 0.002) else z_top
    # the fingers' reach: moving along the centre ray from z_top to z, the approach-axis depth grows by
    # (z - z_top) * (ray . approach), ray = ((u - cx)/fx, (v - cy)/fy, 1)
    ra = ((u - intr.cx) / intr.fx) * zx + ((v - intr.cy) / intr.fy) * zy + zz
    z_grasp = min(z_grasp, z_top + gripper.finger_depth_m / (ra if ra > 0.05 else 1.0))
    pos = (z_grasp * (u - intr.cx) / intr.fx, z_grasp * (v - intr.cy) / intr.fy, z_grasp)
    width_m = min(metric_width(rect, ref_depth_m, intr), gripper.max_opening_m)
    return (float(pos[0]), float(pos[1]), float(pos[2])), rotation_to_quaternion(R), float(width_m), R
