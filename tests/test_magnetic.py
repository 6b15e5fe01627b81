"""Tests for cubesat_env.magnetic (IGRF-14 and the tilted dipole). Tolerances stated per test."""

from __future__ import annotations

import datetime as dtm
import math
import pathlib
import warnings

import numpy as np
import pytest
from numba import njit

from cubesat_env import magnetic as M
from cubesat_env.constants import WGS84_A_M
from cubesat_env.frames import (
    cartesian_from_spherical,
    dcm_ned_e,
    ecef_to_eci,
    ecef_to_geodetic,
    eci_to_ecef,
    spherical_from_cartesian,
)
from cubesat_env.timescale import decimal_year, jd_from_datetime, julian_date

ppigrf = pytest.importorskip("ppigrf")

NT = 1e-9  # tesla per nanotesla
EPS = np.finfo(float).eps
SHC_FILE = pathlib.Path(ppigrf.__file__).parent / "IGRF14.shc"


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def _ppigrf_decimal_year(d: dtm.datetime) -> float:
    """The decimal year at which our linear-in-year interpolation uses ppigrf's coefficients.

    ppigrf interpolates linearly in elapsed time between 1 January of consecutive epochs.
    """
    e0 = 1900 + 5 * ((d.year - 1900) // 5)
    t0 = dtm.datetime(e0, 1, 1)
    t1 = dtm.datetime(e0 + 5, 1, 1)
    return e0 + 5.0 * (d - t0).total_seconds() / (t1 - t0).total_seconds()


def _ppigrf_ned_nt(lat_deg, lon_deg, alt_km, dates) -> np.ndarray:
    """ppigrf at point k on date k (one call: the (dates x points) result's diagonal), (N, 3)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        be, bn, bu = ppigrf.igrf(lon_deg, lat_deg, alt_km, list(dates))
    idx = np.arange(len(dates))
    return np.stack([bn[idx, idx], be[idx, idx], -bu[idx, idx]], axis=-1)


def _geocentric_to_ecef(b_sph: np.ndarray, colat: np.ndarray, lon: np.ndarray) -> np.ndarray:
    """[B_r, B_theta, B_phi] -> ECEF via the geocentric NED frame (independent of the kernel)."""
    b_ned = np.stack([-b_sph[..., 1], b_sph[..., 2], -b_sph[..., 0]], axis=-1)
    return np.einsum("...ji,...j->...i", dcm_ned_e(np.pi / 2 - colat, lon), b_ned)


# --------------------------------------------------------------------------------------
# coefficients
# --------------------------------------------------------------------------------------


def test_coefficients_match_the_published_shc_table():
    """Our data file + loader reproduce ppigrf's IGRF14.shc (incl. its 2030 SV column) exactly."""
    rows = [ln.split() for ln in SHC_FILE.read_text().splitlines() if not ln.startswith("#")]
    epochs = np.array([float(e) for e in rows[1]])
    g_ref = np.zeros((epochs.size, 14, 14))
    h_ref = np.zeros((epochs.size, 14, 14))
    for r in rows[2:]:
        n, m = int(r[0]), int(r[1])
        (g_ref if m >= 0 else h_ref)[:, n, abs(m)] = [float(v) for v in r[2:]]
    g, h, eps = M.IGRF14.g_t, M.IGRF14.h_t, M.IGRF14.epochs_yr
    assert g.shape == h.shape == (27, 14, 14) and M.IGRF14.nmax == 13
    np.testing.assert_array_equal(eps, epochs)
    np.testing.assert_array_equal(eps, np.arange(1900.0, 2030.1, 5.0))
    # 1e-9 nT: decimal -> float64 rounding only (values carry <= 2 decimals)
    assert np.max(np.abs(g / NT - g_ref)) < 1e-9
    assert np.max(np.abs(h / NT - h_ref)) < 1e-9
    assert np.all(g[:, 0, 0] == 0.0) and np.all(h[:, :, 0] == 0.0)
    # published headline values: g10(2025) = -29350.0 nT, SV(g10) = +12.6 nT/yr, h11 SV -21.5
    assert g[25, 1, 0] / NT == pytest.approx(-29350.0, abs=1e-9)
    assert (g[26, 1, 0] - g[25, 1, 0]) / NT / 5.0 == pytest.approx(12.6, abs=1e-9)
    assert (h[26, 1, 1] - h[25, 1, 1]) / NT / 5.0 == pytest.approx(-21.5, abs=1e-9)


def test_loader_rejects_malformed_tables(tmp_path):
    good = (pathlib.Path(M.__file__).parent / "data" / "igrf14_coeffs.txt").read_text()
    bad = tmp_path / "bad.txt"
    bad.write_text(good.replace("\ng    1  0", "\ng    1  0 1.0", 1))
    with pytest.raises(ValueError, match="values"):
        M.load_igrf_coeffs(bad)
    bad.write_text("\n".join(ln for ln in good.splitlines() if not ln.startswith("h   13 13")))
    with pytest.raises(ValueError, match="coefficients, expected"):
        M.load_igrf_coeffs(bad)


# --------------------------------------------------------------------------------------
# against ppigrf (independent pure-numpy implementation of the same published model)
# --------------------------------------------------------------------------------------

# Agreement limit: ppigrf's own approximations (geocentric -> geodetic rotation by sin(psi)
# instead of psi: <= 2e-4 nT; Olsen's latitude series) and float rounding; the requirement
# is 1 nT, this is 100 times tighter.
PPIGRF_TOL_NT = 0.01


def test_igrf_ned_matches_ppigrf_at_1000_random_points():
    rng = _rng(20250101)
    n = 1000
    lat = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0, n)))  # uniform over the sphere
    lon = rng.uniform(-180.0, 180.0, n)
    alt_km = rng.uniform(200.0, 1200.0, n)
    t0 = dtm.datetime(2015, 1, 1)
    span_s = (dtm.datetime(2030, 1, 1) - t0).total_seconds()
    dates = [t0 + dtm.timedelta(seconds=float(s)) for s in rng.uniform(0.0, span_s, n)]
    dy = np.array([_ppigrf_decimal_year(d) for d in dates])
    ref = _ppigrf_ned_nt(lat, lon, alt_km, dates)
    ours = M.igrf_ned(lat, lon, alt_km * 1e3, dy) / NT
    err = np.linalg.norm(ours - ref, axis=-1)
    print(f"max |B - B_ppigrf| over 1000 points = {err.max():.2e} nT")
    assert err.max() < PPIGRF_TOL_NT
    # a third of the dates fall in 2025-2030 (secular-variation extrapolation)
    assert np.sum(dy >= 2025.0) > 250


