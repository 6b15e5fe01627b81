"""The range and finiteness tests shared by every validator (config sections, actuator, sensor
and control-law arguments): one definition of an interval, its text and its violations."""

from __future__ import annotations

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
