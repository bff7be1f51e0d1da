"""A ROS 2 node over a plain zenoh session, declared the way rmw_zenoh declares one (see :mod:`.wire`).

:class:`RosNode` owns the node's liveliness token and, per entity, its zenoh declaration and token:
publishers put CDR with the attachment (sequence number from 1, source timestamp, the entity's GID);
subscriptions hand decoded messages with their attachment to a callback; services are queryables
declared complete. What rmw_zenoh drops, this drops too, with a log line: a sample without an
rmw_zenoh attachment, a payload that does not decode. Callbacks run on zenoh's threads and must not
block; an exception in one is logged, never raised into zenoh.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import zenoh

from fuzzygrasp.client.ros2.types import TypeInfo, deserialize, serialize, type_info
from fuzzygrasp.client.ros2.wire import (
    Attachment,
    AttachmentError,
    EntityKind,
    Qos,
    entity_token,
    gid_of,
    node_token,
    topic_key,
)

__all__ = ["RosNode", "Publisher", "LogThrottle", "SENSOR_QOS", "DEFAULT_QOS", "SERVICE_QOS"]

log = logging.getLogger("fuzzygrasp.ros2")

#: rclcpp's SensorDataQoS (best effort, keep last 5): matches any publisher's reliability.
SENSOR_QOS = Qos(reliability=2, depth=5)
#: rclcpp's default publisher QoS (reliable, volatile, keep last 10).
DEFAULT_QOS = Qos()
#: rmw_qos_profile_services_default (reliable, volatile, keep last 10).
SERVICE_QOS = Qos()


def now_ns() -> int:
    return time.time_ns()


class LogThrottle:
    """Log each distinct message at most once per ``period_s`` (a bad camera at 30 Hz logs once, not 30 times)."""

    def __init__(self, period_s: float = 5.0) -> None:
        self.period_s = period_s
        self._last: dict[str, tuple[float, int]] = {}
        self._lock = threading.Lock()

    def warning(self, key: str, msg: str) -> None:
        t = time.monotonic()
        with self._lock:
            last, suppressed = self._last.get(key, (-1e18, 0))
            if t - last < self.period_s:
                self._last[key] = (last, suppressed + 1)
                return
            self._last[key] = (t, 0)
        log.warning("%s%s", msg, f" ({suppressed} more like it since)" if suppressed else "")


class Publisher:
    """One ROS 2 publisher: ``publish(msg)`` serialises, attaches and puts."""

    def __init__(self, session: Any, key: str, token: str, ros_type: str) -> None:
        self.key, self.token, self.ros_type = key, token, ros_type
        self.gid = gid_of(token)
        self._seq = itertools.count(1)
        self._lock = threading.Lock()
        self._pub = session.declare_publisher(
            key, congestion_control=zenoh.CongestionControl.DROP, reliability=zenoh.Reliability.RELIABLE
        )
        self._token = session.liveliness().declare_token(token)

    def publish(self, msg: object) -> int:
        """Put ``msg``; returns its sequence number."""
        payload = serialize(msg, self.ros_type)
        with self._lock:
            seq = next(self._seq)
            self._pub.put(payload, attachment=Attachment(seq, now_ns(), self.gid).encode())
        return seq

    def close(self) -> None:
        self._token.undeclare()
        self._pub.undeclare()


class RosNode:
    """A node ``namespace/name`` in ROS domain ``domain_id`` on ``session`` (which it does not close)."""

    def __init__(self, session: Any, domain_id: int, name: str, namespace: str = "/") -> None:
        self.session, self.domain_id, self.name, self.namespace = session, int(domain_id), name, namespace
        self.zid = str(session.info.zid())
        self.node_id = 0
        self._ids = itertools.count(1)
        self.token = node_token(self.domain_id, self.zid, self.node_id, namespace, name)
        self._decls: list[Any] = [session.liveliness().declare_token(self.token)]
        self._publishers: list[Publisher] = []
        self.tokens: list[str] = [self.token]
        self.throttle = LogThrottle()

    def _entity(self, kind: EntityKind, name: str, ti: TypeInfo, qos: Qos) -> tuple[str, str]:
        key = topic_key(self.domain_id, name, ti)
        token = entity_token(
            self.domain_id, self.zid, self.node_id, next(self._ids), kind, self.namespace, self.name, name, ti, qos
        )
        self.tokens.append(token)
        return key, token

    def publisher(self, topic: str, ros_type: str, qos: Qos = DEFAULT_QOS) -> Publisher:
        key, token = self._entity(EntityKind.PUBLISHER, topic, type_info(ros_type), qos)
        pub = Publisher(self.session, key, token, ros_type)
        self._publishers.append(pub)
        return pub

    def subscription(
        self, topic: str, ros_type: str, callback: Callable[[Any, Attachment], None], qos: Qos = SENSOR_QOS
    ) -> str:
        """Subscribe; ``callback(msg, attachment)`` runs on a zenoh thread. Returns the key expression."""
        key, token = self._entity(EntityKind.SUBSCRIPTION, topic, type_info(ros_type), qos)

        def on_sample(sample: Any) -> None:
            try:
                att = sample.attachment
                attachment = Attachment.decode(None if att is None else att.to_bytes())
            except AttachmentError as e:
                self.throttle.warning(f"att:{topic}", f"dropped a sample on {topic}: attachment {e}")
                return
            try:
                msg = deserialize(sample.payload.to_bytes(), ros_type)
            except Exception as e:  # rosbags raises assorted errors on bad CDR
                self.throttle.warning(
                    f"cdr:{topic}", f"dropped a sample on {topic}: not a {ros_type} ({type(e).__name__}: {e})"
                )
                return
            try:
                callback(msg, attachment)
            except Exception:
                log.exception("callback of %s failed", topic)

        self._decls.append(self.session.declare_subscriber(key, on_sample))
        self._decls.append(self.session.liveliness().declare_token(token))
        return key

    def service(self, name: str, ros_type: str, on_query: Callable[[Any], None], qos: Qos = SERVICE_QOS) -> str:
        """Serve ``name``: a complete queryable; ``on_query(query)`` runs on a zenoh thread. Returns the key."""
        key, token = self._entity(EntityKind.SERVICE, name, type_info(ros_type), qos)

        def handler(query: Any) -> None:
            try:
                on_query(query)
            except Exception:
                log.exception("service %s failed on a query", name)

        self._decls.append(self.session.declare_queryable(key, handler, complete=True))
        self._decls.append(self.session.liveliness().declare_token(token))
        return key

    def close(self) -> None:
        """Undeclare every entity and token (the node leaves the ROS graph)."""
        for pub in self._publishers:
            pub.close()
        for d in reversed(self._decls):
            try:
                d.undeclare()
            except Exception:  # the session may already be closing
                pass
        self._publishers.clear()
        self._decls.clear()
