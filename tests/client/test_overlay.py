"""The SDK's picture of a PlanResponse: crop, labels off the objects, rule colours, chosen grasps, the key."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzygrasp.client import InvalidRequest
from fuzzygrasp.client.overlay import (
    ELLIPSE,
    OPENING,
    PLATES,
    RULE_COLOURS,
    PictureStyle,
    labels_of,
    render_plan,
    shown_gaussians,
)
from fuzzygrasp.client.schema import (
    CandidateInfo,
    DiagnosticsInfo,
    DiagnosticsOptions,
    GaussianInfo,
    GraspInfo,
    Image,
    PlanResponse,
    RectPx,
    RuleFailureInfo,
)

W, H = 320, 240


def _count(img: np.ndarray, rgb: tuple[int, int, int]) -> int:
    return int(np.all(img == rgb, axis=2).sum())


def _frame() -> np.ndarray:
    rgb = np.full((H, W, 3), (150, 120, 90), np.uint8)
    rgb[100:140, 120:200] = (40, 70, 200)
    return rgb


def _labels() -> np.ndarray:
    lab = np.zeros((H, W), np.uint8)
    lab[100:140, 120:200] = 1
    return lab


def _candidate(u: float, v: float, angle: float, rule: str | None, k: int = 2, comp: int = 0) -> CandidateInfo:
    fails = () if rule is None else (RuleFailureInfo(rule, 1.0, 0.5, f"broke {rule}"),)
    q = None if rule in ("width", "collision", "depth") else 0.8
    return CandidateInfo(RectPx((u, v), angle, 30.0, 12.0), q, k, comp, 1, 0.03, fails)


def _grasp(c: CandidateInfo, viable: bool = True) -> GraspInfo:
    return GraspInfo((0.0, 0.0, 0.7), (0.0, 0.0, 0.0, 1.0), 0.03, c.quality, 1, viable, c.rect, c.k, c.component)


def _response(cands: tuple[CandidateInfo, ...], *, labels: bool = True, viable: bool = True) -> PlanResponse:
    gauss = tuple(
        GaussianInfo(1, k, i, 1.0 / k, (140.0 + 40 * i, 120.0), (60.0, 5.0, 40.0)) for k in (1, 2) for i in range(k)
    )
    diag = DiagnosticsInfo(Image.from_array(_labels(), "mono8") if labels else None, gauss, "background")
    return PlanResponse(
        "t",
        grasps=tuple(_grasp(c, viable) for c in cands if c.proper),
        candidates=cands,
        k_chosen={1: 2} if viable else {},
        diagnostics=diag,
    )


RULE_CANDIDATES = (
    _candidate(150, 120, 0.0, None, comp=0),
    _candidate(175, 120, 1.2, "width", comp=1),
    _candidate(140, 110, 0.4, "collision", k=1),
    _candidate(190, 130, -0.6, "quality", k=3, comp=0),
    _candidate(130, 135, 2.0, "depth", k=3, comp=1),
)


def _check_layout(pic, lab: np.ndarray, rects) -> None:
    """The crop holds every object pixel and rectangle corner; labels lie in the picture, apart, off the objects."""
    u0, v0, u1, v1 = pic.crop_px
    fh, fw = lab.shape
    vs, us = np.nonzero(lab)
    assert us.min() >= u0 and us.max() < u1 and vs.min() >= v0 and vs.max() < v1
    for r in rects:
        (u, v), c, s = r.center_px, math.cos(r.angle_rad), math.sin(r.angle_rad)
        for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            pu = u + a * c * r.width_px / 2 - b * s * r.height_px / 2
            pv = v + a * s * r.width_px / 2 + b * c * r.height_px / 2
            assert u0 - 1e-9 <= min(max(pu, 0), fw) <= u1 + 1e-9
            assert v0 - 1e-9 <= min(max(pv, 0), fh) <= v1 + 1e-9
    boxes = pic.label_boxes_px
    for i, (x0, y0, x1, y1) in enumerate(boxes):
        assert 0 <= x0 < x1 <= pic.image.shape[1] and 0 <= y0 < y1 <= pic.picture_height_px
        for a0, b0, a1, b1 in boxes[:i]:
            assert x1 <= a0 or a1 <= x0 or y1 <= b0 or b1 <= y0, "labels overlap"
        ys, xs = np.mgrid[y0:y1, x0:x1]
        u = np.rint((xs - pic.offset_px[0] + 0.5) / pic.scale - 0.5 + u0).astype(int)
        v = np.rint((ys - pic.offset_px[1] + 0.5) / pic.scale - 0.5 + v0).astype(int)
        inside = (u >= 0) & (u < fw) & (v >= 0) & (v < fh)
        assert not lab[v[inside], u[inside]].any(), "a label lies on an object"


def test_every_rule_has_its_colour_and_the_chosen_grasp_its_edges():
    resp = _response(RULE_CANDIDATES)
    pic = render_plan(_frame(), resp)
    body = pic.image[: pic.picture_height_px]
    for rule in ("width", "collision", "quality", "depth"):
        assert _count(body, RULE_COLOURS[rule]) > 30, rule
    assert _count(body, OPENING) > 30 and _count(body, PLATES) > 30, "the proper candidate is the chosen grasp"
    assert _count(body, ELLIPSE) > 30
    assert len(pic.label_boxes_px) + len(pic.unplaced_labels) == len(RULE_CANDIDATES)
    _check_layout(pic, _labels(), [c.rect for c in RULE_CANDIDATES])
    key = pic.image[pic.picture_height_px :]
    assert key.shape[0] > 3 * 20 and (key != key[0, 0]).any(), "a key under the picture"


def test_the_chosen_ellipses_are_those_of_the_chosen_k_else_the_largest_tried():
    assert {g.k for g in shown_gaussians(_response(RULE_CANDIDATES))} == {2}
    assert {g.k for g in shown_gaussians(_response(RULE_CANDIDATES, viable=False))} == {2}
    assert shown_gaussians(PlanResponse("t")) == []


def test_chosen_rectangles_replace_the_best_viable_grasp():
    resp = _response(RULE_CANDIDATES, viable=False)
    p0 = render_plan(_frame(), resp)
    none = p0.image[: p0.picture_height_px]
    assert _count(none, OPENING) == 0, "no viable grasp: nothing drawn as chosen"
    taken = RULE_CANDIDATES[3].rect
    p1 = render_plan(_frame(), resp, chosen=[taken], notes=["trial 3: slip"])
    pic = p1.image[: p1.picture_height_px]
    assert _count(pic, OPENING) > 30
    assert _count(pic, RULE_COLOURS["quality"]) < _count(none, RULE_COLOURS["quality"]), "drawn as chosen instead"
    assert p1.image.shape[0] - p1.picture_height_px > p0.image.shape[0] - p0.picture_height_px, "the note's line"


def test_no_diagnostics_still_crops_to_the_rectangles():
    cands = RULE_CANDIDATES[:2]
    resp = PlanResponse("t", grasps=(_grasp(cands[0]),), candidates=cands)
    pic = render_plan(_frame(), resp)
    u0, v0, u1, v1 = pic.crop_px
    assert (u1 - u0) < W and (v1 - v0) < H and pic.scale > 1
    assert render_plan(_frame(), PlanResponse("t")).crop_px == (0, 0, W, H), "nothing to crop to: the frame"


def test_labels_decode_from_png_as_from_mono8():
    import cv2

    ok, buf = cv2.imencode(".png", _labels())
    assert ok
    png = PlanResponse("t", diagnostics=DiagnosticsInfo(Image("png", W, H, buf.tobytes())))
    assert np.array_equal(labels_of(png), _labels())
    assert np.array_equal(labels_of(_response(RULE_CANDIDATES)), _labels())
    assert labels_of(PlanResponse("t")) is None


def test_a_planned_frame_with_the_services_diagnostics():
    """The real planner's answer on a synthetic T, as the service sends it (labels PNG, every fit)."""
    from fuzzygrasp.client.synthetic import shapes_scene
    from fuzzygrasp.service.planner import plan
    from fuzzygrasp.service.planner.types import CameraIntrinsics, RGBDFrame
    from fuzzygrasp.service.request.convert import result_to_response

    s = shapes_scene("T")
    k = s.intrinsics
    r = plan(
        RGBDFrame(s.rgb, s.depth_m),
        CameraIntrinsics(fx=k.fx, fy=k.fy, cx=k.cx, cy=k.cy, width=k.width, height=k.height),
        background=RGBDFrame(s.background_rgb, s.background_depth_m),
    )
    resp = result_to_response("t", r, diagnostics=DiagnosticsOptions())
    lab = labels_of(resp)
    assert lab is not None and lab.any()
    pic = render_plan(s.rgb, resp)
    _check_layout(pic, lab, [c.rect for c in resp.candidates])
    assert pic.scale > 1.5, "cropped to the object and scaled up"
    assert _count(pic.image, OPENING) > 30 and _count(pic.image, ELLIPSE) > 30


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(
            st.floats(20, W - 20),
            st.floats(20, H - 20),
            st.floats(-math.pi, math.pi),
            st.floats(4, 60),
            st.floats(2, 20),
        ),
        min_size=1,
        max_size=6,
    ),
    st.integers(16, 1200),
)
def test_crop_and_labels_hold_for_any_rectangles(rects, long_side):
    cands = tuple(
        CandidateInfo(RectPx((u, v), a, w, h), 0.5, 1, i, 1, 0.02, ()) for i, (u, v, a, w, h) in enumerate(rects)
    )
    resp = PlanResponse("t", candidates=cands, diagnostics=DiagnosticsInfo(Image.from_array(_labels(), "mono8")))
    pic = render_plan(_frame(), resp, style=PictureStyle(long_side_px=long_side, min_width_px=16, key=False))
    assert pic.image.shape[0] == pic.picture_height_px
    assert max(pic.image.shape[:2]) <= max(long_side, 16) + 1
    _check_layout(pic, _labels(), [c.rect for c in cands])
    u0, v0 = pic.crop_px[:2]
    x, y = pic.to_picture_px(u0 - 0.5, v0 - 0.5)  # the crop's top-left pixel edge
    assert x == pytest.approx(pic.offset_px[0] - 0.5) and y == pytest.approx(-0.5)


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: render_plan(np.zeros((H, W), np.uint8), PlanResponse("t")), "rgb"),
        (lambda: render_plan(np.zeros((H, W, 3), np.float32), PlanResponse("t")), "rgb"),
        (lambda: render_plan(_frame(), {"grasps": []}), "response"),  # type: ignore[arg-type]
        (lambda: render_plan(_frame(), PlanResponse("t"), chosen=[(1, 2)]), "chosen[0]"),  # type: ignore[list-item]
        (lambda: render_plan(_frame()[:100], _response(RULE_CANDIDATES)), "response.diagnostics.labels"),
        (lambda: PictureStyle(long_side_px=8), "style.long_side_px"),
        (lambda: PictureStyle(min_width_px=True), "style.min_width_px"),
        (lambda: PictureStyle(max_scale=0.0), "style.max_scale"),
        (lambda: PictureStyle(margin=float("nan")), "style.margin"),
        (lambda: PictureStyle(width_factor=-1.0), "style.width_factor"),
    ],
)
def test_bad_inputs_name_their_field(call, field):
    with pytest.raises(InvalidRequest) as e:
        call()
    assert e.value.field == field


def test_a_png_that_is_not_the_labels_is_refused():
    import cv2

    ok, buf = cv2.imencode(".png", np.zeros((H, W, 3), np.uint8))
    assert ok
    resp = PlanResponse("t", diagnostics=DiagnosticsInfo(Image("png", W, H, buf.tobytes())))
    with pytest.raises(InvalidRequest) as e:
        labels_of(resp)
    assert e.value.field == "response.diagnostics.labels"


def test_the_colours_are_the_service_pictures():
    from fuzzygrasp.client import overlay as sdk
    from fuzzygrasp.service.planner import overlay as planner

    assert sdk.RULE_COLOURS == planner.RULE_COLOURS and list(sdk.RULE_COLOURS) == list(planner.RULE_COLOURS)
    for name in ("OPENING", "PLATES", "ELLIPSE", "POINTS", "REFERENCE", "HALO"):
        assert getattr(sdk, name) == getattr(planner, name), name
    assert sdk.OBJECT_TINTS == planner._TINTS
    assert (sdk.PANEL, sdk.LABEL_BOX, sdk.INK) == (planner._PANEL, planner._BOX, planner._INK)
