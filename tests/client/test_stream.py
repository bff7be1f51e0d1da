"""Frame streams: the protocol's keys, attachments and ownership, and the SDK's stream end to end.

The protocol functions are checked by properties; ``GraspClient.stream`` /
``AsyncGraspClient.stream`` against a real ``grasp-service`` subprocess (real planner, real zenoh
sessions on loopback, multicast off).
"""

from __future__ import annotations

import asyncio
import json
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzygrasp.client import AsyncGraspClient, GraspClient, Image, InvalidRequest, PlanningError, Timeout
from fuzzygrasp.client.errors import SchemaError
from fuzzygrasp.client.schema import ErrorInfo, PlanRequest
from fuzzygrasp.client.stream import (
    MAX_INFO_BYTES,
    MAX_MESSAGE_CHARS,
    MAX_SEQUENCE,
    FrameStream,
    StreamFrameInfo,
    StreamResult,
    StreamResultInfo,
    camera_of,
    check_camera,
    decode_frame_info,
    decode_result_info,
    encode_info,
    owner_of,
    results_key,
    stream_key,
)
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess

cameras = st.from_regex(r"[A-Za-z0-9_.-]{1,64}", fullmatch=True)
replica_sets = st.sets(st.from_regex(r"[a-z0-9-]{1,12}", fullmatch=True), min_size=1, max_size=8)
seqs = st.integers(0, MAX_SEQUENCE)

# ~0.5-1 s of EM on the 160x120 scene (with the raised work budget below): frames sent meanwhile wait
SLOW_PARAMS = {"k_max": 16, "em_max_iters": 60, "em_tol": 1e-12, "n_points": 5000, "quality_threshold": 1.0}


# ------------------------------------------------------------------ protocol
@given(cameras)
def test_stream_keys_round_trip(camera):
    assert check_camera(camera) == camera
    assert camera_of(stream_key(camera)) == camera
    assert results_key(camera) == stream_key(camera) + "/grasps"
    assert camera_of(results_key(camera)) is None  # a result key is never taken for a sender


@given(st.text(max_size=80))
def test_bad_camera_names_are_refused_naming_the_field(name):
    if len(name) <= 64 and name and all(c.isascii() and (c.isalnum() or c in "_.-") for c in name):
        assert check_camera(name) == name
        return
    with pytest.raises(SchemaError) as e:
        check_camera(name)
    assert e.value.field == "camera"
    assert camera_of("grasp/v1/stream/" + name) is None


@pytest.mark.parametrize("bad", [None, 5, b"cam", "", "a/b", "a*", "x" * 65, "grasp/v1/stream/a"])
def test_non_string_or_key_expression_cameras_are_refused(bad):
    with pytest.raises(SchemaError) as e:
        check_camera(bad)
    assert e.value.field == "camera"


@given(cameras, replica_sets)
def test_owner_is_one_of_the_replicas_whatever_their_order(camera, ids):
    owner = owner_of(camera, ids)
    assert owner in ids
    assert owner_of(camera, sorted(ids, reverse=True)) == owner == owner_of(camera, list(ids))


@given(cameras, replica_sets, st.from_regex(r"[a-z0-9-]{1,12}", fullmatch=True))
def test_a_new_replica_takes_only_the_streams_it_wins(camera, ids, new):
    before = owner_of(camera, ids)
    after = owner_of(camera, ids | {new})
    assert after in (before, new)


@given(cameras, replica_sets)
def test_a_leaving_replica_hands_over_only_its_own_streams(camera, ids):
    owner = owner_of(camera, ids)
    for other in ids - {owner}:
        assert owner_of(camera, ids - {other}) == owner
    assert owner_of(camera, []) is None


def test_streams_spread_over_replicas():
    ids = {"r1", "r2", "r3"}
    owners = [owner_of(f"cam{i}", ids) for i in range(300)]
    assert all(owners.count(r) > 50 for r in ids), {r: owners.count(r) for r in ids}


@given(seqs, seqs)
def test_frame_info_round_trips(seq, stamp):
    info = StreamFrameInfo(seq, stamp)
    assert decode_frame_info(encode_info(info)) == info


@given(
    seqs,
    seqs,
    seqs,
    st.floats(0, 1e6, allow_nan=False),
    st.from_regex(r"[a-z0-9-]{0,20}", fullmatch=True),
    st.none() | st.builds(ErrorInfo, st.sampled_from(["bad_request", "internal", "unavailable"]), st.text(max_size=50)),
)
def test_result_info_round_trips(seq, stamp, dropped, held, rid, error):
    info = StreamResultInfo(seq, stamp, dropped, held, rid, error)
    assert decode_result_info(encode_info(info)) == info


