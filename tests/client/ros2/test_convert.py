"""ROS 2 messages <-> SDK types: what is accepted, what is refused (naming the field), the outputs' geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzygrasp.client.ros2 import convert as C
from fuzzygrasp.client.ros2 import types as T
from fuzzygrasp.client.ros2.types import new
from fuzzygrasp.client.schema import GraspInfo, GripperSpec, Intrinsics, PlanResponse, RectPx

INTR = Intrinsics(200.0, 210.0, 80.5, 59.5, 160, 120)


def _info(
    intr=INTR, *, model="plumb_bob", d=(0.0,) * 5, k1=0.0, binning=(0, 0), roi=(0, 0, 0, 0), width=None, height=None
):
    k = np.array([intr.fx, k1, intr.cx, 0, intr.fy, intr.cy, 0, 0, 1], float)
    x, y, w, h = roi
    return new(
        "sensor_msgs/msg/CameraInfo",
        width=intr.width if width is None else width,
        height=intr.height if height is None else height,
        distortion_model=model,
        d=np.array(d, float),
        k=k,
        binning_x=binning[0],
        binning_y=binning[1],
        roi=new("sensor_msgs/msg/RegionOfInterest", x_offset=x, y_offset=y, width=w, height=h),
    )


def _image(arr: np.ndarray, encoding: str, *, step=None, bigendian=False, stamp=(1, 2), frame="cam"):
    h, w = arr.shape[:2]
    row = np.ascontiguousarray(arr).view(np.uint8).reshape(h, -1)
    step = row.shape[1] if step is None else step
    data = np.zeros((h, max(step, row.shape[1])), np.uint8)
    data[:, : row.shape[1]] = row
    return new(
        "sensor_msgs/msg/Image",
        header=new(
            "std_msgs/msg/Header",
            stamp=new("builtin_interfaces/msg/Time", sec=stamp[0], nanosec=stamp[1]),
            frame_id=frame,
        ),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=int(bigendian),
        step=step,
        data=np.ascontiguousarray(data[:, :step]).reshape(-1),
    )


RGB = np.arange(120 * 160 * 3, dtype=np.uint32).astype(np.uint8).reshape(120, 160, 3)
DEPTH_MM = (np.arange(120 * 160) % 2000 + 300).astype(np.uint16).reshape(120, 160)


# -- intrinsics --------------------------------------------------------------------------------------


def test_intrinsics_come_from_k():
    assert C.intrinsics_from_camera_info(_info()) == INTR


@given(
    st.floats(100, 2000),
    st.floats(100, 2000),
    st.integers(1, 4),
    st.integers(1, 4),
    st.integers(0, 200),
    st.integers(0, 100),
    st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(0.3, 3.0)),
)
def test_binning_and_roi_keep_every_ray(fx, fy, bx, by, x0, y0, xyz):
    """A point seen at (u, v) in the calibrated image is seen at ((u - x0) / bx, (v - y0) / by) in the binned ROI."""
    full = Intrinsics(fx, fy, 639.5, 479.5, 1280, 960)
    info = _info(full, binning=(bx, by), roi=(x0, y0, 800, 600))
    intr = C.intrinsics_from_camera_info(info)
    x, y, z = xyz
    u, v = full.fx * x / z + full.cx, full.fy * y / z + full.cy
    ub, vb = intr.fx * x / z + intr.cx, intr.fy * y / z + intr.cy
    assert math.isclose(ub, (u - x0) / bx, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(vb, (v - y0) / by, rel_tol=1e-9, abs_tol=1e-9)
    assert (intr.width, intr.height) == (800 // bx, 600 // by)


@pytest.mark.parametrize("model", ["", "plumb_bob", "rational_polynomial"])
def test_pinhole_models_with_zero_coefficients_are_accepted(model):
    assert (
        C.intrinsics_from_camera_info(_info(model=model, d=(0.0,) * (8 if model == "rational_polynomial" else 5)))
        == INTR
    )


@pytest.mark.parametrize(
    "kw,reason",
    [
        (dict(d=(0.05, -0.1, 0, 0, 0)), "non-zero coefficients"),
        (dict(model="equidistant", d=(0.0,) * 4), "not a pinhole model"),
        (dict(model="fisheye_custom", d=()), "not a pinhole model"),
        (dict(d=(float("nan"),) * 5), "non-finite"),
        (dict(k1=0.5), "skew"),
    ],
    ids=["plumb-bob-distorted", "equidistant", "unknown-model", "nan", "skew"],
)
def test_a_distortion_it_cannot_honour_is_refused_naming_the_field(kw, reason):
    with pytest.raises(C.Ros2InputError, match=reason) as e:
        C.intrinsics_from_camera_info(_info(**kw))
    assert e.value.field == "camera_info.distortion_model"
    assert "--ignore-distortion" in e.value.message and "rectified" in e.value.message
    assert C.intrinsics_from_camera_info(_info(**kw), ignore_distortion=True) == INTR


def test_an_uncalibrated_k_is_refused():
    with pytest.raises(C.Ros2InputError, match="fx") as e:
        C.intrinsics_from_camera_info(new("sensor_msgs/msg/CameraInfo", width=640, height=480))  # K all zero
    assert e.value.field == "camera_info.k"


def test_a_zero_size_camera_info_is_refused():
    with pytest.raises(C.Ros2InputError) as e:
        C.intrinsics_from_camera_info(_info(width=0))
    assert e.value.field == "camera_info.width"


# -- images ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("enc", ["rgb8", "bgr8"])
def test_colour_is_sent_as_it_is(enc):
    img = C.color_image(_image(RGB, enc))
    assert (img.encoding, img.width, img.height) == (enc, 160, 120)
    assert np.array_equal(img.to_array(), RGB)


def test_padded_rows_are_cut_to_the_pixels():
    img = C.color_image(_image(RGB, "rgb8", step=160 * 3 + 16))
    assert np.array_equal(img.to_array(), RGB)


@pytest.mark.parametrize("enc", ["rgba8", "bgra8"])
def test_alpha_is_dropped(enc):
    rgba = np.concatenate([RGB, np.full((120, 160, 1), 7, np.uint8)], axis=2)
    img = C.color_image(_image(rgba, enc))
    assert img.encoding == enc[:3] + "8" and np.array_equal(img.to_array(), RGB)


def test_depth_16uc1_and_32fc1_and_big_endian():
    assert np.array_equal(C.depth_image(_image(DEPTH_MM, "16UC1")).to_array(), DEPTH_MM)
    be = _image(DEPTH_MM.astype(">u2"), "16UC1", bigendian=True)
    assert np.array_equal(C.depth_image(be).to_array(), DEPTH_MM)
    m = DEPTH_MM.astype(np.float32) / 1000
    assert np.array_equal(C.depth_image(_image(m, "32FC1")).to_array(), m)
    assert np.array_equal(C.depth_image(_image(m.astype(">f4"), "32FC1", bigendian=True)).to_array(), m)


@pytest.mark.parametrize(
    "make,field,reason",
    [
        (lambda: C.color_image(_image(RGB[:, :, 0].copy(), "mono8")), "color.encoding", "mono8"),
        (lambda: C.color_image(_image(RGB, "rgb8", step=100)), "color.step", "less than width"),
        (lambda: C.depth_image(_image(DEPTH_MM, "mono16")), "depth.encoding", "16UC1"),
        (lambda: C.depth_image(_image(DEPTH_MM.astype(np.float64), "64FC1")), "depth.encoding", "32FC1"),
    ],
    ids=["mono8-colour", "short-step", "mono16-depth", "64FC1-depth"],
)
def test_bad_images_are_refused_naming_the_field(make, field, reason):
    with pytest.raises(C.Ros2InputError, match=reason) as e:
        make()
    assert e.value.field == field


def test_data_length_must_be_step_times_height():
    msg = _image(RGB, "rgb8")
    msg.data = msg.data[:-3]
    with pytest.raises(C.Ros2InputError, match="step \\* height") as e:
        C.color_image(msg)
    assert e.value.field == "color.data"


def test_an_empty_image_is_refused():
    msg = _image(RGB, "rgb8")
    msg.height = 0
    with pytest.raises(C.Ros2InputError, match="empty") as e:
        C.color_image(msg)
    assert e.value.field == "color.height"


# -- the request -------------------------------------------------------------------------------------


def test_a_frame_becomes_a_request():
    frame = C.FrameInputs(_image(RGB, "bgr8"), _image(DEPTH_MM, "16UC1"), _info())
    req = C.plan_request(frame, depth_scale_m=0.00025, request_id="r1")
    assert req.request_id == "r1" and req.intrinsics == INTR
    assert (req.rgb.encoding, req.depth.encoding, req.depth_scale_m) == ("bgr8", "16UC1", 0.00025)
    assert req.background_rgb is None and req.background_depth is None


def test_a_background_pair_is_sent_with_it():
    bg = _image(RGB, "rgb8"), _image(DEPTH_MM, "16UC1")
    req = C.plan_request(C.FrameInputs(_image(RGB, "rgb8"), _image(DEPTH_MM, "16UC1"), _info(), *bg))
    assert req.background_rgb is not None and req.background_depth is not None


@pytest.mark.parametrize(
    "frame,field",
    [
        (lambda: C.FrameInputs(_image(RGB[::2, ::2], "rgb8"), _image(DEPTH_MM, "16UC1"), _info()), "color.width"),
        (lambda: C.FrameInputs(_image(RGB, "rgb8"), _image(DEPTH_MM[:60], "16UC1"), _info()), "depth.height"),
        (
            lambda: C.FrameInputs(
                _image(RGB, "rgb8"),
                _image(DEPTH_MM, "16UC1"),
                _info(),
                _image(RGB, "rgb8"),
                new("sensor_msgs/msg/Image"),
            ),
            "background_depth",
        ),
    ],
    ids=["colour-vs-camera-info", "depth-vs-colour", "half-a-background"],
)
def test_sizes_must_agree_with_camera_info(frame, field):
    with pytest.raises(C.Ros2InputError) as e:
        C.plan_request(frame())
    assert e.value.field == field


# -- outputs -----------------------------------------------------------------------------------------


def _grasp(width_m=0.05, quality=0.8, viable=True, x=0.01):
    return GraspInfo(
        position_m=(x, -0.02, 0.65),
        quaternion_xyzw=(0.0, 0.0, math.sin(0.2), math.cos(0.2)),
        width_m=width_m,
        quality=quality,
        object_id=1,
        viable=viable,
        rect=RectPx((80.0, 60.0), 0.4, 30.0, 8.0),
        k=2,
        component=1,
    )


RESP = PlanResponse("r", grasps=(_grasp(), _grasp(0.07, None, False, x=0.03)), message="note")
HEADER = _image(RGB, "rgb8", stamp=(17, 99), frame="camera_color_optical_frame").header


def test_grasp_array_keeps_rank_fields_and_header():
    ga = C.grasp_array(RESP, HEADER)
    assert (ga.header.stamp.sec, ga.header.stamp.nanosec, ga.header.frame_id) == (17, 99, "camera_color_optical_frame")
    g0, g1 = ga.grasps
    assert (g0.width_m, g0.quality, g0.viable, g0.object_id, g0.k) == (0.05, 0.8, True, 1, 2)
    assert math.isnan(g1.quality) and not g1.viable
    assert (g0.rect.center_x_px, g0.rect.center_y_px, g0.rect.angle_rad, g0.rect.width_px) == (80.0, 60.0, 0.4, 30.0)
    assert (g0.pose.position.z, g0.pose.orientation.w) == (0.65, math.cos(0.2))
    assert ga.message == "note"
    assert len(C.grasp_array(RESP, HEADER, max_grasps=1).grasps) == 1
    assert C.grasp_array(None, HEADER).grasps == []
    assert (ga.frame_sequence, ga.frames_dropped) == (0, 0)  # a service reply answers no camera frame
    streamed = C.grasp_array(RESP, HEADER, frame_sequence=2**40 + 3, frames_dropped=7)
    back = T.deserialize(T.serialize(streamed, T.GRASP_ARRAY), T.GRASP_ARRAY)
    assert (back.frame_sequence, back.frames_dropped) == (2**40 + 3, 7)  # uint64 / uint32 on the wire


def test_pose_array_is_ranked():
    pa = C.pose_array(RESP, HEADER)
    assert [p.position.x for p in pa.poses] == [0.01, 0.03] and pa.header.frame_id == "camera_color_optical_frame"


@given(st.floats(0.0, 0.2), st.floats(0.005, 0.1), st.floats(0.002, 0.05))
def test_the_wireframe_opens_as_wide_as_the_grasp(width_m, finger_depth_m, plate_width_m):
    g = GripperSpec(plate_width_m=plate_width_m, finger_depth_m=finger_depth_m)
    ma = C.marker_array(PlanResponse("r", grasps=(_grasp(width_m),)), HEADER, g)
    m = ma.markers[1]
    pts = np.array([(p.x, p.y, p.z) for p in m.points])
    assert len(pts) % 2 == 0 and m.type == 5
    tips = pts[np.isclose(pts[:, 2], finger_depth_m / 2)]
    assert math.isclose(tips[:, 0].max() - tips[:, 0].min(), width_m, abs_tol=1e-12)
    assert math.isclose(tips[:, 1].max() - tips[:, 1].min(), plate_width_m, abs_tol=1e-12)
    assert pts[:, 2].min() < -finger_depth_m / 2  # the stem points back, against the approach (+z)


def test_markers_clear_then_draw_one_wireframe_per_grasp():
    ma = C.marker_array(RESP, HEADER)
    assert ma.markers[0].action == 3 and [m.id for m in ma.markers[1:]] == [0, 1]
    viable, failed = ma.markers[1].color, ma.markers[2].color
    assert viable.g > viable.r and failed.r > failed.g
    assert viable.a > failed.a  # opacity follows S(R); a grasp without one is faint
    assert all(m.header.frame_id == "camera_color_optical_frame" for m in ma.markers)
    assert ma.markers[1].pose.position.x == 0.01
