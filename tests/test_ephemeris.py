"""Tests for cubesat_env.ephemeris against astropy (offline, builtin ERFA ephemeris).

Reference: astropy's ``builtin`` solar-system ephemeris (ERFA epv00 for Sun/Earth, good to
~km; ERFA moon98 / ELP-2000 truncated for the Moon, ~10 arcsec), evaluated on 500 random
UTC dates over 2000-2050 with astropy's own leap-second table (so it also checks our fixed
TT - UTC = 69.184 s).

Choice of Sun reference: the *geometric* vector ``get_body_barycentric('sun') -
get_body_barycentric('earth')`` (ICRS axes = GCRS axes to ~mas, no light time, no
aberration), because the model is geometric. astropy's ``get_body('sun')`` in GCRS is the
*apparent* position: it adds annual aberration (~20.5 arcsec = 0.0057 deg) and light time.
That comparison is also run, with the same 0.02 deg requirement, to show the budget holds for
a user who mixes the two. For the Moon, ``get_body('moon')`` in GCRS is used as asked; its
apparent-vs-geometric difference (<= 0.006 deg) is immaterial against 0.5 deg.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from numba import njit

from cubesat_env import ephemeris as eph
from cubesat_env.constants import AU_M
from cubesat_env.ephemeris import (
    EPHEMERIS_JD_UTC_MAX,
    EPHEMERIS_JD_UTC_MIN,
    moon_position_i,
    moon_position_i_k,
    sun_position_i,
    sun_position_i_k,
)
from cubesat_env.timescale import julian_date

astropy = pytest.importorskip("astropy")
from astropy.utils import iers  # noqa: E402

iers.conf.auto_download = False  # no network: use the tables shipped with astropy-iers-data

import erfa  # noqa: E402
from astropy.coordinates import get_body, get_body_barycentric  # noqa: E402
from astropy.time import Time  # noqa: E402

#: requirement on the Sun direction [deg] (brief); measured max ~0.0063 deg geometric.
SUN_DIR_TOL_DEG = 0.02
#: Sun distance, relative; Standish's EMB semi-major axis/eccentricity fit (measured ~5e-5).
SUN_DIST_REL_TOL = 2e-4
#: requirement on the Moon direction [deg] (brief) ...
MOON_DIR_REQ_DEG = 0.5
#: ... and M&G's stated accuracy of the series, "a few arcminutes" (measured max 0.066 deg on
#: these 500 dates, 0.080 deg on 20,000).
MOON_DIR_TOL_DEG = 0.1
#: M&G: ~500 km in distance (measured max 462 km on these 500 dates, 522 km on 20,000).
MOON_DIST_TOL_M = 1000e3
N_DATES = 500


def _angle_deg(a, b):
    cr = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.degrees(np.arctan2(cr, np.sum(a * b, axis=-1)))


@pytest.fixture(scope="module")
def reference():
    rng = np.random.default_rng(20000101)
    jd = rng.uniform(julian_date(2000, 1, 1), julian_date(2051, 1, 1), N_DATES)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)  # "dubious year" past the table
        t = Time(jd, format="jd", scale="utc")
        earth = get_body_barycentric("earth", t)
        sun_geo = (get_body_barycentric("sun", t) - earth).xyz.to_value("m").T
        sun_app = get_body("sun", t).cartesian.xyz.to_value("m").T
        moon_app = get_body("moon", t).cartesian.xyz.to_value("m").T
    return {"jd": jd, "sun_geo": sun_geo, "sun_app": sun_app, "moon_app": moon_app}


def test_sun_vs_astropy_geometric(reference):
    sun = sun_position_i(reference["jd"])
    err_deg = _angle_deg(sun, reference["sun_geo"])
    rel = np.linalg.norm(sun, axis=-1) / np.linalg.norm(reference["sun_geo"], axis=-1) - 1.0
    print(f"sun geometric: max dir err {err_deg.max():.5f} deg, max dist err {abs(rel).max():.2e}")
    assert err_deg.max() < SUN_DIR_TOL_DEG
    assert np.abs(rel).max() < SUN_DIST_REL_TOL


def test_sun_vs_astropy_apparent_gcrs(reference):
    # Includes ~0.0057 deg of annual aberration that the geometric model does not have.
    sun = sun_position_i(reference["jd"])
    err_deg = _angle_deg(sun, reference["sun_app"])
    aberr_deg = _angle_deg(reference["sun_geo"], reference["sun_app"])
    print(f"sun apparent: max dir err {err_deg.max():.5f} deg (aberration {aberr_deg.max():.5f})")
    assert 0.0050 < aberr_deg.max() < 0.0065  # ~20.5 arcsec: the reference really is apparent
    assert err_deg.max() < SUN_DIR_TOL_DEG


@njit
def _sun_without_emb_correction(jd_utc, out):
    for n in range(jd_utc.shape[0]):
        tmp = np.empty(3)
        eph._sun_ecliptic_k(eph._centuries_tt_k(jd_utc[n]), False, tmp)
        eph._ecliptic_to_equator_k(tmp[0], tmp[1], tmp[2], out[n])


def test_emb_to_earth_correction(reference):
    """The r_moon / 82.3 offset moves the Sun <= 4,900 km / 0.983 AU = 0.0019 deg and helps."""
    jd = reference["jd"]
    sun = sun_position_i(jd)
    sun_emb = np.empty_like(sun)
    _sun_without_emb_correction(jd, sun_emb)
    shift_deg = _angle_deg(sun, sun_emb)
    bound_deg = math.degrees(406.7e6 / (1.0 + eph.EARTH_MOON_MASS_RATIO) / (0.983 * AU_M))
    assert 0.8 * bound_deg < shift_deg.max() <= bound_deg
    rms = [np.sqrt(np.mean(_angle_deg(s, reference["sun_geo"]) ** 2)) for s in (sun, sun_emb)]
    print(f"sun rms dir err with / without EMB correction: {rms[0]:.5f} / {rms[1]:.5f} deg")
    assert rms[0] < rms[1]


def test_moon_vs_astropy_gcrs(reference):
    moon = moon_position_i(reference["jd"])
    err_deg = _angle_deg(moon, reference["moon_app"])
    dist_err_m = np.linalg.norm(moon, axis=-1) - np.linalg.norm(reference["moon_app"], axis=-1)
    dist_km = np.abs(dist_err_m).max() / 1e3
    print(f"moon: max dir err {err_deg.max():.4f} deg, max dist err {dist_km:.0f} km")
    assert err_deg.max() < MOON_DIR_REQ_DEG
    assert err_deg.max() < MOON_DIR_TOL_DEG
    assert np.abs(dist_err_m).max() < MOON_DIST_TOL_M


def test_moon_precession_to_j2000_matters(reference):
    """Without the -1.3972 deg/cy term the 2040-2050 error would be ~0.6 deg: it is applied."""
    jd = reference["jd"]
    late = jd > julian_date(2040, 1, 1)
    err_deg = _angle_deg(moon_position_i(jd[late]), reference["moon_app"][late])
    assert late.sum() > 50
    assert np.mean(err_deg) < 0.05


@njit
def _batch_from_kernels(jd_utc, sun_out, moon_out):
    for n in range(jd_utc.shape[0]):
        sun_position_i_k(jd_utc[n], sun_out[n])
        moon_position_i_k(jd_utc[n], moon_out[n])


def test_kernels_callable_from_njit_and_match_public():
    jd = np.linspace(julian_date(2024, 1, 1), julian_date(2024, 2, 1), 7)
    sun = np.empty((7, 3))
    moon = np.empty((7, 3))
    _batch_from_kernels(jd, sun, moon)
    np.testing.assert_array_equal(sun, sun_position_i(jd))
    np.testing.assert_array_equal(moon, moon_position_i(jd))


def test_shapes_and_broadcasting():
    jd = julian_date(2025, 6, 1) + np.arange(6.0).reshape(2, 3)
    for fn in (sun_position_i, moon_position_i):
        out = fn(jd)
        assert out.shape == (2, 3, 3)
        np.testing.assert_array_equal(out[1, 2], fn(jd[1, 2]))
        assert fn(float(jd[0, 0])).shape == (3,)
        assert fn(np.empty(0)).shape == (0, 3)


def test_magnitudes_are_physical():
    jd = np.linspace(julian_date(2020, 1, 1), julian_date(2021, 1, 1), 50)
    r_sun = np.linalg.norm(sun_position_i(jd), axis=-1)
    r_moon = np.linalg.norm(moon_position_i(jd), axis=-1)
    # perihelion / aphelion 0.9833 / 1.0167 AU; lunar perigee / apogee 356,400 / 406,700 km
    assert 0.9830 * AU_M < r_sun.min() and r_sun.max() < 1.0170 * AU_M
    assert 355e6 < r_moon.min() and r_moon.max() < 408e6


@pytest.mark.parametrize("fn", [sun_position_i, moon_position_i])
def test_invalid_dates_raise(fn):
    with pytest.raises(ValueError, match="finite"):
        fn([julian_date(2020, 1, 1), np.nan])
    with pytest.raises(ValueError, match="1800"):
        fn(EPHEMERIS_JD_UTC_MAX)
    with pytest.raises(ValueError, match="1800"):
        fn(EPHEMERIS_JD_UTC_MIN - 1.0)
    fn(EPHEMERIS_JD_UTC_MIN)  # inclusive lower bound


def test_validity_window_constants():
    assert EPHEMERIS_JD_UTC_MIN == julian_date(1800, 1, 1)
    assert EPHEMERIS_JD_UTC_MAX == julian_date(2051, 1, 1)
