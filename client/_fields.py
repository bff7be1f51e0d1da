"""Field specs: the one definition of each field of the wire schema.

Every dataclass field of :mod:`._types` carries a spec in its metadata (``field(metadata=wire(spec))``): its
kind and constraints. From the specs come the validators run by ``__post_init__``, the codec's
key lists and conversions (:mod:`._codec`) and the JSON Schema of the OpenAPI document
(:func:`json_schema`), so adding or changing a field is one edit.

A valid value costs its spec's inline test (:meth:`Spec.fast`, compiled into each class's
``check_all``); the message of a bad one is built by the slow paths of :mod:`._check`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping  # not typing.Mapping: its isinstance() goes through typing's hook
from typing import Any

import numpy as np

from fuzzygrasp.client._check import (
    MAX_KEY,
    MAX_STR_CHARS,
    _bool,
    _int,
    _int_dict,
    _num,
    _opt_num,
    _str,
    _vec,
    describe,
)
from fuzzygrasp.client.errors import SchemaError

WIRE = "wire"  # the metadata key of a field's spec
Check = Callable[[Any], Any]
Ref = Callable[[Any], str]
_INF = math.inf
_isfinite = math.isfinite
_setattr = object.__setattr__  # (obj, name, value): frozen dataclasses normalise their own fields


def _nullable(s: dict[str, Any]) -> dict[str, Any]:
    return {"anyOf": [s, {"type": "null"}]}


# ----------------------------------------------------------------- specs
class _Record:
    """Settings given by keyword (or by ``_positional`` name), class attributes the defaults.

    Not dataclasses: specs are built once, at import, and a dataclass per spec kind would double
    the import cost of the schema for nothing.
    """

    _positional: tuple[str, ...] = ()
    _names: frozenset[str] = frozenset()

    def __init_subclass__(cls) -> None:
        cls._names = frozenset(n for c in cls.__mro__ for n in vars(c).get("__annotations__", {}) if n[0] != "_")

    def __init__(self, *args: Any, **kw: Any) -> None:
        if len(args) > len(self._positional):
            raise TypeError(f"{type(self).__name__} takes at most {len(self._positional)} positional arguments")
        kw.update(zip(self._positional, args))
        for k, v in kw.items():
            if k not in self._names:
                raise TypeError(f"{type(self).__name__} has no setting {k!r}")
            setattr(self, k, v)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in vars(self).items())})"


class Limit(_Record):
    """A plausibility bound with its own message (``{}`` is the value), checked after the field's own check."""

    lo: float | None = None
    hi: float | None = None
    message: str = ""

    def checker(self, path: str) -> Check:
        lo = -_INF if self.lo is None else self.lo
        hi = _INF if self.hi is None else self.hi
        message = self.message

        def check(v: Any) -> Any:
            if v is not None and not lo <= v <= hi:
                raise SchemaError(path, message.format(v))
            return v

        return check

    def schema(self) -> dict[str, Any]:
        return {k: v for k, v in (("minimum", self.lo), ("maximum", self.hi)) if v is not None}


class Spec(_Record):
    """A field's kind and constraints. ``required``: on the wire (None: when the field has no default)."""

    required: bool | None = None
    doc: str = ""
    nullable: bool = False  # None (JSON null) is a value of the field
    limit: Limit | None = None

    def checker(self, path: str) -> Check:
        """The validator of a value at ``path``: returns the normalised value or raises SchemaError."""
        raise NotImplementedError

    def fast(self, v: str, ref: Ref) -> str | None:
        """A Python expression, true when the value named ``v`` is valid as it is (the checker would
        return it unchanged); None: always run the checker. ``ref(obj)`` names an object for it."""
        return None

    def schema(self, sent: bool) -> dict[str, Any]:
        """The JSON Schema of the field's value (``sent``: as the encoder writes it, else as the decoder accepts it)."""
        raise NotImplementedError

    def json_schema(self, sent: bool) -> dict[str, Any]:
        s = self.schema(sent)
        if self.limit is not None:
            s.update(self.limit.schema())
        if self.doc:
            s["description"] = self.doc
        return _nullable(s) if self.nullable else s


