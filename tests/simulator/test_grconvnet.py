"""GR-ConvNet as a baseline planner (simulator.peers): post-processing, input, pose, the model, Cornell.

The tests that run the model skip when onnxruntime or the peers folder
(``$GRASP_PEERS_DIR``, default ``../shared/peers``) is absent; the Cornell check
also needs ``../shared/data/cornell``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.client.schema import GraspInfo, Intrinsics, RectPx
from fuzzygrasp.service.planner.pose import quaternion_to_rotation
from fuzzygrasp.service.planner.types import GraspRectangle
from fuzzygrasp.simulator.peers import grconvnet as gc
from fuzzygrasp.simulator.peers.maps import gaussian_kernel, gaussian_nearest, peak_local_max

ROOT = Path(__file__).resolve().parents[2]
CORNELL = ROOT.parent / "shared" / "data" / "cornell"
K640 = Intrinsics(585.0, 585.0, 319.5, 239.5, 640, 480)


def _model_or_skip() -> Path:
    pytest.importorskip("onnxruntime", reason="onnxruntime is not installed (the 'sim' extra)")
    try:
        return gc.model_path()
    except gc.PeerUnavailable as e:
        pytest.skip(f"no GR-ConvNet model: {e}")


@pytest.fixture(scope="module")
def net() -> gc.GRConvNet:
    return gc.GRConvNet(_model_or_skip())


def _blob(shape, center, height, sigma=4.0):
    r, c = np.mgrid[0 : shape[0], 0 : shape[1]]
    return height * np.exp(-((r - center[0]) ** 2 + (c - center[1]) ** 2) / (2 * sigma**2))


# --- the Gaussian (skimage.filters.gaussian: scipy's kernel, mode="nearest") -------------------------


def test_kernel_is_scipys():
    for sigma, radius in ((1.0, 4), (2.0, 8), (0.3, 1)):
        k = gaussian_kernel(sigma)
        assert k.shape == (2 * radius + 1,)
        assert math.isclose(k.sum(), 1.0, rel_tol=1e-12)
        assert np.allclose(k, k[::-1])
        x = np.arange(-radius, radius + 1)
        assert np.allclose(k / k[radius], np.exp(-(x**2) / (2 * sigma**2)))


def test_gaussian_matches_scipy_nearest():
    ndi = pytest.importorskip("scipy.ndimage")
    rng = np.random.default_rng(3)
    for sigma in (1.0, 2.0):
        a = rng.random((224, 224)).astype(np.float32)
        ref = ndi.gaussian_filter(a.astype(np.float64), sigma, mode="nearest", truncate=4.0)
        assert np.abs(gaussian_nearest(a, sigma) - ref).max() < 1e-12


def test_gaussian_by_hand():
    a = np.zeros((40, 40))
    a[20, 20] = 1.0
    k = gaussian_kernel(2.0)
    out = gaussian_nearest(a, 2.0)
    assert np.allclose(out[12:29, 12:29], np.outer(k, k))  # an interior impulse spreads into the kernel
    assert np.allclose(gaussian_nearest(np.full((30, 30), 0.7), 2.0), 0.7)  # edges replicated: nothing leaks
    edge = np.zeros((30, 30))
    edge[:, 0] = 1.0  # a bright first column, replicated beyond the border: the 9 taps at and left of it
    assert gaussian_nearest(edge, 2.0)[15, 0] == pytest.approx(k[:9].sum())


def test_gaussian_bad_inputs():
    with pytest.raises(ValueError, match="sigma"):
        gaussian_kernel(0.0)
    with pytest.raises(ValueError, match="image"):
        gaussian_nearest(np.zeros((3, 3, 3)), 1.0)


# --- the peaks (skimage.feature.peak_local_max, min_distance 20, threshold_abs 0.2) ------------------


def test_peaks_ranked_thresholded_and_off_the_border():
    shape = (224, 224)
    q = (
        _blob(shape, (60, 60), 0.5)
        + _blob(shape, (150, 150), 0.9)
        + _blob(shape, (100, 190), 0.6)
        + _blob(shape, (10, 110), 1.0)  # within 20 px of the border: excluded
        + _blob(shape, (180, 50), 0.15)  # below the threshold
    )
    assert peak_local_max(q, 20, 0.2).tolist() == [[150, 150], [100, 190], [60, 60]]
    assert peak_local_max(q, 20, 0.2, num_peaks=1).tolist() == [[150, 150]]
    assert peak_local_max(q, 20, 0.95).tolist() == []  # the 1.0 blob is masked by the border band


def test_peaks_spacing_is_strict_and_ties_go_row_major():
    q = np.zeros((100, 100))
    q[50, 30] = q[50, 50] = 1.0  # exactly 20 apart (Chebyshev): both kept
    assert peak_local_max(q, 20, 0.2).tolist() == [[50, 30], [50, 50]]
    q = np.zeros((100, 100))
    q[50, 31] = q[69, 50] = 1.0  # 19 apart: the later in row-major order goes
    assert peak_local_max(q, 20, 0.2).tolist() == [[50, 31]]
    q = np.zeros((100, 100))
    q[40:45, 40:45] = 0.5  # a plateau: its first pixel
    assert peak_local_max(q, 20, 0.2).tolist() == [[40, 40]]
    assert peak_local_max(np.full((60, 60), 0.9), 20, 0.2).shape == (0, 2)  # a constant map has no peak


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(3, 12), st.floats(0.0, 0.8))
def test_peaks_properties(seed, d, thr):
    rng = np.random.default_rng(seed)
    q = gaussian_nearest(rng.random((80, 90)), 2.0)
    q = np.round(q, 2)  # plateaus and ties
    pk = peak_local_max(q, d, thr)
    vals = [q[r, c] for r, c in pk]
    assert vals == sorted(vals, reverse=True)
    for r, c in pk:
        assert d <= r < 80 - d and d <= c < 90 - d
        assert q[r, c] > thr
        assert q[r, c] == q[max(r - d, 0) : r + d + 1, max(c - d, 0) : c + d + 1].max()
    for i in range(len(pk)):
        for j in range(i):
            assert np.abs(pk[i] - pk[j]).max() >= d
    # completeness: every other local maximum above the threshold lies within d of a kept, no weaker peak
    win = cv2.dilate(q, np.ones((2 * d + 1, 2 * d + 1), np.uint8), borderType=cv2.BORDER_REPLICATE)
    cand = (q == win) & (q > thr)
    cand[:d] = cand[-d:] = False
    cand[:, :d] = cand[:, -d:] = False
    if (q == win).all():
        cand[:] = False
    kept = {tuple(p) for p in pk.tolist()}
    for r, c in zip(*np.nonzero(cand), strict=True):
        if (r, c) not in kept:
            assert any(max(abs(r - a), abs(c - b)) < d and q[a, b] >= q[r, c] for a, b in kept)


# --- the network's input: CameraData's centre crop and normalisation ---------------------------------


def test_network_input_by_hand():
    rng = np.random.default_rng(0)
    H, W = 480, 640
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 0.9, (H, W)).astype(np.float32)
    depth[200, 300] = np.nan  # missing: a camera's 0
    depth[130:140, 210:215] = 5.0  # far: clipped to +1
    x, top, left = gc.network_input(rgb, depth)
    assert (top, left) == (128, 208)
    assert x.shape == (1, 4, 224, 224) and x.dtype == np.float32
    d = depth[128:352, 208:432].astype(np.float64)
    d[np.isnan(d)] = 0.0
    want_d = np.clip(d - d.mean(), -1.0, 1.0)
    c = rgb[128:352, 208:432].astype(np.float64) / 255.0
    want_c = c - c.mean()  # one mean over all three channels
    assert np.abs(x[0, 0] - want_d).max() < 1e-5
    assert x[0, 0, 2, 2] == 1.0 and x[0, 0, 72, 92] < -0.2  # clipped far pixel; the missing one sits far below
    for ch in range(3):
        assert np.abs(x[0, 1 + ch] - want_c[:, :, ch]).max() < 1e-6


def test_network_input_channel_order_and_odd_sizes():
    rgb = np.zeros((481, 641, 3), np.uint8)
    rgb[..., 0] = 255  # pure red
    x, top, left = gc.network_input(rgb, np.ones((481, 641), np.float32))
    assert (top, left) == (128, 208)
    assert np.allclose(x[0, 0], 0.0)  # a flat depth minus its mean
    assert np.allclose(x[0, 1], 2 / 3) and np.allclose(x[0, 2], -1 / 3) and np.allclose(x[0, 3], -1 / 3)


@pytest.mark.parametrize(
    ("rgb", "depth", "field"),
    [
        (np.zeros((480, 640, 3), np.float32), np.zeros((480, 640), np.float32), "rgb"),
        (np.zeros((480, 640), np.uint8), np.zeros((480, 640), np.float32), "rgb"),
        (np.zeros((480, 640, 3), np.uint8), np.zeros((480, 630), np.float32), "depth_m"),
        (np.zeros((480, 640, 3), np.uint8), np.zeros((480, 640), np.uint16), "depth_m"),
        (np.zeros((200, 640, 3), np.uint8), np.zeros((200, 640), np.float32), "rgb"),
    ],
)
def test_network_input_bad_inputs(rgb, depth, field):
    with pytest.raises(gc.PeerInputError) as e:
        gc.network_input(rgb, depth)
    assert e.value.field == field


# --- post-processing and the rectangle ---------------------------------------------------------------


def test_post_process_angle_and_width():
    shape = (1, 1, 224, 224)
    pos = np.zeros(shape, np.float32)
    pos[0, 0, 100, 120] = 1.0
    theta = 0.4
    maps = gc.post_process(
        pos, np.full(shape, math.cos(2 * theta)), np.full(shape, math.sin(2 * theta)), np.full(shape, 0.2)
    )
    assert np.allclose(maps.angle_rad, theta) and np.allclose(maps.width_px, 30.0)
    assert maps.q[100, 120] == pytest.approx(gaussian_kernel(2.0)[8] ** 2)
    with pytest.raises(gc.PeerInputError) as e:
        gc.post_process(pos, pos[..., :10], pos, pos)
    assert e.value.field == "maps"


def test_peak_rect_is_the_repositorys_grasp_rectangle():
    """Our rectangle has the corners of GR-ConvNet's own ``Grasp.as_gr`` (rows, cols), shifted by the crop."""
    for angle, length in ((0.3, 60.0), (-1.2, 40.0), (1.5, 25.0)):
        peak = gc.PeerPeak(row=90, col=120, q=0.9, angle_rad=angle, width_px=length)
        rect = gc.peak_rect(peak, top=128, left=208)
        assert rect.center_px == (328.0, 218.0) and rect.width_px == length and rect.height_px == length / 2
        # Grasp.as_gr (utils/dataset_processing/grasp.py), width = length / 2, in (row, col)
        xo, yo, w = math.cos(angle), math.sin(angle), length / 2
        y1, x1 = 90 + length / 2 * yo, 120 - length / 2 * xo
        y2, x2 = 90 - length / 2 * yo, 120 + length / 2 * xo
        theirs = np.array(
            [
                [y1 - w / 2 * xo, x1 - w / 2 * yo],
                [y2 - w / 2 * xo, x2 - w / 2 * yo],
                [y2 + w / 2 * xo, x2 + w / 2 * yo],
                [y1 + w / 2 * xo, x1 + w / 2 * yo],
            ]
        )[:, ::-1] + [208, 128]  # to (u, v) in the full frame
        ours = GraspRectangle(rect.center_px, rect.angle_rad, rect.width_px, rect.height_px).corners_px()
        assert np.allclose(theirs[1] - theirs[0], ours[1] - ours[0])  # the opening edge, same direction
        assert np.allclose(sorted(map(tuple, np.round(theirs, 9))), sorted(map(tuple, np.round(ours, 9))))


