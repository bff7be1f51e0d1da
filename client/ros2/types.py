"""ROS 2 message types for grasp-ros2: CDR (de)serialisation, DDS type names and RIHS01 hashes, from rosbags.

One typestore holds ROS 2 Jazzy's standard messages (rosbags ships them; nothing is downloaded) plus
``fuzzygrasp_interfaces``, read from the interface package shipped beside this module (the files a
robot builds with colcon), so the wire types and the robot's generated types come from one source.
A service ``pkg/srv/Name`` is registered the way rosidl describes it: ``Name_Request``,
``Name_Response``, ``Name_Event`` and ``Name`` (``request_message``, ``response_message``,
``event_message``), which is what its RIHS01 hash covers. rosbags models
``service_msgs/msg/ServiceEventInfo.client_gid`` as ``char[16]``; rosidl maps a ``.msg`` ``char`` to
``uint8``, so the store holds it as ``uint8[16]`` (the same byte on the wire; the hashes then match
rosidl's, checked against rmw_zenoh's documented ``AddTwoInts`` hash in the tests).
"""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

__all__ = [
    "INTERFACE_PACKAGE",
    "GRASP_ARRAY",
    "PLAN_GRASPS",
    "IMAGE",
    "CAMERA_INFO",
    "POSE_ARRAY",
    "MARKER_ARRAY",
    "TypeInfo",
    "typestore",
    "jazzy_store",
    "type_info",
    "new",
    "serialize",
    "deserialize",
    "register_service",
    "interface_files",
]

INTERFACE_PACKAGE = "fuzzygrasp_interfaces"
GRASP_ARRAY = "fuzzygrasp_interfaces/msg/GraspArray"
PLAN_GRASPS = "fuzzygrasp_interfaces/srv/PlanGrasps"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"

_TYPE_NAME_RE = re.compile(r"^([a-z][a-z0-9_]*)/(msg|srv)/([A-Z][A-Za-z0-9_]*)$")
_SERVICE_EVENT_INFO = "service_msgs/msg/ServiceEventInfo"


@dataclass(frozen=True)
class TypeInfo:
    """A type as rmw_zenoh names it: ``ros_name`` (pkg/msg/Name), ``dds_name`` (pkg::msg::dds_::Name_), ``rihs01``."""

    ros_name: str
    dds_name: str
    rihs01: str


