"""Linear estimation library against numpy/scipy references and analytic discretisations."""

import numpy as np
import pytest
from scipy.linalg import expm as scipy_expm

from cubesat_env.estimation import (
    SequentialLeastSquares,
    expm,
    kf_predict,
    kf_update,
    least_squares,
    least_squares_with_prior,
    mekf_process_noise,
    minimum_norm_solution,
    van_loan,
)

RNG = np.random.default_rng(3)
EPS = np.finfo(float).eps


def _ls_tol(h, scale):
    """Rounding bound of a least-squares solve: normal equations lose EPS cond(H)^2 relative
    (lstsq, the reference, EPS cond); 64 x (200 random cases measured up to 7.7 x, on the
    Haswell, Sandybridge and Katmai OpenBLAS kernels alike)."""
    return 64 * EPS * np.linalg.cond(h) ** 2 * scale


def test_least_squares_equals_numpy_lstsq_and_weighted_form():
    """Eq 98 == numpy.linalg.lstsq (1e-12); eq 101 with diagonal W == lstsq on the rows scaled
    by sqrt(W); batched over a leading axis."""
    h = RNG.normal(size=(4, 20, 3))
    y = RNG.normal(size=(4, 20))
    x, p = least_squares(h, y)
    for k in range(4):
        ref = np.linalg.lstsq(h[k], y[k], rcond=None)[0]
        assert np.abs(x[k] - ref).max() < _ls_tol(h[k], np.abs(ref).max() + np.abs(y[k]).max())
        p_ref = np.linalg.inv(h[k].T @ h[k])
        assert np.abs(p[k] - p_ref).max() < _ls_tol(h[k], np.abs(p_ref).max())
    w = RNG.uniform(0.5, 2.0, 20)
    xw, _ = least_squares(h[0], y[0], w)
    sw = np.sqrt(w)
    ref = np.linalg.lstsq(h[0] * sw[:, None], y[0] * sw, rcond=None)[0]
    tol = _ls_tol(h[0] * sw[:, None], np.abs(ref).max() + np.abs(y[0]).max())
    assert np.abs(xw - ref).max() < tol


def test_weighted_least_squares_covariance_is_the_error_covariance():
    """With W = R^-1 the estimate's sample covariance over 20 000 trials equals (H^T W H)^-1
    (diagonal within 3 %: sampling std 1 %)."""
    h = RNG.normal(size=(10, 3))
    sig = RNG.uniform(0.1, 1.0, 10)
    x_true = np.array([1.0, -2.0, 0.5])
    ys = h @ x_true + sig * RNG.normal(size=(20000, 10))
    xs, p = least_squares(np.broadcast_to(h, (20000, 10, 3)), ys, 1.0 / sig ** 2)
    cov = np.cov((xs - x_true).T)
    assert np.all(np.abs(np.diag(cov) / np.diag(p[0]) - 1) < 0.03)


def test_minimum_norm_solution():
    """Eq 100: H x = y exactly and x equals the pseudo-inverse solution (smallest norm)."""
    h = RNG.normal(size=(2, 5))
    y = RNG.normal(size=2)
    x = minimum_norm_solution(h, y)
    assert np.abs(h @ x - y).max() < _ls_tol(h, np.abs(y).max())
    assert np.abs(x - np.linalg.pinv(h) @ y).max() < _ls_tol(h, np.abs(x).max())
    with pytest.raises(ValueError, match="over-determined"):
        minimum_norm_solution(RNG.normal(size=(5, 2)), np.zeros(5))
    with pytest.raises(ValueError, match="under-determined"):
        least_squares(h, y)


def test_prior_equals_batch_with_pseudo_measurements():
    """Eq 108 equals the weighted batch solution that treats the prior as extra measurements."""
    h = RNG.normal(size=(6, 3))
    r = np.diag(RNG.uniform(0.1, 1.0, 6))
    y = RNG.normal(size=6)
    x0 = RNG.normal(size=3)
    a = RNG.normal(size=(3, 3))
    p0 = a @ a.T + np.eye(3)
    x, p = least_squares_with_prior(h, y, r, x0, p0)
    hh = np.vstack([h, np.eye(3)])
    ww = np.zeros((9, 9))
    ww[:6, :6] = np.linalg.inv(r)
    ww[6:, 6:] = np.linalg.inv(p0)
    xr, pr = least_squares(hh, np.concatenate([y, x0]), ww)
    assert np.abs(x - xr).max() < 1e-12 and np.abs(p - pr).max() < 1e-12