class Num(Spec):
    """A finite number (int or float; stored as float), ``> gt`` / ``>= ge`` when given.

    ``nonfinite_null``: NaN/inf become None instead of an error ("no finite value" is information).
    """

    gt: int | None = None
    ge: int | None = None
    nonfinite_null: bool = False

    def checker(self, path: str) -> Check:
        gt, ge = self.gt, self.ge
        if self.nonfinite_null:
            if ge is None:

                def check(v: Any) -> Any:
                    return v if type(v) is float and _isfinite(v) else _opt_num(path, v)

                return check

            def check_ge(v: Any) -> Any:
                if type(v) is float and ge <= v < _INF:
                    return v
                w = _opt_num(path, v)
                if w is not None and w < ge:
                    raise SchemaError(path, f"must be >= {ge} or null, got {w!r}")
                return w

            return check_ge
        if gt is not None:

            def base(v: Any) -> Any:
                if type(v) is float and gt < v < _INF:
                    return v
                f = _num(path, v)
                if f <= gt:
                    raise SchemaError(path, f"must be > {gt}, got {f!r}")
                return f
        elif ge is not None:

            def base(v: Any) -> Any:
                if type(v) is float and ge <= v < _INF:
                    return v
                f = _num(path, v)
                if f < ge:
                    raise SchemaError(path, f"must be >= {ge}, got {f!r}")
                return f
        else:

            def base(v: Any) -> Any:
                return v if type(v) is float and _isfinite(v) else _num(path, v)

        if not self.nullable:
            return base
        return lambda v: None if v is None else base(v)

    def fast(self, v: str, ref: Ref) -> str | None:
        lo = (
            f"{self.gt!r} < {v}"
            if self.gt is not None
            else f"{self.ge!r} <= {v}"
            if self.ge is not None
            else f"-_INF < {v}"
        )
        e = f"type({v}) is float and {lo} < _INF"
        return f"{v} is None or ({e})" if self.nullable or self.nonfinite_null else e

    def schema(self, sent: bool) -> dict[str, Any]:
        s: dict[str, Any] = {"type": "number"}
        if self.gt is not None:
            s["exclusiveMinimum"] = self.gt
        if self.ge is not None:
            s["minimum"] = self.ge
        return s

    def json_schema(self, sent: bool) -> dict[str, Any]:
        s = super().json_schema(sent)
        return _nullable(s) if self.nonfinite_null else s


class Int(Spec):
    """An integer in ``lo..hi`` (not a bool, not a float)."""

    _positional = ("lo", "hi")

    lo: int = 0
    hi: int = MAX_KEY

    def checker(self, path: str) -> Check:
        lo, hi = self.lo, self.hi

        def check(v: Any) -> Any:
            return v if type(v) is int and lo <= v <= hi else _int(path, v, lo, hi)

        return check

    def fast(self, v: str, ref: Ref) -> str | None:
        return f"type({v}) is int and {self.lo!r} <= {v} <= {self.hi!r}"

    def schema(self, sent: bool) -> dict[str, Any]:
        return {"type": "integer", "minimum": self.lo, "maximum": self.hi}


class Str(Spec):
    """A string of at most ``max_chars`` characters (``nonempty``: at least one)."""

    max_chars: int = MAX_STR_CHARS
    nonempty: bool = False

    def checker(self, path: str) -> Check:
        m, nonempty, nullable = self.max_chars, self.nonempty, self.nullable

        def check(v: Any) -> Any:
            if type(v) is str and len(v) <= m and (v or not nonempty):
                return v
            if v is None and nullable:
                return None
            return _str(path, v, m, nonempty)

        return check

    def fast(self, v: str, ref: Ref) -> str | None:
        e = f"type({v}) is str and len({v}) <= {self.max_chars!r}" + (f" and {v} != ''" if self.nonempty else "")
        return f"{v} is None or ({e})" if self.nullable else e

    def schema(self, sent: bool) -> dict[str, Any]:
        s: dict[str, Any] = {"type": "string", "maxLength": self.max_chars}
        if self.nonempty:
            s["minLength"] = 1
        return s


