"""Touching objects cut apart (segment.split): rendered boxes, single objects left whole, the jump bar."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.client.synthetic import ObjectSpec
from fuzzygrasp.service.planner.pipeline import plan
from fuzzygrasp.service.planner.segment import segment
from fuzzygrasp.service.planner.segment import split as sp
from fuzzygrasp.service.planner.types import GripperSpec, PlannerInputError, PlannerParams
from tests.service.planner._scenes import make_scene, scene

F_PX = 570.0
BOX_W_M = 0.04


def _touching(heights_m=(0.03, 0.06), yaw=0.0, seed=1, end_to_end=False, length_m=0.08):
    """Two boxes, ``length_m`` x 4 cm, of different heights: side by side (long sides touching) or end to end."""
    if end_to_end:
        gap_px = length_m * F_PX / 0.85
        o = (math.cos(yaw) * gap_px, math.sin(yaw) * gap_px)
    else:
        gap_px = BOX_W_M * F_PX / 0.85  # the boxes' width in pixels at the table's depth
        o = (-math.sin(yaw) * gap_px, math.cos(yaw) * gap_px)
    c = (300.0, 240.0)
    objs = [
        ObjectSpec("box", c, yaw, (length_m, BOX_W_M, heights_m[0])),
        ObjectSpec("box", (c[0] + o[0], c[1] + o[1]), yaw, (length_m, BOX_W_M, heights_m[1])),
    ]
    return make_scene(objs, seed=seed)


def _iou(a, b):
    return np.count_nonzero(a & b) / max(np.count_nonzero(a | b), 1)


@pytest.mark.parametrize("with_background", [True, False])
@pytest.mark.parametrize("yaw", [0.0, 0.6])
def test_two_touching_boxes_become_two_objects(with_background, yaw):
    sc = _touching(yaw=yaw)
    bg = sc.background if with_background else None
    whole = segment(sc.frame, sc.intrinsics, PlannerParams(split_touching=False), background=bg)
    assert whole.n_objects == 1  # they touch: one component
    seg = segment(sc.frame, sc.intrinsics, PlannerParams(), background=bg)
    assert seg.n_objects == 2
    best = sorted(max(_iou(m, t) for m in seg.object_masks) for t in sc.object_masks)
    assert best[0] > 0.75, best
    # no pixel lost, none shared; ids are the labels
    union = seg.object_masks[0] | seg.object_masks[1]
    assert not np.any(seg.object_masks[0] & seg.object_masks[1])
    assert np.array_equal(union, whole.object_masks[0])
    for k, m in enumerate(seg.object_masks, start=1):
        assert np.array_equal(seg.labels == k, m)
        y0, y1, x0, x1 = seg.object_boxes[k - 1]
        assert np.count_nonzero(m[y0:y1, x0:x1]) == np.count_nonzero(m)


@pytest.mark.parametrize("with_background", [True, False])
def test_no_grasp_spans_both_boxes(with_background):
    sc = _touching(end_to_end=True, length_m=0.06)
    bg = sc.background if with_background else None
    r = plan(sc.frame, sc.intrinsics, background=bg)
    viable = [g for g in r.grasps if g.viable]
    assert viable
    for g in viable:
        assert len(_objects_on_closing_line(sc, g.candidate.rect)) == 1, g.candidate.rect


@pytest.mark.parametrize("kind", ["bar", "T", "ring"])
@pytest.mark.parametrize("with_background", [True, False])
def test_single_objects_stay_whole(kind, with_background):
    sc = scene(kind)
    bg = sc.background if with_background else None
    a = segment(sc.frame, sc.intrinsics, PlannerParams(split_touching=False), background=bg)
    b = segment(sc.frame, sc.intrinsics, PlannerParams(), background=bg)
    assert a.n_objects == b.n_objects == 1
    assert b is a or np.array_equal(a.object_masks[0], b.object_masks[0])


@pytest.mark.parametrize("with_background", [True, False])
@pytest.mark.parametrize("yaw", [0.0, 0.6])
@pytest.mark.parametrize("heights_m", [(0.03, 0.06), (0.04, 0.09)])
def test_the_grid_screen_cuts_what_full_size_cuts(with_background, yaw, heights_m):
    """Objects are screened on a 2x2 grid, then cut at full size: the same pieces as without the screen."""
    sc = _touching(heights_m=heights_m, yaw=yaw)
    bg = sc.background if with_background else None
    whole = segment(sc.frame, sc.intrinsics, PlannerParams(split_touching=False), background=bg)
    assert whole.n_objects == 1
    screened = sp.split_touching(whole, sc.frame, sc.intrinsics, PlannerParams())
    direct = sp.split_touching(whole, sc.frame, sc.intrinsics, PlannerParams(), screen_step=1)
    assert screened.n_objects == direct.n_objects == 2
    assert all(np.array_equal(a, b) for a, b in zip(screened.object_masks, direct.object_masks))


def test_an_unfiltered_edge_map_keeps_a_one_pixel_ridge():
    """The screen's grid is not median-filtered: one grid pixel stands for two, so a ridge a median erases
    there is one the full size's 5x5 median keeps."""
    depth = np.full((30, 30), 0.8, np.float32)
    bar = float(sp.jump_threshold_m(np.float32(0.8), F_PX))
    depth[15] -= 2.0 * bar  # a one-pixel ridge across
    raw = sp.edge_map(depth, F_PX, median_px=1)
    assert raw[14:17].all() and not raw[:13].any() and not raw[18:].any()
    assert not sp.edge_map(depth, F_PX).any()  # the default 5x5 median erases it


