"""Compiled decoders for the wire dataclasses: one generated function per class, built once.

Decision: a decoder here only *accepts*. It reads a JSON object (never edits it) and returns the
object when every value is valid as it is (the test of each field's :meth:`Spec.fast`, a Vec's
finite floats, an IntMap's decimal keys); at the first doubt it raises :class:`Slow` and the
caller decodes the same, untouched input with the reference decoder (:func:`._plans._decode`),
which decides every error and every normalisation. So a valid message gets the same object and a
bad one the same error as before, by construction; the tests compare the two on random input.

A class whose ``__post_init__`` is exactly ``check_all`` (the field checks this decoder has just
made) is built without it, and so is the request, whose extra rules are mirrored here
(:func:`_request_mirror`); the others (images) get their ``__post_init__``. ``image_in`` must
only read its dict (the reference may still need it).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from fuzzygrasp.client._check import MAX_KEY
from fuzzygrasp.client._fields import (
    ImageField,
    Int,
    IntMap,
    Nested,
    Num,
    Seq,
    Spec,
    StrMap,
    Vec,
    wire_of,
)
from fuzzygrasp.client._types import PlanRequest
from fuzzygrasp.client.errors import SchemaError

_INF = math.inf
_MISSING = object()
_new = object.__new__

ImageIn = Callable[[str, Any], Any]
Fast = Callable[[Any, ImageIn], Any]


class Slow(Exception):
    """The input needs the reference decoder (an error, or a value it normalises)."""


def _post_init_is_check_all(cls: type) -> bool:
    """True when ``cls.__post_init__`` is the one-line ``Cls.__wire__.check_all(self)``."""
    f = cls.__dict__.get("__post_init__")
    code = getattr(f, "__code__", None)
    return (
        code is not None
        and code.co_names == (cls.__name__, "__wire__", "check_all")
        and code.co_consts
        in (
            (None,),
            (),
        )
    )


def _int_map(v: Any, lo: int, hi: int) -> dict[int, int]:
    """``{"3": 2}`` -> ``{3: 2}`` when every key is a decimal id and every value an int in lo..hi."""
    if type(v) is not dict:
        raise Slow
    out: dict[int, int] = {}
    for k, x in v.items():
        if not (type(k) is str and k.isascii() and k.isdigit() and len(k) <= 10):
            raise Slow
        i = int(k)
        if i > MAX_KEY or type(x) is not int or not lo <= x <= hi:
            raise Slow
        out[i] = x
    return out


def _int_map2(v: Any, lo: int, hi: int) -> dict[int, dict[int, int]]:
    if type(v) is not dict:
        raise Slow
    out: dict[int, dict[int, int]] = {}
    for k, x in v.items():
        if not (type(k) is str and k.isascii() and k.isdigit() and len(k) <= 10):
            raise Slow
        i = int(k)
        if i > MAX_KEY:
            raise Slow
        out[i] = _int_map(x, lo, hi)
    return out


def _str_map_ge(v: Any, key_chars: int, ge: float) -> dict[str, float]:
    """A stage -> ms map whose values are finite floats >= ge, as it is (a copy)."""
    if type(v) is not dict:
        raise Slow
    for k, x in v.items():
        if type(k) is not str or len(k) > key_chars or type(x) is not float or not ge <= x < _INF:
            raise Slow
    return dict(v)


class _Compiler:
    def __init__(self) -> None:
        self.ns: dict[str, Any] = {"Slow": Slow, "_INF": _INF, "_MISSING": _MISSING, "_new": _new}

    def ref(self, obj: Any) -> str:
        name = f"_r{len(self.ns)}"
        self.ns[name] = obj
        return name

    def field(self, spec: Spec, check: Callable[[Any], Any], v: str) -> list[str]:
        """Statements that test the JSON value ``v`` and leave the field's value in ``v``."""
        ref = self.ref
        if isinstance(spec, ImageField):
            lines = [
                f"if type({v}) is not dict: raise Slow",
                f"{v} = image_in('', {v})",
                f"if {v}.encoding not in {ref(frozenset(spec.encodings))}: raise Slow",
            ]
            return lines
        if isinstance(spec, Nested):
            return [f"{v} = {ref(fast_decoder_ref(spec.cls))}[0]({v}, image_in)"]
        if isinstance(spec, Seq):
            dec = ref(fast_decoder_ref(spec.cls))
            return [
                f"if type({v}) is not list: raise Slow",
                f"_f = {dec}[0]",
                f"{v} = tuple([_f(_x, image_in) for _x in {v}])",
            ]
        if isinstance(spec, Vec):
            xs = [f"_x{i}" for i in range(spec.n)]
            lines = [
                f"if type({v}) is not list or len({v}) != {spec.n}: raise Slow",
                f"{', '.join(xs)}, = {v}",
                "if not (" + " and ".join(f"type({x}) is float and -_INF < {x} < _INF" for x in xs) + "): raise Slow",
                f"{v} = tuple({v})",
            ]
            if spec.unit:
                sq = " + ".join(f"{x} * {x}" for x in xs)
                lines.append(f"if abs({ref(math.sqrt)}({sq}) - 1.0) > 1e-3: raise Slow")
            return lines
        if isinstance(spec, IntMap):
            val = spec.value
            if isinstance(val, Int):
                return [f"{v} = {ref(_int_map)}({v}, {val.lo!r}, {val.hi!r})"]
            if isinstance(val, IntMap) and isinstance(val.value, Int):
                return [f"{v} = {ref(_int_map2)}({v}, {val.value.lo!r}, {val.value.hi!r})"]
        if isinstance(spec, StrMap):
            val = spec.value
            if (
                isinstance(val, Num)
                and val.ge is not None
                and val.gt is None
                and not (val.nullable or val.nonfinite_null)
            ):
                return [f"{v} = {ref(_str_map_ge)}({v}, {spec.key_chars!r}, {val.ge!r})"]
        fast = spec.fast(v, ref)
        if fast is not None:
            return [f"if not ({fast}): raise Slow"]
        return [f"{v} = {ref(check)}({v})"]  # its own checker: a SchemaError sends the input to the reference

    def compile(self, cls: type) -> Fast:
        wt = wire_of(cls)
        ref = self.ref
        fields = dataclasses.fields(cls)
        mirror = _MIRRORS.get(cls)
        full = mirror is not None or _post_init_is_check_all(cls)
        req, allowed = frozenset(wt.required), frozenset(wt.required) | frozenset(wt.optional)
        body = [
            f"if type(d) is not dict or not ({ref(req)} <= d.keys() <= {ref(allowed)}): raise Slow",
        ]
        for name, spec in wt.envelope.items():
            body.append(f"_e = d.get({name!r}, _MISSING)")
            fast = spec.fast("_e", ref)
            check = ref(spec.checker(name))
            body.append(f"if _e is not _MISSING and not ({fast}): {check}(_e)" if fast else f"{check}(_e)")
        items: list[str] = []
        for i, f in enumerate(fields):
            v = f"v{i}"
            spec = wt.specs[f.name]
            if f.name in wt.required:
                body.append(f"{v} = d[{f.name!r}]")
                body += self.field(spec, wt.check[f.name], v) if full else self.conversion(spec, v)
            else:
                default = (
                    f"{ref(f.default_factory)}()" if f.default_factory is not dataclasses.MISSING else ref(f.default)
                )
                null = f" or {v} is None" if wt.null_is_default else ""
                body.append(f"{v} = d.get({f.name!r}, _MISSING)")
                body.append(f"if {v} is _MISSING{null}:")
                body.append(f"    {v} = {default}")
                body.append("else:")
                conv = self.field(spec, wt.check[f.name], v) if full else self.conversion(spec, v)
                body += [f"    {s}" for s in conv] or ["    pass"]
            items.append(f"{f.name!r}: {v}")
        if full:
            local = {f.name: f"v{i}" for i, f in enumerate(fields)}
            body += mirror(local) if mirror is not None else []
            body += [f"{ref(c)}({local[n]})" for n, c in wt.limits]
            body += ["o = _new(_cls)", f"o.__dict__.update({{{', '.join(items)}}})", "return o"]
        else:
            body += [f"return {ref(_construct)}(_cls, {{{', '.join(items)}}})"]
        self.ns["_cls"] = cls
        src = "def fast(d, image_in):\n" + "\n".join(f"    {s}" for s in body)
        exec(src, self.ns)  # noqa: S102 - source built above from the specs, no input
        fn: Fast = self.ns["fast"]
        fn.__qualname__ = f"fast_{cls.__name__}"
        return fn

    def conversion(self, spec: Spec, v: str) -> list[str]:
        """For a class with its own ``__post_init__``: only the conversions the reference decoder makes
        (nested objects, images, sequences); the values themselves are checked by ``__post_init__``."""
        if isinstance(spec, (Nested, Seq)):
            return self.field(spec, lambda x: x, v)
        return []


