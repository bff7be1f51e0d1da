"""grasp-ros2 end to end on loopback zenoh: a robot built the rmw_zenoh way, a router, a real planning service."""

from __future__ import annotations

import logging
import queue
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import zenoh
from xxhash import xxh3_128_intdigest

from fuzzygrasp.client.ros2.node import GraspNode, NodeOptions, Topics
from fuzzygrasp.client.testing import ServiceProcess, service_available, wait_for
from tests.client.ros2 import robot

pytestmark = pytest.mark.slow

GRASP_ARRAY = "fuzzygrasp_interfaces/msg/GraspArray"
OUTPUTS = {
    "/grasps": GRASP_ARRAY,
    "/grasps/poses": "geometry_msgs/msg/PoseArray",
    "/grasps/markers": "visualization_msgs/msg/MarkerArray",
}
CAMERA = {
    "color": "/camera/camera/color/image_raw",
    "depth": "/camera/camera/aligned_depth_to_color/image_raw",
    "info": "/camera/camera/color/camera_info",
}
# The documented token grammar (docs/design.md, "Graph Cache"), written out independently of the node's code.
TOKEN_RE = re.compile(
    r"^@ros2_lv/(?P<domain>\d+)/(?P<zid>[0-9a-f]+)/(?P<nid>\d+)/(?P<id>\d+)/(?P<kind>NN|MP|MS|SS|SC)"
    r"/(?P<enclave>[^/]+)/(?P<ns>[^/]+)/(?P<node>[^/]+)"
    r"(?:/(?P<topic>%[^/]+)/(?P<type>[a-z0-9_]+::(?:msg|srv)::dds_::[A-Za-z0-9_]+_)/(?P<hash>RIHS01_[0-9a-f]{64})"
    r"/(?P<qos>[0-9]*:[0-9]*:[0-9]*,[0-9]*:[0-9]*,[0-9]*:[0-9]*,[0-9]*:[0-9]*,[0-9]*,[0-9]*))?$"
)


@pytest.fixture
def node(router, grasp_client):
    session = zenoh.open(robot.config("client", connect=[router[1]]))
    n = GraspNode(session, lambda req: grasp_client.plan_request(req, deadline_s=20.0)).start()
    yield n
    n.close()
    session.close()


