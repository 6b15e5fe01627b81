"""Fixed-size float64 scratch arrays on the stack of a compiled function.

``np.empty(3)`` inside a kernel costs a heap allocation (malloc, a meminfo, free: ~15-40 ns),
and every call that passes it on increments and decrements its reference count atomically.
The per-lane helpers of a task step create dozens of such 3- and 4-vectors per spacecraft per
step. :func:`stack_empty` gives the same uninitialised C-contiguous float64 array, but its
memory is an ``alloca`` in the entry block of the compiled function the call ends up in (the
caller, when the helper is inlined), and it has no owner (a null meminfo), so it is neither
allocated nor reference counted. The shape must be a compile-time constant (an int or a
tuple of ints written in the code).

Rules, as for C stack arrays: the memory lives until the function that holds it returns, so
never return a stack array (or a view of it) or store it in an argument; one call site is one
buffer, so a call in a loop hands out the same memory on every iteration (like ``np.empty``,
the contents are undefined on every call).
"""

from __future__ import annotations

import math

from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

__all__ = ["stack_empty", "stack_zeros"]


def _literal_shape(shape) -> tuple[int, ...] | None:
    if isinstance(shape, types.IntegerLiteral):
        return (int(shape.literal_value),)
    if isinstance(shape, types.BaseTuple) and all(
            isinstance(t, types.IntegerLiteral) for t in shape.types):
        return tuple(int(t.literal_value) for t in shape.types)
    return None


def _stack_array(shape, zero: bool):
    dims = _literal_shape(shape)
    if dims is None:
        if isinstance(shape, (types.Integer, types.BaseTuple)):
            return None  # numba retries with the literal type of a constant
        raise TypingError(f"stack arrays: shape must be a constant int or tuple, got {shape}")
    if not dims or any(d < 1 for d in dims):
        raise TypingError(f"stack arrays: shape must be positive, got {dims}")
    arr_ty = types.Array(types.float64, len(dims), "C")

    def codegen(context, builder, sig, args):
        item = context.get_data_type(types.float64)
        size = math.prod(dims)
        data = cgutils.alloca_once(builder, item, size=context.get_constant(types.intp, size))
        data.align = 32
        if zero:  # here, at the call site: every call starts from zeros
            cgutils.memset(builder, data, context.get_constant(types.intp, 8 * size), 0)
        ary = make_array(arr_ty)(context, builder)
        strides, step = [], 8
        for d in reversed(dims):
            strides.insert(0, step)
            step *= d
        intp = lambda v: context.get_constant(types.intp, v)  # noqa: E731
        populate_array(ary, data=data, shape=[intp(d) for d in dims],
                       strides=[intp(s) for s in strides], itemsize=intp(8), meminfo=None)
        return ary._getvalue()

    return arr_ty(shape), codegen


@intrinsic
def stack_empty(typingctx, shape):
    """Uninitialised float64 C array of the constant shape, on the caller's stack."""
    return _stack_array(shape, zero=False)


@intrinsic
def stack_zeros(typingctx, shape):
    """Zero-filled float64 C array of the constant shape, on the caller's stack."""
    return _stack_array(shape, zero=True)
