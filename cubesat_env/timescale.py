"""Time scales: UTC calendar <-> Julian date, decimal year, and IAU-1982 GMST.

Time scales handled here
------------------------
* Calendar dates are Gregorian UTC. Julian dates are plain float64 days (``jd_utc``,
  ``jd_ut1``). float64 resolves a present-day JD to 2**-31 day = 40 microseconds.
* **Leap seconds are not modelled.** Every UTC day is taken as 86400 s, so a leap second
  (23:59:60) reads as 00:00:00 of the next day and an interval that spans a leap second is
  1 s short. This module applies no TAI-UTC or TT-UTC offset; ``ephemeris`` converts to TT
  with the fixed TT-UTC = 69.184 s (TAI-UTC = 37 s since 2017). Using the UTC JD in place of
  TT would make the Sun direction late by 69.184 s x 360 deg / 365.2564 d = 1.37e-5 rad.
* **UT1 is taken equal to UTC.** IERS keeps |UT1-UTC| < 0.9 s. GMST advances at
  7.2921159e-5 rad/s, so the neglect rotates the Earth-fixed frame by at most
  0.9 s x 7.2921159e-5 rad/s = 6.56e-5 rad (3.76e-3 deg, 13.5 arcsec): 418 m along the
  equator on the ground, 459 m at a 7000 km orbit radius.

Kernels (``*_k``) are ``numba.njit(cache=True)`` functions on one element, callable from the
compiled simulation. Public functions broadcast over array inputs and call the kernels
through small njit loops over the flattened batch.
"""

from __future__ import annotations

import math
from datetime import datetime, timezone

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from cubesat_env.constants import DAY_S, JD_J2000

__all__ = [
    "julian_date_k",
    "calendar_from_jd_k",
    "decimal_year_k",
    "gmst_rad_k",
    "gmst_rate_rad_s_k",
    "julian_date",
    "calendar_from_jd",
    "jd_from_datetime",
    "decimal_year",
    "gmst_rad",
    "gmst_rate_rad_s",
]

#: Days per Julian century.
_JULIAN_CENTURY_D = 36525.0
# IAU-1982 GMST polynomial (Vallado, 4th ed., eq 3-47), seconds of GMST vs T_UT1 centuries:
# GMST = 67310.54841 + (876600 h + 8640184.812866) T + 0.093104 T^2 - 6.2e-6 T^3.
# 876600 h * 3600 s/h * T = 86400 s * (JD_UT1 - 2451545): whole days drop out modulo 86400 s,
# so that term is evaluated as 86400 s * frac(days since J2000), which keeps full precision.
_GMST_C0_S = 67310.54841
_GMST_C1_S = 8640184.812866
_GMST_C2_S = 0.093104
_GMST_C3_S = -6.2e-6
_SECONDS_PER_CENTURY = _JULIAN_CENTURY_D * DAY_S
_RAD_PER_TIME_S = 2.0 * math.pi / DAY_S


# --------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------


@njit(cache=True)
def julian_date_k(year, month, day, hour, minute, second):
    """Julian date [day] of a Gregorian UTC calendar date (Meeus, *Astronomical Algorithms*, 7.1).

    Valid for every Gregorian date (from 1582-10-15); identical to Vallado's algorithm 14
    over 1900-03-01 .. 2100-02-28. ``day`` may carry a fraction; hour/minute/second may be
    out of their usual ranges (they are simply summed as a day fraction).
    """
    y = float(year)
    m = float(month)
    if m <= 2.0:
        y -= 1.0
        m += 12.0
    a = math.floor(y / 100.0)
    b = 2.0 - a + math.floor(a / 4.0)
    jd0 = math.floor(365.25 * (y + 4716.0)) + math.floor(30.6001 * (m + 1.0)) + day + b - 1524.5
    return jd0 + (hour * 3600.0 + minute * 60.0 + second) / DAY_S


