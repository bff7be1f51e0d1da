"""Tests of service.planner.segment on synthetic RGB-D frames made here with numpy."""

from __future__ import annotations

import math
import time

import cv2
import numpy as np
import pytest

from service.planner.segment import Segmentation, segment
from service.planner.types import CameraIntrinsics, PlannerInputError, PlannerParams, RGBDFrame

H, W = 480, 640
INTR = CameraIntrinsics(fx=580.0, fy=580.0, cx=319.5, cy=239.5, width=W, height=H)
TABLE_RGB = (200, 196, 190)


def _plane(tilt_deg: float = 8.0, dist: float = 0.9):
    t = math.radians(tilt_deg)
    n = np.array([0.0, -math.sin(t), -math.cos(t)])  # toward the camera
    return n, dist


def render(objects=(), tilt_deg=8.0, dist=0.9, noise_m=0.0, seed=0, holes=0.0, rgb_noise=0):
    """A table plane (normal toward the camera, at ``dist`` m) with objects standing on it.

    ``objects``: dicts with ``kind`` ('box' | 'disc'), pixel ``center`` (u, v), ``size`` (w, h) or
    ``radius`` px, ``angle`` deg, ``height_m``, ``rgb``. Each object's top face is at height_m
    above the plane (no side walls; enough for segmentation).
    """
    rng = np.random.default_rng(seed)
    n, d = _plane(tilt_deg, dist)
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    ray_dot = n[0] * (u - INTR.cx) / INTR.fx + n[1] * (v - INTR.cy) / INTR.fy + n[2]
    height = np.zeros((H, W))
    rgb = np.empty((H, W, 3), np.uint8)
    rgb[:] = TABLE_RGB
    truth = []
    for ob in objects:
        m = np.zeros((H, W), np.uint8)
        if ob["kind"] == "box":
            box = cv2.boxPoints((ob["center"], ob["size"], ob.get("angle", 0.0)))
            cv2.fillConvexPoly(m, np.round(box).astype(np.int32), 1)
        else:
            cv2.circle(m, tuple(int(c) for c in ob["center"]), int(ob["radius"]), 1, -1)
        mb = m.astype(bool)
        height[mb] = ob["height_m"]
        rgb[mb] = ob["rgb"]
        truth.append(mb)
    z = (height - d) / ray_dot
    if noise_m:
        z = z + rng.normal(0, noise_m, z.shape)
    if rgb_noise:
        rgb = np.clip(rgb.astype(int) + rng.integers(-rgb_noise, rgb_noise + 1, rgb.shape), 0, 255).astype(np.uint8)
    z = z.astype(np.float32)
    if holes:
        hm = rng.random((H, W)) < holes
        z[hm] = 0.0
    return RGBDFrame(rgb=rgb, depth_m=z), truth


def iou(a, b):
    return np.count_nonzero(a & b) / max(np.count_nonzero(a | b), 1)


BOX = dict(kind="box", center=(300, 250), size=(90, 50), angle=20, height_m=0.05, rgb=(40, 60, 160))
DISC = dict(kind="disc", center=(470, 170), radius=28, height_m=0.08, rgb=(180, 40, 40))


# --- the contract's invariants ------------------------------------------------------------------


def _check_invariants(seg: Segmentation):
    assert seg.labels.shape == (H, W) and seg.labels.dtype == np.int32
    assert len(seg.object_masks) == int(seg.labels.max())
    areas = [int(m.sum()) for m in seg.object_masks]
    assert areas == sorted(areas, reverse=True)
    for k, m in enumerate(seg.object_masks, 1):
        assert m.dtype == bool and m.shape == (H, W)
        assert np.array_equal(m, seg.labels == k)


# --- background subtraction (Eq. 2-3) --------------------------------------------------------------


def test_background_finds_two_objects_largest_first():
    bg, _ = render(noise_m=0.001, rgb_noise=3, seed=1)
    fr, truth = render([BOX, DISC], noise_m=0.001, rgb_noise=3, seed=2)
    seg = segment(fr, INTR, PlannerParams(), background=bg)
    assert seg.method == "background" and seg.message == ""
    _check_invariants(seg)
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
    objs = [dict(kind="box", center=(80 + 110 * i, 240), size=(30 + 10 * i, 40), angle=0, height_m=0.03,
                 rgb=(20, 20, 20)) for i in range(5)]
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


