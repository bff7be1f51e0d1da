"""Object files: any directory of MJCF files, one object each.

Format (the built-in objects in ``simulator/assets/objects/`` and the library in its
``library/`` folder use it too):

* a ``<mujoco>`` document whose ``<worldbody>`` holds **exactly one body** — the object — with its
  geoms and, optionally, meshes (in ``<asset>``, paths relative to the file) and an ``<inertial>``;
* **no joint**: the simulator adds the free joint itself;
* no other bodies, nested or not, and no geoms directly in the worldbody;
* the body's frame is the object's frame; it is placed at a random (x, y, yaw) on the table and
  lifted so that its lowest geom point sits 1 mm above the table top (computed from the compiled
  geoms: exact for primitives and meshes' hulls), so geoms may sit anywhere in the body frame;
* optionally, a mark for an object the gripper cannot pick (too wide, too thin, too heavy):
  ``<custom><text name="fuzzygrasp:graspable" data="no: REASON"/></custom>``; ``data="yes"`` or no
  mark means graspable. ``grasp-sim trials`` skips marked objects and says so.

The object name is the file name without ``.xml``. A bad file raises :class:`ObjectFileError`
naming the file and the fix. ``builtin`` is the paper's nine objects, ``paper`` the seven of its
tables, ``library`` the generated library (:mod:`fuzzygrasp.simulator.library`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

BUILTIN_DIR = Path(__file__).resolve().parent / "assets" / "objects"
LIBRARY_DIR = BUILTIN_DIR / "library"
#: Names accepted by :func:`discover` besides a directory.
OBJECT_SETS = ("builtin", "paper", "library")
#: The custom text that marks an object not graspable (see the module docstring).
GRASPABLE_TEXT = "fuzzygrasp:graspable"
#: The paper's objects (Table 1/2); the built-in set adds the umbrella and stapler of its figures.
PAPER_OBJECTS = ("screwdriver", "glue_stick", "mouse", "hammer", "pliers", "scissors", "tape")
OBJECT_PREFIX = "obj_"
DROP_CLEARANCE_M = 0.001


class ObjectFileError(ValueError):
    """An object file that does not follow the format of this module's docstring."""

    def __init__(self, path: Path | str, message: str) -> None:
        self.path = str(path)
        super().__init__(f"{path}: {message}")


@dataclass(frozen=True)
class ObjectFile:
    """One object file; ``not_graspable`` is the reason of its mark ("" when graspable)."""

    name: str
    path: Path
    not_graspable: str = ""

    @property
    def graspable(self) -> bool:
        return not self.not_graspable


def _all_bodies(body: mujoco.MjsBody) -> list[mujoco.MjsBody]:
    out = []
    for child in body.bodies:
        out.append(child)
        out.extend(_all_bodies(child))
    return out


def load_object_spec(path: Path | str) -> mujoco.MjSpec:
    """Parse and validate one object file; the spec's single body is the object."""
    path = Path(path)
    if not path.is_file():
        raise ObjectFileError(path, "no such file; give an MJCF .xml file (see simulator/objects.py)")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:
        raise ObjectFileError(path, f"not a loadable MJCF document ({exc}); fix the XML") from exc
    world = spec.worldbody
    bodies = _all_bodies(world)
    if not bodies:
        raise ObjectFileError(path, "its <worldbody> holds no body; put the object's geoms inside one <body>")
    if len(bodies) > 1:
        names = ", ".join(b.name or "<unnamed>" for b in bodies)
        raise ObjectFileError(
            path,
            f"its <worldbody> holds {len(bodies)} bodies ({names}); an object file must hold exactly one "
            "body — merge the geoms into a single <body> (one file per object)",
        )
    if world.geoms:
        raise ObjectFileError(
            path, "geoms directly in <worldbody> would be static scenery; move them into the object's <body>"
        )
    if list(spec.joints):
        names = ", ".join(j.name or "<unnamed>" for j in spec.joints)
        raise ObjectFileError(
            path,
            f"the object has joint(s) ({names}); remove every <joint>/<freejoint> — the simulator adds the free joint itself",
        )
    if not bodies[0].geoms:
        raise ObjectFileError(path, "the object's body has no geom; add its collision geoms")
    return spec


def not_graspable_reason(spec: mujoco.MjSpec, path: Path | str) -> str:
    """The reason of the file's ``fuzzygrasp:graspable`` mark; "" when it has none or says yes."""
    for text in spec.texts:
        if text.name != GRASPABLE_TEXT:
            continue
        data = text.data.strip()
        if data == "yes":
            return ""
        if data.startswith("no:") and data[3:].strip():
            return data[3:].strip()
        raise ObjectFileError(
            path, f'custom text {GRASPABLE_TEXT}: data must be "yes" or "no: REASON", got {text.data!r}'
        )
    return ""