def test_igrf_by_date_differs_from_ppigrf_only_by_the_time_convention():
    """Each side given the same date: this model's decimal year (calendar-year fraction) and
    ppigrf's elapsed-time interpolation are up to 0.6 day apart, so the fields differ by the
    secular variation over that interval (measured max 0.18 nT at these 1,000 points, 0.29 nT
    on 3,000), plus the same-instant agreement above."""
    rng = _rng(20250101)
    n = 1000
    lat = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0, n)))
    lon = rng.uniform(-180.0, 180.0, n)
    alt_km = rng.uniform(200.0, 1200.0, n)
    t0 = dtm.datetime(2015, 1, 1)
    span_s = (dtm.datetime(2030, 1, 1) - t0).total_seconds()
    dates = [t0 + dtm.timedelta(seconds=float(s)) for s in rng.uniform(0.0, span_s, n)]
    ref = _ppigrf_ned_nt(lat, lon, alt_km, dates)
    dy = decimal_year(np.array([jd_from_datetime(d) for d in dates]))
    dy_pp = np.array([_ppigrf_decimal_year(d) for d in dates])
    assert np.abs(dy - dy_pp).max() * 365.25 < 0.61
    ours = M.igrf_ned(lat, lon, alt_km * 1e3, dy) / NT
    ddy = np.where(dy == dy_pp, 1.0, dy_pp - dy)[:, None]
    sv = (M.igrf_ned(lat, lon, alt_km * 1e3, dy_pp) / NT - ours) / ddy  # [nT / yr]
    bound = np.linalg.norm(sv, axis=-1) * np.abs(dy - dy_pp) + PPIGRF_TOL_NT
    err = np.linalg.norm(ours - ref, axis=-1)
    print(f"max |B(own date) - B_ppigrf(date)| = {err.max():.3f} nT")
    assert np.all(err < bound)
    assert 0.05 < err.max() < 0.5  # the convention's effect is real, and below the 1 nT budget


