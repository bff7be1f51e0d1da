"""The validators' slow paths: each builds the field path and message of a bad value.

The specs of :mod:`._fields` test a valid value inline and call these only when that test
fails, so their cost is paid on errors (and on unusual but valid types, numpy scalars say).
No message repeats an input string or bytes (:func:`describe`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping  # not typing.Mapping: its isinstance() goes through typing's hook
from typing import Any

import numpy as np

from fuzzygrasp.client.errors import SchemaError

MAX_STR_CHARS = 4096
MAX_KEY = 2**31  # object ids, the keys of the int maps
_isfinite = math.isfinite


def describe(v: Any) -> str:
    """What an error message may say about an input value: a finite number, or its type and size.

    Decision (hardening): error messages never repeat input bytes or strings. A client's own
    value is of no use to it in the reply, and a message that echoes it lets whoever can point
    the service at data (a shared-memory reference, say) read that data back.
    """
    if isinstance(v, bool) or v is None:
        return repr(v)
    if isinstance(v, (int, np.integer)):
        i = int(v)
        return str(i) if abs(i) < 10**18 else f"an integer of {len(str(abs(i)))} digits"
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return f"a string of {len(v)} characters"
    if isinstance(v, (bytes, bytearray, memoryview)):
        return f"{len(v)} bytes"
    if isinstance(v, (list, tuple, dict)):
        return f"a {type(v).__name__} of {len(v)} items"
    return f"a {type(v).__name__}"


# ----------------------------------------------------------------- slow paths (they build the messages)
def _num(path: str, v: Any) -> float:
    t = type(v)
    if t is float:
        if _isfinite(v):
            return v
        raise SchemaError(path, f"must be finite, got {v!r}; NaN/inf are not allowed here")
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise SchemaError(path, f"must be a number, got {type(v).__name__}")
    f = float(v)
    if not _isfinite(f):
        raise SchemaError(path, f"must be finite, got {f!r}; NaN/inf are not allowed here")
    return f


def _opt_num(path: str, v: Any) -> float | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise SchemaError(path, f"must be a number or null, got {type(v).__name__}")
    f = float(v)
    return f if _isfinite(f) else None


def _int(path: str, v: Any, lo: int, hi: int) -> int:
    if type(v) is int:
        i = v
    elif isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise SchemaError(path, f"must be an integer in {lo}..{hi}, got {describe(v)}")
    else:
        i = int(v)
    if not lo <= i <= hi:
        raise SchemaError(path, f"must be an integer in {lo}..{hi}, got {i}")
    return i


def _str(path: str, v: Any, max_chars: int = MAX_STR_CHARS, nonempty: bool = False) -> str:
    if not isinstance(v, str):
        raise SchemaError(path, f"must be a string, got {type(v).__name__}")
    if len(v) > max_chars:
        raise SchemaError(path, f"is {len(v)} characters long; the limit is {max_chars}")
    if nonempty and not v:
        raise SchemaError(path, "must not be empty")
    return v


def _bool(path: str, v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise SchemaError(path, f"must be true or false, got {type(v).__name__}")
    return bool(v)


def _vec(path: str, n: int, v: Any) -> tuple[float, ...]:
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if not isinstance(v, (tuple, list)) or len(v) != n:
        raise SchemaError(path, f"must be a sequence of {n} numbers, got {describe(v)}")
    for x in v:
        if type(x) is not float or not _isfinite(x):
            return tuple(_num(f"{path}[{i}]", x) for i, x in enumerate(v))
    return tuple(v)


def _int_dict(path: str, d: Any, lo: int, hi: int) -> dict[int, int]:
    if not isinstance(d, Mapping):
        raise SchemaError(path, f"must be a mapping int -> int, got {type(d).__name__}")
    out: dict[int, int] = {}
    for k, v in d.items():
        if type(k) is not int or not 0 <= k <= MAX_KEY:
            k = _int(f"{path}.key", k, 0, MAX_KEY)
        out[k] = v if type(v) is int and lo <= v <= hi else _int(f"{path}[{k}]", v, lo, hi)
    return out