def test_intrinsics_mismatch_names_field():
    fr, _ = render([BOX])
    bad = CameraIntrinsics(fx=580.0, fy=580.0, cx=160, cy=120, width=320, height=240)
    with pytest.raises(PlannerInputError) as e:
        segment(fr, bad, PlannerParams())
    assert e.value.field == "intrinsics"


def test_background_is_fast():
    """Contract: <= 0.8 ms for 640x480 on one core. The CI machine is shared, so the bound here is loose;
    the measured figure goes in the report."""
    cv2.setNumThreads(1)
    bg, _ = render(noise_m=0.001, rgb_noise=3, seed=1)
    fr, _ = render([BOX, DISC], noise_m=0.001, rgb_noise=3, seed=2)
    p = PlannerParams()
    for _ in range(5):
        segment(fr, INTR, p, background=bg)
    ts = []
    for _ in range(50):
        t0 = time.perf_counter()
        segment(fr, INTR, p, background=bg)
        ts.append(time.perf_counter() - t0)
    assert np.median(ts) < 0.004, f"median {np.median(ts) * 1e3:.2f} ms"


# --- mask ------------------------------------------------------------------------------------------


def test_mask_bool_and_uint8_components():
    fr, truth = render([BOX, DISC])
    m = truth[0] | truth[1]
    for mk in (m, m.astype(np.uint8) * 255, m.astype(np.uint8)):
        seg = segment(fr, INTR, PlannerParams(), mask=mk)
        assert seg.method == "mask" and seg.n_objects == 2
        _check_invariants(seg)
        assert {round(iou(seg.object_masks[0], t), 3) for t in truth} & {1.0}


@pytest.mark.parametrize("bad", [np.zeros((H, W + 1), bool), np.zeros((H, W), np.float32), np.zeros((H, W, 1), np.uint8),
                                 [[0, 1]]])
def test_mask_bad_names_field(bad):
    fr, _ = render()
    with pytest.raises(PlannerInputError) as e:
        segment(fr, INTR, PlannerParams(), mask=bad)
    assert e.value.field == "mask"


def test_mask_empty_gives_message():
    fr, _ = render()
    seg = segment(fr, INTR, PlannerParams(), mask=np.zeros((H, W), bool))
    assert seg.n_objects == 0 and seg.message and seg.labels.max() == 0


# --- no background: the support plane -------------------------------------------------------------


def test_plane_finds_objects_with_noise_and_holes():
    fr, truth = render([BOX, DISC], noise_m=0.0015, holes=0.02, rgb_noise=4, seed=3)
    seg = segment(fr, INTR, PlannerParams())
    assert seg.method == "plane" and seg.message == ""
    _check_invariants(seg)
    assert seg.n_objects == 2
    found = sorted(max(iou(m, t) for m in seg.object_masks) for t in truth)
    assert found[0] > 0.8
    a, b, c, d = seg.support_plane
    n_true, d_true = _plane()
    assert abs(math.hypot(a, b, c) - 1) < 1e-6 and d > 0
    assert np.degrees(np.arccos(np.clip(np.dot([a, b, c], n_true), -1, 1))) < 2.0
    assert abs(d - d_true) < 0.02


def test_plane_flat_coloured_object_and_low_object():
    """A 1 cm-tall table-coloured box (height alone) and a 3 mm-tall dark card (colour lowers the bar)."""
    low = dict(kind="box", center=(200, 300), size=(80, 40), angle=-30, height_m=0.012, rgb=TABLE_RGB)
    card = dict(kind="box", center=(450, 300), size=(70, 45), angle=10, height_m=0.003, rgb=(30, 30, 30))
    fr, truth = render([low, card], noise_m=0.0008, seed=4)
    seg = segment(fr, INTR, PlannerParams())
    assert seg.n_objects == 2
    for t in truth:
        assert max(iou(m, t) for m in seg.object_masks) > 0.8


def test_plane_empty_table_has_message():
    fr, _ = render(noise_m=0.001, seed=5)
    seg = segment(fr, INTR, PlannerParams())
    assert seg.n_objects == 0 and "nothing" in seg.message
    assert seg.support_plane is not None


@pytest.mark.parametrize("fill", [0.0, np.nan])
def test_plane_no_valid_depth_is_empty_not_error(fill):
    fr, _ = render([BOX])
    d = np.full((H, W), fill, np.float32)
    seg = segment(RGBDFrame(fr.rgb, d), INTR, PlannerParams())
    assert seg.n_objects == 0 and seg.support_plane is None and "plane" in seg.message


