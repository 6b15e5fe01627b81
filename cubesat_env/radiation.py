"""Solar radiation pressure: the flux-to-pressure model and the cannonball acceleration.

Model
-----
Total solar irradiance at 1 AU, S0 = 1361 W/m^2: Kopp & Lean, "A new, lower value of total
solar irradiance: Evidence and climate significance", GRL 38, L01706 (2011), measured
1360.8 +- 0.5 W/m^2 at solar minimum; 1361 W/m^2 is the IAU 2015 Resolution B3 nominal solar
constant. The radiation pressure on a perfectly absorbing surface facing the Sun is

    P(r) = nu S0 / c (AU / |r_sun - r|)^2,    S0 / c = 4.5398e-6 N/m^2 at 1 AU,

nu in [0, 1] the illuminated fraction of the solar disc seen from the spacecraft (1 in full
sun, 0 in umbra), passed in by the caller (the eclipse model lives elsewhere). The solar
cycle changes S0 by ~0.1 %; the Earth's orbital eccentricity changes (AU/d)^2 by +3.4/-3.3 %.

Cannonball acceleration (Montenbruck & Gill, *Satellite Orbits*, 2000, eq 3.75 with a
sphere; Vallado, 4th ed., sec 8.6.4):

    a = -P C_R (A / m) e_sun,    e_sun = (r_sun - r) / |r_sun - r|,

C_R = 1 + reflectivity (1 absorbing, 2 a flat mirror at normal incidence), A the
cross-section [m^2], m the mass [kg]. The faceted (panel-by-panel) force lands in the
disturbance module.

Positions are ECI [m] with the Earth at the origin (``sun_i`` from the ephemeris). Kernels
(``*_k``) are ``numba.njit(cache=True)`` on one element; vector results go into ``out``.
Public functions broadcast over leading axes and validate their inputs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .constants import AU_M

__all__ = [
    "SOLAR_IRRADIANCE_1AU_W_M2",
    "SOLAR_PRESSURE_1AU_N_M2",
    "SPEED_OF_LIGHT_M_S",
    "accel_srp_cannonball",
    "accel_srp_cannonball_k",
    "solar_pressure",
    "solar_pressure_k",
]

#: Total solar irradiance at 1 AU [W/m^2] (Kopp & Lean 2011; IAU 2015 B3 nominal).
SOLAR_IRRADIANCE_1AU_W_M2 = 1361.0
#: Speed of light in vacuum [m/s] (exact, SI).
SPEED_OF_LIGHT_M_S = 299792458.0
#: Solar radiation pressure at 1 AU on an absorbing surface [N/m^2] (4.5398e-6).
SOLAR_PRESSURE_1AU_N_M2 = SOLAR_IRRADIANCE_1AU_W_M2 / SPEED_OF_LIGHT_M_S

# ------------------------------------------------------------------------------------------
# kernels
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def solar_pressure_k(r_i, sun_i, nu):
    """Solar radiation pressure [N/m^2] at r_i [m] (3,) with the Sun at sun_i [m] (3,).

    nu S0/c (AU/|sun_i - r_i|)^2; nu [-] is the illuminated fraction (0 in shadow).
    """
    dx = sun_i[0] - r_i[0]
    dy = sun_i[1] - r_i[1]
    dz = sun_i[2] - r_i[2]
    return nu * SOLAR_PRESSURE_1AU_N_M2 * (AU_M * AU_M) / (dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def accel_srp_cannonball_k(r_i, sun_i, nu, cr, area_m2, mass_kg, out):
    """Cannonball SRP acceleration [m/s^2] (3,) into out: -P C_R (A/m) e_sun, away from the Sun.

    r_i, sun_i [m] (3,) ECI; nu [-] illuminated fraction; cr [-] radiation pressure
    coefficient; area_m2 [m^2] cross-section; mass_kg [kg].
    """
    dx = sun_i[0] - r_i[0]
    dy = sun_i[1] - r_i[1]
    dz = sun_i[2] - r_i[2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    k = -solar_pressure_k(r_i, sun_i, nu) * cr * area_m2 / (mass_kg * d)
    out[0] = k * dx
    out[1] = k * dy
    out[2] = k * dz


# ------------------------------------------------------------------------------------------
# batch loops (flattened, contiguous float64)
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def _solar_pressure_batch(r, sun, nu, out):
    for k in range(r.shape[0]):
        out[k] = solar_pressure_k(r[k], sun[k], nu[k])


@njit(cache=True)
def _accel_srp_cannonball_batch(r, sun, nu, cr, area, mass, out):
    for k in range(r.shape[0]):
        accel_srp_cannonball_k(r[k], sun[k], nu[k], cr[k], area[k], mass[k], out[k])


# ------------------------------------------------------------------------------------------
# public API
# ------------------------------------------------------------------------------------------


def _prep(vectors: dict[str, ArrayLike], scalars: dict[str, ArrayLike]):
    """Validate and broadcast (..., 3) vectors and (...) scalars; flat contiguous copies."""
    vecs = {k: np.asarray(v, dtype=np.float64) for k, v in vectors.items()}
    scals = {k: np.asarray(s, dtype=np.float64) for k, s in scalars.items()}
    for name, v in vecs.items():
        if v.ndim == 0 or v.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., 3), got {v.shape}")
    for name, a in {**vecs, **scals}.items():
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")
    shape = np.broadcast_shapes(*(v.shape[:-1] for v in vecs.values()),
                                *(s.shape for s in scals.values()))
    flat_v = [np.ascontiguousarray(np.broadcast_to(v, (*shape, 3))).reshape(-1, 3)
              for v in vecs.values()]
    flat_s = [np.ascontiguousarray(np.broadcast_to(s, shape)).ravel() for s in scals.values()]
    if np.any(np.all(flat_v[0] == flat_v[1], axis=1)):
        raise ValueError("r_i and sun_i must differ")
    return shape, flat_v, flat_s


def _check_nu(nu: NDArray[np.float64]) -> None:
    if np.any((nu < 0.0) | (nu > 1.0)):
        raise ValueError("illuminated fraction nu must lie in [0, 1]")


def solar_pressure(r_i: ArrayLike, sun_i: ArrayLike, nu: ArrayLike = 1.0) -> NDArray[np.float64]:
    """Solar radiation pressure [N/m^2] (...) at r_i [m] (..., 3), Sun at sun_i [m] (..., 3).

    nu (...) in [0, 1]: illuminated fraction of the solar disc.
    """
    shape, (r, sun), (nu_f,) = _prep({"r_i": r_i, "sun_i": sun_i}, {"nu": nu})
    _check_nu(nu_f)
    out = np.empty(r.shape[0])
    _solar_pressure_batch(r, sun, nu_f, out)
    return out.reshape(shape)[()]


def accel_srp_cannonball(
    r_i: ArrayLike, sun_i: ArrayLike, nu: ArrayLike, cr: ArrayLike, area_m2: ArrayLike,
    mass_kg: ArrayLike,
) -> NDArray[np.float64]:
    """Cannonball SRP acceleration [m/s^2] (..., 3), directed away from the Sun.

    r_i, sun_i [m] (..., 3) ECI; nu in [0, 1], cr >= 0, area_m2 >= 0, mass_kg > 0, each (...).
    """
    shape, (r, sun), (nu_f, cr_f, area, mass) = _prep(
        {"r_i": r_i, "sun_i": sun_i}, {"nu": nu, "cr": cr, "area_m2": area_m2, "mass_kg": mass_kg})
    _check_nu(nu_f)
    if np.any(cr_f < 0.0) or np.any(area < 0.0) or np.any(mass <= 0.0):
        raise ValueError("need cr >= 0, area_m2 >= 0 and mass_kg > 0")
    out = np.empty_like(r)
    _accel_srp_cannonball_batch(r, sun, nu_f, cr_f, area, mass, out)
    return out.reshape((*shape, 3))
