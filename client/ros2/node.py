"""The grasp-ros2 node: camera topics in, grasps out on three topics, and the /plan_grasps service.

:class:`GraspNode` subscribes to colour, aligned depth and camera info, pairs them by stamp, and
plans the newest frame (a frame that arrives while one is planned replaces any frame still waiting:
stale frames are dropped, never queued). Each planned frame is published, in the colour image's
``frame_id`` and stamp, as a ``GraspArray``, a ``PoseArray`` (ranked) and a ``MarkerArray``. With
background topics (the empty table, colour and depth of one stamp), the newest such pair goes with
every frame, so the planner subtracts it as the paper does; the
``GraspArray`` names the colour image's sequence number and counts the frames paired since the
previous one that got no grasps (replaced while waiting, refused or failed), as the SDK's streams count.
With ``in_flight`` > 1, that many newest frames are planned at once (replicas and workers then raise
the rate); a result that comes back after a newer frame's is not published (``frames_superseded``).
The service answers each call that carries an rmw_zenoh attachment, echoing its sequence number
and GID; a call without one is refused with an error reply and a log line. Bad frames and calls are
logged (``fuzzygrasp.ros2``) and skipped; nothing a robot sends stops the node.

Planning goes through one function, ``plan(PlanRequest) -> PlanResponse`` (the SDK's
``GraspClient.plan_request``, so replicas scale it): a streaming input can replace it there.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from fuzzygrasp.client.errors import GraspError, PlanningError, TransportError
from fuzzygrasp.client.ros2.convert import (
    FrameInputs,
    Ros2InputError,
    grasp_array,
    marker_array,
    plan_request,
    pose_array,
    stamp_ns,
)
from fuzzygrasp.client.ros2.pairing import LatestSlot, Paired, StampPairer
from fuzzygrasp.client.ros2.rmw import DEFAULT_QOS, RosNode, now_ns
from fuzzygrasp.client.ros2.types import (
    CAMERA_INFO,
    GRASP_ARRAY,
    IMAGE,
    MARKER_ARRAY,
    PLAN_GRASPS,
    POSE_ARRAY,
    deserialize,
    new,
    serialize,
)
from fuzzygrasp.client.ros2.wire import Attachment, AttachmentError, check_name
from fuzzygrasp.client.schema import GripperSpec, PlanRequest, PlanResponse

__all__ = ["Topics", "NodeOptions", "GraspNode", "PlanFn"]

log = logging.getLogger("fuzzygrasp.ros2")

PlanFn = Callable[[PlanRequest], PlanResponse]

REALSENSE_COLOR = "/camera/camera/color/image_raw"
REALSENSE_DEPTH = "/camera/camera/aligned_depth_to_color/image_raw"
REALSENSE_INFO = "/camera/camera/color/camera_info"
SERVICE_QUEUE = 8


class Received(NamedTuple):
    """A message with the publication sequence number of its sample's attachment."""

    msg: Any
    sequence_number: int


@dataclass(frozen=True)
class Topics:
    """Topic and service names; the inputs default to the RealSense ROS 2 driver's (realsense2_camera 4.5x).

    ``background_color`` / ``background_depth``: the empty table's images, both or neither ("" = none).
    """

    color: str = REALSENSE_COLOR
    depth: str = REALSENSE_DEPTH
    camera_info: str = REALSENSE_INFO
    grasps: str = "/grasps"
    poses: str = "/grasps/poses"
    markers: str = "/grasps/markers"
    service: str = "/plan_grasps"
    background_color: str = ""
    background_depth: str = ""

    def __post_init__(self) -> None:
        for name in ("color", "depth", "camera_info", "grasps", "poses", "markers", "service"):
            check_name(getattr(self, name), name.replace("_", " "))
        if bool(self.background_color) != bool(self.background_depth):
            missing = "background_depth" if self.background_color else "background_color"
            raise ValueError(f"{missing} topic is empty: give both background topics or neither")
        for name in ("background_color", "background_depth"):
            if getattr(self, name):
                check_name(getattr(self, name), name.replace("_", " "))


@dataclass(frozen=True)
class NodeOptions:
    """How the node joins the graph and plans. ``max_grasps`` 0: publish every grasp the service returns.

    ``in_flight``: frames planned at once (1..32); more than the service's planners only queues.
    """

    domain_id: int = 0
    node_name: str = "grasp_ros2"
    namespace: str = "/"
    topics: Topics = field(default_factory=Topics)
    depth_scale_m: float = 0.001
    stamp_slop_s: float = 0.0
    ignore_distortion: bool = False
    gripper: GripperSpec | None = None
    params: dict[str, Any] = field(default_factory=dict)
    max_grasps: int = 0
    in_flight: int = 1

    def __post_init__(self) -> None:
        if not 0 <= self.domain_id <= 232:
            raise ValueError(f"domain_id must be 0..232 (ROS_DOMAIN_ID), got {self.domain_id}")
        if not self.depth_scale_m > 0:
            raise ValueError(f"depth_scale_m must be > 0, got {self.depth_scale_m}")
        if not self.stamp_slop_s >= 0:
            raise ValueError(f"stamp_slop_s must be >= 0, got {self.stamp_slop_s}")
        if self.max_grasps < 0:
            raise ValueError(f"max_grasps must be >= 0, got {self.max_grasps}")
        if not 1 <= self.in_flight <= 32:
            raise ValueError(f"in_flight must be 1..32, got {self.in_flight}")