def test_plane_nan_patches_inside_object_and_table():
    fr, truth = render([BOX])
    d = fr.depth_m.copy()
    d[240:262, 290:310] = np.nan  # inside the box
    d[50:90, 50:120] = np.nan  # on the table
    seg = segment(RGBDFrame(fr.rgb, d), INTR, PlannerParams())
    assert seg.n_objects == 1 and iou(seg.object_masks[0], truth[0]) > 0.85


def test_plane_object_cut_by_border():
    """Slightly cut by the border: kept; mostly outside the image: refused (we cannot see it whole)."""
    slight = dict(kind="box", center=(600, 240), size=(70, 40), angle=0, height_m=0.04, rgb=(30, 90, 30))
    fr, truth = render([slight])
    seg = segment(fr, INTR, PlannerParams())
    # 5 px of 70 cut, the cut edge (40 px) is under half the longest side: kept
    assert seg.n_objects == 1 and iou(seg.object_masks[0], truth[0]) > 0.8
    heavy = dict(kind="box", center=(630, 240), size=(60, 120), angle=0, height_m=0.04, rgb=(30, 90, 30))
    fr2, _ = render([heavy])
    seg2 = segment(fr2, INTR, PlannerParams())
    assert seg2.n_objects == 0


def test_plane_deterministic():
    fr, _ = render([BOX, DISC], noise_m=0.001, seed=6)
    a = segment(fr, INTR, PlannerParams(seed=3))
    b = segment(fr, INTR, PlannerParams(seed=3))
    assert np.array_equal(a.labels, b.labels) and a.support_plane == b.support_plane


@pytest.mark.parametrize("hw", [(481, 641), (479, 333), (240, 320)])
def test_background_odd_sizes(hw):
    h, w = hw
    intr = CameraIntrinsics(fx=500.0, fy=500.0, cx=w / 2, cy=h / 2, width=w, height=h)
    rgb = np.full((h, w, 3), 200, np.uint8)
    d = np.ones((h, w), np.float32)
    bg = RGBDFrame(rgb.copy(), d.copy())
    rgb[h - 40:h, w - 50:w] = 20  # an object in the bottom-right corner, up to the last row / column
    d[h - 40:h, w - 50:w] = 0.95
    seg = segment(RGBDFrame(rgb, d), intr, PlannerParams(), background=bg)
    assert seg.labels.shape == (h, w) and seg.n_objects == 1
    truth = np.zeros((h, w), bool)
    truth[h - 40:h, w - 50:w] = True
    assert iou(seg.object_masks[0], truth) > 0.9


def test_mask_with_more_than_65535_components():
    """A pathological mask (a dot every other pixel): 16-bit labels overflow, 32-bit take over."""
    h, w = 600, 600
    intr = CameraIntrinsics(fx=500.0, fy=500.0, cx=300, cy=300, width=w, height=h)
    m = np.zeros((h, w), bool)
    m[::2, ::2] = True  # 90 000 one-pixel components
    m[100:200, 100:200] = True
    fr = RGBDFrame(np.zeros((h, w, 3), np.uint8), np.ones((h, w), np.float32))
    seg = segment(fr, intr, PlannerParams(min_object_px=50), mask=m)
    assert seg.n_objects == 1 and seg.object_masks[0].sum() >= 100 * 100


def test_plane_heights_output():
    fr, truth = render([BOX, DISC], noise_m=0.0005, seed=7)
    d = fr.depth_m.copy()
    d[10:20, 10:20] = np.nan
    seg = segment(RGBDFrame(fr.rgb, d), INTR, PlannerParams())
    hm = seg.height_m
    assert hm is not None and hm.shape == (H, W) and hm.dtype == np.float32
    assert np.isnan(hm[15, 15])
    assert abs(np.nanmedian(hm[truth[0]]) - BOX["height_m"]) < 0.004
    assert abs(np.nanmedian(hm[truth[1]]) - DISC["height_m"]) < 0.004
    table = ~(truth[0] | truth[1])
    assert abs(np.nanmedian(hm[table])) < 0.002
    bg, _ = render()
    assert segment(fr, INTR, PlannerParams(), background=bg).height_m is None
