"""The synthetic scenes: geometry, seeding, several objects, and the box scene's ground truth."""

import numpy as np
import pytest

from fuzzygrasp.client import Intrinsics
from fuzzygrasp.client.synthetic import SHAPES, ObjectSpec, shapes_scene, synthetic_scene


@pytest.mark.parametrize("kind", SHAPES)
def test_scene_geometry(kind):
    sc = shapes_scene(kind, center_px=(300.0, 250.0), yaw_rad=0.5, seed=3)
    d, bd = sc.depth_m, sc.background_depth_m
    assert d.shape == (480, 640) and d.dtype == np.float32 and sc.rgb.dtype == np.uint8
    assert isinstance(sc.intrinsics, Intrinsics)
    valid = d > 0
    assert 0.95 < valid.mean() < 1.0  # holes and IR shadows
    assert np.all((d[valid] > 0.7) & (d[valid] < 1.0))
    m = sc.mask
    assert m.sum() > 500
    table = np.median(bd[bd > 0])
    assert 0.84 < table < 0.86
    top = np.median(d[m & valid])
    assert {"bar": 0.025, "T": 0.03, "ring": 0.045}[kind] == pytest.approx(table - top, abs=0.003)
    if kind == "ring":
        assert not m[250, 300]  # the hole
    ys, xs = np.nonzero(m)
    if kind != "T":  # the T's centroid lies towards its head
        assert abs(xs.mean() - 300) < 12 and abs(ys.mean() - 250) < 12


def test_scene_is_seeded_and_multi_object():
    a = shapes_scene("T", seed=4)
    b = shapes_scene("T", seed=4)
    c = shapes_scene("T", seed=5)
    assert np.array_equal(a.depth_m, b.depth_m) and not np.array_equal(a.depth_m, c.depth_m)
    mm = shapes_scene([ObjectSpec("bar", (150.0, 150.0)), ObjectSpec("ring", (450.0, 300.0))], seed=1)
    assert len(mm.object_masks) == 2 and not (mm.object_masks[0] & mm.object_masks[1]).any()
    assert mm.name == "bar+ring"
    with pytest.raises(ValueError, match="kind"):
        ObjectSpec("cup")
    tilted = shapes_scene("bar", tilt_rad=0.2, seed=0, noise=False)
    assert tilted.depth_m[0, 320] != pytest.approx(tilted.depth_m[479, 320], abs=0.01)


@pytest.mark.parametrize("size_m", [None, (0.1, 0.02), (0.1, 0.0, 0.02)])
def test_a_box_needs_a_positive_size_and_a_shape_takes_none(size_m):
    with pytest.raises(ValueError, match="size_m"):
        ObjectSpec("box", size_m=size_m)
    with pytest.raises(ValueError, match="size_m"):
        ObjectSpec("bar", size_m=(0.1, 0.02, 0.02))


@pytest.mark.parametrize("angle,center_m", [(0.35, (0.0, 0.0)), (-0.6, (0.03, -0.02)), (1.2, (-0.04, 0.01))])
def test_the_box_scenes_ground_truth_renders_the_same_box(angle, center_m):
    s = synthetic_scene(320, 240, box_angle_rad=angle, box_center_m=center_m)
    (box,) = s.objects
    assert box.kind == "box" and box.yaw_rad == angle and box.size_m == (0.12, 0.04, 0.05)
    assert s.table_plane == (0.0, 0.0, -1.0, 0.70)
    again = shapes_scene(box, table_depth_m=0.70, noise=False, intrinsics=s.intrinsics)
    iou = (again.mask & s.mask).sum() / (again.mask | s.mask).sum()
    assert iou > 0.97
    np.testing.assert_allclose(again.depth_m[s.mask & again.mask], 0.70 - 0.05, atol=1e-6)


def test_box_scene_noise_is_seeded_gaussian_and_bad_sigma_names_the_field():
    a = synthetic_scene(64, 48, noise_m=0.001, seed=1)
    b = synthetic_scene(64, 48, noise_m=0.001, seed=1)
    assert np.array_equal(a.depth_m, b.depth_m) and np.array_equal(a.background_depth_m, b.background_depth_m)
    assert 0.0007 < float(np.std(a.background_depth_m)) < 0.0013 and (a.depth_m > 0).all()
    assert np.array_equal(synthetic_scene(64, 48).background_depth_m, np.full((48, 64), 0.70, np.float32))
    with pytest.raises(ValueError, match="noise_m"):
        synthetic_scene(64, 48, noise_m=-0.001)
