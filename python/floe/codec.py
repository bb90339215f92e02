"""The wire codec of floe's bus, generated at import time from the schema description.

``schema.json`` (shipped inside this package; a byte-for-byte copy of ``schemas/schema.json``,
which the Rust crate ``floe-schemas`` generates from its types) lists every bus type with its
fields in wire order. This module turns it into

* one dataclass per struct and one :class:`FloeEnum` per enum (``floe.types`` re-exports them;
  ``floe/types.pyi`` carries their static types), and
* one decoder and one encoder per type, generated as Python source from the description and
  compiled once, so that runs of fixed-width fields are read and written with a single
  :mod:`struct` call.

Wire format (bincode 2.0.1 with serde, fixed-width little-endian integers; see
``schemas/src/describe.rs``): ``f64`` 8 bytes IEEE-754; ``u8``/``bool`` 1 byte; ``u32`` 4; ``u64``/
``i64`` 8; ``string`` u64 length + UTF-8; ``array`` N items back to back, no length; ``vec`` u64
count + items; ``option`` u8 tag (0 none, 1 some) + item; ``enum`` (unit variants only) u32
variant index; ``struct`` fields in order. Every payload travels in an :class:`Envelope`.

Decoding never returns silent garbage: truncation, trailing bytes, an invalid bool, option tag,
enum index or UTF-8 string, an oversized sample and a foreign schema version each raise a
:class:`CodecError` subclass, as the Rust codec does (``schemas/src/codec.rs``).
"""

from __future__ import annotations

import dataclasses
import enum
import json
import keyword
import math
import re
import struct
from importlib import resources
from typing import Any, Callable

__all__ = [
    "SCHEMA",
    "SCHEMA_TEXT",
    "SCHEMA_VERSION",
    "MAX_SAMPLE_BYTES",
    "FLAG_END_OF_RUN",
    "CodecError",
    "Oversized",
    "Truncated",
    "Garbage",
    "TrailingBytes",
    "WrongVersion",
    "EncodeError",
    "FloeEnum",
    "SampleInfo",
    "SAMPLES",
    "TYPES",
    "Envelope",
    "decode",
    "encode",
    "decode_envelope",
    "encode_envelope",
    "to_json",
    "from_json",
    "encoding_schema",
    "key",
    "sample_for",
    "annotation",
]

#: The schema description as shipped in this package (text and parsed).
SCHEMA_TEXT: str = resources.files("floe").joinpath("schema.json").read_text(encoding="utf-8")
SCHEMA: dict = json.loads(SCHEMA_TEXT)

#: The schema version every envelope carries (``SCHEMA_VERSION`` in ``schemas/src/codec.rs``).
SCHEMA_VERSION: int = SCHEMA["schema_version"]
#: Upper bound on an encoded sample (``MAX_SAMPLE_BYTES`` in ``schemas/src/codec.rs``: 1 MiB).
MAX_SAMPLE_BYTES: int = 1 << 20
#: Envelope flag: the sender asks the clock to end the run after this tick (``FLAG_END_OF_RUN``).
FLAG_END_OF_RUN: int = 1


# --------------------------------------------------------------------------------------------
# Errors (the same variants as the Rust `CodecError`).


class CodecError(ValueError):
    """Bytes that do not decode into a sample, or a value that does not encode."""


class Oversized(CodecError):
    def __init__(self, length: int, limit: int = MAX_SAMPLE_BYTES):
        super().__init__(f"sample of {length} bytes exceeds the {limit}-byte limit")
        self.length, self.limit = length, limit


class Truncated(CodecError):
    def __init__(self, detail: str):
        super().__init__(f"truncated: {detail}")


class Garbage(CodecError):
    def __init__(self, detail: str):
        super().__init__(f"does not decode: {detail}")


class TrailingBytes(CodecError):
    def __init__(self, what: str, extra: int):
        super().__init__(f"{extra} trailing bytes after a complete {what}")
        self.what, self.extra = what, extra


