"""The mask path, the component ranking and the lazy background-mode result (segment.components)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from fuzzygrasp.service.planner.segment import Segmentation, segment
from fuzzygrasp.service.planner.segment.components import _cc
from fuzzygrasp.service.planner.types import CameraIntrinsics, PlannerInputError, PlannerParams, RGBDFrame
from tests.service.planner._scenes import make_scene
from tests.service.planner.segment._frames import BOX, DISC, INTR, H, W, check_invariants, iou, render


def test_mask_bool_and_uint8_components():
    fr, truth = render([BOX, DISC])
    m = truth[0] | truth[1]
    for mk in (m, m.astype(np.uint8) * 255, m.astype(np.uint8)):
        seg = segment(fr, INTR, PlannerParams(), mask=mk)
        assert seg.method == "mask" and seg.n_objects == 2
        check_invariants(seg)
        assert {round(iou(seg.object_masks[0], t), 3) for t in truth} & {1.0}


@pytest.mark.parametrize(
    "bad", [np.zeros((H, W + 1), bool), np.zeros((H, W), np.float32), np.zeros((H, W, 1), np.uint8), [[0, 1]]]
)
def test_mask_bad_names_field(bad):
    fr, _ = render()
    with pytest.raises(PlannerInputError) as e:
        segment(fr, INTR, PlannerParams(), mask=bad)
    assert e.value.field == "mask"


def test_mask_empty_gives_message():
    fr, _ = render()
    seg = segment(fr, INTR, PlannerParams(), mask=np.zeros((H, W), bool))
    assert seg.n_objects == 0 and seg.message and seg.labels.max() == 0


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


def test_intrinsics_mismatch_names_field():
    fr, _ = render([BOX])
    bad = CameraIntrinsics(fx=580.0, fy=580.0, cx=160, cy=120, width=320, height=240)
    with pytest.raises(PlannerInputError) as e:
        segment(fr, bad, PlannerParams())
    assert e.value.field == "intrinsics"


def test_components_on_the_even_aligned_box_equal_the_whole_grid():
    rng = np.random.default_rng(0)
    for _ in range(100):
        m = np.zeros((240, 320), np.uint8)
        for _ in range(int(rng.integers(1, 10))):
            cv2.circle(m, (int(rng.integers(0, 320)), int(rng.integers(0, 240))), int(rng.integers(1, 15)), 255, -1)
        m[rng.random(m.shape) < 0.01] = 255
        n, lab, st = _cc(m)
        x, y, w, h = cv2.boundingRect(m)
        x0, y0 = x & ~1, y & ~1
        n2, lab2, st2 = _cc(m[y0 : y + h + 1, x0 : x + w + 1])
        full = np.zeros_like(lab)
        full[y0 : y0 + lab2.shape[0], x0 : x0 + lab2.shape[1]] = lab2
        st2 = st2.copy()
        st2[1:, 0] += x0
        st2[1:, 1] += y0
        assert n == n2 and np.array_equal(full, lab) and np.array_equal(st[1:], st2[1:])


def test_lazy_segmentation_pickles_and_copies_as_a_plain_one():
    import copy
    import pickle

    sc = make_scene("ring", seed=1)
    for dup in (lambda s: pickle.loads(pickle.dumps(s)), copy.deepcopy):
        seg = segment(sc.frame, sc.intrinsics, PlannerParams(), background=sc.background)
        got = dup(seg)
        assert type(got) is Segmentation and got.object_boxes == seg.object_boxes
        assert np.array_equal(got.labels, seg.labels) and got.labels.max() == 1
        assert np.array_equal(got.object_masks[0], seg.object_masks[0]) and got.support_plane == seg.support_plane
