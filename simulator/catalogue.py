"""The object library's catalogue: what each object is, its real size, material and mass.

Every object rests in its body frame as it would on a table (z up, lowest point on z = 0, x along
its length). Its mass is the material's density times the object's real volume, or, for packaged
goods and assembled things whose inside is not one material (a full can, a Rubik's cube), the
typical mass of the product. Friction is the material's (dry, against a hard surface). An object
the gripper cannot pick from above carries the reason (``graspable``), written into its file as
the ``fuzzygrasp:graspable`` mark (see :mod:`fuzzygrasp.simulator.objects`). Five objects reuse
robosuite's MIT-licensed meshes, copied into the library with the licence; two more are its
nut-assembly nuts.
"""

from __future__ import annotations

import importlib.metadata
import math
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from fuzzygrasp.simulator import shapes as S
from fuzzygrasp.simulator.shapes import Material, Mesh, Part

# fmt: off
MATERIALS = {m.name: m for m in (
    Material("pine", 500.0, 0.45, (0.85, 0.7, 0.45, 1.0)),
    Material("beech", 720.0, 0.45, (0.8, 0.6, 0.35, 1.0)),
    Material("cedar", 480.0, 0.45, (0.95, 0.75, 0.1, 1.0)),
    Material("paperboard", 700.0, 0.45, (0.9, 0.85, 0.7, 1.0)),
    Material("abs", 1050.0, 0.4, (0.2, 0.2, 0.2, 1.0)),
    Material("polypropylene", 905.0, 0.35, (0.9, 0.9, 0.92, 1.0)),
    Material("hdpe", 950.0, 0.35, (0.95, 0.95, 0.95, 1.0)),
    Material("pet", 1380.0, 0.35, (0.55, 0.75, 0.9, 1.0)),
    Material("pla", 1240.0, 0.4, (0.75, 0.55, 0.2, 1.0)),
    Material("pvc", 1380.0, 0.4, (0.2, 0.35, 0.75, 1.0)),
    Material("vinyl_eraser", 1500.0, 0.8, (0.95, 0.95, 0.95, 1.0)),
    Material("rubber", 1200.0, 0.9, (0.25, 0.25, 0.25, 1.0)),
    Material("felt", 0.0, 0.6, (0.8, 0.9, 0.2, 1.0)),
    Material("glass", 2500.0, 0.4, (0.3, 0.5, 0.35, 1.0)),
    Material("stoneware", 2300.0, 0.5, (0.3, 0.45, 0.65, 1.0)),
    Material("porcelain", 2400.0, 0.5, (0.95, 0.95, 0.93, 1.0)),
    Material("aluminium", 2700.0, 0.45, (0.75, 0.76, 0.78, 1.0)),
    Material("steel", 7850.0, 0.4, (0.5, 0.52, 0.55, 1.0)),
    Material("paraffin", 900.0, 0.3, (0.95, 0.9, 0.8, 1.0)),
    Material("soap", 1050.0, 0.5, (0.6, 0.85, 0.75, 1.0)),
    Material("butter", 911.0, 0.3, (0.95, 0.85, 0.4, 1.0)),
    Material("bread", 250.0, 0.6, (0.75, 0.5, 0.25, 1.0)),
    Material("fruit", 950.0, 0.5, (0.95, 0.85, 0.15, 1.0)),
    Material("whole_egg", 1030.0, 0.4, (0.92, 0.85, 0.72, 1.0)),
    Material("ionomer", 0.0, 0.4, (0.97, 0.97, 0.97, 1.0)),
)}
# fmt: on

#: The robosuite release the meshes are copied from, where they are inside its wheel, and where
#: the library keeps its copies.
ROBOSUITE_VERSION = "1.5.2"
ROBOSUITE_MESH_DIR = "objects/meshes"
ROBOSUITE_COPY_DIR = "meshes/robosuite"


def robosuite_mesh_bytes(file_name: str) -> bytes:
    """One of robosuite's object meshes, read from its installed wheel (``ROBOSUITE_VERSION``)."""
    from fuzzygrasp.simulator.world import robosuite_assets_dir

    installed = importlib.metadata.version("robosuite")
    if installed != ROBOSUITE_VERSION:
        raise S.ShapeError(
            f"robosuite {installed} is installed; the library copies {ROBOSUITE_VERSION}'s meshes: install "
            f"robosuite=={ROBOSUITE_VERSION}, or set ROBOSUITE_VERSION and regenerate the library"
        )
    return (robosuite_assets_dir() / ROBOSUITE_MESH_DIR / file_name).read_bytes()


