"""Upload slots: anonymous shared memory an HTTP body is read into, handed to a real worker by index."""

from __future__ import annotations

import os
import signal
import time

import pytest

from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY, decode_response
from fuzzygrasp.service.runtime.pool import WorkerPool
from fuzzygrasp.service.runtime.uploads import UploadSlots
from tests.service.e2e_helpers import golden_bytes

SHM = "/dev/shm"


def _names() -> set[str]:
    return set(os.listdir(SHM)) if os.path.isdir(SHM) else set()


def _positions(reply):
    return [g.position_m for g in decode_response(reply.body, reply.content_type).grasps]


def _upload(pool: WorkerPool, body: bytes, chunk: int = 65536):
    up = pool.take_upload(len(body))
    assert up is not None
    for i in range(0, len(body), chunk):
        assert up.write(body[i : i + chunk])
    return up


def test_slots_are_taken_written_and_given_back_and_leave_no_name():
    before = _names()
    slots = UploadSlots(2, 4096)
    try:
        assert not slots.disabled and len(slots.fds) == 2 and _names() == before  # anonymous memory
        assert slots.take(4097) is None  # bigger than a slot: the copying path
        a, b = slots.take(10), slots.take(4096)
        assert a is not None and b is not None and {a.index, b.index} == {0, 1}
        assert slots.take(1) is None  # none free
        assert a.write(b"abc") and a.write(b"de") and bytes(a.view()) == b"abcde"
        assert not b.write(bytes(4097)) and b.nbytes == 0  # what does not fit is not written
        a.release()
        a.release()  # idempotent: the slot is not given back twice
        assert slots.free_count() == 1
        c = slots.take(5)
        assert c is not None and c.index == a.index
    finally:
        slots.close()


@pytest.fixture(scope="module")
def pool():
    p = WorkerPool(1, context={"replica_id": "upload-test", "log_level": "warning"}, upload_slots=2)
    p.start()
    yield p
    p.close(5)


def test_a_body_in_an_upload_slot_plans_as_the_same_bytes_and_frees_the_slot(pool):
    body = golden_bytes("bin")
    whole = pool.submit(body, CONTENT_TYPE_BINARY).result(30)
    assert pool._workers[0].has_uploads  # the worker mapped the slots: no copy on this path
    up = _upload(pool, body, chunk=4097)
    assert pool.uploads is not None and pool.uploads.free_count() == 1
    got = pool.submit(up, CONTENT_TYPE_BINARY).result(30)
    assert got.ok and got.request_id == whole.request_id and _positions(got) == _positions(whole)
    end = time.monotonic() + 5
    while pool.uploads.free_count() != 2 and time.monotonic() < end:  # freed by the future's callback
        time.sleep(0.01)
    assert pool.uploads.free_count() == 2


def test_a_truncated_body_in_a_slot_is_a_typed_error(pool):
    body = golden_bytes("bin")
    up = _upload(pool, body[:-100])
    bad = pool.submit(up, CONTENT_TYPE_BINARY).result(30)
    assert not bad.ok and bad.code == "invalid_field" and "truncated" in bad.message


def test_with_every_slot_taken_bodies_are_copied_and_still_planned(pool):
    body = golden_bytes("bin")
    held = [pool.take_upload(len(body)) for _ in range(2)]
    try:
        assert all(h is not None for h in held) and pool.take_upload(len(body)) is None
        assert pool.submit(body, CONTENT_TYPE_BINARY).result(30).ok
    finally:
        for h in held:
            if h is not None:
                h.release()
    assert pool.uploads is not None and pool.uploads.free_count() == 2


def test_a_restarted_worker_gets_the_slots_again_and_a_dead_one_frees_its_slot():
    p = WorkerPool(1, context={"log_level": "warning"}, upload_slots=1)
    p.start()
    try:
        body = golden_bytes("bin")
        pid = p.worker_pids()[0]
        os.kill(pid, signal.SIGSTOP)  # the job waits in the worker's pipe while we kill it
        fut = p.submit(_upload(p, body), CONTENT_TYPE_BINARY)
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(RuntimeError, match="died"):
            fut.result(30)
        assert p.uploads is not None and p.uploads.free_count() == 1
        end = time.monotonic() + 60
        while not p.ready and time.monotonic() < end:
            time.sleep(0.05)
        assert p.ready and p.worker_pids()[0] != pid
        r = p.submit(_upload(p, body), CONTENT_TYPE_BINARY).result(30)  # read through the new worker's mapping
        assert r.ok and r.request_id == "golden-64x48"
    finally:
        p.close(5)
