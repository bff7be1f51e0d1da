"""Type store: the hashes of our types pinned, the standard ones and the service scheme against rosidl's values."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from fuzzygrasp.client.ros2 import types as T
from tests.client.ros2.robot import HASHES, REPO

#: Our interface types' RIHS01 hashes. A change here changes every robot's generated code: bump the
#: package version in package.xml and say so in the release notes.
PINNED = {
    "fuzzygrasp_interfaces/msg/GraspRect": "RIHS01_5321eed4f17e9d1576055aa39224977e2131a582ade6a7beeaa69e88a6313f61",
    "fuzzygrasp_interfaces/msg/Grasp": "RIHS01_9cb199340f66d8543f51ae170f947dd7a937b062f1e3aa1807666515794854c2",
    "fuzzygrasp_interfaces/msg/GraspArray": "RIHS01_9d4bdedfdc7f9649169ae1b362bb5e306fb989deb3c1aeea4f73574724ba8003",
    "fuzzygrasp_interfaces/srv/PlanGrasps": "RIHS01_60ad39032b76ad4fe6b0d61e4200459eaa8fe96836ccaaaa11b7aec78340e09c",
    "fuzzygrasp_interfaces/srv/PlanGrasps_Request": "RIHS01_0234837babfbf363625919bc88d6828c36257b403398131a9bdcc8c753d83105",
    "fuzzygrasp_interfaces/srv/PlanGrasps_Response": "RIHS01_fb8735e0a6a06210d36e60b006e94235343018711cd1970c617038f08d18c8fd",
}


@pytest.mark.parametrize("name", sorted(PINNED))
def test_our_type_hashes_are_pinned(name):
    assert T.type_info(name).rihs01 == PINNED[name]
    assert HASHES.get(name, PINNED[name]) == PINNED[name]  # the robot's keys use the same hashes


@pytest.mark.parametrize(
    "name,dds,rihs01",
    [
        # rmw_zenoh docs/design.md, "Topic and Service name mapping to Zenoh key expressions"
        (
            "std_msgs/msg/String",
            "std_msgs::msg::dds_::String_",
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
        ),
        ("sensor_msgs/msg/Image", "sensor_msgs::msg::dds_::Image_", HASHES["sensor_msgs/msg/Image"]),
        ("sensor_msgs/msg/CameraInfo", "sensor_msgs::msg::dds_::CameraInfo_", HASHES["sensor_msgs/msg/CameraInfo"]),
        ("geometry_msgs/msg/PoseArray", "geometry_msgs::msg::dds_::PoseArray_", HASHES["geometry_msgs/msg/PoseArray"]),
        (
            "visualization_msgs/msg/MarkerArray",
            "visualization_msgs::msg::dds_::MarkerArray_",
            HASHES["visualization_msgs/msg/MarkerArray"],
        ),
    ],
)
def test_standard_types_have_rosidls_names_and_hashes(name, dds, rihs01):
    assert T.type_info(name) == T.TypeInfo(name, dds, rihs01)


def test_a_service_is_hashed_as_rosidl_describes_it():
    """example_interfaces/srv/AddTwoInts: the hash rmw_zenoh's design document gives for its key."""
    store = T.jazzy_store()
    T.register_service(store, "example_interfaces/srv/AddTwoInts", "int64 a\nint64 b\n---\nint64 sum\n")
    assert store.hash_rihs01("example_interfaces/srv/AddTwoInts") == (
        "RIHS01_e118de6bf5eeb66a2491b5bda11202e7b68f198d6f67922cf30364858239c81a"
    )
    assert [f for f, _ in store.fielddefs["example_interfaces/srv/AddTwoInts"][1]] == [
        "request_message",
        "response_message",
        "event_message",
    ]


@pytest.mark.parametrize(
    "bad", ["pkg/msg/Name", "Pkg/srv/Name", "pkg/srv/name"], ids=["not-a-service", "upper-pkg", "lower-name"]
)
def test_register_service_refuses_a_bad_name(bad):
    with pytest.raises(ValueError, match="service type name"):
        T.register_service(T.jazzy_store(), bad, "int64 a\n---\nint64 b\n")


