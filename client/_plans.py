"""JSON objects <-> wire dataclasses, derived from the field specs (:mod:`._fields`).

A plan per class holds the keys the decoder requires and allows, the conversions between a
field's value and its JSON value, and an encoder generated from the specs (one dict display per
object, nested objects inline). The JSON encoding and the binary header share the plans; only
images differ (base64 ``data`` in JSON, ``offset``/``length`` into the buffer section in binary).
"""

from __future__ import annotations

import base64
import binascii
import dataclasses
from collections.abc import Callable
from typing import Any

from fuzzygrasp.client._fast import Slow, fast_decoder
from fuzzygrasp.client._fields import (
    Bytes,
    ImageField,
    IntMap,
    Nested,
    Seq,
    Spec,
    describe,
    wire_of,
)
from fuzzygrasp.client._types import (
    PARAM_NAME_RE,
    SCHEMA_VERSION,
    ErrorInfo,
    Image,
    PlanRequest,
    PlanResponse,
)
from fuzzygrasp.client.errors import SchemaError


def _reprefix(path: str, e: SchemaError) -> SchemaError:
    """Rewrite a dataclass-local field name ("rect.width_px") under ``path`` ("grasps[2].rect")."""
    if not path:
        return e
    f = e.field
    new = path + f[f.index(".") :] if "." in f else path
    return SchemaError(new, e.message)


_ALLOWED: dict[tuple[tuple[str, ...], tuple[str, ...]], frozenset[str]] = {}


def _obj(d: Any, path: str, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, Any]:
    where = path or "body"
    if not isinstance(d, dict):
        raise SchemaError(where, f"must be a JSON object, got {type(d).__name__}")
    for k in required:
        if k not in d:
            raise SchemaError(f"{path}.{k}" if path else k, "is missing; it is required")
    allowed = _ALLOWED.get((required, optional))
    if allowed is None:
        allowed = _ALLOWED[(required, optional)] = frozenset(required) | frozenset(optional)
    if not allowed.issuperset(d):
        for k in d:
            if k not in allowed:
                # the key is named only when it is a plain name (never repeat arbitrary input)
                name = k if PARAM_NAME_RE.fullmatch(k) else "<a key that is not a plain name>"
                raise SchemaError(
                    f"{path}.{name}" if path else name,
                    f"unknown field; remove it or fix the spelling (known: {', '.join(sorted(allowed))})",
                )
    return d


def _list(v: Any, path: str) -> list[Any]:
    if not isinstance(v, list):
        raise SchemaError(path, f"must be a JSON array, got {type(v).__name__}")
    return v


ImageOut = Callable[[str, Image], dict[str, Any]]
ImageIn = Callable[[str, Any], Image]
Decode = Callable[[Any, str, ImageIn], Any]
_ENVELOPE_VALUES = {"schema_version": SCHEMA_VERSION}  # what the encoder writes for an envelope key
_new = object.__new__


def _key_int(path: str, k: str) -> int:
    if not (isinstance(k, str) and k.isascii() and k.isdigit() and len(k) <= 10):
        raise SchemaError(path, f"keys must be object ids written as decimal strings, got {describe(k)}")
    return int(k)


def _int_map(d: Any, path: str) -> dict[int, Any]:
    if not isinstance(d, dict):
        raise SchemaError(path, f"must be a JSON object, got {type(d).__name__}")
    return {_key_int(path, k): v for k, v in d.items()}


def _int_map_in(spec: IntMap) -> Decode:
    if not isinstance(spec.value, IntMap):
        return lambda v, path, image_in: _int_map(v, path)
    inner = _int_map_in(spec.value)
    return lambda v, path, image_in: {k: inner(x, f"{path}.{k}", image_in) for k, x in _int_map(v, path).items()}


def _b64(v: Any) -> str:
    return base64.b64encode(v).decode("ascii")


def _from_json(spec: Spec) -> Decode | None:
    """The conversion of one field's JSON value to the value its class takes; None: as it is."""
    if isinstance(spec, ImageField):
        return lambda v, path, image_in: image_in(path, v)
    if isinstance(spec, Nested):
        cls = spec.cls
        return lambda v, path, image_in: _decode(cls, v, path, image_in)
    if isinstance(spec, Seq):
        cls = spec.cls
        return lambda v, path, image_in: [
            _decode(cls, x, f"{path}[{i}]", image_in) for i, x in enumerate(_list(v, path))
        ]
    if isinstance(spec, IntMap):
        return _int_map_in(spec)
    return None


