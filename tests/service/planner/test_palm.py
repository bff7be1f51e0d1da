"""The palm against the raised surfaces around an object (planner.obstacles.palm_*, the pipeline's palm rule)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.client.synthetic import ObjectSpec
from fuzzygrasp.service.planner import GripperSpec, PlannerInputError
from fuzzygrasp.service.planner import obstacles as ob
from fuzzygrasp.service.planner.pipeline import plan
from fuzzygrasp.service.planner.pose import quaternion_to_rotation
from tests.service.planner._scenes import make_scene

F_PX = 570.0
Z_M = 0.85  # the synthetic table's depth at the image centre


def _frame_about(up: np.ndarray, yaw: float) -> np.ndarray:
    """A grasp rotation (columns: opening, along the plates, approach = -up) turned ``yaw`` about the approach."""
    z = -up / np.linalg.norm(up)
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x0 = a - (a @ z) * z
    x0 /= np.linalg.norm(x0)
    y0 = np.cross(z, x0)
    x = math.cos(yaw) * x0 + math.sin(yaw) * y0
    return np.stack([x, np.cross(z, x), z], axis=1)


def _patch(centre: np.ndarray, R: np.ndarray, s: float, t: float, height: float, up, d_sup, side=0.004, n=5):
    """Obstacle points: an n x n patch ``side`` metres across, centred (s, t) from ``centre`` in the grasp's
    plane, ``height`` above the support."""
    g = (np.arange(n) - (n - 1) / 2) * (side / n)
    ss, tt = np.meshgrid(g + s, g + t)
    base = centre - (centre @ up + d_sup) * up  # the centre's foot on the support
    pts = base + ss.reshape(-1, 1) * R[:, 0] + tt.reshape(-1, 1) * R[:, 1] + height * up
    area = np.full(len(pts), (side / n) ** 2)
    return ob.PalmObstacles(pts, pts @ up + d_sup, area, up, d_sup)


@settings(max_examples=80, deadline=None)
@given(
    tilt=st.floats(0.0, 0.9),
    yaw=st.floats(-math.pi, math.pi),
    s=st.floats(-0.08, 0.08),
    t=st.floats(-0.06, 0.06),
    tip_h=st.floats(-0.01, 0.06),
    above=st.floats(-0.03, 0.03),
)
def test_palm_overlap_counts_only_what_is_under_the_palm_and_above_it(tilt, yaw, s, t, tip_h, above):
    g = GripperSpec()
    up = np.array([0.0, -math.sin(tilt), -math.cos(tilt)])  # toward the camera
    d_sup = 0.8
    R = _frame_about(up, yaw)
    foot = np.array([0.01, 0.02, 0.0])
    foot = foot - (foot @ up + d_sup) * up  # on the support
    tips = foot + tip_h * up
    floor = max(tip_h, 0.0) + g.palm_reach_m
    obs = _patch(tips, R, s, t, floor + above, up, d_sup)
    frac, hb = ob.palm_overlap(tips[None], R[None], obs, g)
    assert hb[0] == pytest.approx(floor)
    inside = abs(s) < 0.5 * g.palm_width_m - 0.003 and abs(t) < 0.5 * g.palm_length_m - 0.003
    outside = abs(s) > 0.5 * g.palm_width_m + 0.003 or abs(t) > 0.5 * g.palm_length_m + 0.003
    if above > 1e-6 and inside:
        assert frac[0] == pytest.approx((0.004**2) / (g.palm_width_m * g.palm_length_m), rel=1e-6)
    if above < -1e-6 or outside:
        assert frac[0] == 0.0


def test_palm_failures_name_the_height_and_share():
    g = GripperSpec()
    up, d_sup = np.array([0.0, 0.0, -1.0]), 0.8
    R = _frame_about(up, 0.3)
    tips = np.array([0.0, 0.0, 0.8 - 0.02])  # tips 2 cm above the support
    big = _patch(tips, R, 0.0, 0.02, 0.10, up, d_sup, side=0.02, n=20)  # 4 cm^2 of a 10 cm tall neighbour
    (fail,) = ob.palm_failures(tips[None], R[None], big, g)
    assert fail is not None and fail.rule == "collision" and "palm" in fail.message
    assert fail.value == pytest.approx(0.0004 / (g.palm_width_m * g.palm_length_m))
    assert "74 mm" in fail.message  # 20 mm tips + 53.9 mm
    small = _patch(tips, R, 0.0, 0.02, 0.10, up, d_sup, side=0.004, n=4)  # under the tolerance
    assert ob.palm_failures(tips[None], R[None], small, g) == [None]
    assert ob.palm_failures(tips[None], R[None], big, GripperSpec(finger_length_m=0.09)) == [None]  # palm above it


def test_palm_reach_is_at_least_the_finger_depth():
    assert GripperSpec().palm_reach_m == pytest.approx(0.0539)
    assert GripperSpec(finger_depth_m=0.127).palm_reach_m == pytest.approx(0.127)  # fingers that long
    assert not GripperSpec(palm_width_m=0.0).has_palm and GripperSpec().has_palm


@pytest.mark.parametrize(
    "field,value",
    [("finger_length_m", 0.0), ("finger_length_m", float("nan")), ("palm_width_m", -0.01), ("palm_length_m", 3.0)],
)
def test_bad_palm_values_are_refused_by_field(field, value):
    with pytest.raises(PlannerInputError) as ei:
        GripperSpec(**{field: value})
    assert ei.value.field == f"gripper.{field}"


def _cube_beside(neighbour_height_m: float, gap_m: float = 0.005):
    """A 3 cm cube 2 cm high, and a 3 cm square neighbour ``gap_m`` from it along u."""
    cube = ObjectSpec("box", (320.0, 240.0), 0.0, (0.03, 0.03, 0.02))
    other = ObjectSpec("box", (320.0 + (0.03 + gap_m) * F_PX / Z_M, 240.0), 0.0, (0.03, 0.03, neighbour_height_m))
    return make_scene([cube, other], seed=2)


def _true_palm_obstacles(sc, i: int) -> ob.PalmObstacles:
    """What the palm could meet around object ``i``, from the scene's true table plane and noiseless masks."""
    a, b, c, d = sc.table_plane
    k = sc.intrinsics
    depth = sc.frame.depth_m
    vv, uu = np.mgrid[0 : k.height, 0 : k.width]
    n = math.sqrt(a * a + b * b + c * c)
    sign = -1.0 if c > 0 else 1.0  # normal toward the camera
    h = sign * (a * (uu - k.cx) / k.fx + b * (vv - k.cy) / k.fy + c) * depth / n + sign * d / n
    h = np.where(depth > 0, h, np.nan).astype(np.float32)
    m = sc.object_masks[i]
    ys, xs = np.nonzero(m)
    box = (int(ys.min()), int(ys.max()) + 1, int(xs.min()), int(xs.max()) + 1)
    obs = ob.palm_obstacles(m, lambda bx: h[bx[0] : bx[1], bx[2] : bx[3]], depth, box, k, GripperSpec(), sc.table_plane)
    assert obs is not None
    return obs


