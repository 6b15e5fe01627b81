"""Kernel arguments packed into one int64 table: one array to unbox per call instead of ~100.

Calling a compiled function from Python unboxes each array argument (type check, a meminfo
allocated and freed around the call: ~40 ns each). The task kernels take ~90-130 arrays in
NamedTuples, ~3.5-5 us per call: at N = 1 as much as the physics. :func:`pack` writes every
leaf of an argument tree (arrays: data address, shape, strides; ints, bools and floats: their
value or bits) into one int64 table and registers the tree's numba type under a key derived
from it; inside a kernel, :func:`unpack` (table, key as a string literal) rebuilds the same
tree of arrays at no cost. The rebuilt arrays have no owner (a null meminfo), so the kernels
use them without reference counting: numba counts every row view (``state.q_bi[n]``) and every
call with an array with an atomic increment and decrement, which ``perf`` showed at ~40 % of a
step (and, with several cores, bouncing the counters' cache line between them). The caller
must keep the packed objects alive and unchanged in place (never reallocated) while the table
is used, which ``BatchCore`` does by holding the tree it packed. Never return or store a
rebuilt array. A table is only valid in the process and for the objects it was packed from:
never copy or pickle it (``BatchCore`` drops it from its pickled and deep-copied state and a
copy packs its own arrays on its first step).
"""

from __future__ import annotations

import hashlib

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

#: layout key -> numba type of the argument tree it was registered for
_LAYOUTS: dict[str, types.Type] = {}


def _flatten(x, out: list[int]) -> None:
    if isinstance(x, np.ndarray):
        out.append(x.ctypes.data)
        out.extend(x.shape)
        out.extend(x.strides)
    elif isinstance(x, tuple):
        for y in x:
            _flatten(y, out)
    elif isinstance(x, (bool, np.bool_)):
        out.append(int(x))
    elif isinstance(x, (int, np.integer)):
        out.append(int(x))
    elif isinstance(x, (float, np.floating)):
        out.append(int(np.float64(x).view(np.int64)))
    else:
        raise TypeError(f"pack: cannot pack a {type(x).__name__}")


def pack(tree: tuple) -> tuple[np.ndarray, str]:
    """(table, key) for an argument tree of arrays, tuples / NamedTuples and scalars."""
    ty = numba.typeof(tree)
    key = "layout_" + hashlib.sha1(str(ty).encode()).hexdigest()[:16]
    _LAYOUTS[key] = ty
    vals: list[int] = []
    _flatten(tree, vals)
    return np.array(vals, dtype=np.int64), key


def _build(context, builder, ty, load, pos):
    """LLVM value of type ty from table entries pos...; returns (value, next position)."""
    if isinstance(ty, types.Array):
        ptr = load(pos)
        shape = [load(pos + 1 + k) for k in range(ty.ndim)]
        strides = [load(pos + 1 + ty.ndim + k) for k in range(ty.ndim)]
        arr = make_array(ty)(context, builder)
        data_t = context.get_data_type(ty.dtype).as_pointer()
        populate_array(arr, data=builder.inttoptr(ptr, data_t), shape=shape, strides=strides,
                       itemsize=context.get_constant(types.intp,
                                                     context.get_abi_sizeof(
                                                         context.get_data_type(ty.dtype))),
                       meminfo=None)
        return arr._getvalue(), pos + 1 + 2 * ty.ndim
    if isinstance(ty, types.BaseTuple):
        out = cgutils.get_null_value(context.get_value_type(ty))
        for i, member in enumerate(ty):
            v, pos = _build(context, builder, member, load, pos)
            out = builder.insert_value(out, v, i)
        return out, pos
    if isinstance(ty, types.Boolean):
        return builder.icmp_signed("!=", load(pos), ir.Constant(ir.IntType(64), 0)), pos + 1
    if isinstance(ty, types.Integer):
        return context.cast(builder, load(pos), types.int64, ty), pos + 1
    if isinstance(ty, types.Float) and ty.bitwidth == 64:
        return builder.bitcast(load(pos), ir.DoubleType()), pos + 1
    raise TypingError(f"unpack: cannot rebuild a {ty}")


@intrinsic
def unpack(typingctx, table, key):
    """The argument tree packed into table (int64 1-d) under key (a string literal)."""
    if not isinstance(key, types.StringLiteral):
        return None
    ty = _LAYOUTS.get(key.literal_value)
    if ty is None:
        raise TypingError(f"unpack: layout {key.literal_value} was not registered by pack()")

    def codegen(context, builder, sig, args):
        tab = make_array(sig.args[0])(context, builder, args[0])

        def load(i):
            return builder.load(builder.gep(tab.data, [context.get_constant(types.intp, i)]))

        value, _ = _build(context, builder, ty, load, 0)
        return value

    return ty(table, key), codegen