def test_igrf_ned_at_poles_and_equator_matches_ppigrf():
    rng = _rng(7)
    lon = np.array([-180.0, -95.0, 0.0, 30.0, 123.4, 179.0])
    alt_km = rng.uniform(200.0, 1200.0, lon.size)
    dates = [dtm.datetime(2016 + 2 * k, 3 + k, 1 + 3 * k) for k in range(lon.size)]
    dy = np.array([_ppigrf_decimal_year(d) for d in dates])
    # ppigrf divides by sin(colat) (nan at the pole): evaluate it 1e-9 deg off the pole,
    # 1.2e-4 m away, where the field and the NED frame differ from the pole's by < 1e-5 nT.
    for lat_ours, lat_ref in ((90.0, 90.0 - 1e-9), (-90.0, -90.0 + 1e-9), (0.0, 0.0)):
        ref = _ppigrf_ned_nt(np.full(lon.size, lat_ref), lon, alt_km, dates)
        ours = M.igrf_ned(lat_ours, lon, alt_km * 1e3, dy) / NT
        assert np.all(np.isfinite(ours))
        assert np.max(np.linalg.norm(ours - ref, axis=-1)) < PPIGRF_TOL_NT, lat_ours


def test_igrf_geocentric_matches_ppigrf_gc():
    rng = _rng(3)
    n = 200
    r_km = rng.uniform(6500.0, 8000.0, n)
    colat = np.degrees(np.arccos(rng.uniform(-1.0, 1.0, n)))
    lon = rng.uniform(0.0, 360.0, n)
    dates = [dtm.datetime(1900 + int(y), 1 + int(y) % 12, 1) for y in rng.uniform(0, 129, n)]
    dy = np.array([_ppigrf_decimal_year(d) for d in dates])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        br, bt, bp = ppigrf.igrf_gc(r_km, colat, lon, dates)
    idx = np.arange(n)
    ref = np.stack([br[idx, idx], bt[idx, idx], bp[idx, idx]], axis=-1)
    ours = M.igrf_geocentric(r_km * 1e3, np.radians(colat), np.radians(lon), dy) / NT
    # same coordinates, same coefficients, no frame conversion: float rounding only
    assert np.max(np.linalg.norm(ours - ref, axis=-1)) < 1e-6


def test_degree_16_model_beyond_the_tabulated_recursion_matches_ppigrf(tmp_path):
    """Loader + synthesis for a synthetic degree-16 model (above the tables for n <= 13)."""
    rng = _rng(23)
    nmax = 16
    keys = [(n, m) for n in range(1, nmax + 1) for m in range(-n, n + 1)]
    keys.sort(key=lambda nm: (nm[0], abs(nm[1]), nm[1] < 0))
    vals = {key: np.round(rng.normal(0.0, 2000.0 / key[0] ** 2, 2), 1) for key in keys}
    sv = {key: np.round(rng.normal(0.0, 5.0), 1) for key in keys}
    ours = ["g/h n m 2000.0 2005.0 2005-10"]
    shc = [f"1 {nmax} 3 1 0", "2000.0 2005.0 2010.0"]
    for (n, m), v in vals.items():
        ours.append(f"{'h' if m < 0 else 'g'} {n} {abs(m)} {v[0]} {v[1]} {sv[n, m]}")
        shc.append(f"{n} {m} {v[0]} {v[1]} {v[1] + 5.0 * sv[n, m]:.1f}")
    (tmp_path / "ours.txt").write_text("\n".join(ours) + "\n")
    (tmp_path / "model.shc").write_text("\n".join(shc) + "\n")
    model = M.MagModel(*M.load_igrf_coeffs(tmp_path / "ours.txt"), nmax)
    assert model.g_t.shape == (3, nmax + 1, nmax + 1)
    n = 50
    r_km = rng.uniform(6400.0, 7500.0, n)
    colat = np.degrees(np.arccos(rng.uniform(-1.0, 1.0, n)))
    lon = rng.uniform(0.0, 360.0, n)
    dates = [dtm.datetime(2001 + k % 9, 1 + k % 12, 1) for k in range(n)]
    dy = np.array([_ppigrf_decimal_year(d) for d in dates])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        br, bt, bp = ppigrf.igrf_gc(
            r_km, colat, lon, dates, coeff_fn=str(tmp_path / "model.shc"), max_degree=nmax
        )
    idx = np.arange(n)
    ref = np.stack([br[idx, idx], bt[idx, idx], bp[idx, idx]], axis=-1)
    b = M.igrf_geocentric(r_km * 1e3, np.radians(colat), np.radians(lon), dy, coeffs=model) / NT
    rel = np.linalg.norm(b - ref, axis=-1) / np.linalg.norm(ref, axis=-1)
    assert rel.max() < 1e-10  # float rounding


