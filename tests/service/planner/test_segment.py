"""Tests of service.planner.segment on synthetic RGB-D frames made here with numpy."""

from __future__ import annotations

import math
import time

import cv2
import numpy as np
import pytest

from fuzzygrasp.service.planner.segment import Segmentation, segment
from fuzzygrasp.service.planner.types import CameraIntrinsics, PlannerInputError, PlannerParams, RGBDFrame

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


def _notched_table(strip_u0: int, strip_height_m: float):
    """A table with a floor-coloured notch (the floor 30 cm below) at u 540..600, v 150..350, and a
    6 x 140 px floor-coloured strip at ``strip_u0`` standing ``strip_height_m`` on the table."""
    floor_rgb = (140, 90, 62)
    strip = dict(kind="box", center=(strip_u0 + 3, 250), size=(6, 140), angle=0, height_m=strip_height_m,
                 rgb=floor_rgb)
    fr, truth = render([strip], noise_m=0.0005, seed=7)
    rgb, z = fr.rgb.copy(), fr.depth_m.copy()
    rgb[150:350, 540:600] = floor_rgb
    z[150:350, 540:600] += 0.3
    return RGBDFrame(rgb, z), truth[0]


def test_plane_flat_patch_at_the_tables_edge_is_refused():
    """Cornell's misregistered floor colour on the board's edge (module doc): flat, half off the table."""
    fr, _ = _notched_table(534, 0.0)
    seg = segment(fr, INTR, PlannerParams())
    assert seg.n_objects == 0 and "flat patch at the table's edge" in seg.message
    # the same flat strip inside the table is a flat object (a card, a ruler): kept
    fr, truth = _notched_table(300, 0.0)
    seg = segment(fr, INTR, PlannerParams())
    assert seg.n_objects == 1 and iou(seg.object_masks[0], truth) > 0.7
    # a raised bar at the edge: height, not colour, makes it; kept
    fr, truth = _notched_table(534, 0.02)
    seg = segment(fr, INTR, PlannerParams())
    assert seg.n_objects == 1 and iou(seg.object_masks[0], truth) > 0.7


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


# --- what a top-down gripper reaches (reachable_top, fit_gripper) ----------------------------------


def _stepped_heights():
    """A tall block (10 cm, 40x40 px) with a low plate (1 cm, 120x40 px) beside it, as one mask."""
    h = np.zeros((H, W), np.float32)
    h[200:240, 260:300] = 0.10
    h[200:240, 300:420] = 0.01
    return h, h > 0


def test_reachable_top_is_the_band_below_the_top():
    from fuzzygrasp.service.planner.segment import reachable_top

    h, m = _stepped_heights()
    band, coll = reachable_top(m, h, 0.04, 80)
    assert np.array_equal(band, m & (h > 0.05)) and np.array_equal(coll, band)
    # fingers long enough to reach the plate: the whole object
    assert reachable_top(m, h, 0.095, 80) is None
    # no heights (background / mask segmentation): the whole object
    assert reachable_top(m, None, 0.04, 80) is None
    # a band smaller than min_object_px is not trusted
    assert reachable_top(m, h, 0.04, 1601) is None


def test_reachable_top_keeps_invalid_depth_and_judges_neighbours_by_height():
    from fuzzygrasp.service.planner.segment import reachable_top

    h, m = _stepped_heights()
    h = h.copy()
    h[210, 270] = np.nan  # unknown height on the block: kept
    h[210, 350] = np.nan  # unknown on the plate: kept too (as segmentation kept it)
    other = np.zeros((H, W), bool)
    other[300:340, 260:300] = True  # a tall neighbour
    h[300:340, 260:300] = 0.09
    low = np.zeros((H, W), bool)
    low[300:340, 400:440] = True  # a low neighbour, under the finger tips
    h[300:340, 400:440] = 0.02
    band, coll = reachable_top(m, h, 0.04, 80, collide=m | other | low)
    assert band[210, 270] and band[210, 350] and not band[220, 350]
    assert coll[320, 280] and not coll[320, 420] and not coll[220, 350]


def test_upright_object_is_gripped_at_its_top():
    """Plane mode: the grasp lies on the part the fingers reach, unless they reach everything."""
    from fuzzygrasp.service.planner import GripperSpec, plan

    tall = dict(kind="box", center=(280, 240), size=(40, 40), angle=0, height_m=0.10, rgb=(40, 60, 160))
    plate = dict(kind="box", center=(360, 240), size=(120, 40), angle=0, height_m=0.012, rgb=(40, 60, 160))
    fr, truth = render([plate, tall], tilt_deg=0.0, noise_m=0.0005, seed=3)
    res = plan(fr, INTR, GripperSpec(finger_depth_m=0.04))
    assert res.segmentation_method == "plane" and res.n_objects == 1
    u, v = res.best.candidate.rect.center_px
    assert 258 <= u <= 302 and 218 <= v <= 262, (u, v)
    pts = res.objects[0].points_px
    assert pts[:, 0].max() <= 302  # the fit sampled the block's top only
    res2 = plan(fr, INTR, GripperSpec(finger_depth_m=0.5))
    assert (res2.objects[0].points_px[:, 0] > 305).mean() > 0.5  # fingers reach everything: the whole object


