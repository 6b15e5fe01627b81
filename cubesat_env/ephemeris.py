"""Analytic Sun and Moon ephemerides: geocentric positions [m] in ECI (J2000 / GCRF axes).

Sun
---
Seed 001 (Montalvo) section 5.3, eqs 56-60 and its Table 1: the JPL approximate Keplerian
elements of the Earth-Moon barycentre (EMB) of E. M. Standish, "Keplerian Elements for
Approximate Positions of the Major Planets" (JPL Solar System Dynamics, Table 1, valid
1800 AD - 2050 AD, referred to the mean ecliptic and equinox of J2000). Steps:

1. ``T = (JD_TDB - 2451545) / 36525`` (eq 56); the elements (eq 57) are linear in T. TDB is
   taken as TT (|TDB - TT| < 1.7 ms) and ``TT = UTC + TT_MINUS_UTC_S`` (69.184 s).
2. ``M = L - varpi``, ``omega = varpi - Omega``; Kepler's equation (eq 58) is solved **in
   radians** with :func:`cubesat_env.orbit.solve_kepler_k` (the seed iterates in degrees
   with ``e* = 180 e / pi``; same root).
3. The heliocentric EMB position in the J2000 ecliptic (eqs 59-60: perifocal position
   rotated 3-1-3 by (Omega, i, omega)) is :func:`cubesat_env.orbit.elements_to_state_k`
   evaluated at the true anomaly of E.
4. Earth = EMB - r_moon / (1 + EMRAT): the Earth sits ``r_moon / 82.3`` (up to ~4,900 km)
   from the EMB, opposite the Moon. The Moon comes from :func:`moon_position_i_k`'s series,
   so the correction is cheap and is always applied: geocentric Sun
   ``= -r_EMB + r_moon / (1 + EMRAT)``. It moves the Sun direction by up to 0.0019 deg
   and lowers the rms direction error against astropy from 0.0027 to 0.0024 deg
   (``tests/test_ephemeris.py``).
5. J2000 ecliptic -> J2000 equator: rotation about x by the J2000 obliquity
   ``OBLIQUITY_J2000_RAD`` = 84381.406 arcsec = 23.4392794 deg (IAU 2006, Capitaine et al.
   2003, A&A 412, 567; Standish's note quotes 23.43928 deg for these elements).

Against astropy's builtin (ERFA epv00) geometric Sun over 2000-2050 the direction error is
<= 0.0065 deg (23 arcsec, the accuracy of Standish's linear elements) and the distance error
<= 5e-5 relative. The position is geometric: the apparent (aberrated) Sun differs by a further
~20.5 arcsec.

Moon
----
Montenbruck & Gill, *Satellite Orbits* (Springer 2000), section 3.3.2, eqs 3.47-3.51: the
low-precision series (14 longitude, 8 latitude, 9 distance terms) with the
mean arguments (L0, l, l', F, D). The series gives ecliptic longitude and latitude referred to
the ecliptic and equinox *of date*; as M&G do, the ``-1.3972 deg T`` term in L0 (general
precession in longitude, 5029 arcsec per century) refers the longitude to the equinox of
J2000, after which the vector is rotated from the J2000 ecliptic to the J2000 equator by
``OBLIQUITY_J2000_RAD``. The motion of the ecliptic itself (~47 arcsec per century, which
would tilt the latitude) is neglected: <= 0.007 deg over 2000-2050. M&G quote an accuracy of
a few arcminutes and ~500 km; against astropy the direction error here is <= 0.07 deg and
the distance error <= 470 km over 2000-2050.

Time scales and validity
------------------------
``jd_utc`` is the UTC Julian date. ``TT_MINUS_UTC_S = 69.184 s`` = (TAI - UTC = 37 s, in
force since 2017-01-01) + 32.184 s. Before 2017 TAI - UTC was smaller (32 s in 2000, so TT is
off by up to ~5 s over 2000-2017): that shifts the Sun by 5 s x 0.041 deg/h = 6e-5 deg and the
Moon by 5 s x 0.55 deg/h = 8e-4 deg, negligible here. Future leap seconds are unknown.
The public functions accept ``EPHEMERIS_JD_UTC_MIN <= jd_utc < EPHEMERIS_JD_UTC_MAX``
(1800-01-01 .. 2051-01-01 UTC, the validity of Standish's Table 1); the kernels do not check.

Kernels (``*_k``) are ``numba.njit(cache=True)`` functions on one element, writing (3,)
vectors into ``out``; public functions broadcast over the leading axes of ``jd_utc``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from cubesat_env.constants import AU_M, DAY_S, JD_J2000
from cubesat_env.orbit import ecc_to_true_anomaly_k, elements_to_state_k, solve_kepler_k

from ._stack import stack_empty

__all__ = [
    "TT_MINUS_UTC_S",
    "OBLIQUITY_J2000_RAD",
    "EARTH_MOON_MASS_RATIO",
    "EPHEMERIS_JD_UTC_MIN",
    "EPHEMERIS_JD_UTC_MAX",
    "sun_position_i_k",
    "moon_position_i_k",
    "sun_position_i",
    "moon_position_i",
]

#: TT - UTC [s] = (TAI - UTC = 37 s since 2017-01-01) + (TT - TAI = 32.184 s).
TT_MINUS_UTC_S = 69.184
#: Mean obliquity of the ecliptic at J2000 [rad]: 84381.406 arcsec (IAU 2006).
OBLIQUITY_J2000_RAD = math.radians(84381.406 / 3600.0)
#: Earth / Moon mass ratio EMRAT (JPL DE440, Park et al. 2021, AJ 161, 105).
EARTH_MOON_MASS_RATIO = 81.3005682214972154
#: Validity window of the public functions [day]: 1800-01-01 00:00 and 2051-01-01 00:00 UTC.
EPHEMERIS_JD_UTC_MIN = 2378496.5
EPHEMERIS_JD_UTC_MAX = 2470172.5

_JULIAN_CENTURY_D = 36525.0
_DEG = math.pi / 180.0
_ARCSEC = _DEG / 3600.0
_COS_EPS = math.cos(OBLIQUITY_J2000_RAD)
_SIN_EPS = math.sin(OBLIQUITY_J2000_RAD)
_EMB_TO_EARTH = 1.0 / (1.0 + EARTH_MOON_MASS_RATIO)

# Standish Table 1 (seed Table 1), EMB, J2000 ecliptic: value at J2000, rate per century.
_EMB_A_AU = (1.00000261, 0.00000562)
_EMB_ECC = (0.01671123, -0.00004392)
_EMB_INC_DEG = (-0.00001531, -0.01294668)
_EMB_MEAN_LON_DEG = (100.46457166, 35999.37244981)
_EMB_LON_PERI_DEG = (102.93768193, 0.32327364)
_EMB_LON_NODE_DEG = (0.0, 0.0)


# --------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _centuries_tt_k(jd_utc):
    """Julian centuries of TT (= TDB to 1.7 ms) since J2000 from a UTC Julian date (eq 56)."""
    return (jd_utc + TT_MINUS_UTC_S / DAY_S - JD_J2000) / _JULIAN_CENTURY_D


@njit(cache=True)
def _ecliptic_to_equator_k(x, y, z, out):
    """out = R1(-eps_J2000) [x, y, z]: J2000 ecliptic components -> J2000 equatorial."""
    out[0] = x
    out[1] = _COS_EPS * y - _SIN_EPS * z
    out[2] = _SIN_EPS * y + _COS_EPS * z


@njit(cache=True)
def _emb_ecliptic_k(t_cy, out):
    """Heliocentric EMB position [m] (3,) in the J2000 ecliptic, Standish Table 1 (eqs 57-60)."""
    a_m = (_EMB_A_AU[0] + _EMB_A_AU[1] * t_cy) * AU_M
    ecc = _EMB_ECC[0] + _EMB_ECC[1] * t_cy
    inc = (_EMB_INC_DEG[0] + _EMB_INC_DEG[1] * t_cy) * _DEG
    mean_lon = _EMB_MEAN_LON_DEG[0] + _EMB_MEAN_LON_DEG[1] * t_cy
    lon_peri = _EMB_LON_PERI_DEG[0] + _EMB_LON_PERI_DEG[1] * t_cy
    node = _EMB_LON_NODE_DEG[0] + _EMB_LON_NODE_DEG[1] * t_cy
    mean_anom = ((mean_lon - lon_peri) % 360.0) * _DEG
    nu = ecc_to_true_anomaly_k(solve_kepler_k(mean_anom, ecc), ecc)
    v_unused = stack_empty(3)  # elements_to_state_k also returns a velocity (for mu = 1)
    elements_to_state_k(a_m, ecc, inc, node * _DEG, (lon_peri - node) * _DEG, nu, 1.0, out,
                        v_unused)


@njit(cache=True)
def _moon_ecliptic_k(t_cy, out):
    """Geocentric Moon [m] (3,), ecliptic and equinox J2000 (M&G eqs 3.47-3.51)."""
    l0 = (218.31617 + 481267.88088 * t_cy - 1.3972 * t_cy) * _DEG
    l = (134.96292 + 477198.86753 * t_cy) * _DEG
    lp = (357.52543 + 35999.04944 * t_cy) * _DEG
    f = (93.27283 + 483202.01873 * t_cy) * _DEG
    d = (297.85027 + 445267.11135 * t_cy) * _DEG
    dlon = (
        22640.0 * math.sin(l)
        + 769.0 * math.sin(2.0 * l)
        - 4586.0 * math.sin(l - 2.0 * d)
        + 2370.0 * math.sin(2.0 * d)
        - 668.0 * math.sin(lp)
        - 412.0 * math.sin(2.0 * f)
        - 212.0 * math.sin(2.0 * l - 2.0 * d)
        - 206.0 * math.sin(l + lp - 2.0 * d)
        + 192.0 * math.sin(l + 2.0 * d)
        - 165.0 * math.sin(lp - 2.0 * d)
        + 148.0 * math.sin(l - lp)
        - 125.0 * math.sin(d)
        - 110.0 * math.sin(l + lp)
        - 55.0 * math.sin(2.0 * f - 2.0 * d)
    ) * _ARCSEC
    lon = l0 + dlon
    lat = (
        18520.0 * math.sin(f + dlon + (412.0 * math.sin(2.0 * f) + 541.0 * math.sin(lp)) * _ARCSEC)
        - 526.0 * math.sin(f - 2.0 * d)
        + 44.0 * math.sin(l + f - 2.0 * d)
        - 31.0 * math.sin(-l + f - 2.0 * d)
        - 25.0 * math.sin(-2.0 * l + f)
        - 23.0 * math.sin(lp + f - 2.0 * d)
        + 21.0 * math.sin(-l + f)
        + 11.0 * math.sin(-lp + f - 2.0 * d)
    ) * _ARCSEC
    dist_m = (
        385000.0
        - 20905.0 * math.cos(l)
        - 3699.0 * math.cos(2.0 * d - l)
        - 2956.0 * math.cos(2.0 * d)
        - 570.0 * math.cos(2.0 * l)
        + 246.0 * math.cos(2.0 * l - 2.0 * d)
        - 205.0 * math.cos(lp - 2.0 * d)
        - 171.0 * math.cos(l + 2.0 * d)
        - 152.0 * math.cos(l + lp - 2.0 * d)
    ) * 1000.0
    cb = math.cos(lat)
    out[0] = dist_m * math.cos(lon) * cb
    out[1] = dist_m * math.sin(lon) * cb
    out[2] = dist_m * math.sin(lat)


@njit(cache=True)
def _sun_ecliptic_k(t_cy, emb_correction, out):
    """Geocentric Sun [m] (3,) in the J2000 ecliptic; EMB -> Earth offset if emb_correction."""
    _emb_ecliptic_k(t_cy, out)
    if emb_correction:
        moon = stack_empty(3)
        _moon_ecliptic_k(t_cy, moon)
        for k in range(3):
            out[k] = -out[k] + _EMB_TO_EARTH * moon[k]
    else:
        for k in range(3):
            out[k] = -out[k]


@njit(cache=True)
def sun_position_i_k(jd_utc, out):
    """Geocentric Sun position [m] (3,) in ECI (J2000 equator) at UTC Julian date ``jd_utc``.

    Standish EMB elements (seed 001 eqs 56-60, Table 1) with the EMB -> Earth correction; see
    the module docstring. Geometric (no light time, no aberration).
    """
    tmp = stack_empty(3)
    _sun_ecliptic_k(_centuries_tt_k(jd_utc), True, tmp)
    _ecliptic_to_equator_k(tmp[0], tmp[1], tmp[2], out)


@njit(cache=True)
def moon_position_i_k(jd_utc, out):
    """Geocentric Moon position [m] (3,) in ECI (J2000 equator) at UTC Julian date ``jd_utc``.

    Montenbruck & Gill section 3.3.2 (eqs 3.47-3.51), equinox of date -> J2000 by the
    precession term in L0; see the module docstring. Geometric.
    """
    tmp = stack_empty(3)
    _moon_ecliptic_k(_centuries_tt_k(jd_utc), tmp)
    _ecliptic_to_equator_k(tmp[0], tmp[1], tmp[2], out)


@njit(cache=True)
def _sun_position_i_batch(jd_utc, out):
    for n in range(jd_utc.shape[0]):
        sun_position_i_k(jd_utc[n], out[n])


@njit(cache=True)
def _moon_position_i_batch(jd_utc, out):
    for n in range(jd_utc.shape[0]):
        moon_position_i_k(jd_utc[n], out[n])


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------


def _flat_jd(jd_utc: ArrayLike) -> tuple[tuple[int, ...], NDArray[np.float64]]:
    """Validate UTC Julian dates; return their shape and a flat contiguous float64 copy."""
    jd = np.asarray(jd_utc, dtype=np.float64)
    if not np.all(np.isfinite(jd)):
        raise ValueError("jd_utc must be finite")
    if jd.size and (jd.min() < EPHEMERIS_JD_UTC_MIN or jd.max() >= EPHEMERIS_JD_UTC_MAX):
        raise ValueError(
            f"jd_utc must lie in [{EPHEMERIS_JD_UTC_MIN}, {EPHEMERIS_JD_UTC_MAX}) "
            "(1800-01-01 .. 2051-01-01 UTC, validity of the Standish elements), "
            f"got [{jd.min()}, {jd.max()}]"
        )
    return jd.shape, np.ascontiguousarray(jd).ravel()


def sun_position_i(jd_utc: ArrayLike) -> NDArray[np.float64]:
    """Geocentric Sun position [m], shape (..., 3), ECI, at UTC Julian dates ``jd_utc`` (...).

    Raises ValueError for non-finite dates or dates outside 1800-01-01 .. 2051-01-01 UTC.
    """
    shape, jd = _flat_jd(jd_utc)
    out = np.empty((jd.shape[0], 3))
    _sun_position_i_batch(jd, out)
    return out.reshape((*shape, 3))


def moon_position_i(jd_utc: ArrayLike) -> NDArray[np.float64]:
    """Geocentric Moon position [m], shape (..., 3), ECI, at UTC Julian dates ``jd_utc`` (...).

    Raises ValueError for non-finite dates or dates outside 1800-01-01 .. 2051-01-01 UTC.
    """
    shape, jd = _flat_jd(jd_utc)
    out = np.empty((jd.shape[0], 3))
    _moon_position_i_batch(jd, out)
    return out.reshape((*shape, 3))
