"""Magnetometer: calibration errors reproduced exactly, magnetorquer coupling, noise covariance,
duty-cycle phase."""

import numpy as np
import pytest

from cubesat_env import rng
from cubesat_env import sensors as S

B_B = np.array([2.1e-5, -1.3e-5, 3.7e-5])  # a LEO field [T]
# rounding of a few 3x3 products on a ~4e-5 T field: 16 EPS |B| = 1.3e-19 T (the former 1e-20 T
# bound was ~1 EPS |B|, i.e. one rounding)
B_TOL_T = 16 * np.finfo(float).eps * np.abs(B_B).max()


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _one(cfg, t=0.0, mag=B_B, dip=None, seed=1):
    p = S.magnetometer_params(cfg, 1)
    st = S.magnetometer_state(1)
    out, valid = S.magnetometer_sample(p, st, rng.seed_states(seed, 1), t, mag, dip)
    return out[0], bool(valid[0])


def test_bias_scale_misalignment_exact_with_noise_off():
    s = np.array([0.02, -0.01, 0.03])
    th = np.array([2e-3, -1e-3, 4e-3])
    b = np.array([1e-6, -2e-6, 5e-7])
    cfg = S.MagnetometerConfig(noise_std_t=0.0, bias_t=b, scale_factor=s, misalignment_rad=th)
    out, valid = _one(cfg)
    expected = np.diag(1 + s) @ (np.eye(3) + _skew(th)) @ B_B + b
    assert valid
    np.testing.assert_allclose(out, expected, rtol=0, atol=B_TOL_T)


def test_mtq_coupling_appears_only_when_dipole_on():
    rs = np.random.default_rng(0)
    c = rs.normal(scale=1e-7, size=(3, 3))  # T per A m^2 (0.1 uT per A m^2)
    s = np.array([0.01, 0.0, -0.01])
    cfg = S.MagnetometerConfig(noise_std_t=0.0, coupling_t_per_am2=c, scale_factor=s)
    off, _ = _one(cfg, dip=np.zeros(3))
    none, _ = _one(cfg, dip=None)
    dip = np.array([0.2, -0.1, 0.15])
    on, _ = _one(cfg, dip=dip)
    clean = np.diag(1 + s) @ B_B
    np.testing.assert_allclose(off, clean, rtol=0, atol=B_TOL_T)
    np.testing.assert_array_equal(off, none)
    np.testing.assert_allclose(on - off, np.diag(1 + s) @ c @ dip, rtol=0, atol=B_TOL_T)
    assert np.linalg.norm(on - off) > 1e-8


def test_noise_covariance_matches_config():
    """1000 lanes x 100 samples: diagonal within 5 % (s.e. 0.45 %), correlations < 0.02."""
    sig = np.array([1e-7, 2e-7, 5e-8])
    n = 1000
    p = S.magnetometer_params(S.MagnetometerConfig(noise_std_t=sig, period_s=0.1), n)
    st = S.magnetometer_state(n)
    states = rng.seed_states(42, n)
    samples = []
    for k in range(100):
        out, valid = S.magnetometer_sample(p, st, states, 0.1 * k, B_B)
        assert valid.all()
        samples.append(out - B_B)
    e = np.concatenate(samples)
    c = np.cov(e.T)
    np.testing.assert_allclose(np.sqrt(np.diag(c)), sig, rtol=0.05)
    corr = c / np.sqrt(np.outer(np.diag(c), np.diag(c)))
    assert np.max(np.abs(corr - np.eye(3))) < 0.02
    assert np.all(np.abs(e.mean(axis=0)) < 5 * sig / np.sqrt(len(e)))


def test_disabled_gives_invalid_zeros():
    out, valid = _one(S.MagnetometerConfig(enabled=False))
    assert not valid
    np.testing.assert_array_equal(out, 0.0)


def test_mtm_duty_phase():
    """Period 1 s, measure the last 30 %: window [0.7, 1.0) of every cycle."""
    t = np.array([0.0, 0.5, 0.69, 0.71, 0.99, 1.0, 1.5, 1.75, 12.8, -0.2])
    expected = [False, False, False, True, True, False, False, True, True, True]
    np.testing.assert_array_equal(S.mtm_duty_phase(t, 1.0, 0.3), expected)
    assert S.mtm_duty_phase(0.3, 2.0, 1.0)  # fraction 1: always measuring
    assert not S.mtm_duty_phase(1.99, 2.0, 0.0)
    assert S.mtm_duty_phase_k(0.95, 1.0, 0.3)
    with pytest.raises(ValueError, match="measure_fraction"):
        S.mtm_duty_phase(0.0, 1.0, 1.5)
    with pytest.raises(ValueError, match="period_s"):
        S.mtm_duty_phase(0.0, 0.0, 0.5)
