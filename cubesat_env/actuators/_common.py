"""Validation and batching helpers shared by the actuator models (Python level only)."""

from __future__ import annotations

import math
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import check_finite, check_range, interval_text, mode_code, outside

#: Tolerance on | |axis| - 1 | accepted for actuator axes.
UNIT_TOL = 1e-9

_T = TypeVar("_T")


def field(
    name: str,
    value: ArrayLike,
    n: int,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    allow_inf: bool = False,
) -> NDArray[np.float64]:
    """One per-unit parameter as a float64 array (n,): a scalar is broadcast.

    ValueError naming ``name`` for a wrong shape, NaN, an infinite value (unless allow_inf)
    or a value outside the range lo..hi (open ends where lo_open / hi_open).
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got {arr.shape}")
    check_finite(name, arr, allow_inf, show=True)
    check_range(name, arr, lo, hi, lo_open, hi_open, index=True)
    return np.ascontiguousarray(arr)


def unit_axes(name: str, value: ArrayLike, unit_tol: float = UNIT_TOL) -> NDArray[np.float64]:
    """Axis matrix (K, 3) of unit vectors, K >= 1; ValueError naming ``name`` otherwise."""
    arr = np.ascontiguousarray(value, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise ValueError(f"{name} must have shape (K, 3) with K >= 1, got {arr.shape}")
    check_finite(name, arr)
    err = np.abs(np.linalg.norm(arr, axis=1) - 1.0)
    if np.any(err > unit_tol):
        k = int(np.argmax(err))
        raise ValueError(f"{name}[{k}] = {arr[k].tolist()} is not a unit vector "
                         f"(| |a| - 1 | = {err[k]:.3g} > {unit_tol:g})")
    return arr


def tile(arr: NDArray[np.float64], n_spacecraft: int) -> NDArray[np.float64]:
    """arr repeated along a new leading batch axis of length n_spacecraft (C-contiguous)."""
    if n_spacecraft < 1:
        raise ValueError(f"n_spacecraft must be >= 1, got {n_spacecraft}")
    # always a writable copy (for n = 1 ascontiguousarray returns the read-only broadcast view:
    # another numba type, so a second compilation of every kernel)
    return np.array(np.broadcast_to(arr, (n_spacecraft, *arr.shape)), order="C")


def stack_params(params: list[_T]) -> _T:
    """Concatenate batch-first parameter sets (NamedTuples of arrays) along the batch axis.

    All sets must be of one type and agree in every shape except the batch axis (the same
    number of coils / wheels / thrusters); ValueError otherwise.
    """
    if not params:
        raise ValueError("stack_params needs at least one parameter set")
    kind = type(params[0])
    if any(type(p) is not kind for p in params):
        raise ValueError("stack_params: all parameter sets must have the same type")
    out: dict[str, Any] = {}
    for name in kind._fields:  # type: ignore[attr-defined]
        arrs = [getattr(p, name) for p in params]
        if any(a.shape[1:] != arrs[0].shape[1:] for a in arrs):
            raise ValueError(f"stack_params: {name} shapes differ beyond the batch axis: "
                             f"{[a.shape for a in arrs]}")
        out[name] = np.ascontiguousarray(np.concatenate(arrs, axis=0))
    return kind(**out)


def batch_array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """A batch input as a finite C-contiguous float64 array of exactly ``shape``."""
    arr = np.ascontiguousarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    check_finite(name, arr)
    return arr


def positive_scalar(name: str, value: float, allow_zero: bool = False) -> float:
    """A finite scalar > 0 (>= 0 with allow_zero); ValueError naming ``name`` otherwise."""
    v = float(value)
    if not math.isfinite(v) or outside(v, 0.0, None, lo_open=not allow_zero):
        raise ValueError(f"{name} = {v} outside the allowed range "
                         f"{interval_text(0.0, None, lo_open=not allow_zero)}")
    return v


#: integer code of a model/mode given by name or code (the shared check, cubesat_env._checks)
model_code = mode_code
