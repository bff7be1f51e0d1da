"""glibc's allocator told to keep freed memory for reuse, in every service process (I/O and workers).

Decided here: arrays up to 32 MiB come from and go back to the heap instead
of a fresh ``mmap``/``munmap`` each, so a request's arrays reuse the last
one's pages; the peak stays the largest request's working set.
"""

from __future__ import annotations

__all__ = ["MMAP_THRESHOLD_BYTES", "TRIM_THRESHOLD_BYTES", "tune_malloc"]

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc mallopt parameters
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024  # glibc's ceiling for this setting on 64-bit
TRIM_THRESHOLD_BYTES = 256 * 1024 * 1024


def tune_malloc() -> bool:
    """Make glibc reuse freed blocks up to 32 MiB instead of unmapping them (True if applied).

    A no-op (False) off glibc. Process-wide: call it only in service processes.
    """
    import ctypes
    import ctypes.util
    import platform

    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        ok = libc.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
        return libc.mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1 and ok
    except (OSError, AttributeError):
        return False