def test_fit_gripper_plate_length_and_clearance():
    from fuzzygrasp.service.planner import GraspRectangle, GripperSpec
    from fuzzygrasp.service.planner import rectangles as R
    from fuzzygrasp.service.planner.objectview import ObjectView

    intr = CameraIntrinsics(fx=600.0, fy=600.0, cx=320.0, cy=240.0, width=W, height=H)
    m = np.zeros((H, W), bool)
    m[200:280, 300:310] = True  # a 10 px (1.67 cm at 1 m) wide pen
    view = ObjectView(m, np.ones((H, W), np.float32), m)
    r = GraspRectangle((305.0, 240.0), 0.0, 14.0, 7.0)
    g = R.fit_gripper(r, 1.0, view, intr, GripperSpec(plate_length_m=0.02))
    assert g.width_px == 14.0 and g.height_px == pytest.approx(12.0)  # 2 cm plates at 600 px/m
    big = GraspRectangle((305.0, 240.0), 0.0, 14.0, 30.0)
    assert R.fit_gripper(big, 1.0, view, intr, GripperSpec(plate_length_m=0.02)) is big  # Eq. 22 already longer
    # clearance: extent 10 px + 2 x 1 cm (6 px)
    assert R.object_extent_px(r, view, 12.0, 40.0) == pytest.approx(10.0)
    c = R.fit_gripper(r, 1.0, view, intr, GripperSpec(plate_length_m=0.02, clearance_m=0.01))
    assert c.width_px == pytest.approx(22.0)
    # capped at the maximum opening (30 mm = 18 px) when the need fits but Eq. 21 is wider
    wide = GraspRectangle((305.0, 240.0), 0.0, 25.0, 12.0)
    c2 = R.fit_gripper(wide, 1.0, view, intr, GripperSpec(max_opening_m=0.03, clearance_m=0.003))
    assert c2.width_px == pytest.approx(18.0)
    # the need exceeds the gripper: width = need, and the width rule says so
    c3 = R.fit_gripper(r, 1.0, view, intr, GripperSpec(max_opening_m=0.02, clearance_m=0.005))
    assert c3.width_px == pytest.approx(16.0)
    _, _, fails = R.check_geometry(c3, 1.0, view, intr, GripperSpec(max_opening_m=0.02, clearance_m=0.005))
    assert [f.rule for f in fails] == ["width"]


def test_object_extent_bridges_small_gaps_only():
    from fuzzygrasp.service.planner import GraspRectangle
    from fuzzygrasp.service.planner import rectangles as R
    from fuzzygrasp.service.planner.objectview import ObjectView

    m = np.zeros((H, W), bool)
    m[200:280, 300:310] = True
    m[200:280, 312:320] = True  # a 2 px slit: the same part
    m[200:280, 330:340] = True  # 10 px away: another part
    view = ObjectView(m, np.ones((H, W), np.float32), m)
    r = GraspRectangle((305.0, 240.0), 0.0, 14.0, 7.0)
    assert R.object_extent_px(r, view, 10.0, 60.0) == pytest.approx(20.0)
    off = GraspRectangle((100.0, 100.0), 0.0, 14.0, 7.0)
    assert R.object_extent_px(off, view, 10.0, 20.0) is None


def test_gripper_spec_new_fields_are_validated():
    from fuzzygrasp.service.planner import GripperSpec

    with pytest.raises(PlannerInputError) as e:
        GripperSpec(finger_depth_m=0.0)
    assert e.value.field == "gripper.finger_depth_m"
    with pytest.raises(PlannerInputError) as e:
        GripperSpec(clearance_m=-0.001)
    assert e.value.field == "gripper.clearance_m"
    with pytest.raises(PlannerInputError):
        GripperSpec(max_opening_m=0.05, clearance_m=0.03)


# --- background mode: the empty table's plane and heights on demand ----------------------------------


def test_background_mode_fits_the_table_once_and_gives_heights():
    from fuzzygrasp.service.planner.segment import background_support

    bg, _ = render(noise_m=0.0005, seed=1)
    fr, truth = render([BOX, DISC], noise_m=0.0005, seed=7)
    seg = segment(fr, INTR, PlannerParams(), background=bg)
    assert seg.method == "background" and seg.n_objects == 2 and seg.height_m is None
    n, d = _plane()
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
    flat_bg = RGBDFrame(bg.rgb, np.zeros_like(bg.depth_m))  # no depth in the background: no plane, as before
    seg0 = segment(fr, INTR, PlannerParams(), background=flat_bg)
    assert seg0.support_plane is None and seg0.support is None and seg0.n_objects == 2


def test_upright_object_is_gripped_at_its_top_with_a_background():
    """Background mode: the heights from the empty table's plane give the same reachable top as plane mode."""
    from fuzzygrasp.service.planner import GripperSpec, plan

    tall = dict(kind="box", center=(280, 240), size=(40, 40), angle=0, height_m=0.10, rgb=(40, 60, 160))
    plate = dict(kind="box", center=(360, 240), size=(120, 40), angle=0, height_m=0.012, rgb=(40, 60, 160))
    fr, truth = render([plate, tall], tilt_deg=0.0, noise_m=0.0005, seed=3)
    bg, _ = render(tilt_deg=0.0, noise_m=0.0005, seed=4)
    res = plan(fr, INTR, GripperSpec(finger_depth_m=0.04), background=bg)
    assert res.segmentation_method == "background" and res.n_objects == 1
    u, v = res.best.candidate.rect.center_px
    assert 258 <= u <= 302 and 218 <= v <= 262, (u, v)
    assert res.objects[0].points_px[:, 0].max() <= 302  # the fit sampled the block's top only
    res2 = plan(fr, INTR, GripperSpec(finger_depth_m=0.5), background=bg)
    assert (res2.objects[0].points_px[:, 0] > 305).mean() > 0.5  # fingers reach everything: the whole object
    # a flat object is its own band: the whole mask is sampled
    fr3, t3 = render([BOX], tilt_deg=0.0, noise_m=0.0005, seed=5)
    res3 = plan(fr3, INTR, GripperSpec(finger_depth_m=0.04), background=bg)
    assert res3.n_objects == 1 and res3.best is not None
