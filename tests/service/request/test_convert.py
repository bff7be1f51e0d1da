"""service.convert: wire images -> planner arrays, params, PlanResult -> PlanResponse, exceptions -> ErrorInfo."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, Image, PlanRequest, decode_error, decode_response
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.service.planner import PlannerParams, plan
from fuzzygrasp.service.planner.types import PlannerInputError
from fuzzygrasp.service.request.convert import (
    ServiceError,
    decode_image_depth,
    decode_image_mask,
    decode_image_rgb,
    error_from_exception,
    params_from_overrides,
    request_to_planner,
)
from fuzzygrasp.service.request.handler import plan_bytes
from tests.service.e2e_helpers import golden_bytes, golden_request


@pytest.fixture(scope="module")
def scene():
    return synthetic_scene(64, 48, fx=200.0, fy=200.0)


def _png(arr: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", arr)
    assert ok
    return buf.tobytes()


def _tiff(arr: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".tiff", arr)
    assert ok
    return buf.tobytes()


def test_colour_encodings_all_give_rgb(scene):
    rgb = scene.rgb
    h, w = rgb.shape[:2]
    bgr = np.ascontiguousarray(rgb[:, :, ::-1])
    for img in (
        Image.from_array(rgb),
        Image.from_array(bgr, "bgr8"),
        Image("png", w, h, _png(bgr)),  # cv2 writes BGR
        Image("tiff", w, h, _tiff(bgr)),
    ):
        out = decode_image_rgb("rgb", img)
        assert out.dtype == np.uint8 and out.shape == (h, w, 3)
        assert np.array_equal(out, rgb), img.encoding
    grey = decode_image_rgb("rgb", Image("png", w, h, _png(rgb[:, :, 0])))
    assert np.array_equal(grey[:, :, 1], rgb[:, :, 0])


def test_depth_encodings_in_metres(scene):
    d = scene.depth_m
    h, w = d.shape
    mm = np.round(d * 1000).astype(np.uint16)
    want = mm.astype(np.float32) * np.float32(0.001)
    assert np.array_equal(decode_image_depth("depth", Image.from_array(d), 0.001), d)
    assert np.allclose(decode_image_depth("depth", Image.from_array(mm), 0.001), want)
    assert np.allclose(decode_image_depth("depth", Image.from_array(mm), 0.0001), want / 10)
    assert np.allclose(decode_image_depth("depth", Image("png", w, h, _png(mm)), 0.001), want)
    assert np.allclose(decode_image_depth("depth", Image("tiff", w, h, _tiff(mm)), 0.001), want)
    assert np.array_equal(decode_image_depth("depth", Image("tiff", w, h, _tiff(d)), 0.001), d)
    with pytest.raises(SchemaError) as ei:
        decode_image_depth("depth", Image("png", w, h, _png(scene.rgb)), 0.001)
    assert ei.value.field == "depth.data"


@pytest.mark.parametrize("scale", [0.001, 0.0001, 0.00025, 1 / 3, 7.3e-5, 1.0, 10.0, 1e-29, 1e-31, 1e-44])
def test_16uc1_to_metres_is_exactly_float32_multiplication(scale):
    every = np.arange(65536, dtype=np.uint16).reshape(256, 256)
    want = every.astype(np.float32) * np.float32(scale)
    img = Image.from_array(every)  # a read-only view, as decoded from the wire
    got = decode_image_depth("depth", img, scale)
    assert got.dtype == np.float32 and got.shape == (256, 256) and got.flags.c_contiguous
    assert np.array_equal(got.view(np.uint32), want.view(np.uint32))  # bit for bit, subnormals included


def test_mask_encodings(scene):
    m = scene.mask
    h, w = m.shape
    for img in (Image.from_array(m), Image("png", w, h, _png(m.astype(np.uint8) * 255))):
        assert np.array_equal(decode_image_mask("mask", img), m)


def test_compressed_size_must_match(scene):
    png = _png(scene.rgb)
    with pytest.raises(SchemaError) as ei:
        decode_image_rgb("background_rgb", Image("png", 65, 48, png))
    assert ei.value.field == "background_rgb" and "64x48" in ei.value.message


def test_params_overrides():
    assert params_from_overrides({}) == PlannerParams()
    p = params_from_overrides({"k_max": 4.0, "quality_threshold": 1, "em_variant": "standard"})
    assert p.k_max == 4 and isinstance(p.k_max, int) and p.quality_threshold == 1.0 and p.em_variant == "standard"
    with pytest.raises(PlannerInputError) as ei:
        params_from_overrides({"kmax": 3})
    assert ei.value.field == "params.kmax" and "k_max" in ei.value.message
    for bad in ({"k_max": 2.5}, {"k_max": "3"}, {"fuzziness": "x"}, {"em_variant": 1}, {"fuzziness": 0.5}):
        with pytest.raises(PlannerInputError) as ei:
            params_from_overrides(bad)
        assert ei.value.field == f"params.{next(iter(bad))}"


def test_request_to_planner_and_response_match_in_process_plan():
    req = golden_request()
    inputs = request_to_planner(req)
    direct = plan(**inputs.as_kwargs())
    r = plan_bytes(golden_bytes("bin"), CONTENT_TYPE_BINARY, None, {"replica_id": "unit"})
    assert r.ok and r.code == "ok" and r.request_id == req.request_id
    resp = decode_response(r.body, r.content_type)
    assert resp.replica_id == "unit" and len(resp.grasps) == len(direct.grasps) >= 1
    for g, d in zip(resp.grasps, direct.grasps):
        assert g.position_m == tuple(float(x) for x in d.position_m)
        assert g.quaternion_xyzw == tuple(float(x) for x in d.quaternion_xyzw)
        assert g.viable == d.viable and g.k == d.candidate.k and g.rect.center_px == d.candidate.rect.center_px
    assert len(resp.candidates) == len(direct.candidates)
    assert resp.k_chosen == direct.k_chosen
    for stage in ("queue", "decode", "plan", "encode"):
        assert stage in r.timings_ms


def test_mask_request_plans(scene):
    req = PlanRequest(
        "m",
        Image.from_array(scene.rgb),
        Image.from_array(scene.depth_m),
        scene.intrinsics,
        mask=Image.from_array(scene.mask),
    )
    inputs = request_to_planner(req)
    assert inputs.mask is not None and inputs.mask.dtype == bool and inputs.background is None
    empty = PlanRequest(
        "m",
        Image.from_array(scene.rgb),
        Image.from_array(scene.depth_m),
        scene.intrinsics,
        mask=Image.from_array(np.zeros_like(scene.mask)),
    )
    with pytest.raises(PlannerInputError) as ei:
        request_to_planner(empty)
    assert ei.value.field == "mask"


def test_error_mapping(caplog):
    assert error_from_exception(SchemaError("body", "is not JSON")).code == "bad_request"
    assert error_from_exception(SchemaError("content_type", "nope")).field is None
    e = error_from_exception(SchemaError("rgb.data", "short"))
    assert (e.code, e.field, e.message) == ("invalid_field", "rgb.data", "short")
    e = error_from_exception(PlannerInputError("intrinsics", "mismatch"))
    assert (e.code, e.field) == ("invalid_field", "intrinsics")
    assert error_from_exception(ServiceError("unavailable", "bye")).code == "unavailable"
    with caplog.at_level("ERROR"):
        e = error_from_exception(ZeroDivisionError("secret /etc/path detail"), "rid-7")
    assert e.code == "internal" and "rid-7" in e.message and "secret" not in e.message and "Traceback" not in e.message
    assert any("rid-7" == getattr(r, "request_id", None) for r in caplog.records)


def test_handler_never_raises_on_garbage():
    for data, ct in (
        (b"", None),
        (b"\x00" * 17, CONTENT_TYPE_BINARY),
        (b"GRSP" + b"\xff" * 40, None),
        (b"{}", "application/json"),
        (golden_bytes("bin")[:-1], CONTENT_TYPE_BINARY),
        (golden_bytes("json"), "image/png"),
    ):
        r = plan_bytes(data, ct, None, {})
        assert not r.ok and r.code in ("bad_request", "invalid_field"), (data[:20], r)
        assert decode_error(r.body).message
