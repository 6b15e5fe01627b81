"""Magnetorquers: m x B geometry, the seed's example, limits, the exact first-order coil lag."""

from fractions import Fraction

import numpy as np
import pytest
from numba import njit
from scipy.integrate import quad

from cubesat_env.actuators import magnetorquers as MT
from cubesat_env.actuators import stack_params

EPS = np.finfo(float).eps  # float64 unit roundoff x 2

# Seed 001 section 6 example: 84 turns, 0.02 m^2, 0.04 A, |B| = 40 000 nT.
SEED = dict(turns=84, area_m2=0.02, max_current_a=0.04, resistance_ohm=25.0)


def _step(cfg, cmd, mag_b_t, dt_s, state=None, mode="dipole"):
    cmd = np.atleast_2d(cmd)
    return MT.magnetorquer_step(cfg.params(cmd.shape[0]), cmd, np.atleast_2d(mag_b_t), dt_s,
                                state, mode)


def _exact_dot(a, b):
    """a . b of float vectors in exact rational arithmetic (no rounding in the check)."""
    return float(sum(Fraction(float(x)) * Fraction(float(y)) for x, y in zip(a, b)))


def test_torque_perpendicular_to_field_to_machine_precision():
    rng = np.random.default_rng(11)
    n = 4000
    axes = rng.normal(size=(4, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    cfg = MT.MagnetorquerConfig(axes_b=axes, dipole_per_amp_am2_a=[1.3, 0.7, 2.1, 1.0],
                                max_current_a=0.2, resistance_ohm=20.0)
    cmd = rng.uniform(-1.0, 1.0, (n, 4))
    mag = rng.normal(0.0, 3e-5, (n, 3))
    # half the cases with the dipole within 1e-9..1e-2 rad of the field (worst for rounding)
    m_b = cmd @ (cfg.dipole_limit_am2[:, None] * axes)
    k = n // 2
    perp = rng.normal(size=(k, 3))
    perp -= (perp * m_b[:k]).sum(1, keepdims=True) * m_b[:k] / (m_b[:k] ** 2).sum(1,
                                                                                    keepdims=True)
    perp /= np.linalg.norm(perp, axis=1, keepdims=True)
    ang = 10.0 ** rng.uniform(-9, -2, (k, 1))
    mag[:k] = 4e-5 * (m_b[:k] / np.linalg.norm(m_b[:k], axis=1, keepdims=True) * np.cos(ang)
                      + perp * np.sin(ang))
    out = _step(cfg, cmd, mag, 0.1, mode="normalized")
    ratio = np.array([abs(_exact_dot(t, b)) / (np.linalg.norm(t) * np.linalg.norm(b))
                      for t, b in zip(out.torque_b, mag)])
    # and the dipole the torque is made of: tau . m = 0 as well
    ratio_m = np.array([abs(_exact_dot(t, m)) / (np.linalg.norm(t) * np.linalg.norm(m))
                        for t, m in zip(out.torque_b, out.dipole_b)])
    # a cross product rounded componentwise is normal to its factors to ~3 EPS relative
    # (measured 1.3e-16; a plain cross of the full field, as before the fix: 3e-8)
    assert ratio.max() < 8 * EPS, ratio.max()
    assert ratio_m.max() < 8 * EPS, ratio_m.max()


def test_seed_example_magnitude():
    cfg = MT.MagnetorquerConfig(**SEED)
    mag = np.array([[0.0, 0.0, 40_000e-9]])
    out = _step(cfg, [[1.0, 0.0, 0.0]], mag, 1.0, mode="normalized")
    m = 84 * 0.02 * 0.04  # 0.0672 A m^2 (eq 65)
    np.testing.assert_allclose(out.dipole_b[0], [m, 0.0, 0.0], rtol=8 * EPS)
    np.testing.assert_allclose(out.current_a[0], [0.04, 0.0, 0.0], rtol=8 * EPS)
    tau = np.linalg.norm(out.torque_b[0])
    assert tau == pytest.approx(m * 40_000e-9, rel=8 * EPS)  # 2.688e-6 N m
    # the seed quotes "about 3.0e-6 N m": 2.69e-6 rounds to it (within 11 %)
    assert abs(tau / 3.0e-6 - 1.0) < 0.11
    np.testing.assert_allclose(out.torque_b[0], [0.0, -m * 40_000e-9, 0.0], rtol=8 * EPS,
                               atol=8 * EPS * m * 40_000e-9)
    assert out.power_w[0] == pytest.approx(0.04**2 * 25.0, rel=8 * EPS)


def test_eq67_matrix_form_for_body_aligned_coils():
    """Montalvo eq 67: [L, M, N] = n A [[0, Bz, -By], [-Bz, 0, Bx], [By, -Bx, 0]] i."""
    rng = np.random.default_rng(2)
    cfg = MT.MagnetorquerConfig(**SEED)
    gain = 84 * 0.02
    for _ in range(50):
        i_cmd = rng.uniform(-0.04, 0.04, 3)
        bx, by, bz = rng.normal(0.0, 3e-5, 3)
        out = _step(cfg, gain * i_cmd, [bx, by, bz], 0.5)
        s = np.array([[0.0, bz, -by], [-bz, 0.0, bx], [by, -bx, 0.0]])
        # a cross product: components cancel, so rounding scales with gain |B| |i|
        np.testing.assert_allclose(out.torque_b[0], gain * s @ i_cmd, rtol=0,
                                   atol=64 * EPS * gain * np.abs(s).max() * np.abs(i_cmd).max())
        np.testing.assert_allclose(out.current_a[0], i_cmd, rtol=8 * EPS)


@pytest.mark.parametrize("tau_s", [0.0, 0.3])
def test_limits_respected(tau_s):
    rng = np.random.default_rng(5)
    # coil 0 current-limited (n A i_max = 0.05 < 0.08); coil 1 dipole-limited (0.2 > 0.1)
    cfg = MT.MagnetorquerConfig(axes_b=[[1, 0, 0], [0, 1, 0]], dipole_per_amp_am2_a=[0.5, 2.0],
                                max_current_a=0.1, max_dipole_am2=[0.08, 0.1],
                                resistance_ohm=[10.0, 40.0], tau_s=tau_s)
    np.testing.assert_allclose(cfg.dipole_limit_am2, [0.05, 0.1], rtol=8 * EPS)
    n = 500
    state = np.zeros((n, 2))
    for _ in range(40):
        cmd = rng.normal(0.0, 1.0, (n, 2))  # mostly far beyond the limits
        out = _step(cfg, cmd, rng.normal(0, 3e-5, (n, 3)), 0.1, state)
        state = out.m_coil_am2
        assert np.all(np.abs(out.current_a) <= 0.1 * (1 + 4 * EPS))
        assert np.all(np.abs(state) <= cfg.dipole_limit_am2 * (1 + 4 * EPS))
        assert np.all(np.abs(out.dipole_b[:, :2]) <= cfg.dipole_limit_am2 * (1 + 4 * EPS))
        # power: never above the full-current loss of both coils
        assert np.all(out.power_w <= (0.1**2 * 10.0 + 0.05**2 * 40.0) * (1 + 16 * EPS))
    # the limits are reached: a large command gives exactly the limit (tau = 0)
    if tau_s == 0.0:
        out = _step(cfg, [[5.0, -5.0]], [0.0, 0.0, 1e-5], 0.1)
        np.testing.assert_allclose(out.current_a[0], [0.1, -0.05], rtol=8 * EPS)
        out_n = _step(cfg, [[1.0, -0.5]], [0.0, 0.0, 1e-5], 0.1, mode="normalized")
        np.testing.assert_allclose(out_n.dipole_b[0, :2], [0.05, -0.05], rtol=8 * EPS)


def test_first_order_lag_matches_the_analytic_exponential():
    tau, dt, m_cmd = 0.25, 0.05, 0.03
    cfg = MT.MagnetorquerConfig(dipole_per_amp_am2_a=0.5, max_current_a=0.1,
                                resistance_ohm=12.0, tau_s=tau)
    mag = np.array([[0.0, 2e-5, 0.0]])
    state = np.zeros((1, 3))
    mean_dipole, energy_j = [], []
    for _ in range(40):
        out = _step(cfg, [[m_cmd, 0.0, 0.0]], mag, dt, state)
        state = out.m_coil_am2
        mean_dipole.append(out.dipole_b[0, 0])
        energy_j.append(out.power_w[0] * dt)
    t = dt * np.arange(1, 41)
    m_exact = m_cmd * (1.0 - np.exp(-t / tau))
    assert abs(state[0, 0] / m_exact[-1] - 1.0) < 4 * 40 * EPS  # exact per step: N EPS
    # step means: integral of m(t) over each step / dt (analytic), and i^2 R by quadrature
    integral = m_cmd * (t - tau * (1.0 - np.exp(-t / tau)))
    step_int = np.diff(np.concatenate([[0.0], integral]))
    # the reference differences a cumulative integral: its rounding is EPS of the integral
    np.testing.assert_allclose(np.array(mean_dipole) * dt, step_int, rtol=0,
                               atol=64 * EPS * np.abs(integral).max())

    def p_of_t(s):
        i = m_cmd * (1.0 - np.exp(-s / tau)) / 0.5
        return i * i * 12.0

    e_ref = [quad(p_of_t, a, a + dt, epsabs=0, epsrel=1e-13)[0] for a in t - dt]
    np.testing.assert_allclose(energy_j, e_ref, rtol=1e-11)
    # the torque is the step-mean dipole x B
    np.testing.assert_allclose(out.torque_b[0], np.cross(out.dipole_b[0], mag[0]), rtol=8 * EPS,
                               atol=8 * EPS * np.abs(out.dipole_b[0]).max() * 2e-5)


def test_lag_release_and_reversal_is_exponential():
    """From +m to -m: m(t) = -m + 2 m exp(-t / tau), sampled at arbitrary steps."""
    tau = 0.4
    cfg = MT.MagnetorquerConfig(dipole_per_amp_am2_a=1.0, max_current_a=0.2,
                                resistance_ohm=1.0, tau_s=tau, axes_b=[[0, 0, 1]])
    state = np.array([[0.2]])
    t = 0.0
    for dt in [0.01, 0.3, 0.07, 1.1]:
        state = _step(cfg, [[-1.0]], [1e-5, 0, 0], dt, state, "normalized").m_coil_am2
        t += dt
        # the value crosses zero: rounding scales with the 0.2 A m^2 amplitude
        assert state[0, 0] == pytest.approx(-0.2 + 0.4 * np.exp(-t / tau), rel=0,
                                            abs=16 * EPS * 0.2)


def test_batch_matches_element_kernel_and_stack_params():
    rng = np.random.default_rng(9)
    a = MT.MagnetorquerConfig(**SEED, tau_s=0.2)
    b = MT.MagnetorquerConfig(dipole_per_amp_am2_a=3.0, max_current_a=0.05,
                              resistance_ohm=50.0, max_dipole_am2=0.1)
    p = stack_params([a.params(2), b.params(1)])
    assert p.axes_b.shape == (3, 3, 3) and p.max_dipole_am2[2, 0] == pytest.approx(0.1)
    cmd = rng.normal(0, 0.1, (3, 3))
    mag = rng.normal(0, 3e-5, (3, 3))
    state0 = rng.uniform(-0.05, 0.05, (3, 3))
    out = MT.magnetorquer_step(p, cmd, mag, 0.1, state0)
    for n in range(3):
        st = state0[n].copy()
        dip, tq, cur = np.empty(3), np.empty(3), np.empty(3)
        pw = MT.magnetorquer_k(cmd[n], MT.MTQ_CMD_DIPOLE, *(f[n] for f in p), 0.1, mag[n], st,
                               dip, tq, cur)
        np.testing.assert_array_equal(out.torque_b[n], tq)
        np.testing.assert_array_equal(out.m_coil_am2[n], st)
        assert out.power_w[n] == pw
    np.testing.assert_array_equal(state0, state0.copy())  # the front end does not mutate


def test_kernel_callable_from_njit():
    @njit
    def user(cmd, axes, g, r, imax, mmax, tau, mag, st):
        dip, tq, cur = np.empty(3), np.empty(3), np.empty(3)
        return MT.magnetorquer_k(cmd, MT.MTQ_CMD_NORMALIZED, axes, g, r, imax, mmax, tau, 0.1,
                                 mag, st, dip, tq, cur)

    p = MT.MagnetorquerConfig(**SEED).params(1)
    pw = user(np.ones(3), *(f[0] for f in p), np.array([0, 0, 4e-5]), np.zeros(3))
    assert pw == pytest.approx(3 * 0.04**2 * 25.0, rel=16 * EPS)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(turns=0), r"turns\[0\] = 0.0 outside the allowed range \(0, inf\)"),
        (dict(area_m2=-0.1), r"area_m2\[0\] = -0.1 outside the allowed range \(0, inf\)"),
        (dict(dipole_per_amp_am2_a=1.0), "either turns and area_m2, or dipole_per_amp"),
        (dict(turns=None), "turns and area_m2 must be given together"),
        (dict(max_current_a=[0.1, 0.0, 0.1]), r"max_current_a\[1\] = 0.0 outside"),
        (dict(resistance_ohm=-1.0), r"resistance_ohm\[0\] = -1.0 outside .*\[0, inf\)"),
        (dict(tau_s=-0.1), r"tau_s\[0\] = -0.1 outside"),
        (dict(max_dipole_am2=0.0), r"max_dipole_am2\[0\] = 0.0 outside"),
        (dict(tau_s=[0.1, 0.2]), r"tau_s must be a scalar or have shape \(3,\)"),
        (dict(axes_b=[[1, 0, 0], [0, 1.1, 0]]), r"axes_b\[1\].*not a unit vector"),
        (dict(axes_b=[1, 0, 0]), r"axes_b must have shape \(K, 3\)"),
        (dict(resistance_ohm=np.nan), "resistance_ohm must be finite"),
    ],
)
def test_config_rejects(kwargs, match):
    args = dict(SEED)
    args.update(kwargs)
    args = {k: v for k, v in args.items() if v is not None}
    with pytest.raises(ValueError, match=match):
        MT.MagnetorquerConfig(**args)


def test_step_rejects_bad_inputs():
    p = MT.MagnetorquerConfig(**SEED).params(2)
    good = dict(cmd=np.zeros((2, 3)), mag_b_t=np.zeros((2, 3)), dt_s=0.1)
    for change, match in [(dict(cmd=np.zeros((1, 3))), r"cmd must have shape \(2, 3\)"),
                          (dict(mag_b_t=np.full((2, 3), np.inf)), "mag_b_t must be finite"),
                          (dict(dt_s=-1.0), r"dt_s = -1.0 outside"),
                          (dict(command_mode="amps"), "unknown command_mode 'amps'"),
                          (dict(cmd=np.full((2, 3), 1.5), command_mode="normalized"),
                           r"\[-1, 1\]")]:
        args = {**good, **change}
        with pytest.raises(ValueError, match=match):
            MT.magnetorquer_step(p, **args)
