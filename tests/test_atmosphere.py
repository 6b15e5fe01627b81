"""Exponential atmosphere (Vallado Table 8-4) and co-rotating air velocity."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from cubesat_env import atmosphere, frames
from cubesat_env.constants import JD_J2000, OMEGA_EARTH_RAD_S, WGS84_A_M, WGS84_F
from cubesat_env.timescale import gmst_rate_rad_s

TABLE = atmosphere.VALLADO_8_4
H0, RHO0, SCALE_H = TABLE[:, 0], TABLE[:, 1], TABLE[:, 2]
EXPONENTIAL = atmosphere.ATMOSPHERE_MODELS["exponential"]
JD = JD_J2000 + 9000.25

#: U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), Table I, density at geometric altitude.
USSA76_KM_KG_M3 = {
    0: 1.225, 50: 1.027e-3, 86: 6.958e-6, 100: 5.604e-7, 150: 2.076e-9, 200: 2.541e-10,
    300: 1.916e-11, 400: 2.803e-12, 500: 5.215e-13, 600: 1.137e-13, 700: 3.070e-14,
    800: 1.136e-14, 900: 5.759e-15, 1000: 3.561e-15,
}


def _eci_at(lat_deg, lon_deg, alt_m, jd=JD):
    r_e = frames.geodetic_to_ecef(np.radians(lat_deg), np.radians(lon_deg), alt_m)
    return frames.ecef_to_eci(r_e, jd)


def _jumps():
    """Relative step rho0_{k+1} / (density just below h0_{k+1}) - 1 at each of the 27 edges."""
    below = RHO0[:-1] * np.exp(-(H0[1:] - H0[:-1]) / SCALE_H[:-1])
    return RHO0[1:] / below - 1.0


def test_density_at_every_base_altitude_is_the_table_value_exactly():
    assert TABLE.shape == (28, 3)
    assert H0[0] == 0.0 and H0[-1] == 1000e3 and np.all(np.diff(H0) > 0)
    np.testing.assert_array_equal(atmosphere.exponential_density(H0), RHO0)
    # the table's own spot values (Vallado 4th ed. Table 8-4)
    for alt_km, rho in ((0, 1.225), (150, 2.070e-9), (250, 7.248e-11), (400, 3.725e-12),
                        (500, 6.967e-13), (1000, 3.019e-15)):
        assert atmosphere.exponential_density(alt_km * 1e3) == rho


def test_density_from_eci_position_uses_geodetic_height():
    """Base altitude + 1 mm at random latitudes/longitudes and epochs: rtol 1e-9."""
    rng = np.random.default_rng(5)
    n = H0.size
    lat = rng.uniform(-90.0, 90.0, n)
    lon = rng.uniform(-180.0, 180.0, n)
    jd = JD + rng.uniform(0.0, 3000.0, n)
    r_i = _eci_at(lat, lon, H0 + 1e-3, jd)
    rho = atmosphere.density(r_i, jd)
    np.testing.assert_allclose(rho, RHO0 * np.exp(-1e-3 / SCALE_H), rtol=1e-9)
    # the height is invariant under the ECI -> ECEF z-rotation: any epoch gives the same
    np.testing.assert_array_equal(atmosphere.density(r_i, jd + 0.37), rho)
    # over the pole the spherical height |r| - R_eq is 21.4 km too low; the model is not
    # fooled: at geodetic 500 km (+1 m) it returns the 500 km value, 1.4x below the spherical
    r_pole = _eci_at(90.0, 0.0, 500e3 + 1.0)
    assert abs(WGS84_A_M * (1 - WGS84_F) + 500e3 + 1.0 - np.linalg.norm(r_pole)) < 1e-6
    rho_pole = atmosphere.density(r_pole, JD)
    assert abs(rho_pole / (6.967e-13 * np.exp(-1.0 / 63.822e3)) - 1.0) < 1e-9
    rho_spherical = atmosphere.exponential_density(np.linalg.norm(r_pole) - WGS84_A_M)
    assert 1.35 < rho_spherical / rho_pole < 1.45


def test_band_edges_are_continuous_to_the_printed_digits():
    """Steps at the 27 band edges; they double as a check on the transcription of the table.

    Measured: +1.36e-3 at 25 km; elsewhere |step| <= 9.6e-5 (80 km), upward at 15 edges.
    A mistyped rho0 or H (e.g. 9.158e-12 for 9.518e-12 at 350 km) would give steps of ~4 %.
    """
    jumps = _jumps()
    assert abs(jumps[0] - 1.3616e-3) < 1e-6  # 25 km
    assert np.max(np.abs(jumps[1:])) < 1e-4
    assert np.sum(jumps > 0) == 15
    # the kernel reproduces both one-sided limits
    for k in range(1, H0.size):
        left = atmosphere.exponential_density(H0[k] - 1e-6)
        assert abs(left / (RHO0[k] / (1.0 + jumps[k - 1])) - 1.0) < 1e-9
        assert atmosphere.exponential_density(H0[k]) == RHO0[k]


def test_monotonic_decrease():
    # strictly decreasing inside every band (and in the extrapolated tails)
    edges = np.concatenate([[-5e3], H0, [1500e3]])
    for lo, hi in zip(edges[:-1], edges[1:]):
        h = np.linspace(lo, hi, 200, endpoint=False)
        assert np.all(np.diff(atmosphere.exponential_density(h)) < 0)
    # across edges: the largest upward step (25 km) is undone within 9.86 m of height, so
    # any two heights 10 m apart are ordered; checked on 10 m grids at several offsets,
    # including one ending exactly on every edge
    for offset in (0.0, 1.3, 4.9, 7.7):
        h = np.arange(offset, 1500e3, 10.0)
        assert np.all(np.diff(atmosphere.exponential_density(h)) < 0)
    # ...but not over 5 m just below 25 km (documented in the module)
    assert atmosphere.exponential_density(25e3) > atmosphere.exponential_density(25e3 - 5.0)


def test_against_us_standard_atmosphere_1976():
    """Ratio Vallado / USSA76 at 14 altitudes, measured 0.848 (1000 km) .. 1.336 (500 km).

    The two are different static models (CIRA-72 vs USSA76 thermospheres); they agree
    within a factor 1.4 from 0 to 1000 km and exactly at sea level.
    """
    alt_km = np.array(list(USSA76_KM_KG_M3))
    ratio = atmosphere.exponential_density(alt_km * 1e3) / np.array(
        list(USSA76_KM_KG_M3.values()))
    assert ratio[0] == 1.0
    assert np.all((ratio > 1 / 1.4) & (ratio < 1.4)), dict(zip(alt_km, ratio))
    assert abs(ratio.max() - 1.336) < 1e-3 and abs(ratio.min() - 0.848) < 1e-3


def test_models_and_validation():
    assert atmosphere.ATMOSPHERE_MODELS == {"none": 0, "exponential": 1}
    r = _eci_at(np.array([[10.0, 20.0], [30.0, 40.0]]), 5.0, 4e5)
    assert atmosphere.density(r, JD).shape == (2, 2)
    assert atmosphere.density(r, np.full((3, 1, 1), JD)).shape == (3, 2, 2)
    np.testing.assert_array_equal(atmosphere.density(r, JD, "none"), 0.0)
    np.testing.assert_array_equal(atmosphere.density(r, JD, 1), atmosphere.density(r, JD))
    with pytest.raises(ValueError, match="unknown atmosphere model"):
        atmosphere.density(r, JD, "nrlmsise00")
    with pytest.raises(ValueError, match=r"unknown atmosphere model code 2; allowed: \{"):
        atmosphere.density(r, JD, 2)
    with pytest.raises(ValueError, match="shape"):
        atmosphere.density(np.ones(2), JD)
    with pytest.raises(ValueError, match="finite"):
        atmosphere.exponential_density(np.nan)
    assert np.isnan(atmosphere.density_k(r[0, 0], JD, 5))
    assert np.isnan(atmosphere.exponential_density_k(np.nan))


def test_air_velocity_relative_to_corotating_atmosphere():
    # analytic: prograde circular equatorial orbit, v_rel = v - w r along-track
    r_m = 6.878e6
    v = np.sqrt(3.986004418e14 / r_m)
    v_rel = atmosphere.air_velocity_rel_i([r_m, 0.0, 0.0], [0.0, v, 0.0])
    # v - w r: one product and one difference on |v| ~ 7.6 km/s
    np.testing.assert_allclose(v_rel, [0.0, v - OMEGA_EARTH_RAD_S * r_m, 0.0], rtol=0,
                               atol=4 * np.finfo(float).eps * v)
    assert 501.0 < v - v_rel[1] < 502.0  # 501.5 m/s at 500 km
    # against frames: dcm_ei.T @ v_e is v_i - w_gmst x r_i. w_gmst exceeds the WGS-84 rate
    # by 8.9e-12 rad/s (6e-5 m/s at 7000 km); with that difference put back the two agree
    # to 1e-9 m/s
    rng = np.random.default_rng(2)
    r_i = rng.normal(size=(500, 3)) * 4e6
    v_i = rng.normal(size=(500, 3)) * 4e3
    _, v_e = frames.eci_to_ecef_state(r_i, v_i, JD)
    v_ref = frames.ecef_to_eci(v_e, JD)
    got = atmosphere.air_velocity_rel_i(r_i, v_i)
    dw = gmst_rate_rad_s(JD) - OMEGA_EARTH_RAD_S
    assert 8e-12 < dw < 1e-11
    z_cross_r = np.stack([-r_i[:, 1], r_i[:, 0], np.zeros(500)], axis=1)
    assert np.max(np.linalg.norm(got - dw * z_cross_r - v_ref, axis=1)) < 1e-9
    assert np.max(np.linalg.norm(got - v_ref, axis=1)) > 1e-5  # the difference is real
    np.testing.assert_array_equal(got[:, 2], v_i[:, 2])


def test_kernels_callable_from_njit():
    @njit
    def user(r_i, v_i, jd):
        out = np.empty(3)
        atmosphere.air_velocity_rel_i_k(r_i, v_i, out)
        return atmosphere.density_k(r_i, jd, EXPONENTIAL), out

    r_i = _eci_at(45.0, 10.0, 455e3)
    rho, v_rel = user(r_i, np.array([0.0, 7.6e3, 0.0]), JD)
    assert abs(rho / (1.585e-12 * np.exp(-5.0 / 60.828)) - 1.0) < 1e-9
    np.testing.assert_array_equal(v_rel, atmosphere.air_velocity_rel_i(r_i, [0.0, 7.6e3, 0.0]))