# --- the 7-D grasp: the peer's own top-down rule ------------------------------------------------------


def _rot(rx, ry, rz):
    def axis(i, a):
        c, s = math.cos(a), math.sin(a)
        j, k = [(1, 2), (2, 0), (0, 1)][i]
        R = np.eye(3)
        R[j, j], R[j, k], R[k, j], R[k, k] = c, -s, s, c
        return R

    return axis(2, rz) @ axis(1, ry) @ axis(0, rx)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(30, 610),
    st.floats(30, 450),
    st.floats(-math.pi / 2, math.pi / 2),
    st.floats(5, 120),
    st.floats(0.3, 1.5),
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
    st.floats(-math.pi, math.pi),
)
def test_grasp_pose_properties(u, v, angle, width_px, d, rx, ry, rz):
    K = Intrinsics(585.0, 560.0, 319.5, 239.5, 640, 480)
    u, v = float(round(u)), float(round(v))
    depth = np.full((480, 640), d, np.float32)
    T = np.eye(4)
    T[:3, :3] = _rot(math.pi + rx, ry, rz)  # a camera looking roughly down the base's -z
    T[:3, 3] = (0.3, -0.1, 1.0)
    rect = RectPx(center_px=(u, v), angle_rad=angle, width_px=width_px, height_px=width_px / 2)
    g = gc.grasp_from_rect(rect, 0.7, depth, K, T)
    assert isinstance(g, GraspInfo) and g.frame_id == "camera_optical" and g.viable and g.rect == rect
    p = np.array(g.position_m)
    dz = float(depth[int(v), int(u)])
    assert p[2] == pytest.approx(dz)
    assert K.fx * p[0] / p[2] + K.cx == pytest.approx(u, abs=1e-9)
    assert K.fy * p[1] / p[2] + K.cy == pytest.approx(v, abs=1e-9)
    R = quaternion_to_rotation(g.quaternion_xyzw)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(T[:3, :3] @ R[:, 2], [0.0, 0.0, -1.0], atol=1e-9)  # straight down, as the robot believes
    opening = np.array([math.cos(angle) / K.fx, math.sin(angle) / K.fy, 0.0])
    assert abs(np.linalg.det(np.column_stack([R[:, 0], R[:, 2], opening / np.linalg.norm(opening)]))) < 1e-9
    assert R[:, 0] @ opening > 0
    assert g.width_m == pytest.approx(dz * width_px * np.linalg.norm(opening))


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 0.08), st.floats(-0.5, 0.5), st.floats(-math.pi, math.pi))
def test_tip_depth_moves_the_grasp_along_its_approach_only(tip_depth_m, rx, rz):
    depth = np.full((480, 640), 0.7, np.float32)
    T = np.eye(4)
    T[:3, :3] = _rot(math.pi + rx, 0.0, rz)
    rect = RectPx(center_px=(350.0, 200.0), angle_rad=0.4, width_px=50.0, height_px=25.0)
    g0 = gc.grasp_from_rect(rect, 0.6, depth, K640, T)
    g = gc.grasp_from_rect(rect, 0.6, depth, K640, T, tip_depth_m=tip_depth_m)
    assert g0 is not None and g is not None
    z = quaternion_to_rotation(g.quaternion_xyzw)[:, 2]
    np.testing.assert_allclose(np.subtract(g.position_m, g0.position_m), tip_depth_m * z, atol=1e-12)
    assert g.quaternion_xyzw == g0.quaternion_xyzw and g.width_m == g0.width_m


