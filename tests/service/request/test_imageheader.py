"""The size a PNG/TIFF declares, read from its header: equal to what OpenCV decodes, and safe on any bytes."""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzygrasp.service.request import imageheader
from fuzzygrasp.service.request.imageheader import HeaderError, declared_size

_SRC = Path(imageheader.__file__).read_text()
_MESSAGES = set(re.findall(r'HeaderError\("([^"{]+)"\)', _SRC)) | {
    f"the {e} header is truncated" for e in ("PNG", "TIFF")
}


@settings(max_examples=60, deadline=None)
@given(
    w=st.integers(1, 300),
    h=st.integers(1, 300),
    ch=st.sampled_from([1, 3, 4]),
    dtype=st.sampled_from([np.uint8, np.uint16]),
    ext=st.sampled_from([".png", ".tiff"]),
)
def test_declared_size_matches_the_decoded_image(w, h, ch, dtype, ext):
    img = np.zeros((h, w, ch) if ch > 1 else (h, w), dtype)
    ok, buf = cv2.imencode(ext, img)
    assert ok
    data = buf.tobytes()
    size = declared_size(ext[1:], data)
    out = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    assert (size.width, size.height) == (out.shape[1], out.shape[0])
    assert size.decoded_bytes >= out.nbytes  # never under-counts what decoding allocates


def test_float_tiff_depth():
    ok, buf = cv2.imencode(".tiff", np.ones((48, 64), np.float32))
    s = declared_size("tiff", buf.tobytes())
    assert (s.width, s.height, s.bits) == (64, 48, 32) and s.decoded_bytes == 64 * 48 * 4


@pytest.mark.parametrize("enc, magic", [("png", b"\x89PNG\r\n\x1a\n"), ("tiff", b"II*\x00"), ("tiff", b"MM\x00*")])
@settings(max_examples=300, deadline=None)
@given(tail=st.binary(max_size=200))
def test_any_bytes_after_the_signature_give_a_size_or_header_error(enc, magic, tail):
    try:
        s = declared_size(enc, magic + tail)
    except HeaderError as e:
        assert str(e) in _MESSAGES  # fixed texts only: nothing of the input is repeated
    else:
        assert s.width >= 0 and s.height >= 0


@pytest.mark.parametrize("ext", [".png", ".tiff"])
def test_every_truncation_is_a_header_error_or_the_true_size(ext):
    ok, buf = cv2.imencode(ext, np.zeros((30, 40, 3), np.uint8))
    data = buf.tobytes()
    for n in range(len(data)):
        try:
            s = declared_size(ext[1:], data[:n])
        except HeaderError:
            continue
        assert (s.width, s.height) == (40, 30)


def test_wrong_signature():
    with pytest.raises(HeaderError):
        declared_size("png", b"GIF89a" + bytes(40))
    with pytest.raises(HeaderError):
        declared_size("tiff", b"II+\x00" + bytes(40))  # BigTIFF is not taken