@dataclass
class NodeStats:
    """Counters since start (counted under a lock; read them from any thread)."""

    frames_paired: int = 0
    frames_planned: int = 0
    frames_skipped: int = 0
    frames_superseded: int = 0
    plan_errors: int = 0
    service_calls: int = 0
    service_refused: int = 0
    last_plan_ms: float = 0.0


class GraspNode:
    """The node on an open zenoh ``session`` (not closed by it); ``start()`` declares everything, ``close()`` undoes it.

    Example::

        with GraspClient("zenoh://tcp/127.0.0.1:7448") as gc, zenoh.open(cfg) as session:
            node = GraspNode(session, lambda req: gc.plan_request(req, deadline_s=2.0)).start()
    """

    def __init__(self, session: Any, plan: PlanFn, options: NodeOptions | None = None) -> None:
        self.session = session
        self.plan = plan
        self.options = options or NodeOptions()
        self.stats = NodeStats()
        self._stats_lock = threading.Lock()
        self._service_key = ""
        self.node: RosNode | None = None
        slop_ns = int(round(self.options.stamp_slop_s * 1e9))
        self._pairer = StampPairer(slop_ns)
        self._background_pairer = StampPairer(slop_ns, needs_info=False)
        self._background: Paired | None = None  # the newest empty-table pair (camera_info None)
        self._frames: LatestSlot[tuple[int, Paired]] = LatestSlot()  # (frame number from 1, frame)
        self._frame_count = 0
        self._last_answered = 0  # the frame number of the last GraspArray published
        self._publish_lock = threading.Lock()
        self._queries: queue.Queue[Any] = queue.Queue(SERVICE_QUEUE)
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def _count(self, name: str) -> None:
        with self._stats_lock:
            setattr(self.stats, name, getattr(self.stats, name) + 1)

    @property
    def frames_dropped(self) -> int:
        return self._frames.dropped

    def start(self) -> GraspNode:
        o, t = self.options, self.options.topics
        node = self.node = RosNode(self.session, o.domain_id, o.node_name, o.namespace)
        self._pub_grasps = node.publisher(t.grasps, GRASP_ARRAY)
        self._pub_poses = node.publisher(t.poses, POSE_ARRAY)
        self._pub_markers = node.publisher(t.markers, MARKER_ARRAY)
        node.subscription(
            t.color,
            IMAGE,
            lambda m, a: self._offer(self._pairer.add_color(stamp_ns(m.header), Received(m, a.sequence_number))),
        )
        node.subscription(t.depth, IMAGE, lambda m, _a: self._offer(self._pairer.add_depth(stamp_ns(m.header), m)))
        node.subscription(
            t.camera_info, CAMERA_INFO, lambda m, _a: self._offer(self._pairer.add_camera_info(stamp_ns(m.header), m))
        )
        if t.background_color:
            bg = self._background_pairer
            node.subscription(
                t.background_color,
                IMAGE,
                lambda m, _a: self._set_background(bg.add_color(stamp_ns(m.header), m)),
                DEFAULT_QOS,
            )
            node.subscription(
                t.background_depth,
                IMAGE,
                lambda m, _a: self._set_background(bg.add_depth(stamp_ns(m.header), m)),
                DEFAULT_QOS,
            )
        self._service_key = node.service(t.service, PLAN_GRASPS, self._on_query)
        loops = [(self._plan_loop, f"grasp-ros2-plan-{i}") for i in range(self.options.in_flight)]
        for target, name in [*loops, (self._serve_loop, "grasp-ros2-service")]:
            th = threading.Thread(target=target, name=name, daemon=True)
            th.start()
            self._threads.append(th)
        return self

    # -- topics ---------------------------------------------------------------------------------

    def _offer(self, frame: Paired | None) -> None:
        if frame is not None:
            with self._stats_lock:  # numbered and put under one lock: numbers rise in the slot
                self.stats.frames_paired += 1
                self._frame_count += 1
                self._frames.put((self._frame_count, frame))

    def _set_background(self, pair: Paired | None) -> None:
        if pair is not None:
            self._background = pair  # one reference swap: a frame sees the old pair or the new one
            log.info("background set from stamp %d ns", pair.stamp_ns)

    def _plan_loop(self) -> None:
        while not self._stop.is_set():
            taken = self._frames.take(0.2)
            if taken is not None:
                self._plan_frame(*taken)

    def _request(self, inputs: FrameInputs) -> PlanRequest:
        o = self.options
        return plan_request(
            inputs,
            depth_scale_m=o.depth_scale_m,
            ignore_distortion=o.ignore_distortion,
            gripper=o.gripper,
            params=o.params,
        )

    def _plan_frame(self, number: int, frame: Paired) -> None:
        assert self.node is not None
        throttle = self.node.throttle
        color: Received = frame.color
        bg = self._background
        try:
            req = self._request(
                FrameInputs(
                    color.msg,
                    frame.depth,
                    frame.camera_info,
                    None if bg is None else bg.color,
                    None if bg is None else bg.depth,
                )
            )
        except Ros2InputError as e:
            self._count("frames_skipped")
            throttle.warning(f"frame:{e.field}", f"skipped a frame (stamp {frame.stamp_ns} ns): {e.field}: {e.message}")
            return
        t0 = time.perf_counter()
        try:
            resp = self.plan(req)
        except GraspError as e:
            self._count("plan_errors")
            throttle.warning(
                f"plan:{type(e).__name__}", f"planning failed for a frame (stamp {frame.stamp_ns} ns): {e}"
            )
            return
        self.stats.last_plan_ms = (time.perf_counter() - t0) * 1e3
        header, n = color.msg.header, self.options.max_grasps
        with self._publish_lock:  # the three topics of one frame go out together, frames in order
            if number < self._last_answered:
                self._count("frames_superseded")  # counted in the newer frame's frames_dropped
                return
            dropped, self._last_answered = number - self._last_answered - 1, number
            self._pub_grasps.publish(
                grasp_array(resp, header, n, frame_sequence=color.sequence_number, frames_dropped=dropped)
            )
            self._pub_poses.publish(pose_array(resp, header, n))
            self._pub_markers.publish(marker_array(resp, header, self.options.gripper, n))
        self._count("frames_planned")

    # -- service --------------------------------------------------------------------------------

    def _on_query(self, query: Any) -> None:
        try:
            self._queries.put_nowait(query)
        except queue.Full:
            self._count("service_refused")
            query.reply_err(f"busy: {SERVICE_QUEUE} calls already wait; call again")
            query.drop()

    def _serve_loop(self) -> None:
        while not self._stop.is_set():
            try:
                query = self._queries.get(timeout=0.2)
            except queue.Empty:
                continue
            try:
                self._serve(query)
            except Exception:
                log.exception("%s: a call failed", self.options.topics.service)
            finally:
                query.drop()

    def _refuse(self, query: Any, reason: str) -> None:
        self._count("service_refused")
        assert self.node is not None
        self.node.throttle.warning(f"srv:{reason[:40]}", f"refused a call of {self.options.topics.service}: {reason}")
        query.reply_err(f"refused: {reason}")

    def _serve(self, query: Any) -> None:
        raw_att = query.attachment
        try:
            att = Attachment.decode(None if raw_att is None else raw_att.to_bytes())
        except AttachmentError as e:
            self._refuse(query, f"attachment {e}")
            return
        payload = query.payload
        try:
            req = deserialize(b"" if payload is None else payload.to_bytes(), PLAN_GRASPS + "_Request")
        except Exception as e:
            self._refuse(query, f"the request is not a {PLAN_GRASPS}_Request ({type(e).__name__})")
            return
        self._count("service_calls")
        header = req.color.header
        grasps, error = grasp_array(None, header), ("", "", "")
        try:
            resp = self.plan(
                self._request(
                    FrameInputs(req.color, req.depth, req.camera_info, req.background_color, req.background_depth)
                )
            )
            grasps = grasp_array(resp, header, self.options.max_grasps)
        except Ros2InputError as e:
            error = ("invalid_field", e.field, e.message)
        except PlanningError as e:
            error = (e.code, e.field or "", e.error.message)
        except TransportError as e:
            error = ("unavailable", "", str(e))
        if error[0]:
            log.warning("%s answered an error: %s [%s] %s", self.options.topics.service, *error)
        out = new(
            PLAN_GRASPS + "_Response",
            grasps=grasps,
            success=not error[0],
            error_code=error[0],
            error_field=error[1],
            error_message=error[2],
        )
        query.reply(
            self._service_key,
            serialize(out, PLAN_GRASPS + "_Response"),
            attachment=Attachment(att.sequence_number, now_ns(), att.gid).encode(),
        )

    # -- lifecycle ------------------------------------------------------------------------------

    def close(self) -> None:
        """Stop planning and serving, then leave the graph (every token undeclared)."""
        self._stop.set()
        self._frames.close()
        for th in self._threads:
            th.join(5.0)
        self._threads.clear()
        if self.node is not None:
            self.node.close()
            self.node = None

    def __enter__(self) -> GraspNode:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.close()
