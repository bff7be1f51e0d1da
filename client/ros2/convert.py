"""ROS 2 messages <-> the SDK's types: Image/CameraInfo -> PlanRequest, PlanResponse -> GraspArray/PoseArray/MarkerArray.

Inputs are checked before anything is planned and every refusal is a :class:`Ros2InputError` naming
the message field (``color.step``, ``camera_info.distortion_model``...). What is accepted:

- colour ``rgb8``/``bgr8`` (sent as they are), ``rgba8``/``bgra8`` (alpha dropped); depth ``16UC1``
  (units of ``depth_scale_m``, millimetres by default) or ``32FC1`` (metres), aligned to the colour
  image: same width and height. Rows may be padded (``step`` > row bytes); ``data`` must be exactly
  ``step * height`` bytes. Big-endian 16/32-bit depth is swapped.
- Intrinsics from ``K`` (``fx = K[0]``, ``fy = K[4]``, ``cx = K[2]``, ``cy = K[5]``), scaled to the
  image by ``binning`` and shifted by ``roi`` as image_geometry does. The planner's pixels are
  pinhole pixels: ``plumb_bob`` / ``rational_polynomial`` / no model with every coefficient zero is
  accepted; any non-zero coefficient, ``equidistant`` (a fisheye even at zero coefficients), another
  model, or a skewed ``K`` is refused unless ``ignore_distortion`` (then planned as if pinhole).
- The image size must equal the one CameraInfo describes.

Outputs keep the colour image's header (stamp, frame_id): the grasps are in its optical frame.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass
from typing import Any

import numpy as np

from fuzzygrasp.client.errors import InvalidRequest, SchemaError
from fuzzygrasp.client.ros2.types import new
from fuzzygrasp.client.schema import GraspInfo, GripperSpec, Image, Intrinsics, PlanRequest, PlanResponse

__all__ = [
    "COLOR_ENCODINGS",
    "DEPTH_ENCODINGS",
    "PINHOLE_MODELS",
    "Ros2InputError",
    "FrameInputs",
    "intrinsics_from_camera_info",
    "color_image",
    "depth_image",
    "plan_request",
    "grasp_array",
    "pose_array",
    "marker_array",
    "stamp_ns",
]

COLOR_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8")
DEPTH_ENCODINGS = ("16UC1", "32FC1")
PINHOLE_MODELS = ("", "plumb_bob", "rational_polynomial")
_LINE_WIDTH_M = 0.002
_STEM_M = 0.05


class Ros2InputError(InvalidRequest):
    """A ROS 2 message the node cannot plan from; ``field`` names the message field (``depth.encoding``)."""


@dataclass(frozen=True)
class FrameInputs:
    """One frame's messages (rosbags objects): colour, aligned depth, camera info, optional empty-table pair."""

    color: Any
    depth: Any
    camera_info: Any
    background_color: Any = None
    background_depth: Any = None


def stamp_ns(header: Any) -> int:
    """A header's stamp in nanoseconds."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def intrinsics_from_camera_info(
    info: Any, *, ignore_distortion: bool = False, field: str = "camera_info"
) -> Intrinsics:
    """Pinhole intrinsics of the image ``info`` describes (binning and ROI applied); Ros2InputError if it cannot be."""
    k = np.asarray(info.k, float)
    if k.shape != (9,) or not np.all(np.isfinite(k)):
        raise Ros2InputError(f"{field}.k", "must be 9 finite numbers, row-major [fx 0 cx; 0 fy cy; 0 0 1]")
    fx, fy, cx, cy = float(k[0]), float(k[4]), float(k[2]), float(k[5])
    if not (fx > 0 and fy > 0):
        raise Ros2InputError(f"{field}.k", f"fx = K[0] and fy = K[4] must be > 0, got {fx:g}, {fy:g} (uncalibrated?)")
    model = str(info.distortion_model)
    d = np.asarray(info.d, float)
    reason = ""
    if not np.all(np.isfinite(d)):
        reason = "has non-finite distortion coefficients"
    elif model not in PINHOLE_MODELS:
        reason = f"model {model!r} is not a pinhole model ({', '.join(repr(m) for m in PINHOLE_MODELS)})"
    elif np.any(d != 0):
        reason = f"{model or 'an empty model'} with non-zero coefficients d = {np.array2string(d, precision=4)}"
    elif k[1] != 0:
        reason = f"K has skew K[1] = {k[1]:g}"
    if reason and not ignore_distortion:
        raise Ros2InputError(
            f"{field}.distortion_model",
            f"{reason}: the planner works on undistorted pinhole pixels; publish a rectified image "
            "(image_proc) with its CameraInfo, or run with --ignore-distortion to plan as if pinhole",
        )
    bx, by = int(info.binning_x) or 1, int(info.binning_y) or 1
    roi = info.roi
    full = roi.width == 0 or roi.height == 0
    x0, y0 = (0, 0) if full else (int(roi.x_offset), int(roi.y_offset))
    w = int(info.width) if full else int(roi.width)
    h = int(info.height) if full else int(roi.height)
    try:
        return Intrinsics(fx / bx, fy / by, (cx - x0) / bx, (cy - y0) / by, w // bx, h // by)
    except SchemaError as e:
        raise Ros2InputError(f"{field}.{'width' if 'width' in e.field else 'height'}", e.message) from None


def _rows(msg: Any, field: str, bytes_per_px: int) -> np.ndarray:
    """The pixel bytes of ``msg`` as a (height, width * bytes_per_px) uint8 array (a view when rows are tight)."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise Ros2InputError(f"{field}.{'height' if h <= 0 else 'width'}", f"is {min(h, w)}; the image is empty")
    row = w * bytes_per_px
    if step < row:
        raise Ros2InputError(f"{field}.step", f"is {step}, less than width * {bytes_per_px} = {row} bytes per row")
    data = np.asarray(msg.data, np.uint8).reshape(-1)
    if data.size != step * h:
        raise Ros2InputError(f"{field}.data", f"has {data.size} bytes; step * height = {step} * {h} = {step * h}")
    arr = data.reshape(h, step)
    return arr if step == row else arr[:, :row]


