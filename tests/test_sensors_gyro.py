"""Rate gyro: Allan-deviation recovery of the Farrenkopf parameters, the exact discrete noise
terms, deterministic errors, saturation, quantisation; and the Allan helper itself."""

import math

import numpy as np
import pytest
from numba import njit

from cubesat_env import rng
from cubesat_env import sensors as S
from cubesat_env.analysis import allan_variance, fit_arw_rrw, log_spaced_m


@njit(cache=True)
def _run_static(omega, p, st, states, dt, n_steps, hist, bias_hist):
    """Call the batched gyro kernel n_steps times at t = k dt (compiled loop, as an env would)."""
    n = omega.shape[0]
    out = np.empty((n, 3))
    valid = np.empty(n, dtype=np.bool_)
    t = np.empty(n)
    for k in range(n_steps):
        t[:] = k * dt
        S.gyro_sample_batch(p, st, states, t, omega, out, valid)
        hist[:, :, k] = out
        bias_hist[:, :, k] = st.bias_rad_s


def _simulate(cfg, n_lanes, n_steps, seed, omega=(0.0, 0.0, 0.0), dt=None):
    p = S.gyro_params(cfg, n_lanes)
    states = rng.seed_states(seed, n_lanes)
    st = S.gyro_state(p, states)
    hist = np.empty((n_lanes, 3, n_steps))
    bias_hist = np.empty((n_lanes, 3, n_steps))
    om = np.ascontiguousarray(np.broadcast_to(np.asarray(omega, float), (n_lanes, 3)))
    _run_static(om, p, st, states,
                cfg.period_s if dt is None else dt, n_steps, hist, bias_hist)
    return hist, bias_hist


def test_allan_deviation_recovers_arw_and_rrw():
    """A static gyro for 4 h at 10 Hz (16 lanes x 3 axes = 48 independent series).

    MEMS values: sigma_v = 1e-4 rad/s^0.5 (0.34 deg/h^0.5), sigma_u = 1e-6 rad/s^1.5. The
    ARW and RRW asymptotes cross at tau = sqrt(3) sigma_v / sigma_u = 173 s; we fit
    sigma^2 = sigma_v^2/tau + sigma_u^2 tau/3 over tau = 0.1 s .. 1440 s (the -1/2 slope
    below ~50 s, the +1/2 slope above ~500 s; m <= L/10 keeps >= 10 clusters per series).
    Over 10 seeds the estimator spread is 0.2 % (sigma_v) and ~2.5 % (sigma_u): 10 % is
    > 4 sigma for sigma_u. Also read sigma_v directly at tau = 1 s: sigma(1 s) = sigma_v (RRW
    adds 1.7e-5 relative there).
    """
    sv, su, dt = 1.0e-4, 1.0e-6, 0.1
    cfg = S.GyroConfig(period_s=dt, sigma_v_rad_per_sqrt_s=sv, sigma_u_rad_per_s_sqrt_s=su,
                       lsb_rad_s=0.0, max_rate_rad_s=math.inf)
    n_steps = int(4 * 3600 / dt)
    hist, _ = _simulate(cfg, 16, n_steps, seed=2024)
    y = hist.reshape(-1, n_steps)
    tau, avar = allan_variance(y, dt, log_spaced_m(n_steps, 10, 0.1))
    ev, eu = fit_arw_rrw(tau, avar)
    assert abs(ev / sv - 1.0) < 0.10, ev
    assert abs(eu / su - 1.0) < 0.10, eu
    # slope reading at tau = 1 s
    i1 = int(np.argmin(np.abs(tau - 1.0)))
    assert tau[i1] == pytest.approx(1.0)
    assert abs(np.sqrt(avar[:, i1].mean()) / sv - 1.0) < 0.02


def test_allan_variance_of_white_noise():
    """Independent check of the helper: white rate noise of std s has sigma^2(m) = s^2 / m."""
    states = rng.seed_states(5, 20)
    x = np.empty((20, 20000))
    rng.fill_normal(states, x)
    tau, avar = allan_variance(3.0 * x, 0.5, [1, 4, 16, 64])
    np.testing.assert_allclose(tau, [0.5, 2.0, 8.0, 32.0])
    # 20 x 20000 samples: relative s.e. < 2 % even at m = 64; 6 % bound
    np.testing.assert_allclose(avar.mean(axis=0), 9.0 / np.array([1, 4, 16, 64]), rtol=0.06)
    with pytest.raises(ValueError, match="m must lie"):
        allan_variance(x, 0.5, [0])