@dataclass(frozen=True)
class LibraryObject:
    """One library object. ``mass_kg`` None: density x ``volume_m3`` (None: the parts' volumes)."""

    name: str
    title: str
    size_mm: tuple[float, float, float]
    material: str
    parts: tuple[Part, ...]
    mass_kg: float | None = None
    mass_note: str = ""
    volume_m3: float | None = None
    graspable: str = ""  # empty: graspable; else "no: <reason>"
    rgba: tuple[float, float, float, float] | None = None
    rolls: bool = False  # round on the table: rolling friction (condim 6)
    meshes: tuple[Mesh, ...] = ()
    robosuite_meshes: tuple[str, ...] = ()  # file names under ROBOSUITE_MESH_DIR
    source: str = "generated"
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def mat(self) -> Material:
        return MATERIALS[self.material]

    @property
    def solid_volume_m3(self) -> float:
        return self.volume_m3 if self.volume_m3 is not None else sum(p.volume_m3 for p in self.parts)

    @property
    def total_mass_kg(self) -> float:
        if self.mass_kg is not None:
            return self.mass_kg
        return self.mat.density_kg_m3 * self.solid_volume_m3

    @property
    def mass_origin(self) -> str:
        if self.mass_kg is not None:
            return self.mass_note or "typical mass of the product"
        vol_cm3 = self.solid_volume_m3 * 1e6
        return f"{self.material} {self.mat.density_kg_m3:g} kg/m^3 x {vol_cm3:.1f} cm^3"

    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        los, his = zip(*(p.bounds_m() for p in self.parts))
        return np.min(los, axis=0), np.max(his, axis=0)


def _ring(
    d_outer: float, d_inner: float, z0: float, z1: float, segments: int = 24, tangential_overlap: float = 1.01
) -> list[Part]:
    """A tube wall as ``segments`` boxes (a mesh would collide as its hull, a solid cylinder)."""
    r_out, r_in = d_outer / 2, d_inner / 2
    half_t = r_out * math.tan(math.pi / segments) * tangential_overlap
    r_mid, half_r = (r_out + r_in) / 2, (r_out - r_in) / 2
    # the segment's outer face sits at r_out: its corners poke out by <1 % of the radius
    parts = []
    for k in range(segments):
        a = 2 * math.pi * k / segments
        parts.append(
            Part(
                "box",
                (half_r, half_t, (z1 - z0) / 2),
                (r_mid * math.cos(a), r_mid * math.sin(a), (z0 + z1) / 2),
                S.yaw(a),
            )
        )
    return parts


def _robosuite(
    name: str,
    title: str,
    stl: str,
    size_mm: tuple[float, float, float],
    material: str,
    mass_kg: float | None,
    mass_note: str = "",
    rgba: tuple[float, float, float, float] | None = None,
    rolls: bool = False,
) -> LibraryObject:
    """A robosuite mesh scaled to ``size_mm`` (its bounding box), centred, standing on z = 0."""
    mesh = S.stl_mesh(name, robosuite_mesh_bytes(stl))
    lo, hi = mesh.vertices_m.min(axis=0), mesh.vertices_m.max(axis=0)
    sx, sy, sz = (float(round(s / 1000.0 / e, 4)) for s, e in zip(size_mm, hi - lo))
    scale = (sx, sy, sz)
    centre = (lo + hi) / 2
    pos = (-centre[0] * scale[0], -centre[1] * scale[1], -lo[2] * scale[2])
    part = S.mesh_part(Mesh(f"robosuite_{stl[:-4]}", mesh.vertices_m, mesh.faces), pos, scale=scale)
    return LibraryObject(
        name,
        title,
        size_mm,
        material,
        (part,),
        mass_kg=mass_kg,
        mass_note=mass_note,
        rgba=rgba,
        rolls=rolls,
        robosuite_meshes=(stl,),
        source=f"robosuite {ROBOSUITE_VERSION} {ROBOSUITE_MESH_DIR}/{stl} (MIT), scaled {scale[0]:g} x {scale[1]:g} x {scale[2]:g}",
    )