def test_a_long_error_message_is_cut_so_the_attachment_stays_bounded():
    info = StreamResultInfo(3, 4, error=ErrorInfo("bad_request", "x" * 4000, "rgb"))
    raw = encode_info(info)
    assert len(raw) < MAX_INFO_BYTES
    back = decode_result_info(raw)
    assert len(back.error.message) == MAX_MESSAGE_CHARS and back.error.message.endswith("...")
    assert (back.sequence, back.error.code, back.error.field) == (3, "bad_request", "rgb")


@pytest.mark.parametrize(
    "raw, field",
    [
        (None, "attachment"),
        (b"", "attachment"),
        (b"\xff\xfe", "attachment"),
        (b"[1, 2]", "attachment"),
        (b"{" * 5000, "attachment"),
        (b'{"sequence": 1}', "stamp_ns"),
        (b'{"stamp_ns": 1}', "sequence"),
        (b'{"sequence": -1, "stamp_ns": 0}', "sequence"),
        (b'{"sequence": 1.5, "stamp_ns": 0}', "sequence"),
        (b'{"sequence": true, "stamp_ns": 0}', "sequence"),
        (b'{"sequence": 1, "stamp_ns": "now"}', "stamp_ns"),
        (b'{"sequence": 1, "stamp_ns": 99999999999999999999}', "stamp_ns"),
        (b'{"sequence": 1, "stamp_ns": 0, "extra": 1}', "extra"),
        (b'{"sequence": 1, "stamp_ns": 0, "pad": "' + b"x" * MAX_INFO_BYTES + b'"}', "attachment"),
    ],
)
def test_bad_frame_attachments_are_typed_errors_naming_the_field(raw, field):
    with pytest.raises(SchemaError) as e:
        decode_frame_info(raw)
    assert e.value.field == field, e.value


def test_bad_result_attachment_is_a_typed_error():
    with pytest.raises(SchemaError) as e:
        decode_result_info(b'{"sequence": 1, "stamp_ns": 2, "dropped": -3}')
    assert e.value.field == "dropped"
    with pytest.raises(SchemaError) as e:
        encode_info({"sequence": 1})  # type: ignore[arg-type]
    assert e.value.field == "info"


def test_stream_result_says_its_frame_and_raises_its_error():
    ok = StreamResult(7, 1_000_000_000, 2, None, None, 1_050_000_000, 1.0, "r1")
    assert ok.latency_ms == pytest.approx(50.0) and ok.ok
    with pytest.raises(PlanningError):
        ok.raise_for_error()  # no response: nothing to give
    bad = StreamResult(8, 0, 0, None, ErrorInfo("bad_request", "no", "rgb"), 0, 0.0, "r1")
    with pytest.raises(PlanningError) as e:
        bad.raise_for_error()
    assert e.value.error.field == "rgb" and not bad.ok


def test_an_http_client_cannot_stream(small_scene):
    with GraspClient("http://127.0.0.1:9") as gc:
        with pytest.raises(InvalidRequest) as e:
            gc.stream("cam", small_scene.intrinsics)
    assert e.value.field == "url"


# ------------------------------------------------------------------ the SDK against a service
@pytest.fixture(scope="module")
def svc():
    with ServiceProcess(workers=2, http=False, extra_args=["--work-budget", "100", "--request-timeout-s", "20"]) as s:
        yield s


@pytest.fixture(scope="module")
def scene():
    return synthetic_scene(160, 120, fx=200.0, fy=200.0)


def _open(gc: GraspClient, camera: str, scene, **kw) -> FrameStream:
    s = gc.stream(
        camera, scene.intrinsics, background_rgb=scene.background_rgb, background_depth_m=scene.background_depth_m, **kw
    )
    assert s.wait_taken(20.0), "no replica took the stream"
    return s


def _images(scene) -> tuple[Image, Image]:
    return Image.from_array(scene.rgb), Image.from_array(scene.depth_m)


def _bg(scene) -> dict[str, Image]:
    return {
        "background_rgb": Image.from_array(scene.background_rgb),
        "background_depth": Image.from_array(scene.background_depth_m),
    }