class WrongVersion(CodecError):
    def __init__(self, found: int, expected: int = SCHEMA_VERSION):
        super().__init__(f"schema version {found}, this build speaks version {expected}")
        self.found, self.expected = found, expected


class EncodeError(CodecError):
    def __init__(self, detail: str):
        super().__init__(f"does not encode: {detail}")


# --------------------------------------------------------------------------------------------
# Type references, normalised to tuples:
#   ("prim", name) | ("array", len, item) | ("vec", item) | ("option", item) | ("named", name)

_PRIM = {  # name -> (struct code, size, python annotation)
    "f64": ("d", 8, "float"),
    "u8": ("B", 1, "int"),
    "u32": ("I", 4, "int"),
    "u64": ("Q", 8, "int"),
    "i64": ("q", 8, "int"),
    "bool": ("B", 1, "bool"),
}


def _ref(j: dict) -> tuple:
    k = j["kind"]
    if k == "prim":
        return ("prim", j["name"])
    if k == "array":
        return ("array", int(j["len"]), _ref(j["item"]))
    if k == "vec":
        return ("vec", _ref(j["item"]))
    if k == "option":
        return ("option", _ref(j["item"]))
    if k == "named":
        return ("named", j["name"])
    raise ValueError(f"schema.json: unknown type kind `{k}`")


def _parse_short(text: str) -> tuple:
    """The envelope's short type notation: `u32`, `string`, `vec<u8>`, `option<T>`."""
    text = text.strip()
    m = re.fullmatch(r"(vec|option)<(.+)>", text)
    if m:
        return (m.group(1), _parse_short(m.group(2)))
    if text in _PRIM or text == "string":
        return ("prim", text)
    return ("named", text)


_DESCS: dict[str, dict] = dict(SCHEMA["types"]["types"])
#: (field name, type ref, doc) of every struct, in wire order; variant names of every enum.
_FIELDS: dict[str, list[tuple[str, tuple, str]]] = {}
_VARIANTS: dict[str, list[str]] = {}
_DOCS: dict[str, str] = {}
for _name, _d in _DESCS.items():
    _DOCS[_name] = _d.get("doc", "")
    if _d["kind"] == "struct":
        _FIELDS[_name] = [(f["name"], _ref(f["type"]), f.get("doc", "")) for f in _d["fields"]]
    elif _d["kind"] == "enum":
        _VARIANTS[_name] = list(_d["variants"])
    else:
        raise ValueError(f"schema.json: type `{_name}` has unknown kind `{_d['kind']}`")
_FIELDS["Envelope"] = [(n, _parse_short(t), "") for n, t in SCHEMA["envelope"]]
_DOCS["Envelope"] = (
    "The versioned envelope around every payload on the bus (schema version, session, sender, "
    "topic, tick, sim time in integer nanoseconds, flags, payload bytes)."
)


def annotation(ref: tuple) -> str:
    """The Python annotation of a type reference (as used by the dataclasses and the stub)."""
    k = ref[0]
    if k == "prim":
        return "str" if ref[1] == "string" else _PRIM[ref[1]][2]
    if k == "array":
        return f"tuple[{annotation(ref[2])}, ...]"
    if k == "vec":
        if ref[1] == ("prim", "u8"):
            return "bytes"
        return f"list[{annotation(ref[1])}]"
    if k == "option":
        return f"{annotation(ref[1])} | None"
    return ref[1]


# --------------------------------------------------------------------------------------------
# Enums and dataclasses.


class FloeEnum(enum.IntEnum):
    """A unit-variant bus enum: the value is the u32 wire index. Variant names that are Python
    keywords get a trailing underscore (``AbortReason.None_``); :attr:`wire_name` is the name as
    written in the schema and in JSON."""

    @property
    def wire_name(self) -> str:
        return type(self)._floe_wire_names[self.value]  # type: ignore[attr-defined]

    @classmethod
    def from_wire(cls, name: str) -> "FloeEnum":
        try:
            return cls(cls._floe_wire_names.index(name))  # type: ignore[attr-defined]
        except ValueError:
            raise ValueError(
                f"`{name}` is not a variant of {cls.__name__} "
                f"(expected one of {', '.join(cls._floe_wire_names)})"  # type: ignore[attr-defined]
            ) from None


