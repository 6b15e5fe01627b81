"""Attitude dynamics against conservation laws, analytic solutions and scipy's DOP853."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cubesat_env import dynamics as D
from cubesat_env import rotations as R

# A 3U-class body with products of inertia (eq 79) and three wheels on skewed axes.
INERTIA = np.array([[0.052, 0.0021, -0.0013],
                    [0.0021, 0.061, 0.0032],
                    [-0.0013, 0.0032, 0.043]])
AXES = np.array([[1.0, 0.2, -0.1], [-0.15, 1.0, 0.25], [0.3, -0.1, 1.0]])
AXES /= np.linalg.norm(AXES, axis=1, keepdims=True)
JS = np.array([1.2e-5, 0.9e-5, 1.5e-5])
W0 = np.array([0.09, -0.08, 0.087])  # |w| ~ 0.15 rad/s
WHEEL0 = np.array([300.0, -250.0, 420.0])
Q0 = R.quat_normalize(np.array([0.9, 0.1, -0.3, 0.2]))
# Rounding bounds: k EPS per operation on the quantity's scale; over N steps the rounding of an
# exactly integrated (linear-in-time) quantity accumulates to at most ~N EPS of it.
EPS = np.finfo(float).eps


def batch(n=1, inertia=INERTIA, axes=AXES, js=JS, q=Q0, w=W0, wheel=WHEEL0):
    """Arrays for n identical spacecraft."""
    nw = len(js)
    return dict(
        q_bi=np.tile(q, (n, 1)), omega_bi_b=np.tile(w, (n, 1)),
        wheel_rate=np.tile(np.asarray(wheel, float), (n, 1)).reshape(n, nw),
        inertia_b=np.tile(inertia, (n, 1, 1)), inertia_rate_b=np.zeros((n, 3, 3)),
        wheel_axis_b=np.tile(np.asarray(axes, float), (n, 1, 1)).reshape(n, nw, 3),
        wheel_inertia=np.tile(np.asarray(js, float), (n, 1)).reshape(n, nw),
        torque_b=np.zeros((n, 3)), wheel_torque=np.zeros((n, nw)))


def propagate(s, dt, n_steps, method=D.RK4):
    ok = np.ones(s["q_bi"].shape[0], dtype=np.bool_)
    D.attitude_propagate(s["q_bi"], s["omega_bi_b"], s["wheel_rate"], s["inertia_b"],
                         s["inertia_rate_b"], s["wheel_axis_b"], s["wheel_inertia"],
                         s["torque_b"], s["wheel_torque"], dt, method, n_steps, ok)
    assert ok.all()
    return s


def inertial_momentum(s):
    h_b = np.empty(3)
    D.angular_momentum_b_k(s["omega_bi_b"][0], s["wheel_rate"][0], s["inertia_b"][0],
                           s["wheel_axis_b"][0], s["wheel_inertia"][0], h_b)
    return R.quat_to_dcm(s["q_bi"][0]).T @ h_b


def energy(s):
    return D.kinetic_energy_k(s["omega_bi_b"][0], s["wheel_rate"][0], s["inertia_b"][0],
                              s["wheel_axis_b"][0], s["wheel_inertia"][0])


def attitude_error_rad(q, q_ref):
    return float(R.quat_angle(R.quat_error(R.quat_normalize(q), R.quat_normalize(q_ref))))


@pytest.fixture(scope="module")
def dop853_one_orbit():
    """High-accuracy reference of the acceptance case: one orbit, 5400 s."""
    x0 = D.pack_state(Q0, W0, WHEEL0)
    sol = solve_ivp(lambda t, x: D.attitude_derivative(x, INERTIA, AXES, JS), (0.0, 5400.0), x0,
                    method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success
    return sol.y[:, -1]


def test_one_orbit_conservation_and_accuracy(dop853_one_orbit):
    """Acceptance: 5400 s at dt = 0.1 s with RK4.

    H_inertial and kinetic energy conserved to 1e-8 relative, |q| = 1 to 1e-12, attitude within
    2e-5 rad of DOP853 (rtol 1e-12), error falling ~16x with dt halved (fourth order).
    """
    s = batch()
    h0, t0 = inertial_momentum(s), energy(s)
    propagate(s, 0.1, 54000)
    dh = np.linalg.norm(inertial_momentum(s) - h0) / np.linalg.norm(h0)
    de = abs(energy(s) - t0) / t0
    assert dh < 1e-8, dh
    assert de < 1e-8, de
    assert abs(np.linalg.norm(s["q_bi"][0]) - 1.0) < 1e-12
    ref = dop853_one_orbit
    err_01 = attitude_error_rad(s["q_bi"][0], ref[:4])
    assert err_01 < 2e-5, err_01
    assert np.abs(s["omega_bi_b"][0] - ref[4:7]).max() < 1e-6
    s2 = propagate(batch(), 0.05, 108000)
    err_005 = attitude_error_rad(s2["q_bi"][0], ref[:4])
    ratio = err_01 / err_005
    assert 10.0 < ratio < 40.0, (err_01, err_005, ratio)
    print(f"dH/H={dh:.2e} dT/T={de:.2e} err(0.1s)={err_01:.2e} rad err(0.05s)={err_005:.2e} "
          f"rad ratio={ratio:.1f}")


def test_axisymmetric_nutation_matches_analytic():
    """Torque-free axisymmetric body: omega_t rotates at lambda = (Ia - It)/It wz in the body,
    and the symmetry axis cones about H at |H|/It in inertial space."""
    it, ia = 0.05, 0.02
    j = np.diag([it, it, ia])
    w0 = np.array([0.05, 0.0, 0.4])
    s = batch(inertia=j, axes=np.zeros((0, 3)), js=np.zeros(0), q=np.array([1.0, 0, 0, 0]),
              w=w0, wheel=np.zeros(0))
    dt, n = 0.05, 2000
    lam = (ia - it) / it * w0[2]
    h_i = j @ w0  # q = identity at t = 0
    rate_i = np.linalg.norm(h_i) / it
    worst_w, worst_axis = 0.0, 0.0
    for k in range(1, 11):
        propagate(s, dt, n // 10)
        t = k * dt * n / 10
        w_ref = np.array([0.05 * np.cos(lam * t), 0.05 * np.sin(lam * t), 0.4])
        worst_w = max(worst_w, np.abs(s["omega_bi_b"][0] - w_ref).max())
        z_i = R.quat_to_dcm(s["q_bi"][0]).T @ np.array([0.0, 0.0, 1.0])
        rot = R.quat_to_dcm(R.prv_to_quat(h_i / np.linalg.norm(h_i) * rate_i * t)).T  # active
        worst_axis = max(worst_axis, np.linalg.norm(z_i - rot @ np.array([0.0, 0.0, 1.0])))
    assert worst_w < 1e-9, worst_w  # rad/s (RK4 truncation at dt = 0.05 s: ~2e-10)
    assert worst_axis < 1e-8, worst_axis  # rad (unit-vector difference)


def test_dcm_kinematics_adot_equals_minus_skew_omega_a():
    """The DCM of the integrated quaternion satisfies A-dot = -[omega x] A (Crassidis)."""
    s = batch()
    dt = 0.01
    a_prev = R.quat_to_dcm(s["q_bi"][0])
    propagate(s, dt, 1)
    a_mid, w_mid = R.quat_to_dcm(s["q_bi"][0]), s["omega_bi_b"][0].copy()
    worst = 0.0
    for _ in range(200):
        propagate(s, dt, 1)
        a_next = R.quat_to_dcm(s["q_bi"][0])
        a_dot = (a_next - a_prev) / (2 * dt)
        worst = max(worst, np.abs(a_dot + R.skew(w_mid) @ a_mid).max())
        a_prev, a_mid, w_mid = a_mid, a_next, s["omega_bi_b"][0].copy()
    assert worst < 1e-6, worst  # 1/s; the central difference's own error is ~1e-7


def test_method_orders():
    """Euler is first order, RK4 with the exact quaternion propagator second (fourth for rates)."""
    x0 = D.pack_state(Q0, W0, WHEEL0)
    ref = solve_ivp(lambda t, x: D.attitude_derivative(x, INERTIA, AXES, JS), (0, 60.0), x0,
                    method="DOP853", rtol=1e-12, atol=1e-12).y[:4, -1]
    errs = {}
    steps = {"euler": 0.02, "rk4_exact_quat": 0.02, "rk4": 0.5}  # RK4 reaches 1e-13 below that
    for name, m in D.METHODS.items():
        e = []
        for dt in (steps[name], steps[name] / 2):
            s = propagate(batch(), dt, int(round(60 / dt)), m)
            e.append(attitude_error_rad(s["q_bi"][0], ref))
        errs[name] = e[0] / e[1]
    assert 1.7 < errs["euler"] < 2.3, errs
    assert 3.4 < errs["rk4_exact_quat"] < 4.6, errs
    assert 12 < errs["rk4"] < 20, errs


def test_exact_quaternion_propagator_is_exact_for_pure_spin():
    """Spin about a principal axis with no wheels: omega constant, q(t) known in closed form."""
    j = np.diag([0.05, 0.06, 0.04])
    w = np.array([0.0, 0.7, 0.0])
    s = batch(inertia=j, axes=np.zeros((0, 3)), js=np.zeros(0), q=np.array([1.0, 0, 0, 0]),
              w=w, wheel=np.zeros(0))
    propagate(s, 1.0, 1000, D.RK4_EXACT_QUAT)  # |w| dt = 0.7 rad per step
    ref = R.prv_to_quat(w * 1000.0 * 1.0)
    # exact per step, so only rounding: <= a few EPS per step, over 1000 steps
    assert attitude_error_rad(s["q_bi"][0], ref) < 64 * 1000 * EPS


def test_wheel_torque_exchanges_momentum():
    """A motor torque on a wheel along a principal axis spins the body the other way:
    omega_dot = -u / (J_axis - Js), wheel accelerates by u/Js - omega_dot; H_i unchanged."""
    j = np.diag([0.05, 0.06, 0.04])
    js = np.array([2e-5])
    s = batch(inertia=j, axes=np.array([[0.0, 0.0, 1.0]]), js=js, q=np.array([1.0, 0, 0, 0]),
              w=np.zeros(3), wheel=np.zeros(1))
    u = 1e-4
    s["wheel_torque"][:] = u
    propagate(s, 0.1, 100)  # 10 s
    wd = -u / (0.04 - js[0])
    # linear in time, so RK4 is exact: only rounding, <= ~N EPS of each value over N = 100 steps
    assert abs(s["omega_bi_b"][0, 2] - wd * 10.0) < 16 * 100 * EPS * abs(wd * 10.0)
    assert abs(s["wheel_rate"][0, 0] - (u / js[0] - wd) * 10.0) < 1e-8
    # body and wheel momenta (~1e-3 N m s each) cancel: rounding of ~N EPS of either
    assert np.linalg.norm(inertial_momentum(s)) < 16 * 100 * EPS * js[0] * (u / js[0]) * 10.0


def test_external_torque_changes_inertial_momentum():
    """dH_i/dt = dcm_ib tau: constant body torque about a principal axis from rest."""
    j = np.diag([0.05, 0.06, 0.04])
    s = batch(inertia=j, axes=np.zeros((0, 3)), js=np.zeros(0), q=np.array([1.0, 0, 0, 0]),
              w=np.zeros(3), wheel=np.zeros(0))
    s["torque_b"][:] = [0.0, 2e-6, 0.0]
    propagate(s, 0.1, 500)
    # omega linear, angle quadratic in time: RK4 is exact for the rate and its truncation for
    # the angle is O(dt^4 |w|^3 |w_dot|) ~ 1e-20 rad, so both bounds are rounding over N = 500
    assert abs(s["omega_bi_b"][0, 1] - 2e-6 / 0.06 * 50.0) < 16 * 500 * EPS * 2e-6 / 0.06 * 50.0
    angle = 0.5 * 2e-6 / 0.06 * 50.0**2
    assert attitude_error_rad(s["q_bi"][0], R.prv_to_quat([0, angle, 0])) < 16 * 500 * EPS


def test_inertia_rate_hook():
    """I-dot term of eq 50: spin about a principal axis, omega_dot = -J^-1 J_dot omega."""
    j = np.diag([0.05, 0.06, 0.04])
    jdot = np.diag([0.0, 0.0, 1e-3])
    x = D.pack_state([1.0, 0, 0, 0], [0, 0, 0.5], [])
    dx = D.attitude_derivative(x, j, np.zeros((0, 3)), np.zeros(0), inertia_rate_b=jdot)
    assert abs(dx[6] - (-1e-3 * 0.5 / 0.04)) < 64 * EPS * 1e-3 * 0.5 / 0.04


def test_linearisation_matches_analytic_gyroscopic_stiffness():
    """About rest with wheel momentum h_w: omega_dot = M^-1 ([h_w x] omega + tau - A u)."""
    x_e = D.pack_state([1.0, 0, 0, 0], np.zeros(3), WHEEL0)
    nw = len(JS)

    def f(x, u):
        return D.attitude_derivative(x, INERTIA, AXES, JS, torque_b=u[:3], wheel_torque=u[3:])

    a, b = D.numerical_jacobians(f, x_e, np.zeros(3 + nw))
    m = INERTIA - np.einsum("i,ij,ik->jk", JS, AXES, AXES)
    h_w = (JS * WHEEL0) @ AXES
    minv = np.linalg.inv(m)
    assert np.abs(a[1:4, 4:7] - 0.5 * np.eye(3)).max() < 1e-9
    assert np.abs(a[4:7, 4:7] - minv @ R.skew(h_w)).max() < 1e-7
    assert np.abs(b[4:7, :3] - minv).max() < 1e-6
    assert np.abs(b[4:7, 3:] + minv @ AXES.T).max() < 1e-6
    assert np.abs(b[7:, 3:] - (np.diag(1 / JS) + AXES @ minv @ AXES.T)).max() < 1e-3


def test_non_finite_input_flags_and_keeps_state():
    s = batch(n=3)
    s["torque_b"][1] = [np.nan, 0.0, 0.0]
    before = {k: v.copy() for k, v in s.items()}
    ok = np.ones(3, dtype=np.bool_)
    D.attitude_step(s["q_bi"], s["omega_bi_b"], s["wheel_rate"], s["inertia_b"],
                    s["inertia_rate_b"], s["wheel_axis_b"], s["wheel_inertia"], s["torque_b"],
                    s["wheel_torque"], 0.1, D.RK4, ok)
    assert ok.tolist() == [True, False, True]
    assert np.array_equal(s["q_bi"][1], before["q_bi"][1])
    assert np.array_equal(s["omega_bi_b"][1], before["omega_bi_b"][1])
    assert not np.array_equal(s["q_bi"][0], before["q_bi"][0])


def test_batch_members_are_independent_and_identical_to_single():
    single = propagate(batch(1), 0.1, 100)
    many = batch(5)
    many["omega_bi_b"][2] *= 2.0
    propagate(many, 0.1, 100)
    for n in (0, 1, 3, 4):
        assert np.array_equal(many["q_bi"][n], single["q_bi"][0])
    assert not np.array_equal(many["q_bi"][2], single["q_bi"][0])


def test_mass_properties():
    js, jt = D.disk_wheel_inertia(0.13, 0.0215, 0.018)
    assert js == pytest.approx(0.5 * 0.13 * 0.0215**2)
    assert jt == pytest.approx(0.13 / 12 * (3 * 0.0215**2 + 0.018**2))
    # eq 41 via the seed's Euler-angle construction (eq 30 + eq 25) for non-singular axes
    for axis in AXES:
        psi = np.arctan2(axis[1], axis[0])
        theta = -np.arcsin(axis[2])
        t = R.euler321_to_dcm(0.0, theta, psi)  # first row is the axis
        assert np.abs(t[0] - axis).max() < 16 * EPS
        ref = t.T @ np.diag([js, jt, jt]) @ t
        assert np.abs(D.wheel_inertia_body(axis, js, jt) - ref).max() < 64 * EPS * max(js, jt)
    # parallel-axis shift equals a sum over point masses' m S(r) S(r)^T
    r = np.array([0.02, -0.03, 0.01])
    s_r = R.skew(r)
    assert np.abs(D.parallel_axis(0.1, r) - 0.1 * s_r @ s_r.T).max() < 16 * EPS * 0.1 * (r @ r)
    total, spin = D.total_inertia(INERTIA, AXES, [0.13] * 3, [0.0215] * 3, [0.018] * 3,
                                  [[0.02, 0, 0], [0, 0.02, 0], [0, 0, 0.02]])
    assert np.allclose(spin, js)
    assert np.allclose(total, total.T) and np.all(np.linalg.eigvalsh(total) > 0)