def _slow(scene) -> PlanRequest:
    return PlanRequest(
        "slow", *_images(scene), scene.intrinsics, params=SLOW_PARAMS, deadline_ms=15_000.0, **_bg(scene)
    )


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_a_frame_gets_grasps_that_name_it(svc, scene):
    with GraspClient(svc.zenoh_url) as gc, _open(gc, "sdk-one", scene) as s:
        seq = s.send(scene.rgb, scene.depth_m, stamp_ns=1_700_000_000_123_456_789)
        r = s.result(15.0)
    assert (r.sequence, r.stamp_ns, r.dropped) == (seq, 1_700_000_000_123_456_789, 0)
    assert r.ok and r.replica_id == svc.replica_id
    resp = r.raise_for_error()
    assert resp.request_id == f"sdk-one-{seq}" and resp.best is not None
    assert r.held_ms >= 0


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_frames_sent_while_planning_lags_are_dropped_not_queued(svc, scene):
    """A slow frame is planned; of the ten sent meanwhile only the newest is, after it (one frame of a
    stream with the pool at a time, though a second worker is idle)."""
    from tests.service.e2e_helpers import zenoh_session

    published: list[dict] = []
    zs = zenoh_session(svc.zenoh_endpoint)
    sub = zs.declare_subscriber(results_key("sdk-lag"), lambda s: published.append(json.loads(s.attachment.to_bytes())))
    try:
        with GraspClient(svc.zenoh_url) as gc, _open(gc, "sdk-lag", scene) as s:
            first = s.send_request(_slow(scene))
            sent = [s.send(scene.rgb, scene.depth_m) for _ in range(10)]
            r0 = s.result(15.0)
            if r0.sequence == first:  # read before the newest frame's result came
                r1 = s.result(15.0)
                results = [r0, r1]
            else:
                results = [r0]
            with pytest.raises(Timeout):
                s.result(1.0)  # nothing else comes
        time.sleep(0.2)
    finally:
        sub.undeclare()
        zs.close()
    last = results[-1]
    assert last.sequence == sent[-1] and last.ok
    assert sum(r.dropped for r in results) + len(results) == len(sent) + 1  # every frame accounted for
    assert [p["sequence"] for p in published] == [first, sent[-1]], published  # the service planned two
    assert published[-1]["dropped"] == 9


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_results_come_in_sequence_order_and_every_frame_is_accounted_for(svc, scene):
    with GraspClient(svc.zenoh_url) as gc, _open(gc, "sdk-many", scene) as s:
        results = []
        for _ in range(30):
            s.send(scene.rgb, scene.depth_m)
            r = s.poll()
            if r is not None:
                results.append(r)
            time.sleep(0.005)
        end = time.monotonic() + 15
        while (not results or results[-1].sequence < 29) and time.monotonic() < end:
            results.append(s.result(15.0))
    seq = [r.sequence for r in results]
    assert seq == sorted(set(seq)) and seq[-1] == 29
    assert sum(r.dropped for r in results) + len(results) == 30
    assert all(r.ok for r in results), [r.error for r in results if not r.ok]


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_a_bad_frame_gets_an_error_result_and_the_stream_goes_on(svc, scene):
    with GraspClient(svc.zenoh_url) as gc, _open(gc, "sdk-bad", scene, params={"k_max": 0}) as s:
        s.send(scene.rgb, scene.depth_m)
        r = s.result(15.0)
        good = s.send_request(PlanRequest("good", *_images(scene), scene.intrinsics, **_bg(scene)))
        after = s.result(15.0)
    assert not r.ok and r.response is None
    assert (r.error.code, r.error.field) == ("invalid_field", "params.k_max")
    with pytest.raises(PlanningError):
        r.raise_for_error()
    assert after.sequence == good and after.ok and after.dropped == 0


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_bad_inputs_raise_before_anything_is_sent(svc, scene):
    with GraspClient(svc.zenoh_url) as gc:
        with pytest.raises(InvalidRequest) as e:
            gc.stream("a/b", scene.intrinsics)
        assert e.value.field == "camera"
        with pytest.raises(InvalidRequest) as e:
            gc.stream("cam", "not intrinsics")  # type: ignore[arg-type]
        assert e.value.field == "intrinsics"
        with _open(gc, "sdk-inputs", scene) as s:
            with pytest.raises(InvalidRequest) as e:
                s.send(scene.rgb[:, :, 0], scene.depth_m)
            assert e.value.field == "rgb"
            with pytest.raises(InvalidRequest) as e:
                s.send(scene.rgb, scene.depth_m, stamp_ns=-5)
            assert e.value.field == "stamp_ns"
            with pytest.raises(InvalidRequest) as e:
                s.send_request("not a request")  # type: ignore[arg-type]
            assert e.value.field == "request"
            assert s.sent == 0
        with pytest.raises(InvalidRequest) as e:
            s.send(scene.rgb, scene.depth_m)
        assert e.value.field == "stream"  # closed
        assert list(s) == []  # a closed stream iterates nothing


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_async_stream_iterates_results(svc, scene):
    async def run() -> list[StreamResult]:
        async with AsyncGraspClient(svc.zenoh_url) as gc:
            async with gc.stream(
                "sdk-async",
                scene.intrinsics,
                background_rgb=scene.background_rgb,
                background_depth_m=scene.background_depth_m,
            ) as s:
                assert await s.wait_taken(20.0)
                got = []
                for _ in range(3):
                    seq = s.send(scene.rgb, scene.depth_m)
                    async for r in s:
                        got.append(r)
                        if r.sequence == seq:
                            break
                return got

    got = asyncio.run(run())
    assert [r.sequence for r in got] == [0, 1, 2] and all(r.ok and r.dropped == 0 for r in got)
