"""Typed classes of every bus type, generated from ``schema.json`` by :mod:`floe.codec`.

Structs are slotted dataclasses (fields in wire order; fixed arrays as tuples, sequences as
lists, ``vec<u8>`` as bytes, options as ``None``); enums are :class:`floe.codec.FloeEnum`
(an ``IntEnum`` whose value is the wire index). ``types.pyi`` beside this file gives their
static types; ``python -m floe.stubs`` regenerates it and a test keeps it current.
"""

from floe.codec import TYPES as _TYPES, FloeEnum

globals().update(_TYPES)

__all__ = sorted(_TYPES) + ["FloeEnum"]
