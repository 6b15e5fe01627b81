"""Tests for cubesat_env.timescale: Julian dates, calendar inversion, decimal year, GMST.

Tolerances are physical: float64 resolves a present-day JD to 2**-31 day (40 us), so JD
comparisons allow 1 ulp (5e-10 day) and clock readings 50 us.
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
from numba import njit

from cubesat_env.timescale import (
    calendar_from_jd,
    calendar_from_jd_k,
    decimal_year,
    decimal_year_k,
    gmst_rad,
    gmst_rad_k,
    gmst_rate_rad_s,
    gmst_rate_rad_s_k,
    jd_from_datetime,
    julian_date,
    julian_date_k,
)

JD_ULP_DAY = 2.0**-31  # float64 spacing of JDs in [2**21, 2**22) days
JD_TOL_DAY = 5e-10  # 43 us: one ulp of a present-day JD
CLOCK_TOL_S = 5e-5  # seconds read back from a float64 JD
EPS = np.finfo(float).eps
# Python's proleptic Gregorian ordinal (0001-01-01 = 1) to JD at 00:00.
ORDINAL_TO_JD = 1721424.5


def test_jd_j2000_epoch():
    # J2000.0 = 2000-01-01 12:00 -> 2451545.0 exactly (epoch defined in TT; here as UTC).
    assert julian_date(2000, 1, 1, 12, 0, 0.0) == 2451545.0


def test_jd_2019_midnight():
    # 2019-01-01 00:00 UTC is JD 2458484.5. Montalvo's "2,458,485" is the JD of that day's
    # noon (Julian days start at noon).
    assert julian_date(2019, 1, 1) == 2458484.5
    assert julian_date(2019, 1, 1, 12) == 2458485.0


def test_jd_meeus_example_7a():
    # Meeus, Astronomical Algorithms, ex 7.a: Sputnik launch, 1957 Oct 4.81 -> 2436116.31.
    assert julian_date(1957, 10, 4.81) == pytest.approx(2436116.31, abs=JD_TOL_DAY)


def test_jd_matches_python_ordinals_1900_2100():
    # Independent reference: datetime's proleptic Gregorian day count. 20000 random instants.
    rng = np.random.default_rng(1)
    t0 = datetime(1900, 1, 1)
    span_s = (datetime(2100, 12, 31, 23, 59, 59) - t0).total_seconds()
    secs = rng.uniform(0.0, span_s, 20000)
    dts = [t0 + timedelta(seconds=float(s)) for s in secs]
    fields = np.array([[d.year, d.month, d.day, d.hour, d.minute] for d in dts], dtype=float)
    sec = np.array([d.second + 1e-6 * d.microsecond for d in dts])
    jd = julian_date(*fields.T, sec)
    ref = np.array(
        [
            d.toordinal() + ORDINAL_TO_JD + (d.hour * 3600 + d.minute * 60 + s) / 86400.0
            for d, s in zip(dts, sec, strict=True)
        ]
    )
    assert np.max(np.abs(jd - ref)) <= JD_TOL_DAY


def test_jd_broadcasts():
    jd = julian_date(np.array([[2000], [2001]]), 1, np.array([1, 2, 3]))
    assert jd.shape == (2, 3)
    assert jd[1, 2] - jd[0, 0] == 366.0 + 2.0  # 2000 is a leap year
    assert isinstance(julian_date(2000, 1, 1), float)


def test_calendar_known_dates():
    assert calendar_from_jd(2451545.0) == (2000, 1, 1, 12, 0, 0.0)
    assert calendar_from_jd(2458484.5) == (2019, 1, 1, 0, 0, 0.0)
    y, mo, d, h, mi, s = calendar_from_jd(julian_date(2024, 2, 29, 23, 59, 59.5))
    assert (y, mo, d, h, mi) == (2024, 2, 29, 23, 59)
    assert s == pytest.approx(59.5, abs=CLOCK_TOL_S)


def test_calendar_round_trip():
    # 20000 random JDs over 1900-2100 -> calendar -> JD, within one JD ulp (40 us).
    rng = np.random.default_rng(2)
    jd = rng.uniform(julian_date(1900, 1, 1), julian_date(2101, 1, 1), 20000)
    fields = calendar_from_jd(jd)
    y, mo, d, h, mi, s = fields
    assert np.all((mo >= 1) & (mo <= 12) & (d >= 1) & (d <= 31))
    assert np.all((h >= 0) & (h < 24) & (mi >= 0) & (mi < 60) & (s >= 0.0) & (s < 60.0))
    back = julian_date(*fields)
    assert np.max(np.abs(back - jd)) <= JD_TOL_DAY


def test_jd_from_datetime_timezones():
    naive = datetime(2025, 3, 14, 15, 9, 26, 535897)
    aware_utc = naive.replace(tzinfo=timezone.utc)
    aware_ist = aware_utc.astimezone(timezone(timedelta(hours=5, minutes=30)))
    ref = julian_date(2025, 3, 14, 15, 9, 26.535897)
    assert jd_from_datetime(naive) == ref
    assert jd_from_datetime(aware_utc) == ref
    assert jd_from_datetime(aware_ist) == ref
    assert jd_from_datetime(datetime(2000, 1, 1, 12)) == 2451545.0


def test_decimal_year():
    assert decimal_year(julian_date(2019, 1, 1)) == 2019.0
    assert decimal_year(julian_date(2000, 7, 2)) == pytest.approx(2000.5, abs=4 * EPS * 2000.5)
    assert decimal_year(julian_date(2019, 12, 31, 12)) == pytest.approx(2019 + 364.5 / 365)
    dy = decimal_year(np.array([julian_date(2020, 1, 1), julian_date(2021, 1, 1) - 1e-6]))
    assert dy.shape == (2,)
    assert dy[0] == 2020.0 and 2020.999 < dy[1] < 2021.0


def test_gmst_vallado_example_3_5():
    # Vallado, Fundamentals of Astrodynamics, ex 3-5: 1992-08-20 12:14 UT1 -> 152.578788 deg.
    jd = julian_date(1992, 8, 20, 12, 14)
    assert jd == pytest.approx(2448855.009722, abs=1e-6)
    assert math.degrees(gmst_rad(jd)) == pytest.approx(152.578788, abs=1e-6)


def test_gmst_at_j2000_epoch():
    # Eq 3-47 at T = 0: 67310.54841 s = 280.46061837 deg.
    assert math.degrees(gmst_rad(2451545.0)) == pytest.approx(280.46061837, abs=1e-8)


def test_gmst_range_and_rate():
    rng = np.random.default_rng(3)
    jd = rng.uniform(julian_date(1950, 1, 1), julian_date(2100, 1, 1), 5000)
    g = gmst_rad(jd)
    assert np.all((g >= 0.0) & (g < 2.0 * np.pi))
    # Rate against a central difference on an exactly representable grid (step 2**-10 day).
    jd0 = np.round(jd / JD_ULP_DAY) * JD_ULP_DAY
    h_d = 2.0**-10
    dg = np.mod(gmst_rad(jd0 + h_d) - gmst_rad(jd0 - h_d) + np.pi, 2 * np.pi) - np.pi
    rate_fd = dg / (2 * h_d * 86400.0)
    rate = gmst_rate_rad_s(jd0)
    # rounding of the <= 8.6e6 s T-term (EPS of it, in rad) over the 168.75 s baseline:
    # 64 EPS gives 5e-14 rad/s (7e-10 relative)
    t_term_rad = 8.6e6 * 2 * np.pi / 86400.0
    assert np.max(np.abs(rate_fd - rate)) < 64 * EPS * t_term_rad / (2 * h_d * 86400.0)
    assert gmst_rate_rad_s(2451545.0) == pytest.approx(7.2921158553e-5, rel=1e-10)


def test_gmst_against_erfa():
    # ERFA's eraGmst82 (IAU-1982) where pyerfa is available (astropy dependency).
    erfa = pytest.importorskip("erfa")
    rng = np.random.default_rng(4)
    jd = rng.uniform(julian_date(1950, 1, 1), julian_date(2050, 1, 1), 2000)
    ref = erfa.gmst82(jd, np.zeros_like(jd))
    diff = np.mod(gmst_rad(jd) - ref + np.pi, 2 * np.pi) - np.pi
    # Both get the same float64 JD, so only arithmetic rounding differs: 1e-12 rad
    # (6 um at 7000 km; measured 1e-13 rad with pyerfa 2.0).
    assert np.max(np.abs(diff)) < 1e-12


def test_kernels_callable_from_njit():
    @njit
    def use_all(jd):
        y, mo, d, h, mi, s = calendar_from_jd_k(jd)
        jd_back = julian_date_k(y, mo, d, h, mi, s)
        return jd_back, decimal_year_k(jd), gmst_rad_k(jd), gmst_rate_rad_s_k(jd)

    jd = 2460676.75
    jd_back, dy, g, w = use_all(jd)
    assert abs(jd_back - jd) <= JD_TOL_DAY
    assert dy == decimal_year(jd)
    assert g == gmst_rad(jd)
    assert w == gmst_rate_rad_s(jd)
