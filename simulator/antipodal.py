"""Where the gripper can take an object from above: a geometric check, independent of the planner.

The object's compiled geoms (a mesh as MuJoCo collides it: its convex hull) are sampled as surface
points with outward normals, about ``SAMPLE_SPACING_M`` apart; points inside another geom of the
same body are dropped. :func:`find_grasp` then searches top-down parallel-jaw grasps of the
simulated Rethink gripper: a horizontal closing direction, an offset across it and a finger-tip
height. The tip band (the tips' width and height) meets the object at its extreme samples along the
closing line, the two contacts. A grasp counts when their distance fits the opening, each contact
faces its pad within the friction cone or is a support inside the tip band (an edge or a vertex,
which the pad's plane holds whatever its faces' slopes), the two contact patches face each other
over a few millimetres in width and height (collinear squeezing forces), the tips stay above the
table, and no sample lies where a finger descends open and closes, or under the palm. A contact on
the band's rim has the surface's normal, so a ball held below its equator, or a slope steeper than
the cone, is refused. The cone is half the tip's friction, the same safety factor of 2 as the
library's payload limit: the check errs toward "not graspable".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from fuzzygrasp.simulator.world import FINGER_FOOTPRINT_M, MAX_OPENING_M, MIN_OPENING_M, TIP_FRICTION

SAMPLE_SPACING_M = 0.0015
#: The finger tip (robosuite's ``fingertip_g0``, the pad on its inner face): height and half width.
TIP_HEIGHT_M = 0.037
TIP_HALF_WIDTH_M = 0.004
#: Half width of the whole finger across the closing line (its bar is 10 mm wide).
FINGER_HALF_WIDTH_M = 0.005
#: The gripper base's collision geom: how far above the tips' lowest point it starts, and its half
#: extents along and across the closing line; the object must stay ``PALM_MARGIN_M`` below it (the
#: arm reaches its target to within a few millimetres).
PALM_ABOVE_TIP_M = 0.0539
PALM_MARGIN_M = 0.005
PALM_HALF_LENGTH_M = 0.05
PALM_HALF_WIDTH_M = 0.033
#: The tips stay this far above the table (a force-guarded descent stops short of it), and must
#: overlap each contact by at least ``MIN_CONTACT_HEIGHT_M``: in the simulator a 4 mm plate slips
#: from tips 2 mm above the table, a 5 mm one holds.
TIP_CLEARANCE_M = 0.002
MIN_CONTACT_HEIGHT_M = 0.0025
#: The two contacts must face each other over this much of the tip's width, so that the arm's few
#: millimetres of error across the closing line still leave the tips on them.
MIN_CONTACT_WIDTH_M = 0.004
#: The object must be this much narrower than the widest opening and wider than the narrowest (the
#: fingers must press on it before their limit); a controller opens the fingers
#: ``OPEN_MARGIN_M`` wider than the object before it descends (capped at the widest opening).
OPENING_SLACK_M = 0.002
OPEN_MARGIN_M = 0.012
#: Friction of the cone the contact normals must lie in: half the tip's (pads have contact
#: priority, so theirs is the contact's), a margin for the lift and a contact at the cone's edge.
CONE_FRICTION = TIP_FRICTION[0] / 2
#: A sample closer than this to the contact's plane is the contact face, not an obstacle.
CONTACT_TOLERANCE_M = 0.001
#: Samples this close to the pad's plane are where it touches; one of them this far inside the
#: tip band is a support the pad's plane holds whatever the surface's slope there.
SUPPORT_TOLERANCE_M = 0.0005
INTERIOR_MARGIN_M = 0.0015
YAW_STEP_RAD = math.radians(5.0)
SEARCH_STEP_M = 0.002


class GraspCheckError(ValueError):
    """A geom the sampler does not know, or samples that cannot describe a surface."""


@dataclass(frozen=True)
class TopGrasp:
    """A top-down grasp: closing direction ``yaw_rad`` (world), the contacts' midpoint
    ``center_m`` (world, on the closing line), the width between them and the tips' lowest height
    above the table."""

    yaw_rad: float
    center_m: tuple[float, float, float]
    width_m: float
    tip_height_m: float
    contacts_m: tuple[tuple[float, float, float], tuple[float, float, float]]


def _grid(lo: float, hi: float, spacing: float) -> np.ndarray:
    n = max(2, int(math.ceil((hi - lo) / spacing)) + 1)
    return np.linspace(lo, hi, n)


def _box(h: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    pts, nrm = [], []
    for axis in range(3):
        a, b = [i for i in range(3) if i != axis]
        ga, gb = np.meshgrid(_grid(-h[a], h[a], spacing), _grid(-h[b], h[b], spacing), indexing="ij")
        for sign in (-1.0, 1.0):
            p = np.zeros((ga.size, 3))
            p[:, a], p[:, b], p[:, axis] = ga.ravel(), gb.ravel(), sign * h[axis]
            n = np.zeros_like(p)
            n[:, axis] = sign
            pts.append(p)
            nrm.append(n)
    return np.vstack(pts), np.vstack(nrm)


def _disc(r: float, z: float, sign: float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    pts = [np.array([[0.0, 0.0, z]])]
    for rr in _grid(0.0, r, spacing)[1:]:
        a = np.linspace(0.0, 2 * np.pi, max(6, int(math.ceil(2 * np.pi * rr / spacing))), endpoint=False)
        pts.append(np.column_stack([rr * np.cos(a), rr * np.sin(a), np.full(a.size, z)]))
    p = np.vstack(pts)
    return p, np.tile([0.0, 0.0, sign], (len(p), 1))


def _side(r: float, half_len: float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.linspace(0.0, 2 * np.pi, max(8, int(math.ceil(2 * np.pi * r / spacing))), endpoint=False)
    aa, zz = np.meshgrid(a, _grid(-half_len, half_len, spacing), indexing="ij")
    n = np.column_stack([np.cos(aa.ravel()), np.sin(aa.ravel()), np.zeros(aa.size)])
    return np.column_stack([r * n[:, :2], zz.ravel()]), n


def _sphere_dirs(radius: float, spacing: float) -> np.ndarray:
    n = max(32, int(math.ceil(4 * np.pi * radius**2 / spacing**2)))
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    a = np.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z**2)
    return np.column_stack([r * np.cos(a), r * np.sin(a), z])


def _hull(model: mujoco.MjModel, mesh: int) -> tuple[np.ndarray, np.ndarray]:
    """The vertices and outward triangles of the mesh's convex hull, as MuJoCo compiled it."""
    adr, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    verts = model.mesh_vert[adr : adr + nv].astype(float)
    g = model.mesh_graphadr[mesh]
    if g < 0:
        raise GraspCheckError(f"mesh {model.mesh(mesh).name}: compiled without a convex hull")
    hv, hf = int(model.mesh_graph[g]), int(model.mesh_graph[g + 1])
    start = g + 2 + 3 * hv + 3 * hf
    faces = model.mesh_graph[start : start + 3 * hf].reshape(hf, 3)
    tri = verts[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = verts[np.unique(faces)].mean(axis=0)
    flip = np.einsum("ij,ij->i", normal, tri[:, 0] - centre) < 0
    faces[flip] = faces[flip][:, ::-1]
    return verts, faces


def _triangle(a: np.ndarray, b: np.ndarray, c: np.ndarray, spacing: float) -> np.ndarray:
    """Points on a triangle about ``spacing`` apart: rows parallel to its longest edge."""
    edges = [(a, b, c), (b, c, a), (c, a, b)]
    p, q, r = max(edges, key=lambda e: float(np.linalg.norm(e[1] - e[0])))
    base = float(np.linalg.norm(q - p))
    height = float(np.linalg.norm(np.cross(q - p, r - p))) / base
    rows = []
    for t in np.linspace(0.0, 1.0, max(1, int(math.ceil(height / spacing))) + 1):
        n = max(1, int(math.ceil((1.0 - t) * base / spacing))) + 1
        s = np.linspace(0.0, 1.0, n)[:, None]
        rows.append((p + t * (r - p)) * (1 - s) + (q + t * (r - q)) * s)
    return np.vstack(rows)


def _mesh(model: mujoco.MjModel, mesh: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    verts, faces = _hull(model, mesh)
    pts, nrm = [], []
    for a, b, c in verts[faces]:
        n = np.cross(b - a, c - a)
        norm = float(np.linalg.norm(n))
        if norm == 0.0:
            continue
        tri = _triangle(a, b, c, spacing)
        pts.append(tri)
        nrm.append(np.tile(n / norm, (len(tri), 1)))
    return np.vstack(pts), np.vstack(nrm)


def _geom_samples(model: mujoco.MjModel, g: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Surface samples of one geom in its own frame."""
    kind, size = model.geom_type[g], model.geom_size[g]
    T = mujoco.mjtGeom
    if kind == T.mjGEOM_BOX:
        return _box(size, spacing)
    if kind == T.mjGEOM_CYLINDER:
        r, h = size[0], size[1]
        parts = [_side(r, h, spacing), _disc(r, h, 1.0, spacing), _disc(r, -h, -1.0, spacing)]
    elif kind == T.mjGEOM_CAPSULE:
        r, h = size[0], size[1]
        d = _sphere_dirs(r, spacing)
        up, down = d[d[:, 2] >= 0], d[d[:, 2] < 0]
        parts = [_side(r, h, spacing), (r * up + [0, 0, h], up), (r * down - [0, 0, h], down)]
    elif kind == T.mjGEOM_SPHERE:
        d = _sphere_dirs(size[0], spacing)
        parts = [(size[0] * d, d)]
    elif kind == T.mjGEOM_ELLIPSOID:
        d = _sphere_dirs(float(size.max()), spacing)
        n = d / size
        parts = [(d * size, n / np.linalg.norm(n, axis=1, keepdims=True))]
    elif kind == T.mjGEOM_MESH:
        return _mesh(model, int(model.geom_dataid[g]), spacing)
    else:
        raise GraspCheckError(f"geom {model.geom(g).name}: type {mujoco.mjtGeom(kind).name} is not sampled")
    return np.vstack([p for p, _ in parts]), np.vstack([n for _, n in parts])


def _inside(model: mujoco.MjModel, g: int, local: np.ndarray, margin: float) -> np.ndarray:
    """Whether each point (in the geom's frame) lies deeper than ``margin`` inside the geom."""
    kind, s = model.geom_type[g], model.geom_size[g]
    T = mujoco.mjtGeom
    x, y, z = local.T
    if kind == T.mjGEOM_BOX:
        return np.all(np.abs(local) < s - margin, axis=1)
    if kind == T.mjGEOM_CYLINDER:
        return (np.hypot(x, y) < s[0] - margin) & (np.abs(z) < s[1] - margin)
    if kind == T.mjGEOM_CAPSULE:
        zc = np.clip(z, -s[1], s[1])
        return np.sqrt(x**2 + y**2 + (z - zc) ** 2) < s[0] - margin
    if kind == T.mjGEOM_SPHERE:
        return np.linalg.norm(local, axis=1) < s[0] - margin
    if kind == T.mjGEOM_ELLIPSOID:
        return np.linalg.norm(local / (s[:3] - margin), axis=1) < 1.0
    if kind == T.mjGEOM_MESH:
        verts, faces = _hull(model, int(model.geom_dataid[g]))
        tri = verts[faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        offset = np.einsum("ij,ij->i", n, tri[:, 0])
        return np.all(local @ n.T < offset - margin, axis=1)
    raise GraspCheckError(f"geom {model.geom(g).name}: type {mujoco.mjtGeom(kind).name} is not sampled")


def surface_samples(
    model: mujoco.MjModel, data: mujoco.MjData, body: str, spacing_m: float = SAMPLE_SPACING_M
) -> tuple[np.ndarray, np.ndarray]:
    """(points, outward unit normals), world frame, of the body's collision surface at its current
    pose (``data`` after ``mj_forward``)."""
    bid = model.body(body).id
    geoms = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == bid and model.geom_contype[g] | model.geom_conaffinity[g]
    ]
    if not geoms:
        raise GraspCheckError(f"body {body}: no collision geom")
    frames = [(data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]) for g in geoms]
    pts, nrm = [], []
    for g, (R, p) in zip(geoms, frames):
        local_p, local_n = _geom_samples(model, g, spacing_m)
        world_p, world_n = local_p @ R.T + p, local_n @ R.T
        keep = np.ones(len(world_p), bool)
        for h, (Rh, ph) in zip(geoms, frames):
            if h != g:
                keep &= ~_inside(model, h, (world_p - ph) @ Rh, 1e-4)
        pts.append(world_p[keep])
        nrm.append(world_n[keep])
    return np.vstack(pts), np.vstack(nrm)


def _xyz(p: np.ndarray) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def _held(touch: np.ndarray, facing: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """Per tip height (rows of ``touch``, the samples the pad touches): whether one of them faces
    the pad within the friction cone (``facing``), or lies inside the band (``inner``), where the
    pad's plane supports the object (an edge or a vertex, whose normals include the pad's)."""
    return np.any(touch & (facing[None, :] | inner), axis=1)


_ROWS = int(math.ceil(TIP_HEIGHT_M / SAMPLE_SPACING_M)) + 1


def _facing(a: np.ndarray, b: np.ndarray, v: np.ndarray, z: np.ndarray, z_t: float) -> bool:
    """Whether two contact patches (sample indices) face each other across the closing line: in
    some height row (``SAMPLE_SPACING_M`` tall) at least ``MIN_CONTACT_HEIGHT_M`` above the tips,
    their extents across overlap by ``MIN_CONTACT_WIDTH_M``, so that the squeezing forces can be
    collinear there (no couple to turn the object out of the fingers)."""
    a = a[z[a] >= z_t + MIN_CONTACT_HEIGHT_M]
    b = b[z[b] >= z_t + MIN_CONTACT_HEIGHT_M]
    if a.size == 0 or b.size == 0:
        return False
    ends = []
    for patch in (a, b):
        rows = np.clip(np.floor((z[patch] - z_t) / SAMPLE_SPACING_M).astype(int), 0, _ROWS - 1)
        lo, hi = np.full(_ROWS, np.inf), np.full(_ROWS, -np.inf)
        np.minimum.at(lo, rows, v[patch])
        np.maximum.at(hi, rows, v[patch])
        ends.append((lo, hi))
    (lo_a, hi_a), (lo_b, hi_b) = ends
    return bool(np.any(np.minimum(hi_a, hi_b) - np.maximum(lo_a, lo_b) >= MIN_CONTACT_WIDTH_M))


def _yaw_order(points_m: np.ndarray) -> np.ndarray:
    """Closing directions ``YAW_STEP_RAD`` apart over half a turn, from the object's narrowest
    horizontal axis (the minor principal axis of its samples) outward, both ways in turn."""
    xy = points_m[:, :2] - points_m[:, :2].mean(axis=0)
    evals, evecs = np.linalg.eigh(xy.T @ xy)
    minor = math.atan2(evecs[1, 0], evecs[0, 0])
    n = int(round(math.pi / YAW_STEP_RAD))
    k = np.array([0] + [j for i in range(1, n) for j in (i, -i)])[:n]
    return np.mod(minor + k * YAW_STEP_RAD, math.pi)


def find_grasp(
    points_m: np.ndarray, normals: np.ndarray, table_z_m: float, max_opening_m: float = MAX_OPENING_M
) -> TopGrasp | None:
    """The first top-down grasp that passes every check (see the module docstring), searching
    closing directions every ``YAW_STEP_RAD`` from the narrowest outward, offsets across them from the object's middle
    outward and, at each, tip heights from the lowest up, ``SEARCH_STEP_M`` apart; None when there is none."""
    P = np.asarray(points_m, float)
    N = np.asarray(normals, float)
    if P.ndim != 2 or P.shape[1] != 3 or N.shape != P.shape or len(P) == 0:
        raise GraspCheckError(f"points_m and normals must be the same (n, 3) arrays, got {P.shape} and {N.shape}")
    z = P[:, 2] - table_z_m
    cos_cone = 1.0 / math.sqrt(1.0 + CONE_FRICTION**2)
    widest = max_opening_m - OPENING_SLACK_M
    narrowest = MIN_OPENING_M + OPENING_SLACK_M
    heights = np.arange(TIP_CLEARANCE_M, max(TIP_CLEARANCE_M, float(z.max())), SEARCH_STEP_M)
    for yaw in _yaw_order(P):
        d = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        e = np.array([-d[1], d[0], 0.0])
        order = np.argsort(P @ e, kind="stable")
        u, v, nd, zz = P[order] @ d, P[order] @ e, N[order] @ d, z[order]
        mid = 0.5 * (v[0] + v[-1])
        offsets = np.arange(v[0], v[-1] + SEARCH_STEP_M, SEARCH_STEP_M)
        for s in offsets[np.argsort(np.abs(offsets - mid), kind="stable")]:
            f0, f1 = np.searchsorted(v, [s - FINGER_HALF_WIDTH_M, s + FINGER_HALF_WIDTH_M + 1e-12])
            p0, p1 = np.searchsorted(v, [s - PALM_HALF_WIDTH_M, s + PALM_HALF_WIDTH_M + 1e-12])
            fu, fv, fz, fn = u[f0:f1], v[f0:f1], zz[f0:f1], nd[f0:f1]
            in_tip = np.abs(fv - s) <= TIP_HALF_WIDTH_M
            # the band's width at every tip height at once; only heights where it fits go on
            bands = in_tip & (fz >= heights[:, None]) & (fz <= heights[:, None] + TIP_HEIGHT_M)
            lo = np.where(bands, fu, np.inf).min(axis=1)
            hi = np.where(bands, fu, -np.inf).max(axis=1)
            fits = np.flatnonzero((hi - lo >= narrowest) & (hi - lo <= widest))
            if fits.size == 0:
                continue
            # which pads hold, at every fitting height at once
            fb, z_ts = bands[fits], heights[fits][:, None]
            m = INTERIOR_MARGIN_M
            inner = (fz >= z_ts + m) & (fz <= z_ts + TIP_HEIGHT_M - m) & (np.abs(fv - s) <= TIP_HALF_WIDTH_M - m)
            touch_near = fb & (fu <= lo[fits][:, None] + SUPPORT_TOLERANCE_M)
            touch_far = fb & (fu >= hi[fits][:, None] - SUPPORT_TOLERANCE_M)
            held = _held(touch_near, -fn >= cos_cone, inner) & _held(touch_far, fn >= cos_cone, inner)
            for j in np.flatnonzero(held):
                k = fits[j]
                z_t = heights[k]
                band = np.flatnonzero(bands[k])
                i1, i2 = band[np.argmin(fu[band])], band[np.argmax(fu[band])]
                width = fu[i2] - fu[i1]
                if not _facing(np.flatnonzero(touch_near[j]), np.flatnonzero(touch_far[j]), fv, fz, z_t):
                    continue
                c = 0.5 * (fu[i1] + fu[i2])
                outer = 0.5 * min(width + OPEN_MARGIN_M, max_opening_m) + FINGER_FOOTPRINT_M
                above = fz >= z_t
                tol = CONTACT_TOLERANCE_M
                if np.any(above & (fu > c - outer) & (fu < fu[i1] - tol)):
                    continue
                if np.any(above & (fu < c + outer) & (fu > fu[i2] + tol)):
                    continue
                palm = max(PALM_HALF_LENGTH_M, outer)
                pu, pz = u[p0:p1], zz[p0:p1]
                if np.any((pz >= z_t + PALM_ABOVE_TIP_M - PALM_MARGIN_M) & (np.abs(pu - c) < palm)):
                    continue
                centre = c * d + s * e
                a, b = P[order[f0 + i1]], P[order[f0 + i2]]
                return TopGrasp(
                    yaw_rad=float(yaw),
                    center_m=(float(centre[0]), float(centre[1]), float(0.5 * (a[2] + b[2]))),
                    width_m=float(width),
                    tip_height_m=float(z_t),
                    contacts_m=(_xyz(a), _xyz(b)),
                )
    return None
