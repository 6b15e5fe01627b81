"""Thrusters: force, torque and flow by hand; validation; rocket-equation burns with the RK4."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from cubesat_env import orbit, propulsion
from cubesat_env.constants import G0_M_S2

# Two thrusters: #0 at +x pushing +y, #1 at +y pushing -z.
R_THR_B = np.array([[0.05, 0.0, 0.0], [0.0, 0.05, 0.0]])
DIR_THR_B = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
THRUST_N = np.array([0.1, 0.2])
ISP_S = np.array([200.0, 100.0])


def _wrench(sigma, r=R_THR_B, d=DIR_THR_B, t=THRUST_N, isp=ISP_S):
    sigma = np.ascontiguousarray(sigma, dtype=np.float64)
    n = sigma.shape[0]
    force_b, torque_b, mdot = np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    propulsion.thruster_wrench(sigma, r, d, t, isp, force_b, torque_b, mdot)
    return force_b, torque_b, mdot


EPS = np.finfo(float).eps


def test_force_torque_mdot_by_hand():
    sigma = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.5], [0.0, 0.0]])
    force_b, torque_b, mdot = _wrench(sigma)
    # #0: F = (0, 0.1, 0), tau = (0.05, 0, 0) x (0, 0.1, 0) = (0, 0, 0.005)
    # #1: F = (0, 0, -0.2), tau = (0, 0.05, 0) x (0, 0, -0.2) = (-0.01, 0, 0)
    # a few products and sums of 0.1..0.2 N forces: a few EPS of 0.2 N (0.01 N m)
    np.testing.assert_allclose(force_b, [[0, 0.1, 0], [0, 0, -0.2], [0, 0.1, -0.1], [0, 0, 0]],
                               rtol=0, atol=4 * EPS * 0.2)
    np.testing.assert_allclose(torque_b, [[0, 0, 0.005], [-0.01, 0, 0], [-0.005, 0, 0.005],
                                          [0, 0, 0]], rtol=0, atol=32 * EPS * 0.01)
    mdot0 = 0.1 / (G0_M_S2 * 200.0)
    mdot1 = 0.2 / (G0_M_S2 * 100.0)
    np.testing.assert_allclose(mdot, [mdot0, mdot1, mdot0 + 0.5 * mdot1, 0.0], rtol=64 * EPS)
    assert propulsion.exhaust_velocity(220.0) == pytest.approx(220.0 * 9.80665, rel=4 * EPS)


def test_random_configuration_matches_numpy_sums():
    rng = np.random.default_rng(3)
    n, p = 16, 8
    r = rng.normal(0.0, 0.1, (p, 3))
    d = rng.normal(size=(p, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = rng.uniform(0.01, 1.0, p)
    isp = rng.uniform(50.0, 300.0, p)
    sigma = rng.uniform(0.0, 1.0, (n, p))
    force_b, torque_b, mdot = _wrench(sigma, r, d, t, isp)
    # sums of p = 8 terms with cancellation: p EPS of the sum of magnitudes, not of the result
    f_scale = sigma @ t
    assert np.all(np.abs(force_b - sigma @ (t[:, None] * d)) <= 4 * p * EPS * f_scale[:, None])
    assert np.all(np.abs(torque_b - sigma @ np.cross(r, t[:, None] * d))
                  <= 8 * p * EPS * np.abs(r).max() * f_scale[:, None])
    np.testing.assert_allclose(mdot, sigma @ (t / (G0_M_S2 * isp)), rtol=4 * p * EPS)  # > 0
    # the precomputed-columns path gives the same numbers
    cols = propulsion.thruster_columns(r, d, t, isp)
    f2, t2, m2 = np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    propulsion.thruster_wrench_from_columns(sigma, *cols, f2, t2, m2)
    np.testing.assert_array_equal(f2, force_b)
    np.testing.assert_array_equal(t2, torque_b)
    np.testing.assert_array_equal(m2, mdot)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(dir_thr_b=[[0.0, 1.0, 0.0], [0.0, 0.0, -1.1]]), r"dir_thr_b\[1\].*not a unit"),
        (dict(isp_s=[200.0, 0.0]), r"isp_s\[1\].*> 0"),
        (dict(isp_s=[-5.0, 100.0]), r"isp_s\[0\].*> 0"),
        (dict(thrust_n=[-0.1, 0.2]), r"thrust_n\[0\].*>= 0"),
        (dict(thrust_n=[0.1, 0.2, 0.3]), r"thrust_n must have shape \(2,\)"),
        (dict(r_thr_b=[0.0, 0.0, 0.0]), r"r_thr_b must have shape \(P, 3\)"),
        (dict(dir_thr_b=[[0.0, 1.0], [0.0, 1.0]]), r"dir_thr_b must have shape \(2, 3\)"),
        (dict(isp_s=[np.nan, 100.0]), "isp_s must be finite"),
    ],
)
def test_validate_thrusters_rejects(kwargs, match):
    args = dict(r_thr_b=R_THR_B, dir_thr_b=DIR_THR_B, thrust_n=THRUST_N, isp_s=ISP_S)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        propulsion.validate_thrusters(**args)


def test_validate_thrusters_accepts_and_converts():
    r, d, t, isp = propulsion.validate_thrusters(R_THR_B.tolist(), DIR_THR_B, [1, 2], [200, 100])
    assert r.dtype == d.dtype == t.dtype == isp.dtype == np.float64
    assert r.flags.c_contiguous and t.shape == (2,)


@pytest.mark.parametrize(
    "sigma, n_sc, match",
    [
        ([[0.5, 1.2]], None, r"\[0, 1\].*sigma\[0, 1\] = 1.2"),
        ([[-0.1, 0.0]], None, r"\[0, 1\]"),
        ([0.5, 0.5], None, r"shape \(N, 2\), got \(2,\)"),
        ([[0.5, 0.5, 0.5]], None, r"shape \(N, 2\), got \(1, 3\)"),
        ([[0.5, 0.5]], 3, r"shape \(3, 2\), got \(1, 2\)"),
        ([[np.nan, 0.5]], None, "finite"),
    ],
)
def test_validate_sigma_rejects(sigma, n_sc, match):
    with pytest.raises(ValueError, match=match):
        propulsion.validate_sigma(sigma, 2, n_sc)


def test_validate_sigma_accepts_duty_cycles():
    s = propulsion.validate_sigma([[0.0, 1.0], [0.25, 0.75]], 2, 2)
    assert s.shape == (2, 2) and s.dtype == np.float64


# ------------------------------------------------------------------------------------------
# burns with the orbit integrator in free space (mu = 0)
# ------------------------------------------------------------------------------------------
# One thruster through the centre of mass along body +x; attitude identity, so force_i =
# force_b. T = 1 N, Isp = 220 s, m0 = 4 kg, dry 3 kg: burn-out after 2157.46 s.
T_N, ISP, M0, M_DRY = 1.0, 220.0, 4.0, 3.0
VE = ISP * G0_M_S2


def _burn_inputs(n, sigma_value=1.0):
    sigma = np.full((n, 1), sigma_value)
    force_b, _, mdot = _wrench(sigma, np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0]]),
                               np.array([T_N]), np.array([ISP]))
    r = np.zeros((n, 3))
    r[:, 0] = 1.0e7
    return r, np.zeros((n, 3)), np.full(n, M0), np.full(n, M_DRY), force_b, mdot


def _steps(r, v, m, dry, force_i, mdot, dt_s, n_steps):
    z = np.zeros_like(r)
    orbit.orbit_rk4_propagate(r, v, m, dry, z, force_i, mdot, dt_s, n_steps, False, 0.0, r, v,
                              m)


def test_mdot_is_thrust_over_g0_isp():
    *_, mdot = _burn_inputs(1)
    assert mdot[0] == pytest.approx(T_N / (G0_M_S2 * ISP), rel=4 * EPS)


def test_partial_burn_matches_rocket_equation_and_position():
    """Burn 1000 s (no burn-out): dv = Isp g0 ln(m0/m1), and x(t) of the constant-flow rocket."""
    r, v, m, dry, force_i, mdot = _burn_inputs(1)
    _steps(r, v, m, dry, force_i, mdot, 1.0, 1000)
    m1 = M0 - mdot[0] * 1000.0
    assert m[0] == pytest.approx(m1, rel=4 * 1000 * EPS)  # linear in t: N EPS over 1000 steps
    dv_ref = VE * np.log(M0 / m1)
    assert abs(v[0, 0] / dv_ref - 1.0) < 1e-6  # measured 4e-13 (round-off)
    x_ref = VE * (1000.0 + m1 / mdot[0] * np.log(m1 / M0))
    assert abs((r[0, 0] - 1.0e7) / x_ref - 1.0) < 1e-6
    assert np.all(v[0, 1:] == 0.0)


def test_burn_to_depletion_rocket_equation_and_dry_mass_floor():
    """Fire for 3000 s at dt = 1 s; propellant runs out inside a step (t_b = 2157.46 s)."""
    r, v, m, dry, force_i, mdot = _burn_inputs(1)
    t_burn = (M0 - M_DRY) / mdot[0]
    assert t_burn % 1.0 != 0.0  # burn-out falls inside a step
    masses = []
    for _ in range(3000):
        _steps(r, v, m, dry, force_i, mdot, 1.0, 1)
        masses.append(m[0])
    assert min(masses) >= M_DRY
    assert m[0] == M_DRY
    dv_ref = VE * np.log(M0 / M_DRY)
    assert abs(v[0, 0] / dv_ref - 1.0) < 1e-6  # measured 4e-13 (round-off)
    # position: rocket law up to burn-out, then coasting at dv_ref
    x_burn = VE * (t_burn + M_DRY / mdot[0] * np.log(M_DRY / M0))
    x_ref = x_burn + dv_ref * (3000.0 - t_burn)
    assert abs((r[0, 0] - 1.0e7) / x_ref - 1.0) < 1e-9


def test_no_thrust_in_a_step_that_starts_at_dry_mass():
    r, v, m, dry, force_i, mdot = _burn_inputs(1)
    m[:] = M_DRY
    v[:] = [1.0, 2.0, 3.0]
    _steps(r, v, m, dry, force_i, mdot, 10.0, 5)
    np.testing.assert_array_equal(v, [[1.0, 2.0, 3.0]])
    assert m[0] == M_DRY


def test_duty_cycle_gives_same_dv_per_propellant():
    """sigma = 0.25 scales F and mdot alike: same ve, so the same dv for the same propellant."""
    r, v, m, dry, force_i, mdot = _burn_inputs(2, 0.25)
    _steps(r, v, m, dry, force_i, mdot, 2.0, 5000)  # 10000 s: burn-out at 8629.9 s
    assert np.all(m == M_DRY)
    # RK4 on ln(m0 / m) (exact to its truncation, O((mdot dt / m)^4) ~ 1e-18 per step) plus
    # rounding over 5000 steps
    np.testing.assert_allclose(v[:, 0], VE * np.log(M0 / M_DRY), rtol=4 * 5000 * EPS)


# ------------------------------------------------------------------------------------------
# allocation (eqs 75-76)
# ------------------------------------------------------------------------------------------
# Three thrusters giving positive torques about x, y, z (0.01 N m each at full thrust), plus
# their three opposites.
_R6 = np.array([[0, 0.1, 0], [0, 0, 0.1], [0.1, 0, 0], [0, -0.1, 0], [0, 0, -0.1], [-0.1, 0, 0]],
               dtype=np.float64)
_D6 = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0], [0, 1, 0]],
               dtype=np.float64)
_T6 = np.full(6, 0.1)


def test_allocation_exact_when_inside_bounds():
    torque_desired = np.array([0.002, 0.005, 0.009])
    sigma = propulsion.allocate_thrusters_pinv(torque_desired, _R6[:3], _D6[:3], _T6[:3])
    np.testing.assert_allclose(sigma, [0.2, 0.5, 0.9], rtol=0, atol=16 * EPS)  # pinv, cond 1
    _, torque_b, _ = _wrench(sigma[None, :], _R6[:3], _D6[:3], _T6[:3], np.full(3, 100.0))
    np.testing.assert_allclose(torque_b[0], torque_desired, rtol=0, atol=16 * EPS * 0.01)


def test_allocation_clips_to_unit_interval_as_the_seed_does():
    torque_desired = np.array([[0.004, -0.002, 0.05]])  # z beyond the 0.01 N m available
    sigma = propulsion.allocate_thrusters_pinv(torque_desired, _R6, _D6, _T6)
    assert sigma.shape == (1, 6)
    assert np.all((sigma >= 0.0) & (sigma <= 1.0))
    # minimum norm splits each axis over an opposed pair (+/- halves); the clip keeps the +
    np.testing.assert_allclose(sigma[0], [0.2, 0.0, 1.0, 0.0, 0.1, 0.0], rtol=0, atol=16 * EPS)


def test_kernels_callable_from_njit():
    @njit
    def user(sigma, r, d, t, isp):
        n = sigma.shape[0]
        f, tq, md = np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
        propulsion.thruster_wrench(sigma, r, d, t, isp, f, tq, md)
        return md.sum()

    assert user(np.ones((2, 2)), R_THR_B, DIR_THR_B, THRUST_N, ISP_S) > 0.0