def py_name(name: str) -> str:
    """A schema name as a Python identifier (keywords get a trailing underscore)."""
    return name + "_" if keyword.iskeyword(name) else name


#: Every generated class by schema name (structs, enums and the Envelope).
TYPES: dict[str, type] = {}

for _name, _variants in _VARIANTS.items():
    _cls = FloeEnum(_name, [(py_name(v), i) for i, v in enumerate(_variants)], module="floe.types")
    _cls._floe_wire_names = tuple(_variants)
    _cls.__doc__ = _DOCS[_name]
    TYPES[_name] = _cls


def _class_doc(name: str) -> str:
    lines = [_DOCS.get(name, "") or name, ""]
    for fname, ref, fdoc in _FIELDS[name]:
        lines.append(f"* ``{fname}`` ({annotation(ref)}): {fdoc}".rstrip(": "))
    return "\n".join(lines)


for _name, _fields in _FIELDS.items():
    _cls = dataclasses.make_dataclass(
        _name,
        [(f, annotation(r)) for f, r, _ in _fields],
        namespace={"__floe_type__": _name, "__module__": __name__},
        slots=True,
    )
    _cls.__module__ = "floe.types"  # where users import it from (and what pickle looks up)
    _cls.__doc__ = _class_doc(_name)
    TYPES[_name] = _cls

Envelope = TYPES["Envelope"]


# --------------------------------------------------------------------------------------------
# Code generation: one decoder `(buf, offset) -> (value, offset)` and one encoder
# `(value, out: bytearray) -> None` per type reference.


def _is_flat(ref: tuple) -> bool:
    """Fixed-width and a single struct code: a non-string primitive or an enum."""
    if ref[0] == "prim":
        return ref[1] in _PRIM
    return ref[0] == "named" and ref[1] in _VARIANTS


def _flat_code(ref: tuple) -> tuple[str, int]:
    if ref[0] == "prim":
        c, s, _ = _PRIM[ref[1]]
        return c, s
    return "I", 4  # enum: u32 variant index


def _min_size(ref: tuple, seen: frozenset = frozenset()) -> int:
    """Smallest encoding of a type [bytes] (bounds a claimed vec length against the input)."""
    k = ref[0]
    if k == "prim":
        return 8 if ref[1] == "string" else _PRIM[ref[1]][1]
    if k == "array":
        return ref[1] * _min_size(ref[2], seen)
    if k == "vec":
        return 8
    if k == "option":
        return 1
    if ref[1] in _VARIANTS:
        return 4
    if ref[1] in seen:
        return 1
    return sum(_min_size(r, seen | {ref[1]}) for _, r, _ in _FIELDS[ref[1]])


