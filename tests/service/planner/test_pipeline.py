"""The adaptive K loop of Sect. 4.3 on synthetic scenes with known geometry."""

import math

import numpy as np
import pytest

from fuzzygrasp.client.synthetic import ObjectSpec
from fuzzygrasp.service.planner import GripperSpec, PlannerInputError, PlannerParams, PlanResult, plan
from tests.service.planner._scenes import make_scene, scene


def _case(kind, i, **kw):
    sc = scene(kind, (320.0 + 30 * (i % 3) - 30, 240.0 + 20 * (i % 2)), 0.37 * i, 100 + i)
    return sc, plan(sc.frame, sc.intrinsics, params=PlannerParams(seed=i, **kw), mask=sc.mask)


def _angle_diff(a, b):
    return abs((a - b + math.pi / 2) % math.pi - math.pi / 2)


@pytest.mark.parametrize("i", [0, 3, 6])
def test_bar_k1_grasp_at_centre_across_the_minor_axis(i):
    sc, r = _case("bar", i)
    assert r.k_chosen == {1: 1} and r.em_iterations == {1: {1: 0}}
    g = r.best
    assert g.viable and g.candidate.k == 1
    # 400 random points of a 110 px long bar: the mean along the bar has a standard error of ~1.6 px
    assert np.hypot(*(np.asarray(g.candidate.rect.center_px) - sc.objects[0].center_px)) < 5.0
    assert _angle_diff(g.candidate.rect.angle_rad, sc.objects[0].yaw_rad + math.pi / 2) < math.radians(3)
    assert g.width_m == pytest.approx(0.03 * 2.5 * 2 / math.sqrt(12), rel=0.08)  # f * 2 * sigma of a 3 cm bar
    assert g.quality > 0.9
    assert r.message == ""


@pytest.mark.parametrize("i", [0, 1, 2])
def test_T_needs_k2_and_grasps_the_handle(i):
    """The paper's hammer (Table 1, K = 2), in the paper's width rule."""
    sc, r = _case("T", i, width_rule="eq21")
    assert r.k_chosen == {1: 2}
    k1 = [c for c in r.candidates if c.k == 1]
    assert len(k1) == 1 and [f.rule for f in k1[0].failures] == ["width"]
    k2 = [c for c in r.candidates if c.k == 2]
    assert len(k2) == 2 and sum(c.proper for c in k2) == 1
    head = next(c for c in k2 if not c.proper)
    assert "collision" in [f.rule for f in head.failures]  # the head's plate lands on the handle
    g = r.best
    yaw = sc.objects[0].yaw_rad
    # the handle's centre is 0.015 m from the T's centre away from the head (x = -0.015 in the T frame)
    d = np.asarray(g.candidate.rect.center_px) - sc.objects[0].center_px
    along = d @ [math.cos(yaw), math.sin(yaw)]
    assert along < 0
    assert _angle_diff(g.candidate.rect.angle_rad, yaw + math.pi / 2) < math.radians(4)
    assert 2 in r.em_iterations[1] and r.em_iterations[1][2] > 0


@pytest.mark.parametrize("i", [1, 2, 3])  # poses whose K = 3 fit is the paper's (half of random poses, seeds 0-29)
def test_ring_k1_too_wide_k2_fails_k3_proper(i):
    """The paper's worked example (Sect. 4.3), in the paper's width rule."""
    sc, r = _case("ring", i, width_rule="eq21")
    by_k = {k: [c for c in r.candidates if c.k == k] for k in (1, 2, 3)}
    assert [f.rule for f in by_k[1][0].failures] == ["width"]
    assert by_k[1][0].width_m > GripperSpec().max_opening_m
    assert len(by_k[2]) == 2 and not any(c.proper for c in by_k[2])
    assert r.k_chosen == {1: 3}
    assert all(c.proper for c in by_k[3])  # the paper's worked example: all three proper, similar S(R)
    qs = [c.quality for c in by_k[3]]
    assert min(qs) > 0.7 and max(qs) - min(qs) < 0.3
    # grasps: only the chosen K's candidates, viable first by S(R)
    assert {g.candidate.k for g in r.grasps} == {3}
    assert [g.quality for g in r.grasps] == sorted(qs, reverse=True)


def test_ring_k2_failures_are_reported():
    sc, r = _case("ring", 1)  # a pose whose K = 2 fails (the test above)
    k2 = [c for c in r.candidates if c.k == 2]
    for c in k2:
        assert c.failures and all(f.message for f in c.failures)
        assert "quality" in [f.rule for f in c.failures] or "collision" in [f.rule for f in c.failures]


