"""USQUE: GRP maps against the rotation-vector parametrisation, the unscented transforms
against the MEKF in the linear regime and against a large-sample Monte Carlo propagation, and
its advantage over the MEKF for a large prior."""

import numpy as np
import pytest

from cubesat_env.estimation import (
    MEKF,
    USQUE,
    USQUE_WORK_ROWS,
    estimation_error,
    grp_to_quat_k,
    nees,
    quat_to_grp_k,
)
from cubesat_env.rotations import prv_to_quat, quat_angle, quat_mul, quat_rotate

RNG = np.random.default_rng(7)


def random_unit_quats(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def grp(dq, a=1.0, f=4.0):
    out = np.empty(3)
    quat_to_grp_k(np.asarray(dq, float), a, f, out)
    return out


def grp_q(dp, a=1.0, f=4.0):
    out = np.empty(4)
    grp_to_quat_k(np.asarray(dp, float), a, f, out)
    return out


@pytest.mark.parametrize("angle_deg", [1e-6, 1.0, 45.0, 179.0, 270.0, 350.0])
def test_grp_round_trip_and_meaning(angle_deg):
    """a = 1, f = 4: dp = 4 tan(angle/4) e (Schaub & Junkins: MRPs scaled by 4), an exact
    inverse pair over (-360, 360) deg, and dp ~ rotation vector for small angles."""
    ax = RNG.normal(size=3)
    ax /= np.linalg.norm(ax)
    th = np.radians(angle_deg)
    dq = np.concatenate([[np.cos(th / 2)], np.sin(th / 2) * ax])  # not canonicalised
    dp = grp(dq)
    # 4 q_v / (1 + q_0) loses EPS / (1 + q_0) relative towards 360 deg; the inverse is a unit
    # quaternion from rational functions of dp, good to a few EPS absolute
    eps = np.finfo(float).eps
    assert np.allclose(dp, 4.0 * np.tan(th / 4.0) * ax, rtol=16 * eps / (1 + np.cos(th / 2)),
                       atol=0)
    assert np.abs(grp_q(dp) - dq).max() < 64 * eps
    if angle_deg <= 1.0:
        assert np.abs(dp - th * ax).max() < 1e-4 * th


def test_propagation_matches_mekf_for_small_covariance():
    """P0 ~ (1e-3 rad)^2: the sigma-point propagation equals Phi P Phi^T + Q to 1e-4 relative
    (the transform is exact for a linear map; the residual is the GRP/rotation nonlinearity)."""
    n = 4
    q0 = random_unit_quats(n)
    p0 = np.diag([1e-6, 2e-6, 3e-6, 1e-8, 2e-8, 3e-8])
    p0[0, 3] = p0[3, 0] = 5e-8
    w = RNG.normal(0, 0.1, (n, 3))
    fm = MEKF(n, 1e-4, 1e-6, q0, 0.0, p0)
    fu = USQUE(n, 1e-4, 1e-6, q0, 0.0, p0)
    for _ in range(10):
        fm.propagate(w, 0.5)
        fu.propagate(w, 0.5)
    assert np.abs(fu.P - fm.P).max() < 1e-4 * np.abs(fm.P).max()
    # the estimates differ by the sigma points' second-order mean shift, ~ |P| |w| dt
    assert quat_angle(quat_mul(np.array([1.0, -1, -1, -1]) * fu.q_hat, fm.q_hat)).max() < 1e-6


def test_propagation_matches_sampled_truth_for_large_covariance():
    """P0 = (20 deg)^2 per axis, bias sigma 0.01 rad/s, one 10 s step at 0.3 rad/s: the USQUE's
    predicted covariance matches the sample covariance of 40 000 exactly propagated draws
    (diagonal within 3 %; sampling std of a variance ~0.7 %)."""
    p0 = np.diag([np.radians(20.0) ** 2] * 3 + [1e-4] * 3)
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    w_meas = np.array([0.3, -0.1, 0.2])
    dt = 10.0
    fu = USQUE(1, 0.0, 0.0, q0, 0.0, p0)
    fu.propagate(w_meas[None], dt)
    m = 40000
    x = RNG.multivariate_normal(np.zeros(6), p0, m)
    q_true = quat_mul(q0, prv_to_quat(x[:, :3]))
    beta_true = x[:, 3:]
    q_true = quat_mul(q_true, prv_to_quat((w_meas - beta_true) * dt))
    e = estimation_error(q_true, beta_true, np.broadcast_to(fu.q_hat[0], (m, 4)),
                         np.broadcast_to(fu.beta_hat[0], (m, 3)))
    var = np.var(e, axis=0)
    ratio_u = np.diag(fu.P[0]) / var
    assert np.all(np.abs(ratio_u - 1.0) < 0.03), ratio_u


def test_unscented_update_is_more_consistent_than_ekf_for_a_10_degree_prior():
    """Static spacecraft, two orthogonal unit vectors (0.2 deg noise), prior (10 deg)^2 per axis
    drawn exactly, 2000 lanes: after the first update pair the MEKF's mean NEES is > 3x the
    USQUE's (seen: ~120 vs ~30); after 60 s both are within 30 % of 6 for the USQUE."""
    n = 2000
    q_true = random_unit_quats(n)
    p0 = np.diag([np.radians(10.0) ** 2] * 3 + [1e-6] * 3)
    x0 = RNG.multivariate_normal(np.zeros(6), p0, n)
    q0 = quat_mul(q_true, prv_to_quat(-x0[:, :3]))
    beta_true = x0[:, 3:]
    filters = [MEKF(n, 1e-5, 1e-8, q0, 0.0, p0), USQUE(n, 1e-5, 1e-8, q0, 0.0, p0)]
    r1, r2 = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    sig = np.radians(0.2)
    first = []
    for k in range(60):
        b1 = quat_rotate(q_true, r1) + sig * RNG.normal(size=(n, 3))
        b2 = quat_rotate(q_true, r2) + sig * RNG.normal(size=(n, 3))
        for f in filters:
            f.propagate(beta_true, 1.0)
            f.update_vector(b1, r1, sig)
            f.update_vector(b2, r2, sig)
        if k == 0:
            first = [nees(q_true, beta_true, f.q_hat, f.beta_hat, f.P)[0].mean()
                     for f in filters]
    assert first[0] > 3.0 * first[1], first
    last = nees(q_true, beta_true, filters[1].q_hat, filters[1].beta_hat, filters[1].P)[0]
    assert abs(last.mean() / 6.0 - 1.0) < 0.3, last.mean()


def test_star_tracker_update_converges_in_one_step_from_90_degrees():
    """The GRP residual and GRP reset are exact inverses: from a 90-degree error with a large
    prior one star-tracker update leaves only the measurement-level error (< 0.01 deg), while
    the MEKF's [1, da/2] reset of a rotation-vector correction leaves ~14 deg (2 atan(pi/4))."""
    n = 50
    q_true = random_unit_quats(n)
    ax = RNG.normal(size=(n, 3))
    ax /= np.linalg.norm(ax, axis=1, keepdims=True)
    q0 = quat_mul(q_true, prv_to_quat(-np.radians(90.0) * ax))
    p0 = np.diag([np.radians(60.0) ** 2] * 3 + [1e-6] * 3)
    fu = USQUE(n, 1e-5, 1e-8, q0, 0.0, p0)
    fm = MEKF(n, 1e-5, 1e-8, q0, 0.0, p0)
    for f in (fu, fm):
        f.update_star_tracker(q_true, sigma=1e-5)
    eu = np.degrees(quat_angle(quat_mul(q_true * [1, -1, -1, -1], fu.q_hat)))
    em = np.degrees(quat_angle(quat_mul(q_true * [1, -1, -1, -1], fm.q_hat)))
    assert eu.max() < 0.01, eu.max()
    assert np.allclose(em, 90.0 - np.degrees(2 * np.arctan(np.pi / 4)), atol=0.05)


def test_validation_and_work_size():
    assert USQUE_WORK_ROWS >= 89
    with pytest.raises(ValueError, match="lam"):
        USQUE(2, 1e-4, 1e-6, lam=-7.0)
    with pytest.raises(ValueError, match="GRP a"):
        USQUE(2, 1e-4, 1e-6, a=2.0)
    f = USQUE(2, 1e-4, 1e-6)
    f.P[1] = 0.0  # not positive definite
    with pytest.raises(ValueError, match="positive definite"):
        f.propagate(np.zeros((2, 3)), 0.1)
