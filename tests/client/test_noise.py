"""The Kinect-like depth model: seeded, disparity-quantised, noise growing with distance, pixels lost at edges."""

import numpy as np
import pytest

from fuzzygrasp.client.noise import (
    NO_NOISE,
    SCENE_NOISE,
    EdgeDropout,
    KinectNoise,
    RandomDropout,
    ShadowDropout,
    apply_kinect_noise,
)


def _step():
    z = np.full((60, 80), 1.0, np.float32)
    z[:, 40:] = 0.9  # a depth edge
    return z


def test_kinect_noise_is_seeded_quantised_and_drops_edges():
    z = _step()
    noise = KinectNoise()
    a = apply_kinect_noise(z, np.random.default_rng(1), noise)
    b = apply_kinect_noise(z, np.random.default_rng(1), noise)
    c = apply_kinect_noise(z, np.random.default_rng(2), noise)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    valid = a > 0
    # disparity quantisation: few distinct depth levels, steps ~ z^2/(f b)/8 = 2.9 mm at 1 m
    levels = np.unique(a[valid][:, None].round(6))
    assert len(levels) < 40
    far = np.unique(a[:, :38][a[:, :38] > 0])
    steps = np.diff(far)
    assert steps.min() == pytest.approx(1.0**2 / (580 * 0.075) * 0.125, rel=0.1)
    # noise grows with distance: sigma(1 m) ~ 1.9 mm
    assert 0.001 < np.std(a[:, :38][a[:, :38] > 0]) < 0.005
    # missing pixels concentrate at the edge columns
    edge_missing = (a[:, 39:41] == 0).mean()
    flat_missing = (a[:, 5:30] == 0).mean()
    assert edge_missing > 0.3 and flat_missing < 0.01
    # off = identity
    assert np.array_equal(apply_kinect_noise(z, np.random.default_rng(0), NO_NOISE), z)


def test_missing_input_stays_missing_and_non_finite_counts_as_missing():
    z = np.full((20, 30), 0.8)
    z[3, 4], z[5, 6], z[7, 8] = 0.0, np.nan, np.inf
    out = apply_kinect_noise(z, np.random.default_rng(0), KinectNoise(missing=()))
    assert out.dtype == np.float32 and out[3, 4] == out[5, 6] == out[7, 8] == 0.0
    assert (out > 0).sum() == z.size - 3


def test_scene_noise_is_millimetres_with_shadows_on_the_far_side_of_steps():
    z = np.full((64, 96), 0.85)
    z[20:40, 30:50] = 0.82  # a near block: its right edge casts the shadow, its left edge none
    lost = np.zeros(z.shape)
    for seed in range(20):
        out = apply_kinect_noise(z, np.random.default_rng(seed), SCENE_NOISE)
        kept = out[out > 0].astype(np.float64)
        np.testing.assert_allclose(kept * 1000, np.round(kept * 1000), atol=1e-3)  # whole millimetres
        lost += out == 0
    band = lost[20:40, 50:52].mean() / 20
    assert 0.45 < band < 0.75  # each shadow pixel lost with p = 0.6
    assert lost[20:40, 28:30].mean() / 20 < 0.05 and lost[20:40, 52:54].mean() / 20 < 0.05


def test_random_dropouts_come_in_aligned_blocks():
    z = np.full((48, 64), 1.0)
    out = apply_kinect_noise(z, np.random.default_rng(3), KinectNoise(missing=(RandomDropout(prob=0.2, block_px=4),)))
    blocks = (out == 0).reshape(12, 4, 16, 4)
    assert blocks.any() and np.all(blocks.all(axis=(1, 3)) == blocks.any(axis=(1, 3)))


@pytest.mark.parametrize(
    "make,field",
    [
        (lambda: KinectNoise(sigma_a_m=-1.0), "KinectNoise.sigma_a_m"),
        (lambda: KinectNoise(depth_unit_m=-0.001), "KinectNoise.depth_unit_m"),
        (lambda: KinectNoise(focal_px=0.0), "KinectNoise.focal_px"),
        (lambda: EdgeDropout(prob=1.5), "EdgeDropout.prob"),
        (lambda: ShadowDropout(width_px=0), "ShadowDropout.width_px"),
        (lambda: RandomDropout(block_px=2.5), "RandomDropout.block_px"),
        (lambda: RandomDropout(prob=float("nan")), "RandomDropout.prob"),
    ],
)
def test_bad_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        make()


def test_bad_inputs_name_the_argument():
    with pytest.raises(TypeError, match="missing"):
        KinectNoise(missing=("edges",))
    with pytest.raises(TypeError, match="rng"):
        apply_kinect_noise(_step(), None, KinectNoise())
    with pytest.raises(ValueError, match="depth_m"):
        apply_kinect_noise(np.ones(5), np.random.default_rng(0), KinectNoise())
