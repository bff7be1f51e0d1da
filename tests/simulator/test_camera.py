"""Camera model: intrinsics, T_base_camera, depth in metres, noise from the client's model."""

import numpy as np
import pytest

from fuzzygrasp.client.noise import NO_NOISE, KinectNoise, apply_kinect_noise
from fuzzygrasp.simulator import world as W
from fuzzygrasp.simulator.camera import (
    HEIGHT,
    WIDTH,
    RGBDCamera,
    backproject,
    intrinsics_from_model,
    transform,
)


@pytest.fixture(scope="module")
def cam():
    w = W.make_world()
    c = RGBDCamera(w)
    yield c
    c.close()


def test_intrinsics_from_fovy_and_size(cam):
    K = cam.intrinsics
    fovy = np.deg2rad(cam.world.model.cam_fovy[cam.world.model.camera(W.CAMERA_NAME).id])
    assert K.fx == pytest.approx((HEIGHT / 2) / np.tan(fovy / 2))
    assert K.fy == K.fx
    assert (K.cx, K.cy) == ((WIDTH - 1) / 2, (HEIGHT - 1) / 2)
    hfov = np.degrees(2 * np.arctan(WIDTH / 2 / K.fx))
    assert 55 < hfov < 59 and 42 < np.degrees(fovy) < 46  # Kinect v1 ~57 x 43 deg


def test_table_pixels_backproject_onto_table_plane_within_1mm(cam):
    rgb, depth = cam.render(noise=NO_NOISE)
    assert rgb.shape == (HEIGHT, WIDTH, 3) and rgb.dtype == np.uint8
    assert depth.shape == (HEIGHT, WIDTH) and depth.dtype == np.float32
    T = cam.T_base_camera()
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH]
    valid = depth > 0
    P = transform(T, backproject(u[valid], v[valid], depth[valid], cam.intrinsics))
    x0, x1, y0, y1 = W.TABLE_EXTENT
    inner = (
        (P[:, 0] > x0 + 0.02)
        & (P[:, 0] < x1 - 0.02)
        & (P[:, 1] > y0 + 0.02)
        & (P[:, 1] < y1 - 0.02)
        & (P[:, 2] > W.TABLE_TOP_Z - 0.05)
    )  # legs excluded
    assert inner.sum() > 50_000, "the table should fill a large part of the view"
    err = np.abs(P[inner, 2] - W.TABLE_TOP_Z)
    assert err.max() < 1e-3
    # and the placement region is in view, on the table
    px0, px1, py0, py1 = W.PLACEMENT_REGION
    for x, y in [(px0, py0), (px1, py1), (px0, py1), (px1, py0)]:
        pc = np.linalg.inv(T) @ np.array([x, y, W.TABLE_TOP_Z, 1.0])
        u_, v_ = (
            cam.intrinsics.fx * pc[0] / pc[2] + cam.intrinsics.cx,
            cam.intrinsics.fy * pc[1] / pc[2] + cam.intrinsics.cy,
        )
        assert 20 < u_ < WIDTH - 20 and 20 < v_ < HEIGHT - 20


def test_T_base_camera_is_optical_frame(cam):
    T = cam.T_base_camera()
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)
    z_fwd = R[:, 2]
    assert z_fwd[2] < -0.5 and z_fwd[0] > 0.3  # looks forward and down at the table
    assert R[2, 1] < 0  # image y (down) points down-ish in the base frame


def test_noisy_render_needs_a_generator(cam):
    with pytest.raises(ValueError, match="rng"):
        cam.render(rng=None, noise=KinectNoise())


def test_intrinsics_module_function_matches(cam):
    K = intrinsics_from_model(cam.world.model)
    assert K == cam.intrinsics


def test_noisy_render_is_the_clients_model_on_the_clean_render(cam):
    _, clean = cam.render(noise=NO_NOISE)
    _, noisy = cam.render(rng=np.random.default_rng(7), noise=KinectNoise())
    assert np.array_equal(noisy, apply_kinect_noise(clean, np.random.default_rng(7), KinectNoise()))