def _to_json(spec: Spec, key: str, x: str, ref: Callable[[Any], str], depth: int = 0) -> str:
    """A Python expression: the JSON value of the field value ``x`` (``image_out`` is in scope)."""
    if isinstance(spec, ImageField):
        return f"image_out({key!r}, {x})"
    if isinstance(spec, Nested):
        return _plan(spec.cls).display(x, ref, depth) or f"{ref(_plan(spec.cls).encode)}({x}, image_out)"
    if isinstance(spec, Seq):
        item = f"_x{depth}"
        e = _plan(spec.cls).display(item, ref, depth + 1) or f"{ref(_plan(spec.cls).encode)}({item}, image_out)"
        return f"[{e} for {item} in {x}]"
    if isinstance(spec, IntMap):
        k, w = f"_k{depth}", f"_w{depth}"
        return f"{{str({k}): {_to_json(spec.value, key, w, ref, depth + 1)} for {k}, {w} in {x}.items()}}"
    if isinstance(spec, Bytes):
        return f"{ref(_b64)}({x})"
    return x


class _Plan:
    """The codec's view of one wire dataclass (see the comment above)."""

    def __init__(self, cls: type) -> None:
        wt = self.wt = wire_of(cls)
        self.cls, self.required, self.optional = cls, wt.required, wt.optional
        self.envelope = tuple(wt.envelope)
        # checked right after the keys, before any conversion: the envelope, and a schema_version field
        self.first = tuple(
            (n, c) for n, c in (*wt.envelope_checks, *wt.checks) if n in wt.envelope or n == "schema_version"
        )
        self.null_optional = tuple(n for n in wt.optional if n not in wt.envelope) if wt.null_is_default else ()
        conv = {n: _from_json(s) for n, s in wt.specs.items()}
        # sequences first, then the rest in wire order: the order in which errors have always been found
        dec = [n for n in wt.order if conv.get(n) is not None]
        self.decode: tuple[tuple[str, Decode], ...] = tuple(
            (n, dec_n)
            for n in sorted(dec, key=lambda n: not isinstance(wt.specs[n], Seq))
            if (dec_n := conv[n]) is not None
        )
        self.n_fields = len(wt.specs)
        self.defaults = tuple(
            (f.name, f.default, f.default_factory)
            for f in dataclasses.fields(cls)
            if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        )
        self.encode: Callable[[Any, ImageOut], dict[str, Any]] = self._compile_encode()

    def display(self, x: str, ref: Callable[[Any], str], depth: int) -> str | None:
        """A dict display of the object ``x`` (nested objects inline), or None when the class leaves
        keys out (a None image or nested object) and so needs statements."""
        items = [f"{k!r}: {ref(_ENVELOPE_VALUES[k])}" for k in self.envelope]
        for key in self.wt.order:
            spec = self.wt.specs.get(key)
            if spec is None:
                continue
            if spec.nullable and isinstance(spec, Nested):
                return None
            items.append(f"{key!r}: {_to_json(spec, key, f'{x}.{key}', ref, depth)}")
        return f"{{{', '.join(items)}}}"

    def _compile_encode(self) -> Callable[[Any, ImageOut], dict[str, Any]]:
        """``encode(obj, image_out)``: the JSON object, keys in wire order; a None image or nested object
        is left out. Generated from the specs, like the validators (one dict display per object)."""
        ns: dict[str, Any] = {}

        def ref(obj: Any) -> str:
            name = f"_r{len(ns)}"
            ns[name] = obj
            return name

        items = [f"{k!r}: {ref(_ENVELOPE_VALUES[k])}" for k in self.envelope]
        later: list[str] = []
        for key in self.wt.order:
            spec = self.wt.specs.get(key)
            if spec is None:
                continue
            if spec.nullable and isinstance(spec, Nested):
                later += [
                    f"    v = o.{key}",
                    "    if v is not None:",
                    f"        out[{key!r}] = {_to_json(spec, key, 'v', ref)}",
                ]
            elif later:
                later.append(f"    out[{key!r}] = {_to_json(spec, key, f'o.{key}', ref)}")
            else:
                items.append(f"{key!r}: {_to_json(spec, key, f'o.{key}', ref)}")
        src = ["def encode(o, image_out):", f"    out = {{{', '.join(items)}}}", *later, "    return out"]
        exec("\n".join(src), ns)  # noqa: S102 - source built above from the specs, no input
        return ns["encode"]