def _check_size(msg: Any, field: str, intr: Intrinsics, against: str) -> None:
    if (int(msg.width), int(msg.height)) != (intr.width, intr.height):
        raise Ros2InputError(
            f"{field}.width" if int(msg.width) != intr.width else f"{field}.height",
            f"image is {msg.width}x{msg.height} but {against} describes {intr.width}x{intr.height}",
        )


def color_image(msg: Any, field: str = "color") -> Image:
    """The SDK image of a colour message (``rgb8``/``bgr8``; ``rgba8``/``bgra8`` lose alpha)."""
    enc = str(msg.encoding)
    if enc not in COLOR_ENCODINGS:
        raise Ros2InputError(f"{field}.encoding", f"is {enc!r}; use one of {', '.join(COLOR_ENCODINGS)}")
    ch = 4 if enc.endswith("a8") else 3
    rows = _rows(msg, field, ch)
    h, w = int(msg.height), int(msg.width)
    px = rows.reshape(h, w, ch)
    if ch == 4:
        px = px[:, :, :3]
    px = np.ascontiguousarray(px)
    return Image(enc[:3] + "8", w, h, px.data)


def depth_image(msg: Any, field: str = "depth") -> Image:
    """The SDK image of a depth message: ``16UC1`` (units of the request's ``depth_scale_m``) or ``32FC1`` metres."""
    enc = str(msg.encoding)
    if enc not in DEPTH_ENCODINGS:
        hint = " (mono16 is not depth: publish 16UC1)" if enc == "mono16" else ""
        raise Ros2InputError(f"{field}.encoding", f"is {enc!r}; use 16UC1 (mm) or 32FC1 (m){hint}")
    size = 2 if enc == "16UC1" else 4
    rows = _rows(msg, field, size)
    h, w = int(msg.height), int(msg.width)
    px = np.ascontiguousarray(rows).view(f"{'>' if msg.is_bigendian else '<'}{'u2' if size == 2 else 'f4'}")
    if msg.is_bigendian:
        px = px.astype(px.dtype.newbyteorder("<"))
    return Image(enc, w, h, np.ascontiguousarray(px).data)


def _present(msg: Any) -> bool:
    return msg is not None and int(msg.height) > 0 and int(msg.width) > 0


def plan_request(
    frame: FrameInputs,
    *,
    depth_scale_m: float = 0.001,
    ignore_distortion: bool = False,
    gripper: GripperSpec | None = None,
    params: dict[str, Any] | None = None,
    request_id: str | None = None,
) -> PlanRequest:
    """Check one frame's messages and build the request; Ros2InputError names the field at fault."""
    intr = intrinsics_from_camera_info(frame.camera_info, ignore_distortion=ignore_distortion)
    color = color_image(frame.color)
    _check_size(frame.color, "color", intr, "camera_info")
    depth = depth_image(frame.depth)
    _check_size(frame.depth, "depth", intr, "camera_info (depth must be aligned to colour)")
    bg_color = bg_depth = None
    has_c, has_d = _present(frame.background_color), _present(frame.background_depth)
    if has_c != has_d:
        missing = "background_depth" if has_c else "background_color"
        raise Ros2InputError(missing, "is empty: send both background images (the empty table) or neither")
    if has_c:
        bg_color = color_image(frame.background_color, "background_color")
        _check_size(frame.background_color, "background_color", intr, "camera_info")
        bg_depth = depth_image(frame.background_depth, "background_depth")
        _check_size(frame.background_depth, "background_depth", intr, "camera_info")
    try:
        return PlanRequest(
            request_id=request_id or uuid.uuid4().hex[:16],
            rgb=color,
            depth=depth,
            intrinsics=intr,
            background_rgb=bg_color,
            background_depth=bg_depth,
            gripper=gripper,
            params=dict(params or {}),
            depth_scale_m=depth_scale_m,
        )
    except SchemaError as e:
        raise Ros2InputError(e.field, e.message) from None


