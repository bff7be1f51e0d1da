"""Access control on the router: the right identities answer / ask grasp/**, nobody else.

A real router (``python -m deploy.router --config deploy/zenoh/router.json5``, TLS + mTLS, or
router-usrpwd.json5) on loopback, certificates from deploy/zenoh/make-certs.sh in a temp dir,
and plain zenoh sessions in client mode playing planners, robots and intruders. The last test
puts a real service replica and the SDK behind the TLS router.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from fuzzygrasp.client import GraspClient, GraspError
from fuzzygrasp.deploy.topology import ROOT, Proc, free_port, start_replica

from .conftest import make_request

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

ZENOH_DIR = ROOT / "deploy" / "zenoh"
PLAN = "grasp/v1/plan"


def _start_router(config: str, extra: list[str], protocol: str) -> tuple[Proc, int]:
    import sys

    port = free_port()
    argv = [
        sys.executable,
        "-m",
        "fuzzygrasp.deploy.router",
        "--config",
        str(ZENOH_DIR / config),
        "--listen",
        f"{protocol}/127.0.0.1:{port}",
        *extra,
    ]
    return Proc(f"acl-router-{port}", argv).start(20), port


@pytest.fixture()
def tls_router(certs_dir: Path) -> Iterator[int]:
    proc, port = _start_router("router.json5", ["--certs-dir", str(certs_dir)], "tls")
    try:
        yield port
    finally:
        proc.stop()


@pytest.fixture()
def usrpwd_router(tmp_path: Path) -> Iterator[int]:
    users = tmp_path / "users.txt"
    users.write_text("planner:planner-secret\nrobot:robot-secret\nvisitor:visitor-secret\n")
    proc, port = _start_router("router-usrpwd.json5", ["--usrpwd-dictionary", str(users)], "tcp")
    try:
        yield port
    finally:
        proc.stop()


def tls_session(port: int, certs: Path, who: str | None, ca: Path | None = None) -> zenoh.Session:
    """A client session presenting ``who``'s certificate (None: no client certificate)."""
    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", json.dumps([f"tls/127.0.0.1:{port}"]))
    c.insert_json5("listen/endpoints", "[]")
    c.insert_json5("scouting/multicast/enabled", "false")
    tls: dict[str, object] = {"root_ca_certificate": str((ca or certs) / "ca.pem")}
    if who is not None:
        tls.update(
            connect_certificate=str(certs / f"{who}.pem"),
            connect_private_key=str(certs / f"{who}.key"),
            enable_mtls=True,
        )
    c.insert_json5("transport/link/tls", json.dumps(tls))
    return zenoh.open(c)


def usr_session(port: int, user: str | None, password: str | None) -> zenoh.Session:
    c = zenoh.Config()
    c.insert_json5("mode", '"client"')
    c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    c.insert_json5("listen/endpoints", "[]")
    c.insert_json5("scouting/multicast/enabled", "false")
    if user is not None:
        c.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
    return zenoh.open(c)


class Sessions:
    """Opens sessions and closes all of them (zenoh sessions left open block interpreter exit)."""

    def __init__(self) -> None:
        self.items: list[object] = []

    def keep(self, *objs: object) -> None:
        self.items.extend(objs)

    def close(self) -> None:
        for o in reversed(self.items):
            try:
                o.undeclare() if hasattr(o, "undeclare") else o.close()  # type: ignore[attr-defined]
            except Exception:
                pass


@pytest.fixture()
def sessions() -> Iterator[Sessions]:
    s = Sessions()
    yield s
    s.close()


def serve(sessions: Sessions, s: zenoh.Session, tag: str, key: str = PLAN) -> list[str]:
    """Declare a queryable answering ``tag`` and a liveliness token; returns the list of queries it saw."""
    seen: list[str] = []

    def on_query(q: zenoh.Query) -> None:
        seen.append(str(q.key_expr))
        q.reply(q.key_expr, tag)

    sessions.keep(s.declare_queryable(key, on_query), s.liveliness().declare_token(f"grasp/v1/alive/{tag}"))
    return seen


