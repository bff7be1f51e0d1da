"""The overlay picture on synthetic scenes: crop, labels off the objects, rule colours, the key."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzygrasp.client.synthetic import ObjectSpec
from fuzzygrasp.service.planner import plan
from fuzzygrasp.service.planner.overlay import (
    ELLIPSE,
    OPENING,
    PLATES,
    POINTS,
    REFERENCE,
    RULE_COLOURS,
    OverlayStyle,
    crop_box_px,
    draw_overlay,
    render_overlay,
    rule_of,
)
from tests.service.planner._scenes import make_scene, scene


def _count(img: np.ndarray, rgb: tuple[int, int, int]) -> int:
    return int(np.all(img == rgb, axis=2).sum())


def _frame_px(ov, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Picture pixels -> the frame pixels they show (the inverse of Overlay.to_picture_px)."""
    u = (x - ov.offset_px[0] + 0.5) / ov.scale - 0.5 + ov.crop_px[0]
    v = (y - ov.offset_px[1] + 0.5) / ov.scale - 0.5 + ov.crop_px[1]
    return np.rint(u).astype(int), np.rint(v).astype(int)


def _check_layout(sc, r, ov) -> None:
    """Crop holds every object pixel and candidate corner; labels lie inside the picture, apart, off the objects."""
    u0, v0, u1, v1 = ov.crop_px
    union = np.zeros(sc.mask.shape, bool)
    for m in r.object_masks:
        union |= m
    vs, us = np.nonzero(union)
    assert us.min() >= u0 and us.max() < u1 and vs.min() >= v0 and vs.max() < v1
    h, w = sc.mask.shape
    for c in r.candidates:
        p = c.rect.corners_px()
        assert (np.clip(p[:, 0], 0, w) >= u0 - 1e-9).all() and (np.clip(p[:, 0], 0, w) <= u1 + 1e-9).all()
        assert (np.clip(p[:, 1], 0, h) >= v0 - 1e-9).all() and (np.clip(p[:, 1], 0, h) <= v1 + 1e-9).all()
    assert len(ov.label_boxes_px) + len(ov.unplaced_labels) == len(r.candidates)
    for i, (x0, y0, x1, y1) in enumerate(ov.label_boxes_px):
        assert 0 <= x0 < x1 <= ov.image.shape[1] and 0 <= y0 < y1 <= ov.picture_height_px
        for a0, b0, a1, b1 in ov.label_boxes_px[:i]:
            assert x1 <= a0 or a1 <= x0 or y1 <= b0 or b1 <= y0, "labels overlap"
        ys, xs = np.mgrid[y0:y1, x0:x1]
        u, v = _frame_px(ov, xs.ravel(), ys.ravel())
        inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
        assert not union[v[inside], u[inside]].any(), "a label lies on an object"


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(["bar", "T", "ring"]),
    u=st.floats(120, 520),
    v=st.floats(100, 380),
    yaw=st.floats(-1.6, 1.6),
)
def test_crop_and_labels_on_one_object(kind, u, v, yaw):
    sc = scene(kind, (round(u), round(v)), round(yaw, 2), 3)
    r = plan(sc.frame, sc.intrinsics, background=sc.background)
    ov = render_overlay(sc.frame, r)
    _check_layout(sc, r, ov)
    assert ov.image.dtype == np.uint8 and ov.image.shape[1] >= 560


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 50), yaw=st.floats(-1.0, 1.0))
def test_crop_and_labels_in_clutter(seed, yaw):
    objs = (
        ObjectSpec("bar", (200.0, 180.0), yaw),
        ObjectSpec("T", (400.0, 200.0), -yaw),
        ObjectSpec("ring", (300.0, 330.0), 0.0),
    )
    sc = make_scene(objs, seed=seed)
    r = plan(sc.frame, sc.intrinsics)  # no background: the support plane, objects close together
    _check_layout(sc, r, render_overlay(sc.frame, r))


def test_the_picture_is_scaled_up_and_shows_each_part_in_its_colour():
    sc = scene("ring", (290.0, 260.0), 0.37, 101)
    before = sc.frame.rgb.copy()
    r = plan(sc.frame, sc.intrinsics, background=sc.background)
    ov = render_overlay(sc.frame, r)
    assert np.array_equal(sc.frame.rgb, before)  # the input is untouched
    u0, v0, u1, v1 = ov.crop_px
    assert ov.scale > 3 and (u1 - u0) < 300 and max(u1 - u0, v1 - v0) * ov.scale == pytest.approx(960, abs=1)
    pic, key = ov.image[: ov.picture_height_px], ov.image[ov.picture_height_px :]
    assert key.shape[0] > 60
    rules = {rule_of(c) for c in r.candidates}
    assert {"proper", "quality"} <= rules  # the ring: K = 1, 2 fail, K = 3 is proper
    for rule in rules:
        assert _count(pic, RULE_COLOURS[rule]) > 30, rule
    for rule, colour in RULE_COLOURS.items():
        assert _count(key, colour) > 10, f"the key shows {rule}"
    for colour in (OPENING, PLATES, ELLIPSE, POINTS):
        assert _count(pic, colour) > 50 and _count(key, colour) > 5
    assert _count(pic, REFERENCE) == 0


def test_references_join_the_crop_and_are_drawn_in_magenta():
    sc = scene("bar", (320.0, 240.0), 0.0, 1)
    r = plan(sc.frame, sc.intrinsics, background=sc.background)
    far = np.array([[440.0, 380.0], [470.0, 380.0], [470.0, 400.0], [440.0, 400.0]])
    ov = render_overlay(sc.frame, r, references=[far])
    assert ov.crop_px[2] >= 470 and ov.crop_px[3] >= 400
    assert _count(ov.image[: ov.picture_height_px], REFERENCE) > 50
    assert ov.crop_px == crop_box_px(r, 640, 480, [far])


def test_without_a_crop_the_whole_frame_is_scaled():
    sc = scene("T", (300.0, 250.0), 0.4, 2)
    r = plan(sc.frame, sc.intrinsics, background=sc.background)
    ov = render_overlay(sc.frame, r, style=OverlayStyle(crop=False, long_side_px=640, key=False))
    assert ov.crop_px == (0, 0, 640, 480) and ov.scale == 1.0 and ov.image.shape == (480, 640, 3)
    img = draw_overlay(sc.frame, r, style=OverlayStyle(crop=False, long_side_px=640, key=False))
    assert np.array_equal(img, ov.image)


def test_no_object_shows_the_whole_frame_and_the_message_in_the_key():
    sc = scene("bar")
    r = plan(sc.frame, sc.intrinsics, mask=np.zeros((480, 640), bool))
    assert r.message and not r.candidates
    ov = render_overlay(sc.frame, r)
    assert ov.crop_px == (0, 0, 640, 480) and ov.label_boxes_px == ()
    quiet = render_overlay(sc.frame, dataclasses.replace(r, message=""))
    assert ov.image.shape[0] > quiet.image.shape[0]  # the message takes a line of the key
    key = ov.image[ov.picture_height_px :]
    assert (key != key[0, 0]).any(axis=2).sum() > 200


@pytest.mark.parametrize(
    ("field", "kw"),
    [
        ("long_side_px", {"long_side_px": 0}),
        ("long_side_px", {"long_side_px": 12.5}),
        ("min_width_px", {"min_width_px": True}),
        ("max_scale", {"max_scale": float("nan")}),
        ("margin", {"margin": -0.1}),
    ],
)
def test_a_bad_style_names_its_field(field, kw):
    with pytest.raises(ValueError, match=f"overlay.{field}"):
        OverlayStyle(**kw)