class _Gen:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.env: dict[str, Any] = {
            "_struct": struct,
            "_Truncated": Truncated,
            "_Garbage": Garbage,
            "_EncodeError": EncodeError,
            "_MAX": MAX_SAMPLE_BYTES,
            "_U64": struct.Struct("<Q"),
            "_U32": struct.Struct("<I"),
            "_U8": struct.Struct("<B"),
        }
        self.dec_names: dict[tuple, str] = {}
        self.enc_names: dict[tuple, str] = {}
        self.counter = 0
        for name in TYPES:
            self.env[f"_T_{name}"] = TYPES[name]
        for name, variants in _VARIANTS.items():
            self.env[f"_M_{name}"] = tuple(TYPES[name])
            self.env[f"_N_{name}"] = len(variants)

    def const(self, prefix: str, value: Any) -> str:
        self.counter += 1
        n = f"_{prefix}{self.counter}"
        self.env[n] = value
        return n

    def emit(self, *lines: str) -> None:
        self.lines.extend(lines)

    # -- post-processing of a flat value read by struct -----------------------------------
    def flat_post(self, ref: tuple, expr: str, what: str) -> str:
        """Expression turning the raw struct value `expr` into the Python value."""
        if ref == ("prim", "bool"):
            return f"_bool({expr}, {what!r})"
        if ref[0] == "named":
            return f"_enum(_M_{ref[1]}, {expr}, {what!r})"
        return expr

    def flat_pre(self, ref: tuple, expr: str) -> str:
        """Expression turning a Python value into what struct packs."""
        if ref == ("prim", "bool"):
            return f"(1 if {expr} else 0)"
        if ref[0] == "named":
            return f"_eidx(_T_{ref[1]}, _N_{ref[1]}, {expr})"
        return expr

    # -- decoders ------------------------------------------------------------------------
    def decoder(self, ref: tuple) -> str:
        if ref in self.dec_names:
            return self.dec_names[ref]
        if ref[0] == "named" and ref[1] in _FIELDS:
            name = f"_dec_{ref[1]}"
            self.dec_names[ref] = name
            self.struct_decoder(ref[1], name)
            return name
        self.counter += 1
        name = f"_d{self.counter}"
        self.dec_names[ref] = name
        what = annotation(ref)
        k = ref[0]
        if _is_flat(ref):
            c, s = _flat_code(ref)
            st = self.const("S", struct.Struct("<" + c))
            post = self.flat_post(ref, "x", what)
            self.emit(
                f"def {name}(b, o):",
                f"    x, = {st}.unpack_from(b, o)",
                f"    return {post}, o + {s}",
            )
        elif ref == ("prim", "string"):
            self.emit(
                f"def {name}(b, o):",
                "    n, = _U64.unpack_from(b, o); o += 8",
                "    if n > _MAX: raise _Garbage(f'string of {n} bytes exceeds the limit')",
                "    if n > len(b) - o: raise _Truncated(f'string of {n} bytes, {len(b) - o} left')",
                "    try: s = bytes(b[o:o + n]).decode('utf-8')",
                "    except UnicodeDecodeError as e: raise _Garbage(f'string is not UTF-8: {e}') from None",
                "    return s, o + n",
            )
        elif k == "array":
            n, item = ref[1], ref[2]
            if _is_flat(item):
                c, s = _flat_code(item)
                st = self.const("S", struct.Struct(f"<{n}{c}"))
                if item[0] == "prim" and item[1] != "bool":
                    self.emit(
                        f"def {name}(b, o):",
                        f"    return {st}.unpack_from(b, o), o + {n * s}",
                    )
                else:
                    post = self.flat_post(item, "x", what)
                    self.emit(
                        f"def {name}(b, o):",
                        f"    return tuple([{post} for x in {st}.unpack_from(b, o)]), o + {n * s}",
                    )
            else:
                d = self.decoder(item)
                self.emit(
                    f"def {name}(b, o):",
                    "    out = []",
                    f"    for _ in range({n}):",
                    f"        v, o = {d}(b, o); out.append(v)",
                    "    return tuple(out), o",
                )
        elif k == "vec":
            item = ref[1]
            ms = _min_size(item)
            head = [
                f"def {name}(b, o):",
                "    n, = _U64.unpack_from(b, o); o += 8",
                f"    if n * {ms} > _MAX: raise _Garbage(f'sequence of {{n}} items exceeds the limit')",
                f"    if n * {ms} > len(b) - o: raise _Truncated(f'sequence of {{n}} items, {{len(b) - o}} bytes left')",
            ]
            if item == ("prim", "u8"):
                self.emit(*head, "    return bytes(b[o:o + n]), o + n")
            elif _is_flat(item) and not (item == ("prim", "bool") or item[0] == "named"):
                c, s = _flat_code(item)
                self.emit(*head, f"    return list(_struct.unpack_from(f'<{{n}}{c}', b, o)), o + n * {s}")
            elif item[0] == "array" and _is_flat(item[2]) and item[2][0] == "prim" and item[2][1] != "bool":
                m = item[1]
                c, s = _flat_code(item[2])
                self.emit(
                    *head,
                    f"    t = _struct.unpack_from(f'<{{n * {m}}}{c}', b, o)",
                    f"    return [t[i:i + {m}] for i in range(0, n * {m}, {m})], o + n * {m * s}",
                )
            else:
                d = self.decoder(item)
                self.emit(
                    *head,
                    "    out = []",
                    "    for _ in range(n):",
                    f"        v, o = {d}(b, o); out.append(v)",
                    "    return out, o",
                )
        elif k == "option":
            d = self.decoder(ref[1])
            self.emit(
                f"def {name}(b, o):",
                "    tag, = _U8.unpack_from(b, o); o += 1",
                "    if tag == 0: return None, o",
                f"    if tag == 1: return {d}(b, o)",
                f"    raise _Garbage(f'option tag {{tag}} (expected 0 or 1) in {what}')",
            )
        else:
            raise ValueError(f"no decoder for {ref}")
        return name

    def struct_decoder(self, tname: str, name: str) -> None:
        fields = _FIELDS[tname]
        # Decoders of nested types are emitted first (as separate functions).
        body: list[str] = []
        run: list[tuple[str, tuple]] = []  # (field, ref) with ref flat or array-of-flat

        def flush() -> None:
            if not run:
                return
            fmt = "<"
            size = 0
            spans = []
            idx = 0
            for fname, ref in run:
                if ref[0] == "array":
                    c, s = _flat_code(ref[2])
                    fmt += f"{ref[1]}{c}"
                    size += ref[1] * s
                    spans.append((fname, ref, idx, idx + ref[1]))
                    idx += ref[1]
                else:
                    c, s = _flat_code(ref)
                    fmt += c
                    size += s
                    spans.append((fname, ref, idx, None))
                    idx += 1
            st = self.const("S", struct.Struct(fmt))
            body.append(f"    t = {st}.unpack_from(b, o); o += {size}")
            for fname, ref, a, z in spans:
                what = f"{tname}.{fname}"
                if z is None:
                    body.append(f"    f_{fname} = {self.flat_post(ref, f't[{a}]', what)}")
                else:
                    item = ref[2]
                    if item[0] == "prim" and item[1] != "bool":
                        body.append(f"    f_{fname} = t[{a}:{z}]")
                    else:
                        post = self.flat_post(item, "x", what)
                        body.append(f"    f_{fname} = tuple([{post} for x in t[{a}:{z}]])")
            run.clear()

        for fname, ref, _ in fields:
            if _is_flat(ref) or (ref[0] == "array" and _is_flat(ref[2])):
                run.append((fname, ref))
            else:
                flush()
                d = self.decoder(ref)
                body.append(f"    f_{fname}, o = {d}(b, o)")
        flush()
        args = ", ".join(f"f_{f}" for f, _, _ in fields)
        self.emit(f"def {name}(b, o):", *body, f"    return _T_{tname}({args}), o")

    # -- encoders ------------------------------------------------------------------------
    def encoder(self, ref: tuple) -> str:
        if ref in self.enc_names:
            return self.enc_names[ref]
        if ref[0] == "named" and ref[1] in _FIELDS:
            name = f"_enc_{ref[1]}"
            self.enc_names[ref] = name
            self.struct_encoder(ref[1], name)
            return name
        self.counter += 1
        name = f"_e{self.counter}"
        self.enc_names[ref] = name
        what = annotation(ref)
        k = ref[0]
        if _is_flat(ref):
            c, _ = _flat_code(ref)
            st = self.const("S", struct.Struct("<" + c))
            self.emit(f"def {name}(v, out):", f"    out += {st}.pack({self.flat_pre(ref, 'v')})")
        elif ref == ("prim", "string"):
            self.emit(
                f"def {name}(v, out):",
                "    s = v.encode('utf-8')",
                "    out += _U64.pack(len(s)); out += s",
            )
        elif k == "array":
            n, item = ref[1], ref[2]
            chk = f"    if len(v) != {n}: raise _EncodeError(f'{what}: expected {n} items, got {{len(v)}}')"
            if _is_flat(item):
                c, _ = _flat_code(item)
                st = self.const("S", struct.Struct(f"<{n}{c}"))
                if item[0] == "prim" and item[1] != "bool":
                    self.emit(f"def {name}(v, out):", chk, f"    out += {st}.pack(*v)")
                else:
                    pre = self.flat_pre(item, "x")
                    self.emit(f"def {name}(v, out):", chk, f"    out += {st}.pack(*[{pre} for x in v])")
            else:
                e = self.encoder(item)
                self.emit(f"def {name}(v, out):", chk, "    for x in v:", f"        {e}(x, out)")
        elif k == "vec":
            item = ref[1]
            if item == ("prim", "u8"):
                self.emit(
                    f"def {name}(v, out):",
                    "    v = bytes(v)",
                    "    out += _U64.pack(len(v)); out += v",
                )
            elif _is_flat(item) and not (item == ("prim", "bool") or item[0] == "named"):
                c, _ = _flat_code(item)
                self.emit(
                    f"def {name}(v, out):",
                    "    out += _U64.pack(len(v))",
                    f"    out += _struct.pack(f'<{{len(v)}}{c}', *v)",
                )
            else:
                e = self.encoder(item)
                self.emit(
                    f"def {name}(v, out):",
                    "    out += _U64.pack(len(v))",
                    "    for x in v:",
                    f"        {e}(x, out)",
                )
        elif k == "option":
            e = self.encoder(ref[1])
            self.emit(
                f"def {name}(v, out):",
                "    if v is None:",
                "        out.append(0)",
                "    else:",
                "        out.append(1)",
                f"        {e}(v, out)",
            )
        else:
            raise ValueError(f"no encoder for {ref}")
        return name

    def struct_encoder(self, tname: str, name: str) -> None:
        body: list[str] = []
        run: list[tuple[str, tuple]] = []

        def flush() -> None:
            if not run:
                return
            fmt = "<"
            parts = []
            for fname, ref in run:
                if ref[0] == "array":
                    c, _ = _flat_code(ref[2])
                    fmt += f"{ref[1]}{c}"
                    n = ref[1]
                    body.append(f"    a_{fname} = v.{fname}")
                    body.append(
                        f"    if len(a_{fname}) != {n}: raise _EncodeError("
                        f"f'{tname}.{fname}: expected {n} items, got {{len(a_{fname})}}')"
                    )
                    item = ref[2]
                    if item[0] == "prim" and item[1] != "bool":
                        parts.append(f"*a_{fname}")
                    else:
                        parts.append(f"*[{self.flat_pre(item, 'x')} for x in a_{fname}]")
                else:
                    c, _ = _flat_code(ref)
                    fmt += c
                    parts.append(self.flat_pre(ref, f"v.{fname}"))
            st = self.const("S", struct.Struct(fmt))
            body.append(f"    out += {st}.pack({', '.join(parts)})")
            run.clear()

        for fname, ref, _ in _FIELDS[tname]:
            if _is_flat(ref) or (ref[0] == "array" and _is_flat(ref[2])):
                run.append((fname, ref))
            else:
                flush()
                e = self.encoder(ref)
                body.append(f"    {e}(v.{fname}, out)")
        flush()
        self.emit(f"def {name}(v, out):", *(body or ["    pass"]))


