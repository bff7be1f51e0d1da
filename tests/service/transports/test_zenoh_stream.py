"""Frame streams in the service, driven by a bare zenoh session as the robot (no SDK).

Real ``grasp-service`` subprocesses (real planner, real zenoh sessions on loopback, multicast
off). What is checked: a frame put the documented way is answered on the results key; frames
without a sender token, on bad camera names or with unreadable attachments are not planned and
nothing of them is echoed; refused frames get typed error results; a restarted sender and a
repeated frame; the cap on streams per replica; ownership over two replicas and the hand-over
when the owner leaves.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from typing import Any

import pytest
import zenoh

from fuzzygrasp.client.schema import (
    CONTENT_TYPE_BINARY,
    CONTENT_TYPE_JSON,
    Image,
    PlanRequest,
    decode_response,
    encode_request,
)
from fuzzygrasp.client.stream import (
    StreamFrameInfo,
    decode_result_info,
    encode_info,
    owner_of,
    results_key,
    stream_key,
)
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess
from fuzzygrasp.deploy.topology import Topology
from fuzzygrasp.service.transports.zenoh_stream import MAX_STREAMS
from tests.client.helpers import wait_for
from tests.service.e2e_helpers import zenoh_session

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]

MARKER = b"ECHO-ME-NOT-7f3a"
MAX_BODY = 1_000_000


@dataclass
class Got:
    info: Any
    payload: bytes
    encoding: str


@dataclass
class Sender:
    """A robot's stream built from bare zenoh: the token, a publisher, the results' subscriber."""

    session: Any
    camera: str
    token: bool = True
    results: list[Got] = field(default_factory=list)
    raw: list[bytes] = field(default_factory=list)

    def __post_init__(self) -> None:
        key = stream_key(self.camera) if self.token else None
        self._token = self.session.liveliness().declare_token(key) if key else None
        self._pub = self.session.declare_publisher(
            "grasp/v1/stream/" + self.camera, congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._sub = self.session.declare_subscriber("grasp/v1/stream/" + self.camera + "/grasps", lambda s: self._on(s))

    def _on(self, s: Any) -> None:
        att = s.attachment.to_bytes() if s.attachment is not None else b""
        self.raw += [att, s.payload.to_bytes()]
        self.results.append(Got(decode_result_info(att), s.payload.to_bytes(), str(s.encoding)))

    def taken(self, timeout_s: float = 20.0) -> bool:
        return wait_for(lambda: bool(self._pub.matching_status.matching), timeout_s)

    def put(self, body: bytes, seq: int | None, *, encoding: str = CONTENT_TYPE_BINARY, att: bytes | None = None):
        if att is None and seq is not None:
            att = encode_info(StreamFrameInfo(seq, time.time_ns()))
        self._pub.put(body, encoding=encoding, attachment=att)

    def wait(self, n: int, timeout_s: float = 20.0) -> list[Got]:
        wait_for(lambda: len(self.results) >= n, timeout_s)
        return self.results

    def close(self) -> None:
        for x in (self._token, self._pub, self._sub):
            if x is not None:
                x.undeclare()
        self._token = self._pub = self._sub = None


@pytest.fixture(scope="module")
def scene():
    return synthetic_scene(64, 48, fx=200.0, fy=200.0)


def _request(scene, request_id: str) -> PlanRequest:
    return PlanRequest(
        request_id,
        Image.from_array(scene.rgb),
        Image.from_array(scene.depth_m),
        scene.intrinsics,
        background_rgb=Image.from_array(scene.background_rgb),
        background_depth=Image.from_array(scene.background_depth_m),
    )


@pytest.fixture(scope="module")
def body(scene) -> bytes:
    return encode_request(_request(scene, "raw"), True)


@pytest.fixture(scope="module")
def svc():
    with ServiceProcess(workers=1, http=False, extra_args=["--max-body-bytes", str(MAX_BODY)]) as s:
        yield s


@pytest.fixture(scope="module")
def session(svc):
    zs = zenoh_session(svc.zenoh_endpoint)
    yield zs
    zs.close()


@pytest.fixture
def sender(session, request):
    made: list[Sender] = []

    def make(camera: str | None = None, **kw: Any) -> Sender:
        s = Sender(session, camera or request.node.name.replace("test_", "")[:40].replace("[", "-").strip("]"), **kw)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def test_a_frame_put_the_documented_way_is_answered(svc, sender, body):
    s = sender()
    assert s.taken()
    s.put(body, 41)
    (r,) = s.wait(1)
    assert (r.info.sequence, r.info.dropped, r.info.replica_id, r.info.error) == (41, 0, svc.replica_id, None)
    resp = decode_response(r.payload, r.encoding)
    assert resp.request_id == "raw" and resp.grasps


def test_a_json_frame_is_answered_too(sender, scene):
    req = _request(scene, "raw-json")
    s = sender()
    assert s.taken()
    s.put(encode_request(req, False), 0, encoding=CONTENT_TYPE_JSON)
    (r,) = s.wait(1)
    assert r.info.error is None and decode_response(r.payload, r.encoding).request_id == "raw-json"


def test_unreadable_attachments_are_skipped_and_never_echoed(svc, sender, body):
    s = sender()
    assert s.taken()
    bad = [
        None,
        MARKER,
        b"{" + MARKER,
        json.dumps({"sequence": 1, "stamp_ns": 0, MARKER.decode(): 1}).encode(),
        json.dumps({"sequence": MARKER.decode(), "stamp_ns": 0}).encode(),
        b'{"sequence": 1, "stamp_ns": 0, "pad": "' + MARKER * 1000 + b'"}',
    ]
    for att in bad:
        s._pub.put(body, encoding=CONTENT_TYPE_BINARY, attachment=att)
    s.put(body, 7)  # the stream still works afterwards
    (r,) = s.wait(1)
    time.sleep(0.5)
    assert [g.info.sequence for g in s.results] == [7] and r.info.error is None
    assert wait_for(lambda: any("stream frame skipped" in line for line in svc.stderr), 5)
    assert not any(MARKER.decode() in line for line in svc.stderr)


def test_refused_frames_get_typed_errors_without_their_bytes(svc, sender, body):
    s = sender()
    assert s.taken()
    s.put(MARKER * 10, 0, encoding="image/png")
    s.wait(1)
    s.put(b"GRSP" + MARKER * 10, 1)
    s.wait(2)
    s.put(b"\0" * (MAX_BODY + 1), 2)
    s.wait(3)
    s.put(b"{" + MARKER + b"}", 3, encoding=CONTENT_TYPE_JSON)
    got = s.wait(4)
    codes = [(g.info.sequence, g.info.error.code if g.info.error else None) for g in got]
    assert codes == [(0, "bad_request"), (1, "invalid_field"), (2, "too_large"), (3, "bad_request")], codes
    assert got[0].info.error.field == "content_type" and got[2].info.error.field == "body"
    assert all(g.info.error is not None and g.payload == b"" for g in got)
    assert not any(MARKER in raw for raw in s.raw)
    assert not any(MARKER.decode() in line for line in svc.stderr)


def test_without_a_sender_token_or_with_a_bad_camera_nothing_is_planned(session, sender, body):
    quiet = sender("no-token", token=False)
    long_name = "x" * 65
    token = session.liveliness().declare_token("grasp/v1/stream/" + long_name)
    long = sender(long_name, token=False)
    try:
        time.sleep(1.5)
        assert not quiet._pub.matching_status.matching and not long._pub.matching_status.matching
        quiet.put(body, 0)
        long.put(body, 0)
        time.sleep(1.0)
        assert quiet.results == [] and long.results == []
    finally:
        token.undeclare()


def test_a_restarted_sender_and_a_repeated_frame(sender, body):
    s = sender()
    assert s.taken()
    s.put(body, 5)
    s.wait(1)
    s.put(body, 5)  # the same frame again: not planned twice
    time.sleep(0.5)
    assert len(s.results) == 1
    s.put(body, 0)  # a restarted sender counts from 0 again
    got = s.wait(2)
    assert [(g.info.sequence, g.info.dropped) for g in got] == [(5, 0), (0, 0)]
    s.put(body, 3)
    got = s.wait(3)
    assert (got[-1].info.sequence, got[-1].info.dropped) == (3, 2)


def test_a_replica_plans_at_most_max_streams(sender, body):
    streams = [sender(f"cap-{i}") for i in range(MAX_STREAMS + 2)]
    assert wait_for(lambda: sum(bool(s._pub.matching_status.matching) for s in streams) >= MAX_STREAMS, 20)
    time.sleep(1.0)  # room for a wrong extra subscription to show
    assert sum(bool(s._pub.matching_status.matching) for s in streams) == MAX_STREAMS
    for s in streams:
        s.put(body, 0)
    assert wait_for(lambda: sum(bool(s.results) for s in streams) >= MAX_STREAMS, 30)
    time.sleep(0.5)
    assert sum(bool(s.results) for s in streams) == MAX_STREAMS
    free = [s for s in streams if not s.results]
    taken = [s for s in streams if s.results]
    taken[0].close()  # one stream ends: a waiting camera gets its place
    assert wait_for(lambda: any(s._pub.matching_status.matching for s in free), 20)


def test_a_stream_is_planned_by_its_owner_and_moves_when_it_leaves(body):
    with Topology(2) as t:
        zs = zenoh_session(t.endpoint)
        try:
            camera = "handover"
            owner = owner_of(camera, ["r1", "r2"])
            other = "r2" if owner == "r1" else "r1"
            s = Sender(zs, camera)
            assert s.taken(30)
            assert wait_for(lambda: _put_until_answered(s, body, 0), 30)
            assert {g.info.replica_id for g in s.results} == {owner}
            t.replicas[owner].stop()
            n = len(s.results)
            seq = [1]

            def answered_by_other() -> bool:
                s.put(body, seq[0])
                seq[0] += 1
                time.sleep(0.2)
                return any(g.info.replica_id == other for g in s.results[n:])

            assert wait_for(answered_by_other, 30)
            s.close()
        finally:
            zs.close()


def _put_until_answered(s: Sender, body: bytes, seq: int) -> bool:
    """Put frame ``seq`` and wait briefly for its result (a new subscription takes a moment to route)."""
    s.put(body, seq)
    return wait_for(lambda: bool(s.results), 2.0)


def test_results_key_is_not_a_sender(session, sender, body):
    """A token on a results key is not a stream: nobody subscribes to frames there."""
    token = session.liveliness().declare_token(results_key("ghost"))
    try:
        ghost = sender("ghost/grasps", token=False)
        time.sleep(1.5)
        assert not ghost._pub.matching_status.matching
    finally:
        token.undeclare()
