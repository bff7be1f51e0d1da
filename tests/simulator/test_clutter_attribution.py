"""Which object a grasp was on: rectangle masks (property tests) and segmentation labels of a real scene."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.simulator.clutter_attribution import MIN_SHARE, rectangle_mask, rectangle_objects

SHAPE = (120, 160)


@settings(max_examples=60, deadline=None)
@given(
    u=st.floats(40, 120),
    v=st.floats(30, 90),
    angle=st.floats(-math.pi, math.pi),
    w=st.floats(8, 40),
    h=st.floats(8, 30),
)
def test_the_rectangle_mask_covers_the_rectangle_and_its_area(u, v, angle, w, h):
    mask = rectangle_mask(SHAPE, (u, v), angle, w, h)
    # the area of a filled polygon on the pixel grid is within one perimeter strip of w * h
    assert abs(int(mask.sum()) - w * h) <= 2 * (w + h) + 4
    # points well inside are in, points well outside are out
    c, s = math.cos(angle), math.sin(angle)
    for a, b, inside in (
        (0.0, 0.0, True),
        (0.25 * w, 0.25 * h, True),
        (0.5 * w + 2, 0.0, False),
        (0.0, 0.5 * h + 2, False),
    ):
        x, y = u + a * c - b * s, v + a * s + b * c
        assert bool(mask[int(round(y)), int(round(x))]) is inside, (a, b)


@settings(max_examples=60, deadline=None)
@given(split=st.integers(50, 110), u=st.floats(45, 115), w=st.floats(8, 40))
def test_a_rectangle_across_two_objects_lists_both_with_shares_of_its_object_pixels(split, u, w):
    labels = np.full(SHAPE, -1)
    labels[20:100, 10:split] = 0
    labels[20:100, split:150] = 1
    names = ("left", "right")
    target, shares = rectangle_objects(labels, names, (u, 60.0), 0.0, w, 10.0)
    assert target == ("left" if round(u) < split else "right")
    mask = rectangle_mask(SHAPE, (u, 60.0), 0.0, w, 10.0)
    n_left = int((mask & (labels == 0)).sum())
    n_right = int((mask & (labels == 1)).sum())
    for name, n in (("left", n_left), ("right", n_right)):
        share = n / (n_left + n_right)
        if share >= MIN_SHARE:
            assert shares[name] == pytest.approx(share, abs=1e-3)
        else:
            assert name not in shares
    assert list(shares.values()) == sorted(shares.values(), reverse=True)


def test_off_every_object_the_centre_falls_back_to_the_object_covering_most():
    labels = np.full(SHAPE, -1)
    labels[50:70, 20:40] = 0
    labels[50:70, 80:84] = 1
    target, shares = rectangle_objects(labels, ("a", "b"), (60.0, 60.0), 0.0, 90.0, 20.0)
    assert target == "a" and set(shares) == {"a", "b"}
    assert rectangle_objects(labels, ("a", "b"), (140.0, 10.0), 0.0, 6.0, 6.0) == (None, {})


@pytest.mark.slow
def test_segmentation_labels_name_the_object_under_each_objects_centre():
    from fuzzygrasp.simulator.clutter import ClutterScene, choose_objects
    from fuzzygrasp.simulator.objects import discover

    scene = ClutterScene(choose_objects(discover("builtin"), 4, np.random.default_rng([0, 0, 2])), "packed")
    try:
        scene.generate(np.random.default_rng([0, 0, 0]))
        labels = scene.labels.labels()
        assert labels.shape == (scene.camera.height, scene.camera.width)
        T = scene.camera.T_base_camera()
        K = scene.camera.intrinsics
        m, d = scene.world.model, scene.world.data
        seen = 0
        for body in sorted(scene.active):
            p = (d.xpos[m.body(body).id] - T[:3, 3]) @ T[:3, :3]
            u, v = K.fx * p[0] / p[2] + K.cx, K.fy * p[1] / p[2] + K.cy
            window = labels[int(v) - 2 : int(v) + 3, int(u) - 2 : int(u) + 3]
            names = {scene.labels.names[i] for i in window.ravel() if i >= 0}
            seen += scene.name(body) in names
        assert seen >= len(scene.active) - 1, "an object may hide another's centre, not more"
        # the table and the robot are no object
        assert (labels == -1).mean() > 0.5
        scene.park(sorted(scene.active)[0])
        assert scene.labels.labels().max() < len(scene.labels.names)
    finally:
        scene.close()
