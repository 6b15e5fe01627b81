"""Explicit complementary filter on SO(3) with gyro-bias estimation: the cheap baseline.

Seed 001 sec. 10.5 blends a model prediction with a measurement, ``x = (1 - s) y + s x^-``;
sec. 10.7 makes the blend continuous, ``x_hat_dot = f x_hat + g u + k (y - h x_hat)``: the
model (here: integration of the bias-corrected gyro) is corrected by feedback of the
measurement residual. On the rotation group the residual of vector observations is Mahony's
``omega_mes`` (Mahony, Hamel & Pflimlin 2008, "Nonlinear complementary filters on the special
orthogonal group", IEEE TAC 53(5) 1203-1218, eqs 32-33, the explicit complementary filter with
bias estimation), in the project's convention (q_bi, dcm_bi maps ECI to body):

    v_hat_i = dcm(q_hat) r_i                              predicted body directions
    omega_mes = sum_i k_i (b_i x v_hat_i) [+ k_q 2 dq0 dq_v]   dq = conj(q_hat) (x) q_meas
    q_hat_dot = 0.5 q_hat (x) [0, omega_meas - beta_hat + k_p omega_mes]
    beta_hat_dot = -k_i omega_mes

with unit b_i, r_i. Near the truth (q = q_hat (x) dq(da)), ``b x v_hat = (I - v v^T) da``, so the
linearised error obeys ``da_dot = -k_p M da - dbeta``, ``dbeta_dot = k_i M da`` with
``M = sum k_i (I - v_i v_i^T) (+ k_q I)``: each eigen-direction m of M is a second-order loop
``s^2 + k_p m s + k_i m`` (tests/test_estimation_complementary.py checks this response). Mahony
et al. prove almost-global asymptotic stability for two or more non-collinear directions.

Discrete form (one step of dt): the correction is evaluated at the current estimate, then
``q_hat <- q_hat (x) exp((omega_meas - beta_hat + k_p omega_mes) dt)`` (exact Omega-bar
propagation) and ``beta_hat <- beta_hat - k_i omega_mes dt``. Gains: k_p [1/s], k_i [1/s^2],
vector weights k_i >= 0 dimensionless (0: absent measurement).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..rotations import quat_error_k, quat_propagate_exact_k, quat_rotate_k
from ._common import batch, batch_scalar, unit_quats

__all__ = [
    "ComplementaryFilter",
    "complementary_correction_k",
    "complementary_step_k",
    "complementary_step_batch",
]


@njit(cache=True)
def complementary_correction_k(q, b, r, weights, q_meas, k_q, out):
    """Mahony's omega_mes (3,) [rad] into out from vectors b, r (m, 3) (any length; rows with
    weight <= 0 skipped) and an optional attitude measurement q_meas (4,) with weight k_q
    (k_q <= 0: none)."""
    v = np.empty(3)
    rr = np.empty(3)
    for j in range(3):
        out[j] = 0.0
    for i in range(b.shape[0]):
        w = weights[i]
        if not w > 0.0:
            continue
        nb = math.sqrt(b[i, 0] ** 2 + b[i, 1] ** 2 + b[i, 2] ** 2)
        nr = math.sqrt(r[i, 0] ** 2 + r[i, 1] ** 2 + r[i, 2] ** 2)
        if nb == 0.0 or nr == 0.0:
            continue
        for j in range(3):
            rr[j] = r[i, j] / nr
        quat_rotate_k(q, rr, v)
        bx = b[i, 0] / nb
        by = b[i, 1] / nb
        bz = b[i, 2] / nb
        out[0] += w * (by * v[2] - bz * v[1])
        out[1] += w * (bz * v[0] - bx * v[2])
        out[2] += w * (bx * v[1] - by * v[0])
    if k_q > 0.0:
        dq = np.empty(4)
        quat_error_k(q_meas, q, dq)
        for j in range(3):
            out[j] += k_q * 2.0 * dq[0] * dq[1 + j]


@njit(cache=True)
def complementary_step_k(q, beta, omega_meas, dt, b, r, weights, q_meas, k_q, k_p, k_i,
                         omega_mes_out):
    """One filter step over dt [s] (module docstring), q (4,) and beta (3,) in place.

    omega_meas (3,) [rad/s]; b, r (m, 3), weights (m,); q_meas (4,), k_q; k_p [1/s],
    k_i [1/s^2]; omega_mes_out (3,) receives the correction term.
    """
    complementary_correction_k(q, b, r, weights, q_meas, k_q, omega_mes_out)
    w = np.empty(3)
    for j in range(3):
        w[j] = omega_meas[j] - beta[j] + k_p * omega_mes_out[j]
    qn = np.empty(4)
    quat_propagate_exact_k(q, w, dt, qn)
    nrm = math.sqrt(qn[0] ** 2 + qn[1] ** 2 + qn[2] ** 2 + qn[3] ** 2)
    for j in range(4):
        q[j] = qn[j] / nrm
    for j in range(3):
        beta[j] -= k_i * omega_mes_out[j] * dt


@njit(cache=True)
def complementary_step_batch(q, beta, omega_meas, dt, b, r, weights, q_meas, k_q, k_p, k_i,
                         omega_mes_out):
    """N filters: q (N,4), beta (N,3), omega_meas (N,3), dt (N,), b, r (N,m,3), weights
    (N,m), q_meas (N,4), k_q, k_p, k_i (N,), omega_mes_out (N,3)."""
    for n in range(q.shape[0]):
        complementary_step_k(q[n], beta[n], omega_meas[n], dt[n], b[n], r[n], weights[n],
                             q_meas[n], k_q[n], k_p[n], k_i[n], omega_mes_out[n])


class ComplementaryFilter:
    """N explicit complementary filters (module docstring) with state q_hat (N, 4) and
    beta_hat (N, 3); gains k_p [1/s] and k_i [1/s^2] scalar or (N,)."""

    def __init__(self, n: int, k_p: ArrayLike, k_i: ArrayLike,
                 q_hat: ArrayLike | None = None, beta_hat: ArrayLike | None = None) -> None:
        self.n = int(n)
        if self.n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.k_p = batch_scalar("k_p", k_p, self.n, positive=False)
        self.k_i = batch_scalar("k_i", k_i, self.n, positive=False)
        if np.any(self.k_p < 0) or np.any(self.k_i < 0):
            raise ValueError("gains k_p, k_i must be >= 0")
        self.q_hat = unit_quats("q_hat", [1.0, 0, 0, 0] if q_hat is None else q_hat, self.n)
        self.beta_hat = batch("beta_hat", 0.0 if beta_hat is None else beta_hat, self.n,
                              (3,)).copy()

    def step(self, omega_meas: ArrayLike, dt_s: ArrayLike, b: ArrayLike | None = None,
             r: ArrayLike | None = None, weights: ArrayLike | None = None,
             q_meas: ArrayLike | None = None, k_q: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Advance by dt_s with gyro samples (N, 3) [rad/s], vector pairs b (N, m, 3) body /
        r (N, m, 3) or (m, 3) ECI with weights (m,) or (N, m) (default 1; 0 = absent), and an
        optional attitude measurement q_meas (N, 4) with weight k_q. Returns omega_mes (N, 3).
        """
        n = self.n
        if b is None:
            bb = np.zeros((n, 1, 3))
            rr = np.zeros((n, 1, 3))
            ww = np.zeros((n, 1))
        else:
            bb = np.asarray(b, dtype=np.float64)
            if bb.ndim != 3 or bb.shape[0] != n or bb.shape[2] != 3:
                raise ValueError(f"b must have shape ({n}, m, 3), got {bb.shape}")
            m = bb.shape[1]
            if r is None:
                raise ValueError("r is needed with b")
            rr = np.asarray(r, dtype=np.float64)
            if rr.shape not in ((m, 3), (n, m, 3)):
                raise ValueError(f"r must have shape ({n}, {m}, 3) or ({m}, 3), got {rr.shape}")
            ww = np.ones(m) if weights is None else np.asarray(weights, dtype=np.float64)
            if ww.shape not in ((m,), (n, m)) or np.any(ww < 0):
                raise ValueError(f"weights must be >= 0 with shape ({m},) or ({n}, {m})")
            for name, x in (("b", bb), ("r", rr), ("weights", ww)):
                if not np.all(np.isfinite(x)):
                    raise ValueError(f"{name} must be finite")
            bb = np.ascontiguousarray(bb)
            rr = np.ascontiguousarray(np.broadcast_to(rr, (n, m, 3)))
            ww = np.ascontiguousarray(np.broadcast_to(ww, (n, m)))
        kq = batch_scalar("k_q", k_q, n, positive=False)
        if np.any(kq < 0):
            raise ValueError("k_q must be >= 0")
        if q_meas is None:
            if np.any(kq > 0):
                raise ValueError("k_q > 0 needs q_meas")
            qm = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        else:
            qm = unit_quats("q_meas", q_meas, n)
        out = np.empty((n, 3))
        complementary_step_batch(self.q_hat, self.beta_hat,
                                 batch("omega_meas", omega_meas, n, (3,)),
                                 batch_scalar("dt_s", dt_s, n), bb, rr, ww, qm, kq, self.k_p,
                                 self.k_i, out)
        return out
