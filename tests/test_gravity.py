"""Zonal gravity J2..J6: coefficients, gradients of the potential, closed forms, invariants."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from scipy.special import eval_legendre

from cubesat_env import gravity, orbit
from cubesat_env.constants import DAY_S, J2_EARTH, MU_EARTH_M3_S2, R_EARTH_EQ_M

MU = MU_EARTH_M3_S2
R = R_EARTH_EQ_M
EPS = np.finfo(float).eps
ZONAL_J6 = gravity.GRAVITY_MODELS["zonal_j6"]


def _vallado_j2(r):
    """Closed-form J2 acceleration, Vallado (4th ed.) eq 8-30: the test reference."""
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    r2 = x * x + y * y + z * z
    k = -1.5 * J2_EARTH * MU * R * R / (r2 * r2 * np.sqrt(r2))
    s = 5.0 * z * z / r2
    return np.stack([k * x * (1.0 - s), k * y * (1.0 - s), k * z * (3.0 - s)], axis=-1)


def _curtis_j3(r, j3):
    """Closed-form J3 acceleration (Curtis, Orbital Mechanics for Engineering Students, ch 12)."""
    rn = np.linalg.norm(r, axis=-1)
    s = r[..., 2] / rn
    k = 0.5 * j3 * MU * R**3 / rn**5
    h = 5.0 * (7.0 * s**3 - 3.0 * s) / rn
    return np.stack([k * h * r[..., 0], k * h * r[..., 1],
                     k * (35.0 * s**4 - 30.0 * s**2 + 3.0)], axis=-1)


def _phi_ref(r, n_min=2, n_max=6, central=True):
    """Phi = -mu/r + (mu/r) sum J_n (R/r)^n P_n(z/r) with scipy's Legendre polynomials."""
    rn = np.linalg.norm(r)
    s = r[2] / rn
    out = -MU / rn if central else 0.0
    for n in range(n_min, n_max + 1):
        out += MU / rn * gravity.ZONAL_J[n] * (R / rn) ** n * eval_legendre(n, s)
    return out


def _neg_grad(fun, r, h):
    g = np.empty(3)
    for k in range(3):
        d = np.zeros(3)
        d[k] = h
        g[k] = -(fun(r + d) - fun(r - d)) / (2.0 * h)
    return g


_POINTS = np.array([
    [4.1e6, -3.3e6, 4.7e6], [0.0, 0.0, 7.0e6], [7.0e6, 0.0, 0.0], [1.0, 2.0, -6.9e6],
    [-5.0e6, 2.0e6, -4.6e6], [2.0e7, 1.0e7, -1.5e7], [6.5e6, -1.0e6, 2.9e6],
])


# ------------------------------------------------------------------------------------------
# coefficients
# ------------------------------------------------------------------------------------------


def test_coefficients_are_egm96_and_j2_is_the_project_constant():
    assert gravity.ZONAL_J[2] == J2_EARTH
    # J2_EARTH is EGM96's -sqrt(5) C20 = 1.0826266835e-3, truncated to 9 digits
    assert abs(-np.sqrt(5.0) * gravity.EGM96_CBAR_N0[2] / J2_EARTH - 1.0) < 5e-9
    # unnormalised EGM96 J3..J6 as commonly tabulated (e.g. Vallado App. D, Curtis Table 12.1
    # ratios J_n / J2 = -2.339e-3, -1.496e-3, -0.210e-3, 0.499e-3)
    np.testing.assert_allclose(gravity.ZONAL_J[3:],
                               [-2.53265649e-6, -1.61962159e-6, -2.27296083e-7, 5.40681239e-7],
                               rtol=1e-8)
    np.testing.assert_allclose(gravity.ZONAL_J[3:] / J2_EARTH,
                               [-2.33936e-3, -1.49601e-3, -0.20995e-3, 0.49941e-3], rtol=1e-3)


# ------------------------------------------------------------------------------------------
# closed forms and gradients
# ------------------------------------------------------------------------------------------