# NOAA/NCEI Magnetic Field Calculator (IGRF-14), as tabulated in fatiando/harmonica
# harmonica/tests/test_igrf.py: (lon_deg, lat_deg, height_m), date, (B_north, B_east, B_down) nT.
NOAA_IGRF14 = [
    ((-43.7, -23.5, 700.0), (1900, 1, 1), (24528.6, -3007.6, -6412.6)),
    ((-43.7, -23.5, 700.0), (2000, 1, 1), (17920.6, -6805.0, -13345.2)),
    ((-43.7, -23.5, 700.0), (2024, 1, 1), (15700.2, -6573.2, -15568.5)),
    ((106.9, 47.9, 1300.0), (1954, 6, 1), (22972.4, -1276.8, 54656.6)),
    ((106.9, 47.9, 1300.0), (2020, 5, 31), (21677.4, -1940.8, 55078.8)),
    ((106.9, 47.9, 1300.0), (2026, 6, 1), (21568.1, -2104.8, 55327.5)),
    ((38.7, 9.0, 2355.0), (2021, 2, 1), (35605.6, 1421.6, 1788.7)),
    ((38.7, 9.0, 2355.0), (2026, 8, 2), (35675.0, 1368.9, 2067.7)),
]


@pytest.mark.parametrize(("where", "ymd", "ref_nt"), NOAA_IGRF14)
def test_igrf_ned_matches_noaa_calculator(where, ymd, ref_nt):
    lon, lat, height_m = where
    dy = decimal_year(julian_date(*ymd))
    b = M.igrf_ned(lat, lon, height_m, dy) / NT
    # 0.05 nT rounding of the published values + the calculator's day-of-year convention
    # (<= 1 day of secular variation, ~0.1 nT at these sites)
    np.testing.assert_allclose(b, ref_nt, rtol=0, atol=0.2)


# --------------------------------------------------------------------------------------
# internal consistency
# --------------------------------------------------------------------------------------


def _random_leo_eci(rng, n):
    r = rng.uniform(6578e3, 7578e3, n)
    u = rng.normal(size=(n, 3))
    jd = rng.uniform(julian_date(2015, 1, 1), julian_date(2029, 12, 31), n)
    return u / np.linalg.norm(u, axis=1, keepdims=True) * r[:, None], jd


def test_mag_field_i_agrees_with_igrf_ned_at_the_geodetic_point():
    """ECI chain (geocentric throughout) vs the geodetic path: same vector, different routes."""
    rng = _rng(11)
    r_i, jd = _random_leo_eci(rng, 500)
    r_i[:2] = [[0.0, 0.0, 7.0e6], [0.0, 0.0, -6.9e6]]  # on the polar axis
    b_i = M.mag_field_i(r_i, jd)
    lat, lon, alt = ecef_to_geodetic(eci_to_ecef(r_i, jd))
    b_ned = M.igrf_ned(np.degrees(lat), np.degrees(lon), alt, decimal_year(jd))
    b_ned_from_i = np.einsum("nij,nj->ni", dcm_ned_e(lat, lon), eci_to_ecef(b_i, jd))
    # float64 rounding of ~50000 nT plus a 1e-9 m geodetic round trip: 1e-6 nT
    assert np.max(np.abs(b_ned_from_i - b_ned)) / NT < 1e-6
    mag_rel = np.abs(np.linalg.norm(b_i, axis=1) / np.linalg.norm(b_ned, axis=1) - 1.0)
    assert mag_rel.max() < 1e-12