class Camera:
    """The robot's camera publishers (raw zenoh puts with rmw_zenoh's attachment), each numbering from 1."""

    def __init__(self, session, msgs, scene) -> None:
        self.session, self.msgs, self.scene = session, msgs, scene
        self.pubs = {
            "color": session.declare_publisher(robot.key(CAMERA["color"], "sensor_msgs/msg/Image")),
            "depth": session.declare_publisher(robot.key(CAMERA["depth"], "sensor_msgs/msg/Image")),
            "info": session.declare_publisher(robot.key(CAMERA["info"], "sensor_msgs/msg/CameraInfo")),
        }
        self.seq = dict.fromkeys(self.pubs, 0)
        self.color_seq: dict[int, int] = {}  # stamp -> the colour sample's sequence number

    def put(self, stream: str, msg, ros_type: str = "sensor_msgs/msg/Image", *, with_attachment: bool = True) -> None:
        self.seq[stream] += 1
        att = robot.attachment(self.seq[stream]) if with_attachment else None
        self.pubs[stream].put(self.msgs.cdr(msg, ros_type), attachment=att)
        if stream == "color":
            self.color_seq[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = self.seq[stream]

    def frame(self, stamp_ns: int, *, color=None, depth=None, info=None) -> None:
        s, m = self.scene, self.msgs
        depth_mm = np.round(s.depth_m * 1000).astype(np.uint16)
        self.put("info", info or m.camera_info(s.intrinsics, stamp_ns), "sensor_msgs/msg/CameraInfo")
        self.put("depth", depth or m.image(depth_mm, "16UC1", stamp_ns))
        self.put("color", color or m.image(s.rgb, "rgb8", stamp_ns))


class Outputs:
    """The robot's subscriptions to the node's three topics: (topic, decoded message, attachment) in a queue."""

    def __init__(self, session, ts) -> None:
        self.q: queue.Queue = queue.Queue()
        self.subs = [
            session.declare_subscriber(
                robot.key(topic, typ),
                lambda s, topic=topic, typ=typ: self.q.put(
                    (topic, ts.deserialize_cdr(s.payload.to_bytes(), typ), s.attachment.to_bytes())
                ),
            )
            for topic, typ in OUTPUTS.items()
        ]

    def for_stamp(self, stamp_ns: int, timeout_s: float) -> dict:
        got: dict = {}
        end = time.monotonic() + timeout_s
        while len(got) < 3 and time.monotonic() < end:
            try:
                topic, msg, att = self.q.get(timeout=0.1)
            except queue.Empty:
                continue
            header = msg.markers[0].header if topic == "/grasps/markers" else msg.header
            if header.stamp.sec * 10**9 + header.stamp.nanosec == stamp_ns:
                got[topic] = (msg, att)
        return got


def _until_planned(camera: Camera, outputs: Outputs, t0_ns: int, tries: int = 20) -> tuple[int, dict]:
    """Publish frames until the node answers one (the first may race the router's routes)."""
    for i in range(tries):
        stamp = t0_ns + i * 33_000_000
        camera.frame(stamp)
        got = outputs.for_stamp(stamp, 3.0 if i else 8.0)
        if len(got) == 3:
            return stamp, got
    raise AssertionError("the node published no grasps for any frame")


def _tokens(session) -> list[str]:
    return sorted(str(r.ok.key_expr) for r in session.liveliness().get("@ros2_lv/0/**", timeout=2.0) if r.ok)


def test_camera_topics_give_grasps_on_all_three_topics(node, robot_session, msgs, scene):
    outputs = Outputs(robot_session, msgs.ts)
    camera = Camera(robot_session, msgs, scene)
    stamp, got = _until_planned(camera, outputs, 1_700_000_000_123_000_000)

    grasps, att = got["/grasps"]
    assert grasps.header.frame_id == "camera_color_optical_frame"
    assert grasps.frame_sequence == camera.color_seq[stamp]  # which frame it answers
    assert len(grasps.grasps) >= 1 and grasps.grasps[0].viable
    best = grasps.grasps[0]
    assert 0.03 < best.width_m < 0.085 and 0.0 <= best.quality <= 1.0
    assert abs(best.pose.position.z - 0.70) < 0.06  # the box top is 0.65 m away, the table 0.70 m
    q = best.pose.orientation
    assert abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1) < 1e-6
    assert 0 <= best.rect.center_x_px < scene.intrinsics.width and best.rect.width_px > 0

    poses, _ = got["/grasps/poses"]
    assert [p.position.x for p in poses.poses] == [g.pose.position.x for g in grasps.grasps]  # ranked alike
    markers, _ = got["/grasps/markers"]
    assert markers.markers[0].action == 3  # DELETEALL, then one LINE_LIST per grasp
    assert [m.type for m in markers.markers[1:]] == [5] * len(grasps.grasps)
    assert all(len(m.points) % 2 == 0 and m.header.frame_id == grasps.header.frame_id for m in markers.markers[1:])

    # Every sample carries rmw_zenoh's attachment; the GID is the XXH3-128 of the publisher's token.
    seq, ts_ns, gid = robot.parse_attachment(att)
    assert seq >= 1 and abs(ts_ns - time.time_ns()) < 60e9
    mp = [t for t in _tokens(robot_session) if "/MP/" in t and t.split("/")[9] == "%grasps"]
    assert len(mp) == 1 and gid == xxh3_128_intdigest(mp[0].encode()).to_bytes(16, "little")
    assert wait_for(lambda: node.stats.frames_planned >= 1, 5.0) and node.stats.frames_skipped == 0


def _call(session, msgs, scene, *, with_attachment=True, seq=41, info=None, timeout_s=20.0, domain=0):
    m = msgs
    req = m.t["fuzzygrasp_interfaces/msg/TestPlanGraspsRequest"](
        color=m.image(scene.rgb, "bgr8", 5_000_000_001),
        depth=m.image(scene.depth_m.astype(np.float32), "32FC1", 5_000_000_001),
        camera_info=info or m.camera_info(scene.intrinsics, 5_000_000_001),
        background_color=m.image(scene.background_rgb, "bgr8", 5_000_000_000),
        background_depth=m.image(scene.background_depth_m.astype(np.float32), "32FC1", 5_000_000_000),
    )
    payload = m.cdr(req, "fuzzygrasp_interfaces/msg/TestPlanGraspsRequest")
    replies = session.get(
        robot.key("/plan_grasps", "fuzzygrasp_interfaces/srv/PlanGrasps", domain),
        payload=payload,
        attachment=robot.attachment(seq) if with_attachment else None,
        target=zenoh.QueryTarget.ALL_COMPLETE,
        consolidation=zenoh.ConsolidationMode.NONE,
        timeout=timeout_s,
    )
    return list(replies)