def _bool(x: int, what: str) -> bool:
    if x == 0:
        return False
    if x == 1:
        return True
    raise Garbage(f"{what}: bool byte {x} (expected 0 or 1)")


def _enum(members: tuple, x: int, what: str) -> FloeEnum:
    if x < len(members):
        return members[x]
    raise Garbage(f"{what}: variant index {x} (expected < {len(members)})")


def _eidx(cls: type, n: int, x: Any) -> int:
    if isinstance(x, cls):
        return int(x)
    if isinstance(x, str):
        return int(cls.from_wire(x))  # type: ignore[attr-defined]
    if isinstance(x, FloeEnum):
        raise EncodeError(f"{x!r} is not a {cls.__name__}")
    i = int(x)
    if 0 <= i < n:
        return i
    raise EncodeError(f"{cls.__name__}: variant index {i} (expected < {n})")


def _build() -> tuple[dict[str, Callable], dict[str, Callable], str]:
    g = _Gen()
    g.env.update(_bool=_bool, _enum=_enum, _eidx=_eidx)
    for name in _FIELDS:
        g.decoder(("named", name))
        g.encoder(("named", name))
    for name in _VARIANTS:
        g.decoder(("named", name))
        g.encoder(("named", name))
    source = "\n".join(g.lines) + "\n"
    code = compile(source, "<floe.codec generated from schema.json>", "exec")
    exec(code, g.env)  # noqa: S102 - the source is generated above from the schema description
    decs = {n: g.env[g.dec_names[("named", n)]] for n in TYPES}
    encs = {n: g.env[g.enc_names[("named", n)]] for n in TYPES}
    return decs, encs, source


