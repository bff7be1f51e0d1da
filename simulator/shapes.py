"""Geometry of the library's objects: materials, geoms (parts) and the convex meshes they need.

A :class:`Part` is one MJCF geom in the object's body frame (metres; quaternions w, x, y, z as
MJCF writes them) with its own volume and axis-aligned bounds, so the catalogue can state masses as
density x volume and check its sizes without compiling anything. Primitives are used wherever
they fit; a :class:`Mesh` only for a convex solid no primitive gives (prisms, frusta): MuJoCo
collides a mesh as its convex hull, so a concave outline is built from several convex parts. The
meshes are computed here with numpy (no mesh library), written as OBJ text with fixed precision,
so regenerating them gives the same bytes on any machine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # w, x, y, z (MJCF order)

IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)
#: Turns a geom's z axis onto the body's x axis (a cylinder or capsule lying along x).
Z_TO_X: Quat = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)
#: Turns a geom's z axis onto the body's y axis.
Z_TO_Y: Quat = (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)


class ShapeError(ValueError):
    """A part or mesh that cannot describe a solid (non-positive size, inside-out mesh...)."""


@dataclass(frozen=True)
class Material:
    """A material: density (kg/m^3), sliding friction and the colour it is drawn in."""

    name: str
    density_kg_m3: float
    friction: float
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Mesh:
    """A closed triangle mesh in its own frame (vertices in metres, faces counter-clockwise outward)."""

    name: str
    vertices_m: np.ndarray  # (n, 3)
    faces: np.ndarray  # (m, 3) int, 0-based

    @property
    def volume_m3(self) -> float:
        v = self.vertices_m[self.faces]
        return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)

    def obj_text(self, comment: str) -> str:
        lines = [f"# {comment}"]
        lines += [f"v {fmt_number(x)} {fmt_number(y)} {fmt_number(z)}" for x, y, z in self.vertices_m]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in self.faces]
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Part:
    """One geom. ``size`` is MJCF's (half extents, radius[, half length]); ``mesh`` names a mesh
    file for ``kind == "mesh"``, with ``mesh_scale`` applied as MJCF's ``<mesh scale>`` does."""

    kind: str  # box | cylinder | capsule | sphere | ellipsoid | mesh
    size: tuple[float, ...]
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = IDENTITY
    mesh: str | None = None
    mesh_vertices_m: np.ndarray | None = None  # unscaled, in the mesh file's frame
    mesh_volume_m3: float = 0.0  # unscaled
    mesh_scale: Vec3 = (1.0, 1.0, 1.0)

    @property
    def volume_m3(self) -> float:
        s = self.size
        if self.kind == "box":
            return 8.0 * s[0] * s[1] * s[2]
        if self.kind == "cylinder":
            return math.pi * s[0] ** 2 * 2.0 * s[1]
        if self.kind == "capsule":
            return math.pi * s[0] ** 2 * 2.0 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.kind == "sphere":
            return 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.kind == "ellipsoid":
            return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]
        if self.kind == "mesh":
            return self.mesh_volume_m3 * float(np.prod(self.mesh_scale))
        raise ShapeError(f"part kind {self.kind!r}: use box, cylinder, capsule, sphere, ellipsoid or mesh")

    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned (lo, hi) of the part in the body frame."""
        R = quat_matrix(self.quat)
        p = np.asarray(self.pos, float)
        s = self.size
        if self.kind in ("cylinder", "capsule"):
            axis = R[:, 2]
            if self.kind == "capsule":  # a segment swept by a sphere
                ext = np.abs(axis) * s[1] + s[0]
            else:
                ext = np.abs(axis) * s[1] + s[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
            return p - ext, p + ext
        if self.kind == "sphere":
            return p - s[0], p + s[0]
        if self.kind in ("box", "ellipsoid"):
            half = np.asarray(s[:3], float)
            ext = np.abs(R) @ half if self.kind == "box" else np.sqrt((R**2) @ half**2)
            return p - ext, p + ext
        if self.kind == "mesh" and self.mesh_vertices_m is not None:
            world = (self.mesh_vertices_m * np.asarray(self.mesh_scale)) @ R.T + p
            return world.min(axis=0), world.max(axis=0)
        raise ShapeError(f"part kind {self.kind!r} has no bounds")


def fmt_number(x: float) -> str:
    """A number as MJCF/OBJ text: fixed 6 decimals, trailing zeros dropped, no negative zero."""
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def quat_matrix(q: Quat) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def yaw(angle_rad: float) -> Quat:
    """A turn about z, written with w >= 0."""
    w, z = math.cos(angle_rad / 2), math.sin(angle_rad / 2)
    return (w, 0.0, 0.0, z) if w >= 0 else (-w, 0.0, 0.0, -z)


# -- primitives (full extents and diameters in metres; z defaults to resting on z = 0) ------------


def box(lx: float, ly: float, lz: float, x: float = 0.0, y: float = 0.0, z: float | None = None, quat=IDENTITY) -> Part:
    _positive(lx, ly, lz)
    return Part("box", (lx / 2, ly / 2, lz / 2), (x, y, lz / 2 if z is None else z), quat)


def cylinder(d: float, length: float, x: float = 0.0, y: float = 0.0, z: float | None = None, axis: str = "z") -> Part:
    """A cylinder of diameter ``d``; ``axis`` "z" stands it up, "x"/"y" lays it down."""
    _positive(d, length)
    quat, z0 = {"z": (IDENTITY, length / 2), "x": (Z_TO_X, d / 2), "y": (Z_TO_Y, d / 2)}[axis]
    return Part("cylinder", (d / 2, length / 2), (x, y, z0 if z is None else z), quat)


def capsule(d: float, length: float, x: float = 0.0, y: float = 0.0, z: float | None = None, quat=Z_TO_X) -> Part:
    """A capsule of diameter ``d`` whose straight part is ``length`` long."""
    _positive(d, length)
    return Part("capsule", (d / 2, length / 2), (x, y, d / 2 if z is None else z), quat)


def sphere(d: float, x: float = 0.0, y: float = 0.0, z: float | None = None) -> Part:
    _positive(d)
    return Part("sphere", (d / 2,), (x, y, d / 2 if z is None else z))


def ellipsoid(lx: float, ly: float, lz: float, x: float = 0.0, y: float = 0.0, z: float | None = None) -> Part:
    _positive(lx, ly, lz)
    return Part("ellipsoid", (lx / 2, ly / 2, lz / 2), (x, y, lz / 2 if z is None else z))


def mesh_part(mesh: Mesh, pos: Vec3 = (0.0, 0.0, 0.0), quat: Quat = IDENTITY, scale: Vec3 = (1.0, 1.0, 1.0)) -> Part:
    return Part(
        "mesh",
        (),
        pos,
        quat,
        mesh=mesh.name,
        mesh_vertices_m=mesh.vertices_m,
        mesh_volume_m3=mesh.volume_m3,
        mesh_scale=scale,
    )


def _positive(*values: float) -> None:
    if any(not (v > 0) for v in values):
        raise ShapeError(f"sizes must be > 0, got {values}")


# -- convex meshes ---------------------------------------------------------------------------------


def prism(name: str, outline_m: np.ndarray, length_m: float, plane: str = "xy") -> Mesh:
    """A convex polygon drawn in ``plane`` ("xy", "yz" or "xz": the outline's two coordinates)
    extruded over ``length_m`` along the remaining axis, centred on the origin along it."""
    outline = np.asarray(outline_m, float)
    n = len(outline)
    if n < 3 or abs(_signed_area(outline)) == 0 or plane not in ("xy", "yz", "xz"):
        raise ShapeError(f"mesh {name}: give a convex polygon of >= 3 points in plane xy, yz or xz")
    if _signed_area(outline) < 0:
        outline = outline[::-1]
    h = length_m / 2
    verts = np.vstack([np.column_stack([outline, np.full(n, -h)]), np.column_stack([outline, np.full(n, h)])])
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i)]
    faces += [(0, k + 1, k) for k in range(1, n - 1)]  # the -extrusion cap
    faces += [(n, n + k, n + k + 1) for k in range(1, n - 1)]  # the +extrusion cap
    a, b = "xyz".index(plane[0]), "xyz".index(plane[1])
    order = [a, b, 3 - a - b]
    out = np.empty_like(verts)
    out[:, order] = verts  # the outline's (a, b, extrusion) onto the frame's axes
    tri = np.asarray(faces, int)
    if order not in ([0, 1, 2], [1, 2, 0], [2, 0, 1]):  # an odd permutation mirrors: turn the faces back out
        tri = tri[:, ::-1]
    return _checked(Mesh(name, out, tri))


def frustum(name: str, d_bottom_m: float, d_top_m: float, height_m: float, segments: int = 48) -> Mesh:
    """A truncated cone standing on z = 0, ``segments`` facets around."""
    a = 2 * np.pi * np.arange(segments) / segments
    ring = np.column_stack([np.cos(a), np.sin(a)])
    lo = np.column_stack([ring * d_bottom_m / 2, np.zeros(segments)])
    hi = np.column_stack([ring * d_top_m / 2, np.full(segments, height_m)])
    n = segments
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i)]
    faces += [(0, k + 1, k) for k in range(1, n - 1)]
    faces += [(n, n + k, n + k + 1) for k in range(1, n - 1)]
    return _checked(Mesh(name, np.vstack([lo, hi]), np.asarray(faces, int)))


def revolution(name: str, profile_m: np.ndarray, sides: int = 16) -> Mesh:
    """A solid of revolution about x lying on z = 0: ``profile_m`` is (x, radius) from tip to tip
    (radius 0 at both ends, concave so the solid is convex). Its cross-section is a ``sides``-gon
    around the circle of that radius, a flat side down, so it rests on that side instead of
    balancing on a line."""
    prof = np.asarray(profile_m, float)
    if prof.ndim != 2 or len(prof) < 3 or prof[0, 1] != 0 or prof[-1, 1] != 0 or np.any(prof[1:-1, 1] <= 0):
        raise ShapeError(f"mesh {name}: the profile must run from a tip (radius 0) to a tip through radii > 0")
    ring = regular_polygon(sides, 1.0 / math.cos(math.pi / sides))  # (y, z), flat sides tangent to the unit circle
    rings = prof[1:-1]
    r_max = float(rings[:, 1].max())
    verts = [np.array([prof[0, 0], 0.0, 0.0])]
    for x, r in rings:
        verts += [np.array([x, r * y, r * z]) for y, z in ring]
    verts.append(np.array([prof[-1, 0], 0.0, 0.0]))
    v = np.array(verts)
    v[:, 2] += r_max  # the flat side of the widest ring on z = 0
    n, m = sides, len(rings)
    first, last = 0, 1 + n * m
    faces = []
    for k in range(n):
        kk = (k + 1) % n
        faces.append((first, 1 + kk, 1 + k))
        faces.append((last, 1 + (m - 1) * n + k, 1 + (m - 1) * n + kk))
        for i in range(m - 1):
            a, b = 1 + i * n + k, 1 + i * n + kk
            faces += [(a, b, b + n), (a, b + n, a + n)]
    return _checked(Mesh(name, v, np.asarray(faces, int)))


def regular_polygon(n: int, circumradius_m: float, flat_at_bottom: bool = True) -> np.ndarray:
    """A regular n-gon, counter-clockwise; with ``flat_at_bottom`` an edge lies along -y."""
    start = -np.pi / 2 + np.pi / n if flat_at_bottom else 0.0
    a = start + 2 * np.pi * np.arange(n) / n
    return np.column_stack([np.cos(a), np.sin(a)]) * circumradius_m


def _signed_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * (x * np.roll(y, -1) - np.roll(x, -1) * y).sum())


def _checked(mesh: Mesh) -> Mesh:
    if not mesh.volume_m3 > 0:
        raise ShapeError(f"mesh {mesh.name}: its faces point inward (volume {mesh.volume_m3:g} m^3)")
    return mesh


def stl_triangles(data: bytes) -> np.ndarray:
    """The (m, 3, 3) triangles of a binary STL file."""
    if len(data) < 84:
        raise ShapeError("not a binary STL file (shorter than its 84-byte header)")
    n = int(np.frombuffer(data[80:84], np.uint32)[0])
    if len(data) < 84 + 50 * n:
        raise ShapeError(f"binary STL file truncated: {n} triangles need {84 + 50 * n} bytes, got {len(data)}")
    dt = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    return np.frombuffer(data[84 : 84 + 50 * n], dt)["v"].astype(float)


def stl_mesh(name: str, data: bytes) -> Mesh:
    """A binary STL file as a :class:`Mesh` (vertices not shared between triangles)."""
    tris = stl_triangles(data)
    return _checked(Mesh(name, tris.reshape(-1, 3), np.arange(3 * len(tris)).reshape(-1, 3)))