def test_service_call_with_attachment_is_answered(node, robot_session, msgs, scene):
    assert wait_for(lambda: any("/SS/" in t for t in _tokens(robot_session)), 10.0)
    replies = _call(robot_session, msgs, scene, seq=41)
    assert len(replies) == 1 and replies[0].ok is not None, replies
    sample = replies[0].ok
    resp = msgs.ts.deserialize_cdr(sample.payload.to_bytes(), "fuzzygrasp_interfaces/msg/TestPlanGraspsResponse")
    assert resp.success and resp.error_code == "" and len(resp.grasps.grasps) >= 1
    assert resp.grasps.header.stamp.sec == 5 and resp.grasps.header.stamp.nanosec == 1
    assert (resp.grasps.frame_sequence, resp.grasps.frames_dropped) == (0, 0)  # no camera frame
    seq, ts_ns, gid = robot.parse_attachment(sample.attachment.to_bytes())
    assert (seq, gid) == (41, robot.ROBOT_GID) and ts_ns > 0  # the reply echoes the request's


def test_service_refuses_a_call_without_attachment_and_keeps_serving(node, robot_session, msgs, scene, caplog):
    assert wait_for(lambda: any("/SS/" in t for t in _tokens(robot_session)), 10.0)
    with caplog.at_level(logging.WARNING, logger="fuzzygrasp.ros2"):
        replies = _call(robot_session, msgs, scene, with_attachment=False, timeout_s=10.0)
    assert len(replies) == 1 and replies[0].err is not None
    assert "attachment" in replies[0].err.payload.to_string()
    assert any("refused" in r.message and "attachment" in r.message for r in caplog.records)
    assert node.stats.service_refused == 1
    ok = _call(robot_session, msgs, scene, seq=7)
    assert len(ok) == 1 and ok[0].ok is not None


def test_service_names_the_field_of_a_frame_it_cannot_plan(node, robot_session, msgs, scene):
    assert wait_for(lambda: any("/SS/" in t for t in _tokens(robot_session)), 10.0)
    fisheye = msgs.camera_info(scene.intrinsics, 5_000_000_001, model="equidistant", d=[0.1, 0.0, 0.0, 0.0])
    replies = _call(robot_session, msgs, scene, info=fisheye)
    resp = msgs.ts.deserialize_cdr(replies[0].ok.payload.to_bytes(), "fuzzygrasp_interfaces/msg/TestPlanGraspsResponse")
    assert not resp.success and resp.error_code == "invalid_field"
    assert resp.error_field == "camera_info.distortion_model" and "equidistant" in resp.error_message
    assert len(resp.grasps.grasps) == 0 and resp.grasps.header.stamp.sec == 5


