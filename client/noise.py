"""The one Kinect-like depth noise model (numpy only), used by the simulator's camera and the synthetic scenes.

Stages, in this order, every draw from the caller's seeded ``np.random.Generator``:

1. axial Gaussian noise, ``sigma_z = sigma_a_m + sigma_b_per_m * max(z - 0.4, 0)^2`` (Nguyen, Izadi & Lovell 2012);
2. quantisation in disparity ``f b / z`` in ``disparity_step_px`` steps, so depth steps grow as ``z^2 / (f b)``;
3. rounding to the depth stream's unit (``depth_unit_m``, 1 mm for a driver's uint16 millimetres);
4. the missing-pixel processes of ``missing``, each drawing once, in the order given.

Depth is z-depth in metres; ``0.0`` (or a non-finite value) is a missing pixel on input and stays one.
A step or unit of 0 switches that stage off. ``rgb_sigma`` is the colour sensor's Gaussian sigma (grey
levels), applied by whoever renders the colour image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "KINECT_V1",
    "NO_NOISE",
    "SCENE_NOISE",
    "EdgeDropout",
    "KinectNoise",
    "RandomDropout",
    "ShadowDropout",
    "apply_kinect_noise",
]


def _check_prob(owner: str, name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{owner}.{name}: must be a probability in [0, 1], got {value}")


def _check_nonneg(owner: str, name: str, value: float) -> None:
    if not value >= 0:
        raise ValueError(f"{owner}.{name}: must be >= 0, got {value}")


def _check_count(owner: str, name: str, value: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{owner}.{name}: must be an integer >= 1, got {value!r}")


@dataclass(frozen=True)
class EdgeDropout:
    """Pixels whose 3x3 window spans a depth step above ``jump_m`` (a missing pixel counts as 0 m), each lost
    with ``prob``."""

    jump_m: float = 0.015
    prob: float = 0.6

    def __post_init__(self) -> None:
        _check_nonneg("EdgeDropout", "jump_m", self.jump_m)
        _check_prob("EdgeDropout", "prob", self.prob)

    def drops(self, z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        p = np.pad(z.astype(np.float32), 1, mode="edge")  # repeating the border = a window clipped to the image
        hi = np.maximum(np.maximum(p[:, :-2], p[:, 1:-1]), p[:, 2:])
        lo = np.minimum(np.minimum(p[:, :-2], p[:, 1:-1]), p[:, 2:])
        jump = np.maximum(np.maximum(hi[:-2], hi[1:-1]), hi[2:]) - np.minimum(np.minimum(lo[:-2], lo[1:-1]), lo[2:])
        return (jump > self.jump_m) & (rng.random(z.shape) < self.prob)


@dataclass(frozen=True)
class ShadowDropout:
    """The IR shadow: the ``width_px`` pixels on the +u side of a near-to-far step above ``jump_m``, each lost
    with ``prob``. The scenes' 2.25 cm lies between their object-to-table steps (>= 2.5 cm) and their
    object-to-object steps (<= 2 cm): only the table is shadowed."""

    jump_m: float = 0.0225
    width_px: int = 2
    prob: float = 0.6

    def __post_init__(self) -> None:
        _check_nonneg("ShadowDropout", "jump_m", self.jump_m)
        _check_count("ShadowDropout", "width_px", self.width_px)
        _check_prob("ShadowDropout", "prob", self.prob)

    def drops(self, z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        step = np.zeros(z.shape, bool)
        step[:, 1:] = (z[:, 1:] - z[:, :-1] > self.jump_m) & (z[:, :-1] > 0)
        band = step.copy()
        for k in range(1, self.width_px):
            band[:, k:] |= step[:, :-k]
        return band & (rng.random(z.shape) < self.prob)


@dataclass(frozen=True)
class RandomDropout:
    """Missing ``block_px`` x ``block_px`` blocks anywhere (a grid from the top-left pixel), each lost with ``prob``."""

    prob: float = 0.001
    block_px: int = 1

    def __post_init__(self) -> None:
        _check_prob("RandomDropout", "prob", self.prob)
        _check_count("RandomDropout", "block_px", self.block_px)

    def drops(self, z: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        b = self.block_px
        h, w = z.shape
        blocks = rng.random((-(-h // b), -(-w // b))) < self.prob
        if b == 1:
            return blocks
        return np.repeat(np.repeat(blocks, b, axis=0), b, axis=1)[:h, :w]


@dataclass(frozen=True)
class KinectNoise:
    """Parameters of the depth model of the module docstring; ``enabled=False`` returns the depth unchanged."""

    enabled: bool = True
    sigma_a_m: float = 0.0012
    sigma_b_per_m: float = 0.0019
    focal_px: float = 580.0
    baseline_m: float = 0.075
    disparity_step_px: float = 0.125
    depth_unit_m: float = 0.0
    missing: tuple[EdgeDropout | ShadowDropout | RandomDropout, ...] = (EdgeDropout(), RandomDropout())
    rgb_sigma: float = 1.5

    def __post_init__(self) -> None:
        for name in ("sigma_a_m", "sigma_b_per_m", "disparity_step_px", "depth_unit_m", "rgb_sigma"):
            _check_nonneg("KinectNoise", name, getattr(self, name))
        for name in ("focal_px", "baseline_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"KinectNoise.{name}: must be > 0, got {getattr(self, name)}")
        for i, m in enumerate(self.missing):
            if not isinstance(m, (EdgeDropout, ShadowDropout, RandomDropout)):
                raise TypeError(
                    f"KinectNoise.missing[{i}]: must be an EdgeDropout, ShadowDropout or RandomDropout, "
                    f"got {type(m).__name__}"
                )


#: A Kinect v1: 7.5 cm baseline, ~580 px focal length, 1/8 px disparity steps, float depth.
KINECT_V1 = KinectNoise()
NO_NOISE = KinectNoise(enabled=False)
#: The synthetic scenes' camera: the same axial noise, millimetre depth, 4x4 px dropouts and IR shadows.
SCENE_NOISE = KinectNoise(
    disparity_step_px=0.0,
    depth_unit_m=0.001,
    missing=(RandomDropout(prob=0.003, block_px=4), ShadowDropout()),
    rgb_sigma=3.0,
)


def apply_kinect_noise(
    depth_m: np.ndarray, rng: np.random.Generator | None, noise: KinectNoise = KINECT_V1
) -> np.ndarray:
    """The model of the module docstring applied to noise-free ``depth_m`` (HxW); returns float32, 0 = missing."""
    depth_m = np.asarray(depth_m)
    if depth_m.ndim != 2:
        raise ValueError(f"depth_m: must be HxW, got shape {depth_m.shape}")
    if not noise.enabled:
        return depth_m.astype(np.float32)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: the depth noise model needs a seeded np.random.Generator, got {type(rng).__name__}")
    z = depth_m.astype(np.float64)
    finite = np.isfinite(z)
    if not finite.all():
        z[~finite] = 0.0
    keep = z > 0
    sigma: float | np.ndarray = noise.sigma_a_m
    if noise.sigma_b_per_m:
        sigma = sigma + noise.sigma_b_per_m * np.square(np.maximum(z - 0.4, 0.0))
    zq = rng.standard_normal(z.shape)
    zq *= sigma
    zq += z
    if noise.disparity_step_px > 0:
        fb = noise.focal_px * noise.baseline_m
        disparity = fb / np.maximum(zq, 1e-3)
        disparity = np.round(disparity / noise.disparity_step_px) * noise.disparity_step_px
        zq = fb / np.maximum(disparity, 1e-6)
    if noise.depth_unit_m > 0:
        per_m = 1.0 / noise.depth_unit_m
        zq = np.round(zq * per_m) / per_m
    for m in noise.missing:
        keep &= ~m.drops(z, rng)
    if not keep.all():
        zq[~keep] = 0.0
    return zq.astype(np.float32)
