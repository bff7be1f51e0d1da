"""GraspClient construction, URL parsing and client-side validation (nothing is sent on bad input)."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzygrasp.client import GraspClient, GripperSpec, Intrinsics, InvalidRequest, build_request
from fuzzygrasp.client._client import _parse_url
from fuzzygrasp.client.schema import decode_request, encode_request


def test_url_parsing():
    assert _parse_url("zenoh") == ("zenoh", {"endpoints": ("tcp/127.0.0.1:7447",), "mode": "peer", "config_path": None})
    kind, o = _parse_url("zenoh://tcp/127.0.0.1:7447,tcp/127.0.0.1:7448?mode=client")
    assert kind == "zenoh" and o["endpoints"] == ("tcp/127.0.0.1:7447", "tcp/127.0.0.1:7448") and o["mode"] == "client"
    assert _parse_url("http://127.0.0.1:8000") == ("http", {"base_url": "http://127.0.0.1:8000"})
    for bad in ("", "ftp://x", "zenoh://127.0.0.1:7447", "zenoh?color=red", None):
        with pytest.raises(InvalidRequest) as e:
            _parse_url(bad)  # type: ignore[arg-type]
        assert e.value.field == "url"


def test_bad_timeout():
    with pytest.raises(InvalidRequest) as e:
        GraspClient("http://127.0.0.1:9", timeout_s=0)
    assert e.value.field == "timeout_s"


@pytest.mark.parametrize(
    "change,field,msg",
    [
        (dict(rgb=np.zeros((48, 64, 3), np.float32)), "rgb", "uint8"),
        (dict(rgb=np.zeros((48, 64), np.uint8)), "rgb", "HxWx3"),
        (dict(rgb=[[0]]), "rgb", "numpy array"),
        (dict(depth_m=np.zeros((48, 64), np.uint16)), "depth_m", "millimetres"),
        (dict(depth_m=np.zeros((48, 64), np.float32)), "depth_m", "no valid pixel"),
        (dict(depth_m=np.full((48, 64), np.nan, np.float32)), "depth_m", "no valid pixel"),
        (dict(depth_m=-np.ones((48, 64), np.float32)), "depth_m", "negative"),
        (dict(depth_m=np.ones((47, 64), np.float32)), "depth_m", "intrinsics"),
        (dict(intrinsics=(200.0, 200.0, 32.0, 24.0, 64, 48)), "intrinsics", "Intrinsics"),
        (dict(mask=np.zeros((48, 64), np.float32)), "mask", "dtype uint8"),
        (dict(background_rgb=np.zeros((48, 64, 3), np.uint8)), "background_depth_m", "together"),
        (dict(params={"k_max": float("nan")}), "params.k_max", "finite"),
        (dict(deadline_s=0), "deadline_s", "> 0"),
        (dict(deadline_s=float("inf")), "deadline_s", "finite"),
        (dict(request_id=""), "request_id", "empty"),
    ],
)
def test_build_request_validation(small_scene, change, field, msg):
    s = small_scene
    kw = dict(rgb=s.rgb, depth_m=s.depth_m, intrinsics=s.intrinsics)
    kw.update(change)
    with pytest.raises(InvalidRequest) as e:
        build_request(**kw)
    assert e.value.field == field, e.value
    assert msg in e.value.message, e.value


def test_bad_input_raises_before_any_transport_use(small_scene):
    with GraspClient("http://127.0.0.1:9", timeout_s=1) as gc:  # nothing listens on port 9
        with pytest.raises(InvalidRequest):
            gc.plan(small_scene.rgb, small_scene.depth_m.astype(np.uint16), small_scene.intrinsics)
        assert gc._t._client is None  # the httpx client was never even created
        with pytest.raises(InvalidRequest) as e:
            gc.plan_request("not a request")  # type: ignore[arg-type]
        assert e.value.field == "request"


def test_build_request_mask_gripper_and_shared_memory(small_scene):
    s = small_scene
    req = build_request(
        s.rgb,
        s.depth_m,
        s.intrinsics,
        mask=s.mask,
        gripper=GripperSpec(max_opening_m=0.1),
        params={"k_max": 3},
        deadline_s=1.5,
        request_id="x",
    )
    assert req.mask.encoding == "mono8" and set(np.unique(req.mask.to_array())) <= {0, 255}
    assert req.deadline_ms == 1500.0 and req.params == {"k_max": 3} and req.request_id == "x"
    assert np.shares_memory(req.depth.to_array(), s.depth_m)  # no copy on the hot path
    assert decode_request(encode_request(req)) == req
    d64 = build_request(s.rgb, s.depth_m.astype(np.float64), s.intrinsics)
    assert d64.depth.encoding == "32FC1"
    assert len(build_request(s.rgb, s.depth_m, s.intrinsics).request_id) == 16
    assert isinstance(s.intrinsics, Intrinsics)