def test_liveliness_tokens_follow_the_documented_grammar(router, grasp_client, robot_session):
    session = zenoh.open(robot.config("client", connect=[router[1]]))
    node = GraspNode(session, grasp_client.plan_request, NodeOptions(domain_id=0, node_name="grasp_ros2")).start()
    try:
        assert wait_for(lambda: len(_tokens(robot_session)) == 8, 10.0), _tokens(robot_session)
        parsed = [TOKEN_RE.match(t) for t in _tokens(robot_session)]
        assert all(parsed), _tokens(robot_session)
        kinds = sorted(p["kind"] for p in parsed)
        assert kinds == ["MP", "MP", "MP", "MS", "MS", "MS", "NN", "SS"]
        zid = str(session.info.zid())
        for p in parsed:
            assert (p["domain"], p["zid"], p["nid"], p["enclave"], p["ns"], p["node"]) == (
                "0",
                zid,
                "0",
                "%",
                "%",
                "grasp_ros2",
            )
        assert len({p["id"] for p in parsed if p["kind"] != "NN"}) == 7  # one id per entity
        node_tok = next(p for p in parsed if p["kind"] == "NN")
        assert node_tok["id"] == node_tok["nid"] and node_tok["topic"] is None
        by_topic = {p["topic"]: p for p in parsed if p["topic"]}
        assert by_topic["%grasps"]["type"] == "fuzzygrasp_interfaces::msg::dds_::GraspArray_"
        assert by_topic["%grasps"]["hash"] == robot.HASHES[GRASP_ARRAY]
        assert by_topic["%grasps%poses"]["type"] == "geometry_msgs::msg::dds_::PoseArray_"
        assert by_topic["%grasps%markers"]["hash"] == robot.HASHES["visualization_msgs/msg/MarkerArray"]
        assert by_topic["%plan_grasps"]["type"] == "fuzzygrasp_interfaces::srv::dds_::PlanGrasps_"
        assert by_topic["%plan_grasps"]["hash"] == robot.HASHES["fuzzygrasp_interfaces/srv/PlanGrasps"]
        assert by_topic["%camera%camera%color%image_raw"]["kind"] == "MS"
        assert by_topic["%camera%camera%color%image_raw"]["qos"] == "2::,5:,:,:,,"  # best effort, keep last 5
        assert by_topic["%grasps"]["qos"] == "::,10:,:,:,,"  # reliable, volatile, keep last 10
    finally:
        node.close()
        session.close()
    assert wait_for(lambda: _tokens(robot_session) == [], 10.0), _tokens(robot_session)


def test_bad_frames_are_logged_and_skipped_and_the_node_goes_on(node, robot_session, msgs, scene, caplog):
    outputs = Outputs(robot_session, msgs.ts)
    camera = Camera(robot_session, msgs, scene)
    _until_planned(camera, outputs, 1_000_000_000)  # routes are up
    planned = node.stats.frames_planned
    s, m = scene, msgs
    gray = s.rgb[:, :, 0].copy()
    small = s.rgb[::2, ::2].copy()
    bad = {
        "color.encoding": dict(color=m.image(gray, "mono8", 2_000_000_000)),
        "color.step": dict(color=m.image(s.rgb, "rgb8", 2_100_000_000, step=s.intrinsics.width * 3 - 6)),
        "color.width": dict(color=m.image(small, "rgb8", 2_200_000_000)),
        "camera_info.distortion_model": dict(
            info=m.camera_info(s.intrinsics, 2_300_000_000, d=[0.05, -0.1, 0.0, 0.0, 0.0])
        ),
    }
    with caplog.at_level(logging.WARNING, logger="fuzzygrasp.ros2"):
        for i, kw in enumerate(bad.values()):
            stamp = 2_000_000_000 + i * 100_000_000
            # the bad message replaces its stream's message of a frame that is otherwise good
            camera.frame(stamp, **{k: v for k, v in kw.items()})
            assert wait_for(lambda n=i: node.stats.frames_skipped == n + 1, 10.0), (i, node.stats)
        camera.put("color", m.image(s.rgb, "rgb8", 3_000_000_000), with_attachment=False)
        camera.pubs["depth"].put(b"\x00\x01\x00\x00garbage", attachment=robot.attachment(999))
        assert wait_for(lambda: sum("dropped a sample" in r.getMessage() for r in caplog.records) >= 2, 10.0), (
            caplog.text
        )
    text = caplog.text
    for field in bad:
        assert f"{field}:" in text, (field, text)
    assert "attachment missing" in text and "not a sensor_msgs/msg/Image" in text
    stamp = 4_000_000_000
    camera.frame(stamp)
    assert len(outputs.for_stamp(stamp, 20.0)) == 3  # still planning
    assert wait_for(lambda: node.stats.frames_planned == planned + 1, 5.0)
    assert node.stats.frames_skipped == len(bad)