def _request_mirror(v: dict[str, str]) -> list[str]:
    """What ``PlanRequest.__post_init__`` checks beyond the fields' own checks: each image of the
    intrinsics' size, and both background images or neither (tests pin its source to this)."""
    w, h = f"{v['intrinsics']}.width", f"{v['intrinsics']}.height"
    lines = [f"if ({v['background_rgb']} is None) != ({v['background_depth']} is None): raise Slow"]
    for name in ("rgb", "depth", "background_rgb", "background_depth", "mask"):
        img = v[name]
        lines.append(f"if {img} is not None and ({img}.width != {w} or {img}.height != {h}): raise Slow")
    return lines


# classes whose __post_init__ is check_all plus the rules of a mirror (statements on the fields' locals)
_MIRRORS: dict[type, Callable[[dict[str, str]], list[str]]] = {PlanRequest: _request_mirror}


def _construct(cls: type, kw: dict[str, Any]) -> Any:
    """``cls(**kw)`` without the frozen ``__init__``'s setattr per field; its ``__post_init__`` runs."""
    o: Any = _new(cls)
    o.__dict__.update(kw)
    try:
        o.__post_init__()
    except SchemaError:
        raise Slow from None
    return o


_DECODERS: dict[type, list[Fast]] = {}


def fast_decoder_ref(cls: type) -> list[Fast]:
    """A one-item list holding ``cls``'s decoder, compiled on first use (classes refer to each other)."""
    box = _DECODERS.get(cls)
    if box is None:
        box = _DECODERS[cls] = [lambda d, image_in: _first(cls, d, image_in)]
    return box


def _first(cls: type, d: Any, image_in: ImageIn) -> Any:
    fn = _Compiler().compile(cls)
    _DECODERS[cls][0] = fn
    return fn(d, image_in)


def fast_decoder(cls: type) -> Fast:
    """``decode(d, image_in)``: the object of the JSON object ``d``, or :class:`Slow`."""
    return fast_decoder_ref(cls)[0]
