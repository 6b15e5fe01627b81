"""The range, finiteness, unit-norm and name-to-code checks shared by every validator (config
sections, actuators, sensors, estimators, control laws, the space-environment models): one
definition of an interval, its text and its violations, and one wording of each error."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def interval_text(lo: float | None, hi: float | None, lo_open: bool = False,
                  hi_open: bool = False) -> str:
    """'[lo, hi]', '(lo, inf)', ...; a missing end (None) reads -inf / inf and is open."""
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}{right}"


def outside(x: ArrayLike, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False, hi_open: bool = False) -> NDArray[np.bool_]:
    """Elementwise: x below lo (at lo too when lo_open) or above hi (at hi when hi_open);
    NaN is never outside (test it with :func:`non_finite`)."""
    a = np.asarray(x)
    bad = np.zeros(a.shape, dtype=bool)
    if lo is not None:
        bad |= (a <= lo) if lo_open else (a < lo)
    if hi is not None:
        bad |= (a >= hi) if hi_open else (a > hi)
    return bad


def non_finite(x: ArrayLike, allow_inf: bool = False) -> bool:
    """True if any value is NaN, or infinite unless allow_inf."""
    a = np.asarray(x)
    return bool(np.any(np.isnan(a)) or (not allow_inf and not np.all(np.isfinite(a))))


def mode_code(what: str, value: Any, table: Mapping[str, int]) -> int:
    """The integer code of a model or mode given by name (a key of ``table``) or by code (one
    of its values); ValueError "unknown <what> ...; allowed: ..." otherwise. The one lookup of
    every ``*_MODELS`` / ``*_MODES`` table (components, control laws, the space environment)."""
    if isinstance(value, str):
        if value not in table:
            raise ValueError(f"unknown {what} {value!r}; allowed: {sorted(table)}")
        return table[value]
    ok = (isinstance(value, (int, np.integer, float, np.floating))
          and not isinstance(value, (bool, np.bool_)) and float(value).is_integer()
          and int(value) in table.values())
    if not ok:
        raise ValueError(f"unknown {what} code {value!r}; allowed: {dict(table)}")
    return int(value)


def check_finite(name: str, a: ArrayLike, allow_inf: bool = False, show: bool = False) -> None:
    """ValueError "<name> must be finite" (or +inf where allowed) for NaN or infinite values;
    ``show`` appends the values."""
    if non_finite(a, allow_inf):
        what = " or +inf" if allow_inf else ""
        got = f", got {np.asarray(a).tolist()}" if show else ""
        raise ValueError(f"{name} must be finite{what}{got}")


def check_range(name: str, a: ArrayLike, lo: float | None = None, hi: float | None = None,
                lo_open: bool = False, hi_open: bool = False, index: bool = False) -> None:
    """ValueError "<name> = <first bad value> outside the allowed range [lo, hi]" (with the
    value's index, ``name[k]``, when ``index``)."""
    arr = np.asarray(a, dtype=np.float64)
    bad = outside(arr, lo, hi, lo_open, hi_open)
    if np.any(bad):
        k = int(np.argmax(bad.ravel()))
        label = f"{name}[{k}]" if index else name
        raise ValueError(f"{label} = {float(arr.ravel()[k])} outside the allowed range "
                         f"{interval_text(lo, hi, lo_open, hi_open)}")


def check_unit(name: str, a: ArrayLike, tol: float, what: str = "unit vectors") -> None:
    """ValueError "<name> must be <what> (| |x| - 1 | = e > tol)" when a row of ``a`` (its
    last axis) is not of unit norm within ``tol``."""
    err = np.abs(np.linalg.norm(np.asarray(a, dtype=np.float64), axis=-1) - 1.0)
    if np.any(err > tol):
        raise ValueError(f"{name} must be {what} (| |x| - 1 | = {float(np.max(err)):.3g} > "
                         f"{tol:g})")