class Pattern(Str):
    """A string that fully matches ``regex`` (a compiled pattern whose fullmatch bounds the length).

    Messages come from ``slow(path, v, nonempty)``; the JSON Schema gets ``schema_pattern``.
    """

    regex: Any = None
    schema_pattern: str = ""
    slow: Callable[[str, Any, bool], Any] | None = None

    def checker(self, path: str) -> Check:
        fullmatch, nonempty, slow = self.regex.fullmatch, self.nonempty, self.slow
        assert slow is not None

        def check(v: Any) -> Any:
            if type(v) is str and (fullmatch(v) or not (v or nonempty)):
                return v
            return slow(path, v, nonempty)

        return check

    def fast(self, v: str, ref: Ref) -> str | None:
        m = f"{ref(self.regex.fullmatch)}({v})"
        return f"type({v}) is str and ({m} is not None" + (")" if self.nonempty else f" or {v} == '')")

    def schema(self, sent: bool) -> dict[str, Any]:
        return dict(super().schema(sent), pattern=self.schema_pattern)


class Bool(Spec):
    """true or false."""

    def checker(self, path: str) -> Check:
        return lambda v: v if v is True or v is False else _bool(path, v)

    def fast(self, v: str, ref: Ref) -> str | None:
        return f"{v} is True or {v} is False"

    def schema(self, sent: bool) -> dict[str, Any]:
        return {"type": "boolean"}


class Vec(Spec):
    """``n`` finite numbers, stored as a tuple; ``unit``: of norm 1 (within 1e-3), a quaternion."""

    n: int = 2
    unit: bool = False

    def checker(self, path: str) -> Check:
        n = self.n
        if not self.unit:
            return functools.partial(_vec, path, n)
        assert n == 4, "unit: a quaternion"

        def check(v: Any) -> Any:
            q = _vec(path, 4, v)
            if abs(math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1.0) > 1e-3:
                raise SchemaError(path, f"must be a unit quaternion (x, y, z, w), norm is {math.hypot(*q):.4f}")
            return q

        return check

    def schema(self, sent: bool) -> dict[str, Any]:
        return {"type": "array", "items": {"type": "number"}, "minItems": self.n, "maxItems": self.n}


class Enum(Spec):
    """One of ``values`` (strings); ``message`` may use ``{got}`` (:func:`describe`) and ``{allowed}``."""

    values: tuple[str, ...] = ()
    message: str = "must be one of {allowed}, got {got}"

    def checker(self, path: str) -> Check:
        values, message = self.values, self.message

        def check(v: Any) -> Any:
            if v in values:
                return v
            raise SchemaError(path, message.format(got=describe(v), allowed=", ".join(values)))

        return check

    def fast(self, v: str, ref: Ref) -> str | None:
        return f"type({v}) is str and {v} in {ref(frozenset(self.values))}"

    def schema(self, sent: bool) -> dict[str, Any]:
        return {"type": "string", "enum": list(self.values)}


class Bytes(Spec):
    """Raw bytes: base64 in the JSON encoding, a slice of the buffer section in the binary one."""

    doc: str = "base64 of the image bytes"

    def checker(self, path: str) -> Check:  # Image checks its data itself (the size depends on the other fields)
        return lambda v: v

    def schema(self, sent: bool) -> dict[str, Any]:
        return {"type": "string", "format": "byte"}