def eventually(fn, timeout_s: float = 5.0):  # type: ignore[no-untyped-def]
    """Poll ``fn`` until it returns a truthy value (declarations propagate asynchronously)."""
    end = time.monotonic() + timeout_s
    while True:
        v = fn()
        if v or time.monotonic() > end:
            return v
        time.sleep(0.05)


def ask(s: zenoh.Session, key: str = PLAN, timeout: float = 1.0) -> list[str]:
    return [r.ok.payload.to_string() for r in s.get(key, timeout=timeout) if r.ok is not None]


def alive(s: zenoh.Session) -> list[str]:
    return sorted(str(r.ok.key_expr) for r in s.liveliness().get("grasp/v1/alive/**", timeout=1.0) if r.ok is not None)


def test_tls_planner_answers_and_robot_asks(tls_router: int, certs_dir: Path, sessions: Sessions) -> None:
    planner = tls_session(tls_router, certs_dir, "planner")
    robot = tls_session(tls_router, certs_dir, "robot")
    sessions.keep(planner, robot)
    seen = serve(sessions, planner, "p1")
    assert eventually(lambda: ask(robot)) == ["p1"]
    assert ask(robot, "grasp/v1/replica/p1/plan") == []  # nothing declared there: no answer, no error
    assert eventually(lambda: alive(robot)) == ["grasp/v1/alive/p1"]
    assert seen == [PLAN]


def test_tls_without_client_certificate_cannot_connect(tls_router: int, certs_dir: Path) -> None:
    with pytest.raises(zenoh.ZError):
        tls_session(tls_router, certs_dir, None)


def test_tls_certificate_from_another_ca_cannot_connect(tls_router: int, certs_dir: Path, other_ca_certs: Path) -> None:
    # right common name (grasp-planner), wrong issuer
    with pytest.raises(zenoh.ZError):
        tls_session(tls_router, other_ca_certs, "planner", ca=certs_dir)


def test_tls_robot_identity_can_neither_answer_nor_announce(
    tls_router: int, certs_dir: Path, sessions: Sessions
) -> None:
    fake = tls_session(tls_router, certs_dir, "robot")
    robot = tls_session(tls_router, certs_dir, "robot")
    planner = tls_session(tls_router, certs_dir, "planner")  # positive control: declarations did propagate
    sessions.keep(fake, robot, planner)
    seen = serve(sessions, fake, "fake")
    serve(sessions, planner, "p1")
    assert eventually(lambda: ask(robot)) == ["p1"]
    assert eventually(lambda: alive(robot)) == ["grasp/v1/alive/p1"]
    assert seen == []  # the query never reached the impostor
    assert ask(robot) == ["p1"] and alive(robot) == ["grasp/v1/alive/p1"]


def test_tls_planner_identity_cannot_query(tls_router: int, certs_dir: Path, sessions: Sessions) -> None:
    planner = tls_session(tls_router, certs_dir, "planner")
    other = tls_session(tls_router, certs_dir, "planner")
    robot = tls_session(tls_router, certs_dir, "robot")
    sessions.keep(planner, other, robot)
    seen = serve(sessions, planner, "p1")
    assert eventually(lambda: ask(robot)) == ["p1"]  # positive control
    assert ask(other) == []
    assert alive(other) == []  # nor may it watch who is alive
    assert seen == [PLAN]  # only the robot's query arrived


