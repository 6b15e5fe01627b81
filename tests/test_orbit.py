"""Orbit mechanics: Kepler's equation, element conversions, gravity models, RK4 translation."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from cubesat_env import gravity, orbit
from cubesat_env.constants import DAY_S, MU_EARTH_M3_S2, R_EARTH_EQ_M

MU = MU_EARTH_M3_S2
POINT_MASS = gravity.GRAVITY_MODELS["point_mass"]
J2 = gravity.GRAVITY_MODELS["j2"]
ZONAL_J6 = gravity.GRAVITY_MODELS["zonal_j6"]
TWO_PI = 2.0 * np.pi
EPS = np.finfo(float).eps


def _kepler_tol(m_anom):
    """Newton stops at |dE| < KEPLER_TOL_RAD; the residual adds rounding of EPS max(|M|, 2 pi)
    (M is reduced to one revolution first)."""
    return 2 * orbit.KEPLER_TOL_RAD + 8 * EPS * max(np.abs(m_anom).max(), TWO_PI)


def _angle_diff(a, b):
    """Signed difference a - b wrapped into [-pi, pi)."""
    return (np.asarray(a) - np.asarray(b) + np.pi) % TWO_PI - np.pi


def _batch(n):
    z3 = np.zeros((n, 3))
    return dict(dry=np.zeros(n), a_extra=z3, force=z3.copy(), mdot=np.zeros(n))


def _propagate(r_i, v_i, dt_s, n_steps, gravity_model, mass_kg=None, mu=MU):
    """Copying wrapper around orbit_rk4_propagate with no thrust and no extra acceleration."""
    r = np.ascontiguousarray(r_i, dtype=np.float64).copy()
    v = np.ascontiguousarray(v_i, dtype=np.float64).copy()
    n = r.shape[0]
    m = np.ones(n) if mass_kg is None else np.array(mass_kg, dtype=np.float64)
    b = _batch(n)
    orbit.orbit_rk4_propagate(r, v, m, b["dry"], b["a_extra"], b["force"], b["mdot"], dt_s,
                              n_steps, gravity_model, mu, r, v, m)
    return r, v


# ------------------------------------------------------------------------------------------
# Kepler's equation and anomalies
# ------------------------------------------------------------------------------------------


def test_kepler_residual_below_1e12_over_e_0_to_099():
    ecc = np.concatenate([np.linspace(0.0, 0.99, 100), [0.9, 0.95, 0.98, 0.985, 0.99]])
    m_anom = np.concatenate([np.linspace(0.0, TWO_PI, 2001), [1e-12, 1e-8, 1e-4, np.pi - 1e-9]])
    e_grid, m_grid = np.meshgrid(ecc, m_anom, indexing="ij")
    e_anom = orbit.solve_kepler(m_grid, e_grid)
    residual = e_anom - e_grid * np.sin(e_anom) - m_grid
    assert np.max(np.abs(residual)) < _kepler_tol(m_grid)
    # the root is on M's revolution: |E - M| <= e
    assert np.all(np.abs(e_anom - m_grid) <= e_grid + 4 * EPS * TWO_PI)


def test_kepler_any_revolution_and_negative_mean_anomaly():
    m_anom = np.array([-50.0, -np.pi, -1e-3, 7.0, 123.4])
    e_anom = orbit.solve_kepler(m_anom, 0.7)
    assert np.max(np.abs(e_anom - 0.7 * np.sin(e_anom) - m_anom)) < _kepler_tol(m_anom)


def test_kepler_rejects_non_elliptic():
    with pytest.raises(ValueError, match="0 <= ecc < 1"):
        orbit.solve_kepler(1.0, 1.0)
    with pytest.raises(ValueError, match="0 <= ecc < 1"):
        orbit.solve_kepler([0.1, 0.2], [0.5, -0.1])
    with pytest.raises(ValueError, match="0 <= ecc < 1"):
        orbit.mean_to_true_anomaly(1.0, 1.5)
    # the compiled kernel does not raise: NaN
    assert np.isnan(orbit.solve_kepler_k(1.0, 1.0))


def test_anomaly_conversions_round_trip_and_known_values():
    rng = np.random.default_rng(1)
    ecc = rng.uniform(0.0, 0.99, 5000)
    nu = rng.uniform(-3 * TWO_PI, 3 * TWO_PI, 5000)
    m_anom = orbit.true_to_mean_anomaly(nu, ecc)
    assert np.max(np.abs(orbit.mean_to_true_anomaly(m_anom, ecc) - nu)) < 1e-9
    # apsides are fixed points; circular orbits have nu = E = M
    assert np.allclose(orbit.mean_to_true_anomaly([0.0, np.pi], 0.6), [0.0, np.pi], rtol=0,
                       atol=4 * EPS * np.pi)
    assert np.allclose(orbit.true_to_mean_anomaly(1.234, 0.0), 1.234, rtol=0, atol=4 * EPS)
    # independent half-angle formula tan(nu/2) = sqrt((1+e)/(1-e)) tan(E/2)
    e_anom = orbit.solve_kepler(1.0, 0.3)
    nu_ref = 2.0 * np.arctan(np.sqrt(1.3 / 0.7) * np.tan(e_anom / 2.0))
    assert abs(orbit.mean_to_true_anomaly(1.0, 0.3) - nu_ref) < 128 * EPS  # same E, two forms


# ------------------------------------------------------------------------------------------
# elements <-> state
# ------------------------------------------------------------------------------------------


def test_vallado_example_2_6_elements_to_state():
    """COE2RV, Vallado (4th ed.) Example 2-6, mu = 398600.4418 km^3/s^2."""
    p_m, ecc = 11067.790e3, 0.83285
    r_i, v_i = orbit.elements_to_state(p_m / (1 - ecc**2), ecc,
                                       *np.radians([87.87, 227.89, 53.38, 92.335]))
    r_ref = np.array([6525.36812098609, 6861.531834896053, 6449.11861416016]) * 1e3
    v_ref = np.array([4.902278646418963, 5.533139568361491, -1.975710099535108]) * 1e3
    # a float64 reference to 15 digits: two implementations' rounding, amplified ~1 / (1 - e^2)
    np.testing.assert_allclose(r_i, r_ref, rtol=1024 * EPS / (1 - ecc**2))
    np.testing.assert_allclose(v_i, v_ref, rtol=1024 * EPS / (1 - ecc**2))


def test_vallado_example_2_5_state_to_elements():
    """RV2COE, Vallado Example 2-5, to the book's printed digits (0.01 km, 1e-5, 0.01 deg)."""
    r_i = np.array([6524.834, 6862.875, 6448.296]) * 1e3
    v_i = np.array([4.901327, 5.533756, -1.976341]) * 1e3
    el = orbit.state_to_elements(r_i, v_i)
    assert abs(el.a_m - 36127.343e3) < 10.0
    assert abs(el.a_m * (1 - el.ecc**2) - 11067.790e3) < 10.0
    assert abs(el.ecc - 0.832853) < 1e-5
    got = np.degrees([el.inc_rad, el.raan_rad, el.argp_rad, el.true_anom_rad])
    np.testing.assert_allclose(got, [87.870, 227.898, 53.38, 92.335], atol=0.01)


