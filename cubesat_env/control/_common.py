"""Shared pieces of the control laws: the saturation kernel and the Python-side validation and
broadcasting of public arguments (kernels never validate)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .._checks import check_finite, check_range, check_unit, mode_code

#: How a vector command is brought inside per-axis limits.
SAT_SCALE = 0  # scale the whole vector by one factor: direction preserved
SAT_CLIP = 1  # clip each component to its own limit: direction may change
SATURATION_MODES = {"scale": SAT_SCALE, "clip": SAT_CLIP}


@njit(cache=True)
def saturate_k(v, limit, mode, out):
    """Bring v (K,) inside |out_j| <= limit_j (limit_j > 0, inf allowed); returns the factor.

    SAT_SCALE: out = s v with s = min(1, min_j limit_j / |v_j|), so the direction is kept and
    the most-saturated axis sits on its limit. SAT_CLIP: out_j = clip(v_j, -limit_j, limit_j)
    (each component keeps its sign). The return value is s (SAT_SCALE) or min_j out_j / v_j
    over non-zero v_j (SAT_CLIP): 1.0 means the command was not saturated. out may alias v.
    """
    k = v.shape[0]
    s = 1.0
    for j in range(k):
        a = abs(v[j])
        if a > limit[j]:
            s = min(s, limit[j] / a)
    if mode == SAT_CLIP:
        for j in range(k):
            out[j] = min(limit[j], max(-limit[j], v[j]))
    else:
        for j in range(k):
            out[j] = s * v[j]
    return s


# ------------------------------------------------------------------------------------------
# Python-side helpers
# ------------------------------------------------------------------------------------------


#: integer code of a mode given by name or code (the shared check, cubesat_env._checks)
code = mode_code


def arr(name: str, x: ArrayLike, core: tuple[int, ...], lo: float | None = None,
        lo_open: bool = False, allow_inf: bool = False) -> NDArray[np.float64]:
    """x as float64 with trailing core shape ``core``; finite (inf allowed with allow_inf),
    optionally >= lo (> lo with lo_open). ValueError naming ``name`` otherwise."""
    a = np.asarray(x, dtype=np.float64)
    nc = len(core)
    if a.ndim < nc or a.shape[a.ndim - nc:] != core:
        want = "(..., " + ", ".join(str(c) for c in core) + ")" if nc else "scalar or (...)"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    check_finite(name, a, allow_inf)
    if lo is not None:
        check_range(name, a, lo, None, lo_open)
    return a


def broadcast(*items: tuple[NDArray[np.float64], tuple[int, ...]]
              ) -> tuple[tuple[int, ...], list[NDArray[np.float64]]]:
    """Broadcast arrays over their leading axes (each given with its core shape).

    Returns the common leading shape and each array as a C-contiguous (N, *core) copy, with
    N the product of the leading shape (1 for scalars), ready for the batched kernels.
    """
    leads = [a.shape[:a.ndim - len(c)] for a, c in items]
    try:
        lead = np.broadcast_shapes(*leads)
    except ValueError:
        raise ValueError(f"leading (batch) shapes do not broadcast: {leads}") from None
    n = math.prod(lead)
    flats = [np.ascontiguousarray(np.broadcast_to(a, (*lead, *c)).reshape((n, *c)))
             for a, c in items]
    return lead, flats


def unit(name: str, x: ArrayLike, tol: float = 1e-9) -> NDArray[np.float64]:
    """(..., 3) array of unit vectors (| |x| - 1 | <= tol); ValueError otherwise."""
    a = arr(name, x, (3,))
    check_unit(name, a, tol)
    return a


def unit_quat(name: str, q: ArrayLike, tol: float = 1e-6) -> NDArray[np.float64]:
    """(..., 4) array of unit quaternions (| |q| - 1 | <= tol); ValueError otherwise."""
    a = arr(name, q, (4,))
    check_unit(name, a, tol, "unit quaternions")
    return a


def limit3(name: str, x: ArrayLike) -> NDArray[np.float64]:
    """A per-axis limit: scalar or (..., 3), > 0, +inf allowed (no limit); as (..., 3)."""
    a = arr(name, x, (), lo=0.0, lo_open=True, allow_inf=True)
    if a.ndim == 0 or a.shape[-1] != 3:
        a = a[..., None] * np.ones(3)
    return a
