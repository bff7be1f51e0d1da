"""The overlay picture on synthetic scenes."""

import numpy as np

from fuzzygrasp.service.planner import plan
from fuzzygrasp.service.planner.overlay import draw_overlay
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
