"""The viewer's sample frames: synthetic RGB-D scenes rendered on first request, as files (numpy and zlib only).

Made from :mod:`fuzzygrasp.client.synthetic` (no dataset file is copied or shipped): each sample
is the files a user would drop on the page (an RGB PNG, a 16-bit millimetre depth PNG or a float
metre TIFF, optionally the empty table's pair) and their intrinsics, so the page plans a sample
through exactly the path of an upload. Deterministic (fixed seeds); each is rendered once per process,
when its files are first asked for: the index (intrinsics, file names) is known without rendering.
"""

from __future__ import annotations

import functools
import math
import struct
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["SAMPLES", "Sample", "sample", "sample_index", "sample_parts"]

MM = 0.001  # the depth scale of the 16-bit PNGs, metres per unit


@dataclass(frozen=True, eq=False)
class Sample:
    """One frame as files: ``files`` part name -> (bytes, media type); ``intrinsics`` as the wire's dict."""

    name: str
    title: str
    intrinsics: dict[str, float | int]
    depth_scale_m: float
    files: dict[str, tuple[bytes, str]]


# name -> title (what the planner should show)
SAMPLES: dict[str, str] = {
    "box": "a box with the empty table (background subtraction, K = 1)",
    "t": "a hammer-like T with the empty table (K = 2), depth as a float TIFF in metres",
    "ring": "a roll of tape with the empty table (K = 3, the paper's worked example)",
    "clutter": "a bar, a T and a ring, no background (single-frame support-plane mode)",
}
# what the index lists without building a sample: its intrinsics (the scene is rendered with them) and files
_FX_PX = {"box": 615.0}  # a RealSense D435 at 640x480; the shapes scenes' camera otherwise
_WIDTH, _HEIGHT = 640, 480


def _camera(name: str) -> Any:
    from fuzzygrasp.client.synthetic import default_intrinsics

    return default_intrinsics(_WIDTH, _HEIGHT, _FX_PX.get(name, 570.0))


def _intrinsics(name: str) -> dict[str, float | int]:
    i = _camera(name)
    return {"fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy, "width": i.width, "height": i.height}


def sample_parts(name: str) -> dict[str, str]:
    """Part name -> media type of the files of sample ``name``."""
    depth = "image/tiff" if name == "t" else "image/png"
    parts = {"rgb": "image/png", "depth": depth}
    if name != "clutter":
        parts |= {"background_rgb": "image/png", "background_depth": depth}
    return parts


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def _png(img: np.ndarray) -> bytes:
    """A PNG file of an HxWx3 uint8 (RGB) or HxW uint8/uint16 (grey) image: numpy and zlib, no OpenCV."""
    h, w = img.shape[:2]
    colour = 2 if img.ndim == 3 else 0
    bits = 16 if img.dtype == np.uint16 else 8
    rows = np.ascontiguousarray(img.astype(">u2") if bits == 16 else img).reshape(h, -1).view(np.uint8)
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rows], axis=1)  # filter 0 on every row
    ihdr = struct.pack(">IIBBBBB", w, h, bits, colour, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", ihdr)
        + _chunk(b"IDAT", zlib.compress(raw.tobytes(), 6))
        + _chunk(b"IEND", b"")
    )


def _tiff(depth_m: np.ndarray) -> bytes:
    """An uncompressed little-endian float32 TIFF (one strip) of an HxW image in metres."""
    h, w = depth_m.shape
    data = np.ascontiguousarray(depth_m, "<f4").tobytes()
    tags = [  # (tag, type, value): 3 = SHORT, 4 = LONG
        (256, 4, w),
        (257, 4, h),
        (258, 3, 32),
        (259, 3, 1),
        (262, 3, 1),
        (273, 4, 0),
        (277, 3, 1),
        (278, 4, h),
        (279, 4, len(data)),
        (339, 3, 3),
    ]
    offset = 8 + 2 + 12 * len(tags) + 4
    ifd = struct.pack("<H", len(tags))
    for tag, typ, value in tags:
        value = offset if tag == 273 else value
        ifd += struct.pack("<HHI", tag, typ, 1) + (
            struct.pack("<HH", value, 0) if typ == 3 else struct.pack("<I", value)
        )
    return b"II*\x00" + struct.pack("<I", 8) + ifd + struct.pack("<I", 0) + data


def _mm(depth_m: np.ndarray) -> np.ndarray:
    d = np.nan_to_num(depth_m, nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(np.rint(d / MM), 0, 65535).astype(np.uint16)


def _scene(name: str) -> Any:
    from fuzzygrasp.client.synthetic import ObjectSpec, shapes_scene, synthetic_scene

    intr = _camera(name)
    if name == "box":
        return synthetic_scene(intr.width, intr.height, fx=intr.fx, fy=intr.fy, noise_m=0.001, seed=3)
    if name == "t":
        return shapes_scene("T", (300.0, 250.0), 0.4, seed=11, intrinsics=intr)
    if name == "ring":
        return shapes_scene("ring", (330.0, 230.0), 0.0, seed=5, intrinsics=intr)
    objs = (
        ObjectSpec("bar", (170.0, 170.0), 0.5),
        ObjectSpec("T", (420.0, 190.0), -0.3),
        ObjectSpec("ring", (300.0, 350.0), 0.0),
    )
    return shapes_scene(objs, seed=7, tilt_rad=math.radians(8.0), intrinsics=intr)


@functools.lru_cache(maxsize=len(SAMPLES))
def sample(name: str) -> Sample:
    """The sample ``name`` (a key of :data:`SAMPLES`), rendered on first call; KeyError for any other name."""
    if name not in SAMPLES:
        raise KeyError(name)
    sc = _scene(name)
    arrays = {"rgb": sc.rgb, "depth": sc.depth_m, "background_rgb": sc.background_rgb}
    arrays["background_depth"] = sc.background_depth_m
    files: dict[str, tuple[bytes, str]] = {}
    for part, media in sample_parts(name).items():
        a = arrays[part]
        if media == "image/tiff":
            files[part] = (_tiff(a), media)
        else:
            files[part] = (_png(a if a.dtype == np.uint8 else _mm(a)), media)
    return Sample(name, SAMPLES[name], _intrinsics(name), MM, files)


def sample_index(base_url: str) -> list[dict[str, Any]]:
    """What the page lists, without rendering: per sample its name, title, intrinsics, depth scale and
    file URLs under ``base_url``."""
    ext = {"image/png": "png", "image/tiff": "tiff"}
    return [
        {
            "name": name,
            "title": title,
            "intrinsics": _intrinsics(name),
            "depth_scale_m": MM,
            "files": {part: f"{base_url}/{name}/{part}.{ext[mt]}" for part, mt in sample_parts(name).items()},
        }
        for name, title in SAMPLES.items()
    ]