def test_exact_discrete_noise_terms():
    """Bias increments have variance sigma_u^2 dt; the output minus the interval-mean bias
    has variance sigma_v^2/dt + sigma_u^2 dt/12 (Crassidis & Junkins ch. 7). 1000 lanes x 100
    samples x 3 axes = 300k values: variance s.e. 0.26 %; 3 % bound."""
    sv, su, dt = 2.0e-4, 5.0e-4, 0.5  # sigma_u large so the dt/12 term is 25 % of the total
    cfg = S.GyroConfig(period_s=dt, sigma_v_rad_per_sqrt_s=sv, sigma_u_rad_per_s_sqrt_s=su,
                       lsb_rad_s=0.0, max_rate_rad_s=math.inf)
    hist, bias = _simulate(cfg, 1000, 101, seed=7)
    db = np.diff(bias, axis=2)[:, :, 1:]  # increments between samples (k >= 1)
    assert np.var(db) / (su**2 * dt) == pytest.approx(1.0, abs=0.03)
    mid = 0.5 * (bias[:, :, 1:] + bias[:, :, :-1])
    resid = hist[:, :, 1:] - mid
    expected = sv**2 / dt + su**2 * dt / 12.0
    assert np.var(resid) / expected == pytest.approx(1.0, abs=0.03)
    # per-axis covariance diagonal within 5 %, off-diagonal correlation < 0.02 (s.e. 0.002)
    r = resid.transpose(0, 2, 1).reshape(-1, 3)
    c = np.cov(r.T)
    np.testing.assert_allclose(np.diag(c), expected, rtol=0.05)
    corr = c / np.sqrt(np.outer(np.diag(c), np.diag(c)))
    assert np.max(np.abs(corr - np.eye(3))) < 0.02


def test_deterministic_errors_exact_with_noise_off():
    """(I + S)(I + [theta x]) omega + b exactly when sigma_v = sigma_u = 0, no quantisation."""
    s = np.array([0.01, -0.02, 0.005])
    th = np.array([1e-3, -2e-3, 5e-4])
    b = np.array([1e-3, 2e-3, -3e-3])
    cfg = S.GyroConfig(sigma_v_rad_per_sqrt_s=0.0, sigma_u_rad_per_s_sqrt_s=0.0, bias_rad_s=b,
                       scale_factor=s, misalignment_rad=th, lsb_rad_s=0.0)
    p = S.gyro_params(cfg, 1)
    st = S.gyro_state(p, rng.seed_states(1, 1))
    w = np.array([0.1, -0.2, 0.3])
    out, valid = S.gyro_sample(p, st, rng.seed_states(2, 1), 0.0, w)
    tx = np.array([[0, -th[2], th[1]], [th[2], 0, -th[0]], [-th[1], th[0], 0]])
    expected = np.diag(1 + s) @ (np.eye(3) + tx) @ w + b
    assert valid[0]
    # two 3x3 products on |w| <= 0.3 rad/s: a few EPS of 0.3 (the former 1e-16 was ~2 ulp)
    np.testing.assert_allclose(out[0], expected, rtol=0, atol=16 * np.finfo(float).eps * 0.3)


def test_saturation_and_quantisation():
    lsb, wmax = 1e-3, 2.0
    cfg = S.GyroConfig(sigma_v_rad_per_sqrt_s=1e-3, sigma_u_rad_per_s_sqrt_s=0.0, lsb_rad_s=lsb,
                       max_rate_rad_s=wmax)
    n = 500
    p = S.gyro_params(cfg, n)
    st = S.gyro_state(p, rng.seed_states(3, n))
    w = np.column_stack([np.linspace(-1.5, 1.5, n), np.full(n, 5.0), np.full(n, -5.0)])
    out, _ = S.gyro_sample(p, st, rng.seed_states(4, n), 0.0, w)
    np.testing.assert_array_equal(out[:, 1], wmax)
    np.testing.assert_array_equal(out[:, 2], -wmax)
    q = out[:, 0] / lsb
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)  # integer multiples of the LSB
    # quantisation + noise: |error| <= lsb/2 + 6 noise std (noise std sigma_v/sqrt(dt))
    assert np.max(np.abs(out[:, 0] - w[:, 0])) < lsb / 2 + 6 * 1e-3 / math.sqrt(0.1)


def test_turn_on_bias_distribution():
    cfg = S.GyroConfig(bias_rad_s=(1e-3, 0.0, -1e-3), bias_std_rad_s=(1e-4, 2e-4, 3e-4))
    p = S.gyro_params(cfg, 20000)
    st = S.gyro_state(p, rng.seed_states(11, 20000))
    # 20k samples: mean s.e. 0.7 % of std, variance s.e. 1 %; 5 sigma bounds
    np.testing.assert_allclose(st.bias_rad_s.mean(axis=0), cfg.bias_rad_s,
                               atol=5 * 3e-4 / math.sqrt(20000))
    np.testing.assert_allclose(st.bias_rad_s.std(axis=0), cfg.bias_std_rad_s, rtol=0.05)


def test_elapsed_dt_when_caller_is_slower():
    """Called every 0.25 s, a 0.1 s gyro samples at every call and walks its bias by
    sigma_u sqrt(0.25 s) (the elapsed time, not the nominal period)."""
    su = 1e-3
    cfg = S.GyroConfig(period_s=0.1, sigma_v_rad_per_sqrt_s=0.0, sigma_u_rad_per_s_sqrt_s=su,
                       lsb_rad_s=0.0)
    _, bias = _simulate(cfg, 1000, 41, seed=9, dt=0.25)
    db = np.diff(bias, axis=2)
    assert np.var(db) / (su**2 * 0.25) == pytest.approx(1.0, abs=0.03)
