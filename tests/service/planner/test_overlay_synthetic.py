"""The overlay picture and the synthetic scene generator."""

import numpy as np
import pytest

from fuzzygrasp.service.planner import plan
from fuzzygrasp.service.planner.overlay import draw_overlay
from fuzzygrasp.service.planner.synthetic import SHAPES, ObjectSpec, make_scene

from tests.service.planner._scenes import scene


def test_overlay_draws_points_ellipses_and_the_chosen_rectangle():
    sc = scene("ring", (290.0, 260.0), 0.37, 101)
    r = plan(sc.frame, sc.intrinsics, mask=sc.mask)
    img = draw_overlay(sc.frame, r)
    assert img.shape == sc.frame.rgb.shape and img.dtype == np.uint8
    assert not np.array_equal(img, sc.frame.rgb)
    yellow = np.all(img == (255, 230, 0), axis=2).sum()
    green = np.all(img == (0, 220, 0), axis=2).sum()
    blue = np.all(img == (0, 90, 255), axis=2).sum()
    assert yellow > 10 and green > 10 and blue > 100
    assert np.array_equal(sc.frame.rgb, scene("ring", (290.0, 260.0), 0.37, 101).frame.rgb)  # input untouched


def test_overlay_without_viable_grasp_writes_the_message():
    sc = scene("bar")
    r = plan(sc.frame, sc.intrinsics, mask=np.zeros((480, 640), bool))
    img = draw_overlay(sc.frame, r)
    assert (img[-20:] != sc.frame.rgb[-20:]).any()


@pytest.mark.parametrize("kind", SHAPES)
def test_scene_geometry(kind):
    sc = make_scene(kind, center_px=(300.0, 250.0), yaw_rad=0.5, seed=3)
    d, bd = sc.frame.depth_m, sc.background.depth_m
    assert d.shape == (480, 640) and d.dtype == np.float32 and sc.frame.rgb.dtype == np.uint8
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
    a = make_scene("T", seed=4)
    b = make_scene("T", seed=4)
    c = make_scene("T", seed=5)
    assert np.array_equal(a.frame.depth_m, b.frame.depth_m) and not np.array_equal(a.frame.depth_m, c.frame.depth_m)
    mm = make_scene([ObjectSpec("bar", (150.0, 150.0)), ObjectSpec("ring", (450.0, 300.0))], seed=1)
    assert len(mm.object_masks) == 2 and not (mm.object_masks[0] & mm.object_masks[1]).any()
    assert mm.name == "bar+ring"
    with pytest.raises(ValueError):
        ObjectSpec("cup")
    tilted = make_scene("bar", tilt_rad=0.2, seed=0, noise=False)
    assert tilted.frame.depth_m[0, 320] != pytest.approx(tilted.frame.depth_m[479, 320], abs=0.01)