@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf")])
def test_a_bad_tip_depth_is_refused_naming_the_field(bad):
    rect = RectPx(center_px=(350.0, 200.0), angle_rad=0.0, width_px=50.0, height_px=25.0)
    with pytest.raises(gc.PeerInputError) as e:
        gc.grasp_from_rect(rect, 0.6, np.full((480, 640), 0.7, np.float32), K640, tip_depth_m=bad)
    assert e.value.field == "tip_depth_m"


def test_grasp_pose_without_calibration_follows_the_optical_axis_and_caps_the_opening():
    depth = np.full((480, 640), 0.6, np.float32)
    rect = RectPx(center_px=(400.0, 300.0), angle_rad=0.0, width_px=117.0, height_px=58.5)
    g = gc.grasp_from_rect(rect, 0.5, depth, K640)
    assert g is not None
    R = quaternion_to_rotation(g.quaternion_xyzw)
    assert np.allclose(R, np.eye(3), atol=1e-12)  # opening along +x, plates along +y, approach +z
    assert g.width_m == pytest.approx(0.6 * 117.0 / 585.0)  # 12 cm
    assert gc.grasp_from_rect(rect, 0.5, depth, K640, max_opening_m=0.085).width_m == 0.085


def test_grasp_pose_without_depth_and_bad_inputs():
    depth = np.full((480, 640), 0.6, np.float32)
    depth[300, 400] = 0.0
    rect = RectPx(center_px=(400.0, 300.0), angle_rad=0.0, width_px=40.0, height_px=20.0)
    assert gc.grasp_from_rect(rect, 0.5, depth, K640) is None  # as grasp_generator.py: no depth, no grasp
    out = RectPx(center_px=(700.0, 300.0), angle_rad=0.0, width_px=40.0, height_px=20.0)
    with pytest.raises(gc.PeerInputError) as e:
        gc.grasp_from_rect(out, 0.5, depth, K640)
    assert e.value.field == "rect"
    for T in (np.eye(3), np.diag([1.0, 1.0, -1.0, 1.0]), np.full((4, 4), np.nan)):
        with pytest.raises(gc.PeerInputError) as e:
            gc.grasp_from_rect(rect, 0.5, np.full((480, 640), 0.6), K640, T)
        assert e.value.field == "T_base_camera_est"