def test_standard_em_variant_and_timings():
    sc, r = _case("ring", 0, em_variant="standard")
    assert r.k_chosen[1] in (2, 3)
    assert set(r.timings_ms) == {"segment", "fit", "rectangles", "quality", "pose", "total"}
    assert all(v >= 0 for v in r.timings_ms.values())
    assert r.timings_ms["total"] >= sum(v for k, v in r.timings_ms.items() if k != "total") * 0.999
    assert len(r.objects) == 1 and [f.k for f in r.objects[0].fits] == list(range(1, r.k_chosen[1] + 1))
    assert r.objects[0].fits[1].variant == "standard"
    assert r.objects[0].points_px.shape == (400, 2)


def test_deterministic():
    sc = scene("T")
    a = plan(sc.frame, sc.intrinsics, params=PlannerParams(seed=3), mask=sc.mask)
    b = plan(sc.frame, sc.intrinsics, params=PlannerParams(seed=3), mask=sc.mask)
    assert repr([(g.position_m, g.quaternion_xyzw, g.quality) for g in a.grasps]) == repr(
        [(g.position_m, g.quaternion_xyzw, g.quality) for g in b.grasps]
    )
    assert repr(a.candidates) == repr(b.candidates)  # (NaN qualities compare unequal; their repr does not)


def test_background_segmentation_path():
    sc = scene("T", (300.0, 250.0), 1.0, 7)
    r = plan(sc.frame, sc.intrinsics, params=PlannerParams(width_rule="eq21"), background=sc.background)
    assert r.segmentation_method == "background" and r.n_objects == 1
    assert r.k_chosen == {1: 2} and r.viable


def test_multi_object_scene_tags_object_ids():
    sc = make_scene([ObjectSpec("bar", (180.0, 150.0), 0.4), ObjectSpec("T", (430.0, 320.0), -0.8)], seed=5)
    r = plan(sc.frame, sc.intrinsics, mask=sc.mask)
    assert r.n_objects == 2
    assert set(r.k_chosen) == {1, 2}
    ids = {g.object_id for g in r.grasps if g.viable}
    assert ids == {1, 2}
    for g in r.grasps:
        m = r.object_masks[g.object_id - 1]
        u, v = (int(round(x)) for x in g.candidate.rect.center_px)
        assert m[v - 3 : v + 4, u - 3 : u + 4].any()  # each grasp sits on its own object
    viable = [g.quality for g in r.grasps if g.viable]
    assert viable == sorted(viable, reverse=True)
    assert all(g.viable for g in r.grasps[: len(viable)])


def test_nothing_viable_still_answers_with_ranked_candidates():
    sc = scene("bar")
    r = plan(
        sc.frame,
        sc.intrinsics,
        GripperSpec(max_opening_m=0.01),
        PlannerParams(k_max=3, score_all_candidates=True),
        mask=sc.mask,
    )
    assert isinstance(r, PlanResult) and not r.viable and r.k_chosen == {}
    assert r.message.startswith("no viable grasp") and "K = 1..3" in r.message
    assert len(r.candidates) == 1 + 2 + 3 and len(r.grasps) == 6
    qs = [g.quality for g in r.grasps]
    assert qs == sorted(qs, reverse=True)
    assert all(g.width_m <= 0.01 for g in r.grasps)
    assert all(any(f.rule == "width" for f in g.candidate.failures) for g in r.grasps)


def test_no_proper_k_scores_every_candidate_and_ranks_by_s_r_without_being_asked():
    """The fallback: with no proper K, the rectangles that broke a geometric rule get their S(R) after the
    loop (they were skipped in it), so the non-viable grasps come ranked by S(R), with a quality failure where
    it is not above the threshold; the scores the loop made are unchanged by it."""
    sc = scene("bar")
    g = GripperSpec(max_opening_m=0.01)
    r = plan(sc.frame, sc.intrinsics, g, PlannerParams(k_max=3), mask=sc.mask)
    assert not r.viable and r.k_chosen == {} and len(r.grasps) == 6
    qs = [gr.quality for gr in r.grasps]
    assert all(q == q for q in qs) and qs == sorted(qs, reverse=True)
    for c in r.candidates:
        assert c.quality == c.quality and c.failures[0].rule == "width"
        assert any(f.rule == "quality" for f in c.failures) == (not c.quality > 0.7)
    # with a proper K the loop's skipped scores stay NaN: test_s_r_is_skipped_... below


