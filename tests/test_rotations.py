"""Attitude maths against scipy's Rotation (independent) and against identities.

Tolerances: TOL = 128 EPS on unit-magnitude quantities (chains of a few dozen float64 operations,
each rounding by <= EPS / 2; measured <= 8 EPS) unless stated.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from cubesat_env import rotations as R

EPS = np.finfo(float).eps
TOL = 128 * EPS
finite = st.floats(-1.0, 1.0, allow_nan=False)
quat4 = arrays(np.float64, 4, elements=finite).filter(lambda q: np.linalg.norm(q) > 1e-3)
vec3 = arrays(np.float64, 3, elements=st.floats(-10, 10, allow_nan=False))


def unit(q):
    return q / np.linalg.norm(q)


def random_quats(n, seed=0):
    return R.quat_normalize(np.random.default_rng(seed).normal(size=(n, 4)))


def same_rotation(p, q, tol=TOL):
    """Quaternions equal up to sign."""
    return min(np.abs(p - q).max(), np.abs(p + q).max()) < tol


def test_dcm_matches_scipy_passive_convention():
    q = random_quats(5000)
    a = R.quat_to_dcm(q)
    # scipy's matrix is the active rotation R; our dcm_bi is its transpose (passive).
    ref = Rotation.from_quat(R.to_xyzw(q)).as_matrix().transpose(0, 2, 1)
    assert np.abs(a - ref).max() < TOL


def test_dcm_orthonormal_det_one():
    a = R.quat_to_dcm(random_quats(5000, 1))
    eye = np.einsum("nij,nkj->nik", a, a)
    assert np.abs(eye - np.eye(3)).max() < TOL
    assert np.abs(np.linalg.det(a) - 1.0).max() < TOL


def test_product_composition_rule():
    p, q = random_quats(3000, 2), random_quats(3000, 3)
    lhs = R.quat_to_dcm(R.quat_mul(p, q))
    rhs = R.quat_to_dcm(q) @ R.quat_to_dcm(p)
    assert np.abs(lhs - rhs).max() < TOL
    # Hamilton product matches scipy's composition of active rotations: R(p q) = R(p) R(q)
    ref = (Rotation.from_quat(R.to_xyzw(p)) * Rotation.from_quat(R.to_xyzw(q))).as_quat()
    assert np.abs(np.abs(np.sum(R.to_xyzw(R.quat_mul(p, q)) * ref, axis=-1)) - 1).max() < TOL


@settings(max_examples=2000, deadline=None)
@given(quat4)
def test_dcm_quat_round_trip(q):
    q = unit(q)
    assert same_rotation(R.dcm_to_quat(R.quat_to_dcm(q)), q)


@pytest.mark.parametrize("axis", np.eye(3).tolist() + [[1, 1, 0], [1, -1, 1], [0, 1, 1e-9]])
def test_sheppard_exact_at_180_degrees(axis):
    e = unit(np.asarray(axis, float))
    q = np.concatenate([[0.0], e])  # 180 degree rotation
    c = R.quat_to_dcm(q)
    assert same_rotation(R.dcm_to_quat(c), q)
    assert np.abs(R.quat_to_prv(R.dcm_to_quat(c)) - np.pi * e).max() < 1e-9 or np.abs(
        R.quat_to_prv(R.dcm_to_quat(c)) + np.pi * e).max() < 1e-9


def test_rotate_matches_matrix():
    q = random_quats(2000, 4)
    v = np.random.default_rng(5).normal(size=(2000, 3))
    assert np.abs(R.quat_rotate(q, v) - np.einsum("nij,nj->ni", R.quat_to_dcm(q), v)).max() < TOL


def test_euler321_against_scipy():
    rng = np.random.default_rng(6)
    n = 5000
    roll = rng.uniform(-np.pi, np.pi, n)
    pitch = rng.uniform(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, n)
    yaw = rng.uniform(-np.pi, np.pi, n)
    # 3-2-1 body sequence: dcm_bi = R1(roll) R2(pitch) R3(yaw) passive = scipy 'ZYX' intrinsic
    ref = Rotation.from_euler("ZYX", np.stack([yaw, pitch, roll], -1)).as_matrix()
    c = R.euler321_to_dcm(roll, pitch, yaw)
    assert np.abs(c - ref.transpose(0, 2, 1)).max() < TOL
    q = R.euler321_to_quat(roll, pitch, yaw)
    assert np.abs(R.quat_to_dcm(q) - c).max() < TOL
    for back in (R.quat_to_euler321(q), R.dcm_to_euler321(c)):
        assert np.abs(np.stack(back) - np.stack([roll, pitch, yaw])).max() < 1e-9


def test_euler_rate_matrix_by_finite_differences():
    """d/dt angles = H omega: propagate q with omega and difference the Euler angles."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        rpy = rng.uniform([-3, -1.4, -3], [3, 1.4, 3])
        w = rng.normal(size=3)
        q = R.euler321_to_quat(*rpy)
        h = 1e-6
        qp = R.quat_propagate_exact(q, w, h)
        qm = R.quat_propagate_exact(q, w, -h)
        rate = (np.stack(R.quat_to_euler321(qp)) - np.stack(R.quat_to_euler321(qm))) / (2 * h)
        assert np.abs(rate - R.euler_rate_matrix(rpy[0], rpy[1]) @ w).max() < 1e-6


