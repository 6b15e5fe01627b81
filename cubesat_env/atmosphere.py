"""Neutral atmosphere density and the air velocity relative to the spacecraft.

Exponential model (Vallado Table 8-4)
-------------------------------------
Piecewise exponential density of Vallado, *Fundamentals of Astrodynamics and Applications*
(4th ed., 2013), sec 8.6.2, Table 8-4: in the band h0_k <= h < h0_{k+1}

    rho(h) = rho0_k exp(-(h - h0_k) / H_k),

with the 28 base altitudes 0, 25, 30, 40, ..., 150, 180, 200, 250, ..., 500, 600, ..., 1000 km
tabulated in ``VALLADO_8_4`` (base altitude [m], nominal density [kg/m^3], scale height [m]).
Per Vallado's note to the table it is built from the U.S. Standard Atmosphere 1976 at 0 km,
CIRA-72 for 25-500 km and CIRA-72 with T_inf = 1000 K above: a static, mean-activity profile
(real densities at 400-500 km vary by a factor ~10 over the solar cycle). Above 1000 km the
1000 km band is extrapolated (H = 268 km); below 0 km the 0 km band.

*Band edges.* The table is continuous to the 4 digits printed except at 25 km: the density
just below an edge, rho0_k exp(-(h0_{k+1} - h0_k)/H_k), differs from rho0_{k+1} by
+0.136 % at 25 km (the density steps *up* by that much crossing 25 km upwards, so it
increases over the ~9.9 m below the edge) and by at most 9.6e-5 (80 km) elsewhere, upward at
15 of the 27 edges. Away from those metre-scale windows below an edge the density decreases
strictly with height; over any 10 m or more it always decreases.

*Altitude.* h is the height above the WGS-84 ellipsoid from ``frames.ecef_to_geodetic_k``.
That height depends only on sqrt(x^2 + y^2) and z, which the ECI -> ECEF rotation about z
(R3(GMST) in this project) leaves unchanged, so it is evaluated on r_i directly and
``jd_ut1`` is not needed by this model (it is in the kernel signature for time-dependent
models). The spherical altitude |r| - R_eq would be 21.4 km too low over the poles (the
polar radius is 6356.752 km), overstating rho by a factor ~1.4 at 500 km.

Not provided: NRLMSISE-00 / NRLMSIS 2.x. ``pymsis`` (PyPI) wraps the Fortran model but is a
Python-level call that the compiled simulation step cannot make from njit code, and it
needs F10.7/Ap space-weather input, which it downloads at run time (no network here). It
could serve later as an offline test reference or to pre-tabulate profiles.

Co-rotating air
---------------
The atmosphere is taken to rotate rigidly with the Earth (winds neglected), so the air
velocity relative to the spacecraft is v_rel_i = v_i - w x r_i with w = [0, 0,
OMEGA_EARTH_RAD_S] (Vallado sec 8.6.2; WGS-84 rate; the GMST rate of ``frames`` is 1.2e-7
relatively higher, 6e-5 m/s at 7000 km). Drag acts along -v_rel_i.

Kernels (``*_k``) are ``numba.njit(cache=True)`` on one element; model choices are integer
codes (``ATMOSPHERE_MODELS``); an unknown code gives NaN. Public functions broadcast over
leading axes and validate their inputs.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ._checks import mode_code
from .constants import OMEGA_EARTH_RAD_S
from .frames import ecef_to_geodetic_k

__all__ = [
    "ATMOSPHERE_MODELS",
    "VALLADO_8_4",
    "air_velocity_rel_i",
    "air_velocity_rel_i_k",
    "density",
    "density_k",
    "exponential_density",
    "exponential_density_k",
]

#: Atmosphere model names -> integer codes taken by the kernels.
ATMOSPHERE_MODELS = {"none": 0, "exponential": 1}

#: Vallado (4th ed.) Table 8-4: base altitude h0 [km], nominal density rho0 [kg/m^3], scale
#: height H [km], as printed.
_TABLE_8_4_KM = (
    (0.0, 1.225, 7.249), (25.0, 3.899e-2, 6.349), (30.0, 1.774e-2, 6.682),
    (40.0, 3.972e-3, 7.554), (50.0, 1.057e-3, 8.382), (60.0, 3.206e-4, 7.714),
    (70.0, 8.770e-5, 6.549), (80.0, 1.905e-5, 5.799), (90.0, 3.396e-6, 5.382),
    (100.0, 5.297e-7, 5.877), (110.0, 9.661e-8, 7.263), (120.0, 2.438e-8, 9.473),
    (130.0, 8.484e-9, 12.636), (140.0, 3.845e-9, 16.149), (150.0, 2.070e-9, 22.523),
    (180.0, 5.464e-10, 29.740), (200.0, 2.789e-10, 37.105), (250.0, 7.248e-11, 45.546),
    (300.0, 2.418e-11, 53.628), (350.0, 9.518e-12, 53.298), (400.0, 3.725e-12, 58.515),
    (450.0, 1.585e-12, 60.828), (500.0, 6.967e-13, 63.822), (600.0, 1.454e-13, 71.835),
    (700.0, 3.614e-14, 88.667), (800.0, 1.170e-14, 124.64), (900.0, 5.245e-15, 181.05),
    (1000.0, 3.019e-15, 268.00),
)
#: Table 8-4 in SI, shape (28, 3): columns h0 [m], rho0 [kg/m^3], H [m].
VALLADO_8_4 = np.array([(h0 * 1e3, rho0, sh * 1e3) for h0, rho0, sh in _TABLE_8_4_KM])
VALLADO_8_4.setflags(write=False)
_H0_M = np.ascontiguousarray(VALLADO_8_4[:, 0])
_RHO0 = np.ascontiguousarray(VALLADO_8_4[:, 1])
_SCALE_H_M = np.ascontiguousarray(VALLADO_8_4[:, 2])
_N_BANDS = VALLADO_8_4.shape[0]

# ------------------------------------------------------------------------------------------
# kernels
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def exponential_density_k(alt_m):
    """Vallado Table 8-4 density [kg/m^3] at ellipsoidal height alt_m [m].

    Band k is the last with h0_k <= alt_m (the 0 km band below 0, the 1000 km band above
    1000 km); at a base altitude the result is exactly rho0_k. NaN for NaN input.
    """
    if alt_m != alt_m:
        return np.nan
    k = _N_BANDS - 1
    while k > 0 and alt_m < _H0_M[k]:
        k -= 1
    return _RHO0[k] * np.exp(-(alt_m - _H0_M[k]) / _SCALE_H_M[k])


@njit(cache=True)
def density_k(r_i, jd_ut1, model):
    """Air density [kg/m^3] at ECI position r_i [m] (3,) for an ATMOSPHERE_MODELS code.

    0: vacuum (0.0); 1: exponential (Vallado Table 8-4) at the WGS-84 height of r_i (see the
    module docstring: invariant under the ECI -> ECEF z-rotation, so jd_ut1 [day, UT1] is
    unused by both models). Unknown code: NaN.
    """
    if model == 0:
        return 0.0
    if model == 1:
        return exponential_density_k(ecef_to_geodetic_k(r_i)[2])
    return np.nan


@njit(cache=True)
def air_velocity_rel_i_k(r_i, v_i, out):
    """Velocity of the spacecraft relative to the co-rotating air, ECI [m/s] (3,).

    out = v_i - w x r_i, w = [0, 0, OMEGA_EARTH_RAD_S]; r_i [m], v_i [m/s] (3,).
    """
    out[0] = v_i[0] + OMEGA_EARTH_RAD_S * r_i[1]
    out[1] = v_i[1] - OMEGA_EARTH_RAD_S * r_i[0]
    out[2] = v_i[2]


# ------------------------------------------------------------------------------------------
# batch loops (flattened, contiguous float64)
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def _exponential_density_batch(alt, out):
    for k in range(alt.shape[0]):
        out[k] = exponential_density_k(alt[k])


@njit(cache=True)
def _density_batch(r, jd, model, out):
    for k in range(r.shape[0]):
        out[k] = density_k(r[k], jd[k], model)


@njit(cache=True)
def _air_velocity_rel_i_batch(r, v, out):
    for k in range(r.shape[0]):
        air_velocity_rel_i_k(r[k], v[k], out[k])


# ------------------------------------------------------------------------------------------
# public API
# ------------------------------------------------------------------------------------------


def _model_code(model: str | int) -> int:
    """ATMOSPHERE_MODELS code of a model name or code; ValueError if unknown."""
    return mode_code("atmosphere model", model, ATMOSPHERE_MODELS)


def _vectors(**arrays: ArrayLike) -> list[NDArray[np.float64]]:
    out = []
    for name, a in arrays.items():
        arr = np.asarray(a, dtype=np.float64)
        if arr.ndim == 0 or arr.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., 3), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
        out.append(arr)
    return out


def exponential_density(alt_m: ArrayLike) -> NDArray[np.float64]:
    """Vallado Table 8-4 density [kg/m^3] (...) at ellipsoidal heights alt_m [m] (...)."""
    alt = np.asarray(alt_m, dtype=np.float64)
    if not np.all(np.isfinite(alt)):
        raise ValueError("alt_m must be finite")
    flat = np.ascontiguousarray(alt).ravel()
    out = np.empty(flat.shape[0])
    _exponential_density_batch(flat, out)
    return out.reshape(alt.shape)[()]


def density(
    r_i: ArrayLike, jd_ut1: ArrayLike, model: str | int = "exponential"
) -> NDArray[np.float64]:
    """Air density [kg/m^3] (...) at ECI positions r_i [m] (..., 3), UT1 Julian dates (...).

    ``model``: an ATMOSPHERE_MODELS name ("none", "exponential") or its code.
    """
    code = _model_code(model)
    (r,) = _vectors(r_i=r_i)
    jd = np.asarray(jd_ut1, dtype=np.float64)
    shape = np.broadcast_shapes(r.shape[:-1], jd.shape)
    r_flat = np.ascontiguousarray(np.broadcast_to(r, (*shape, 3))).reshape(-1, 3)
    jd_flat = np.ascontiguousarray(np.broadcast_to(jd, shape)).ravel()
    out = np.empty(r_flat.shape[0])
    _density_batch(r_flat, jd_flat, code, out)
    return out.reshape(shape)[()]


def air_velocity_rel_i(r_i: ArrayLike, v_i: ArrayLike) -> NDArray[np.float64]:
    """Spacecraft velocity relative to the co-rotating air, v_i - w x r_i [m/s] (..., 3)."""
    r, v = _vectors(r_i=r_i, v_i=v_i)
    shape = np.broadcast_shapes(r.shape[:-1], v.shape[:-1])
    r_flat = np.ascontiguousarray(np.broadcast_to(r, (*shape, 3))).reshape(-1, 3)
    v_flat = np.ascontiguousarray(np.broadcast_to(v, (*shape, 3))).reshape(-1, 3)
    out = np.empty_like(r_flat)
    _air_velocity_rel_i_batch(r_flat, v_flat, out)
    return out.reshape((*shape, 3))