def test_s_r_is_skipped_for_rectangles_that_already_failed_unless_asked():
    sc, lazy = _case("T", 0, width_rule="eq21")
    _, full = _case("T", 0, score_all_candidates=True, width_rule="eq21")
    k1_lazy = next(c for c in lazy.candidates if c.k == 1)
    k1_full = next(c for c in full.candidates if c.k == 1)
    assert math.isnan(k1_lazy.quality) and [f.rule for f in k1_lazy.failures] == ["width"]
    assert k1_full.quality == k1_full.quality and k1_full.quality > 0.5
    assert lazy.k_chosen == full.k_chosen


def test_s_r_draws_have_their_own_stream_so_scoring_more_leaves_the_fits_alone():
    """Scoring every candidate (more S(R) draws) must not change any K's mixture: the draws are separate streams."""
    _, lazy = _case("ring", 1)
    _, full = _case("ring", 1, score_all_candidates=True)
    assert lazy.em_iterations == full.em_iterations
    for a, b in zip(lazy.objects, full.objects):
        assert len(a.fits) == len(b.fits) >= 3
        for fa, fb in zip(a.fits, b.fits):
            np.testing.assert_array_equal(fa.means_px, fb.means_px)
    assert [(c.k, c.component, c.rect) for c in lazy.candidates] == [
        (c.k, c.component, c.rect) for c in full.candidates
    ]


# --- rule 1 in the "contacts" reading (the default; beyond the paper) -------------------------------------


def _box_case(width_m, i, **kw):
    ob = ObjectSpec("box", (320.0 + 15 * (i % 3) - 15, 240.0 + 10 * (i % 2)), 0.5 * i - 0.7, (0.12, width_m, 0.04))
    sc = make_scene(ob, seed=20 + i)
    return sc, plan(sc.frame, sc.intrinsics, params=PlannerParams(seed=i, **kw), mask=sc.mask)


@pytest.mark.parametrize("width_m", [0.02, 0.05, 0.065, 0.075])
@pytest.mark.parametrize("i", [0, 1])
def test_boxes_the_gripper_can_open_are_grasped_across_their_short_side(width_m, i):
    sc, r = _box_case(width_m, i)
    assert r.viable
    g = r.best
    assert _angle_diff(g.candidate.rect.angle_rad, sc.objects[0].yaw_rad + math.pi / 2) < math.radians(8)
    assert width_m < g.width_m <= GripperSpec().max_opening_m  # the gripper opens past the box, within its range


@pytest.mark.parametrize("i", [0, 1])
def test_eq21_reading_refuses_a_box_wider_than_half_the_opening(i):
    """The paper's rule: 5 sigma of a 65 mm side is 94 mm > 85 mm, at every K (the issue's refusals)."""
    _, r = _box_case(0.065, i, width_rule="eq21")
    assert not r.viable and all(any(f.rule == "width" for f in c.failures) for c in r.candidates if c.k == 1)


@pytest.mark.parametrize("i", [0, 1])
def test_a_box_wider_than_the_opening_is_refused(i):
    _, r = _box_case(0.095, i)
    assert not r.viable
    k1 = next(c for c in r.candidates if c.k == 1)
    assert {f.rule for f in k1.failures} & {"width", "collision"}  # its span, or the plates at the max opening


def test_a_clearance_refuses_a_box_whose_span_plus_clearance_exceeds_the_opening():
    sc, fits = _box_case(0.07, 0)
    assert fits.viable
    refused = plan(sc.frame, sc.intrinsics, GripperSpec(clearance_m=0.01), PlannerParams(seed=0), mask=sc.mask)
    k1 = next(c for c in refused.candidates if c.k == 1)
    w = next(f for f in k1.failures if f.rule == "width")
    assert w.value > 0.07 + 0.02 - 0.003 and w.limit == 0.085  # the span (~70 mm) plus 2 x 10 mm


@pytest.mark.parametrize("i", [0, 1, 2])
def test_contacts_reading_grasps_the_T_across_its_handle_at_k1(i):
    """The T's K = 1 rectangle is wider than the gripper, but the handle between its contacts is 25 mm."""
    sc, r = _case("T", i)
    assert r.k_chosen == {1: 1}
    g = r.best
    assert g.viable and g.quality > 0.8
    assert _angle_diff(g.candidate.rect.angle_rad, sc.objects[0].yaw_rad + math.pi / 2) < math.radians(6)
    assert g.width_m > 0.025


def test_width_rule_is_validated():
    with pytest.raises(PlannerInputError) as e:
        PlannerParams(width_rule="wide")
    assert e.value.field == "params.width_rule"