_PLANS: dict[type, _Plan] = {}


def _plan(cls: type) -> _Plan:
    p = _PLANS.get(cls)
    if p is None:
        p = _PLANS[cls] = _Plan(cls)
    return p


def _encode(obj: Any, image_out: ImageOut) -> dict[str, Any]:
    """The JSON object of a wire dataclass (the envelope keys first)."""
    return (_PLANS.get(type(obj)) or _plan(type(obj))).encode(obj, image_out)


def _make(path: str, p: _Plan, kw: dict[str, Any]) -> Any:
    """``p.cls(**kw)`` for checked keys: the same ``__post_init__``, without the frozen ``__init__``'s
    one ``object.__setattr__`` per field (a decoded response builds dozens of objects)."""
    obj: Any = _new(p.cls)
    od = obj.__dict__
    od.update(kw)
    if len(od) != p.n_fields:
        for name, default, factory in p.defaults:
            if name not in od:
                od[name] = default if factory is dataclasses.MISSING else factory()
    try:
        obj.__post_init__()
    except SchemaError as e:
        raise _reprefix(path, e) from None
    return obj


def _decode(cls: type, d: Any, path: str, image_in: ImageIn) -> Any:
    """A wire dataclass from its JSON object at ``path`` ("" for a message). Owns ``d`` (edits it)."""
    p = _PLANS.get(cls) or _plan(cls)
    d = _obj(d, path, p.required, p.optional)
    for name, check in p.first:
        if name in d:
            check(d.pop(name) if name in p.envelope else d[name])
    for name in p.null_optional:
        if name in d and d[name] is None:
            del d[name]
    for name, from_json in p.decode:
        if name in d:
            d[name] = from_json(d[name], f"{path}.{name}" if path else name, image_in)
    return _make(path, p, d)


_IMAGE = wire_of(Image)
_IMAGE_DATA = next(n for n, s in _IMAGE.specs.items() if isinstance(s, Bytes))  # "data"
_IMAGE_META = tuple(n for n in _IMAGE.specs if n != _IMAGE_DATA)  # encoding, width, height
_IMAGE_BINARY_KEYS = (*_IMAGE_META, "offset", "length")
# img -> {"encoding": img.encoding, "width": img.width, "height": img.height}, as one dict display
_image_meta = eval(f"lambda img: {{{', '.join(f'{k!r}: img.{k}' for k in _IMAGE_META)}}}")


def _image_json(path: str, img: Image) -> dict[str, Any]:
    return _encode(img, _image_json)


def _no_images(path: str, d: Any) -> Image:  # pragma: no cover - an error holds no image
    raise SchemaError(path, "an image cannot appear here")


def _image_from_json(path: str, d: Any) -> Image:
    d = _obj(d, path, _IMAGE.required)
    s = d[_IMAGE_DATA]
    if not isinstance(s, str):
        raise SchemaError(f"{path}.{_IMAGE_DATA}", f"must be a base64 string, got {type(s).__name__}")
    try:
        d[_IMAGE_DATA] = base64.b64decode(s, validate=True)
    except (binascii.Error, ValueError) as e:
        raise SchemaError(
            f"{path}.{_IMAGE_DATA}", f"is not valid base64 ({e}); send standard base64 with padding"
        ) from None
    return _make(path, _plan(Image), d)


def _decode_message(cls: type, d: Any, image_in: ImageIn, fast_image_in: ImageIn | None = None) -> Any:
    """The compiled decoder (:mod:`._fast`) for input it accepts as it is; the reference for the rest.

    ``fast_image_in``: an ``image_in`` that leaves its dict as it is (default: ``image_in`` on a copy)."""
    try:
        return fast_decoder(cls)(d, fast_image_in or (lambda path, v: image_in(path, dict(v))))
    except (Slow, SchemaError):
        return _decode(cls, d, "", image_in)


def _request_from(d: Any, image_in: ImageIn, fast_image_in: ImageIn | None = None) -> PlanRequest:
    return _decode_message(PlanRequest, d, image_in, fast_image_in)


def _response_from(d: Any) -> PlanResponse:
    return _decode_message(PlanResponse, d, _image_from_json)  # only diagnostics.labels, base64 in both encodings


def _error_from(d: Any) -> ErrorInfo:
    return _decode_message(ErrorInfo, d, _no_images)