def _polygon_ring(
    name: str, sides: int, apothem_out_m: float, apothem_in_m: float, thickness_m: float
) -> tuple[Mesh, tuple[Part, ...]]:
    """A flat regular ``sides``-gon ring lying on z = 0, a flat of both polygons facing +x: one
    convex trapezoid prism (its mesh) turned ``sides`` times, as MuJoCo collides a mesh as its hull."""
    half = math.pi / sides
    r_out, r_in = apothem_out_m / math.cos(half), apothem_in_m / math.cos(half)
    outline = np.array(
        [[r * math.cos(a), r * math.sin(a)] for r, a in ((r_in, -half), (r_out, -half), (r_out, half), (r_in, half))]
    )
    seg = S.prism(name, outline, thickness_m, "xy")
    parts = tuple(S.mesh_part(seg, (0.0, 0.0, thickness_m / 2), S.yaw(2 * k * half)) for k in range(sides))
    return seg, parts


def _hex_nut() -> LibraryObject:
    """M20 nut (DIN 934): 30 mm across flats, 16 mm thick, a hexagonal 20 mm bore."""
    seg, parts = _polygon_ring("hex_nut_m20_side", 6, 0.015, 0.010, 0.016)
    return LibraryObject(
        "hex_nut_m20",
        "Hex nut M20 (DIN 934), lying flat",
        (30.0, 34.64, 16.0),
        "steel",
        parts,
        meshes=(seg,),
        notes=("The 20 mm bore is hexagonal (six convex sides).",),
    )


def _round_nut() -> LibraryObject:
    """robosuite's nut-assembly round nut (``objects/round-nut.xml``): its eight boxes are an
    octagonal ring (apothems 31.2 and 53.7 mm) that overlap at the corners, re-cut as eight
    trapezoid prisms; its handle box starts at the ring's outer flat instead of inside it."""
    seg, ring = _polygon_ring("round_nut_side", 8, 0.0537, 0.0312, 0.020)
    handle = S.box(0.03155, 0.03175, 0.020, 0.0537 + 0.03155 / 2, 0.0)
    return LibraryObject(
        "round_nut",
        "Round nut with handle (robosuite nut-assembly), PLA",
        (139.0, 107.4, 20.0),
        "pla",
        (*ring, handle),
        meshes=(seg,),
        source=f"robosuite {ROBOSUITE_VERSION} objects/round-nut.xml (MIT), re-cut without overlap",
        notes=("The ring is octagonal, as robosuite draws it.",),
    )


def _banana() -> LibraryObject:
    """Four capsules along a 110 mm arc, lying with its curve flat on the table."""
    r_arc, d, span = 0.110, 0.034, math.radians(90)
    n = 4
    angles = np.linspace(-span / 2, span / 2, n + 1)
    pts = np.column_stack([r_arc * np.sin(angles), r_arc * (1 - np.cos(angles))])
    parts = []
    for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
        length = math.hypot(x1 - x0, y1 - y0)
        heading = math.atan2(y1 - y0, x1 - x0)
        q = S.quat_matrix(S.yaw(heading)) @ S.quat_matrix(S.Z_TO_X)
        parts.append(S.capsule(d, length, (x0 + x1) / 2, (y0 + y1) / 2, quat=_matrix_quat(q)))
    y_mid = (pts[:, 1].max() + 0) / 2
    parts = [Part(p.kind, p.size, (p.pos[0], p.pos[1] - y_mid, p.pos[2]), p.quat) for p in parts]
    arc_len = r_arc * span
    volume = math.pi * (d / 2) ** 2 * arc_len + 4 / 3 * math.pi * (d / 2) ** 3  # a bent tube with round ends
    return LibraryObject(
        "banana", "Banana, lying on its side", (189.6, 66.2, 34.0), "fruit", tuple(parts), volume_m3=volume, rolls=True
    )


def _profile(length: float, breadth: float, p: float, q: float, n: int = 24) -> np.ndarray:
    """(x, radius) of a body of revolution, radius ``breadth/2 * (1 - |u|^p)^q`` for u in [-1, 1]:
    an ellipse for p = 2, q = 1/2; pointed ends (a lemon) for q > 1/2."""
    u = np.sin(np.linspace(-np.pi / 2, np.pi / 2, n + 1))
    r = breadth / 2 * (1 - np.abs(u) ** p) ** q
    r[0] = r[-1] = 0.0
    return np.column_stack([u * length / 2, r])


def _matrix_quat(R: np.ndarray) -> S.Quat:
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    if w > 1e-6:
        return (w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w))
    raise S.ShapeError("rotation of 180 degrees: give the quaternion directly")


