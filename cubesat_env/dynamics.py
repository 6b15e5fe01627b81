"""Rigid-body attitude dynamics with reaction wheels on arbitrary spin axes (compiled, batched).

State of N spacecraft (batch axis first):
    q_bi        (N, 4)  attitude quaternion, scalar first
    omega_bi_b  (N, 3)  body rate relative to ECI, body axes [rad/s]
    wheel_rate  (N, W)  each wheel's spin rate relative to the body about its axis [rad/s]
Parameters:
    inertia_b        (N, 3, 3) total inertia about the centre of mass with the wheels locked,
                               products of inertia included (Montalvo eqs 43, 79) [kg m^2]
    inertia_rate_b   (N, 3, 3) its time derivative, the I-dot hook of eq 50 (zeros if rigid)
    wheel_axis_b     (N, W, 3) unit spin axes in body axes
    wheel_inertia    (N, W)    spin-axis inertia of each wheel [kg m^2]
Inputs, held constant over a step:
    torque_b         (N, 3) external torque on the spacecraft, body axes [N m]
    wheel_torque     (N, W) motor torque applied to each wheel about +axis [N m]; the body feels
                            -wheel_torque * axis. Friction enters here as a negative motor torque.

Equations (the exact form of Montalvo eq 50 for a motor-torque input):
    H_b        = J omega + sum_i Js_i Omega_i a_i                       (total momentum, eq 44)
    (J - sum_i Js_i a_i a_i^T) omega_dot = tau - sum_i u_i a_i - omega x H_b - J_dot omega
    Omega_dot_i = u_i / Js_i - a_i . omega_dot
    q_dot      = 0.5 q (x) [0, omega] = 0.5 Xi(q) omega                  (eqs 46-49)
The seed's wheel acceleration alpha_i (eq 45) relates as u_i = Js_i (alpha_i + a_i . omega_dot).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .rotations import quat_propagate_exact_k

#: Integration methods of :func:`attitude_step`.
RK4 = 0  # classical RK4 of the full state [q, omega, wheel_rate] (Montalvo eq 84)
RK4_EXACT_QUAT = 1  # RK4 for the rates, exact Omega-bar propagator for q at the mean rate
EULER = 2  # explicit Euler (Montalvo eq 83), for comparison only

METHODS = {"rk4": RK4, "rk4_exact_quat": RK4_EXACT_QUAT, "euler": EULER}


# ------------------------------------------------------------------------------------------
# mass properties (eqs 40-43)
# ------------------------------------------------------------------------------------------


def disk_wheel_inertia(mass_kg, radius_m, height_m) -> tuple[np.ndarray, np.ndarray]:
    """(spin, transverse) inertia [kg m^2] of a solid disk wheel (Montalvo eq 40)."""
    m, r, h = (np.asarray(x, dtype=np.float64) for x in (mass_kg, radius_m, height_m))
    return 0.5 * m * r**2, m / 12.0 * (3.0 * r**2 + h**2)


def wheel_inertia_body(axis_b, spin_kgm2, transverse_kgm2) -> np.ndarray:
    """Inertia (..., 3, 3) of an axisymmetric wheel about its own centre, in body axes (eq 41).

    Equal to T^T diag(Js, Jt, Jt) T for any rotation T whose first row is the spin axis,
    written without the Euler-angle construction of eq 30 (which is singular for axes on z).
    """
    a = np.asarray(axis_b, dtype=np.float64)
    js = np.asarray(spin_kgm2, dtype=np.float64)[..., None, None]
    jt = np.asarray(transverse_kgm2, dtype=np.float64)[..., None, None]
    return jt * np.eye(3) + (js - jt) * a[..., :, None] * a[..., None, :]


def parallel_axis(mass_kg, r_b) -> np.ndarray:
    """m S(r) S(r)^T = m (|r|^2 I - r r^T) (..., 3, 3): point-mass shift to the centre (eq 42)."""
    r = np.asarray(r_b, dtype=np.float64)
    m = np.asarray(mass_kg, dtype=np.float64)[..., None, None]
    r2 = np.einsum("...i,...i", r, r)[..., None, None]
    return m * (r2 * np.eye(3) - r[..., :, None] * r[..., None, :])


def total_inertia(inertia_bus_b, wheel_axis_b, wheel_mass_kg, wheel_radius_m, wheel_height_m,
                  wheel_pos_b) -> tuple[np.ndarray, np.ndarray]:
    """Total locked inertia (3, 3) and wheel spin inertias (W,) of a bus plus disk wheels.

    inertia_bus_b is the bus without wheels about the system centre of mass (eq 79 form);
    the wheels add eq 41 + eq 42 each (eq 43).
    """
    js, jt = disk_wheel_inertia(wheel_mass_kg, wheel_radius_m, wheel_height_m)
    j_w = wheel_inertia_body(wheel_axis_b, js, jt) + parallel_axis(wheel_mass_kg, wheel_pos_b)
    return np.asarray(inertia_bus_b, dtype=np.float64) + j_w.sum(axis=0), js


# ------------------------------------------------------------------------------------------
# compiled derivative and integrators
# ------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _effective_inertia_inverse_k(inertia, axes, js):
    """Cofactors and 1/det of the effective inertia M = J - sum Js a a^T (symmetric):
    (c00, c01, c02, c11, c12, c22, inv_det), M^-1 = inv_det [c]. Constant over a step (the
    inertia rate enters the right-hand side only), so the RK4 stages share it."""
    j = inertia
    m00, m01, m02 = j[0, 0], j[0, 1], j[0, 2]
    m11, m12, m22 = j[1, 1], j[1, 2], j[2, 2]
    for i in range(js.shape[0]):
        a0, a1, a2 = axes[i, 0], axes[i, 1], axes[i, 2]
        m00 -= js[i] * a0 * a0
        m01 -= js[i] * a0 * a1
        m02 -= js[i] * a0 * a2
        m11 -= js[i] * a1 * a1
        m12 -= js[i] * a1 * a2
        m22 -= js[i] * a2 * a2
    c00 = m11 * m22 - m12 * m12
    c01 = m12 * m02 - m01 * m22
    c02 = m01 * m12 - m11 * m02
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    inv_det = 1.0 / (m00 * c00 + m01 * c01 + m02 * c02)
    return c00, c01, c02, c11, c12, c22, inv_det


@njit(cache=True, inline="always")
def _attitude_deriv_minv_k(x, inertia, inertia_rate, axes, js, torque, wheel_torque, minv, dx):
    """:func:`attitude_deriv_k` given minv = :func:`_effective_inertia_inverse_k`."""
    nw = js.shape[0]
    q0, q1, q2, q3 = x[0], x[1], x[2], x[3]
    w0, w1, w2 = x[4], x[5], x[6]
    j = inertia
    jd = inertia_rate
    # total angular momentum H = J w + sum Js Omega a; rhs = tau - sum u a - J_dot w
    h0 = j[0, 0] * w0 + j[0, 1] * w1 + j[0, 2] * w2
    h1 = j[1, 0] * w0 + j[1, 1] * w1 + j[1, 2] * w2
    h2 = j[2, 0] * w0 + j[2, 1] * w1 + j[2, 2] * w2
    r0 = torque[0] - (jd[0, 0] * w0 + jd[0, 1] * w1 + jd[0, 2] * w2)
    r1 = torque[1] - (jd[1, 0] * w0 + jd[1, 1] * w1 + jd[1, 2] * w2)
    r2 = torque[2] - (jd[2, 0] * w0 + jd[2, 1] * w1 + jd[2, 2] * w2)
    for i in range(nw):
        a0, a1, a2 = axes[i, 0], axes[i, 1], axes[i, 2]
        hw = js[i] * x[7 + i]
        h0 += hw * a0
        h1 += hw * a1
        h2 += hw * a2
        u = wheel_torque[i]
        r0 -= u * a0
        r1 -= u * a1
        r2 -= u * a2
    r0 -= w1 * h2 - w2 * h1
    r1 -= w2 * h0 - w0 * h2
    r2 -= w0 * h1 - w1 * h0
    # omega_dot = M^-1 rhs by cofactors of the symmetric M
    c00, c01, c02, c11, c12, c22, inv_det = minv
    wd0 = (c00 * r0 + c01 * r1 + c02 * r2) * inv_det
    wd1 = (c01 * r0 + c11 * r1 + c12 * r2) * inv_det
    wd2 = (c02 * r0 + c12 * r1 + c22 * r2) * inv_det
    dx[0] = 0.5 * (-q1 * w0 - q2 * w1 - q3 * w2)
    dx[1] = 0.5 * (q0 * w0 + q2 * w2 - q3 * w1)
    dx[2] = 0.5 * (q0 * w1 + q3 * w0 - q1 * w2)
    dx[3] = 0.5 * (q0 * w2 + q1 * w1 - q2 * w0)
    dx[4] = wd0
    dx[5] = wd1
    dx[6] = wd2
    for i in range(nw):
        dx[7 + i] = wheel_torque[i] / js[i] - (axes[i, 0] * wd0 + axes[i, 1] * wd1
                                              + axes[i, 2] * wd2)


@njit(cache=True, inline="always")
def attitude_deriv_k(x, inertia, inertia_rate, axes, js, torque, wheel_torque, dx):
    """Time derivative of one spacecraft's state x = [q(4), omega(3), wheel_rate(W)].

    Writes dx (same shape as x). The q part is 0.5 q (x) [0, omega]. Scalar arithmetic only
    (no temporaries), as this is the innermost loop of every step.
    """
    minv = _effective_inertia_inverse_k(inertia, axes, js)
    _attitude_deriv_minv_k(x, inertia, inertia_rate, axes, js, torque, wheel_torque, minv, dx)


@njit(cache=True, inline="always")
def rk4_stage_state_k(x, work, st, dt):
    """The state of RK4 stage st (1, 2, 3) into work[4]: x + c dt k_st, c = 1/2, 1/2, 1, from
    the previous stage's derivative work[st - 1] (work (5, len(x)): rows k1..k4, stage state).
    Shared by :func:`_step_one` and ``coupled.coupled_step_k`` (one RK4)."""
    h = 0.5 * dt if st < 3 else dt
    kp, xt = work[st - 1], work[4]
    for j in range(x.shape[0]):
        xt[j] = x[j] + h * kp[j]


@njit(cache=True, inline="always")
def rk4_finish_k(x, work, dt, method, out):
    """The end of one step from the stage derivatives in work (rows k1..k4; only k1 for
    EULER) into out: Euler, classical RK4, or RK4 with the exact Omega-bar quaternion
    propagator at the step's mean rate (RK4_EXACT_QUAT); then the quaternion renormalised."""
    n = x.shape[0]
    k1, k2, k3, k4, xt = work[0], work[1], work[2], work[3], work[4]
    if method == EULER:
        for j in range(n):
            out[j] = x[j] + dt * k1[j]
    else:
        for j in range(n):
            out[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if method == RK4_EXACT_QUAT:
            # rates from RK4 (their derivative does not depend on q); q by Omega-bar at the
            # step's mean rate: exact for constant rate, second order otherwise.
            for j in range(3):
                xt[j] = 0.5 * (x[4 + j] + out[4 + j])
            quat_propagate_exact_k(x[:4], xt[:3], dt, out[:4])
    # renormalise the quaternion once per step
    qn = np.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
    for j in range(4):
        out[j] /= qn


@njit(cache=True, inline="always")
def _step_one(x, inertia, inertia_rate, axes, js, torque, wheel_torque, dt, method, work, out):
    """Advance one spacecraft's packed state x by dt into out; work is (5, len(x)) scratch."""
    minv = _effective_inertia_inverse_k(inertia, axes, js)  # shared by the stages
    _attitude_deriv_minv_k(x, inertia, inertia_rate, axes, js, torque, wheel_torque, minv,
                           work[0])
    if method != EULER:
        for st in range(1, 4):
            rk4_stage_state_k(x, work, st, dt)
            _attitude_deriv_minv_k(work[4], inertia, inertia_rate, axes, js, torque,
                                   wheel_torque, minv, work[st])
    rk4_finish_k(x, work, dt, method, out)


@njit(cache=True)
def attitude_step(q_bi, omega_bi_b, wheel_rate, inertia_b, inertia_rate_b, wheel_axis_b,
                  wheel_inertia, torque_b, wheel_torque, dt_s, method, ok):
    """Advance N spacecraft by dt_s in place; see the module docstring for shapes.

    ok (N,) bool receives False for a spacecraft whose new state would be non-finite: its
    state is then left unchanged (the front end raises), so a NaN never enters the state.
    """
    n_sc = q_bi.shape[0]
    nw = wheel_rate.shape[1]
    x = np.empty(7 + nw)
    y = np.empty(7 + nw)
    work = np.empty((5, 7 + nw))
    for n in range(n_sc):
        x[:4] = q_bi[n]
        x[4:7] = omega_bi_b[n]
        x[7:] = wheel_rate[n]
        _step_one(x, inertia_b[n], inertia_rate_b[n], wheel_axis_b[n], wheel_inertia[n],
                  torque_b[n], wheel_torque[n], dt_s, method, work, y)
        good = True
        for j in range(7 + nw):
            if not np.isfinite(y[j]):
                good = False
        ok[n] = good
        if good:
            q_bi[n] = y[:4]
            omega_bi_b[n] = y[4:7]
            wheel_rate[n] = y[7:]


@njit(cache=True)
def angular_momentum_b_k(omega, wheel_rate, inertia, axes, js, out):
    """Total angular momentum in body axes, H_b = J omega + sum Js Omega a (eq 44)."""
    for r in range(3):
        out[r] = inertia[r, 0] * omega[0] + inertia[r, 1] * omega[1] + inertia[r, 2] * omega[2]
    for i in range(js.shape[0]):
        for r in range(3):
            out[r] += js[i] * wheel_rate[i] * axes[i, r]


@njit(cache=True)
def kinetic_energy_k(omega, wheel_rate, inertia, axes, js):
    """Rotational kinetic energy [J] of body plus wheels."""
    t = 0.0
    for r in range(3):
        for c in range(3):
            t += 0.5 * omega[r] * inertia[r, c] * omega[c]
    for i in range(js.shape[0]):
        aw = axes[i, 0] * omega[0] + axes[i, 1] * omega[1] + axes[i, 2] * omega[2]
        t += js[i] * wheel_rate[i] * aw + 0.5 * js[i] * wheel_rate[i] ** 2
    return t


@njit(cache=True)
def attitude_propagate(q_bi, omega_bi_b, wheel_rate, inertia_b, inertia_rate_b, wheel_axis_b,
                       wheel_inertia, torque_b, wheel_torque, dt_s, method, n_steps, ok):
    """n_steps of :func:`attitude_step` with constant inputs, entirely in compiled code."""
    for _ in range(n_steps):
        attitude_step(q_bi, omega_bi_b, wheel_rate, inertia_b, inertia_rate_b, wheel_axis_b,
                      wheel_inertia, torque_b, wheel_torque, dt_s, method, ok)


# ------------------------------------------------------------------------------------------
# Python conveniences (single spacecraft): packed derivative, momentum, energy, Jacobians
# ------------------------------------------------------------------------------------------


def pack_state(q_bi, omega_bi_b, wheel_rate) -> np.ndarray:
    """Packed state [q(4), omega(3), wheel_rate(W)] of one spacecraft."""
    return np.concatenate([np.asarray(q_bi, float), np.asarray(omega_bi_b, float),
                           np.asarray(wheel_rate, float)])


def attitude_derivative(x, inertia_b, wheel_axis_b, wheel_inertia, torque_b=None,
                        wheel_torque=None, inertia_rate_b=None) -> np.ndarray:
    """x-dot of one spacecraft's packed state (same equations as the compiled step)."""
    x = np.asarray(x, dtype=np.float64)
    axes = np.asarray(wheel_axis_b, dtype=np.float64).reshape(-1, 3)
    js = np.asarray(wheel_inertia, dtype=np.float64).reshape(-1)
    tau = np.zeros(3) if torque_b is None else np.asarray(torque_b, dtype=np.float64)
    u = np.zeros(js.shape[0]) if wheel_torque is None else np.asarray(wheel_torque, float)
    jdot = np.zeros((3, 3)) if inertia_rate_b is None else np.asarray(inertia_rate_b, float)
    dx = np.empty_like(x)
    attitude_deriv_k(x, np.asarray(inertia_b, dtype=np.float64), jdot, axes, js, tau, u, dx)
    return dx


def numerical_jacobians(f, x_e, u_e, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx and B = df/du at (x_e, u_e) by central differences (Montalvo eqs 81-82).

    f(x, u) -> x_dot. Step eps scaled by max(1, |x_j|). Returns A (n, n), B (n, m).
    """
    x_e = np.asarray(x_e, dtype=np.float64)
    u_e = np.asarray(u_e, dtype=np.float64)

    def jac(g, z):
        cols = []
        for j in range(z.size):
            h = eps * max(1.0, abs(z[j]))
            zp, zm = z.copy(), z.copy()
            zp[j] += h
            zm[j] -= h
            cols.append((g(zp) - g(zm)) / (2.0 * h))
        return np.stack(cols, axis=-1)

    a = jac(lambda z: np.asarray(f(z, u_e), dtype=np.float64), x_e)
    b = jac(lambda z: np.asarray(f(x_e, z), dtype=np.float64), u_e)
    return a, b
