"""The object library's files: the catalogue written as one-body MJCF files, meshes beside them.

    python -m fuzzygrasp.simulator.library --write   # regenerate simulator/assets/objects/library/
    python -m fuzzygrasp.simulator.library --check   # exit 1 if the committed files differ
    python -m fuzzygrasp.simulator.library --table   # the library as a markdown table

The output is deterministic (fixed number formatting, sorted objects) and committed; a test
checks that the committed files equal what this writes. robosuite's meshes are *copied* from its
wheel, byte for byte, with its licence beside them, rather than referenced from the installed
wheel: an object file then loads anywhere as plain MJCF (``--objects DIR`` on a copy, MuJoCo's
viewer), and a robosuite upgrade cannot change the benchmark's objects underneath it (the check
then fails instead).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
from pathlib import Path

from fuzzygrasp.simulator import shapes as S
from fuzzygrasp.simulator.catalogue import (
    ROBOSUITE_COPY_DIR,
    ROBOSUITE_VERSION,
    LibraryObject,
    catalogue,
    robosuite_mesh_bytes,
)
from fuzzygrasp.simulator.objects import GRASPABLE_TEXT, LIBRARY_DIR
from fuzzygrasp.simulator.world import GRIP_FORCE_N, MAX_OPENING_M

#: Torsional and (for objects that roll) rolling friction of every library geom.
TORSIONAL_FRICTION = 0.005
ROLLING_FRICTION_M = 0.0001
ROLLING_FRICTION_ROUND_M = 0.0003
#: Safety factor on the mass two fingers hold by friction alone (:func:`holdable_mass_kg`).
PAYLOAD_SAFETY = 2.0
GRAVITY_M_S2 = 9.81


def holdable_mass_kg(friction: float) -> float:
    """The heaviest object two fingers squeezing with ``GRIP_FORCE_N`` each hold by friction
    ``friction``, with a safety factor of ``PAYLOAD_SAFETY`` (for the lift's acceleration and an
    off-centre grip)."""
    return 2.0 * friction * GRIP_FORCE_N / (GRAVITY_M_S2 * PAYLOAD_SAFETY)


def robosuite_licence_bytes() -> bytes:
    text = importlib.metadata.distribution("robosuite").read_text("licenses/LICENSE")
    if not text:
        raise FileNotFoundError("robosuite's wheel has no licenses/LICENSE in its metadata")
    return text.encode()


def _fmt(values) -> str:
    return " ".join(S.fmt_number(float(v)) for v in values)


def _comment(text: str) -> str:
    if "--" in text:
        raise S.ShapeError(f"an XML comment cannot hold '--': {text!r}")
    return text


def object_xml(obj: LibraryObject) -> str:
    """The object's MJCF file (see :mod:`fuzzygrasp.simulator.objects` for the format)."""
    mat = obj.mat
    rgba = obj.rgba or mat.rgba
    mass = obj.total_mass_kg
    vols = [p.volume_m3 for p in obj.parts]
    rolling = ROLLING_FRICTION_ROUND_M if obj.rolls else ROLLING_FRICTION_M
    condim = 6 if obj.rolls else 4
    size = " x ".join(S.fmt_number(v) for v in obj.size_mm)
    head = [
        "Written from simulator/catalogue.py by `python -m fuzzygrasp.simulator.library` (option write):",
        "edit the catalogue, not this file.",
        f"{obj.title}: {size} mm, {S.fmt_number(round(mass, 4))} kg ({obj.mass_origin}),",
        f"{obj.material}, friction {S.fmt_number(mat.friction)}. Source: {obj.source}.",
        *obj.notes,
    ]
    if obj.graspable:
        head.append(f"Not graspable: {obj.graspable[len('no: ') :]}.")
    lines = ["<!-- " + _comment("\n     ".join(head)) + " -->", f'<mujoco model="{obj.name}">']
    lines += ["  <custom>", f'    <text name="{GRASPABLE_TEXT}" data="{obj.graspable or "yes"}"/>', "  </custom>"]
    meshes = [(m.name, f"meshes/{m.name}.obj") for m in obj.meshes]
    meshes += [(f"robosuite_{f[:-4]}", f"{ROBOSUITE_COPY_DIR}/{f}") for f in obj.robosuite_meshes]
    if meshes:
        lines.append("  <asset>")
        for name, file in meshes:
            scales = {p.mesh_scale for p in obj.parts if p.mesh == name}
            if len(scales) != 1:
                raise S.ShapeError(f"{obj.name}: mesh {name} is used with {len(scales)} scales; give each its own mesh")
            scale = scales.pop()
            attr = "" if scale == (1.0, 1.0, 1.0) else f' scale="{_fmt(scale)}"'
            lines.append(f'    <mesh name="{name}" file="{file}"{attr}/>')
        lines.append("  </asset>")
    lines += ["  <worldbody>", f'    <body name="{obj.name}">']
    for i, (part, vol) in enumerate(zip(obj.parts, vols)):
        attrs = [f'name="{obj.name}_{i}"', f'type="{part.kind}"']
        if part.kind == "mesh":
            attrs.append(f'mesh="{part.mesh}"')
        else:
            attrs.append(f'size="{_fmt(part.size)}"')
        attrs.append(f'pos="{_fmt(part.pos)}"')
        if part.quat != S.IDENTITY:
            attrs.append(f'quat="{_fmt(part.quat)}"')
        attrs += [
            f'mass="{S.fmt_number(mass * vol / sum(vols))}"',
            f'friction="{_fmt((mat.friction, TORSIONAL_FRICTION, rolling))}"',
            f'condim="{condim}"',
            f'rgba="{_fmt(rgba)}"',
        ]
        lines.append("      <geom " + " ".join(attrs) + "/>")
    lines += ["    </body>", "  </worldbody>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def validate(obj: LibraryObject) -> None:
    """Refuse a catalogue entry whose geometry misses its stated size or whose mass the gripper
    cannot hold while it is not marked (raises :class:`~fuzzygrasp.simulator.shapes.ShapeError`)."""
    lo, hi = obj.bounds_m()
    size = (hi - lo) * 1000.0
    if any(abs(a - b) > 1.0 for a, b in zip(size, obj.size_mm)):
        raise S.ShapeError(f"{obj.name}: its parts span {size.round(2).tolist()} mm, the catalogue says {obj.size_mm}")
    if abs(lo[2]) > 1e-9:
        raise S.ShapeError(f"{obj.name}: its lowest point is at z = {lo[2]:.6f} m; it must rest on z = 0")
    if obj.graspable and not obj.graspable.startswith("no: "):
        raise S.ShapeError(f"{obj.name}: graspable must be empty or 'no: <reason>', got {obj.graspable!r}")
    if not obj.graspable and obj.total_mass_kg > holdable_mass_kg(obj.mat.friction):
        raise S.ShapeError(
            f"{obj.name}: {obj.total_mass_kg:.3f} kg is more than the gripper holds "
            f"({holdable_mass_kg(obj.mat.friction):.3f} kg at friction {obj.mat.friction}); mark it not graspable"
        )


def render() -> dict[str, bytes]:
    """Every file of the library, by path relative to the library folder."""
    out: dict[str, bytes] = {}
    for obj in catalogue():
        validate(obj)
        out[f"{obj.name}.xml"] = object_xml(obj).encode()
        for m in obj.meshes:
            out[f"meshes/{m.name}.obj"] = m.obj_text(f"{obj.name}: generated by fuzzygrasp.simulator.library").encode()
        for f in obj.robosuite_meshes:
            out[f"{ROBOSUITE_COPY_DIR}/{f}"] = robosuite_mesh_bytes(f)
    if any(o.robosuite_meshes for o in catalogue()):
        out[f"{ROBOSUITE_COPY_DIR}/LICENSE"] = robosuite_licence_bytes()
        out[f"{ROBOSUITE_COPY_DIR}/README.md"] = (
            f"Copied unchanged from robosuite {ROBOSUITE_VERSION} (`robosuite/models/assets/objects/meshes/`), under its MIT\n"
            "licence (LICENSE, beside this file), by `python -m fuzzygrasp.simulator.library --write`.\n"
        ).encode()
    return out


def differences(folder: Path = LIBRARY_DIR) -> list[str]:
    """What differs between ``folder`` and :func:`render` (empty: identical)."""
    want = render()
    have = {str(p.relative_to(folder)): p for p in folder.rglob("*") if p.is_file()} if folder.is_dir() else {}
    out = [f"missing: {k}" for k in sorted(set(want) - set(have))]
    out += [f"not generated: {k}" for k in sorted(set(have) - set(want))]
    out += [f"differs: {k}" for k in sorted(set(want) & set(have)) if have[k].read_bytes() != want[k]]
    return out


def write(folder: Path = LIBRARY_DIR) -> list[str]:
    """Write the library into ``folder``, removing files it no longer generates; returns the changes."""
    changes = differences(folder)
    want = render()
    if folder.is_dir():
        for p in sorted(folder.rglob("*"), reverse=True):
            rel = str(p.relative_to(folder))
            if p.is_file() and rel not in want:
                p.unlink()
            elif p.is_dir() and not any(p.iterdir()):
                p.rmdir()
    for rel, data in want.items():
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.is_file() or path.read_bytes() != data:
            path.write_bytes(data)
    return changes


def table() -> str:
    """The library as a markdown table (name, size, mass, material and friction, graspable)."""
    rows = [
        "| object | size (mm) | mass (kg) | material | friction | graspable |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for o in catalogue():
        size = " x ".join(S.fmt_number(v) for v in o.size_mm)
        grasp = "yes" if not o.graspable else o.graspable
        rows.append(f"| {o.name} | {size} | {o.total_mass_kg:.3f} | {o.material} | {o.mat.friction:g} | {grasp} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m fuzzygrasp.simulator.library", description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", action="store_true", help=f"regenerate {LIBRARY_DIR}")
    g.add_argument("--check", action="store_true", help="exit 1 if the committed files differ from the generator's")
    g.add_argument("--table", action="store_true", help="print the library as a markdown table")
    args = p.parse_args(argv)
    if args.table:
        print(table())
        return 0
    if args.check:
        diff = differences()
        print("\n".join(diff) if diff else f"{LIBRARY_DIR}: up to date")
        return 1 if diff else 0
    changes = write()
    print("\n".join(changes) if changes else "no change")
    print(f"{len(catalogue())} objects in {LIBRARY_DIR}; gripper opening {MAX_OPENING_M * 1000:.1f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
