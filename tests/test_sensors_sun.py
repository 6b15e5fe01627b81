"""Sun sensors: no output in umbra, coarse least-squares reconstruction, field-of-view edges,
fine-sensor angles and frames, noise statistics."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cubesat_env import rng
from cubesat_env import sensors as S

EPS = np.finfo(float).eps


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _coarse(cfg, sun_b, nu, seed=0):
    sun_b = np.atleast_2d(sun_b)
    n = sun_b.shape[0]
    p = S.coarse_sun_params(cfg, n)
    st = S.coarse_sun_state(n, p.normals_b.shape[1])
    return S.coarse_sun_sample(p, st, rng.seed_states(seed, n), 0.0, sun_b, nu)


# ------------------------------------------------------------------------------------------
# coarse
# ------------------------------------------------------------------------------------------


def test_coarse_reconstruction_exact_with_three_faces_lit():
    """Noise off, random directions with all three components non-zero (three faces lit):
    least squares recovers s_hat to < 1e-12 (measured ~2e-16)."""
    gen = np.random.default_rng(1)
    s = _unit(gen.normal(size=(2000, 3)))
    s = s[np.min(np.abs(s), axis=1) > 1e-3]
    cfg = S.CoarseSunConfig(noise_std=0.0)
    cur, valid = _coarse(cfg, s * 1.5e11, 1.0)  # unnormalised Sun vector: direction only
    assert valid.all()
    # independent model: I_k = max(0, n_k . s)
    np.testing.assert_allclose(cur, np.maximum(0.0, s @ S.FACE_NORMALS_B.T), atol=8 * EPS)
    est, ok = S.coarse_sun_vector(cur)
    assert ok.all()
    # normal equations of the three lit unit face normals (orthonormal: condition 1) and a
    # normalisation: a few EPS (measured ~1 EPS); 1e-12 = 4500 EPS leaves the tilted case room
    assert np.max(np.linalg.norm(est - s, axis=1)) < 64 * EPS  # cube normals: cond 1


def test_coarse_reconstruction_tilted_normals_and_scale():
    """Eight normals of a pyramid set, partial shadow nu = 0.4, scale-factor error 0:
    the reconstruction is scale-free; still exact to 1e-12 where >= 3 non-coplanar are lit."""
    normals = _unit([[1, 1, 1], [1, -1, 1], [-1, 1, 1], [-1, -1, 1],
                     [1, 1, -1], [1, -1, -1], [-1, 1, -1], [-1, -1, -1]])
    cfg = S.CoarseSunConfig(normals_b=normals, noise_std=0.0)
    gen = np.random.default_rng(2)
    s = _unit(gen.normal(size=(500, 3)))
    cur, valid = _coarse(cfg, s, 0.4)
    np.testing.assert_allclose(cur, 0.4 * np.maximum(0.0, s @ normals.T), atol=8 * EPS)
    est, ok = S.coarse_sun_vector(cur, normals)
    err = np.linalg.norm(est - s, axis=1)
    assert ok.sum() > 400
    assert np.max(err[ok]) < 1e-12


def test_coarse_reconstruction_invalid_when_lit_set_is_degenerate():
    cfg = S.CoarseSunConfig(noise_std=0.0)
    for s in ([1.0, 0, 0], _unit([1.0, 1.0, 0.0])):  # one face lit, two faces lit
        cur, valid = _coarse(cfg, s, 1.0)
        assert valid[0]
        est, ok = S.coarse_sun_vector(cur[0])
        assert not ok
        np.testing.assert_array_equal(est, 0.0)


def test_coarse_no_output_in_umbra():
    cfg = S.CoarseSunConfig(noise_std=0.01)
    s = _unit(np.random.default_rng(3).normal(size=(50, 3)))
    cur, valid = _coarse(cfg, s, 0.0)
    assert not valid.any()
    np.testing.assert_array_equal(cur, 0.0)
    # min_sun_fraction: partial shadow below the threshold is also invalid
    cur, valid = _coarse(S.CoarseSunConfig(min_sun_fraction=0.3), s, 0.2)
    assert not valid.any()
    np.testing.assert_array_equal(cur, 0.0)


def test_coarse_fov_cutoff():
    """60 deg field of view: a sensor 1e-9 rad inside its cone responds, 1e-9 outside reads 0."""
    fov = math.radians(60.0)
    cfg = S.CoarseSunConfig(normals_b=[[0.0, 0.0, 1.0]], fov_half_angle_rad=fov, noise_std=0.0)
    for d, lit in ((-1e-9, True), (1e-9, False)):
        a = fov + d
        cur, _ = _coarse(cfg, [math.sin(a), 0.0, math.cos(a)], 1.0)
        assert (cur[0, 0] > 0) == lit
        if lit:
            assert cur[0, 0] == pytest.approx(math.cos(a), rel=16 * EPS)


def test_coarse_noise_covariance():
    """Six sensors, 1000 lanes x 100 samples: variance per sensor within 5 % (s.e. 0.45 %),
    correlations < 0.02."""
    sig = np.array([0.01, 0.02, 0.005, 0.01, 0.015, 0.01])
    n = 1000
    p = S.coarse_sun_params(S.CoarseSunConfig(noise_std=sig), n)
    st = S.coarse_sun_state(n)
    states = rng.seed_states(8, n)
    s = _unit([0.3, -0.5, 0.8])
    truth = np.maximum(0.0, S.FACE_NORMALS_B @ s)
    e = []
    for k in range(100):
        cur, valid = S.coarse_sun_sample(p, st, states, 0.1 * k, s, 1.0)
        assert valid.all()
        e.append(cur - truth)
    e = np.concatenate(e)
    c = np.cov(e.T)
    np.testing.assert_allclose(np.sqrt(np.diag(c)), sig, rtol=0.05)
    corr = c / np.sqrt(np.outer(np.diag(c), np.diag(c)))
    assert np.max(np.abs(corr - np.eye(6))) < 0.02


# ------------------------------------------------------------------------------------------
# fine
# ------------------------------------------------------------------------------------------

_DCM_SB = Rotation.from_euler("zyx", [30.0, -50.0, 20.0], degrees=True).as_matrix()


def _fine(cfg, sun_b, nu, seed=0, n=None):
    sun_b = np.atleast_2d(sun_b)
    n = sun_b.shape[0]
    p = S.fine_sun_params(cfg, n)
    st = S.fine_sun_state(n)
    return S.fine_sun_sample(p, st, rng.seed_states(seed, n), 0.0, sun_b, nu)


def test_fine_angles_and_vector_noise_off():
    """Angles = atan2(s_x, s_z), atan2(s_y, s_z) of s_s = dcm_sb s_b; u_b = s_hat."""
    cfg = S.FineSunConfig(dcm_sb=_DCM_SB, noise_std_rad=0.0, fov_half_angle_rad=1.2)
    gen = np.random.default_rng(4)
    s_s = _unit(gen.normal(size=(3000, 3)))
    s_s = s_s[np.arctan2(np.hypot(s_s[:, 0], s_s[:, 1]), s_s[:, 2]) < 1.19]
    s_b = s_s @ _DCM_SB  # dcm_sb^T s_s, row-wise
    out, valid = _fine(cfg, s_b * 7.0, 1.0)
    assert valid.all()
    # two rotations of unit vectors, then atan2 over s_z >= cos(1.19) = 0.37: a few EPS / 0.37
    np.testing.assert_allclose(out[:, 0], np.arctan2(s_s[:, 0], s_s[:, 2]), atol=64 * EPS)
    np.testing.assert_allclose(out[:, 1], np.arctan2(s_s[:, 1], s_s[:, 2]), atol=64 * EPS)
    np.testing.assert_allclose(out[:, 2:], s_b, atol=64 * EPS)


def test_fine_fov_edge_and_umbra():
    fov = math.radians(60.0)
    cfg = S.FineSunConfig(noise_std_rad=0.0, fov_half_angle_rad=fov)
    for d, ok in ((-1e-9, True), (1e-9, False)):
        a = fov + d
        out, valid = _fine(cfg, [0.0, math.sin(a), math.cos(a)], 1.0)
        assert valid[0] == ok
    out, valid = _fine(cfg, [0.0, 0.0, 1.0], 0.0)
    assert not valid[0]
    np.testing.assert_array_equal(out, 0.0)
    out, valid = _fine(cfg, [0.0, 0.0, 1.0], 0.49)  # below min_sun_fraction = 0.5
    assert not valid[0]
    assert _fine(cfg, [0.0, 0.0, 1.0], 0.5)[1][0]


def test_fine_angle_noise_covariance():
    """1000 lanes x 100 samples of (alpha, beta) errors: std within 5 %, correlation < 0.02."""
    sig = np.array([math.radians(0.05), math.radians(0.1)])
    bias = np.array([1e-3, -2e-3])
    n = 1000
    p = S.fine_sun_params(S.FineSunConfig(noise_std_rad=sig, bias_rad=bias, dcm_sb=_DCM_SB), n)
    st = S.fine_sun_state(n)
    states = rng.seed_states(9, n)
    s_s = _unit([0.2, -0.3, 1.0])
    s_b = _DCM_SB.T @ s_s
    truth = np.array([math.atan2(s_s[0], s_s[2]), math.atan2(s_s[1], s_s[2])])
    e = []
    for k in range(100):
        out, valid = S.fine_sun_sample(p, st, states, 0.1 * k, s_b, 1.0)
        assert valid.all()
        e.append(out[:, :2] - truth - bias)
    e = np.concatenate(e)
    c = np.cov(e.T)
    np.testing.assert_allclose(np.sqrt(np.diag(c)), sig, rtol=0.05)
    assert abs(c[0, 1]) / math.sqrt(c[0, 0] * c[1, 1]) < 0.02
    assert np.all(np.abs(e.mean(axis=0)) < 5 * sig / math.sqrt(len(e)))
