"""Named records between Python and the compiled kernels, checked field by field.

A record is a NamedTuple whose class declares ``KINDS``: for every field either a class (a
nested record such as ``SimState``) or an array kind ``"f8[N,3]"``: numpy dtype code, then
the shape, each axis a number (exact) or a symbol (the same symbol must have the same length
in every field of the record; ``N`` is the number of lanes when the caller names it).
:func:`make_record` builds a record by keyword only and refuses, with an error naming the
field, a missing or unknown field, a field of the wrong class or dtype, or an axis that does
not match: two arrays can no longer swap places silently, as in a positional list of 41
entries, and a wrong dtype is caught in Python instead of compiling a second kernel.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

__all__ = ["RecordError", "check_record", "make_record"]

_KIND = re.compile(r"^(?P<dtype>[a-z]\d)\[(?P<dims>[A-Za-z0-9, ]*)\]$")


class RecordError(TypeError):
    """A record field that does not match its declared kind (the message names it)."""


def _parse(kind: str) -> tuple[np.dtype, list[str]]:
    m = _KIND.match(kind)
    if m is None:
        raise ValueError(f"record kind {kind!r} is not of the form 'f8[N,3]'")
    dims = [d.strip() for d in m["dims"].split(",") if d.strip()]
    return np.dtype(m["dtype"]), dims


def check_record(rec: Any, **dims: int) -> Any:
    """Check every field of rec against ``type(rec).KINDS`` (module docstring); dims binds
    axis symbols in advance (e.g. ``N=n``). Returns rec; RecordError naming the field."""
    cls = type(rec)
    kinds = cls.KINDS
    name = cls.__name__
    missing = [f for f in rec._fields if f not in kinds]
    if missing:
        raise ValueError(f"{name}.KINDS does not declare {missing}")
    bound = dict(dims)
    for field, value in zip(rec._fields, rec):
        kind = kinds[field]
        if isinstance(kind, type):
            if not isinstance(value, kind):
                raise RecordError(f"{name}.{field}: expected a {kind.__name__}, got "
                                  f"{type(value).__name__}")
            continue
        dtype, axes = _parse(kind)
        if not isinstance(value, np.ndarray):
            raise RecordError(f"{name}.{field}: expected a {kind} array, got "
                              f"{type(value).__name__}")
        if value.dtype != dtype:
            raise RecordError(f"{name}.{field}: expected dtype {dtype} ({kind}), got "
                              f"{value.dtype}")
        if value.ndim != len(axes):
            raise RecordError(f"{name}.{field}: expected {len(axes)} axes ({kind}), got shape "
                              f"{value.shape}")
        for axis, (sym, size) in enumerate(zip(axes, value.shape)):
            want = int(sym) if sym.isdigit() else bound.setdefault(sym, size)
            if size != want:
                raise RecordError(f"{name}.{field}: axis {axis} has length {size}, expected "
                                  f"{sym} = {want} ({kind}; shape {value.shape})")
    return rec


def make_record(cls: type, dims: dict[str, int] | None = None, /, **fields: Any) -> Any:
    """cls(**fields) checked by :func:`check_record` (dims: symbols bound in advance).
    TypeError naming the fields that are missing or unknown."""
    want = set(cls._fields)
    if set(fields) != want:
        raise RecordError(f"{cls.__name__}: missing fields {sorted(want - set(fields))}, "
                          f"unknown fields {sorted(set(fields) - want)}")
    return check_record(cls(**fields), **(dims or {}))
