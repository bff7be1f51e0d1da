"""The worker's shared-memory reference reader: a cached mapping is reused only while its name is that file.

Real files in a temporary directory stand in for /dev/shm; every case first maps
the segment (so the next request would hit the cache), then changes what the name is.
"""

from __future__ import annotations

import json
import os

import pytest

from fuzzygrasp.client.schema import CONTENT_TYPE_BINARY
from fuzzygrasp.service.runtime.worker_zenoh import ShmRefError, ShmRefReader

SECRET = b"not-for-the-client-" * 8
NAME = "grasp-reader-test"


def _ref(offset: int = 0, length: int = 64, name: str = NAME) -> bytes:
    return json.dumps({"name": name, "offset": offset, "length": length, "content_type": CONTENT_TYPE_BINARY}).encode()


@pytest.fixture
def shm(tmp_path):
    seg = tmp_path / NAME
    seg.write_bytes(bytes(range(256)) * 16)
    reader = ShmRefReader(shm_dir=str(tmp_path))
    view, ct = reader.view(_ref(16, 64), 1 << 20)
    assert bytes(view) == (bytes(range(256)) * 16)[16:80] and ct == CONTENT_TYPE_BINARY
    del view
    yield tmp_path, seg, reader
    reader.close()


def test_a_mapped_segment_is_read_again_with_the_same_bytes(shm):
    _, seg, reader = shm
    for off in (0, 100, 4000):
        view, _ = reader.view(_ref(off, 96), 1 << 20)
        assert bytes(view) == seg.read_bytes()[off : off + 96]


def test_rewritten_bytes_of_the_same_segment_are_seen(shm):
    _, seg, reader = shm
    with open(seg, "r+b") as f:
        f.write(b"\xff" * 64)
    view, _ = reader.view(_ref(0, 64), 1 << 20)
    assert bytes(view) == b"\xff" * 64


def test_a_mapped_name_replaced_by_a_symlink_is_refused(shm):
    tmp, seg, reader = shm
    secret = tmp / "secret.bin"
    secret.write_bytes(SECRET * 32)
    os.unlink(seg)
    os.symlink(secret, seg)
    with pytest.raises(ShmRefError, match="symbolic link") as e:
        reader.view(_ref(0, 64), 1 << 20)
    assert SECRET[:8] not in str(e.value).encode()


def test_a_mapped_segment_with_a_second_link_is_refused(shm):
    tmp, seg, reader = shm
    os.link(seg, tmp / "grasp-other-name")
    with pytest.raises(ShmRefError, match="links"):
        reader.view(_ref(0, 64), 1 << 20)


def test_a_recreated_segment_is_mapped_again(shm):
    _, seg, reader = shm
    os.unlink(seg)
    seg.write_bytes(b"\x07" * 8192)  # a new inode under the same name
    view, _ = reader.view(_ref(0, 64), 1 << 20)
    assert bytes(view) == b"\x07" * 64


def test_a_mapped_segment_cut_short_is_refused_past_its_end(shm):
    _, seg, reader = shm
    os.truncate(seg, 32)
    with pytest.raises(ShmRefError, match="past the end"):
        reader.view(_ref(16, 64), 1 << 20)


def test_a_mapped_name_replaced_by_a_directory_is_refused(shm):
    _, seg, reader = shm
    os.unlink(seg)
    os.mkdir(seg)
    with pytest.raises(ShmRefError):
        reader.view(_ref(0, 64), 1 << 20)