def test_prv_against_scipy_rotvec():
    q = random_quats(5000, 8)
    ref = Rotation.from_quat(R.to_xyzw(q)).as_rotvec()  # active rotvec, same axis/angle numbers
    prv = R.quat_to_prv(q)
    # |prv| <= pi: rounding scales with pi (measured <= 4 EPS on all three)
    assert np.abs(prv - ref).max() < 64 * EPS * np.pi
    assert np.abs(R.prv_to_dcm(prv) - R.quat_to_dcm(q)).max() < TOL
    assert np.abs(R.dcm_to_prv(R.quat_to_dcm(q)) - prv).max() < 64 * EPS * np.pi
    assert all(same_rotation(a, b) for a, b in zip(R.prv_to_quat(prv), q))
    assert np.abs(R.quat_to_prv(np.array([1.0, 0, 0, 0]))).max() == 0.0


def test_crp_round_trip_and_tan_half_angle():
    q = random_quats(3000, 9)
    g = R.quat_to_crp(q)
    q2 = R.crp_to_quat(g)
    assert all(same_rotation(a, b) for a, b in zip(q2, q))  # measured 1.5 EPS
    phi = R.quat_angle(q)
    assert np.allclose(np.linalg.norm(g, axis=-1), np.tan(phi / 2), rtol=1e-9)


def test_xi_psi_omega_gamma_identities():
    q = random_quats(500, 10)
    w = np.random.default_rng(11).normal(size=(500, 3))
    pure = np.concatenate([np.zeros((500, 1)), w], -1)
    xi, psi = R.xi_matrix(q), R.psi_matrix(q)
    assert np.abs(np.einsum("nij,nj->ni", xi, w) - R.quat_mul(q, pure)).max() < TOL
    assert np.abs(np.einsum("nij,nj->ni", psi, w) - R.quat_mul(pure, q)).max() < TOL
    assert np.abs(np.einsum("nji,njk->nik", xi, psi) - R.quat_to_dcm(q)).max() < TOL
    assert np.abs(np.einsum("nji,njk->nik", xi, xi) - np.eye(3)).max() < TOL
    om, ga = R.omega_matrix(w), R.gamma_matrix(w)
    assert np.abs(np.einsum("nij,nj->ni", om, q) - R.quat_mul(q, pure)).max() < TOL
    assert np.abs(np.einsum("nij,nj->ni", ga, q) - R.quat_mul(pure, q)).max() < TOL
    assert np.abs(om + om.transpose(0, 2, 1)).max() == 0.0
    assert np.abs(om @ ga - ga @ om).max() < TOL * np.abs(w).max() ** 2  # entries ~ |w|^2
    # Davenport: for b = A n, Omega(b) q = Gamma(n) q
    n_i = w / np.linalg.norm(w, axis=-1, keepdims=True)
    b = R.quat_rotate(q, n_i)
    lhs = np.einsum("nij,nj->ni", R.omega_matrix(b), q)
    rhs = np.einsum("nij,nj->ni", R.gamma_matrix(n_i), q)
    assert np.abs(lhs - rhs).max() < TOL


def test_omega_bar_is_exact_for_constant_rate():
    """Omega-bar agrees with the matrix exponential of 0.5 Omega dt and with scipy."""
    from scipy.linalg import expm

    rng = np.random.default_rng(12)
    for _ in range(200):
        w, dt = rng.normal(size=3), rng.uniform(0.01, 5)
        ob = R.omega_bar_matrix(w, dt)
        # expm's scaling and squaring errs by ~EPS |A|: measured <= 15 EPS (1 + |w| dt)
        assert np.abs(ob - expm(0.5 * dt * R.omega_matrix(w))).max() < (
            256 * EPS * (1 + np.linalg.norm(w) * dt))
        q = unit(rng.normal(size=4))
        q1 = R.quat_propagate_exact(q, w, dt)
        assert np.abs(q1 - ob @ q).max() < TOL
        # body rate w for dt rotates the body about w by |w| dt: dcm_b1b0 = R(w dt) passive
        dcm_10 = R.quat_to_dcm(q1) @ R.quat_to_dcm(q).T
        ref = Rotation.from_rotvec(w * dt).as_matrix().T
        assert np.abs(dcm_10 - ref).max() < TOL  # measured 8 EPS
    assert np.abs(R.omega_bar_matrix(np.zeros(3), 1.0) - np.eye(4)).max() == 0.0


def test_quat_error_body_frame():
    q_bi, q_ri = random_quats(1000, 13), random_quats(1000, 14)
    q_br = R.quat_error(q_bi, q_ri)
    assert np.all(q_br[:, 0] >= 0)
    dcm_br = R.quat_to_dcm(q_bi) @ R.quat_to_dcm(q_ri).transpose(0, 2, 1)
    assert np.abs(R.quat_to_dcm(q_br) - dcm_br).max() < TOL
    ref = (Rotation.from_quat(R.to_xyzw(q_ri)).inv() * Rotation.from_quat(R.to_xyzw(q_bi)))
    assert np.abs(R.quat_angle(q_br) - ref.magnitude()).max() < 1e-7
    assert np.abs(R.quat_angle(R.quat_error(q_bi, q_bi))).max() < 1e-7


@settings(max_examples=500, deadline=None)
@given(vec3)
def test_skew_is_cross_product(v):
    w = np.array([0.3, -1.2, 2.0])
    assert np.abs(R.skew(v) @ w - np.cross(v, w)).max() <= 8 * EPS * np.abs(v).max() * 2.0


def test_batched_over_leading_axes_and_xyzw():
    q = random_quats(24, 15).reshape(2, 3, 4, 4)
    assert R.quat_to_dcm(q).shape == (2, 3, 4, 3, 3)
    assert R.quat_mul(q, q[0, 0, 0]).shape == (2, 3, 4, 4)
    assert np.array_equal(R.from_xyzw(R.to_xyzw(q)), q)
    assert R.euler321_to_quat(0.1, [0.2, 0.3], 0.0).shape == (2, 4)