def _mug(
    name: str,
    title: str,
    d_out: float,
    height: float,
    wall: float,
    bottom: float,
    handle: tuple[float, float, float, float, float, float],
    material: str,
) -> LibraryObject:
    """A cup: a bottom disc, a 24-box wall and a C-shaped handle on +x (arm length, arm width
    along y, arm thickness, grip bar thickness, handle's lowest z, its top z)."""
    arm, width, arm_t, bar_t, z_lo, z_hi = handle
    r = d_out / 2
    root = r - 0.001  # the arms start 1 mm inside the wall
    parts = [S.cylinder(d_out, bottom)] + _ring(d_out, d_out - 2 * wall, bottom, height)
    for z in (z_lo + arm_t / 2, z_hi - arm_t / 2):
        parts.append(S.box(arm, width, arm_t, root + arm / 2, 0.0, z))
    parts.append(S.box(bar_t, width, z_hi - z_lo, root + arm + bar_t / 2, 0.0, (z_lo + z_hi) / 2))
    volume = (
        math.pi * r**2 * bottom
        + math.pi * (r**2 - (r - wall) ** 2) * (height - bottom)
        + 2 * (arm - 0.001) * width * arm_t
        + bar_t * width * (z_hi - z_lo)
    )
    size = ((root + arm + bar_t + r) * 1000, d_out * 1000, height * 1000)
    return LibraryObject(name, title, size, material, tuple(parts), volume_m3=volume)