@njit(cache=True)
def calendar_from_jd_k(jd):
    """Gregorian calendar date of a Julian date (Meeus 7.3).

    Returns ``(year, month, day, hour, minute, second)``: five ints and float seconds. The
    seconds inherit the ~40 us float64 JD resolution (a whole minute may read 59.99996 s).
    """
    jd5 = jd + 0.5
    z = math.floor(jd5)
    f = jd5 - z
    if z < 2299161.0:
        a = z
    else:
        alpha = math.floor((z - 1867216.25) / 36524.25)
        a = z + 1.0 + alpha - math.floor(alpha / 4.0)
    b = a + 1524.0
    c = math.floor((b - 122.1) / 365.25)
    d = math.floor(365.25 * c)
    e = math.floor((b - d) / 30.6001)
    day = int(b - d - math.floor(30.6001 * e))
    month = int(e - 1.0) if e < 14.0 else int(e - 13.0)
    year = int(c - 4716.0) if month > 2 else int(c - 4715.0)
    sod = f * DAY_S
    hour = int(sod // 3600.0)
    sod -= hour * 3600.0
    minute = int(sod // 60.0)
    second = sod - minute * 60.0
    return year, month, day, hour, minute, second


@njit(cache=True)
def decimal_year_k(jd):
    """Decimal year [yr] of a UTC Julian date: year + elapsed fraction of that calendar year."""
    year = calendar_from_jd_k(jd)[0]
    jd_start = julian_date_k(year, 1, 1.0, 0.0, 0.0, 0.0)
    jd_next = julian_date_k(year + 1, 1, 1.0, 0.0, 0.0, 0.0)
    return year + (jd - jd_start) / (jd_next - jd_start)


@njit(cache=True)
def gmst_rad_k(jd_ut1):
    """Greenwich mean sidereal time [rad] in [0, 2 pi), IAU-1982 (Vallado eq 3-47).

    ``jd_ut1`` is the UT1 Julian date [day]; this project passes UTC (see module docstring).
    """
    d = jd_ut1 - JD_J2000
    t = d / _JULIAN_CENTURY_D
    gmst_s = (
        _GMST_C0_S
        + DAY_S * (d - math.floor(d))
        + ((_GMST_C3_S * t + _GMST_C2_S) * t + _GMST_C1_S) * t
    )
    gmst_s -= DAY_S * math.floor(gmst_s / DAY_S)
    return gmst_s * _RAD_PER_TIME_S


@njit(cache=True)
def gmst_rate_rad_s_k(jd_ut1):
    """d(GMST)/dt [rad/s] of :func:`gmst_rad_k`: 7.2921158553e-5 rad/s at J2000.

    This, not the WGS-84 ``OMEGA_EARTH_RAD_S`` (7.292115e-5, 1.2e-7 lower), is the rate that
    makes velocity transforms the exact time derivative of the position transform.
    """
    t = (jd_ut1 - JD_J2000) / _JULIAN_CENTURY_D
    dgmst_dt = (
        1.0 + ((3.0 * _GMST_C3_S * t + 2.0 * _GMST_C2_S) * t + _GMST_C1_S) / _SECONDS_PER_CENTURY
    )
    return dgmst_dt * _RAD_PER_TIME_S


# --------------------------------------------------------------------------------------
# batch loops (flattened, contiguous float64)
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _julian_date_batch(year, month, day, hour, minute, second, out):
    for k in range(out.shape[0]):
        out[k] = julian_date_k(year[k], month[k], day[k], hour[k], minute[k], second[k])


@njit(cache=True)
def _calendar_from_jd_batch(jd, ints, second):
    for k in range(jd.shape[0]):
        y, mo, d, h, mi, s = calendar_from_jd_k(jd[k])
        ints[k, 0] = y
        ints[k, 1] = mo
        ints[k, 2] = d
        ints[k, 3] = h
        ints[k, 4] = mi
        second[k] = s


@njit(cache=True)
def _decimal_year_batch(jd, out):
    for k in range(jd.shape[0]):
        out[k] = decimal_year_k(jd[k])


@njit(cache=True)
def _gmst_rad_batch(jd, out):
    for k in range(jd.shape[0]):
        out[k] = gmst_rad_k(jd[k])


@njit(cache=True)
def _gmst_rate_rad_s_batch(jd, out):
    for k in range(jd.shape[0]):
        out[k] = gmst_rate_rad_s_k(jd[k])


def _flat(shape: tuple[int, ...], *arrays: ArrayLike) -> list[NDArray[np.float64]]:
    """Broadcast ``arrays`` to ``shape`` and return them as contiguous flat float64."""
    return [
        np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=np.float64), shape)).ravel()
        for a in arrays
    ]


