"""Steady-state Kalman filter of the attitude-error model (seed 000 sec. 9).

About a constant body rate (e.g. inertial pointing, omega = 0) the MEKF's error model is
time-invariant: ``x_k+1 = Phi x_k + w``, ``E{w w^T} = Q`` (closed forms of :mod:`.mekf`), with
star-tracker updates ``y = H x + v``, ``H = [I, 0]``, ``E{v v^T} = R``. Its covariance then
converges to the solution of the discrete algebraic Riccati equation (DARE)

    P- = Phi P- Phi^T - Phi P- H^T (H P- H^T + R)^-1 H P- Phi^T + Q

and the gain to the constant ``K = P- H^T (H P- H^T + R)^-1`` (Markley & Crassidis 2014
sec. 6.4; Anderson & Moore 1979 ch. 4). The steady-state filter keeps the MEKF's nonlinear
propagation and multiplicative reset but replaces the covariance recursion by K: no 6x6
arithmetic at run time.

:func:`solve_dare` solves the control-form DARE by the structure-preserving doubling algorithm
(Chu, Fan & Lin 2005, Linear Algebra Appl. 396, 55-80; quadratic convergence), so no scipy is
needed (scipy.linalg.solve_discrete_are is the independent reference in the tests).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..rotations import quat_error_k, quat_propagate_exact_k, quat_to_prv_k
from ._common import batch, batch_scalar, batch_valid, multiplicative_reset_k, unit_quats
from .mekf import mekf_phi, mekf_process_noise

__all__ = [
    "SteadyStateKF",
    "SteadyStateFilter",
    "solve_dare",
    "steady_state_gain",
    "attitude_steady_state",
    "steady_state_propagate_k",
    "steady_state_update_k",
    "steady_state_propagate_batch",
    "steady_state_update_batch",
]


class SteadyStateKF(NamedTuple):
    """Steady-state filter: gain (n, m), a-priori and a-posteriori covariances (n, n)."""

    gain: NDArray[np.float64]
    p_prior: NDArray[np.float64]
    p_post: NDArray[np.float64]


def solve_dare(a: ArrayLike, b: ArrayLike, q: ArrayLike, r: ArrayLike, tol: float = 1e-14,
               max_iter: int = 200) -> NDArray[np.float64]:
    """X (n, n) solving ``X = A^T X A - A^T X B (R + B^T X B)^-1 B^T X A + Q`` (control form).

    A (n, n), B (n, m), Q (n, n) symmetric >= 0, R (m, m) > 0; (A, B) stabilisable and
    (A, Q) detectable. Structure-preserving doubling: ``A_k+1 = A_k (I + G_k H_k)^-1 A_k``,
    ``G_k+1 = G_k + A_k (I + G_k H_k)^-1 G_k A_k^T``,
    ``H_k+1 = H_k + A_k^T H_k (I + G_k H_k)^-1 A_k``, from A, G = B R^-1 B^T, H = Q; H -> X.
    """
    aa = np.asarray(a, dtype=np.float64)
    bb = np.asarray(b, dtype=np.float64)
    qq = np.asarray(q, dtype=np.float64)
    rr = np.asarray(r, dtype=np.float64)
    n = aa.shape[0]
    if aa.shape != (n, n) or bb.ndim != 2 or bb.shape[0] != n or qq.shape != (n, n) \
            or rr.shape != (bb.shape[1],) * 2:
        raise ValueError("shapes must be A (n, n), B (n, m), Q (n, n), R (m, m)")
    for name, x in (("A", aa), ("B", bb), ("Q", qq), ("R", rr)):
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be finite")
    if np.any(np.linalg.eigvalsh(0.5 * (rr + rr.T)) <= 0):
        raise ValueError("R must be positive definite")
    ak = aa.copy()
    gk = bb @ np.linalg.solve(rr, bb.T)
    hk = 0.5 * (qq + qq.T)
    eye = np.eye(n)
    for _ in range(max_iter):
        w = eye + gk @ hk
        wa = np.linalg.solve(w, ak)
        wg = np.linalg.solve(w, gk)
        a_next = ak @ wa
        g_next = gk + ak @ wg @ ak.T
        h_next = hk + ak.T @ hk @ wa
        g_next = 0.5 * (g_next + g_next.T)
        h_next = 0.5 * (h_next + h_next.T)
        done = np.linalg.norm(h_next - hk, np.inf) <= tol * max(1.0, np.linalg.norm(h_next,
                                                                                    np.inf))
        ak, gk, hk = a_next, g_next, h_next
        if done:
            return hk
    raise ValueError("the doubling iteration did not converge (is (A, B) stabilisable and "
                     "(A, Q) detectable?)")


def steady_state_gain(phi: ArrayLike, h: ArrayLike, qd: ArrayLike, r: ArrayLike
                      ) -> SteadyStateKF:
    """Steady-state Kalman gain and covariances of ``x+ = Phi x + w`` (Qd), ``y = H x + v`` (R)."""
    ph = np.asarray(phi, dtype=np.float64)
    hh = np.asarray(h, dtype=np.float64)
    rr = np.asarray(r, dtype=np.float64)
    p_prior = solve_dare(ph.T, hh.T, qd, rr)
    s = hh @ p_prior @ hh.T + rr
    k = np.linalg.solve(s, hh @ p_prior).T
    a = np.eye(ph.shape[0]) - k @ hh
    p_post = a @ p_prior @ a.T + k @ rr @ k.T  # Joseph form (== (I - K H) P- at the optimum)
    return SteadyStateKF(k, p_prior, 0.5 * (p_post + p_post.T))


def attitude_steady_state(dt_s: float, sigma_v_rad_per_sqrt_s: ArrayLike,
                          sigma_u_rad_per_s_sqrt_s: ArrayLike, r_cov: ArrayLike,
                          omega_b: ArrayLike = (0.0, 0.0, 0.0)) -> SteadyStateKF:
    """Steady state of the MEKF error model (6 states) with star-tracker updates every dt_s.

    r_cov (3, 3) [rad^2] star-tracker noise in body axes (mekf.star_tracker_covariance_b);
    omega_b (3,) the constant bias-corrected rate [rad/s] of the linearisation.
    """
    phi = mekf_phi(np.asarray(omega_b, dtype=np.float64), dt_s)
    qd = mekf_process_noise(dt_s, sigma_v_rad_per_sqrt_s, sigma_u_rad_per_s_sqrt_s)
    h = np.hstack([np.eye(3), np.zeros((3, 3))])
    return steady_state_gain(phi, h, qd, np.asarray(r_cov, dtype=np.float64))


# ------------------------------------------------------------------------------------------
# the constant-gain filter (kernels, batch loops, class)
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def steady_state_propagate_k(q, beta, omega_meas, dt):
    """q <- Omega_bar(omega_meas - beta, dt) q (normalised); beta constant."""
    w = np.empty(3)
    for i in range(3):
        w[i] = omega_meas[i] - beta[i]
    qn = np.empty(4)
    quat_propagate_exact_k(q, w, dt, qn)
    nrm = math.sqrt(qn[0] ** 2 + qn[1] ** 2 + qn[2] ** 2 + qn[3] ** 2)
    for i in range(4):
        q[i] = qn[i] / nrm


@njit(cache=True)
def steady_state_update_k(q, beta, q_meas, gain):
    """Constant-gain star-tracker update: dx = K prv(quat_error(q_meas, q)), then the reset."""
    dq = np.empty(4)
    quat_error_k(q_meas, q, dq)
    y = np.empty(3)
    quat_to_prv_k(dq, y)
    dx = np.empty(6)
    for i in range(6):
        dx[i] = gain[i, 0] * y[0] + gain[i, 1] * y[1] + gain[i, 2] * y[2]
    multiplicative_reset_k(q, beta, dx, dq)


@njit(cache=True)
def steady_state_propagate_batch(q, beta, omega_meas, dt, valid):
    """N filters: q (N,4), beta (N,3), omega_meas (N,3), dt (N,), valid (N,)."""
    for n in range(q.shape[0]):
        if valid[n]:
            steady_state_propagate_k(q[n], beta[n], omega_meas[n], dt[n])


@njit(cache=True)
def steady_state_update_batch(q, beta, q_meas, gain, valid):
    """N updates: q_meas (N,4), gain (N,6,3), valid (N,)."""
    for n in range(q.shape[0]):
        if valid[n]:
            steady_state_update_k(q[n], beta[n], q_meas[n], gain[n])


class SteadyStateFilter:
    """N constant-gain attitude filters: state q_hat (N, 4), beta_hat (N, 3), gain (N, 6, 3)
    (e.g. ``attitude_steady_state(...).gain``)."""

    def __init__(self, n: int, gain: ArrayLike, q_hat: ArrayLike | None = None,
                 beta_hat: ArrayLike | None = None) -> None:
        self.n = int(n)
        if self.n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.gain = batch("gain", gain, self.n, (6, 3)).copy()
        self.q_hat = unit_quats("q_hat", [1.0, 0, 0, 0] if q_hat is None else q_hat, self.n)
        self.beta_hat = batch("beta_hat", 0.0 if beta_hat is None else beta_hat, self.n,
                              (3,)).copy()

    def propagate(self, omega_meas: ArrayLike, dt_s: ArrayLike,
                  valid: ArrayLike | None = None) -> None:
        """Propagate with the gyro samples (N, 3) [rad/s] over dt_s [s]."""
        steady_state_propagate_batch(self.q_hat, self.beta_hat,
                                 batch("omega_meas", omega_meas, self.n, (3,)),
                                 batch_scalar("dt_s", dt_s, self.n), batch_valid(valid, self.n))

    def update_star_tracker(self, q_meas: ArrayLike, valid: ArrayLike | None = None) -> None:
        """Constant-gain update with the star-tracker quaternions (N, 4)."""
        steady_state_update_batch(self.q_hat, self.beta_hat, unit_quats("q_meas", q_meas, self.n),
                              self.gain, batch_valid(valid, self.n))
