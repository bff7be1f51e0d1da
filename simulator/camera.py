"""RGB-D rendering of the fixed Kinect-like camera, its intrinsics and a Kinect v1 depth model.

Conventions (decided here, tested in tests/simulator/test_camera.py):

* **Pixel centres**: pixel (u, v) with integer u (column) and v (row, top row 0) is the centre of
  that pixel. MuJoCo's projection puts the optical axis through the image centre, which in that
  convention is ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``. ``fx = fy = (H / 2) / tan(fovy / 2)``.
* **Depth**: z-depth in metres along the optical axis (MuJoCo's depth buffer linearised by
  ``mujoco.Renderer``); ``0.0`` marks a missing pixel (the Kinect's "no reading").
* **Optical frame**: x right, y down, z forward. ``T_base_camera`` (4x4) maps points in the optical
  frame to the base (= world) frame.
* **Noise**: the client's one Kinect-like model (:mod:`fuzzygrasp.client.noise`, ``KINECT_V1`` by
  default), switchable off; every draw comes from the ``np.random.Generator`` passed in (seeded by the trial),
  and the colour image gets the model's ``rgb_sigma`` Gaussian sensor noise from the same generator.
"""

from __future__ import annotations

import mujoco
import numpy as np

from fuzzygrasp.client import Intrinsics  # the SDK's validated type: what the service is sent
from fuzzygrasp.client.noise import NO_NOISE, KinectNoise, apply_kinect_noise
from fuzzygrasp.simulator.world import CAMERA_NAME, World, setup_gl

WIDTH = 640
HEIGHT = 480

#: Rotation from MuJoCo's camera frame (x right, y up, looking along -z) to the optical frame.
_R_MJCAM_OPTICAL = np.diag([1.0, -1.0, -1.0])


def intrinsics_from_model(
    model: mujoco.MjModel, camera: str = CAMERA_NAME, width: int = WIDTH, height: int = HEIGHT
) -> Intrinsics:
    """fx = fy = (H/2)/tan(fovy/2), cx = (W-1)/2, cy = (H-1)/2 (pixel centres at integers, as the module doc says)."""
    fovy = np.deg2rad(float(model.cam_fovy[model.camera(camera).id]))
    f = (height / 2.0) / np.tan(fovy / 2.0)
    return Intrinsics(fx=f, fy=f, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0, width=width, height=height)


def T_base_camera(model: mujoco.MjModel, data: mujoco.MjData, camera: str = CAMERA_NAME) -> np.ndarray:
    """4x4 pose of the camera's optical frame in the base (= world) frame, from the model."""
    cid = model.camera(camera).id
    T = np.eye(4)
    T[:3, :3] = data.cam_xmat[cid].reshape(3, 3) @ _R_MJCAM_OPTICAL
    T[:3, 3] = data.cam_xpos[cid]
    return T


class RGBDCamera:
    """Offscreen renderer of the fixed camera. One per World; call ``close()`` when done."""

    def __init__(self, world: World, camera: str = CAMERA_NAME, width: int = WIDTH, height: int = HEIGHT) -> None:
        setup_gl()
        self.world = world
        self.camera = camera
        self.width = width
        self.height = height
        self._renderer = mujoco.Renderer(world.model, height=height, width=width)
        self.intrinsics = intrinsics_from_model(world.model, camera, width, height)

    def T_base_camera(self) -> np.ndarray:
        return T_base_camera(self.world.model, self.world.data, self.camera)

    def render(
        self, rng: np.random.Generator | None = None, noise: KinectNoise = NO_NOISE
    ) -> tuple[np.ndarray, np.ndarray]:
        """(rgb uint8 HxWx3, depth_m float32 HxW) of the current state."""
        r = self._renderer
        r.disable_depth_rendering()
        r.update_scene(self.world.data, camera=self.camera)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(self.world.data, camera=self.camera)
        depth = r.render().astype(np.float32)
        r.disable_depth_rendering()
        depth[~np.isfinite(depth)] = 0.0
        if noise.enabled:
            if rng is None:
                raise ValueError("rng: the Kinect noise model needs a seeded np.random.Generator (or noise=NO_NOISE)")
            depth = apply_kinect_noise(depth, rng, noise)
            if noise.rgb_sigma > 0:
                rgb = np.clip(rgb + rng.normal(0.0, noise.rgb_sigma, rgb.shape), 0, 255).astype(np.uint8)
        return rgb, depth

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> RGBDCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def backproject(u: np.ndarray, v: np.ndarray, depth_m: np.ndarray, K: Intrinsics) -> np.ndarray:
    """Eq. 1: pixels (u, v) with z-depth to Nx3 points in the optical frame."""
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    d = np.asarray(depth_m, float)
    return np.stack([d * (u - K.cx) / K.fx, d * (v - K.cy) / K.fy, d], axis=-1)


def transform(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ T[:3, :3].T + T[:3, 3]