def dds_name(ros_name: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_`` (the CDR type name rmw_zenoh puts in keys)."""
    m = _TYPE_NAME_RE.match(ros_name)
    if m is None:
        raise ValueError(f"not a ROS 2 type name: {ros_name!r}; use pkg/msg/Name or pkg/srv/Name")
    pkg, kind, name = m.groups()
    return f"{pkg}::{kind}::dds_::{name}_"


def interface_files() -> dict[str, str]:
    """The shipped interface package: relative path -> text (msg/*.msg, srv/*.srv, package.xml, CMakeLists.txt)."""
    root = resources.files("fuzzygrasp.client.ros2").joinpath("interfaces", INTERFACE_PACKAGE)
    out: dict[str, str] = {}
    for entry in ("package.xml", "CMakeLists.txt"):
        out[entry] = root.joinpath(entry).read_text(encoding="utf-8")
    for sub in ("msg", "srv"):
        for f in sorted(root.joinpath(sub).iterdir(), key=lambda p: p.name):
            if f.name.endswith(f".{sub}"):
                out[f"{sub}/{f.name}"] = f.read_text(encoding="utf-8")
    return out


def _retarget(desc: Any, names: dict[str, str]) -> Any:
    kind, rest = desc
    if kind == Nodetype.NAME:
        return (kind, names.get(rest, rest))
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return (kind, (_retarget(rest[0], names), rest[1]))
    return desc


def register_service(store: Typestore, ros_name: str, srv_text: str) -> None:
    """Register service ``pkg/srv/Name`` from its ``.srv`` text as rosidl describes it (see the module doc)."""
    m = _TYPE_NAME_RE.match(ros_name)
    if m is None or m.group(2) != "srv":
        raise ValueError(f"not a service type name: {ros_name!r}; use pkg/srv/Name")
    pkg, _, name = m.groups()
    request, sep, response = srv_text.partition("\n---")
    if not sep:
        raise ValueError(f"{ros_name}: the .srv text has no '---' line between request and response")
    response = response.partition("\n")[2]
    # rosbags normalises every name to pkg/msg/...: parse under msg names, then move them to srv.
    m_req, m_resp, m_event, m_srv = (f"{pkg}/msg/{name}{s}" for s in ("_Request", "_Response", "_Event", ""))
    parsed: dict[str, Any] = {}
    parsed.update(get_types_from_msg(request, m_req))
    parsed.update(get_types_from_msg(response, m_resp))
    parsed.update(
        get_types_from_msg(
            f"{_SERVICE_EVENT_INFO} info\n{m_req}[<=1] request\n{m_resp}[<=1] response",
            m_event,
        )
    )
    parsed.update(
        get_types_from_msg(f"{m_req} request_message\n{m_resp} response_message\n{m_event} event_message", m_srv)
    )
    names = {k: k.replace(f"{pkg}/msg/", f"{pkg}/srv/", 1) for k in (m_req, m_resp, m_event, m_srv)}
    store.register(
        {
            names.get(k, k): (consts, [(f, _retarget(d, names)) for f, d in fields])
            for k, (consts, fields) in parsed.items()
        }
    )


def jazzy_store() -> Typestore:
    """A fresh typestore of ROS 2 Jazzy's standard types, ``ServiceEventInfo.client_gid`` as ``uint8[16]``."""
    store = get_typestore(Stores.ROS2_JAZZY)
    consts, fields = store.fielddefs[_SERVICE_EVENT_INFO]
    store.fielddefs[_SERVICE_EVENT_INFO] = (
        consts,
        [
            (f, (Nodetype.ARRAY, ((Nodetype.BASE, ("uint8", 0)), d[1][1])))
            if d[0] == Nodetype.ARRAY and d[1][0] == (Nodetype.BASE, ("char", 0))
            else (f, d)
            for f, d in fields
        ],
    )
    return store


def _build() -> Typestore:
    store = jazzy_store()
    files = interface_files()
    msgs: dict[str, Any] = {}
    for path, text in files.items():
        if path.startswith("msg/"):
            msgs.update(get_types_from_msg(text, f"{INTERFACE_PACKAGE}/msg/{path[4:-4]}"))
    store.register(msgs)
    for path, text in files.items():
        if path.startswith("srv/"):
            register_service(store, f"{INTERFACE_PACKAGE}/srv/{path[4:-4]}", text)
    return store


_STORE: Typestore | None = None
_STORE_LOCK = threading.Lock()


def typestore() -> Typestore:
    """The one typestore (built on first use)."""
    global _STORE
    with _STORE_LOCK:
        if _STORE is None:
            _STORE = _build()
        return _STORE


def type_info(ros_name: str) -> TypeInfo:
    """``TypeInfo`` of a message or service type in the store; KeyError names a type it does not hold."""
    store = typestore()
    if ros_name not in store.fielddefs:
        raise KeyError(f"unknown ROS 2 type {ros_name!r}")
    return TypeInfo(ros_name, dds_name(ros_name), store.hash_rihs01(ros_name))


_NUMPY_DTYPES = {
    "bool": "bool",
    "byte": "uint8",
    "char": "uint8",
    "int8": "int8",
    "uint8": "uint8",
    "int16": "int16",
    "uint16": "uint16",
    "int32": "int32",
    "uint32": "uint32",
    "int64": "int64",
    "uint64": "uint64",
    "float32": "float32",
    "float64": "float64",
}


def _default(desc: Any) -> Any:
    kind, rest = desc
    if kind == Nodetype.NAME:
        return new(rest)
    if kind == Nodetype.BASE:
        base = rest[0]
        return "" if base == "string" else False if base == "bool" else 0.0 if base.startswith("float") else 0
    elem, count = rest
    if elem[0] == Nodetype.BASE and elem[1][0] in _NUMPY_DTYPES:
        return np.zeros(count if kind == Nodetype.ARRAY else 0, _NUMPY_DTYPES[elem[1][0]])
    return [_default(elem) for _ in range(count)] if kind == Nodetype.ARRAY else []


def new(ros_name: str, **fields: Any) -> Any:
    """A message of ``ros_name`` with ``fields`` set and every other field at its zero value (recursively)."""
    store = typestore()
    defs = store.fielddefs[ros_name][1]
    unknown = set(fields) - {f for f, _ in defs}
    if unknown:
        raise TypeError(f"{ros_name} has no field(s) {sorted(unknown)}")
    values = {f: fields[f] if f in fields else _default(d) for f, d in defs}
    return store.types[ros_name](**values)


def serialize(msg: object, ros_name: str) -> bytes:
    """CDR little-endian with its 4-byte encapsulation header (00 01 00 00), as rmw_zenoh publishes."""
    return bytes(typestore().serialize_cdr(msg, ros_name, little_endian=True))


def deserialize(raw: bytes | memoryview, ros_name: str) -> Any:
    """A message from CDR bytes (either endianness, per its encapsulation header)."""
    return typestore().deserialize_cdr(raw, ros_name)