def _pose(g: GraspInfo) -> Any:
    x, y, z = g.position_m
    qx, qy, qz, qw = g.quaternion_xyzw
    return new(
        "geometry_msgs/msg/Pose",
        position=new("geometry_msgs/msg/Point", x=float(x), y=float(y), z=float(z)),
        orientation=new("geometry_msgs/msg/Quaternion", x=float(qx), y=float(qy), z=float(qz), w=float(qw)),
    )


def _header(header: Any) -> Any:
    return new(
        "std_msgs/msg/Header",
        stamp=new("builtin_interfaces/msg/Time", sec=int(header.stamp.sec), nanosec=int(header.stamp.nanosec)),
        frame_id=str(header.frame_id),
    )


def _grasps(resp: PlanResponse, max_grasps: int) -> tuple[GraspInfo, ...]:
    return resp.grasps[:max_grasps] if max_grasps > 0 else resp.grasps


def grasp_array(
    resp: PlanResponse | None, header: Any, max_grasps: int = 0, *, frame_sequence: int = 0, frames_dropped: int = 0
) -> Any:
    """``fuzzygrasp_interfaces/msg/GraspArray`` of ``resp`` (ranked as the service ranked them); empty for None.

    ``frame_sequence`` and ``frames_dropped`` say which camera frame it answers and how many came
    before it without an answer (both 0 for a service reply).
    """
    grasps = []
    for g in _grasps(resp, max_grasps) if resp is not None else ():
        r = g.rect
        grasps.append(
            new(
                "fuzzygrasp_interfaces/msg/Grasp",
                pose=_pose(g),
                width_m=float(g.width_m),
                quality=float("nan") if g.quality is None else float(g.quality),
                viable=bool(g.viable),
                object_id=int(g.object_id),
                k=int(g.k),
                rect=new(
                    "fuzzygrasp_interfaces/msg/GraspRect",
                    center_x_px=float(r.center_px[0]),
                    center_y_px=float(r.center_px[1]),
                    angle_rad=float(r.angle_rad),
                    width_px=float(r.width_px),
                    height_px=float(r.height_px),
                ),
            )
        )
    return new(
        "fuzzygrasp_interfaces/msg/GraspArray",
        header=_header(header),
        grasps=grasps,
        message="" if resp is None else resp.message,
        frame_sequence=int(frame_sequence),
        frames_dropped=int(frames_dropped),
    )


def pose_array(resp: PlanResponse, header: Any, max_grasps: int = 0) -> Any:
    """``geometry_msgs/msg/PoseArray`` of the ranked grasp poses."""
    return new(
        "geometry_msgs/msg/PoseArray", header=_header(header), poses=[_pose(g) for g in _grasps(resp, max_grasps)]
    )


def _wireframe(width_m: float, gripper: GripperSpec) -> list[tuple[float, float, float]]:
    """LINE_LIST points of an open parallel gripper in its own frame (x opening, y along plates, z approach).

    Plates at x = +-width/2 centred on the grasp point over the finger depth, a palm joining them,
    the plates' width across their tips, and a stem back along -z.
    """
    hw, d, pw = width_m / 2, gripper.finger_depth_m / 2, gripper.plate_width_m / 2
    segs = [
        ((-hw, 0, -d), (hw, 0, -d)),
        ((-hw, 0, -d), (-hw, 0, d)),
        ((hw, 0, -d), (hw, 0, d)),
        ((-hw, -pw, d), (-hw, pw, d)),
        ((hw, -pw, d), (hw, pw, d)),
        ((0, 0, -d), (0, 0, -d - _STEM_M)),
    ]
    return [p for seg in segs for p in seg]


def marker_array(resp: PlanResponse, header: Any, gripper: GripperSpec | None = None, max_grasps: int = 0) -> Any:
    """``visualization_msgs/msg/MarkerArray``: a DELETEALL, then one gripper wireframe (LINE_LIST) per grasp.

    Viable grasps are green, the others red; opacity grows with S(R). ``ns`` is ``grasps``, ``id`` the rank.
    """
    gripper = gripper or GripperSpec()
    hdr = _header(header)
    markers = [new("visualization_msgs/msg/Marker", header=hdr, ns="grasps", action=3)]
    for rank, g in enumerate(_grasps(resp, max_grasps)):
        q = 0.0 if g.quality is None or not math.isfinite(g.quality) else min(max(g.quality, 0.0), 1.0)
        markers.append(
            new(
                "visualization_msgs/msg/Marker",
                header=hdr,
                ns="grasps",
                id=rank,
                type=5,  # LINE_LIST
                action=0,  # ADD
                pose=_pose(g),
                scale=new("geometry_msgs/msg/Vector3", x=_LINE_WIDTH_M),
                color=new(
                    "std_msgs/msg/ColorRGBA",
                    r=0.1 if g.viable else 0.9,
                    g=0.85 if g.viable else 0.15,
                    b=0.2,
                    a=0.35 + 0.65 * q,
                ),
                points=[new("geometry_msgs/msg/Point", x=x, y=y, z=z) for x, y, z in _wireframe(g.width_m, gripper)],
            )
        )
    return new("visualization_msgs/msg/MarkerArray", markers=markers)