def test_tls_nothing_outside_grasp(tls_router: int, certs_dir: Path, sessions: Sessions) -> None:
    planner = tls_session(tls_router, certs_dir, "planner")
    robot = tls_session(tls_router, certs_dir, "robot")
    sessions.keep(planner, robot)
    seen = serve(sessions, planner, "p1", key="other/plan")
    serve(sessions, planner, "p2")
    got: list[str] = []
    sessions.keep(robot.declare_subscriber("**", lambda s: got.append(str(s.key_expr))))
    assert eventually(lambda: ask(robot)) == ["p2"]  # positive control
    planner.put("grasp/v1/plan", b"x")  # pub/sub is not part of the service: denied even on grasp/**
    planner.put("other/topic", b"x")
    assert ask(robot, "other/plan") == []
    assert seen == []
    router_admin = [str(r.ok.key_expr) for r in robot.get("@/**", timeout=1.0) if r.ok is not None]
    assert all(str(robot.zid()) in k for k in router_admin), router_admin  # only its own local admin space
    time.sleep(0.3)
    assert got == []


def test_usrpwd_identities(usrpwd_router: int, sessions: Sessions) -> None:
    planner = usr_session(usrpwd_router, "planner", "planner-secret")
    robot = usr_session(usrpwd_router, "robot", "robot-secret")
    visitor = usr_session(usrpwd_router, "visitor", "visitor-secret")  # valid login, no policy
    visitor2 = usr_session(usrpwd_router, "visitor", "visitor-secret")
    sessions.keep(planner, robot, visitor, visitor2)
    seen = serve(sessions, planner, "p1")
    fake_seen = serve(sessions, visitor, "v1")
    assert eventually(lambda: ask(robot)) == ["p1"]
    assert ask(visitor2) == []  # (a session's own queryables answer it locally, so ask from another)
    assert fake_seen == [] and seen == [PLAN]
    with pytest.raises(zenoh.ZError):
        usr_session(usrpwd_router, "planner", "wrong-password")
    with pytest.raises(zenoh.ZError):
        usr_session(usrpwd_router, None, None)


def _rewrite(src: Path, dst: Path, certs: Path, who: str) -> Path:
    """deploy/zenoh/<src> with the certificate paths pointed at ``certs`` (written as JSON)."""
    cfg = zenoh.Config.from_file(str(src))
    cfg.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(certs / "ca.pem")))
    cfg.insert_json5("transport/link/tls/connect_certificate", json.dumps(str(certs / f"{who}.pem")))
    cfg.insert_json5("transport/link/tls/connect_private_key", json.dumps(str(certs / f"{who}.key")))
    dst.write_text(str(cfg))
    return dst


def test_service_and_sdk_through_the_tls_router(tls_router: int, certs_dir: Path, tmp_path: Path) -> None:
    """The committed service-client.json5 / robot-client.json5 work against the committed router.json5."""
    endpoint = f"tls/127.0.0.1:{tls_router}"
    svc_cfg = _rewrite(ZENOH_DIR / "service-client.json5", tmp_path / "service.json", certs_dir, "planner")
    robot_cfg = _rewrite(ZENOH_DIR / "robot-client.json5", tmp_path / "robot.json", certs_dir, "robot")
    impostor_cfg = _rewrite(ZENOH_DIR / "service-client.json5", tmp_path / "impostor.json", certs_dir, "robot")
    good = start_replica(endpoint, "tls1", zenoh_config=svc_cfg)
    bad = start_replica(endpoint, "impostor", zenoh_config=impostor_cfg)  # a replica holding a robot cert
    try:
        url = f"zenoh://{endpoint}?mode=client&config={robot_cfg}"
        with GraspClient(url, timeout_s=3.0) as c:
            answers = {c.plan_request(make_request(deadline_s=3.0)).replica_id for _ in range(6)}
            assert answers == {"tls1"}
            req = make_request(deadline_s=3.0)
            with c.stream("tls-cam", req.intrinsics) as s:  # a frame stream through the same router
                assert s.wait_taken(10.0)  # the robot sees the replica's subscriber (matching status)
                seq = s.send_request(req)
                result = s.result(10.0)
                assert (result.sequence, result.replica_id, result.error) == (seq, "tls1", None)
        # the impostor is up (its ready line printed) but never reachable
        assert bad.alive()
        with GraspClient(f"zenoh://{endpoint}?mode=client&config={svc_cfg}", timeout_s=1.0) as c:
            with pytest.raises(GraspError):  # a planner identity may not ask
                c.plan_request(make_request(deadline_s=1.0))
    finally:
        good.stop()
        bad.stop()


