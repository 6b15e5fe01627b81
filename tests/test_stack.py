"""Stack scratch arrays (cubesat_env._stack): shape, layout, per-call zeroing, no heap."""

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from cubesat_env._stack import stack_empty, stack_zeros


@njit
def _shapes():
    a = stack_empty(3)
    b = stack_empty((2, 5))
    return (a.shape[0], a.strides[0], b.shape[0], b.shape[1], b.strides[0], b.strides[1],
            a.ctypes.data % 32)


def test_shape_strides_and_alignment():
    assert _shapes() == (3, 8, 2, 5, 40, 8, 0)


@njit
def _zeroed_every_call(n):
    total = 0.0
    for i in range(n):
        z = stack_zeros((2, 2))
        total += z.sum()  # 0 on every iteration although the last one wrote into it
        z[0, 0] = 1.0 + i
        z[1, 1] = 2.0
        total += z.sum()
    return total


def test_zeros_are_zeroed_at_every_call():
    assert _zeroed_every_call(5) == sum(3.0 + i for i in range(5))


@njit
def _two_sites_are_two_buffers():
    a = stack_empty(4)
    b = stack_empty(4)
    for j in range(4):
        a[j] = j
        b[j] = 10.0 * j
    return a.sum(), b.sum(), a.ctypes.data != b.ctypes.data


def test_each_call_site_has_its_own_buffer():
    assert _two_sites_are_two_buffers() == (6.0, 60.0, True)


@njit
def _in_helper(v):
    out = 0.0
    for i in range(v.shape[0]):
        t = stack_empty(3)
        for j in range(3):
            t[j] = v[i] * (j + 1)
        out += t[0] + t[1] + t[2]
    return out


def test_values_round_trip_through_helpers():
    v = np.arange(10.0)
    assert _in_helper(v) == pytest.approx(6.0 * v.sum())


@njit(_nrt=False)
def _no_runtime_needed():
    a = stack_zeros(8)
    a[3] = 2.5
    return a[3] + a[0]


def test_no_heap_allocation():
    """Compiles without numba's runtime (no meminfo, no allocation, no reference counts)."""
    assert _no_runtime_needed() == 2.5


@njit
def _variable_shape(n):
    return stack_empty(n)


@njit
def _float_shape():
    return stack_empty(2.5)


def test_shape_must_be_a_constant():
    with pytest.raises(TypingError):
        _variable_shape(3)
    with pytest.raises(TypingError):
        _float_shape()