def test_peers_dir_setting(monkeypatch, tmp_path):
    monkeypatch.delenv(gc.PEERS_DIR_ENV, raising=False)
    assert gc.default_peers_dir() == ROOT.parent / "shared" / "peers"
    monkeypatch.setenv(gc.PEERS_DIR_ENV, str(tmp_path))
    assert gc.default_peers_dir() == tmp_path
    with pytest.raises(gc.PeerUnavailable, match=gc.PEERS_DIR_ENV):
        gc.model_path()
    with pytest.raises(gc.PeerUnavailable, match=gc.PEERS_DIR_ENV):
        gc.plan(np.zeros((480, 640, 3), np.uint8), np.zeros((480, 640), np.float32), K640)


# --- the model -----------------------------------------------------------------------------------------


def _box_scene():
    H, W = 480, 640
    depth = np.full((H, W), 0.65, np.float32)
    rgb = np.full((H, W, 3), 200, np.uint8)
    depth[225:255, 290:350] = 0.61  # a 4 cm tall box, 60 x 30 px
    rgb[225:255, 290:350] = (200, 30, 30)
    return rgb, depth


def test_model_on_a_synthetic_frame(net):
    rgb, depth = _box_scene()
    x, top, left = gc.network_input(rgb, depth)
    out = net.forward(x)
    assert set(out) == {"pos", "cos", "sin", "width"}
    assert all(a.shape == (1, 1, 224, 224) and np.isfinite(a).all() for a in out.values())
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
    grasps = net.plan(rgb, depth, K640, T, max_opening_m=0.085)
    assert 1 <= len(grasps) <= gc.DEFAULT_MAX_GRASPS
    qs = [g.quality for g in grasps]
    assert qs == sorted(qs, reverse=True) and qs[-1] > gc.Q_THRESHOLD
    for g in grasps:
        u, v = g.rect.center_px
        assert top + 20 <= v < top + 204 and left + 20 <= u < left + 204  # inside the crop, off its border band
        assert np.isfinite(g.position_m).all() and 0 < g.width_m <= 0.085
    best = grasps[0]
    u, v = best.rect.center_px
    assert 290 <= u < 350 and 225 <= v < 255  # on the box
    assert abs(math.sin(best.rect.angle_rad)) > abs(math.cos(best.rect.angle_rad))  # across its short side
    assert best.position_m[2] == pytest.approx(0.61)
    assert set(net.last_timings_ms) == {"preprocess", "forward", "postprocess", "plan"}
    with pytest.raises(gc.PeerInputError) as e:
        net.plan(rgb, depth, Intrinsics(585.0, 585.0, 319.5, 239.5, 320, 240))
    assert e.value.field == "intrinsics"
    with pytest.raises(gc.PeerInputError) as e:
        net.forward(x.astype(np.float64))
    assert e.value.field == "x"