def test_recursion_at_degree_2_reproduces_vallado_closed_form():
    """1e5 random positions 100 km .. 5 R: max |a_rec - a_8-30| / |a| measured 1.97e-15 (8.9 EPS).

    That is float64 round-off of the formula itself: against a long-double evaluation of
    eq 8-30 the recursion errs by <= 2.1e-15 and eq 8-30 in float64 by <= 1.4e-15, so a
    bound of 1e-15 on the maximum is below what either float64 form achieves; the median
    difference is 2.6e-16 (about one ulp). Bounds: 128 EPS on the maximum, 16 EPS on the
    median (a bound on the rounding of a few dozen flops, >= 10x what this machine gives).
    """
    rng = np.random.default_rng(0)
    d = rng.normal(size=(100_000, 3))
    r = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(R + 1e5, 5 * R, (100_000, 1))
    r = np.concatenate([r, [[0.0, 0.0, 7e6], [0.0, 0.0, -7e6], [7e6, 0.0, 0.0], [1e-3, 0, 7e6]]])
    ref = _vallado_j2(r)
    rel = np.linalg.norm(gravity.accel_zonal(r, 2, 2) - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert rel.max() < 128 * EPS
    assert np.median(rel) < 16 * EPS
    # the J2 model is point mass + exactly this term
    a_pm = -MU * r / np.linalg.norm(r, axis=1, keepdims=True) ** 3
    np.testing.assert_allclose(gravity.accel_gravity(r, "point_mass"), a_pm, rtol=32 * EPS)
    a_tot = gravity.accel_gravity(r, "j2")
    assert np.max(np.linalg.norm(a_tot - (a_pm + ref), axis=1)
                  / np.linalg.norm(a_tot, axis=1)) < 32 * EPS  # measured 2.7 EPS


def test_j3_term_matches_curtis_closed_form():
    rng = np.random.default_rng(3)
    d = rng.normal(size=(2000, 3))
    r = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(R + 2e5, 3 * R, (2000, 1))
    ref = _curtis_j3(r, gravity.ZONAL_J[3])
    err = np.linalg.norm(gravity.accel_zonal(r, 3, 3) - ref, axis=1)
    assert np.max(err / np.linalg.norm(ref, axis=1)) < 128 * EPS  # measured 6.4 EPS


def test_potential_matches_scipy_legendre_sum():
    for p in _POINTS:
        for model, n_max in (("point_mass", 1), ("j2", 2), ("zonal_j6", 6)):
            # a sum of <= 6 terms dominated by mu / r: measured 1 EPS
            assert abs(gravity.gravity_potential(p, model) / _phi_ref(p, 2, n_max) - 1) < 16 * EPS


def test_acceleration_is_minus_gradient_of_potential():
    """Central differences of the scipy-Legendre potential, step 10 m.

    Whole field (point mass + J2..J6): |a + grad Phi| <= 5e-9 m/s^2 (measured 4.9e-10; the
    difference quotient's round-off is ~eps |Phi| / h = 1.3e-9). Each degree n = 2..6
    alone: <= 1e-11 m/s^2 (measured 8.4e-13 for J2, <= 2.2e-15 for J3..J6), against term
    sizes of 1e-2 (J2) and 1e-5..1e-4 m/s^2 (J3..J6).
    """
    h = 10.0
    for p in _POINTS:
        a = gravity.accel_gravity(p, "zonal_j6")
        assert np.max(np.abs(a - _neg_grad(_phi_ref, p, h))) < 5e-9
        for n in range(2, 7):
            a_n = gravity.accel_zonal(p, n, n)
            ref = _neg_grad(lambda q, n=n: _phi_ref(q, n, n, central=False), p, h)
            assert np.max(np.abs(a_n - ref)) < 1e-11
        # the degree ranges add up
        a26 = gravity.accel_zonal(p, 2, 6)
        np.testing.assert_allclose(a26, sum(gravity.accel_zonal(p, n, n) for n in range(2, 7)),
                                   rtol=0, atol=64 * EPS * np.abs(a26).max())


def test_zonal_magnitudes_at_500_km():
    """Pole/equator values from P_n(1) = 1, P_n'(1) = n(n+1)/2 and P_n(0), P_n'(0).

    At the pole a_n = (n+1) g J_n (R/r)^n z_hat; at the equator
    a_n = g J_n (R/r)^n [(n+1) P_n(0) r_hat - P_n'(0) z_hat], g = mu/r^2. Measured maxima
    over latitude at 500 km [m/s^2]: J2 2.35e-2, J3 6.8e-5, J4 5.0e-5, J5 7.9e-6, J6 2.0e-5
    (each ~1e-3 of J2, as J_n / J2 is). Note J3's ~2.5e-6 is its coefficient, not its
    acceleration.
    """
    r = R + 500e3
    g = MU / r**2
    p0 = {2: -0.5, 3: 0.0, 4: 3 / 8, 5: 0.0, 6: -5 / 16}
    dp0 = {2: 0.0, 3: -1.5, 4: 0.0, 5: 15 / 8, 6: 0.0}
    lat = np.radians(np.linspace(-90.0, 90.0, 3601))
    ring = np.stack([r * np.cos(lat), np.zeros_like(lat), r * np.sin(lat)], axis=-1)
    decades = {2: (1e-2, 1e-1), 3: (1e-5, 1e-4), 4: (1e-5, 1e-4), 5: (1e-6, 1e-5),
               6: (1e-5, 1e-4)}
    for n in range(2, 7):
        c = g * gravity.ZONAL_J[n] * (R / r) ** n
        np.testing.assert_allclose(gravity.accel_zonal([0.0, 0.0, r], n, n),
                                   [0.0, 0.0, (n + 1) * c], rtol=0,
                                   atol=64 * EPS * (n + 1) * abs(c))
        np.testing.assert_allclose(gravity.accel_zonal([r, 0.0, 0.0], n, n),
                                   [(n + 1) * p0[n] * c, 0.0, -dp0[n] * c], rtol=0,
                                   atol=64 * EPS * (n + 1) * abs(c))
        peak = np.linalg.norm(gravity.accel_zonal(ring, n, n), axis=1).max()
        lo, hi = decades[n]
        assert lo < peak < hi, (n, peak)


# ------------------------------------------------------------------------------------------
# invariants of RK4 motion in the axisymmetric field
# ------------------------------------------------------------------------------------------


def test_energy_and_polar_angular_momentum_conserved_one_day_zonal_j6():
    """1 day RK4 at dt = 5 s, four orbits (i 28.5..97.9 deg, e 0.001..0.2, a 6900..9000 km).

    E = v^2/2 + Phi (Phi with J2..J6): |dE/E| measured 1.4e-11 (bound 1e-9); h_z = (r x v)_z:
    |dh_z/h_z| measured 6.7e-12 (bound 1e-10). The point-mass energy alone drifts by 1.5e-3,
    so the zonal potential is what is conserved.
    """
    inc = np.radians([28.5, 51.6, 97.9, 63.4])
    r0, v0 = orbit.elements_to_state(np.array([6.9e6, 7.0e6, 7.2e6, 9.0e6]),
                                     np.array([0.001, 0.01, 0.05, 0.2]), inc, 0.3, 0.5, 0.7)
    r, v, m = r0.copy(), v0.copy(), np.ones(4)
    z = np.zeros((4, 3))
    dt = 5.0
    orbit.orbit_rk4_propagate(r, v, m, np.zeros(4), z, z, np.zeros(4), dt, int(DAY_S / dt),
                              ZONAL_J6, MU, r, v, m)

    def energy(rr, vv, model):
        return 0.5 * np.sum(vv * vv, axis=1) + gravity.gravity_potential(rr, model)

    assert np.max(np.abs(energy(r, v, "zonal_j6") / energy(r0, v0, "zonal_j6") - 1)) < 1e-9
    hz0, hz1 = np.cross(r0, v0)[:, 2], np.cross(r, v)[:, 2]
    assert np.max(np.abs(hz1 / hz0 - 1)) < 1e-10
    # sanity: the test can fail: without its zonal part the energy is far from constant
    assert np.max(np.abs(energy(r, v, "point_mass") / energy(r0, v0, "point_mass") - 1)) > 1e-4
    # and the full angular momentum vector is not conserved (J2 precesses the node)
    h0, h1 = np.cross(r0, v0), np.cross(r, v)
    assert np.max(np.linalg.norm(h1 - h0, axis=1) / np.linalg.norm(h0, axis=1)) > 1e-3


# ------------------------------------------------------------------------------------------
# API
# ------------------------------------------------------------------------------------------


def test_model_codes_and_validation():
    assert gravity.GRAVITY_MODELS == {"point_mass": 0, "j2": 1, "zonal_j6": 2}
    r = np.array([[4.1e6, -3.3e6, 4.7e6]] * 6).reshape(2, 3, 3)
    assert gravity.accel_gravity(r, "zonal_j6").shape == (2, 3, 3)
    assert gravity.gravity_potential(r, 2).shape == (2, 3)
    np.testing.assert_array_equal(gravity.accel_gravity(r, 1), gravity.accel_gravity(r, "j2"))
    with pytest.raises(ValueError, match="unknown gravity model"):
        gravity.accel_gravity(r, "egm2008")
    with pytest.raises(ValueError, match=r"unknown gravity model code 3; allowed: \{"):
        gravity.accel_gravity(r, 3)
    with pytest.raises(ValueError, match="unknown gravity model code True"):
        gravity.accel_gravity(r, True)
    with pytest.raises(ValueError, match="shape"):
        gravity.accel_gravity(np.ones(4))
    with pytest.raises(ValueError, match="nonzero"):
        gravity.gravity_potential(np.zeros(3))
    with pytest.raises(ValueError, match="n_min"):
        gravity.accel_zonal(r, 2, 7)
    # kernels do not raise: unknown codes and degrees give NaN
    out = np.empty(3)
    gravity.accel_gravity_k(r[0, 0], 7, MU, out)
    assert np.all(np.isnan(out))
    gravity.accel_zonal_k(r[0, 0], 1, 6, MU, out)
    assert np.all(np.isnan(out))
    assert np.isnan(gravity.gravity_potential_k(r[0, 0], -1, MU))


def test_kernels_callable_from_njit():
    @njit
    def user(r_i):
        a = np.empty(3)
        gravity.accel_gravity_k(r_i, ZONAL_J6, MU_EARTH_M3_S2, a)
        return a, gravity.gravity_potential_k(r_i, ZONAL_J6, MU_EARTH_M3_S2)

    p = _POINTS[0]
    a, phi = user(p)
    np.testing.assert_array_equal(a, gravity.accel_gravity(p, "zonal_j6"))
    assert phi == gravity.gravity_potential(p, "zonal_j6")
