"""The background path's speed-only shortcuts give the same numbers as the plain computations."""

import dataclasses

import cv2
import numpy as np
import pytest

from fuzzygrasp.service.planner import PlannerParams, RGBDFrame, plan
from fuzzygrasp.service.planner import segment as sg
from fuzzygrasp.service.planner.objectview import ObjectView, flat_in_box
from fuzzygrasp.service.planner.synthetic import ObjectSpec, make_scene


def _plain_labels(frame, bg, params):
    """Eq. 3 mask -> full-grid components -> labels by the original route (cv2.resize of the whole label image)."""
    m = sg._background_mask(frame, bg, params, 2)
    n, lab, stats = sg._cc(m)
    return sg._from_stats(n, lab, stats, 2, params.min_object_px, params.max_objects, "background", None, "", None,
                          (frame.height, frame.width))


@pytest.mark.parametrize("objects", [
    "ring",
    (ObjectSpec("bar", (200, 200), 0.3), ObjectSpec("ring", (420, 260), 0.0)),
    (ObjectSpec("T", (300, 200), 1.0), ObjectSpec("bar", (330, 330), 0.2), ObjectSpec("bar", (12, 240), 1.57)),
])
def test_lazy_labels_and_box_masks_equal_the_full_frame_route(objects):
    sc = make_scene(objects, seed=5)
    p = PlannerParams()
    seg = sg.segment(sc.frame, sc.intrinsics, p, background=sc.background)
    ref = _plain_labels(sc.frame, sc.background, p)
    assert seg.n_objects == ref.n_objects >= 1
    for a, b in zip(seg.object_masks, ref.object_masks):
        assert a.dtype == bool and a.shape == b.shape and np.array_equal(a, b)
    assert seg.__dict__.get("_labels") is None  # not built until read
    assert seg.labels.dtype == np.int32 and np.array_equal(seg.labels, ref.labels)
    for m, (y0, y1, x0, x1) in zip(seg.object_masks, seg.object_boxes):
        ys, xs = np.nonzero(m)
        assert (y0, y1, x0, x1) == (ys.min(), ys.max() + 1, xs.min(), xs.max() + 1)  # exact extents
        assert np.array_equal(flat_in_box(m, (y0, y1, x0, x1)), np.flatnonzero(m))
        assert np.array_equal(ObjectView(m, sc.frame.depth_m, box=(y0, y1, x0, x1)).flat, np.flatnonzero(m))


def test_empty_background_difference_has_no_objects_and_says_why():
    sc = make_scene("bar", seed=2)
    seg = sg.segment(sc.background, sc.intrinsics, PlannerParams(), background=sc.background)
    assert seg.n_objects == 0 and "nothing differs" in seg.message
    assert seg.labels.shape == (480, 640) and not seg.labels.any()
    assert seg.support is not None and seg.support_plane is not None


def test_components_on_the_even_aligned_box_equal_the_whole_grid():
    rng = np.random.default_rng(0)
    for _ in range(100):
        m = np.zeros((240, 320), np.uint8)
        for _ in range(int(rng.integers(1, 10))):
            cv2.circle(m, (int(rng.integers(0, 320)), int(rng.integers(0, 240))), int(rng.integers(1, 15)), 255, -1)
        m[rng.random(m.shape) < 0.01] = 255
        n, lab, st = sg._cc(m)
        x, y, w, h = cv2.boundingRect(m)
        x0, y0 = x & ~1, y & ~1
        n2, lab2, st2 = sg._cc(m[y0:y + h + 1, x0:x + w + 1])
        full = np.zeros_like(lab)
        full[y0:y0 + lab2.shape[0], x0:x0 + lab2.shape[1]] = lab2
        st2 = st2.copy()
        st2[1:, 0] += x0
        st2[1:, 1] += y0
        assert n == n2 and np.array_equal(full, lab) and np.array_equal(st[1:], st2[1:])


