"""Multiplicative extended Kalman filter (MEKF) with gyro bias, Murrell's form.

Seed 000 sec. 7 (after Markley & Crassidis 2014, ch. 6; Lefferts, Markley & Shuster 1982,
J. Guid. Control 5(5) 417-429; Murrell 1978, AIAA 78-1248) and seed 001 secs. 10.9-10.10,
converted to the project's convention (scalar-first Hamilton product, docs/conventions.md).

State: ``q_hat`` (4,) = estimated q_bi, ``beta_hat`` (3,) gyro bias [rad/s], ``P`` (6, 6) the
covariance of the error state ``x = [delta_alpha, delta_beta]`` defined by

    q_true = q_hat (x) dq(delta_alpha),  dq ~ [1, delta_alpha/2]   (body-axes error)
    beta_true = beta_hat + delta_beta.

Gyro (Farrenkopf): ``omega_meas = omega + beta + eta_v``, ``beta_dot = eta_u``. With
``omega_hat = omega_meas - beta_hat`` the error obeys (derivation in docs/estimation.md)

    d/dt delta_alpha = -[omega_hat x] delta_alpha - delta_beta - eta_v
    d/dt delta_beta  = eta_u

so ``F = [[-[w x], -I], [0, 0]]``, and the exact transition over dt for constant omega_hat is
seed 000's closed form (``w = omega_hat``, ``|w| = wn``):

    Phi_11 = I - [w x] sin(wn dt)/wn + [w x]^2 (1 - cos(wn dt))/wn^2       (= exp(-[w x] dt))
    Phi_12 = [w x] (1 - cos(wn dt))/wn^2 - I dt - [w x]^2 (wn dt - sin(wn dt))/wn^3
    Phi_21 = 0, Phi_22 = I.

Discrete process noise (the standard closed form, Markley & Crassidis 2014 eq 6.93, exact for
omega_hat = 0; the rotation of the noise over one step is neglected, O(wn dt)):

    Q_11 = (sigma_v^2 dt + sigma_u^2 dt^3 / 3) I,  Q_12 = Q_21 = -(sigma_u^2 dt^2 / 2) I,
    Q_22 = sigma_u^2 dt I

(the minus sign of Q_12 comes from the -delta_beta in d/dt delta_alpha; seed 000 carries it in
its noise matrix Gamma = diag(-I, I)). The gyro of :mod:`cubesat_env.sensors.gyro` outputs the
interval *average* of the continuous model, so propagating from t_k to t_k+1 with the sample
taken at t_k+1 makes this Q exact for its noise.

Propagation: ``q_hat <- Omega_bar(omega_hat, dt) q_hat`` (``rotations.quat_propagate_exact_k``),
``beta_hat`` constant, ``P <- Phi P Phi^T + Q`` (block form, no 6x6 products).

Vector measurement ``b = dcm(q) r + v``, ``E{v v^T} = R``: with ``dcm(q_true) = (I - [da x])
dcm(q_hat)``, ``b = dcm(q_hat) r + [dcm(q_hat) r x] da + v`` so ``H = [[h x], 0]``,
``h = dcm(q_hat) r``, residual ``b - h``. Magnetometer (field in T, the onboard field model
as reference), sun sensor, horizon sensor (r = nadir in ECI) all use it; for unit directions
``R = sigma^2 I`` is exact for the update: the along-b part of the residual is second order
and ``H^T`` annihilates b (Shuster 1989; Markley & Crassidis 2014 sec. 6.2.2).

Star tracker ``q_meas = q_true (x) dq(theta)``: residual ``prv(quat_error(q_meas, q_hat)) =
delta_alpha + theta + O(2)``, so ``H = [I, 0]``, ``R = E{theta theta^T}`` in body axes.

Every update is Joseph form and is followed by the reset
``q_hat <- normalise(q_hat (x) [1, da/2])``, ``beta_hat <- beta_hat + dbeta``; several
measurements at one time are processed sequentially (each updates P and the estimate).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .._stack import stack_empty
from ..rotations import quat_error_k, quat_propagate_exact_k, quat_rotate_k, quat_to_prv_k
from ._common import (
    WORK_ROWS,
    AttitudeFilterBase,
    batch,
    batch_gate,
    batch_scalar,
    batch_valid,
    linear_update_k,
    multiplicative_reset_k,
    noise_cov,
    unit_quats,
)

__all__ = [
    "MEKF",
    "mekf_phi",
    "mekf_process_noise",
    "mekf_phi_k",
    "mekf_process_noise_k",
    "mekf_propagate_k",
    "mekf_propagate_batch",
    "mekf_update_vector_k",
    "mekf_update_vector_batch",
    "mekf_update_star_tracker_k",
    "mekf_update_star_tracker_batch",
    "star_tracker_covariance_b",
]


# ------------------------------------------------------------------------------------------
# kernels
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def _phi_coeffs(w, dt):
    """(sin(x)/wn, (1 - cos x)/wn^2, (x - sin x)/wn^3) with x = wn dt, series below 1e-2."""
    wn2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    wn = math.sqrt(wn2)
    x = wn * dt
    if x < 1e-2:
        x2 = x * x
        a1 = dt * (1.0 - x2 / 6.0 + x2 * x2 / 120.0)
        a2 = dt * dt * (0.5 - x2 / 24.0 + x2 * x2 / 720.0)
        a3 = dt * dt * dt * (1.0 / 6.0 - x2 / 120.0 + x2 * x2 / 5040.0)
    else:
        s = math.sin(x)
        a1 = s / wn
        a2 = (1.0 - math.cos(x)) / wn2
        a3 = (x - s) / (wn2 * wn)
    return a1, a2, a3


@njit(cache=True)
def _phi_blocks_k(w, dt, a, b):
    """Phi_11 (3,3) into a and Phi_12 (3,3) into b for omega_hat w [rad/s] over dt [s]."""
    a1, a2, a3 = _phi_coeffs(w, dt)
    wn2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    for i in range(3):
        for j in range(3):
            ww = w[i] * w[j] - (wn2 if i == j else 0.0)  # [w x]^2 = w w^T - |w|^2 I
            a[i, j] = a2 * ww
            b[i, j] = -a3 * ww
        a[i, i] += 1.0
        b[i, i] -= dt
    # skew parts: [w x] = [[0, -w2, w1], [w2, 0, -w0], [-w1, w0, 0]]
    a[0, 1] += a1 * w[2]
    a[0, 2] -= a1 * w[1]
    a[1, 0] -= a1 * w[2]
    a[1, 2] += a1 * w[0]
    a[2, 0] += a1 * w[1]
    a[2, 1] -= a1 * w[0]
    b[0, 1] -= a2 * w[2]
    b[0, 2] += a2 * w[1]
    b[1, 0] += a2 * w[2]
    b[1, 2] -= a2 * w[0]
    b[2, 0] -= a2 * w[1]
    b[2, 1] += a2 * w[0]


@njit(cache=True)
def mekf_phi_k(omega_hat, dt, out):
    """Closed-form state transition Phi (6,6) of the error state over dt (seed 000 sec. 7)."""
    for i in range(6):
        for j in range(6):
            out[i, j] = 0.0
    _phi_blocks_k(omega_hat, dt, out[0:3, 0:3], out[0:3, 3:6])
    for i in range(3):
        out[3 + i, 3 + i] = 1.0


@njit(cache=True)
def mekf_process_noise_k(dt, sigma_v, sigma_u, out):
    """Discrete process noise Q (6,6) for the Farrenkopf gyro; sigma_v, sigma_u (3,) per axis."""
    for i in range(6):
        for j in range(6):
            out[i, j] = 0.0
    for i in range(3):
        su2 = sigma_u[i] * sigma_u[i]
        out[i, i] = sigma_v[i] * sigma_v[i] * dt + su2 * dt * dt * dt / 3.0
        out[i, 3 + i] = out[3 + i, i] = -0.5 * su2 * dt * dt
        out[3 + i, 3 + i] = su2 * dt


@njit(cache=True)
def mekf_propagate_k(q, beta, p, omega_meas, dt, sigma_v, sigma_u, work):
    """Propagate one spacecraft's MEKF over dt [s] with the gyro sample omega_meas (3,) [rad/s].

    q (4,), beta (3,), p (6,6) updated in place; sigma_v (3,) [rad/s^0.5], sigma_u (3,)
    [rad/s^1.5]; work (WORK_ROWS, 6) scratch.
    """
    w = work[26, 0:3]
    for i in range(3):
        w[i] = omega_meas[i] - beta[i]
    qn = work[27, 0:4]
    quat_propagate_exact_k(q, w, dt, qn)
    nrm = math.sqrt(qn[0] ** 2 + qn[1] ** 2 + qn[2] ** 2 + qn[3] ** 2)
    for i in range(4):
        q[i] = qn[i] / nrm
    a = stack_empty((3, 3))
    b = stack_empty((3, 3))
    m1 = stack_empty((3, 3))
    m2 = stack_empty((3, 3))
    _phi_blocks_k(w, dt, a, b)
    # M1 = A Paa + B Pba, M2 = A Pab + B Pbb
    for i in range(3):
        for j in range(3):
            s1 = 0.0
            s2 = 0.0
            for k in range(3):
                s1 += a[i, k] * p[k, j] + b[i, k] * p[3 + k, j]
                s2 += a[i, k] * p[k, 3 + j] + b[i, k] * p[3 + k, 3 + j]
            m1[i, j] = s1
            m2[i, j] = s2
    dt2 = dt * dt
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += m1[i, k] * a[j, k] + m2[i, k] * b[j, k]
            p[i, j] = s
            p[i, 3 + j] = m2[i, j]
            p[3 + j, i] = m2[i, j]
    for i in range(3):
        su2 = sigma_u[i] * sigma_u[i]
        p[i, i] += sigma_v[i] * sigma_v[i] * dt + su2 * dt2 * dt / 3.0
        p[i, 3 + i] -= 0.5 * su2 * dt2
        p[3 + i, i] -= 0.5 * su2 * dt2
        p[3 + i, 3 + i] += su2 * dt
    for i in range(3):
        for j in range(i + 1, 3):
            m = 0.5 * (p[i, j] + p[j, i])
            p[i, j] = m
            p[j, i] = m


@njit(cache=True)
def mekf_update_vector_k(q, beta, p, b, r, sigma, gate, work):
    """Vector-measurement update b = dcm(q) r + v, E{v v^T} = diag(sigma^2) (in place).

    b (3,) measured in body axes, r (3,) the reference in ECI (same units: unit directions
    with sigma in rad, or the field in T with sigma in T); sigma (3,) per body axis. Returns
    the normalised innovation squared; skipped when it exceeds gate (inf: never).
    """
    h = work[25, 3:6]
    y = work[25, 0:3]
    quat_rotate_k(q, r, h)
    for i in range(3):
        y[i] = b[i] - h[i]
    hm = stack_empty((3, 3))
    rm = stack_empty((3, 3))
    # H_att = [h x]
    hm[0, 0] = 0.0
    hm[0, 1] = -h[2]
    hm[0, 2] = h[1]
    hm[1, 0] = h[2]
    hm[1, 1] = 0.0
    hm[1, 2] = -h[0]
    hm[2, 0] = -h[1]
    hm[2, 1] = h[0]
    hm[2, 2] = 0.0
    for i in range(3):
        for j in range(3):
            rm[i, j] = sigma[i] * sigma[i] if i == j else 0.0
    nis = linear_update_k(q, beta, p, y, hm, rm, gate, work)
    if nis <= gate:
        multiplicative_reset_k(q, beta, work[24], work[27, 0:4])
    return nis


@njit(cache=True)
def mekf_update_star_tracker_k(q, beta, p, q_meas, r_cov, gate, work):
    """Star-tracker update with q_meas (4,) = q_true (x) dq(theta), E{theta theta^T} = r_cov
    (3,3) [rad^2] in body axes. Residual prv(quat_error(q_meas, q_hat)), H = [I, 0]. Returns
    the normalised innovation squared; skipped when it exceeds gate."""
    dq = work[27, 0:4]
    quat_error_k(q_meas, q, dq)
    y = work[25, 0:3]
    quat_to_prv_k(dq, y)
    hm = stack_empty((3, 3))
    for i in range(3):
        for j in range(3):
            hm[i, j] = 1.0 if i == j else 0.0
    nis = linear_update_k(q, beta, p, y, hm, r_cov, gate, work)
    if nis <= gate:
        multiplicative_reset_k(q, beta, work[24], work[27, 0:4])
    return nis


# ------------------------------------------------------------------------------------------
# batched loops (leading axis N; lanes with valid[n] False are left untouched)
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def mekf_propagate_batch(q, beta, p, omega_meas, dt, sigma_v, sigma_u, valid):
    """N filters: q (N,4), beta (N,3), p (N,6,6), omega_meas (N,3), dt (N,), sigma_* (N,3)."""
    work = np.empty((WORK_ROWS, 6))
    for n in range(q.shape[0]):
        if valid[n]:
            mekf_propagate_k(q[n], beta[n], p[n], omega_meas[n], dt[n], sigma_v[n], sigma_u[n],
                             work)


@njit(cache=True)
def mekf_update_vector_batch(q, beta, p, b, r, sigma, gate, valid, nis):
    """N vector updates: b, r, sigma (N,3), gate (N,), valid (N,); nis (N,) written (NaN
    where not valid)."""
    work = np.empty((WORK_ROWS, 6))
    for n in range(q.shape[0]):
        if valid[n]:
            nis[n] = mekf_update_vector_k(q[n], beta[n], p[n], b[n], r[n], sigma[n], gate[n],
                                          work)
        else:
            nis[n] = math.nan


@njit(cache=True)
def mekf_update_star_tracker_batch(q, beta, p, q_meas, r_cov, gate, valid, nis):
    """N star-tracker updates: q_meas (N,4), r_cov (N,3,3), gate (N,), valid (N,); nis (N,)."""
    work = np.empty((WORK_ROWS, 6))
    for n in range(q.shape[0]):
        if valid[n]:
            nis[n] = mekf_update_star_tracker_k(q[n], beta[n], p[n], q_meas[n], r_cov[n],
                                                gate[n], work)
        else:
            nis[n] = math.nan


@njit(cache=True)
def _phi_q_batch(omega_hat, dt, sigma_v, sigma_u, phi, qd):
    for n in range(omega_hat.shape[0]):
        mekf_phi_k(omega_hat[n], dt[n], phi[n])
        mekf_process_noise_k(dt[n], sigma_v[n], sigma_u[n], qd[n])


# ------------------------------------------------------------------------------------------
# public API
# ------------------------------------------------------------------------------------------


def _flat(x: ArrayLike, core: tuple[int, ...]) -> tuple[tuple[int, ...], NDArray[np.float64]]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim < len(core) or a.shape[a.ndim - len(core):] != core:
        raise ValueError(f"expected trailing shape {core}, got {a.shape}")
    shape = a.shape[:a.ndim - len(core)]
    return shape, np.ascontiguousarray(a.reshape(-1, *core))


def mekf_phi(omega_hat: ArrayLike, dt_s: ArrayLike) -> NDArray[np.float64]:
    """Closed-form error-state transition Phi (..., 6, 6) for omega_hat (..., 3) [rad/s]."""
    shape, w = _flat(omega_hat, (3,))
    n = w.shape[0]
    dt = batch_scalar("dt_s", np.broadcast_to(np.asarray(dt_s, float), shape).reshape(-1), n)
    phi = np.empty((n, 6, 6))
    _phi_q_batch(batch("omega_hat", w, n, (3,)), dt, np.zeros((n, 3)), np.zeros((n, 3)), phi,
             np.empty((n, 6, 6)))
    return phi.reshape((*shape, 6, 6))


def mekf_process_noise(dt_s: float, sigma_v_rad_per_sqrt_s: ArrayLike,
                       sigma_u_rad_per_s_sqrt_s: ArrayLike) -> NDArray[np.float64]:
    """Discrete process noise Q (6, 6) of the error state for one step dt_s [s]."""
    sv = batch("sigma_v_rad_per_sqrt_s", sigma_v_rad_per_sqrt_s, 1, (3,))
    su = batch("sigma_u_rad_per_s_sqrt_s", sigma_u_rad_per_s_sqrt_s, 1, (3,))
    dt = batch_scalar("dt_s", dt_s, 1)
    phi = np.empty((1, 6, 6))
    qd = np.empty((1, 6, 6))
    _phi_q_batch(np.zeros((1, 3)), dt, sv, su, phi, qd)
    return qd[0]


def star_tracker_covariance_b(dcm_sb: ArrayLike, sigma_cross_rad: float,
                              sigma_roll_rad: float) -> NDArray[np.float64]:
    """Body-axes covariance (3, 3) [rad^2] of a star tracker's error rotation:
    ``dcm_sb^T diag(sc^2, sc^2, sr^2) dcm_sb`` (sensors.star_tracker: theta_b = dcm_sb^T
    theta_s, boresight = sensor +z)."""
    c = np.asarray(dcm_sb, dtype=np.float64)
    if c.shape != (3, 3) or not np.allclose(c @ c.T, np.eye(3), atol=1e-9):
        raise ValueError("dcm_sb must be a (3, 3) rotation matrix")
    if not (sigma_cross_rad > 0 and sigma_roll_rad > 0):
        raise ValueError("sigma_cross_rad and sigma_roll_rad must be > 0")
    return c.T @ np.diag([sigma_cross_rad ** 2, sigma_cross_rad ** 2, sigma_roll_rad ** 2]) @ c


class MEKF(AttitudeFilterBase):
    """N multiplicative EKFs with gyro bias (module docstring); state arrays q_hat (N, 4),
    beta_hat (N, 3), P (N, 6, 6) are updated in place by the compiled batch kernels.

    ``MEKF(n, sigma_v_rad_per_sqrt_s, sigma_u_rad_per_s_sqrt_s, q_hat=None, beta_hat=None,
    p=None)``; see :class:`AttitudeFilterBase` for the defaults.
    """

    def propagate(self, omega_meas: ArrayLike, dt_s: ArrayLike,
                  valid: ArrayLike | None = None) -> None:
        """Propagate over dt_s [s] (scalar or (N,)) with the gyro samples (N, 3) [rad/s]."""
        mekf_propagate_batch(self.q_hat, self.beta_hat, self.P,
                         batch("omega_meas", omega_meas, self.n, (3,)),
                         batch_scalar("dt_s", dt_s, self.n), self.sigma_v, self.sigma_u,
                         batch_valid(valid, self.n))

    def update_vector(self, b: ArrayLike, r: ArrayLike, sigma: ArrayLike,
                      valid: ArrayLike | None = None, gate: ArrayLike = np.inf
                      ) -> NDArray[np.float64]:
        """Vector update b (N, 3) body, r (N, 3) ECI, sigma per body axis (scalar, (3,),
        (N, 3)) in the units of b; returns the NIS (N,) (NaN where not valid)."""
        s = batch("sigma", sigma, self.n, (3,))
        if np.any(s <= 0):
            raise ValueError("sigma must be > 0")
        nis = np.empty(self.n)
        mekf_update_vector_batch(self.q_hat, self.beta_hat, self.P, batch("b", b, self.n, (3,)),
                             batch("r", r, self.n, (3,)), s,
                             batch_gate(gate, self.n), batch_valid(valid, self.n), nis)
        return nis

    def update_star_tracker(self, q_meas: ArrayLike, sigma: ArrayLike | None = None,
                            valid: ArrayLike | None = None, gate: ArrayLike = np.inf,
                            r_cov: ArrayLike | None = None) -> NDArray[np.float64]:
        """Star-tracker update with q_meas (N, 4); noise as sigma per body axis [rad] (scalar,
        (3,), (N, 3)) or r_cov (3, 3)/(N, 3, 3) [rad^2] (star_tracker_covariance_b)."""
        rc = noise_cov("sigma", sigma, r_cov, self.n)
        nis = np.empty(self.n)
        mekf_update_star_tracker_batch(self.q_hat, self.beta_hat, self.P,
                                   unit_quats("q_meas", q_meas, self.n), rc,
                                   batch_gate(gate, self.n), batch_valid(valid, self.n), nis)
        return nis