_DECODERS, _ENCODERS, GENERATED_SOURCE = _build()


# --------------------------------------------------------------------------------------------
# Public API.


def decode(type_name: str, data: bytes | bytearray | memoryview) -> Any:
    """Decodes a complete value of `type_name`; trailing bytes are an error."""
    try:
        dec = _DECODERS[type_name]
    except KeyError:
        raise KeyError(f"`{type_name}` is not a schema type (known: {', '.join(sorted(TYPES))})") from None
    n = len(data)
    if n > MAX_SAMPLE_BYTES:
        raise Oversized(n)
    try:
        value, used = dec(data, 0)
    except struct.error:
        raise Truncated(f"{n} bytes end inside a {type_name}") from None
    if used != n:
        raise TrailingBytes(type_name, n - used)
    return value


def encode(value: Any, type_name: str | None = None) -> bytes:
    """Encodes a value (a generated dataclass, or any object with the same attributes when
    `type_name` is given)."""
    name = type_name or getattr(value, "__floe_type__", None)
    if name is None:
        raise EncodeError(f"{type(value).__name__} is not a schema type; pass type_name")
    try:
        enc = _ENCODERS[name]
    except KeyError:
        raise KeyError(f"`{name}` is not a schema type (known: {', '.join(sorted(TYPES))})") from None
    out = bytearray()
    try:
        enc(value, out)
    except CodecError:
        raise
    except (struct.error, TypeError, AttributeError, ValueError, OverflowError) as e:
        raise EncodeError(f"{name}: {e}") from None
    return bytes(out)