STREAM = "grasp/v1/stream/cam1"
RESULTS = STREAM + "/grasps"


def watch(sessions: Sessions, s: zenoh.Session, key: str) -> list[bytes]:
    """Subscribe ``s`` to ``key``; returns the list of payloads it receives."""
    got: list[bytes] = []
    sessions.keep(s.declare_subscriber(key, lambda smp: got.append(smp.payload.to_bytes())))
    return got


def tokens(s: zenoh.Session, key: str) -> list[str]:
    """The distinct live tokens under ``key`` (a session may see its own twice: locally and via the router)."""
    return sorted({str(r.ok.key_expr) for r in s.liveliness().get(key, timeout=1.0) if r.ok is not None})


def put_until(s: zenoh.Session, key: str, got: list[bytes], payload: bytes) -> list[bytes]:
    """Put ``payload`` until it arrives in ``got`` (a subscriber's declaration propagates asynchronously)."""
    return eventually(lambda: s.put(key, payload) or payload in got)  # type: ignore[func-returns-value]


def test_tls_streams(tls_router: int, certs_dir: Path, sessions: Sessions) -> None:
    """A robot streams frames to a planner and gets its results; neither may play the other's part."""
    planner = tls_session(tls_router, certs_dir, "planner")
    planner2 = tls_session(tls_router, certs_dir, "planner")
    robot = tls_session(tls_router, certs_dir, "robot")
    robot2 = tls_session(tls_router, certs_dir, "robot")
    sessions.keep(planner, planner2, robot, robot2)
    lv = planner.liveliness()
    seen: list[str] = []
    sessions.keep(
        lv.declare_token("grasp/v1/streamers/p1"),
        planner2.liveliness().declare_token("grasp/v1/streamers/p2"),
        robot.liveliness().declare_token(STREAM),
        lv.declare_subscriber("grasp/v1/stream/*", lambda smp: seen.append(str(smp.key_expr)), history=True),
    )
    frames = watch(sessions, planner, STREAM)
    results = watch(sessions, robot, RESULTS)
    # the planner sees the sender's token and the other streamer's, by subscriber and by query
    assert eventually(lambda: seen) == [STREAM]
    assert tokens(planner, "grasp/v1/stream/*") == [STREAM]
    assert eventually(lambda: tokens(planner, "grasp/v1/streamers/*")) == [
        "grasp/v1/streamers/p1",
        "grasp/v1/streamers/p2",
    ]
    pub = robot.declare_publisher(STREAM)
    sessions.keep(pub)
    assert eventually(lambda: pub.matching_status.matching)  # the robot sees its stream taken
    assert put_until(robot, STREAM, frames, b"frame-1")  # a frame reaches the planner
    assert put_until(planner, RESULTS, results, b"result-1")  # its result reaches the robot
    # a robot may neither forge results nor announce itself a streamer, nor read others' frames
    snoop = watch(sessions, robot2, STREAM)
    robot2.put(RESULTS, b"forged")
    sessions.keep(robot2.liveliness().declare_token("grasp/v1/streamers/fake"))
    # a planner may not put frames, nor hold a sender's token
    planner2.put(STREAM, b"planner-frame")
    sessions.keep(planner2.liveliness().declare_token("grasp/v1/stream/cam2"))
    assert put_until(robot, STREAM, frames, b"frame-2")  # positive control: the path still works
    assert put_until(planner, RESULTS, results, b"result-2")
    time.sleep(0.3)
    assert b"forged" not in results and b"planner-frame" not in frames and snoop == []
    assert tokens(planner, "grasp/v1/streamers/*") == ["grasp/v1/streamers/p1", "grasp/v1/streamers/p2"]
    assert tokens(planner, "grasp/v1/stream/*") == [STREAM]