def _grasps_on(result, true_mask):
    out = []
    for g in result.grasps:
        m = result.object_masks[g.object_id - 1]
        if np.count_nonzero(m & true_mask) > 0.5 * np.count_nonzero(m):
            out.append(g)
    return out


@pytest.mark.parametrize("with_background", [True, False])
def test_no_grasp_puts_the_palm_on_a_taller_neighbour(with_background):
    """Beside a 9 cm box the cube's only clear closing line (across the gap) puts the 100 x 66 mm palm,
    54 mm above the support, onto the box: refused; without a palm the same grasp is viable."""
    sc = _cube_beside(0.09)
    bg = sc.background if with_background else None
    no_palm = plan(sc.frame, sc.intrinsics, gripper=GripperSpec(palm_width_m=0.0), background=bg)
    was = [g for g in _grasps_on(no_palm, sc.object_masks[0]) if g.viable]
    assert was
    # those grasps, as posed, put the palm on the box (the scene's own masks and table)
    obs = _true_palm_obstacles(sc, 0)
    frac, _ = ob.palm_overlap(
        np.array([g.position_m for g in was]),
        np.array([quaternion_to_rotation(g.quaternion_xyzw) for g in was]),
        obs,
        GripperSpec(),
    )
    assert (frac > ob.PALM_TOLERANCE).all()
    r = plan(sc.frame, sc.intrinsics, background=bg)
    on_cube = _grasps_on(r, sc.object_masks[0])
    assert on_cube and not any(g.viable for g in on_cube)
    # the box's own grasps are untouched: nothing around it stands above its palm
    tall = [(g.position_m, g.viable) for g in _grasps_on(r, sc.object_masks[1])]
    assert tall and tall == [(g.position_m, g.viable) for g in _grasps_on(no_palm, sc.object_masks[1])]


@pytest.mark.parametrize("with_background", [True, False])
def test_the_palm_passes_over_a_neighbour_lower_than_it(with_background):
    """A 5 cm neighbour stays under the palm (54 mm above the support when the tips reach it)."""
    sc = _cube_beside(0.05)
    bg = sc.background if with_background else None
    r = plan(sc.frame, sc.intrinsics, background=bg)
    on_cube = _grasps_on(r, sc.object_masks[0])
    assert any(g.viable for g in on_cube)
    assert not any("palm" in f.message for g in r.grasps for f in g.candidate.failures)


def test_a_lone_object_has_no_palm_obstacles():
    sc = make_scene([ObjectSpec("box", (320.0, 240.0), 0.0, (0.03, 0.03, 0.02))], seed=2)
    for bg in (sc.background, None):
        with_palm = plan(sc.frame, sc.intrinsics, background=bg)
        without = plan(sc.frame, sc.intrinsics, gripper=GripperSpec(palm_width_m=0.0), background=bg)
        assert [g.position_m for g in with_palm.grasps] == [g.position_m for g in without.grasps]
        assert [g.viable for g in with_palm.grasps] == [g.viable for g in without.grasps]
