"""Simulator tests: pick the headless GL backend before anything imports mujoco."""

import pytest

import fuzzygrasp.simulator  # noqa: F401  (sets MUJOCO_GL=egl, or osmesa without libEGL)


@pytest.fixture(scope="session")
def box_xml():
    from pathlib import Path

    return Path(__file__).parent / "assets" / "box.xml"