def decode_envelope(data: bytes | bytearray | memoryview) -> Any:
    """Decodes an :class:`Envelope`, checking its schema version first (so a foreign version is
    reported as such even when the rest would not decode), as ``Envelope::from_bytes`` does."""
    n = len(data)
    if n > MAX_SAMPLE_BYTES:
        raise Oversized(n)
    if n < 4:
        raise Truncated(f"{n} bytes, an envelope starts with a 4-byte schema version")
    version = int.from_bytes(bytes(data[:4]), "little")
    if version != SCHEMA_VERSION:
        raise WrongVersion(version)
    try:
        value, used = _DECODERS["Envelope"](data, 0)
    except struct.error:
        raise Truncated(f"{n} bytes end inside an envelope") from None
    if used != n:
        raise TrailingBytes("envelope", n - used)
    return value


def encode_envelope(env: Any) -> bytes:
    """Encodes an :class:`Envelope`."""
    return encode(env, "Envelope")


def to_json(value: Any, type_name: str | None = None) -> Any:
    """The value as serde_json writes it from Rust: structs as objects, enums as variant names,
    arrays and vecs as lists (``vec<u8>`` as a list of numbers), ``None`` for a missing option
    and for a non-finite float."""
    name = type_name or getattr(value, "__floe_type__", None) or type(value).__name__
    return _to_json(value, ("named", name))


