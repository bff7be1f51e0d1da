"""The order of the grasps across objects (planner.ranking): viable, exposed, S(R)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.planner import ranking
from fuzzygrasp.service.planner.pipeline import plan
from fuzzygrasp.service.planner.types import (
    CameraIntrinsics,
    Candidate,
    Grasp,
    GraspRectangle,
    GripperSpec,
    RuleFailure,
)
from tests.service.planner.segment.test_split import _touching

INTR = CameraIntrinsics(fx=570.0, fy=570.0, cx=319.5, cy=239.5, width=640, height=480)


def _grasp(obj, quality, viable=True):
    fails = () if viable else (RuleFailure("collision", 0.5, 0.05, "x"),)
    c = Candidate(GraspRectangle((10.0, 10.0), 0.0, 10.0, 5.0), quality, 1, 0, obj, 0.03, fails)
    return Grasp((0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), 0.03, quality, obj, viable, c)


def test_viable_then_exposed_then_quality():
    gs = [
        _grasp(1, 0.99, viable=False),
        _grasp(2, 0.80),
        _grasp(3, 0.75),
        _grasp(2, 0.95),
        _grasp(1, float("nan"), viable=False),
        _grasp(3, 0.90),
    ]
    ranking.rank(gs, ranking.ObjectOrder(exposed=frozenset({3}), low=frozenset()))
    assert [(g.object_id, g.quality) for g in gs[:4]] == [(3, 0.90), (3, 0.75), (2, 0.95), (2, 0.80)]
    assert not gs[4].viable and gs[4].quality == 0.99
    assert math.isnan(gs[5].quality)


def test_a_low_object_comes_after_the_others_exposed_or_not():
    gs = [_grasp(1, 0.99), _grasp(2, 0.70), _grasp(3, 0.80), _grasp(1, 0.5, viable=False)]
    ranking.rank(gs, ranking.ObjectOrder(exposed=frozenset({1, 3}), low=frozenset({1})))
    assert [(g.object_id, g.quality) for g in gs] == [(3, 0.80), (2, 0.70), (1, 0.99), (1, 0.5)]


def test_without_heights_the_order_is_the_papers():
    gs = [_grasp(1, 0.8), _grasp(2, 0.9), _grasp(1, 0.7, viable=False)]
    ranking.rank(gs, None)
    assert [g.quality for g in gs] == [0.9, 0.8, 0.7]


@settings(max_examples=50, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(1, 4), st.floats(0.0, 1.0), st.booleans()),
        min_size=1,
        max_size=12,
    ),
    st.sets(st.integers(1, 4)),
    st.sets(st.integers(1, 4)),
)
def test_rank_is_a_sorted_permutation(items, exposed, low):
    gs = [_grasp(o, q, v) for o, q, v in items]
    before = sorted(id(g) for g in gs)
    ranking.rank(gs, ranking.ObjectOrder(frozenset(exposed), frozenset(low)))
    assert sorted(id(g) for g in gs) == before
    keys = [(not g.viable, g.object_id in low, g.object_id not in exposed, -g.quality) for g in gs]
    assert keys == sorted(keys)


def _masks():
    m = np.zeros((3, 60, 80), bool)
    m[0, 10:30, 10:30] = True  # low, touching the tall one
    m[1, 10:30, 30:50] = True  # tall
    m[2, 40:55, 60:75] = True  # alone, low
    return m


def test_exposed_objects_are_those_no_touching_neighbour_stands_above():
    m = _masks()
    depth = np.full((60, 80), 1.0, np.float32)
    tops = [0.02, 0.06, 0.01]
    assert ranking.exposed_objects(list(m), tops, depth, INTR, GripperSpec()) == {2, 3}
    level = [0.058, 0.06, 0.01]  # within the tolerance: both exposed
    assert ranking.exposed_objects(list(m), level, depth, INTR, GripperSpec()) == {1, 2, 3}
    unknown = [math.nan] * 3
    assert ranking.exposed_objects(list(m), unknown, depth, INTR, GripperSpec()) == {1, 2, 3}


def test_object_order_marks_low_objects():
    m = _masks()
    h = np.zeros((60, 80), np.float32)
    h[m[0]], h[m[1]], h[m[2]] = 0.02, 0.06, 0.005
    o = ranking.object_order(list(m), lambda i, mk: h[mk], np.ones((60, 80), np.float32), INTR, GripperSpec())
    assert o.low == {3} and o.exposed == {2, 3}


def test_object_tops_are_the_95th_percentile():
    m = _masks()
    h = np.zeros((60, 80), np.float32)
    h[m[1]] = np.linspace(0.0, 0.1, int(m[1].sum()))
    tops = ranking.object_tops_m(list(m), lambda i, mk: h[mk])
    assert tops[0] == 0.0 and abs(tops[1] - 0.095) < 1e-3


def test_plan_puts_the_taller_of_two_touching_boxes_first():
    sc = _touching(end_to_end=True, length_m=0.06)
    r = plan(sc.frame, sc.intrinsics, background=sc.background)
    viable = [g for g in r.grasps if g.viable]
    assert len({g.object_id for g in viable}) == 2
    tall = int(np.argmax([o.height_m for o in sc.objects]))
    first = r.object_masks[viable[0].object_id - 1]
    assert np.count_nonzero(first & sc.object_masks[tall]) > 0.7 * np.count_nonzero(first)