def test_module_plan_uses_the_setting(monkeypatch):
    model = _model_or_skip()
    monkeypatch.setenv(gc.PEERS_DIR_ENV, str(model.parent))
    rgb, depth = _box_scene()
    a = gc.plan(rgb, depth, K640)
    b = gc.GRConvNet(model).plan(rgb, depth, K640)
    assert a and a == b  # the same model, deterministic on one thread


def test_timing_tool(capsys):
    _model_or_skip()
    from fuzzygrasp.simulator.peers.__main__ import main

    assert main(["--repeat", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["threads"] == 1 and out["runs"] == 2
    assert 0 < out["forward_ms_p50"] <= out["plan_ms_p50"]


def test_cornell_centre_crop_matches_the_peers_readme(net):
    """The peer README's figure: top grasp, centre crop, rectangle metric, 38/50 on ../shared/data/cornell."""
    if not CORNELL.is_dir():
        pytest.skip(f"{CORNELL} is absent (the shared Cornell sample)")
    from fuzzygrasp.service.tools.datasets import iter_cornell, rect_correct

    correct = n = 0
    for s in iter_cornell(CORNELL):
        # the network sees the dataset's own depth (range along the ray, as it was trained on), not z
        rng = cv2.imread(str(CORNELL / f"{s.name}d.tiff"), cv2.IMREAD_UNCHANGED)
        top = net.detect(s.frame.rgb, rng, max_grasps=1)
        n += 1
        if top:
            r = top[0][0]
            c = GraspRectangle(r.center_px, r.angle_rad, r.width_px, r.height_px).corners_px()
            correct += bool(rect_correct(c, s.gt_corners)[0])
    print(f"GR-ConvNet, Cornell centre crop: {correct}/{n} = {correct / n:.0%}")
    assert n == 50
    assert correct >= 38, f"{correct}/{n}: below the peer README's 38/50"


def test_the_trial_planner_runs_the_peer_on_the_trial_frame(net, monkeypatch):
    """``--planner grconvnet``: the peer's own grasps, tips PEER_TIP_DEPTH_M down, as trial candidates."""
    from fuzzygrasp.simulator.peers.planner import PEER_TIP_DEPTH_M, plan_grconvnet
    from fuzzygrasp.simulator.trial import CLIENT_SIDE_PLANNERS, PLANNERS, PlanRequest
    from fuzzygrasp.simulator.world import MAX_OPENING_M

    monkeypatch.setenv(gc.PEERS_DIR_ENV, str(net.model_path.parent))
    assert "grconvnet" in PLANNERS and "grconvnet" in CLIENT_SIDE_PLANNERS
    rgb, depth = _box_scene()
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    req = PlanRequest(rgb, depth, rgb, depth, K640, np.random.default_rng(0), T_base_camera_est=T)
    out = plan_grconvnet(req)
    want = net.plan(rgb, depth, K640, T, max_opening_m=MAX_OPENING_M, tip_depth_m=PEER_TIP_DEPTH_M)
    assert out.candidates and len(out.candidates) == len(want)
    for c, g in zip(out.candidates, want, strict=True):
        assert c.source == "grconvnet" and c.quality == g.quality and c.center_px == g.rect.center_px
        assert c.grasp.position_m == g.position_m and c.grasp.width_m == g.width_m
    assert out.candidates[0].grasp.position_m[2] == pytest.approx(0.61 + PEER_TIP_DEPTH_M)
    assert out.plan_ms is not None and out.plan_ms > 0


@pytest.mark.slow
def test_grasp_sim_trials_with_the_peer_needs_no_service(net, monkeypatch, tmp_path, box_xml):
    import shutil

    from fuzzygrasp.simulator.__main__ import main

    monkeypatch.setenv(gc.PEERS_DIR_ENV, str(net.model_path.parent))
    objs = tmp_path / "objs"
    objs.mkdir()
    shutil.copy(box_xml, objs / "box.xml")
    out = tmp_path / "o.json"
    assert (
        main(
            ["trials", "--objects", str(objs), "--trials", "2", "--planner", "grconvnet", "--json", str(out), "--quiet"]
        )
        == 0
    )
    data = json.loads(out.read_text())
    assert data["per_object"]["box"]["trials"] == 2 and data["config"]["execution"] == "service_pose"
    log = data["trial_log"]
    assert all(e["planner"] == "grconvnet" and e["reason"] != "service_error" for e in log), log
