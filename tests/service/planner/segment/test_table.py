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
