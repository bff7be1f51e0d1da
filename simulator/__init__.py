"""grasp-sim: a MuJoCo Baxter that asks the grasp-planning service for grasps over the network.

Importing this package picks a headless OpenGL backend *before* mujoco is imported (mujoco reads
``MUJOCO_GL`` at import): ``egl`` when libEGL can be loaded, else ``osmesa``. A value already in
the environment is kept.
"""

from __future__ import annotations

import ctypes.util
import os


def _pick_gl() -> None:
    if "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = "egl" if ctypes.util.find_library("EGL") else "osmesa"
    backend = os.environ["MUJOCO_GL"]
    if backend in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)


_pick_gl()