class Nested(Spec):
    """An instance of the wire dataclass ``cls`` (a JSON object)."""

    cls: type = object

    def checker(self, path: str) -> Check:
        cls, nullable = self.cls, self.nullable
        name = cls.__name__
        msg = f"must be {'an' if name[0] in 'AEIOU' else 'a'} {name}{' or None' if nullable else ''}, got "

        def check(v: Any) -> Any:
            if isinstance(v, cls) or (v is None and nullable):
                return v
            raise SchemaError(path, msg + type(v).__name__)

        return check

    def fast(self, v: str, ref: Ref) -> str | None:
        e = f"isinstance({v}, {ref(self.cls)})"
        return f"{v} is None or {e}" if self.nullable else e

    def schema(self, sent: bool) -> dict[str, Any]:
        return json_schema(self.cls, sent)


class ImageField(Nested):
    """An Image whose encoding is one of ``encodings`` (the image's own checks are the Image's)."""

    encodings: tuple[str, ...] = ()

    def checker(self, path: str) -> Check:
        cls: Any = self.cls
        nullable, allowed = self.nullable, self.encodings
        msg = f"is not allowed for {path}; use one of {', '.join(allowed)}"

        def check(img: Any) -> Any:
            if img is None and nullable:
                return None
            if not isinstance(img, cls):
                raise SchemaError(path, f"must be an Image, got {type(img).__name__}; use Image.from_array(arr)")
            if img.encoding not in allowed:
                raise SchemaError(f"{path}.encoding", f"{img.encoding} {msg}")
            return img

        return check

    def fast(self, v: str, ref: Ref) -> str | None:
        return None

    def schema(self, sent: bool) -> dict[str, Any]:
        s = json_schema(self.cls, sent)
        s["properties"]["encoding"] = dict(s["properties"]["encoding"], enum=list(self.encodings))
        return s


class Seq(Spec):
    """A sequence of ``cls`` instances, stored as a tuple (a JSON array)."""

    cls: type = object

    def checker(self, path: str) -> Check:
        cls = self.cls
        msg = f"must be a sequence of {cls.__name__}"

        def check(v: Any) -> Any:
            t = tuple(v) if isinstance(v, (list, tuple)) else v
            if not isinstance(t, tuple) or not all(isinstance(x, cls) for x in t):
                raise SchemaError(path, msg)
            return t

        return check

    def schema(self, sent: bool) -> dict[str, Any]:
        return {"type": "array", "items": json_schema(self.cls, sent)}


class IntMap(Spec):
    """Object id (0..2**31) -> ``value`` (an :class:`Int` or another IntMap); JSON keys are decimal strings."""

    value: Spec = Int()
    message: str = ""  # when the value is not a mapping; "" = "must be a mapping int -> int, got <type>"

    def checker(self, path: str) -> Check:
        return lambda d: self.check_at(path, d)

    def check_at(self, path: str, d: Any) -> dict[int, Any]:
        val = self.value
        if self.message and not isinstance(d, Mapping):
            raise SchemaError(path, self.message)
        if isinstance(val, Int):
            return _int_dict(path, d, val.lo, val.hi)
        if not isinstance(d, Mapping):
            raise SchemaError(path, f"must be a mapping int -> int, got {type(d).__name__}")
        assert isinstance(val, IntMap)
        return {_int(f"{path}.key", k, 0, MAX_KEY): val.check_at(f"{path}[{k}]", v) for k, v in d.items()}

    def schema(self, sent: bool) -> dict[str, Any]:
        return {
            "type": "object",
            "propertyNames": {"pattern": "^[0-9]{1,10}$"},
            "additionalProperties": self.value.json_schema(sent),
        }


class StrMap(Spec):
    """Name (at most ``key_chars`` characters) -> ``value``."""

    value: Spec = Num()
    key_chars: int = 64
    message: str = "must be a mapping"

    def checker(self, path: str) -> Check:
        val, m, message = self.value, self.key_chars, self.message

        def check(t: Any) -> Any:
            if not isinstance(t, Mapping):
                raise SchemaError(path, message)
            out: dict[str, Any] = {}
            for k, v in t.items():
                if type(k) is not str or len(k) > m:
                    _str(f"{path}.key", k, m)
                out[k] = val.checker(f"{path}.{k}")(v)
            return out

        return check

    def schema(self, sent: bool) -> dict[str, Any]:
        return {
            "type": "object",
            "propertyNames": {"maxLength": self.key_chars},
            "additionalProperties": self.value.json_schema(sent),
        }