def test_a_frame_arriving_while_planning_replaces_the_waiting_one(router, grasp_client, robot_session, msgs, scene):
    gate, entered = threading.Event(), threading.Event()

    def plan_after_gate(req):
        entered.set()
        gate.wait(20.0)
        return grasp_client.plan_request(req, deadline_s=20.0)

    session = zenoh.open(robot.config("client", connect=[router[1]]))
    node = GraspNode(session, plan_after_gate).start()
    outputs = Outputs(robot_session, msgs.ts)
    camera = Camera(robot_session, msgs, scene)
    try:
        assert wait_for(lambda: len(_tokens(robot_session)) == 8, 10.0)
        first = 10_000_000_000
        for i in range(30):  # until one frame is being planned (routes may take a moment)
            camera.frame(first + i)
            if entered.wait(0.3):
                break
        assert entered.is_set()
        stamps = [20_000_000_000 + i * 33_000_000 for i in range(4)]
        for st in stamps:
            camera.frame(st)
        assert wait_for(lambda: node.stats.frames_paired >= 5, 10.0)
        gate.set()
        newest = outputs.for_stamp(stamps[-1], 30.0)
        assert len(newest) == 3  # the newest frame is planned...
        assert wait_for(lambda: node.frames_dropped >= 3, 5.0)  # ...the three before it were dropped
        assert wait_for(lambda: node.stats.frames_planned == 2, 5.0), node.stats
        answer = newest["/grasps"][0]
        assert answer.frame_sequence == camera.color_seq[stamps[-1]]
        assert answer.frames_dropped == 3  # and it says so
    finally:
        gate.set()
        node.close()
        session.close()


def test_with_two_in_flight_an_older_result_never_follows_a_newer_one(router, grasp_client, robot_session, msgs, scene):
    gate, entered = threading.Event(), threading.Event()
    calls = []

    def first_call_waits(req):
        calls.append(req.request_id)
        if len(calls) == 1:
            entered.set()
            gate.wait(20.0)
        return grasp_client.plan_request(req, deadline_s=20.0)

    session = zenoh.open(robot.config("client", connect=[router[1]]))
    node = GraspNode(session, first_call_waits, NodeOptions(in_flight=2)).start()
    outputs = Outputs(robot_session, msgs.ts)
    camera = Camera(robot_session, msgs, scene)
    try:
        assert wait_for(lambda: len(_tokens(robot_session)) == 8, 10.0)
        first = 30_000_000_000
        for i in range(30):  # until the first frame is held in planning
            camera.frame(first + i)
            if entered.wait(0.3):
                break
        assert entered.is_set()
        held = first + i
        before = node.stats.frames_paired
        newer = 40_000_000_000
        camera.frame(newer)
        got = outputs.for_stamp(newer, 30.0)
        assert len(got) == 3  # planned beside the held frame
        assert got["/grasps"][0].frames_dropped == before  # the held frame (and any before it) count as dropped
        gate.set()
        assert wait_for(lambda: node.stats.frames_superseded == 1, 20.0), node.stats
        assert outputs.for_stamp(held, 2.0) == {}  # the older result was not published after the newer one
        assert node.stats.frames_planned == 1
    finally:
        gate.set()
        node.close()
        session.close()


def test_background_topics_go_with_every_frame(router, grasp_client, robot_session, msgs, scene):
    bg_topics = {"color": "/table/empty/color", "depth": "/table/empty/depth"}
    requests = []

    def recording(req):
        requests.append(req)
        return grasp_client.plan_request(req, deadline_s=20.0)

    topics = Topics(background_color=bg_topics["color"], background_depth=bg_topics["depth"])
    session = zenoh.open(robot.config("client", connect=[router[1]]))
    node = GraspNode(session, recording, NodeOptions(topics=topics)).start()
    outputs = Outputs(robot_session, msgs.ts)
    camera = Camera(robot_session, msgs, scene)
    bg_pubs = {k: robot_session.declare_publisher(robot.key(t, "sensor_msgs/msg/Image")) for k, t in bg_topics.items()}
    try:
        assert wait_for(lambda: len(_tokens(robot_session)) == 10, 10.0), _tokens(robot_session)  # two more MS
        bg_stamp = 50_000_000_000
        bg_depth_mm = np.round(scene.background_depth_m * 1000).astype(np.uint16)
        stamp = None
        for i in range(20):  # the background first, then frames, until a frame is planned with it
            bg_pubs["depth"].put(
                msgs.cdr(msgs.image(bg_depth_mm, "16UC1", bg_stamp), "sensor_msgs/msg/Image"),
                attachment=robot.attachment(i + 1),
            )
            bg_pubs["color"].put(
                msgs.cdr(msgs.image(scene.background_rgb, "rgb8", bg_stamp), "sensor_msgs/msg/Image"),
                attachment=robot.attachment(i + 1),
            )
            stamp = bg_stamp + (i + 1) * 33_000_000
            camera.frame(stamp)
            if len(outputs.for_stamp(stamp, 3.0)) == 3 and requests[-1].background_rgb is not None:
                break
        else:
            raise AssertionError(f"no frame was planned with the background ({len(requests)} requests)")
        req = requests[-1]
        assert req.background_depth is not None
        assert (req.background_rgb.width, req.background_rgb.height) == (
            scene.intrinsics.width,
            scene.intrinsics.height,
        )
        got = np.frombuffer(req.background_depth.data, np.uint16).reshape(scene.intrinsics.height, -1)
        assert np.array_equal(got, bg_depth_mm)  # the empty table's depth, as published
    finally:
        node.close()
        session.close()


