"""The size a PNG or TIFF file declares, read from its header before anything is decoded.

Decision (hardening): a compressed image is checked against the size the request
states, and against :data:`~fuzzygrasp.service.request.limits.MAX_DECODED_BYTES`,
from its header alone, since a small file can declare a huge image. Only the
fields needed are read, every offset bounds-checked; a header that cannot be
read is refused as "not a valid PNG/TIFF". See docs/decisions.md, "Compressed
images: the header first".
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

__all__ = ["DeclaredSize", "HeaderError", "declared_size"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# PNG colour type -> channels as decoded (a palette expands to 3 channels in OpenCV)
_PNG_CHANNELS = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}
_TIFF_TYPES = {3: ("H", 2), 4: ("I", 4)}  # SHORT, LONG: the types an image size may have
_TAG_WIDTH, _TAG_LENGTH, _TAG_BITS, _TAG_SAMPLES = 256, 257, 258, 277
_MAX_TIFF_ENTRIES = 4096


class HeaderError(ValueError):
    """The header cannot be read (the message says which part); nothing of the input is repeated."""


@dataclass(frozen=True)
class DeclaredSize:
    """What the header declares: pixels across and down, channels, bits per channel."""

    width: int
    height: int
    channels: int
    bits: int

    @property
    def decoded_bytes(self) -> int:
        """Bytes of the decoded image (at least one byte per channel, as OpenCV decodes)."""
        return self.width * self.height * self.channels * max(1, (self.bits + 7) // 8)


def _png(data: bytes | memoryview) -> DeclaredSize:
    if len(data) < 33 or bytes(data[12:16]) != b"IHDR":
        raise HeaderError("the PNG has no IHDR chunk first")
    width, height, bits, colour = struct.unpack_from(">IIBB", data, 16)
    if colour not in _PNG_CHANNELS or bits not in (1, 2, 4, 8, 16):
        raise HeaderError("the PNG header has an invalid colour type or bit depth")
    return DeclaredSize(width, height, _PNG_CHANNELS[colour], bits)


def _tiff(data: bytes | memoryview) -> DeclaredSize:
    if len(data) < 8:
        raise HeaderError("the TIFF header is truncated")
    order = "<" if bytes(data[:2]) == b"II" else ">"
    (ifd,) = struct.unpack_from(order + "I", data, 4)
    if ifd < 8 or ifd + 2 > len(data):
        raise HeaderError("the TIFF's first directory lies outside the file")
    (count,) = struct.unpack_from(order + "H", data, ifd)
    if count == 0 or count > _MAX_TIFF_ENTRIES or ifd + 2 + 12 * count > len(data):
        raise HeaderError("the TIFF's first directory is truncated or too long")
    tags: dict[int, int] = {}
    for i in range(count):
        tag, typ, n = struct.unpack_from(order + "HHI", data, ifd + 2 + 12 * i)
        if tag in (_TAG_WIDTH, _TAG_LENGTH, _TAG_BITS, _TAG_SAMPLES) and typ in _TIFF_TYPES and n >= 1:
            fmt, size = _TIFF_TYPES[typ]
            at = ifd + 2 + 12 * i + 8
            if n * size > 4:  # the values live elsewhere; the first is what matters here
                (at,) = struct.unpack_from(order + "I", data, at)
                if at + size > len(data):
                    raise HeaderError("a TIFF tag points outside the file")
            (tags[tag],) = struct.unpack_from(order + fmt, data, at)
    if _TAG_WIDTH not in tags or _TAG_LENGTH not in tags:
        raise HeaderError("the TIFF's first directory has no image width or length")
    bits = tags.get(_TAG_BITS, 1)
    if not 1 <= bits <= 64:
        raise HeaderError("the TIFF declares an invalid number of bits per sample")
    return DeclaredSize(tags[_TAG_WIDTH], tags[_TAG_LENGTH], max(1, tags.get(_TAG_SAMPLES, 1)), bits)


def declared_size(encoding: str, data: bytes | memoryview) -> DeclaredSize:
    """The size a ``png`` or ``tiff`` file declares; raises :class:`HeaderError` when it cannot say."""
    try:
        if encoding == "png":
            if bytes(data[:8]) != _PNG_SIGNATURE:
                raise HeaderError("not a PNG file (bad signature)")
            return _png(data)
        if encoding == "tiff":
            if bytes(data[:4]) not in (b"II*\x00", b"MM\x00*"):
                raise HeaderError("not a TIFF file (bad signature)")
            return _tiff(data)
    except struct.error:
        raise HeaderError(f"the {encoding.upper()} header is truncated") from None
    raise HeaderError(f"{encoding} is not a compressed image encoding")