class Params(Spec):
    """Planner parameter overrides: at most ``max_items`` names matching ``names`` -> number or string."""

    names: Any = None  # compiled regex of a name
    name_pattern: str = ""  # the same, for the JSON Schema
    max_items: int = 64
    max_chars: int = 256  # of a string value

    def checker(self, path: str) -> Check:
        return lambda v: self.check_at(path, v)

    def check_at(self, path: str, params: Any) -> dict[str, float | int | str]:
        if not isinstance(params, Mapping):
            raise SchemaError(path, f"must be a mapping name -> number|string, got {type(params).__name__}")
        if len(params) > self.max_items:
            raise SchemaError(path, f"has {len(params)} entries; the limit is {self.max_items}")
        out: dict[str, float | int | str] = {}
        for k, v in params.items():
            if not isinstance(k, str) or not self.names.fullmatch(k):
                raise SchemaError(
                    path,
                    f"keys must be non-empty parameter names ([A-Za-z_][A-Za-z0-9_]*, <= 64 chars), got {describe(k)}",
                )
            p = f"{path}.{k}"
            if isinstance(v, str):
                out[k] = _str(p, v, self.max_chars)
            elif isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)):
                out[k] = int(v)
            elif isinstance(v, (float, np.floating)):
                out[k] = _num(p, v)
            else:
                raise SchemaError(p, f"must be a number or a string, got {type(v).__name__}")
        return out

    def schema(self, sent: bool) -> dict[str, Any]:
        return {
            "type": "object",
            "maxProperties": self.max_items,
            "propertyNames": {"pattern": self.name_pattern},
            "additionalProperties": {"anyOf": [{"type": "number"}, {"type": "string", "maxLength": self.max_chars}]},
        }


def wire(spec: Spec) -> dict[str, Spec]:
    """The metadata of a field defined by ``spec``: ``x: float = field(metadata=wire(Num(gt=0)))``."""
    return {WIRE: spec}