def test_field_is_minus_gradient_of_potential():
    """B_e (kernel) = -grad V by central differences in ECEF, incl. points on the polar axis."""
    rng = _rng(5)
    n = 60
    colat = np.arccos(rng.uniform(-1.0, 1.0, n))
    colat[:3] = [0.0, np.pi, 1e-7]
    lon = rng.uniform(-np.pi, np.pi, n)
    rho = rng.uniform(6500e3, 8000e3, n)
    dy = rng.uniform(1900.0, 2030.0, n)
    r_e = cartesian_from_spherical(rho, colat, lon)
    rr, cc, ll = spherical_from_cartesian(r_e)
    b_e = _geocentric_to_ecef(M.igrf_geocentric(rr, cc, ll, dy), cc, ll)
    step = 10.0  # m: truncation ~ step^2 |d3V| < 1e-9 nT, rounding eps V / step ~ 1e-5 nT
    grad = np.empty((n, 3))
    for j in range(3):
        dr = np.zeros(3)
        dr[j] = step
        vp = M.igrf_potential(*spherical_from_cartesian(r_e + dr), dy)
        vm = M.igrf_potential(*spherical_from_cartesian(r_e - dr), dy)
        grad[:, j] = (vp - vm) / (2.0 * step)
    err = np.linalg.norm(b_e + grad, axis=1) / NT
    assert err.max() < 1e-3


def test_eci_field_is_divergence_and_curl_free():
    """Jacobian of B_i(r_i) by central differences: trace (div) and antisymmetric part (curl)."""
    rng = _rng(9)
    r_i, jd = _random_leo_eci(rng, 40)
    r_i[0] = [0.0, 0.0, 6.9e6]
    step = 100.0  # m
    jac = np.empty((r_i.shape[0], 3, 3))
    for j in range(3):
        dr = np.zeros(3)
        dr[j] = step
        jac[:, :, j] = (M.mag_field_i(r_i + dr, jd) - M.mag_field_i(r_i - dr, jd)) / (2 * step)
    scale = np.linalg.norm(jac, axis=(1, 2))  # ~ 3 |B| / r ~ 2e-11 T/m
    div = np.trace(jac, axis1=1, axis2=2)
    curl = jac - np.swapaxes(jac, 1, 2)
    # truncation (step/r)^2 ~ 2e-10 relative; rounding eps |B| / step / scale ~ 1e-11
    assert np.max(np.abs(div) / scale) < 1e-8
    assert np.max(np.linalg.norm(curl, axis=(1, 2)) / scale) < 1e-8


def test_pole_field_is_single_valued_in_ecef():
    """At the exact pole every longitude names the same point: B_e must not depend on it."""
    lon = np.linspace(-180.0, 180.0, 13)
    for lat in (90.0, -90.0):
        b_ned = M.igrf_ned(lat, lon, 500e3, 2025.3)
        b_e = np.einsum("nji,nj->ni", dcm_ned_e(np.radians(lat), np.radians(lon)), b_ned)
        assert np.max(np.abs(b_e - b_e[0])) / NT < 1e-8
        assert np.linalg.norm(b_ned[0]) / NT > 40000.0


def test_eci_field_on_the_polar_axis_is_continuous():
    """mag_field_i exactly on the ECEF polar axis (where the geometry takes longitude 0, as
    atan2(0, 0) would) equals the field 1 mm off the axis within 1e-3 nT, whichever side."""
    jd = julian_date(2025, 6, 1, 0, 0, 0.0)
    for z in (7.0e6, -7.0e6):
        on_axis = M.mag_field_i(np.array([0.0, 0.0, z]), jd)
        for dx, dy in ((1e-3, 0.0), (0.0, 1e-3), (-1e-3, 0.0)):
            near = M.mag_field_i(np.array([dx, dy, z]), jd)
            assert np.max(np.abs(on_axis - near)) / NT < 1e-3
        assert np.linalg.norm(on_axis) / NT > 30000.0


