"""MEKF kernels against independent references: scipy's matrix exponential (Phi), Van Loan's
exact discretisation (Q), numerical Jacobians (H), the textbook Joseph update in numpy, and
single-spacecraft vs batch equivalence."""

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.stats import chi2

from cubesat_env.estimation import (
    MEKF,
    WORK_ROWS,
    chi2_bounds,
    estimation_error,
    mekf_phi,
    mekf_process_noise,
    nees,
    star_tracker_covariance_b,
)
from cubesat_env.rotations import (
    prv_to_quat,
    quat_error,
    quat_mul,
    quat_rotate,
    quat_to_prv,
    skew,
)

RNG = np.random.default_rng(20250320)
EPS = np.finfo(float).eps


def f_matrix(w):
    """Continuous error dynamics F for the body-axes error: [[-[w x], -I], [0, 0]]."""
    f = np.zeros((6, 6))
    f[:3, :3] = -skew(w)
    f[:3, 3:] = -np.eye(3)
    return f


def random_spd(n, scale):
    a = RNG.normal(size=(n, n))
    return scale * (a @ a.T + n * np.eye(n))


def random_unit_quats(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@pytest.mark.parametrize("w", [[0.0, 0.0, 0.0], [1e-5, -2e-5, 3e-6], [3e-3, -1e-3, 2e-3],
                               [0.2, -0.5, 0.3], [2.0, 1.0, -3.0]])
@pytest.mark.parametrize("dt", [0.1, 1.0])
def test_phi_closed_form_equals_matrix_exponential(w, dt):
    """Seed 000's closed-form Phi (body-frame error, bias-corrected rate) == expm(F dt).
    Tolerance 256 EPS (1 + |w| dt) absolute: Phi entries are O(1) (Phi_12 ~ dt) and expm's
    scaling and squaring errs by ~EPS |F dt|; both branches of the series switch (|w| dt below
    and above 1e-2) are covered."""
    phi = mekf_phi(np.array(w), dt)
    ref = expm(f_matrix(np.array(w)) * dt)
    err = np.abs(phi - ref).max()
    assert err < 256 * EPS * (1 + np.linalg.norm(w) * dt), err


def van_loan_q(w, dt, sv, su):
    """Exact discrete process noise of d/dt x = F x + G n, G = diag(-I, I), E{n n^T} =
    diag(sv^2 I, su^2 I) delta (Van Loan 1978), with scipy's expm."""
    g = np.diag([-1.0] * 3 + [1.0] * 3)
    qc = np.diag([sv ** 2] * 3 + [su ** 2] * 3)
    f = f_matrix(np.asarray(w, float))
    big = np.zeros((12, 12))
    big[:6, :6] = -f
    big[:6, 6:] = g @ qc @ g.T
    big[6:, 6:] = f.T
    e = expm(big * dt)
    phi = e[6:, 6:].T
    return phi @ e[:6, 6:]


def test_process_noise_closed_form_is_exact_at_zero_rate_and_first_order_otherwise():
    """Q_11 = (sv^2 dt + su^2 dt^3/3) I, Q_12 = -(su^2 dt^2/2) I, Q_22 = su^2 dt I equals the
    exact Van Loan integral for omega_hat = 0 (rel. 256 EPS) and differs by O(|w| dt) else."""
    sv, su, dt = 1e-4, 1e-6, 1.0
    q = mekf_process_noise(dt, sv, su)
    ref = van_loan_q([0.0, 0.0, 0.0], dt, sv, su)
    assert np.abs(q - ref).max() < 256 * EPS * np.abs(ref).max()
    # with a large su (so that the bias terms matter) and a rate, the error is O(|w| dt)
    su = 1e-3
    q = mekf_process_noise(dt, sv, su)
    for w in ([0.01, 0.0, 0.0], [0.0, 0.03, -0.04]):
        ref = van_loan_q(w, dt, sv, su)
        rel = np.abs(q - ref).max() / np.abs(ref).max()
        wn = np.linalg.norm(w)
        assert rel < wn * dt, (rel, wn)
        assert rel > 1e-3 * wn * dt  # the neglected term is really there


def test_propagation_matches_phi_p_phi_plus_q_and_omega_bar():
    """One propagate: q -> q (x) exp((w_meas - beta) dt), P -> Phi P Phi^T + Q (numpy)."""
    n = 5
    q0 = random_unit_quats(n)
    beta = RNG.normal(0, 1e-3, (n, 3))
    p0 = np.stack([random_spd(6, 1e-6) for _ in range(n)])
    f = MEKF(n, [1e-4, 2e-4, 3e-4], 1e-6, q0, beta, p0)
    w_meas = RNG.normal(0, 0.05, (n, 3))
    dt = 0.5
    f.propagate(w_meas, dt)
    for k in range(n):
        w = w_meas[k] - beta[k]
        phi = mekf_phi(w, dt)
        qd = mekf_process_noise(dt, [1e-4, 2e-4, 3e-4], 1e-6)
        ref = phi @ p0[k] @ phi.T + qd
        # 6-term sums of products with Phi ~ I: a few dozen EPS of |P|
        assert np.abs(f.P[k] - ref).max() < 256 * EPS * np.abs(ref).max()
        dq = prv_to_quat(w * dt)
        qref = quat_mul(q0[k], dq)
        assert np.abs(f.q_hat[k] - qref).max() < 64 * EPS  # unit quaternion products
        assert np.all(f.beta_hat[k] == beta[k])


def numerical_h(q_hat, r, eps=1e-7):
    """d b / d delta_alpha of b = dcm(q_hat (x) dq(da)) r by central differences."""
    h = np.empty((3, 3))
    for j in range(3):
        d = np.zeros(3)
        d[j] = eps
        bp = quat_rotate(quat_mul(q_hat, prv_to_quat(d)), r)
        bm = quat_rotate(quat_mul(q_hat, prv_to_quat(-d)), r)
        h[:, j] = (bp - bm) / (2 * eps)
    return h


def joseph_update(p, h, y, r):
    s = h @ p @ h.T + r
    k = p @ h.T @ np.linalg.inv(s)
    a = np.eye(6) - k @ h
    return k @ y, a @ p @ a.T + k @ r @ k.T, y @ np.linalg.solve(s, y)


def test_vector_update_sensitivity_and_joseph_form():
    """H_att = [dcm(q_hat) r x] equals the numerical Jacobian (1e-8); P+, the correction and the
    NIS equal the textbook Joseph update (rel 1e-10); the reset is q (x) [1, da/2] normalised."""
    n = 4
    q0 = random_unit_quats(n)
    beta0 = RNG.normal(0, 1e-3, (n, 3))
    p0 = np.stack([random_spd(6, 1e-5) for _ in range(n)])
    r = RNG.normal(size=(n, 3))
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    sig = np.array([0.01, 0.02, 0.015])
    b = quat_rotate(q0, r) + RNG.normal(0, 0.01, (n, 3))
    f = MEKF(n, 1e-4, 1e-6, q0, beta0, p0)
    nis = f.update_vector(b, r, sig)
    for k in range(n):
        h_att = skew(quat_rotate(q0[k], r[k]))
        assert np.abs(numerical_h(q0[k], r[k]) - h_att).max() < 1e-8
        hm = np.hstack([h_att, np.zeros((3, 3))])
        dx, p_ref, nis_ref = joseph_update(p0[k], hm, b[k] - quat_rotate(q0[k], r[k]),
                                           np.diag(sig ** 2))
        assert np.abs(f.P[k] - p_ref).max() < 1e-10 * np.abs(p_ref).max()
        assert abs(nis[k] - nis_ref) < 1e-10 * nis_ref
        qr = quat_mul(q0[k], np.concatenate([[1.0], 0.5 * dx[:3]]))
        # the two corrections differ by the solve's rounding, EPS cond(S) |dx|
        s_mat = hm @ p0[k] @ hm.T + np.diag(sig ** 2)
        tol_dx = 64 * EPS * np.linalg.cond(s_mat) * np.abs(dx).max()
        assert np.abs(f.q_hat[k] - qr / np.linalg.norm(qr)).max() < 64 * EPS + tol_dx
        assert np.abs(f.beta_hat[k] - (beta0[k] + dx[3:])).max() < (
            16 * EPS * np.abs(beta0[k]).max() + tol_dx)


def test_star_tracker_update_sensitivity_is_identity():
    """Residual prv(quat_error(q_meas, q_hat (x) dq(da))) ~ -da + theta: H = [I, 0]."""
    n = 3
    q0 = random_unit_quats(n)
    p0 = np.stack([random_spd(6, 1e-6) for _ in range(n)])
    theta = RNG.normal(0, 1e-4, (n, 3))
    q_meas = quat_mul(q0, prv_to_quat(theta))
    # numerical Jacobian of the residual w.r.t. the error of the estimate
    eps = 1e-7
    for k in range(n):
        jac = np.empty((3, 3))
        for j in range(3):
            d = np.zeros(3)
            d[j] = eps
            rp = quat_to_prv(quat_error(q_meas[k], quat_mul(q0[k], prv_to_quat(d))))
            rm = quat_to_prv(quat_error(q_meas[k], quat_mul(q0[k], prv_to_quat(-d))))
            jac[:, j] = (rp - rm) / (2 * eps)
        # the residual decreases as the estimate moves towards the measurement: d res/d (hat
        # error) = -I, i.e. d res / d delta_alpha (true - hat) = +I, up to the O(|theta|)
        # skew term of the composition of two rotations (BCH: -[theta x]/2)
        assert np.abs(jac + np.eye(3)).max() < np.linalg.norm(theta[k])
    r_cov = np.diag([1e-8, 2e-8, 5e-8])
    f = MEKF(n, 1e-4, 1e-6, q0, 0.0, p0)
    f.update_star_tracker(q_meas, r_cov=r_cov)
    for k in range(n):
        hm = np.hstack([np.eye(3), np.zeros((3, 3))])
        dx, p_ref, _ = joseph_update(p0[k], hm, quat_to_prv(
            quat_mul(np.array([q0[k, 0], *-q0[k, 1:]]), q_meas[k])), r_cov)
        assert np.abs(f.P[k] - p_ref).max() < 1e-10 * np.abs(p_ref).max()


def test_linear_gaussian_update_is_unbiased_and_consistent():
    """Small errors (linear regime): prior error ~ N(0, P0) drawn exactly, one magnetometer-like
    vector update and one star-tracker update; over 4000 lanes the error covariance equals the
    filter's P+ (each variance within 5 %: the 4000-sample std of a variance is 2.2 %) and the
    mean NEES is within 0.1 of 6 (std of the mean 0.055)."""
    n = 4000
    q_true = random_unit_quats(n)
    p0 = np.diag([1e-6] * 3 + [1e-8] * 3)
    x0 = RNG.multivariate_normal(np.zeros(6), p0, n)
    q_hat = quat_mul(q_true, prv_to_quat(-x0[:, :3]))
    beta_true = RNG.normal(0, 1e-4, (n, 3))
    beta_hat = beta_true - x0[:, 3:]
    f = MEKF(n, 1e-4, 1e-6, q_hat, beta_hat, p0)
    r = np.array([0.3, -0.5, 0.8]) * 3e-5  # a field [T]
    sig_b = 1e-8
    b = quat_rotate(q_true, r) + RNG.normal(0, sig_b, (n, 3))
    f.update_vector(b, r, sig_b)
    r_cov = star_tracker_covariance_b(np.eye(3), 2e-4, 1e-3)
    th = RNG.multivariate_normal(np.zeros(3), r_cov, n)
    f.update_star_tracker(quat_mul(q_true, prv_to_quat(th)), r_cov=r_cov)
    e = estimation_error(q_true, beta_true, f.q_hat, f.beta_hat)
    cov = np.cov(e.T)
    p = f.P.mean(axis=0)
    assert np.all(np.abs(np.diag(cov) / np.diag(p) - 1) < 0.05), np.diag(cov) / np.diag(p)
    v, _ = nees(q_true, beta_true, f.q_hat, f.beta_hat, f.P)
    assert abs(v.mean() - 6.0) < 0.1 * 1.0, v.mean()


def test_batch_lane_equals_single_filter():
    """Lane k of a batch of 7 evolves exactly like a batch of one with lane k's inputs."""
    n = 7
    q0 = random_unit_quats(n)
    p0 = np.diag([1e-4] * 3 + [1e-6] * 3)
    f = MEKF(n, 1e-4, 1e-6, q0, 0.0, p0)
    w = RNG.normal(0, 0.01, (n, 3))
    r = np.array([0.0, 0.6, 0.8])
    b = quat_rotate(q0, r) + 0.01
    qm = quat_mul(q0, prv_to_quat(np.full(3, 1e-3)))
    f.propagate(w, 0.1)
    f.update_vector(b, r, 0.01)
    f.update_star_tracker(qm, sigma=1e-4)
    k = 4
    g = MEKF(1, 1e-4, 1e-6, q0[k], 0.0, p0)
    g.propagate(w[k:k + 1], 0.1)
    g.update_vector(b[k:k + 1], r, 0.01)
    g.update_star_tracker(qm[k:k + 1], sigma=1e-4)
    assert np.array_equal(f.q_hat[k], g.q_hat[0])
    assert np.array_equal(f.P[k], g.P[0])


def test_valid_mask_and_gate_leave_lanes_untouched():
    n = 3
    f = MEKF(n, 1e-4, 1e-6)
    q_before, p_before = f.q_hat.copy(), f.P.copy()
    nis = f.update_vector(np.tile([0.0, 0.0, 1.0], (n, 1)), [1.0, 0.0, 0.0], 0.01,
                          valid=[True, False, True], gate=[1e9, 1e9, 1e-3])
    assert np.isnan(nis[1])
    assert np.array_equal(f.P[1], p_before[1]) and np.array_equal(f.q_hat[1], q_before[1])
    assert np.array_equal(f.P[2], p_before[2])  # gated: NIS of a 90-degree residual is huge
    assert not np.array_equal(f.P[0], p_before[0])


def test_nees_and_chi2_helpers():
    """nees() equals e^T P^-1 e by numpy; chi2_bounds equals scipy's quantiles (Wilson-Hilferty:
    rel 1e-4 at 600 dof, 2e-3 at 30 dof)."""
    n = 6
    q_true = random_unit_quats(n)
    e = RNG.normal(0, 1e-3, (n, 6))
    q_hat = quat_mul(q_true, prv_to_quat(-e[:, :3]))
    beta_true = RNG.normal(size=(n, 3))
    p = np.stack([random_spd(6, 1e-6) for _ in range(n)])
    v, va = nees(q_true, beta_true, q_hat, beta_true - e[:, 3:], p)
    e_back = estimation_error(q_true, beta_true, q_hat, beta_true - e[:, 3:])
    # the bias part is beta - (beta - e): rounding of EPS |beta| (|beta| ~ 3 here)
    assert np.abs(e_back - e).max() < 16 * EPS * max(1.0, np.abs(beta_true).max())
    for k in range(n):
        assert abs(v[k] - e[k] @ np.linalg.solve(p[k], e[k])) < 1e-9 * v[k]
        assert abs(va[k] - e[k, :3] @ np.linalg.solve(p[k, :3, :3], e[k, :3])) < 1e-9 * va[k]
    for dof, runs, tol in ((6, 100, 1e-4), (3, 10, 2e-3)):
        lo, hi = chi2_bounds(dof, runs)
        ref = chi2.ppf([0.025, 0.975], dof * runs) / runs
        assert abs(lo / ref[0] - 1) < tol and abs(hi / ref[1] - 1) < tol


def test_work_buffer_shape_is_exported():
    assert WORK_ROWS >= 28


def test_front_end_validation():
    with pytest.raises(ValueError, match="n must be"):
        MEKF(0, 1e-4, 1e-6)
    with pytest.raises(ValueError, match="unit quaternions"):
        MEKF(2, 1e-4, 1e-6, q_hat=[1.0, 0.1, 0.0, 0.0])
    with pytest.raises(ValueError, match="positive definite"):
        MEKF(2, 1e-4, 1e-6, p=np.zeros((6, 6)))
    f = MEKF(2, 1e-4, 1e-6)
    with pytest.raises(ValueError, match="shape"):
        f.propagate(np.zeros((3, 3)), 0.1)
    with pytest.raises(ValueError, match="dt_s must be > 0"):
        f.propagate(np.zeros((2, 3)), 0.0)
    with pytest.raises(ValueError, match="sigma must be > 0"):
        f.update_vector(np.ones((2, 3)), np.ones(3), -1.0)
    with pytest.raises(ValueError, match="exactly one"):
        f.update_star_tracker(np.tile([1.0, 0, 0, 0], (2, 1)))
    with pytest.raises(ValueError, match="finite"):
        f.update_vector(np.full((2, 3), np.nan), np.ones(3), 0.1)
    with pytest.raises(ValueError, match="rotation matrix"):
        star_tracker_covariance_b(2 * np.eye(3), 1e-4, 1e-3)
    assert math.isfinite(f.sigma_att_rad().sum())
