"""Background subtraction (Eq. 2-3) and the empty table's support (segment.background).

Besides the behaviour, its speed-only shortcuts (the screened crop, components over a box, lazy labels, caches)
give the same numbers as the plain computations.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fuzzygrasp.client.synthetic import ObjectSpec
from fuzzygrasp.service.planner import PlannerParams, RGBDFrame, plan
from fuzzygrasp.service.planner.objectview import ObjectView, flat_in_box
from fuzzygrasp.service.planner.segment import background as bgm
from fuzzygrasp.service.planner.segment import background_support, segment
from fuzzygrasp.service.planner.segment.components import _cc, _from_stats
from fuzzygrasp.service.planner.types import CameraIntrinsics, PlannerInputError
from tests.service.planner._scenes import make_scene
from tests.service.planner.segment._frames import BOX, DISC, INTR, TABLE_RGB, check_invariants, iou, render, table_plane


def test_background_finds_two_objects_largest_first():
    bg, _ = render(noise_m=0.001, rgb_noise=3, seed=1)
    fr, truth = render([BOX, DISC], noise_m=0.001, rgb_noise=3, seed=2)
    seg = segment(fr, INTR, PlannerParams(), background=bg)
    assert seg.method == "background" and seg.message == ""
    check_invariants(seg)
    assert seg.n_objects == 2
    big, small = (truth[0], truth[1]) if truth[0].sum() > truth[1].sum() else (truth[1], truth[0])
    assert iou(seg.object_masks[0], big) > 0.9
    assert iou(seg.object_masks[1], small) > 0.9


def test_background_depth_alone_finds_table_coloured_box():
    bg, _ = render()
    grey = dict(BOX, rgb=TABLE_RGB)
    fr, truth = render([grey])
    seg = segment(fr, INTR, PlannerParams(), background=bg)
    assert seg.n_objects == 1 and iou(seg.object_masks[0], truth[0]) > 0.9
    # with depth switched off, a table-coloured object is invisible (Eq. 2)
    seg2 = segment(fr, INTR, PlannerParams(weight_depth=0.0), background=bg)
    assert seg2.n_objects == 0 and seg2.message


def test_background_only_closer_counts():
    bg, _ = render()
    fr = RGBDFrame(rgb=bg.rgb.copy(), depth_m=bg.depth_m.copy())
    fr.depth_m[100:200, 100:200] += 0.05  # something removed: farther than the empty table
    seg = segment(fr, INTR, PlannerParams(), background=bg)
    assert seg.n_objects == 0
    assert "background" in seg.message


def test_background_invalid_depth_contributes_nothing():
    bg, _ = render()
    fr, truth = render([BOX])
    bd, d = bg.depth_m.copy(), fr.depth_m.copy()
    d[0:60, :] = 0.0  # holes in the frame only: bg - 0 would look 'closer' if not masked
    bd[400:480, :] = np.nan  # NaN in the background only
    d[240:260, 280:320] = np.nan  # a hole inside the object: colour still finds it
    seg = segment(RGBDFrame(fr.rgb, d), INTR, PlannerParams(), background=RGBDFrame(bg.rgb, bd))
    assert seg.n_objects == 1
    assert iou(seg.object_masks[0], truth[0]) > 0.9


def test_background_small_components_dropped_and_max_objects():
    bg, _ = render()
    objs = [
        dict(kind="box", center=(80 + 110 * i, 240), size=(30 + 10 * i, 40), angle=0, height_m=0.03, rgb=(20, 20, 20))
        for i in range(5)
    ]
    speck = dict(kind="box", center=(600, 50), size=(5, 5), angle=0, height_m=0.03, rgb=(20, 20, 20))
    fr, truth = render(objs + [speck])
    seg = segment(fr, INTR, PlannerParams(max_objects=2), background=bg)
    assert seg.n_objects == 2
    assert iou(seg.object_masks[0], truth[4]) > 0.85 and iou(seg.object_masks[1], truth[3]) > 0.85
    seg_all = segment(fr, INTR, PlannerParams(), background=bg)
    assert seg_all.n_objects == 5  # the 25 px speck is below min_object_px=80
    only_speck, _ = render([speck])
    empty = segment(only_speck, INTR, PlannerParams(), background=bg)
    assert empty.n_objects == 0 and "min_object_px" in empty.message


def test_background_size_mismatch_names_field():
    bg = RGBDFrame(np.zeros((240, 320, 3), np.uint8), np.ones((240, 320), np.float32))
    fr, _ = render([BOX])
    with pytest.raises(PlannerInputError) as e:
        segment(fr, INTR, PlannerParams(), background=bg)
    assert e.value.field == "background"


def test_background_repeated_calls_hit_the_caches_and_agree():
    """The first call against a background object builds its cached copies (decimated grid, even rows, table
    plane); later calls read them and give the same objects. (Its speed is the benchmark's: stage "segment".)"""
    bg, _ = render(noise_m=0.001, rgb_noise=3, seed=1)
    fr, _ = render([BOX, DISC], noise_m=0.001, rgb_noise=3, seed=2)
    p = PlannerParams()
    first = segment(fr, INTR, p, background=bg)
    assert first.n_objects == 2 and bgm._BG_EVEN.get(bg) is not None
    for _ in range(3):
        again = segment(fr, INTR, p, background=bg)
        assert again.support is first.support and again.object_boxes == first.object_boxes
        assert all(np.array_equal(a, b) for a, b in zip(again.object_masks, first.object_masks))
        assert np.array_equal(again.labels, first.labels)


@pytest.mark.parametrize("hw", [(481, 641), (479, 333), (240, 320)])
def test_background_odd_sizes(hw):
    h, w = hw
    intr = CameraIntrinsics(fx=500.0, fy=500.0, cx=w / 2, cy=h / 2, width=w, height=h)
    rgb = np.full((h, w, 3), 200, np.uint8)
    d = np.ones((h, w), np.float32)
    bg = RGBDFrame(rgb.copy(), d.copy())
    rgb[h - 40 : h, w - 50 : w] = 20  # an object in the bottom-right corner, up to the last row / column
    d[h - 40 : h, w - 50 : w] = 0.95
    seg = segment(RGBDFrame(rgb, d), intr, PlannerParams(), background=bg)
    assert seg.labels.shape == (h, w) and seg.n_objects == 1
    truth = np.zeros((h, w), bool)
    truth[h - 40 : h, w - 50 : w] = True
    assert iou(seg.object_masks[0], truth) > 0.9


def test_background_mode_fits_the_table_once_and_gives_heights():
    bg, _ = render(noise_m=0.0005, seed=1)
    fr, truth = render([BOX, DISC], noise_m=0.0005, seed=7)
    seg = segment(fr, INTR, PlannerParams(), background=bg)
    assert seg.method == "background" and seg.n_objects == 2 and seg.height_m is None
    n, d = table_plane()
    a, b, c, dd = seg.support_plane
    assert np.dot([a, b, c], n) > math.cos(math.radians(0.5)) and dd == pytest.approx(d, abs=0.003)
    step = 2 if INTR.width > 320 and INTR.height > 240 else 1
    assert background_support(bg, INTR, step) is seg.support  # cached per background frame, intrinsics, grid
    full = background_support(bg, INTR, 1)  # fitted on every pixel's grid instead of the decimated copy
    assert full is not seg.support and np.dot(full.plane[:3], seg.support_plane[:3]) > math.cos(math.radians(0.2))
    assert full.plane[3] == pytest.approx(dd, abs=0.001)
    box = np.flatnonzero(truth[0])
    hb = seg.support.heights(fr.depth_m, box)
    assert hb.shape == box.shape and abs(float(np.median(hb)) - BOX["height_m"]) < 0.003
    full = seg.support.heights(fr.depth_m)
    np.testing.assert_allclose(full.reshape(-1)[box], hb, atol=1e-6)
    assert abs(float(np.median(full[truth[1]])) - DISC["height_m"]) < 0.003
    assert abs(float(np.median(full[~(truth[0] | truth[1])]))) < 0.002
    d2 = fr.depth_m.copy()
    d2[truth[0]] = np.nan
    assert np.isnan(seg.support.heights(d2, box)).all()
    for y0, y1, x0, x1 in ((0, 480, 0, 640), (100, 300, 250, 420), (5, 6, 7, 9)):  # a box: the same floats
        flat = (np.arange(y0, y1)[:, None] * 640 + np.arange(x0, x1)[None, :]).reshape(-1)
        want = seg.support.heights(d2, flat).reshape(y1 - y0, x1 - x0)
        np.testing.assert_array_equal(seg.support.heights_box(d2, (y0, y1, x0, x1)), want)
        for step in (2, 3):  # every step-th row and column: the same floats there
            np.testing.assert_array_equal(seg.support.heights_box(d2, (y0, y1, x0, x1), step), want[::step, ::step])
    flat_bg = RGBDFrame(bg.rgb, np.zeros_like(bg.depth_m))  # no depth in the background: no plane, as before
    seg0 = segment(fr, INTR, PlannerParams(), background=flat_bg)
    assert seg0.support_plane is None and seg0.support is None and seg0.n_objects == 2


# --- the speed-only shortcuts give the plain computations' numbers ---------------------------------


def _plain_labels(frame, bg, params):
    """Eq. 3 mask -> full-grid components -> labels by the original route (cv2.resize of the whole label image)."""
    m = bgm._background_mask(frame, bg, params, 2)
    n, lab, stats = _cc(m)
    return _from_stats(
        n,
        lab,
        stats,
        2,
        params.min_object_px,
        params.max_objects,
        "background",
        None,
        "",
        None,
        (frame.height, frame.width),
    )


@pytest.mark.parametrize(
    "objects",
    [
        "ring",
        (ObjectSpec("bar", (200, 200), 0.3), ObjectSpec("ring", (420, 260), 0.0)),
        (ObjectSpec("T", (300, 200), 1.0), ObjectSpec("bar", (330, 330), 0.2), ObjectSpec("bar", (12, 240), 1.57)),
    ],
)
def test_lazy_labels_and_box_masks_equal_the_full_frame_route(objects):
    sc = make_scene(objects, seed=5)
    p = PlannerParams()
    seg = segment(sc.frame, sc.intrinsics, p, background=sc.background)
    ref = _plain_labels(sc.frame, sc.background, p)
    assert seg.n_objects == ref.n_objects >= 1
    for a, b in zip(seg.object_masks, ref.object_masks):
        assert a.dtype == bool and a.shape == b.shape and np.array_equal(a, b)
    assert seg.__dict__.get("_labels") is None  # not built until read
    assert seg.labels.dtype == np.int32 and np.array_equal(seg.labels, ref.labels)
    for m, (y0, y1, x0, x1) in zip(seg.object_masks, seg.object_boxes):
        ys, xs = np.nonzero(m)
        assert (y0, y1, x0, x1) == (ys.min(), ys.max() + 1, xs.min(), xs.max() + 1)  # exact extents
        assert np.array_equal(flat_in_box(m, (y0, y1, x0, x1)), np.flatnonzero(m))
        assert np.array_equal(ObjectView(m, sc.frame.depth_m, box=(y0, y1, x0, x1)).flat, np.flatnonzero(m))


def test_empty_background_difference_has_no_objects_and_says_why():
    sc = make_scene("bar", seed=2)
    seg = segment(sc.background, sc.intrinsics, PlannerParams(), background=sc.background)
    assert seg.n_objects == 0 and "nothing differs" in seg.message
    assert seg.labels.shape == (480, 640) and not seg.labels.any()
    assert seg.support is not None and seg.support_plane is not None


def _roi_as_grid(hit, shape):
    out = np.zeros(shape, np.uint8)
    if hit is not None:
        m, (oy, ox) = hit
        out[oy : oy + m.shape[0], ox : ox + m.shape[1]] = m
    return out


def test_screened_crop_equals_the_whole_grid_mask_on_clustered_patches():
    """Clusters of 1-9 px patches (many too small to survive the opening, some at the image's edges and corners)
    around a random point: the crop route gives the whole grid's mask bit for bit."""
    rng = np.random.default_rng(2)
    p = PlannerParams()
    bg = make_scene("bar", seed=0).background
    nonempty = 0
    for _ in range(400):
        rgb = bg.rgb.copy()
        cy, cx = int(rng.integers(0, 480)), int(rng.integers(0, 640))
        for _ in range(int(rng.integers(1, 12))):
            y = min(max(cy + int(rng.integers(-40, 41)), 0), 479)
            x = min(max(cx + int(rng.integers(-40, 41)), 0), 639)
            hh, ww = int(rng.integers(1, 10)), int(rng.integers(1, 10))
            rgb[y : y + hh, x : x + ww] = 255 - rgb[y : y + hh, x : x + ww]
        fr = RGBDFrame(rgb, bg.depth_m)
        full = bgm._background_mask(fr, bg, p, 2)
        nonempty += bool(full.any())
        assert np.array_equal(_roi_as_grid(bgm._background_mask_roi(fr, bg, p, 2), full.shape), full)
    assert nonempty > 200


def test_screened_crop_equals_the_whole_grid_mask_on_noisy_scenes_and_is_small():
    rng = np.random.default_rng(3)
    p = PlannerParams()
    for i in range(30):
        objs = [
            ObjectSpec(
                ("bar", "T", "ring")[int(rng.integers(3))],
                (float(rng.uniform(-20, 660)), float(rng.uniform(-20, 500))),
                float(rng.uniform(0, 3.14)),
            )
            for _ in range(1 + i % 3)
        ]
        sc = make_scene(objs, seed=i)
        rgb = sc.frame.rgb.copy()
        k = 150
        rgb[rng.integers(0, 480, k), rng.integers(0, 640, k)] = rng.integers(0, 256, (k, 3))  # salt noise
        fr = RGBDFrame(rgb, sc.frame.depth_m)
        full = bgm._background_mask(fr, sc.background, p, 2)
        assert np.array_equal(_roi_as_grid(bgm._background_mask_roi(fr, sc.background, p, 2), full.shape), full)
    sc = make_scene("ring", seed=100)
    m, _ = bgm._background_mask_roi(sc.frame, sc.background, p, 2)
    assert m.size < 0.15 * 240 * 320  # the sensor noise does not spread the crop over the frame


def test_frames_not_a_multiple_of_four_take_the_whole_grid_and_still_plan():
    sc = make_scene("T", seed=3)
    fr = RGBDFrame(np.ascontiguousarray(sc.frame.rgb[:478, :638]), np.ascontiguousarray(sc.frame.depth_m[:478, :638]))
    bg = RGBDFrame(
        np.ascontiguousarray(sc.background.rgb[:478, :638]), np.ascontiguousarray(sc.background.depth_m[:478, :638])
    )
    intr = dataclasses.replace(sc.intrinsics, width=638, height=478)
    seg = segment(fr, intr, PlannerParams(), background=bg)
    ref = _plain_labels(fr, bg, PlannerParams())
    assert seg.n_objects == ref.n_objects == 1 and np.array_equal(seg.object_masks[0], ref.object_masks[0])
    res = plan(fr, intr, background=bg)
    assert res.n_objects == 1 and set(res.k_chosen) == {1} and res.grasps[0].viable


def test_plan_with_a_new_background_object_equals_the_cached_one():
    sc = make_scene("T", seed=3)
    a = plan(sc.frame, sc.intrinsics, background=sc.background)
    b = plan(sc.frame, sc.intrinsics, background=RGBDFrame(sc.background.rgb.copy(), sc.background.depth_m.copy()))
    assert a.k_chosen == b.k_chosen and set(a.k_chosen) == {1}
    assert repr([(g.position_m, g.quality) for g in a.grasps]) == repr([(g.position_m, g.quality) for g in b.grasps])