def test_the_screen_counts_parts_of_the_area_limit():
    mask = np.zeros((20, 30), bool)
    mask[2:18, 2:28] = True  # 16 x 26 = 416 px
    edge = np.zeros_like(mask)
    assert not sp._may_split(mask, edge, 100)  # one part
    edge[:, 14] = True  # a cut across: 16 x 12 and 16 x 13
    assert sp._may_split(mask, edge, 100)
    assert not sp._may_split(mask, edge, 200)  # both parts under the limit
    edge[:, 14] = False
    edge[:, 5] = True  # 16 x 3 = 48 px on one side: one part is too small
    assert not sp._may_split(mask, edge, 100) and sp._may_split(mask, edge, 40)


def test_a_given_mask_is_never_split():
    sc = _touching()
    whole = segment(sc.frame, sc.intrinsics, PlannerParams(split_touching=False), background=sc.background)
    seg = segment(sc.frame, sc.intrinsics, PlannerParams(), mask=whole.object_masks[0])
    assert seg.n_objects == 1


def test_boxes_of_one_height_are_not_cut_by_depth():
    """Level tops: no height jump between them, so this cue cannot tell them apart (a stated limit)."""
    sc = _touching(heights_m=(0.04, 0.04))
    seg = segment(sc.frame, sc.intrinsics, PlannerParams(), background=sc.background)
    assert seg.n_objects == 1


def test_split_touching_is_validated():
    with pytest.raises(PlannerInputError) as e:
        PlannerParams(split_touching="yes")  # type: ignore[arg-type]
    assert e.value.field == "params.split_touching"


@settings(max_examples=60, deadline=None)
@given(
    z0=st.floats(0.4, 2.0),
    gu=st.floats(-1.0, 1.0),
    gv=st.floats(-1.0, 1.0),
    slope_deg=st.floats(0.0, 70.0),
)
def test_a_tilted_plane_has_no_edges(z0, gu, gv, slope_deg):
    """A plane whose normal is up to 70 deg off the ray: its neighbours never jump."""
    n = math.hypot(gu, gv)
    if n < 1e-6:
        gu, gv, n = 1.0, 0.0, 1.0
    step = z0 / F_PX * math.tan(math.radians(slope_deg))  # depth change per pixel along the gradient
    v, u = np.mgrid[0:40, 0:40].astype(np.float32)
    depth = (z0 + step * (gu * (u - 20) + gv * (v - 20)) / n).astype(np.float32)
    depth = np.maximum(depth, 0.3)
    assert not sp.edge_map(depth, F_PX).any()


@settings(max_examples=40, deadline=None)
@given(z0=st.floats(0.4, 2.0), row=st.integers(5, 34))
def test_a_step_higher_than_the_bar_is_an_edge_on_both_sides(z0, row):
    bar = float(sp.jump_threshold_m(np.float32(z0), F_PX))
    depth = np.full((40, 40), z0, np.float32)
    depth[row:] -= 1.5 * bar
    e = sp.edge_map(depth, F_PX)
    assert e[row - 1].all() and e[row].all()
    assert not e[: row - 1].any() and not e[row + 1 :].any()


def test_the_jump_bar_grows_with_depth_and_exceeds_the_noise():
    z = np.linspace(0.3, 3.0, 50)
    bar = sp.jump_threshold_m(z, F_PX)
    assert np.all(np.diff(bar) >= 0) and np.all(np.diff(bar[z > 0.4]) > 0)
    assert np.all(bar >= sp.NOISE_SIGMAS * math.sqrt(2.0) * sp.axial_sigma_m(z) - 1e-12)
    assert np.all(bar >= z / F_PX / math.cos(sp.MAX_SLOPE_RAD) - 1e-12)


@pytest.mark.parametrize("with_background", [True, False])
def test_two_boxes_side_by_side_are_grasped_along_their_length(with_background):
    """Each plate across the short side lands on the other box: only the turned rectangle is free (pipeline).

    With fingers long enough for the palm to pass over the 6 cm box (a palm 10 cm above the tips), both boxes
    get a grasp; with the default gripper's palm (53.9 mm above the tips, 66 mm across) the 3 cm box's grasp is
    refused, its palm coming down on the taller neighbour, and only the taller box is grasped."""
    sc = _touching(length_m=0.05)
    bg = sc.background if with_background else None
    plain = plan(sc.frame, sc.intrinsics, params=PlannerParams(turned_rectangles=False), background=bg)
    assert plain.n_objects == 2 and not plain.viable
    r = plan(sc.frame, sc.intrinsics, GripperSpec(finger_length_m=0.10), background=bg)
    viable = [g for g in r.grasps if g.viable]
    assert {g.object_id for g in viable} == {1, 2}
    for g in viable:
        assert abs(math.cos(g.candidate.rect.angle_rad)) > math.cos(math.radians(15))  # along u, the boxes' length
        assert len(_objects_on_closing_line(sc, g.candidate.rect)) == 1
    low = min(viable, key=lambda g: -g.position_m[2]).object_id  # the farther top: the 3 cm box
    palm = plan(sc.frame, sc.intrinsics, background=bg)
    assert {g.object_id for g in palm.grasps if g.viable} == {1, 2} - {low}
    assert f"object {low}: no proper rectangle" in palm.message


def _objects_on_closing_line(sc, rect):
    o = np.array(rect.opening_dir)
    s = np.linspace(-rect.width_px / 2, rect.width_px / 2, 41)
    u = np.clip(np.rint(rect.center_px[0] + s * o[0]).astype(int), 0, 639)
    v = np.clip(np.rint(rect.center_px[1] + s * o[1]).astype(int), 0, 479)
    return {i for i, t in enumerate(sc.object_masks) if np.count_nonzero(t[v, u]) > 2}