@cache
def catalogue() -> tuple[LibraryObject, ...]:
    """Every library object, sorted by name (reads robosuite's meshes from its wheel)."""
    objs: list[LibraryObject] = []
    add = objs.append
    # fmt: off

    # -- robosuite's meshes ----------------------------------------------------------------------
    add(_robosuite("bottle", "Glass bottle, 200 ml, full", "bottle.stl", (55.2, 58.6, 160.0), "glass", 0.35,
                   "typical: 0.15 kg of glass + 0.2 kg of drink"))
    add(_robosuite("soda_can", "Soda can, 330 ml, full", "can.stl", (66.0, 66.0, 115.0), "aluminium", 0.345,
                   "typical: 330 ml of drink + 13 g can", rgba=(0.8, 0.1, 0.12, 1.0)))
    add(_robosuite("bread_roll", "Bread roll", "bread.stl", (60.0, 50.0, 48.0), "bread", None))
    add(_robosuite("cereal_box", "Cereal box, single portion", "cereal.stl", (100.0, 30.0, 150.0), "paperboard", 0.05,
                   "typical: 35 g of cereal + 15 g carton", rgba=(0.95, 0.75, 0.15, 1.0)))
    add(_robosuite("milk_carton", "Milk carton, 250 ml, full", "milk.stl", (44.2, 44.2, 160.0), "paperboard", 0.27,
                   "typical: 250 ml of milk + 12 g carton", rgba=(0.95, 0.95, 0.97, 1.0)))
    # robosuite's nut-assembly square nut (models/assets/objects/square-nut.xml), its boxes re-cut
    # so they do not overlap, 3D-printed in PLA
    add(LibraryObject("square_nut", "Square nut with handle (robosuite nut-assembly), PLA", (123.0, 87.5, 20.0), "pla", (
        S.box(0.021, 0.0875, 0.02, -0.05100, 0.0), S.box(0.021, 0.0875, 0.02, 0.01550, 0.0),
        S.box(0.0455, 0.021, 0.02, -0.01775, 0.03325), S.box(0.0455, 0.021, 0.02, -0.01775, -0.03325),
        S.box(0.0355, 0.03175, 0.02, 0.04375, 0.0),
    ), source=f"robosuite {ROBOSUITE_VERSION} objects/square-nut.xml (MIT), boxes re-cut without overlap"))

    # -- boxes: the narrow side across the gripper's range (10 .. 80 mm) --------------------------
    add(LibraryObject("square_dowel", "Square pine dowel 10 x 10 mm, lying", (150.0, 10.0, 10.0), "pine",
                      (S.box(0.150, 0.010, 0.010),)))
    add(LibraryObject("eraser", "Vinyl eraser", (62.0, 22.0, 12.0), "vinyl_eraser", (S.box(0.062, 0.022, 0.012),)))
    add(LibraryObject("matchbox", "Matchbox, full", (53.0, 36.0, 16.0), "paperboard", (S.box(0.053, 0.036, 0.016),),
                      mass_kg=0.010, mass_note="typical: 6 g box + ~40 matches", rgba=(0.8, 0.2, 0.15, 1.0)))
    add(LibraryObject("wooden_block", "Toy building block, 40 mm beech cube", (40.0, 40.0, 40.0), "beech",
                      (S.box(0.040, 0.040, 0.040),)))
    add(LibraryObject("soap_bar", "Bar of soap", (85.0, 55.0, 25.0), "soap", (S.box(0.085, 0.055, 0.025),)))
    add(LibraryObject("rubiks_cube", "Rubik's cube, 57 mm", (57.0, 57.0, 57.0), "abs", (S.box(0.057, 0.057, 0.057),),
                      mass_kg=0.100, mass_note="typical (hollow ABS mechanism)", rgba=(0.9, 0.15, 0.1, 1.0)))
    add(LibraryObject("deck_of_cards", "Deck of playing cards in its box, lying", (88.0, 63.0, 19.0), "paperboard",
                      (S.box(0.088, 0.063, 0.019),), mass_kg=0.100, mass_note="typical: 52 cards x 1.8 g + box",
                      rgba=(0.15, 0.25, 0.7, 1.0)))
    add(LibraryObject("butter_block", "Butter, 250 g block in foil", (110.0, 68.0, 36.0), "butter",
                      (S.box(0.110, 0.068, 0.036),)))
    add(LibraryObject("juice_box", "Juice box, 200 ml, full, standing", (63.0, 40.0, 105.0), "paperboard",
                      (S.box(0.063, 0.040, 0.105),), mass_kg=0.215, mass_note="typical: 200 ml of juice + 10 g carton",
                      rgba=(0.3, 0.7, 0.25, 1.0)))
    add(LibraryObject("tea_box", "Box of tea bags", (125.0, 80.0, 65.0), "paperboard", (S.box(0.125, 0.080, 0.065),),
                      mass_kg=0.090, mass_note="typical: 40 tea bags + carton", rgba=(0.55, 0.2, 0.45, 1.0),
                      graspable="no: 80 mm across its narrowest side, wider than the gripper's 70.8 mm opening"))
    add(LibraryObject("smartphone", "Smartphone, lying flat", (147.0, 71.5, 7.8), "glass", (S.box(0.147, 0.0715, 0.0078),),
                      mass_kg=0.172, mass_note="typical 6.1-inch phone", rgba=(0.12, 0.12, 0.14, 1.0),
                      graspable="no: 71.5 mm across its narrowest side, wider than the gripper's 70.8 mm opening"))

    # -- cylinders and round things (10 .. 80 mm across) ------------------------------------------
    add(LibraryObject("aa_battery", "AA battery, lying", (50.5, 14.5, 14.5), "steel", (S.cylinder(0.0145, 0.0505, axis="x"),),
                      mass_kg=0.023, mass_note="typical alkaline AA", rgba=(0.85, 0.6, 0.1, 1.0), rolls=True))
    add(LibraryObject("marker_pen", "Whiteboard marker, lying", (138.0, 18.0, 18.0), "polypropylene",
                      (S.cylinder(0.018, 0.138, axis="x"),), mass_kg=0.016, mass_note="typical (hollow body, ink)",
                      rgba=(0.15, 0.3, 0.8, 1.0), rolls=True))
    add(LibraryObject("d_battery", "D battery, standing", (34.2, 34.2, 61.5), "steel", (S.cylinder(0.0342, 0.0615),),
                      mass_kg=0.140, mass_note="typical alkaline D", rgba=(0.85, 0.6, 0.1, 1.0)))
    add(LibraryObject("pill_bottle", "Pill bottle with cap, half full", (42.0, 42.0, 80.0), "hdpe",
                      (S.cylinder(0.040, 0.065), S.cylinder(0.042, 0.015, z=0.0725)), mass_kg=0.045,
                      mass_note="typical: 20 g bottle and cap + 25 g of pills", rgba=(0.9, 0.55, 0.15, 1.0)))
    add(LibraryObject("pillar_candle", "Pillar candle 50 x 75 mm", (50.0, 50.0, 75.0), "paraffin",
                      (S.cylinder(0.050, 0.075),)))
    shoulder = S.frustum("water_bottle_shoulder", 0.065, 0.028, 0.035)
    add(LibraryObject("water_bottle", "Water bottle, 500 ml PET, full", (65.0, 65.0, 205.0), "pet",
                      (S.cylinder(0.065, 0.150), S.mesh_part(shoulder, (0.0, 0.0, 0.150)), S.cylinder(0.028, 0.020, z=0.195)),
                      mass_kg=0.52, mass_note="typical: 500 ml of water + 20 g bottle", meshes=(shoulder,)))
    add(LibraryObject("food_can", "Food can, 400 g, full", (73.0, 73.0, 110.0), "steel", (S.cylinder(0.073, 0.110),),
                      mass_kg=0.46, mass_note="typical: 400 g of food + 60 g tin-plate can", rgba=(0.7, 0.72, 0.75, 1.0),
                      graspable="no: 73 mm across, wider than the gripper's 70.8 mm opening; a chord off its axis "
                                "fits, but the tips would touch it on their edges only"))
    add(LibraryObject("tennis_ball", "Tennis ball", (67.0, 67.0, 67.0), "felt", (S.sphere(0.067),), mass_kg=0.058,
                      mass_note="ITF rules: 56.0-59.4 g", rolls=True))
    add(LibraryObject("golf_ball", "Golf ball", (42.7, 42.7, 42.7), "ionomer", (S.sphere(0.0427),), mass_kg=0.0459,
                      mass_note="R&A rules: at most 45.93 g", rolls=True))
    egg = S.revolution("egg", _profile(0.057, 0.044, 2.0, 0.5))
    add(LibraryObject("egg", "Hen's egg, lying", (57.0, 44.0, 44.0), "whole_egg", (S.mesh_part(egg),), meshes=(egg,),
                      rolls=True, notes=("Drawn symmetric (a prolate spheroid), so that it lies level.",)))
    lemon = S.revolution("lemon", _profile(0.072, 0.054, 2.5, 0.7))
    add(LibraryObject("lemon", "Lemon, lying", (72.0, 54.0, 54.0), "fruit", (S.mesh_part(lemon),), meshes=(lemon,),
                      rolls=True))
    add(LibraryObject("steel_weight_2kg", "Steel weight with knob, 2 kg", (60.0, 60.0, 110.0), "steel",
                      (S.cylinder(0.060, 0.090), S.cylinder(0.030, 0.020, z=0.100)),
                      graspable="no: 2.1 kg, more than the 0.82 kg two 20 N fingers hold on steel (friction 0.4, safety 2)"))

    # -- thin plates -----------------------------------------------------------------------------
    add(LibraryObject("credit_card", "Payment card, lying", (85.6, 54.0, 0.76), "pvc", (S.box(0.0856, 0.054, 0.00076),),
                      graspable="no: 0.76 mm thick; the finger tips cannot close on its edges from above"))
    add(LibraryObject("ruler", "Wooden ruler, 15 cm", (170.0, 30.0, 4.0), "beech", (S.box(0.170, 0.030, 0.004),),
                      graspable="no: 4 mm thick; the finger tips, 2 mm above the table, let a plate this thin slip "
                                "(5 mm of steel holds)"))
    add(LibraryObject("steel_plate", "Steel plate 100 x 50 x 5 mm", (100.0, 50.0, 5.0), "steel", (S.box(0.100, 0.050, 0.005),)))
    add(LibraryObject("spanner", "Open-end spanner, 13 mm", (160.0, 30.0, 6.0), "steel", (
        S.box(0.100, 0.014, 0.005), S.box(0.030, 0.030, 0.006, -0.065), S.box(0.030, 0.030, 0.006, 0.065),
    ), notes=("The jaws are drawn solid.",)))

    # -- L- and T-shapes -------------------------------------------------------------------------
    add(LibraryObject("l_block", "L-shaped wooden block (25 mm cells), lying", (50.0, 75.0, 20.0), "beech", (
        S.box(0.025, 0.075, 0.020, -0.0125, 0.0), S.box(0.025, 0.025, 0.020, 0.0125, -0.025),
    )))
    add(LibraryObject("t_block", "T-shaped wooden block (25 mm cells), lying", (75.0, 50.0, 20.0), "beech", (
        S.box(0.075, 0.025, 0.020, 0.0, 0.0125), S.box(0.025, 0.025, 0.020, 0.0, -0.0125),
    )))
    add(LibraryObject("angle_bracket", "Aluminium angle 40 x 40 x 4 mm, 50 mm long, one flange down", (50.0, 40.0, 40.0),
                      "aluminium", (S.box(0.050, 0.040, 0.004), S.box(0.050, 0.004, 0.036, 0.0, 0.018, 0.022)),
                      graspable="no: its 4 mm flanges are too thin to pinch from above, and lengthwise its L-shaped "
                                "ends do not face each other over the tips' width"))
    add(LibraryObject("t_bracket", "Aluminium T-profile 40 x 40 x 4 mm, 50 mm long, flange down", (50.0, 40.0, 40.0),
                      "aluminium", (S.box(0.050, 0.040, 0.004), S.box(0.050, 0.004, 0.036, 0.0, 0.0, 0.022))))

    # -- handles and cups ------------------------------------------------------------------------
    add(_mug("coffee_mug", "Coffee mug, stoneware", 0.080, 0.090, 0.006, 0.006,
             (0.025, 0.012, 0.010, 0.010, 0.018, 0.078), "stoneware"))
    add(_mug("espresso_cup", "Espresso cup, porcelain", 0.062, 0.058, 0.005, 0.005,
             (0.018, 0.008, 0.006, 0.006, 0.015, 0.048), "porcelain"))
    add(LibraryObject("drawer_handle", "Bar handle, 128 mm centres, standing on its legs", (160.0, 12.0, 42.0), "aluminium", (
        S.cylinder(0.012, 0.160, z=0.036, axis="x"), S.cylinder(0.010, 0.030, -0.064), S.cylinder(0.010, 0.030, 0.064),
    )))
    pot = S.frustum("yogurt_pot", 0.050, 0.062, 0.072)
    add(LibraryObject("yogurt_pot", "Yogurt pot, 150 g, sealed", (62.0, 62.0, 72.0), "polypropylene", (S.mesh_part(pot),),
                      mass_kg=0.160, mass_note="typical: 150 g of yogurt + 10 g pot", meshes=(pot,)))

    # -- other convex meshes ---------------------------------------------------------------------
    hexagon = S.prism("pencil", S.regular_polygon(6, 0.0075 / math.sqrt(3)), 0.175, "yz")
    add(LibraryObject("pencil", "Hexagonal pencil, lying on a face", (175.0, 8.66, 7.5), "cedar",
                      (S.mesh_part(hexagon, (0.0, 0.0, 0.00375)),), mass_kg=0.006,
                      mass_note="typical: cedar, graphite core and paint", meshes=(hexagon,),
                      graspable="no: lying, it is widest at an edge 3.75 mm up, less than the 2.5 mm of contact the "
                                "check wants above tips 2 mm over the table"))
    tri = S.prism("chocolate_bar", np.array([[-0.018, 0.0], [0.018, 0.0], [0.0, 0.018 * math.sqrt(3)]]), 0.200, "yz")
    add(LibraryObject("chocolate_bar", "Triangular chocolate bar, 100 g in its carton", (200.0, 36.0, 31.18), "paperboard",
                      (S.mesh_part(tri),), mass_kg=0.110, mass_note="100 g of chocolate + 10 g carton",
                      rgba=(0.95, 0.85, 0.35, 1.0), meshes=(tri,),
                      graspable="no: its sides slope 30 degrees off vertical, so parallel fingers from above squeeze it "
                                "upward (tan 30 = 0.58, more than the friction 0.5 the grasp check allows)"))
    wedge = S.prism("door_wedge", np.array([[-0.060, 0.0], [0.060, 0.0], [0.060, 0.030], [-0.060, 0.002]]), 0.040, "xz")
    add(LibraryObject("door_wedge", "Rubber door wedge", (120.0, 40.0, 30.0), "rubber", (S.mesh_part(wedge),),
                      meshes=(wedge,)))
    add(_hex_nut())
    add(_round_nut())

    # -- other compound shapes -------------------------------------------------------------------
    add(LibraryObject("wooden_spoon", "Wooden spoon, lying", (258.0, 44.0, 12.0), "beech", (
        S.ellipsoid(0.060, 0.044, 0.012, -0.100), S.box(0.200, 0.014, 0.008, 0.028),
    ), volume_m3=4 / 3 * math.pi * 0.030 * 0.022 * 0.006 + 0.198 * 0.014 * 0.008))
    add(_banana())
    # fmt: on
    return tuple(sorted(objs, key=lambda o: o.name))