def test_elements_state_round_trip_random_elliptic():
    rng = np.random.default_rng(7)
    n = 4000
    a = rng.uniform(6.6e6, 4.5e7, n)
    ecc = rng.uniform(1e-3, 0.95, n)
    inc = rng.uniform(0.01, np.pi - 0.01, n)
    raan, argp, nu = (rng.uniform(0.0, TWO_PI, n) for _ in range(3))
    r_i, v_i = orbit.elements_to_state(a, ecc, inc, raan, argp, nu)
    assert r_i.shape == (n, 3) and v_i.shape == (n, 3)
    el = orbit.state_to_elements(r_i, v_i)
    assert np.max(np.abs(el.a_m / a - 1.0)) < 1e-6
    assert np.max(np.abs(el.ecc - ecc)) < 1e-9
    for got, want in ((el.inc_rad, inc), (el.raan_rad, raan), (el.argp_rad, argp),
                      (el.true_anom_rad, nu)):
        assert np.max(np.abs(_angle_diff(got, want))) < 1e-9
    # leading axes broadcast: (2, n/2) batch gives (2, n/2) fields
    el2 = orbit.state_to_elements(r_i.reshape(2, n // 2, 3), v_i.reshape(2, n // 2, 3))
    assert el2.a_m.shape == (2, n // 2)


def test_circular_equatorial_known_case():
    a, theta = 7.0e6, 0.7
    r_i, v_i = orbit.elements_to_state(a, 0.0, 0.0, 0.0, 0.0, theta)
    vc = np.sqrt(MU / a)
    np.testing.assert_allclose(r_i, a * np.array([np.cos(theta), np.sin(theta), 0.0]), rtol=0,
                               atol=16 * EPS * a)
    np.testing.assert_allclose(v_i, vc * np.array([-np.sin(theta), np.cos(theta), 0.0]),
                               rtol=0, atol=16 * EPS * vc)
    el = orbit.state_to_elements(r_i, v_i)
    assert abs(el.a_m / a - 1) < 64 * EPS and el.ecc < 16 * EPS and el.inc_rad == 0.0
    # undefined angles: raan = argp = 0, true_anom = true longitude
    assert el.raan_rad == 0.0 and el.argp_rad == 0.0
    assert abs(el.true_anom_rad - theta) < 64 * EPS


@pytest.mark.parametrize(
    "ecc, inc, raan, argp, nu, expect_raan, expect_argp, expect_nu",
    [
        # circular inclined: argp = 0, true_anom = argument of latitude argp + nu
        (0.0, 0.9, 1.0, 0.4, 0.3, 1.0, 0.0, 0.7),
        # elliptic prograde equatorial: raan = 0, argp = longitude of periapsis raan + argp
        (0.1, 0.0, 1.0, 0.4, 0.3, 0.0, 1.4, 0.3),
        # elliptic retrograde equatorial: angles measured in the direction of motion
        (0.1, np.pi, 1.0, 0.4, 0.3, 0.0, 0.4 - 1.0 + TWO_PI, 0.3),
        # circular retrograde equatorial
        (0.0, np.pi, 0.5, 0.0, 0.2, 0.0, 0.0, 0.2 - 0.5 + TWO_PI),
    ],
)
def test_undefined_angle_conventions(ecc, inc, raan, argp, nu, expect_raan, expect_argp,
                                     expect_nu):
    r_i, v_i = orbit.elements_to_state(7.2e6, ecc, inc, raan, argp, nu)
    el = orbit.state_to_elements(r_i, v_i)
    assert abs(_angle_diff(el.raan_rad, expect_raan)) < 256 * EPS  # atan2 of the node vector
    assert abs(_angle_diff(el.argp_rad, expect_argp)) < 1e-9
    assert abs(_angle_diff(el.true_anom_rad, expect_nu)) < 1e-9
    # whatever the convention, the state round-trips
    r2, v2 = orbit.elements_to_state(*el)
    np.testing.assert_allclose(r2, r_i, rtol=0, atol=1e-6)
    np.testing.assert_allclose(v2, v_i, rtol=0, atol=1e-9)


def test_invalid_inputs_raise():
    with pytest.raises(ValueError, match="a > 0"):
        orbit.elements_to_state(7e6, 1.2, 0.1, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="shape"):
        orbit.state_to_elements(np.ones(4), np.ones(4))
    r_i = np.array([7e6, 0.0, 0.0])
    with pytest.raises(ValueError, match="elliptic"):
        orbit.kepler_propagate(r_i, np.array([0.0, 1.5 * np.sqrt(2 * MU / 7e6), 0.0]), 10.0)


def test_hyperbolic_state_to_elements():
    r_i = np.array([7e6, 0.0, 0.0])
    v_i = np.array([0.0, 1.2 * np.sqrt(2 * MU / 7e6), 0.0])
    el = orbit.state_to_elements(r_i, v_i)
    assert el.a_m < 0 and el.ecc > 1
    r2, v2 = orbit.elements_to_state(*el)
    np.testing.assert_allclose(r2, r_i, atol=1e-6)
    np.testing.assert_allclose(v2, v_i, atol=1e-9)


def test_energy_and_angular_momentum_helpers():
    a, ecc = 7.5e6, 0.2
    r_i, v_i = orbit.elements_to_state(a, ecc, 0.5, 0.1, 0.2, np.linspace(0, 6, 7))
    # v^2 / 2 - mu / r cancels down from mu / r_p = 2 / (1 - e) times |E|
    np.testing.assert_allclose(orbit.specific_energy(r_i, v_i), -MU / (2 * a),
                               rtol=64 * EPS * 2 / (1 - ecc))
    h = orbit.specific_angular_momentum(r_i, v_i)
    np.testing.assert_allclose(np.linalg.norm(h, axis=-1), np.sqrt(MU * a * (1 - ecc**2)),
                               rtol=64 * EPS)
    assert abs(orbit.orbital_period(a) - TWO_PI * np.sqrt(a**3 / MU)) < 1e-9


def test_kepler_propagate_period_and_broadcast():
    a = 7.0e6
    r0, v0 = orbit.elements_to_state(a, 0.3, 1.0, 0.2, 0.3, 0.4)
    period = orbit.orbital_period(a)
    r1, v1 = orbit.kepler_propagate(r0, v0, period)
    np.testing.assert_allclose(r1, r0, atol=1e-5)
    # t_s broadcast against one state; backwards in time undoes forwards
    t = np.array([-1000.0, 0.0, 1000.0])
    r_t, v_t = orbit.kepler_propagate(r0, v0, t)
    assert r_t.shape == (3, 3)
    r_back, _ = orbit.kepler_propagate(r_t[2], v_t[2], -1000.0)
    np.testing.assert_allclose(r_back, r0, atol=1e-5)


# ------------------------------------------------------------------------------------------
# accelerations
# ------------------------------------------------------------------------------------------


def test_accel_total_sums_its_parts():
    r_i = np.array([[4.1e6, -3.3e6, 4.7e6], [7.0e6, 1.0e5, -2.0e5]])
    mass = np.array([4.0, 12.0])
    a_extra = np.array([[1e-6, 2e-6, -3e-6], [0.0, 0.0, 5e-7]])
    force = np.array([[0.1, 0.0, -0.2], [0.0, 0.3, 0.0]])
    tail = a_extra + force / mass[:, None]
    for code in gravity.GRAVITY_MODELS.values():
        a_tot = np.empty((2, 3))
        orbit.accel_total(r_i, mass, a_extra, force, code, MU, a_tot)
        np.testing.assert_allclose(a_tot, gravity.accel_gravity(r_i, code) + tail, rtol=64 * EPS)
    # the models differ: J2 is ~1e-3 of the point mass, J3..J6 ~1e-3 of J2
    a_pm, a_j2, a_j6 = (gravity.accel_gravity(r_i, m) for m in ("point_mass", "j2", "zonal_j6"))
    assert np.all(np.linalg.norm(a_j2 - a_pm, axis=1) > 1e-4 * np.linalg.norm(a_pm, axis=1))
    assert np.all(np.linalg.norm(a_j6 - a_j2, axis=1) > 1e-4 * np.linalg.norm(a_j2 - a_pm, axis=1))


# ------------------------------------------------------------------------------------------
# RK4 integration
# ------------------------------------------------------------------------------------------


def _leo_batch():
    inc = np.radians([0.0, 28.5, 51.6, 97.9])
    return orbit.elements_to_state(7.0e6, 0.01, inc, np.radians([0.0, 10.0, 40.0, 200.0]),
                                   np.radians([0.0, 30.0, 100.0, 250.0]),
                                   np.radians([0.0, 45.0, 90.0, 180.0]))


def test_two_body_rk4_one_day_matches_kepler():
    """1 day at dt = 1 s, a = 7000 km, e = 0.01: |dr| < 1 m, |dE/E| < 1e-9."""
    r0, v0 = _leo_batch()
    r1, v1 = _propagate(r0, v0, 1.0, int(DAY_S), gravity_model=POINT_MASS)
    r_ref, v_ref = orbit.kepler_propagate(r0, v0, DAY_S)
    assert np.max(np.linalg.norm(r1 - r_ref, axis=1)) < 1.0  # measured ~1e-4 m
    assert np.max(np.linalg.norm(v1 - v_ref, axis=1)) < 1e-3
    e0, e1 = orbit.specific_energy(r0, v0), orbit.specific_energy(r1, v1)
    assert np.max(np.abs(e1 / e0 - 1.0)) < 1e-9  # measured ~1e-13
    h0 = orbit.specific_angular_momentum(r0, v0)
    h1 = orbit.specific_angular_momentum(r1, v1)
    assert np.max(np.linalg.norm(h1 - h0, axis=1) / np.linalg.norm(h0, axis=1)) < 1e-9


def test_rk4_step_equals_propagate_and_allows_in_place():
    r0, v0 = _leo_batch()
    n = r0.shape[0]
    b = _batch(n)
    r_a, v_a = _propagate(r0, v0, 5.0, 3, gravity_model=J2)
    r, v, m = r0.copy(), v0.copy(), np.ones(n)
    for _ in range(3):  # in place: outputs are the inputs
        orbit.orbit_rk4_step(r, v, m, b["dry"], b["a_extra"], b["force"], b["mdot"], 5.0, J2,
                             MU, r, v, m)
    np.testing.assert_array_equal(r, r_a)
    np.testing.assert_array_equal(v, v_a)
    # separate outputs leave the inputs untouched
    r_out, v_out, m_out = np.empty_like(r0), np.empty_like(v0), np.empty(n)
    r_in = r0.copy()
    orbit.orbit_rk4_step(r_in, v0, np.ones(n), b["dry"], b["a_extra"], b["force"], b["mdot"],
                         5.0, J2, MU, r_out, v_out, m_out)
    np.testing.assert_array_equal(r_in, r0)


def test_extra_acceleration_hook_in_free_space():
    """Constant a_extra with mu = 0: x = a t^2 / 2 exactly (RK4 is exact for polynomials)."""
    n = 2
    r, v, m = np.zeros((n, 3)), np.zeros((n, 3)), np.ones(n)
    r[:, 0] = 1e7
    a_extra = np.array([[1e-3, 0.0, 0.0], [0.0, -2e-3, 5e-4]])
    z = np.zeros((n, 3))
    orbit.orbit_rk4_propagate(r, v, m, np.zeros(n), a_extra, z, np.zeros(n), 2.0, 50,
                              POINT_MASS, 0.0, r, v, m)
    # exact in exact arithmetic: rounding only, <= ~N EPS over N = 50 steps; the position is
    # stored at |r| = 1e7 m, so its rounding scales with 1e7 m, not with the 5 m displacement
    np.testing.assert_allclose(v, a_extra * 100.0, rtol=4 * 50 * EPS)
    np.testing.assert_allclose(r - [1e7, 0, 0], 0.5 * a_extra * 100.0**2, rtol=0,
                               atol=4 * 50 * EPS * 1e7)


def test_j2_secular_rates_sun_synchronous():
    """700 km, i = 98.19 deg, e = 0 is sun-synchronous: raan_dot = 2 pi / 365.2422 d (0.1%)."""
    raan_dot, argp_dot, m_dot = orbit.j2_secular_rates(R_EARTH_EQ_M + 700e3, 0.0,
                                                       np.radians(98.19))
    assert abs(raan_dot / (TWO_PI / (365.2422 * DAY_S)) - 1.0) < 1e-3
    assert m_dot > 0 and argp_dot < 0


def test_j2_secular_drift_matches_analytic_rates():
    """10 days, dt = 10 s, a = 7000 km, e = 0.01, three inclinations.

    The drift is a least-squares line through the unwrapped osculating RAAN and argp sampled
    every 60 s (~97 samples per orbit, 148 orbits); the analytic rates use the time-averaged
    osculating a, e, i (mean elements to O(J2)). Measured errors 0.06-0.25 %; bound 1 %.
    """
    inc = np.radians([28.5, 51.6, 98.0])
    n = inc.size
    r, v = orbit.elements_to_state(7.0e6, 0.01, inc, np.radians([10.0, 40.0, 200.0]),
                                   np.radians([30.0, 100.0, 250.0]), 0.0)
    r, v, m = np.ascontiguousarray(r), np.ascontiguousarray(v), np.ones(n)
    b = _batch(n)
    dt, per_sample = 10.0, 6
    n_samples = int(10 * DAY_S / (dt * per_sample))
    rs = np.empty((n_samples + 1, n, 3))
    vs = np.empty_like(rs)
    rs[0], vs[0] = r, v
    for k in range(n_samples):
        orbit.orbit_rk4_propagate(r, v, m, b["dry"], b["a_extra"], b["force"], b["mdot"], dt,
                                  per_sample, J2, MU, r, v, m)
        rs[k + 1], vs[k + 1] = r, v
    t = np.arange(n_samples + 1) * dt * per_sample
    el = orbit.state_to_elements(rs, vs)
    raan_dot, argp_dot, _ = orbit.j2_secular_rates(el.a_m.mean(0), el.ecc.mean(0),
                                                   el.inc_rad.mean(0))
    raan_fit = np.polyfit(t, np.unwrap(el.raan_rad, axis=0), 1)[0]
    argp_fit = np.polyfit(t, np.unwrap(el.argp_rad, axis=0), 1)[0]
    np.testing.assert_allclose(raan_fit, raan_dot, rtol=0.01)
    np.testing.assert_allclose(argp_fit, argp_dot, rtol=0.01)
    # and the drift is real: 10-63 deg of RAAN, 32-103 deg of argp over the 10 days
    assert np.all(np.abs(raan_fit * 10 * DAY_S) > np.radians(5))
    assert np.all(np.abs(argp_fit * 10 * DAY_S) > np.radians(5))


def test_kernels_callable_from_njit():
    """The compiled simulation step calls the kernels from its own njit code."""

    @njit
    def user_step(r_i, v_i, mass_kg, dt_s):
        n = r_i.shape[0]
        z = np.zeros((n, 3))
        coe = np.empty(6)
        orbit.orbit_rk4_step(r_i, v_i, mass_kg, np.zeros(n), z, z, np.zeros(n), dt_s, ZONAL_J6,
                             MU_EARTH_M3_S2, r_i, v_i, mass_kg)
        orbit.state_to_elements_k(r_i[0], v_i[0], MU_EARTH_M3_S2, coe)
        return coe[0], orbit.solve_kepler_k(1.0, 0.5)

    r0, v0 = _leo_batch()
    a_m, e_anom = user_step(r0.copy(), v0.copy(), np.ones(r0.shape[0]), 1.0)
    assert abs(a_m / 7e6 - 1) < 1e-2
    assert abs(e_anom - 0.5 * np.sin(e_anom) - 1.0) < _kepler_tol(1.0)
