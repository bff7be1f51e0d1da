"""The wheel's package list matches the tree, everything installs under fuzzygrasp.*, every tool has a script."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
FOLDERS = {
    "client": "fuzzygrasp.client",
    "service": "fuzzygrasp.service",
    "simulator": "fuzzygrasp.simulator",
    "deploy": "fuzzygrasp.deploy",
}


def test_every_package_folder_is_in_the_wheel_and_nothing_else():
    tree = set()
    for folder, dotted in FOLDERS.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            tree.add(".".join([dotted, *rel.parts]))
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    assert listed == tree, {"missing from pyproject": sorted(tree - listed), "not in the tree": sorted(listed - tree)}
    assert all(p.startswith("fuzzygrasp.") for p in listed)
    assert PYPROJECT["tool"]["setuptools"]["package-dir"] == {v: k for k, v in FOLDERS.items()}


def test_every_tool_has_a_console_script():
    scripts = PYPROJECT["project"]["scripts"]
    want = {
        "grasp-service",
        "grasp-plan",
        "grasp-eval",
        "grasp-bench",
        "grasp-transport-bench",
        "grasp-loadtest",
        "grasp-sim",
        "grasp-scale-bench",
    }
    assert want <= set(scripts)
    assert all(v.startswith("fuzzygrasp.") and v.endswith(":main") for v in scripts.values())
