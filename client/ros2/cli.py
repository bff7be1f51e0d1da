"""``grasp-ros2``: join a ROS 2 (rmw_zenoh) domain through its router and serve grasps; no ROS install.

The node's zenoh session is a client of the robot's router (``rmw_zenohd``, tcp/127.0.0.1:7447 by
default), multicast scouting off, listening nowhere. Planning goes through the SDK to ``--service``
(``zenoh`` = the SDK's default, a peer session to tcp/127.0.0.1:7447; or ``zenoh://ENDPOINT``,
``http://HOST:PORT``). rmw_zenohd and grasp-service both default to port 7447: on one host, either
attach grasp-service to the ROS router (``--zenoh-mode client --zenoh-connect tcp/127.0.0.1:7447
--zenoh-listen ''``; then the default ``--service zenoh`` reaches it through the router), or give it
its own port (``--zenoh-listen tcp/127.0.0.1:7448`` and ``--service zenoh://tcp/127.0.0.1:7448``).
Prints ``ready node=... domain=... zid=...`` on stdout once declared; SIGTERM/SIGINT leave the graph
and exit 0. Exit 2: bad arguments or no router. ``--export-interfaces DIR`` writes the interface
package into a colcon workspace instead (a robot needs it for ``ros2 topic echo /grasps``).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

__all__ = ["main", "build_parser", "export_interfaces", "session_config"]

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"


def build_parser() -> argparse.ArgumentParser:
    from fuzzygrasp.client.ros2.node import Topics  # noqa: PLC0415 - keep --help fast

    t = Topics()
    p = argparse.ArgumentParser(
        prog="grasp-ros2",
        description="Serve grasps to ROS 2 robots over rmw_zenoh's wire format (Jazzy and newer), no ROS install.",
    )
    g = p.add_argument_group("ROS 2 graph")
    g.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"the robot's zenoh router (rmw_zenohd), repeatable; default {DEFAULT_ROUTER}",
    )
    g.add_argument(
        "--domain",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID (default: the ROS_DOMAIN_ID environment variable, else 0)",
    )
    g.add_argument("--node-name", default="grasp_ros2", help="node name (default grasp_ros2)")
    g.add_argument("--namespace", default="/", help="node namespace (default /)")
    g.add_argument("--zenoh-config", default=None, metavar="PATH", help="zenoh json5 config to start from (TLS...)")
    g = p.add_argument_group("topics (fully qualified names)")
    g.add_argument("--color-topic", default=t.color, help=f"sensor_msgs/msg/Image colour (default {t.color})")
    g.add_argument("--depth-topic", default=t.depth, help=f"aligned depth, 16UC1 or 32FC1 (default {t.depth})")
    g.add_argument("--camera-info-topic", default=t.camera_info, help=f"colour CameraInfo (default {t.camera_info})")
    g.add_argument("--grasps-topic", default=t.grasps, help=f"GraspArray out (default {t.grasps})")
    g.add_argument("--poses-topic", default=t.poses, help=f"PoseArray out (default {t.poses})")
    g.add_argument("--markers-topic", default=t.markers, help=f"MarkerArray out (default {t.markers})")
    g.add_argument("--service-name", default=t.service, help=f"PlanGrasps service (default {t.service})")
    g.add_argument(
        "--background-color-topic",
        default="",
        help="the empty table's colour image, planned with every frame (default none; needs the depth one too)",
    )
    g.add_argument(
        "--background-depth-topic", default="", help="the empty table's aligned depth, same stamp as its colour"
    )
    g = p.add_argument_group("planning")
    g.add_argument(
        "--service",
        default="zenoh",
        metavar="ADDR",
        help="the planning service, as GraspClient takes it: zenoh, zenoh://ENDPOINT[?mode=client], http://HOST:PORT",
    )
    g.add_argument("--deadline-s", type=float, default=2.0, help="per-frame planning deadline, seconds (default 2)")
    g.add_argument("--depth-scale-m", type=float, default=0.001, help="metres per 16UC1 unit (default 0.001: mm)")
    g.add_argument(
        "--stamp-slop-ms", type=float, default=0.0, help="pair colour and depth this far apart (default 0: equal)"
    )
    g.add_argument(
        "--ignore-distortion",
        action="store_true",
        help="plan images with a non-pinhole CameraInfo as if pinhole (default: refuse them, logged)",
    )
    g.add_argument("--max-grasps", type=int, default=0, help="publish at most N grasps per frame (default 0: all)")
    g.add_argument(
        "--in-flight",
        type=int,
        default=1,
        metavar="N",
        help="plan the N newest frames at once, up to the service's planner workers x replicas (default 1)",
    )
    g.add_argument("--params", default="{}", help="planner parameters as JSON, e.g. '{\"k_max\": 4}'")
    p.add_argument("--log-level", default="info", choices=("debug", "info", "warning", "error"))
    p.add_argument(
        "--export-interfaces",
        metavar="DIR",
        default=None,
        help="write the fuzzygrasp_interfaces package (msg, srv, package.xml, CMakeLists.txt) into DIR "
        "(e.g. ~/ros2_ws/src) for colcon build, then exit",
    )
    return p


def export_interfaces(directory: str) -> str:
    """Write the shipped interface package to ``directory/fuzzygrasp_interfaces``; returns that path."""
    from pathlib import Path  # noqa: PLC0415

    from fuzzygrasp.client.ros2.types import INTERFACE_PACKAGE, interface_files  # noqa: PLC0415

    root = Path(directory).expanduser() / INTERFACE_PACKAGE
    for rel, text in interface_files().items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return str(root)


def session_config(endpoints: Sequence[str], config_path: str | None = None) -> Any:
    """A zenoh client-mode config: connect to ``endpoints``, listen nowhere, multicast scouting off."""
    import zenoh  # noqa: PLC0415

    cfg = zenoh.Config.from_file(config_path) if config_path else zenoh.Config()
    cfg.insert_json5("mode", json.dumps("client"))
    cfg.insert_json5("connect/endpoints", json.dumps(list(endpoints)))
    cfg.insert_json5("listen/endpoints", json.dumps([]))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    return cfg


def _domain(arg: int | None) -> int:
    if arg is not None:
        return arg
    env = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not env:
        return 0
    if not env.isdigit():
        raise ValueError(f"ROS_DOMAIN_ID={env!r} is not a number; set 0..232 or pass --domain")
    return int(env)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.export_interfaces is not None:
        try:
            print(export_interfaces(args.export_interfaces))
        except OSError as e:
            print(f"grasp-ros2: --export-interfaces: {e}", file=sys.stderr)
            return 2
        return 0
    logging.basicConfig(
        level=args.log_level.upper(), stream=sys.stderr, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    log = logging.getLogger("fuzzygrasp.ros2")
    from fuzzygrasp.client import GraspClient, InvalidRequest  # noqa: PLC0415
    from fuzzygrasp.client.ros2.node import GraspNode, NodeOptions, Topics  # noqa: PLC0415

    try:
        params = json.loads(args.params)
        if not isinstance(params, dict):
            raise ValueError("--params must be a JSON object")
        if not args.deadline_s > 0:
            raise ValueError(f"--deadline-s must be > 0, got {args.deadline_s}")
        options = NodeOptions(
            domain_id=_domain(args.domain),
            node_name=args.node_name,
            namespace=args.namespace,
            topics=Topics(
                color=args.color_topic,
                depth=args.depth_topic,
                camera_info=args.camera_info_topic,
                grasps=args.grasps_topic,
                poses=args.poses_topic,
                markers=args.markers_topic,
                service=args.service_name,
                background_color=args.background_color_topic,
                background_depth=args.background_depth_topic,
            ),
            depth_scale_m=args.depth_scale_m,
            stamp_slop_s=args.stamp_slop_ms / 1000.0,
            ignore_distortion=args.ignore_distortion,
            params=params,
            max_grasps=args.max_grasps,
            in_flight=args.in_flight,
        )
        client = GraspClient(args.service, timeout_s=args.deadline_s)
    except (ValueError, InvalidRequest) as e:
        print(f"grasp-ros2: {e}", file=sys.stderr)
        return 2
    import zenoh  # noqa: PLC0415

    endpoints = args.connect or [DEFAULT_ROUTER]
    try:
        session = zenoh.open(session_config(endpoints, args.zenoh_config))
    except Exception as e:  # zenoh.ZError: no router answered
        print(
            f"grasp-ros2: cannot join the router at {', '.join(endpoints)} ({e}); is rmw_zenohd running?",
            file=sys.stderr,
        )
        client.close()
        return 2
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    deadline = args.deadline_s
    node = GraspNode(session, lambda req: client.plan_request(req, deadline_s=deadline), options).start()
    assert node.node is not None
    print(
        f"ready node={options.namespace.rstrip('/')}/{options.node_name} domain={options.domain_id} "
        f"zid={node.node.zid} connect={','.join(endpoints)} service={args.service}",
        flush=True,
    )
    try:
        while not stop.wait(30.0):
            st = node.stats
            log.info(
                "frames planned=%d dropped=%d skipped=%d superseded=%d errors=%d; service calls=%d refused=%d; "
                "last plan %.1f ms",
                st.frames_planned,
                node.frames_dropped,
                st.frames_skipped,
                st.frames_superseded,
                st.plan_errors,
                st.service_calls,
                st.service_refused,
                st.last_plan_ms,
            )
    finally:
        node.close()
        session.close()
        client.close()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
