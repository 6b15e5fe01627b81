"""Solar radiation pressure: 1 AU value, inverse square, direction, shadow."""

from __future__ import annotations

import astropy.constants as ac
import astropy.units as u
import numpy as np
import pytest
from numba import njit

from cubesat_env import radiation
from cubesat_env.constants import AU_M

SUN_I = np.array([0.6, -0.7, 0.3]) / np.linalg.norm([0.6, -0.7, 0.3]) * AU_M


def test_pressure_at_1_au():
    p = radiation.solar_pressure(np.zeros(3), [AU_M, 0.0, 0.0])
    assert p == radiation.SOLAR_PRESSURE_1AU_N_M2 == 1361.0 / 299792458.0
    assert abs(p / 4.54e-6 - 1.0) < 1e-3  # 4.5398e-6 N/m^2
    # independent: the IAU 2015 nominal solar luminosity spread over a 1 AU sphere, over c
    flux = (ac.L_sun / (4 * np.pi * u.au**2)).to_value(u.W / u.m**2)
    assert abs(flux / radiation.SOLAR_IRRADIANCE_1AU_W_M2 - 1.0) < 1e-3  # 1361.2 vs 1361
    assert abs(p / (flux / ac.c.to_value(u.m / u.s)) - 1.0) < 1e-3
    # a LEO spacecraft sits within 7000 km of the 1 AU point: (1 +- 4.7e-5)^-2
    r_leo = -7e6 * SUN_I / AU_M
    ratio = (AU_M / (AU_M + 7e6)) ** 2
    assert abs(radiation.solar_pressure(r_leo, SUN_I) / p - ratio) < 8 * np.finfo(float).eps


def test_inverse_square_scaling():
    d = np.array([0.3, 0.72, 0.983, 1.0, 1.017, 1.52, 5.2]) * AU_M
    sun = np.stack([d, np.zeros_like(d), np.zeros_like(d)], axis=-1)
    p = radiation.solar_pressure(np.zeros(3), sun)
    np.testing.assert_allclose(p, radiation.SOLAR_PRESSURE_1AU_N_M2 * (AU_M / d) ** 2,
                               rtol=64 * np.finfo(float).eps)
    # perihelion/aphelion: +-3.4 % about the 1 AU value
    assert 1.03 < p[2] / p[3] < 1.04 and 0.96 < p[4] / p[3] < 0.97


def test_cannonball_direction_magnitude_and_shadow():
    rng = np.random.default_rng(4)
    r_i = rng.normal(size=(200, 3)) * 7e6
    cr, area, mass = 1.5, 0.03, 4.0
    a = radiation.accel_srp_cannonball(r_i, SUN_I, 1.0, cr, area, mass)
    to_sun = SUN_I - r_i
    e_sun = to_sun / np.linalg.norm(to_sun, axis=1, keepdims=True)
    mag = np.linalg.norm(a, axis=1)
    # away from the Sun, along the Sun-spacecraft line
    eps = np.finfo(float).eps
    np.testing.assert_allclose(a / mag[:, None], -e_sun, rtol=0, atol=64 * eps)  # unit vectors
    # |a| = P C_R A / m: 4.5398e-6 * 1.5 * 0.03 / 4 = 5.11e-8 m/s^2 for a 3U CubeSat
    p = radiation.solar_pressure(r_i, SUN_I)
    np.testing.assert_allclose(mag, p * cr * area / mass, rtol=64 * eps)
    assert 5.0e-8 < mag.mean() < 5.2e-8
    # zero in umbra, linear in the illuminated fraction in penumbra
    np.testing.assert_array_equal(radiation.accel_srp_cannonball(r_i, SUN_I, 0.0, cr, area,
                                                                 mass), 0.0)
    assert np.all(radiation.solar_pressure(r_i, SUN_I, 0.0) == 0.0)
    nu = rng.uniform(0.0, 1.0, 200)
    np.testing.assert_allclose(radiation.accel_srp_cannonball(r_i, SUN_I, nu, cr, area, mass),
                               nu[:, None] * a, rtol=0, atol=32 * eps * np.abs(a).max())


def test_validation():
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        radiation.solar_pressure(np.zeros(3), SUN_I, 1.2)
    with pytest.raises(ValueError, match="mass_kg > 0"):
        radiation.accel_srp_cannonball(np.zeros(3), SUN_I, 1.0, 1.3, 0.01, 0.0)
    with pytest.raises(ValueError, match="shape"):
        radiation.solar_pressure(np.zeros(2), SUN_I)
    with pytest.raises(ValueError, match="differ"):
        radiation.solar_pressure(SUN_I, SUN_I)
    with pytest.raises(ValueError, match="finite"):
        radiation.solar_pressure([np.nan, 0, 0], SUN_I)
    r = np.zeros((4, 2, 3))
    assert radiation.accel_srp_cannonball(r, SUN_I, np.ones((4, 1)), 1.3, 0.01, 1.0).shape \
        == (4, 2, 3)


def test_kernels_callable_from_njit():
    @njit
    def user(r_i, sun_i):
        out = np.empty(3)
        radiation.accel_srp_cannonball_k(r_i, sun_i, 1.0, 1.2, 0.01, 1.0, out)
        return radiation.solar_pressure_k(r_i, sun_i, 0.5), out

    p_half, a = user(np.zeros(3), SUN_I)
    assert p_half == 0.5 * radiation.SOLAR_PRESSURE_1AU_N_M2
    np.testing.assert_allclose(a, -radiation.SOLAR_PRESSURE_1AU_N_M2 * 0.012 * SUN_I / AU_M,
                               rtol=8 * np.finfo(float).eps)