def test_topics_refuse_half_a_background_and_bad_names():
    with pytest.raises(ValueError, match="background_depth"):
        Topics(background_color="/table/color")
    with pytest.raises(ValueError, match="fully qualified"):
        Topics(background_color="table", background_depth="/table/depth")


def test_node_options_refuse_bad_values():
    for kw, field in [
        (dict(in_flight=0), "in_flight"),
        (dict(domain_id=233), "domain_id"),
        (dict(depth_scale_m=0.0), "depth_scale_m"),
        (dict(max_grasps=-1), "max_grasps"),
    ]:
        with pytest.raises(ValueError, match=field):
            NodeOptions(**kw)


def _start_cli(*args: str) -> subprocess.Popen:
    """grasp-ros2 in a subprocess, its stdout and stderr piped as text."""
    return subprocess.Popen(
        [sys.executable, "-m", "fuzzygrasp.client.ros2", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_cli_joins_the_graph_and_leaves_on_sigterm(router, service, robot_session):
    graph = ["--connect", router[1], "--domain", "3", "--node-name", "arm_grasps", "--namespace", "/robot1"]
    proc = _start_cli(*graph, "--service", service.zenoh_url)
    try:
        line = proc.stdout.readline()
        assert line.startswith("ready node=/robot1/arm_grasps domain=3 zid="), (line, proc.stderr.read())

        def tokens():
            return [str(r.ok.key_expr) for r in robot_session.liveliness().get("@ros2_lv/3/**", timeout=2.0) if r.ok]

        assert wait_for(lambda: len(tokens()) == 8, 10.0), tokens()
        assert any(t.endswith("/NN/%/%robot1/arm_grasps") for t in tokens())
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(20) == 0
        assert wait_for(lambda: tokens() == [], 10.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


def test_one_router_carries_the_ros_graph_and_the_planning_service(router, robot_session, msgs, scene):
    """rmw_zenohd and grasp-service both default to port 7447: on one host the service joins the ROS router."""
    if not service_available():
        pytest.skip("the planning service is not installed")
    attached = ServiceProcess(
        workers=1,
        http=False,
        zenoh_connect=[router[1]],
        extra_args=["--zenoh-mode", "client", "--zenoh-listen", ""],  # no port of its own
    )
    with attached:
        proc = _start_cli("--connect", router[1], "--service", f"zenoh://{router[1]}?mode=client", "--domain", "4")
        try:
            line = proc.stdout.readline()
            assert line.startswith("ready node=/grasp_ros2 domain=4"), (line, proc.stderr.read())
            tokens = robot_session.liveliness().get
            assert wait_for(
                lambda: any("/SS/" in str(r.ok.key_expr) for r in tokens("@ros2_lv/4/**", timeout=2.0) if r.ok), 10.0
            )
            replies = _call(robot_session, msgs, scene, domain=4)
            resp = msgs.ts.deserialize_cdr(
                replies[0].ok.payload.to_bytes(), "fuzzygrasp_interfaces/msg/TestPlanGraspsResponse"
            )
            assert resp.success and len(resp.grasps.grasps) >= 1, resp
        finally:
            proc.send_signal(signal.SIGTERM)
            assert proc.wait(20) == 0


def test_cli_without_a_router_exits_2(service):
    from fuzzygrasp.client.testing import free_port

    out = subprocess.run(
        [sys.executable, "-m", "fuzzygrasp.client.ros2", "--connect", f"tcp/127.0.0.1:{free_port()}"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and "rmw_zenohd" in out.stderr
