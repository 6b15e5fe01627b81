"""Unmanaged (not reference-counted) aliases of arrays inside compiled kernels.

numba reference-counts every array it handles: each row view (``state.q_bi[n]``) and each
array handed to a non-inlined call costs an atomic increment and decrement of the owner's
counter. In the task kernels that bookkeeping was ~40 % of a step on one core (profiled with
perf: ``NRT_incref``/``NRT_decref``), and with several cores updating the same counters it
also bounces their cache line between them.

:func:`unmanaged` returns the same array (or every array of a tuple / NamedTuple) with no
owner: same data pointer, shape and strides, a null meminfo, so every view of it and every call
with it skips the counting. It is safe exactly where the original is kept alive for longer than
the alias: a kernel's array arguments, owned by the caller for the whole call. Never return or
store an unmanaged array.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array


def _alias_array(context, builder, ty, value):
    src = make_array(ty)(context, builder, value)
    dst = make_array(ty)(context, builder)
    populate_array(dst, data=src.data, shape=src.shape, strides=src.strides,
                   itemsize=src.itemsize, meminfo=None)
    return dst._getvalue()


def _alias(context, builder, ty, value):
    if isinstance(ty, types.Array):
        return _alias_array(context, builder, ty, value)
    if isinstance(ty, types.BaseTuple):
        out = value
        for i, member in enumerate(ty):
            out = builder.insert_value(
                out, _alias(context, builder, member, builder.extract_value(value, i)), i)
        return out
    context.nrt.incref(builder, ty, value)  # anything else is returned as a new reference
    return value


@intrinsic
def unmanaged(typingctx, x):
    """x (an array, or a tuple / NamedTuple of arrays and scalars) with every array replaced
    by an alias that has no reference count (see the module docstring)."""

    def codegen(context, builder, sig, args):
        return _alias(context, builder, sig.args[0], args[0])

    return x(x), codegen

