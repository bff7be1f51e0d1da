"""A ROS 2 robot as rmw_zenoh puts it on the wire, built from rosbags and raw zenoh only (none of the node's code).

Keys, hashes and the attachment layout are written out here from rmw_zenoh's design document, so the
tests hold the node against the documented format rather than against itself: key
``<domain>/<topic>/<DDS type>/<RIHS01>``, CDR from rosbags, the attachment serialised by zenoh-ext
(int64 sequence number, int64 timestamp, 16-byte GID). The router stands in for rmw_zenohd: a zenoh
session in router mode on a loopback port, multicast scouting off.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import zenoh
import zenoh.ext as ze
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

REPO = Path(__file__).resolve().parents[3]
IFACE = REPO / "client" / "ros2" / "interfaces" / "fuzzygrasp_interfaces"

#: RIHS01 hashes: the standard types' as rosidl computes them (the same in Jazzy and Kilted), ours pinned.
HASHES = {
    "sensor_msgs/msg/Image": "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
    "sensor_msgs/msg/CameraInfo": "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
    "geometry_msgs/msg/PoseArray": "RIHS01_af0cc36d190e104d546d168d6b39df04fa4b4ccecf59cb4c9ed328d3d5004aa0",
    "visualization_msgs/msg/MarkerArray": "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
    "fuzzygrasp_interfaces/msg/GraspArray": "RIHS01_9d4bdedfdc7f9649169ae1b362bb5e306fb989deb3c1aeea4f73574724ba8003",
    "fuzzygrasp_interfaces/srv/PlanGrasps": "RIHS01_60ad39032b76ad4fe6b0d61e4200459eaa8fe96836ccaaaa11b7aec78340e09c",
}
ROBOT_GID = bytes(range(0xA0, 0xB0))


def key(topic: str, ros_type: str, domain: int = 0) -> str:
    pkg, kind, name = ros_type.split("/")
    return f"{domain}/{topic.strip('/')}/{pkg}::{kind}::dds_::{name}_/{HASHES[ros_type]}"


def attachment(seq: int, gid: bytes = ROBOT_GID) -> bytes:
    return bytes(ze.z_serialize((ze.Int64(seq), ze.Int64(time.time_ns()), gid)))


def parse_attachment(raw: bytes) -> tuple[int, int, bytes]:
    return ze.z_deserialize(tuple[ze.Int64, ze.Int64, bytes], zenoh.ZBytes(raw))


def store() -> Any:
    """rosbags' Jazzy store plus fuzzygrasp_interfaces from the shipped files (the service halves as messages)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for f in sorted((IFACE / "msg").glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"fuzzygrasp_interfaces/msg/{f.stem}"))
    req, _, resp = (IFACE / "srv" / "PlanGrasps.srv").read_text().partition("\n---\n")
    types.update(get_types_from_msg(req, "fuzzygrasp_interfaces/msg/TestPlanGraspsRequest"))
    types.update(get_types_from_msg(resp, "fuzzygrasp_interfaces/msg/TestPlanGraspsResponse"))
    ts.register(types)
    return ts


def config(mode: str, *, listen: list[str] | None = None, connect: list[str] | None = None) -> zenoh.Config:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("listen/endpoints", json.dumps(listen or []))
    cfg.insert_json5("connect/endpoints", json.dumps(connect or []))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    return cfg


class Msgs:
    """Builders of the camera's messages in a rosbags store."""

    def __init__(self, ts: Any) -> None:
        self.ts = ts
        self.t = ts.types

    def header(self, stamp_ns: int, frame_id: str = "camera_color_optical_frame") -> Any:
        t = self.t
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        return t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame_id
        )

    def image(
        self, arr: np.ndarray, encoding: str, stamp_ns: int, *, step: int | None = None, bigendian: bool = False
    ) -> Any:
        h, w = arr.shape[:2]
        row = arr.reshape(h, -1).view(np.uint8).reshape(h, -1)
        step = row.shape[1] if step is None else step
        data = np.zeros((h, max(step, row.shape[1])), np.uint8)
        data[:, : row.shape[1]] = row
        data = data[:, :step].reshape(-1)
        return self.t["sensor_msgs/msg/Image"](
            header=self.header(stamp_ns),
            height=h,
            width=w,
            encoding=encoding,
            is_bigendian=int(bigendian),
            step=step,
            data=np.ascontiguousarray(data),
        )

    def camera_info(self, intr: Any, stamp_ns: int, *, model: str = "plumb_bob", d: list[float] | None = None) -> Any:
        t = self.t
        k = np.array([intr.fx, 0, intr.cx, 0, intr.fy, intr.cy, 0, 0, 1], float)
        p = np.array([intr.fx, 0, intr.cx, 0, 0, intr.fy, intr.cy, 0, 0, 0, 1, 0], float)
        return t["sensor_msgs/msg/CameraInfo"](
            header=self.header(stamp_ns),
            height=intr.height,
            width=intr.width,
            distortion_model=model,
            d=np.array([0.0] * 5 if d is None else d, float),
            k=k,
            r=np.eye(3).reshape(-1),
            p=p,
            binning_x=0,
            binning_y=0,
            roi=t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
        )

    def cdr(self, msg: Any, ros_type: str) -> bytes:
        return bytes(self.ts.serialize_cdr(msg, ros_type, little_endian=True))

    def empty_image(self) -> Any:
        return self.t["sensor_msgs/msg/Image"](
            header=self.header(0), height=0, width=0, encoding="", is_bigendian=0, step=0, data=np.zeros(0, np.uint8)
        )