def test_sequential_equals_batch():
    """Eqs 116-118: processing 5 batches one by one gives the batch answer of all (1e-10)."""
    hs = [RNG.normal(size=(4, 3)) for _ in range(5)]
    ws = [np.diag(RNG.uniform(0.5, 2.0, 4)) for _ in range(5)]
    ys = [RNG.normal(size=4) for _ in range(5)]
    est = SequentialLeastSquares(hs[0], ys[0], ws[0])
    for h, w, y in zip(hs[1:], ws[1:], ys[1:]):
        est.update(h, y, w)
    big_w = np.zeros((20, 20))
    for i, w in enumerate(ws):
        big_w[4 * i:4 * i + 4, 4 * i:4 * i + 4] = w
    x, p = least_squares(np.vstack(hs), np.concatenate(ys), big_w)
    assert np.abs(est.x - x).max() < 1e-10
    assert np.abs(est.P - p).max() < 1e-10


def test_kalman_filter_with_identity_model_is_sequential_least_squares():
    """Phi = I, Q = 0: predict/update reproduce the sequential estimator; Joseph and the seed's
    (I - K H) P forms agree at the optimal gain."""
    x = np.zeros(3)
    p = 10.0 * np.eye(3)
    est = SequentialLeastSquares(x0=x, p0=p)
    for _ in range(4):
        h = RNG.normal(size=(2, 3))
        y = RNG.normal(size=2)
        r = np.diag([0.3, 0.7])
        x, p = kf_predict(x, p, np.eye(3), np.zeros((3, 3)))
        x1, p1, _ = kf_update(x, p, h, y, r)
        _, p2, _ = kf_update(x, p, h, y, r, joseph=False)
        assert np.abs(p1 - p2).max() < 1e-12
        x, p = x1, p1
        est.update(h, y, np.linalg.inv(r))
    assert np.abs(x - est.x).max() < 1e-12 and np.abs(p - est.P).max() < 1e-12


def test_van_loan_double_integrator_and_mekf_process_noise():
    """Double integrator with white acceleration noise q: Qd = q [[dt^3/3, dt^2/2],
    [dt^2/2, dt]], Gamma = [dt^2/2, dt] (analytic, 1e-14); and the attitude error model at zero
    rate reproduces the MEKF's closed-form Q (the continuous-discrete KF of seed sec. 10.8)."""
    dt, q = 0.7, 2.5
    f = np.array([[0.0, 1.0], [0.0, 0.0]])
    phi, gam, qd = van_loan(f, np.array([[0.0], [1.0]]), np.array([[q]]), dt,
                            b=np.array([[0.0], [1.0]]))
    assert np.abs(phi - [[1, dt], [0, 1]]).max() < 1e-14
    assert np.abs(gam[:, 0] - [dt * dt / 2, dt]).max() < 1e-14
    assert np.abs(qd - q * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])).max() \
        < 1e-14
    sv, su = 1e-4, 1e-5
    fa = np.zeros((6, 6))
    fa[:3, 3:] = -np.eye(3)
    g = np.diag([-1.0] * 3 + [1.0] * 3)
    qc = np.diag([sv ** 2] * 3 + [su ** 2] * 3)
    _, _, qd = van_loan(fa, g, qc, 1.0)
    ref = mekf_process_noise(1.0, sv, su)
    assert np.abs(qd - ref).max() < 1e-12 * np.abs(ref).max()


def test_expm_against_scipy():
    """Pade [6/6] with scaling and squaring: relative error < 1e-13 for norms 1e-3 .. 30."""
    for scale in (1e-3, 1.0, 30.0):
        a = RNG.normal(size=(6, 6)) * scale / 6
        ref = scipy_expm(a)
        assert np.abs(expm(a) - ref).max() < 1e-13 * np.abs(ref).max()


def test_validation():
    with pytest.raises(ValueError, match="positive definite"):
        least_squares(RNG.normal(size=(5, 2)), np.zeros(5), -np.ones(5))
    with pytest.raises(ValueError, match="full column rank"):
        least_squares(np.ones((5, 2)), np.zeros(5))
    with pytest.raises(ValueError, match="shape"):
        least_squares(np.ones((5, 2)), np.zeros(4))
    with pytest.raises(ValueError, match="either"):
        SequentialLeastSquares(np.ones((3, 2)), np.zeros(3), x0=np.zeros(2))
