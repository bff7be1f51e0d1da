"""PlanResponse.diagnostics: off by default, and when asked, exactly what the planner saw."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    DiagnosticsInfo,
    DiagnosticsOptions,
    GaussianInfo,
    Image,
    PlanRequest,
    PlanResponse,
    decode_request,
    decode_response,
    encode_request,
    encode_response,
)
from fuzzygrasp.client.synthetic import ObjectSpec, shapes_scene
from fuzzygrasp.service.planner import CameraIntrinsics, RGBDFrame, plan
from fuzzygrasp.service.request.handler import plan_bytes

WIDTH_FACTOR = 2.5  # the planner's default f of Eq. 21


def _request(diagnostics: DiagnosticsOptions | None, background: bool = True) -> PlanRequest:
    sc = shapes_scene((ObjectSpec("ring", (250.0, 220.0)), ObjectSpec("T", (430.0, 260.0), 0.5)), seed=2)
    bg = {}
    if background:
        bg = {
            "background_rgb": Image.from_array(sc.background_rgb),
            "background_depth": Image.from_array(sc.background_depth_m),
        }
    return PlanRequest(
        "diag-1",
        Image.from_array(sc.rgb),
        Image.from_array(sc.depth_m),
        sc.intrinsics,
        diagnostics=diagnostics,
        **bg,
    )


def _plan(req: PlanRequest, binary: bool = True) -> PlanResponse:
    reply = plan_bytes(encode_request(req, binary), CONTENT_TYPE_BINARY if binary else CONTENT_TYPE_JSON, None, {})
    assert reply.ok, reply.body
    return decode_response(reply.body, reply.content_type)


def _planner_result(req: PlanRequest):
    i = req.intrinsics
    bg = None
    if req.background_rgb is not None and req.background_depth is not None:
        bg = RGBDFrame(req.background_rgb.to_array(), req.background_depth.to_array())
    return plan(
        RGBDFrame(req.rgb.to_array(), req.depth.to_array()),
        CameraIntrinsics(i.fx, i.fy, i.cx, i.cy, i.width, i.height),
        background=bg,
    )


def test_no_diagnostics_unless_asked_and_the_rest_is_unchanged():
    plain = _plan(_request(None))
    asked = _plan(_request(DiagnosticsOptions()))
    assert plain.diagnostics is None and asked.diagnostics is not None
    assert b"diagnostics" not in encode_response(plain, False)
    assert dataclasses.replace(asked, diagnostics=None, timings_ms={}) == dataclasses.replace(plain, timings_ms={})
    assert b"diagnostics" not in encode_request(_request(None), False)


@pytest.mark.parametrize("binary", [True, False])
def test_labels_are_the_planners_masks(binary):
    req = _request(DiagnosticsOptions(gaussians=False))
    diag = _plan(req, binary).diagnostics
    assert diag is not None and diag.labels is not None and diag.gaussians == ()
    assert diag.labels.encoding == "png" and (diag.labels.width, diag.labels.height) == (640, 480)
    lab = cv2.imdecode(np.frombuffer(diag.labels.data, np.uint8), cv2.IMREAD_UNCHANGED)
    result = _planner_result(req)
    assert lab.dtype == np.uint8 and len(result.object_masks) == 2 == lab.max()
    for i, m in enumerate(result.object_masks, start=1):
        assert np.array_equal(lab == i, m)
    assert diag.segmentation == "background"


def test_gaussians_are_every_fit_and_give_each_candidates_rectangle():
    """Eq. 21-22 from the wire: each candidate's centre is its Gaussian's mean, its opening is across the major
    axis and 2 f sqrt(lambda_min) wide (clearance 0); the major axis's length only the Gaussian has."""
    req = _request(DiagnosticsOptions(labels=False), background=False)
    resp = _plan(req)
    diag = resp.diagnostics
    assert diag is not None and diag.labels is None and diag.segmentation == "plane"
    result = _planner_result(req)
    assert len(diag.gaussians) == sum(f.k for ob in result.objects for f in ob.fits)
    by_key = {(g.object_id, g.k, g.component): g for g in diag.gaussians}
    assert len(by_key) == len(resp.candidates)
    for c in resp.candidates:
        g = by_key[(c.object_id, c.k, c.component)]
        a, b, d = g.covariance_px2
        h, r = (a + d) / 2, math.hypot((a - d) / 2, b)
        lmin, major = max(h - r, 0.0), 0.5 * math.atan2(2 * b, a - d)
        assert c.rect.center_px == pytest.approx(g.mean_px, abs=1e-9)
        assert c.rect.width_px == pytest.approx(WIDTH_FACTOR * 2 * math.sqrt(lmin), rel=1e-9)
        turn = (c.rect.angle_rad - major - math.pi / 2 + math.pi / 2) % math.pi - math.pi / 2
        assert abs(turn) < 1e-9
    for ob in result.objects:
        for f in ob.fits:
            w = [by_key[(ob.object_id, f.k, i)].weight for i in range(f.k)]
            assert sum(w) == pytest.approx(1.0, abs=1e-9)


def test_diagnostics_round_trip_both_encodings_and_refuse_bad_values():
    lab = Image("png", 2, 2, cv2.imencode(".png", np.array([[0, 1], [1, 2]], np.uint8))[1].tobytes())
    resp = PlanResponse(
        "r", diagnostics=DiagnosticsInfo(lab, (GaussianInfo(1, 2, 1, 0.5, (3.0, 4.0), (9.0, 1.0, 4.0)),), "mask")
    )
    for binary in (True, False):
        assert decode_response(encode_response(resp, binary)) == resp
    req = _request(DiagnosticsOptions(labels=True, gaussians=False))
    for binary in (True, False):
        assert decode_request(encode_request(req, binary)) == req
    with pytest.raises(SchemaError) as e:
        GaussianInfo(1, 1, 0, -0.1, (0.0, 0.0), (1.0, 0.0, 1.0))
    assert e.value.field == "gaussian.weight"
    with pytest.raises(SchemaError) as e:
        GaussianInfo(1, 1, 0, 1.0, (0.0, 0.0), (1.0, 0.0))
    assert e.value.field == "gaussian.covariance_px2"
    with pytest.raises(SchemaError) as e:
        DiagnosticsOptions(labels="yes")  # type: ignore[arg-type]
    assert e.value.field == "diagnostics.labels"
    bad = encode_request(req, False).replace(b'"gaussians":false', b'"gaussians":1')
    with pytest.raises(SchemaError) as e:
        decode_request(bad, CONTENT_TYPE_JSON)
    assert e.value.field == "diagnostics.gaussians"