def _scalar_map(loop, jd: ArrayLike) -> float | NDArray[np.float64]:
    """Apply a flat float->float batch loop to an array of any shape."""
    jd_arr = np.asarray(jd, dtype=np.float64)
    (flat,) = _flat(jd_arr.shape, jd_arr)
    out = np.empty(flat.shape[0])
    loop(flat, out)
    return out.reshape(jd_arr.shape)[()]


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------


def julian_date(
    year: ArrayLike,
    month: ArrayLike,
    day: ArrayLike,
    hour: ArrayLike = 0,
    minute: ArrayLike = 0,
    second: ArrayLike = 0.0,
) -> float | NDArray[np.float64]:
    """UTC Julian date [day] of Gregorian calendar dates; inputs broadcast, shape (...).

    E.g. ``julian_date(2000, 1, 1, 12) == 2451545.0`` (J2000.0 written as a UTC date; the
    epoch itself is defined in TT). Leap seconds are not modelled.
    """
    args = (year, month, day, hour, minute, second)
    shape = np.broadcast_shapes(*(np.shape(a) for a in args))
    flat = _flat(shape, *args)
    out = np.empty(flat[0].shape[0])
    _julian_date_batch(*flat, out)
    return out.reshape(shape)[()]


def calendar_from_jd(
    jd_utc: ArrayLike,
) -> tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike, ArrayLike, ArrayLike]:
    """Inverse of :func:`julian_date`: ``(year, month, day, hour, minute, second)``, shape (...).

    The first five are int64 (Python-int-like scalars for scalar input), ``second`` float [s].
    """
    jd_arr = np.asarray(jd_utc, dtype=np.float64)
    (flat,) = _flat(jd_arr.shape, jd_arr)
    ints = np.empty((flat.shape[0], 5), dtype=np.int64)
    sec = np.empty(flat.shape[0])
    _calendar_from_jd_batch(flat, ints, sec)
    fields = [ints[:, i].reshape(jd_arr.shape)[()] for i in range(5)]
    return (*fields, sec.reshape(jd_arr.shape)[()])


def jd_from_datetime(dt: datetime) -> float:
    """UTC Julian date [day] of a ``datetime``: timezone-aware (converted to UTC) or naive UTC."""
    if dt.tzinfo is not None and dt.utcoffset() is not None:
        dt = dt.astimezone(timezone.utc).replace(tzinfo=None)
    return float(
        julian_date(
            dt.year, dt.month, dt.day, dt.hour, dt.minute, dt.second + 1e-6 * dt.microsecond
        )
    )


def decimal_year(jd_utc: ArrayLike) -> float | NDArray[np.float64]:
    """Decimal year [yr], shape (...): 2000-07-02 00:00 UTC -> 2000.5 (366-day year)."""
    return _scalar_map(_decimal_year_batch, jd_utc)


def gmst_rad(jd_ut1: ArrayLike) -> float | NDArray[np.float64]:
    """IAU-1982 Greenwich mean sidereal time [rad] in [0, 2 pi), shape (...) of ``jd_ut1``."""
    return _scalar_map(_gmst_rad_batch, jd_ut1)


def gmst_rate_rad_s(jd_ut1: ArrayLike) -> float | NDArray[np.float64]:
    """Rate of :func:`gmst_rad` [rad/s] (Earth rotation rate w.r.t. the mean equinox)."""
    return _scalar_map(_gmst_rate_rad_s_batch, jd_ut1)
