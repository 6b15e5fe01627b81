"""Earth shadow: illuminated fraction ``nu`` of the solar disc seen by a spacecraft.

``nu = 1`` in full sun, ``0`` in the umbra. Models (integer codes for the kernels,
:data:`SHADOW_MODELS` for configuration):

* ``"none"`` (0): always 1.
* ``"cylindrical"`` (1): Montenbruck & Gill, *Satellite Orbits* (2000), section 3.4.1: the
  shadow is the cylinder of radius ``R_EARTH_EQ_M`` behind the Earth along the Sun direction;
  ``nu = 0`` if ``r . s_hat < 0`` and ``|r - (r . s_hat) s_hat| < R``, else 1 (no penumbra).
* ``"conical"`` (2): Montenbruck & Gill section 3.4.2 (eqs 3.85-3.88). From the spacecraft,
  the Sun's apparent radius is ``a = asin(R_sun / |s - r|)``, the Earth's ``b = asin(R / |r|)``
  and their centres are ``c = acos(-r . (s - r) / (|r| |s - r|))`` apart. Treating both as
  flat discs: ``c >= a + b`` -> 1; ``c <= b - a`` -> 0 (umbra); ``c <= a - b`` -> annular,
  ``1 - b^2 / a^2``; otherwise partial, ``1 - A / (pi a^2)`` with the lens area
  ``A = a^2 acos(x / a) + b^2 acos((c - x) / b) - c y``, ``x = (c^2 + a^2 - b^2) / (2 c)``,
  ``y = sqrt(a^2 - x^2)``.

Earth radius: ``R_EARTH_EQ_M`` (spherical Earth, no atmosphere); solar radius
``R_SUN_M = 696,000 km`` (Allen, *Astrophysical Quantities*, 1976, the value M&G use with
section 3.4.2; the IAU 2015 nominal value is 695,700 km, 0.04 % smaller, i.e. a 0.004 s
shorter penumbra in LEO).

A point at or below ``|r| = R_EARTH_EQ_M`` returns 0 in both shadow models. ``sun_i`` is the
geocentric Sun position [m] (e.g. :func:`cubesat_env.ephemeris.sun_position_i`); only its
direction matters for the cylindrical model.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from cubesat_env._checks import mode_code
from cubesat_env.constants import R_EARTH_EQ_M

__all__ = ["SHADOW_MODELS", "R_SUN_M", "shadow_fraction_k", "shadow_fraction"]

#: Shadow model names -> kernel codes.
SHADOW_MODELS = {"none": 0, "cylindrical": 1, "conical": 2}
#: Solar radius [m] used by the conical model (Allen 1976, as in Montenbruck & Gill).
R_SUN_M = 696.0e6

_NONE = 0
_CYLINDRICAL = 1
_CONICAL = 2


@njit(cache=True)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _cylindrical_k(r_i, sun_i, r_m):
    s_m = math.sqrt(_dot3(sun_i, sun_i))
    along = _dot3(r_i, sun_i) / s_m  # r . s_hat
    if along >= 0.0:
        return 1.0
    perp2 = r_m * r_m - along * along
    return 0.0 if perp2 < R_EARTH_EQ_M * R_EARTH_EQ_M else 1.0


@njit(cache=True)
def _conical_k(r_i, sun_i, r_m):
    # d = sun - r: spacecraft -> Sun
    d0 = sun_i[0] - r_i[0]
    d1 = sun_i[1] - r_i[1]
    d2 = sun_i[2] - r_i[2]
    d_m = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    a = math.asin(min(R_SUN_M / d_m, 1.0))
    b = math.asin(R_EARTH_EQ_M / r_m)
    cos_c = -(r_i[0] * d0 + r_i[1] * d1 + r_i[2] * d2) / (r_m * d_m)
    c = math.acos(min(max(cos_c, -1.0), 1.0))
    if c >= a + b:
        return 1.0
    if c <= b - a:
        return 0.0
    if c <= a - b:
        return 1.0 - (b * b) / (a * a)
    x = (c * c + a * a - b * b) / (2.0 * c)
    y = math.sqrt(max(a * a - x * x, 0.0))
    area = (
        a * a * math.acos(min(max(x / a, -1.0), 1.0))
        + b * b * math.acos(min(max((c - x) / b, -1.0), 1.0))
        - c * y
    )
    nu = 1.0 - area / (math.pi * a * a)
    return min(max(nu, 0.0), 1.0)


@njit(cache=True)
def shadow_fraction_k(r_i, sun_i, model):
    """Illuminated fraction nu in [0, 1] of the solar disc at ECI position ``r_i`` [m] (3,).

    ``sun_i`` (3,) is the geocentric Sun position [m]; ``model`` a :data:`SHADOW_MODELS`
    code (0 none, 1 cylindrical, 2 conical). An unknown code returns NaN.
    """
    if model == _NONE:
        return 1.0
    if model != _CYLINDRICAL and model != _CONICAL:
        return math.nan
    r_m = math.sqrt(_dot3(r_i, r_i))
    if r_m <= R_EARTH_EQ_M:
        return 0.0
    if model == _CYLINDRICAL:
        return _cylindrical_k(r_i, sun_i, r_m)
    return _conical_k(r_i, sun_i, r_m)


@njit(cache=True)
def _shadow_fraction_batch(r_i, sun_i, model, out):
    for n in range(r_i.shape[0]):
        out[n] = shadow_fraction_k(r_i[n], sun_i[n], model)


def shadow_fraction(
    r_i: ArrayLike, sun_i: ArrayLike, model: str = "conical"
) -> float | NDArray[np.float64]:
    """Illuminated solar fraction nu in [0, 1], shape (...), of positions ``r_i`` (..., 3) [m].

    ``sun_i`` (..., 3) [m] is the geocentric Sun position (broadcast against ``r_i``);
    ``model`` is a key of :data:`SHADOW_MODELS`. Raises ValueError for an unknown model,
    arrays whose last axis is not 3, non-finite values, or a Sun vector that does not lie
    outside the solar radius from ``r_i``.
    """
    if not isinstance(model, str):
        raise ValueError(f"unknown shadow model {model!r}; allowed: {sorted(SHADOW_MODELS)}")
    mode_code("shadow model", model, SHADOW_MODELS)
    r = np.asarray(r_i, dtype=np.float64)
    s = np.asarray(sun_i, dtype=np.float64)
    for name, arr in (("r_i", r), ("sun_i", s)):
        if arr.ndim == 0 or arr.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., 3), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
    shape = np.broadcast_shapes(r.shape[:-1], s.shape[:-1])
    r_f = np.ascontiguousarray(np.broadcast_to(r, (*shape, 3))).reshape(-1, 3)
    s_f = np.ascontiguousarray(np.broadcast_to(s, (*shape, 3))).reshape(-1, 3)
    if r_f.shape[0] and np.min(np.linalg.norm(s_f - r_f, axis=-1)) <= R_SUN_M:
        raise ValueError("sun_i must be the geocentric Sun position [m], farther than R_SUN_M")
    out = np.empty(r_f.shape[0])
    _shadow_fraction_batch(r_f, s_f, SHADOW_MODELS[model], out)
    return out.reshape(shape)[()]
