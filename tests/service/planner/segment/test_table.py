"""The single-frame path: objects on the support plane (segment.table), on synthetic frames made with numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzygrasp.service.planner.segment import segment
from fuzzygrasp.service.planner.types import PlannerParams, RGBDFrame
from tests.service.planner.segment._frames import (
    BOX,
    DISC,
    INTR,
    TABLE_RGB,
    H,
    W,
    check_invariants,
    iou,
    render,
    table_plane,
)


def test_plane_finds_objects_with_noise_and_holes():
    fr, truth = render([BOX, DISC], noise_m=0.0015, holes=0.02, rgb_noise=4, seed=3)
    seg = segment(fr, INTR, PlannerParams())
    assert seg.method == "plane" and seg.message == ""
    check_invariants(seg)
    assert seg.n_objects == 2
    found = sorted(max(iou(m, t) for m in seg.object_masks) for t in truth)
    assert found[0] > 0.8
    a, b, c, d = seg.support_plane
    n_true, d_true = table_plane()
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
    strip = dict(kind="box", center=(strip_u0 + 3, 250), size=(6, 140), angle=0, height_m=strip_height_m, rgb=floor_rgb)
    fr, truth = render([strip], noise_m=0.0005, seed=7)
    rgb, z = fr.rgb.copy(), fr.depth_m.copy()
    rgb[150:350, 540:600] = floor_rgb
    z[150:350, 540:600] += 0.3
    return RGBDFrame(rgb, z), truth[0]


def test_plane_flat_patch_at_the_tables_edge_is_refused():
    """Cornell's misregistered floor colour on the board's edge (docs/decisions.md): flat, half off the table."""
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


def _object_pixels_reference(rgb, valid, hgt, col, ct, ib, chroma_b, cht, hi, lo, sigma):
    """The object test written out in whole-array numpy (the formulas of docs/decisions.md)."""
    rgbf = rgb.astype(np.float32)
    c255 = (col * 255).astype(np.float32)
    d = rgbf - c255
    odd_colour = (d * d).sum(axis=-1, dtype=np.float64) > np.float64(np.float32((ct * 255) ** 2))
    inten = rgbf.sum(axis=-1)
    e = rgbf - chroma_b.astype(np.float64) * inten[..., None]
    chd2 = (e * e).sum(axis=-1)
    strong = (inten < np.float32(0.45 * ib * 255)) | ((chd2 > cht * cht * inten * inten) & (inten > 0.06 * 255))
    floor_ok = ~valid | (hgt > np.float32(-3 * sigma - 0.002))
    return (valid & (hgt > hi)) | (odd_colour & ((valid & (hgt > lo)) | ~valid)) | (strong & floor_ok)


def test_object_pixels_agree_with_the_whole_array_formulas():
    from fuzzygrasp.service.planner.segment._scratch import scratch
    from fuzzygrasp.service.planner.segment.table import _object_pixels

    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    rgb[:20] = TABLE_RGB  # some table, some near it, some dark
    rgb[20:30] = np.clip(rng.normal(TABLE_RGB, 12, (10, 80, 3)), 0, 255).astype(np.uint8)
    rgb[30:35] = 10
    hgt = rng.normal(0.0, 0.01, (60, 80)).astype(np.float32)
    valid = rng.random((60, 80)) > 0.1
    col = np.asarray(TABLE_RGB, np.float32) / 255
    ib = float(col.sum())
    args = dict(col=col, ct=0.12, ib=ib, chroma_b=col / ib, cht=0.05, hi=0.006, lo=0.002, sigma=0.001)
    ref = _object_pixels_reference(rgb, valid, hgt, **args)
    with scratch() as scr:
        got = _object_pixels(scr, rgb, valid, ~valid, hgt, **args).copy()
    # float32 in OpenCV vs float64 here: equal away from the thresholds, so only rounding ties may differ
    assert 0.05 < ref.mean() < 0.95
    assert np.count_nonzero(got != ref) <= 2


def test_labels_without_stats_equal_the_labels_with_stats():
    from fuzzygrasp.service.planner.segment.components import _cc
    from fuzzygrasp.service.planner.segment.table import _labels

    rng = np.random.default_rng(1)
    many = np.zeros((480, 640), np.uint8)
    many[::2, ::2] = 1  # 76800 components: past 16-bit labels
    for m in ((rng.random((120, 160)) < 0.45).astype(np.uint8), many):
        n, lab = _labels(m)
        n2, lab2, _ = _cc(m)
        assert n == n2 and np.array_equal(lab, lab2)
    assert _labels(many)[0] == 76801


def test_scratch_sets_are_not_shared_while_held_and_are_reused_after():
    from fuzzygrasp.service.planner.segment import _scratch

    with _scratch.scratch() as a, _scratch.scratch() as b:
        assert a is not b
        x = a.array("t", (4, 5), np.float32)
        assert x.shape == (4, 5) and x.dtype == np.float32 and x.flags.c_contiguous
        y = a.array("t", (2, 3), np.float32)
        assert np.shares_memory(x, y)  # one array per name and dtype, grown as needed
        assert not np.shares_memory(x, b.array("t", (4, 5), np.float32))
    with _scratch.scratch() as c:
        assert c is a or c is b
    held = [_scratch.scratch() for _ in range(_scratch.MAX_KEPT + 3)]
    for s in held:
        s.__exit__(None, None, None)
    assert len(_scratch._FREE) <= _scratch.MAX_KEPT


def test_plane_results_do_not_depend_on_earlier_frames_or_threads():
    from concurrent.futures import ThreadPoolExecutor

    a, _ = render([BOX, DISC], noise_m=0.001, seed=8)
    b, _ = render([BOX], tilt_deg=20.0, noise_m=0.002, seed=9)
    small = RGBDFrame(np.ascontiguousarray(b.rgb[:240, :320]), np.ascontiguousarray(b.depth_m[:240, :320]))
    small_intr = type(INTR)(fx=INTR.fx, fy=INTR.fy, cx=160.0, cy=120.0, width=320, height=240)
    first = segment(a, INTR, PlannerParams())
    segment(small, small_intr, PlannerParams())
    segment(b, INTR, PlannerParams())
    again = segment(a, INTR, PlannerParams())
    assert np.array_equal(first.labels, again.labels)
    assert np.array_equal(first.height_m, again.height_m, equal_nan=True)
    with ThreadPoolExecutor(4) as ex:
        runs = list(ex.map(lambda fr: segment(fr, INTR, PlannerParams()), [a, b] * 4))
    ref_b = segment(b, INTR, PlannerParams())
    for i, r in enumerate(runs):
        ref = first if i % 2 == 0 else ref_b
        assert np.array_equal(r.labels, ref.labels)
        assert np.array_equal(r.height_m, ref.height_m, equal_nan=True)