# ----------------------------------------------------------------- classes
class WireType:
    """What the validators, the codec and the JSON Schema need of one wire dataclass, computed once.

    ``prefix``: the first part of the field paths its validators name ("grasp" -> "grasp.width_m";
    the codec rewrites it to where the object sits, "grasps[2].width_m"). ``envelope``: wire-only
    keys (name -> spec) checked before anything else and not passed to the class. ``null_is_default``:
    an optional key sent as null takes the field's default (the request), else null is a value.
    ``order``: the key order on the wire (fixed by the golden files): ``schema_version`` and
    ``request_id``, then the images (the binary header's buffer table), then the other fields in
    field order.
    """

    def __init__(self, cls: type, prefix: str, envelope: dict[str, Spec] | None, null_is_default: bool) -> None:
        self.cls, self.prefix, self.null_is_default = cls, prefix, null_is_default
        self.envelope = dict(envelope or {})
        fs = dataclasses.fields(cls)
        missing = [f.name for f in fs if WIRE not in f.metadata]
        if missing:
            raise TypeError(f"{cls.__name__}: fields without a wire spec: {missing}")
        self.specs: dict[str, Spec] = {f.name: f.metadata[WIRE] for f in fs}
        has_default = {
            f.name for f in fs if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        }
        self.required = tuple(
            n for n, s in self.specs.items() if s.required or (s.required is None and n not in has_default)
        )
        self.optional = tuple(self.envelope) + tuple(n for n in self.specs if n not in self.required)
        keys = [*self.envelope, *self.specs]
        lead = ("schema_version", "request_id")
        self.order = tuple(
            sorted(
                keys,
                key=lambda k: (lead.index(k) if k in lead else len(lead), not isinstance(self.spec(k), ImageField)),
            )
        )
        self.checks = tuple((n, s.checker(self.path(n))) for n, s in self.specs.items())
        self.limits = tuple((n, s.limit.checker(self.path(n))) for n, s in self.specs.items() if s.limit is not None)
        self.check = dict(self.checks)  # name -> the field's own check
        self.limit_check = dict(self.limits)
        self.envelope_checks = tuple((n, s.checker(n)) for n, s in self.envelope.items())
        self.check_all: Callable[[Any], None] = self._first_check_all  # compiled on first use

    def _first_check_all(self, obj: Any) -> None:
        self.check_all = self._compile_check_all()
        self.check_all(obj)

    def path(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def spec(self, key: str) -> Spec:
        return self.envelope[key] if key in self.envelope else self.specs[key]

    def _compile_check_all(self) -> Callable[[Any], None]:
        """``check_all(obj)``: every field's check in field order, then every plausibility limit.

        Generated (as dataclasses generates ``__init__``) so that a valid value costs only its
        spec's :meth:`Spec.fast` test, inline: it runs on every object of every decoded message.
        """
        ns: dict[str, Any] = {"_INF": _INF, "_set": _setattr}

        def ref(obj: Any) -> str:
            name = f"_r{len(ns)}"
            ns[name] = obj
            return name

        lines = ["def check_all(obj):"]
        for name, check in self.checks:
            c, f = ref(check), self.specs[name].fast("v", ref)
            lines.append(f"    v = obj.{name}")
            set_ = f"_set(obj, {name!r}, {c}(v))"
            lines += [f"    if not ({f}):", f"        {set_}"] if f else [f"    {set_}"]
        lines += [f"    {ref(check)}(obj.{name})" for name, check in self.limits]
        exec("\n".join(lines), ns)  # noqa: S102 - source built above from the specs, no input
        return ns["check_all"]

    def check_each(self, obj: Any, names: tuple[str, ...]) -> None:
        """The checks of ``names`` in that order, each field's limit right after its own check."""
        check, limit = self.check, self.limit_check
        for name in names:
            old = getattr(obj, name)
            v = check[name](old)
            if v is not old:
                _setattr(obj, name, v)
            if name in limit:
                limit[name](v)


def wire_type(
    prefix: str, *, envelope: dict[str, Spec] | None = None, null_is_default: bool = False
) -> Callable[[type], type]:
    """Class decorator (above ``@dataclass``): attach the class's :class:`WireType` as ``__wire__``."""

    def deco(cls: type) -> type:
        cls.__wire__ = WireType(cls, prefix, envelope, null_is_default)  # type: ignore[attr-defined]
        return cls

    return deco


def wire_of(cls: type) -> WireType:
    wt = cls.__dict__.get("__wire__")
    if not isinstance(wt, WireType):
        raise TypeError(f"{cls.__name__} is not a wire type")
    return wt


def json_schema(cls: type, sent: bool = False) -> dict[str, Any]:
    """The JSON Schema of ``cls`` in the JSON encoding, a fresh dict.

    ``sent=False``: what the decoder accepts (required = the keys it requires; with
    ``null_is_default``, optional keys may be null). ``sent=True``: what the encoder writes (every
    key is present, except a None image or nested object, which is left out).
    """
    wt = wire_of(cls)
    doc = (cls.__doc__ or "").strip().split("\n\n")[0]
    props: dict[str, Any] = {}
    required: list[str] = []
    for key in wt.order:
        spec = wt.spec(key)
        s = spec.json_schema(sent)
        if not sent and wt.null_is_default and key in wt.optional and key not in wt.envelope and not spec.nullable:
            s = _nullable(s)
        props[key] = s
        if key in wt.required if not sent else not (spec.nullable and isinstance(spec, Nested)):
            required.append(key)
    s = {
        "type": "object",
        "title": cls.__name__,
        "description": " ".join(doc.split()),
        "required": required,
        "additionalProperties": False,
        "properties": props,
    }
    if not required:
        del s["required"]
    return s