def split_graspable(objects: list[ObjectFile]) -> tuple[list[ObjectFile], list[ObjectFile]]:
    """(graspable, marked not graspable), each in the given order."""
    return [o for o in objects if o.graspable], [o for o in objects if not o.graspable]


def discover(objects: str | Path) -> list[ObjectFile]:
    """An object set of :data:`OBJECT_SETS` or a directory; every file is validated up front."""
    if str(objects) in ("builtin", "paper"):
        folder = BUILTIN_DIR
    elif str(objects) == "library":
        folder = LIBRARY_DIR
    else:
        folder = Path(objects)
        if not folder.is_dir():
            raise ObjectFileError(
                folder, "--objects must be 'builtin', 'paper', 'library' or a directory of object .xml files"
            )
    files = sorted(folder.glob("*.xml"))
    if not files:
        raise ObjectFileError(folder, "the directory holds no .xml object file")
    if str(objects) == "paper":
        files = sorted((f for f in files if f.stem in PAPER_OBJECTS), key=lambda f: PAPER_OBJECTS.index(f.stem))
    # validate every file before any trial runs
    return [ObjectFile(f.stem, f, not_graspable_reason(load_object_spec(f), f)) for f in files]


def add_object(scene: mujoco.MjSpec, path: Path | str, pose: tuple[float, float, float]) -> str:
    """Attach the object's body to ``scene`` with a free joint at (x, y, yaw); returns its body name."""
    spec = load_object_spec(path)
    body = _all_bodies(spec.worldbody)[0]
    if not body.name:
        body.name = Path(path).stem
    x, y, yaw = pose
    frame = scene.worldbody.add_frame()
    frame.pos = [x, y, 0.0]
    frame.quat = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    attached = frame.attach_body(body, OBJECT_PREFIX, "")
    attached.add_freejoint(name=OBJECT_PREFIX + "free")
    return attached.name


def _geom_lowest_z(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> float:
    """Lowest world z of one geom: exact for spheres, capsules, cylinders, ellipsoids, boxes and
    meshes (their convex hull's lowest vertex); the bounding box's lowest corner otherwise."""
    R = data.geom_xmat[g].reshape(3, 3)
    p = data.geom_xpos[g]
    size = model.geom_size[g]
    kind = model.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(p[2] - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(p[2] - abs(R[2, 2]) * size[1] - size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return float(p[2] - abs(R[2, 2]) * size[1] - size[0] * np.sqrt(max(0.0, 1.0 - R[2, 2] ** 2)))
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return float(p[2] - np.sqrt((R[2] ** 2) @ size**2))
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(p[2] - np.abs(R[2]) @ size)
    if kind == mujoco.mjtGeom.mjGEOM_MESH and model.geom_dataid[g] >= 0:
        mesh = model.geom_dataid[g]
        adr, n = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        return float((model.mesh_vert[adr : adr + n] @ R[2] + p[2]).min())
    center = model.geom_aabb[g, :3]
    half = model.geom_aabb[g, 3:]
    corners = center + _SIGNS * half
    return float((corners @ R.T + p)[:, 2].min())


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def object_lowest_z(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> float:
    """Lowest world z of the body's geoms."""
    bid = model.body(body).id
    return min(_geom_lowest_z(model, data, g) for g in range(model.ngeom) if model.geom_bodyid[g] == bid)


def place_object(
    model: mujoco.MjModel, data: mujoco.MjData, body: str, x: float, y: float, yaw: float, table_z: float
) -> None:
    """Set the free joint to (x, y, yaw), resting DROP_CLEARANCE_M above the table top."""
    jid = model.body(body).jntadr[0]
    qadr = model.jnt_qposadr[jid]
    dadr = model.jnt_dofadr[jid]
    data.qpos[qadr : qadr + 3] = [x, y, 0.0]
    data.qpos[qadr + 3 : qadr + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    data.qvel[dadr : dadr + 6] = 0.0
    mujoco.mj_forward(model, data)
    dz = table_z + DROP_CLEARANCE_M - object_lowest_z(model, data, body)
    data.qpos[qadr + 2] += dz
    mujoco.mj_forward(model, data)


def hide_object(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> None:
    """Park the object under the floor, out of sight (for the empty-table background frame)."""
    jid = model.body(body).jntadr[0]
    qadr = model.jnt_qposadr[jid]
    dadr = model.jnt_dofadr[jid]
    data.qpos[qadr : qadr + 7] = [0.0, 0.0, -3.0, 1.0, 0.0, 0.0, 0.0]  # under the opaque floor
    data.qvel[dadr : dadr + 6] = 0.0
    mujoco.mj_forward(model, data)