def _to_json(v: Any, ref: tuple) -> Any:
    k = ref[0]
    if k == "prim":
        if ref[1] == "f64":
            f = float(v)
            return f if math.isfinite(f) else None
        if ref[1] == "bool":
            return bool(v)
        if ref[1] == "string":
            return str(v)
        return int(v)
    if k == "array":
        return [_to_json(x, ref[2]) for x in v]
    if k == "vec":
        return [_to_json(x, ref[1]) for x in v]
    if k == "option":
        return None if v is None else _to_json(v, ref[1])
    name = ref[1]
    if name in _VARIANTS:
        return TYPES[name](_eidx(TYPES[name], len(_VARIANTS[name]), v)).wire_name
    return {f: _to_json(getattr(v, f), r) for f, r, _ in _FIELDS[name]}


def from_json(type_name: str, data: Any) -> Any:
    """The inverse of :func:`to_json`: builds a typed value from its serde_json form."""
    return _from_json(data, ("named", type_name), type_name)


def _from_json(d: Any, ref: tuple, where: str) -> Any:
    k = ref[0]
    if k == "prim":
        p = ref[1]
        if p == "f64":
            return math.nan if d is None else float(d)
        if p == "bool":
            if not isinstance(d, bool):
                raise ValueError(f"{where}: expected a bool, got {d!r}")
            return d
        if p == "string":
            if not isinstance(d, str):
                raise ValueError(f"{where}: expected a string, got {d!r}")
            return d
        if not isinstance(d, int) or isinstance(d, bool):
            raise ValueError(f"{where}: expected an integer, got {d!r}")
        return d
    if k == "array":
        if len(d) != ref[1]:
            raise ValueError(f"{where}: expected {ref[1]} items, got {len(d)}")
        return tuple(_from_json(x, ref[2], f"{where}[{i}]") for i, x in enumerate(d))
    if k == "vec":
        if ref[1] == ("prim", "u8"):
            return bytes(d)
        return [_from_json(x, ref[1], f"{where}[{i}]") for i, x in enumerate(d)]
    if k == "option":
        return None if d is None else _from_json(d, ref[1], where)
    name = ref[1]
    if name in _VARIANTS:
        return TYPES[name].from_wire(d)  # type: ignore[attr-defined]
    fields = _FIELDS[name]
    extra = set(d) - {f for f, _, _ in fields}
    if extra:
        raise ValueError(f"{where}: unknown field(s) {', '.join(sorted(extra))}")
    return TYPES[name](*[_from_json(d[f], r, f"{where}.{f}") for f, r, _ in fields])


@dataclasses.dataclass(frozen=True)
class SampleInfo:
    """One bus sample type as listed in the schema description."""

    name: str
    key: str
    sender: str
    topic: str
    rate: str
    zenoh_encoding: str


#: Every bus sample type by name (PlantTruth, SensorFrame, …, StepGrant, ChainValue).
SAMPLES: dict[str, SampleInfo] = {s["name"]: SampleInfo(**s) for s in SCHEMA["samples"]}


def sample_for(sender: str, topic: str) -> SampleInfo | None:
    """The sample type published by `sender` on `topic` (`*` in the schema matches any sender)."""
    for s in SAMPLES.values():
        if s.topic == topic and s.sender in (sender, "*"):
            return s
    return None


def encoding_schema(type_name: str) -> str:
    """The schema name carried in Zenoh's encoding field: ``floe.<Type>.v<version>``."""
    return f"floe.{type_name}.v{SCHEMA_VERSION}"


def key(session: str, participant: str, topic: str) -> str:
    """The key expression of a topic: ``floe/<session>/<participant>/<topic>``."""
    return f"floe/{session}/{participant}/{topic}"


def fields(type_name: str) -> list[tuple[str, tuple, str]]:
    """(name, type reference, doc) of each field of a struct type, in wire order."""
    return list(_FIELDS[type_name])


def variants(type_name: str) -> list[str]:
    """The variant names of an enum type, in wire order."""
    return list(_VARIANTS[type_name])


def is_enum(type_name: str) -> bool:
    return type_name in _VARIANTS