def test_time_interpolation_is_linear_and_continuous():
    pts = (6.9e6, 1.1, 0.3)
    b = {y: M.igrf_geocentric(*pts, y) for y in (2017.5, 2020.0, 2022.5, 2025.0, 2027.5, 2030.0)}
    # midpoint of a segment = mean of its ends (linear in year within an epoch pair);
    # 1e-18 T = 1e-9 nT: rounding
    np.testing.assert_allclose(b[2022.5], 0.5 * (b[2020.0] + b[2025.0]), rtol=0, atol=1e-18)
    np.testing.assert_allclose(b[2027.5], 0.5 * (b[2025.0] + b[2030.0]), rtol=0, atol=1e-18)
    # continuity across an epoch
    eps = 1e-9
    lo, hi = M.igrf_geocentric(*pts, 2025.0 - eps), M.igrf_geocentric(*pts, 2025.0 + eps)
    assert np.max(np.abs(hi - lo)) / NT < 1e-5
    # secular variation really is applied after 2025 (|dB| over 5 yr ~ hundreds of nT)
    assert np.linalg.norm(b[2030.0] - b[2025.0]) / NT > 10.0


# --------------------------------------------------------------------------------------
# tilted dipole
# --------------------------------------------------------------------------------------


def test_dipole_equals_igrf_truncated_at_degree_1():
    rng = _rng(13)
    r_i, jd = _random_leo_eci(rng, 500)
    r_i[0] = [0.0, 0.0, 7.0e6]
    b_dip = M.mag_field_i(r_i, jd, model="dipole")
    b_n1 = M.mag_field_i(r_i, jd, model="igrf", nmax=1)
    rel = np.linalg.norm(b_dip - b_n1, axis=1) / np.linalg.norm(b_n1, axis=1)
    # the same three Gauss terms by two formulas, ~20 roundings each: k EPS (measured 9 EPS)
    assert rel.max() < 64 * EPS


def test_dipole_error_versus_full_igrf_at_500_km():
    """Dipole vs degree 13 on the sphere r = a_WGS84 + 500 km at 2025.0."""
    rng = _rng(17)
    n = 5000
    r_e = cartesian_from_spherical(
        WGS84_A_M + 500e3, np.arccos(rng.uniform(-1.0, 1.0, n)), rng.uniform(-np.pi, np.pi, n)
    )
    jd = julian_date(2025, 1, 1)
    r_i = ecef_to_eci(r_e, jd)
    err = np.linalg.norm(M.mag_field_i(r_i, jd, "dipole") - M.mag_field_i(r_i, jd), axis=1) / NT
    rms = np.sqrt(np.mean(err**2))
    print(f"dipole - IGRF at 500 km, 2025.0: rms {rms:.0f} nT, max {err.max():.0f} nT")
    # measured: rms ~8300 nT, max ~17000 nT (the non-dipole field is ~20 % of |B| at LEO)
    assert 5000.0 < rms < 12000.0
    assert 12000.0 < err.max() < 25000.0


