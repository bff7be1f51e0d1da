"""Plates against every raised surface, and no grasp closing on two objects (planner.obstacles, rectangles)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.client.synthetic import ObjectSpec
from fuzzygrasp.service.planner import GraspRectangle, GripperSpec, PlannerParams
from fuzzygrasp.service.planner import obstacles as ob
from fuzzygrasp.service.planner import rectangles as rc
from fuzzygrasp.service.planner.objectview import ObjectView
from fuzzygrasp.service.planner.pipeline import plan
from tests.service.planner._scenes import default_intrinsics, make_scene

INTR = default_intrinsics()
H, W = 480, 640


def _bar():
    m = np.zeros((H, W), bool)
    m[230:250, 250:390] = True  # 20 px bar along u, 3 cm high
    d = np.full((H, W), 0.85, np.float32)
    d[m] = 0.82
    h = np.zeros((H, W), np.float32)
    h[m] = 0.03
    return m, d, h


def test_a_raised_surface_outside_every_mask_is_an_obstacle():
    m, d, h = _bar()
    h[255:262, 300:340] = 0.05  # unsegmented, taller than the bar, where a plate comes down
    h[220:226, 300:340] = 0.004  # a bump of the table: not an obstacle
    coll, others = ob.surroundings(
        m, m, lambda b: h[b[0] : b[1], b[2] : b[3]], d, (230, 250, 250, 390), INTR, GripperSpec()
    )
    assert coll[258, 320] and others[258, 320]
    assert not coll[223, 320] and not others[223, 320]
    assert np.array_equal(coll & m, m) and not np.any(others & m)
    assert not others[251, 320]  # the bar's own outline (within OWN_MARGIN_PX) is the bar
    rect = GraspRectangle((320.0, 240.0), math.pi / 2, 26.0, 15.0)
    plain = ObjectView(m, d, m)
    assert not rc.check_geometry(rect, 0.82, plain, INTR, GripperSpec(), width_rule=False)[2]
    view = ObjectView(m, d, coll, others=others)
    _, frac, fails = rc.check_geometry(rect, 0.82, view, INTR, GripperSpec(), width_rule=False)
    assert frac > rc.COLLISION_TOLERANCE and [f.rule for f in fails] == ["collision"]


def test_a_neighbour_below_the_finger_tips_is_passed_over():
    m, d, h = _bar()
    h[:] = np.where(m, 0.08, 0.0)  # an 8 cm bar: the tips stop 4 cm below its top
    h[255:262, 300:340] = 0.03  # a 3 cm neighbour under a plate, below the tips
    heights = lambda b: h[b[0] : b[1], b[2] : b[3]]  # noqa: E731
    assert ob.surroundings(m, m, heights, d, (230, 250, 250, 390), INTR, GripperSpec()) is None  # nothing in the way
    coll, _ = ob.surroundings(m, m.copy(), heights, d, (230, 250, 250, 390), INTR, GripperSpec())
    assert not coll[258, 320]
    h[255:262, 300:340] = 0.05  # above the tips
    coll, _ = ob.surroundings(m, m, lambda b: h[b[0] : b[1], b[2] : b[3]], d, (230, 250, 250, 390), INTR, GripperSpec())
    assert coll[258, 320]


def test_something_between_the_plates_is_closing_on_two():
    m, d, h = _bar()
    others = np.zeros((H, W), bool)
    others[250:254, 300:340] = True  # just beyond the bar's edge, inside the opening
    view = ObjectView(m, d, m | others, others=others)
    rect = GraspRectangle((320.0, 240.0), math.pi / 2, 40.0, 15.0)  # opens 20 px each side of the centre
    _, _, fails = rc.check_geometry(rect, 0.82, view, INTR, GripperSpec(), width_rule=False)
    assert any(f.rule == "collision" and "close on two" in f.message for f in fails)
    alone = ObjectView(m, d, m, others=np.zeros((H, W), bool))
    assert not rc.check_geometry(rect, 0.82, alone, INTR, GripperSpec(), width_rule=False)[2]


@settings(max_examples=60, deadline=None)
@given(
    u=st.floats(40, 600),
    v=st.floats(40, 440),
    ang=st.floats(-math.pi / 2, math.pi / 2),
    w=st.floats(4, 120),
    L=st.floats(4, 60),
)
def test_span_overlap_is_a_fraction_of_the_span(u, v, ang, w, L):
    m = np.zeros((H, W), bool)
    d = np.full((H, W), 0.8, np.float32)
    rect = GraspRectangle((u, v), ang, w, L)
    empty = ObjectView(m, d, m, others=np.zeros((H, W), bool))
    full = ObjectView(m, d, m, others=np.ones((H, W), bool))
    assert rc.span_overlap(rect, empty, w, L) == 0.0
    assert rc.span_overlap(rect, full, w, L) == 1.0
    assert rc.span_overlap(rect, ObjectView(m, d, m), w, L) == 0.0


@pytest.mark.parametrize("with_background", [True, False])
def test_plates_avoid_a_taller_neighbour_segmentation_left_out(with_background):
    """max_objects=1 leaves the small tall box out: its height still keeps the plates off it."""
    box = ObjectSpec("box", (320.0, 240.0), 0.0, (0.10, 0.04, 0.03))
    tall = ObjectSpec("box", (320.0, 240.0 + 0.045 * 570 / 0.85), 0.0, (0.03, 0.03, 0.09))
    sc = make_scene([box, tall], seed=2)
    bg = sc.background if with_background else None
    p = PlannerParams(max_objects=1, split_touching=False)
    r = plan(sc.frame, sc.intrinsics, params=p, background=bg)
    assert r.n_objects == 1
    big = r.object_masks[0]
    assert np.count_nonzero(big & sc.object_masks[0]) > 0.8 * np.count_nonzero(big)
    t = sc.object_masks[1]
    viable = [g for g in r.grasps if g.viable]
    g = GripperSpec()
    for gr in viable:
        c = gr.candidate
        rect = c.rect
        d_at = float(np.median(sc.frame.depth_m[big & (sc.frame.depth_m > 0)]))
        thick = g.plate_width_m * rc.px_per_m(rect.angle_rad, d_at, sc.intrinsics)
        length = max(rect.height_px, g.plate_length_m * rc.px_per_m(rect.angle_rad + math.pi / 2, d_at, sc.intrinsics))
        on_tall = rc.plate_overlap(
            rect,
            ObjectView(big, sc.frame.depth_m, t),
            thick,
            length,
            rc.commanded_width_px(rect, d_at, sc.intrinsics, g),
        )
        assert on_tall <= rc.COLLISION_TOLERANCE, (rect, on_tall)
    # the rule did refuse some rectangle for it
    assert any(f.rule == "collision" for c in r.candidates for f in c.failures)