def test_register_service_needs_the_separator():
    with pytest.raises(ValueError, match="---"):
        T.register_service(T.jazzy_store(), "pkg/srv/Name", "int64 a\n")


def test_the_shipped_interface_package_builds_what_the_store_holds():
    files = T.interface_files()
    assert sorted(files) == [
        "CMakeLists.txt",
        "msg/Grasp.msg",
        "msg/GraspArray.msg",
        "msg/GraspRect.msg",
        "package.xml",
        "srv/PlanGrasps.srv",
    ]
    pkg = ET.fromstring(files["package.xml"])
    assert pkg.findtext("name") == "fuzzygrasp_interfaces" and pkg.get("format") == "3"
    assert pkg.findtext("member_of_group") == "rosidl_interface_packages"
    assert {d.text for d in pkg.findall("depend")} == {"std_msgs", "geometry_msgs", "sensor_msgs"}
    cmake = files["CMakeLists.txt"]
    for path in files:
        if path.endswith((".msg", ".srv")):
            assert f'"{path}"' in cmake, path  # rosidl_generate_interfaces lists every file
    assert "project(fuzzygrasp_interfaces)" in cmake
    for path in files:
        if path.endswith(".msg"):
            assert f"fuzzygrasp_interfaces/msg/{path[4:-4]}" in T.typestore().fielddefs


def test_package_data_is_the_repo_folder():
    root = REPO / "client" / "ros2" / "interfaces" / "fuzzygrasp_interfaces"
    assert {p: root.joinpath(p).read_text() for p in T.interface_files()} == T.interface_files()


def test_cdr_has_the_little_endian_header_and_round_trips_nan():
    grasp = T.new("fuzzygrasp_interfaces/msg/Grasp", width_m=0.05, quality=float("nan"), viable=True, object_id=3, k=2)
    arr = T.new(T.GRASP_ARRAY, grasps=[grasp], message="hi")
    raw = T.serialize(arr, T.GRASP_ARRAY)
    assert raw[:4] == b"\x00\x01\x00\x00"
    back = T.deserialize(raw, T.GRASP_ARRAY)
    g = back.grasps[0]
    assert math.isnan(g.quality) and g.width_m == 0.05 and g.viable and (g.object_id, g.k) == (3, 2)
    assert back.message == "hi" and back.header.frame_id == ""


def test_new_fills_zero_values_and_refuses_unknown_fields():
    info = T.new(T.CAMERA_INFO, width=640)
    assert info.width == 640 and info.height == 0 and info.distortion_model == ""
    assert isinstance(info.k, np.ndarray) and info.k.shape == (9,) and not info.k.any()
    assert info.d.shape == (0,) and info.roi.do_rectify is False
    with pytest.raises(TypeError, match="no field"):
        T.new(T.CAMERA_INFO, focal=1.0)


def test_dds_name_refuses_what_is_not_a_type_name():
    assert T.dds_name("pkg/srv/Name_Request") == "pkg::srv::dds_::Name_Request_"
    with pytest.raises(ValueError, match="pkg/msg/Name"):
        T.dds_name("pkg/Name")
    with pytest.raises(KeyError, match="unknown"):
        T.type_info("pkg/msg/Nope")


def test_importing_the_package_is_light():
    script = (
        "import sys, json, fuzzygrasp.client.ros2, fuzzygrasp.client.ros2.cli; "
        "print(json.dumps(sorted(m for m in ('rosbags', 'zenoh', 'xxhash') if m in sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == []


def test_the_cli_exports_the_interface_package_for_colcon(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "fuzzygrasp.client.ros2", "--export-interfaces", str(tmp_path / "src")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    root = tmp_path / "src" / "fuzzygrasp_interfaces"
    assert out.stdout.strip() == str(root)
    assert {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()} == set(T.interface_files())
    assert (root / "srv" / "PlanGrasps.srv").read_text() == T.interface_files()["srv/PlanGrasps.srv"]