def test_dipole_moment_2025():
    """m = (g11, h11, g10) of the 2025.0 model (ECEF x, y, z)."""
    m = M.dipole_moment_e(2025.0) / NT
    np.testing.assert_allclose(m, [-1410.3, 4545.5, -29350.0], rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------
# kernels, batching, validation
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _loop_calling_kernel(r_i, jd, model, g, h, epochs, nmax, out):
    for n in range(r_i.shape[0]):
        M.mag_field_i_k(r_i[n], jd[n], model, g, h, epochs, nmax, out[n])


def test_kernels_from_compiled_code_and_batch_agree():
    rng = _rng(19)
    r_i, jd = _random_leo_eci(rng, 50)
    for name, code in M.MAG_MODELS.items():
        out_k = np.empty((50, 3))
        out_b = np.empty((50, 3))
        _loop_calling_kernel(r_i, jd, code, *M.IGRF14, out_k)
        M.mag_field_i_batch(r_i, jd, code, *M.IGRF14, out_b)
        ref = M.mag_field_i(r_i, jd, name)
        np.testing.assert_array_equal(out_k, ref)
        np.testing.assert_array_equal(out_b, ref)


def test_broadcasting_shapes():
    b = M.igrf_ned(np.zeros((2, 1)), np.zeros(3), 5e5, 2020.0)
    assert b.shape == (2, 3, 3)
    jd = jd_from_datetime(dtm.datetime(2024, 5, 1))
    assert M.mag_field_i([7e6, 0.0, 0.0], jd).shape == (3,)
    assert M.mag_field_i(np.full((4, 2, 3), 7e6), np.full(2, jd)).shape == (4, 2, 3)


def test_validation():
    with pytest.raises(ValueError, match="validity"):
        M.igrf_ned(0.0, 0.0, 5e5, 1899.99)
    with pytest.raises(ValueError, match="validity"):
        M.igrf_ned(0.0, 0.0, 5e5, 2030.01)
    with pytest.raises(ValueError, match="validity"):
        M.mag_field_i([7e6, 0.0, 0.0], julian_date(2030, 1, 2))
    with pytest.raises(ValueError, match="unknown magnetic model"):
        M.mag_field_i([7e6, 0.0, 0.0], julian_date(2020, 1, 1), model="wmm")
    with pytest.raises(ValueError, match="shape"):
        M.mag_field_i([7e6, 0.0], julian_date(2020, 1, 1))
    with pytest.raises(ValueError, match="lat_deg"):
        M.igrf_ned(90.5, 0.0, 5e5, 2020.0)
    with pytest.raises(ValueError, match="nmax"):
        M.igrf_ned(0.0, 0.0, 5e5, 2020.0, nmax=14)
    with pytest.raises(ValueError, match="finite"):
        M.igrf_ned(np.nan, 0.0, 5e5, 2020.0)
    # the ends of the range are valid
    assert np.all(np.isfinite(M.igrf_ned(0.0, 0.0, 5e5, [1900.0, 2030.0])))


@njit
def _synth_lanes(r, colat, lon, year, g, h, epochs, out, v):
    n = r.shape[0]
    ct, st, cl, sl = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        ct[i], st[i] = math.cos(colat[i]), math.sin(colat[i])
        cl[i], sl[i] = math.cos(lon[i]), math.sin(lon[i])
    M.igrf_synth_lanes_k(n, r, ct, st, cl, sl, year, g, h, epochs, 13, out, v)


@njit
def _synth_one_by_one(r, colat, lon, year, g, h, epochs, out, v):
    for i in range(r.shape[0]):
        v[i] = M._igrf_synth_k(r[i], colat[i], lon[i], year[i], g, h, epochs, 13, out[i])


def test_lanes_synthesis_equals_the_single_point_one_bit_for_bit():
    """The chunked synthesis of the task steps (lanes innermost) does each lane's arithmetic
    exactly as one point alone: 29 points over different epoch segments, poles included."""
    rng = np.random.default_rng(5)
    n = 29
    r = 6.371e6 + rng.uniform(2e5, 2e6, n)
    colat = rng.uniform(0.0, np.pi, n)
    colat[:2] = 0.0, np.pi
    lon = rng.uniform(-np.pi, np.pi, n)
    year = rng.uniform(1950.0, 2029.0, n)
    m = M.IGRF14
    a, va = np.empty((n, 3)), np.empty(n)
    b, vb = np.empty((n, 3)), np.empty(n)
    _synth_lanes(r, colat, lon, year, m.g_t, m.h_t, m.epochs_yr, a, va)
    _synth_one_by_one(r, colat, lon, year, m.g_t, m.h_t, m.epochs_yr, b, vb)
    assert np.array_equal(a, b) and np.array_equal(va, vb)
    assert np.all(np.linalg.norm(a, axis=1) > 1e-5)  # a real field: > 10,000 nT everywhere