def _roi_as_grid(hit, shape):
    out = np.zeros(shape, np.uint8)
    if hit is not None:
        m, (oy, ox) = hit
        out[oy:oy + m.shape[0], ox:ox + m.shape[1]] = m
    return out


def test_screened_crop_equals_the_whole_grid_mask_on_clustered_patches():
    """Clusters of 1-9 px patches (many too small to survive the opening, some at the image's edges and corners)
    around a random point: the crop route gives the whole grid's mask bit for bit."""
    rng = np.random.default_rng(2)
    p = PlannerParams()
    bg = make_scene("bar", seed=0).background
    nonempty = 0
    for _ in range(400):
        rgb = bg.rgb.copy()
        cy, cx = int(rng.integers(0, 480)), int(rng.integers(0, 640))
        for _ in range(int(rng.integers(1, 12))):
            y = min(max(cy + int(rng.integers(-40, 41)), 0), 479)
            x = min(max(cx + int(rng.integers(-40, 41)), 0), 639)
            hh, ww = int(rng.integers(1, 10)), int(rng.integers(1, 10))
            rgb[y:y + hh, x:x + ww] = 255 - rgb[y:y + hh, x:x + ww]
        fr = RGBDFrame(rgb, bg.depth_m)
        full = sg._background_mask(fr, bg, p, 2)
        nonempty += bool(full.any())
        assert np.array_equal(_roi_as_grid(sg._background_mask_roi(fr, bg, p, 2), full.shape), full)
    assert nonempty > 200


def test_screened_crop_equals_the_whole_grid_mask_on_noisy_scenes_and_is_small():
    rng = np.random.default_rng(3)
    p = PlannerParams()
    for i in range(30):
        objs = [ObjectSpec(("bar", "T", "ring")[int(rng.integers(3))], (float(rng.uniform(-20, 660)),
                           float(rng.uniform(-20, 500))), float(rng.uniform(0, 3.14))) for _ in range(1 + i % 3)]
        sc = make_scene(objs, seed=i)
        rgb = sc.frame.rgb.copy()
        k = 150
        rgb[rng.integers(0, 480, k), rng.integers(0, 640, k)] = rng.integers(0, 256, (k, 3))  # salt noise
        fr = RGBDFrame(rgb, sc.frame.depth_m)
        full = sg._background_mask(fr, sc.background, p, 2)
        assert np.array_equal(_roi_as_grid(sg._background_mask_roi(fr, sc.background, p, 2), full.shape), full)
    sc = make_scene("ring", seed=100)
    m, _ = sg._background_mask_roi(sc.frame, sc.background, p, 2)
    assert m.size < 0.15 * 240 * 320  # the sensor noise does not spread the crop over the frame


def test_frames_not_a_multiple_of_four_take_the_whole_grid_and_still_plan():
    sc = make_scene("T", seed=3)
    fr = RGBDFrame(np.ascontiguousarray(sc.frame.rgb[:478, :638]), np.ascontiguousarray(sc.frame.depth_m[:478, :638]))
    bg = RGBDFrame(np.ascontiguousarray(sc.background.rgb[:478, :638]),
                   np.ascontiguousarray(sc.background.depth_m[:478, :638]))
    intr = dataclasses.replace(sc.intrinsics, width=638, height=478)
    seg = sg.segment(fr, intr, PlannerParams(), background=bg)
    ref = _plain_labels(fr, bg, PlannerParams())
    assert seg.n_objects == ref.n_objects == 1 and np.array_equal(seg.object_masks[0], ref.object_masks[0])
    assert plan(fr, intr, background=bg).k_chosen == {1: 2}


def _plain_table_plane(z, intr):
    """fit_table_plane as first written (np.median, np.cross, a fresh generator per call)."""
    h, w = z.shape
    step = max(1, int(round(np.sqrt(h * w / sg._TABLE_SAMPLES))))
    zz = np.asarray(z[step // 2::step, step // 2::step], np.float64)
    vs = np.arange(step // 2, h, step, dtype=np.float64)
    us = np.arange(step // 2, w, step, dtype=np.float64)
    ok = zz > 0
    if np.count_nonzero(ok) < 50:
        return None
    vi, ui = np.nonzero(ok)
    zs = zz[vi, ui]
    uo, vo = us[ui], vs[vi]
    pts = np.stack([zs * (uo - intr.cx) / intr.fx, zs * (vo - intr.cy) / intr.fy, zs], axis=1)
    wgt = np.exp(-0.5 * (((uo - w / 2) / (0.3 * w)) ** 2 + ((vo - h / 2) / (0.3 * h)) ** 2))
    tol = 0.004 + 0.008 * float(np.median(zs))
    idx = np.random.default_rng(0).integers(0, len(pts), size=(sg._TABLE_ITERS, 3))
    p0 = pts[idx[:, 0]]
    nrm = np.cross(pts[idx[:, 1]] - p0, pts[idx[:, 2]] - p0)
    ln = np.linalg.norm(nrm, axis=1)
    good = ln > 1e-9
    nrm[good] /= ln[good, None]
    good &= np.abs(nrm[:, 2]) >= sg._MIN_NORMAL_Z
    if not good.any():
        return None
    nrm = nrm[good]
    dd = -np.einsum("ij,ij->i", nrm, p0[good])
    res = np.abs(pts @ nrm.T + dd[None, :])
    best = int(np.argmax(wgt @ (res < tol)))
    inl = res[:, best] < tol
    if np.count_nonzero(inl) < 20:
        return None
    p = pts[inl]
    c = p.mean(axis=0)
    _, vec = np.linalg.eigh((p - c).T @ (p - c))
    n = vec[:, 0]
    d = -float(n @ c)
    if d < 0:
        n, d = -n, -d
    if abs(n[2]) < sg._MIN_NORMAL_Z:
        return None
    return float(n[0]), float(n[1]), float(n[2]), d


def test_table_plane_fit_equals_the_plain_fit():
    rng = np.random.default_rng(1)
    for i in range(12):
        sc = make_scene("ring", seed=i, tilt_rad=float(rng.uniform(0, 0.8)), table_depth_m=float(rng.uniform(0.5, 1.5)))
        z = sc.background.depth_m.copy()
        if i % 3 == 1:
            z[rng.random(z.shape) < 0.2] = 0
        if i % 3 == 2:
            z[:200] = np.nan
        got = sg.fit_table_plane(z, sc.intrinsics)
        assert got is not None and got == _plain_table_plane(z, sc.intrinsics)
    assert sg.fit_table_plane(np.zeros((480, 640), np.float32), sc.intrinsics) is None


def test_plan_with_a_new_background_object_equals_the_cached_one():
    sc = make_scene("T", seed=3)
    a = plan(sc.frame, sc.intrinsics, background=sc.background)
    b = plan(sc.frame, sc.intrinsics, background=RGBDFrame(sc.background.rgb.copy(), sc.background.depth_m.copy()))
    assert a.k_chosen == b.k_chosen == {1: 2}
    assert repr([(g.position_m, g.quality) for g in a.grasps]) == repr([(g.position_m, g.quality) for g in b.grasps])


def test_lazy_segmentation_pickles_and_copies_as_a_plain_one():
    import copy
    import pickle

    sc = make_scene("ring", seed=1)
    for dup in (lambda s: pickle.loads(pickle.dumps(s)), copy.deepcopy):
        seg = sg.segment(sc.frame, sc.intrinsics, PlannerParams(), background=sc.background)
        got = dup(seg)
        assert type(got) is sg.Segmentation and got.object_boxes == seg.object_boxes
        assert np.array_equal(got.labels, seg.labels) and got.labels.max() == 1
        assert np.array_equal(got.object_masks[0], seg.object_masks[0]) and got.support_plane == seg.support_plane
