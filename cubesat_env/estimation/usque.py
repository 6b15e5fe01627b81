"""USQUE: the unscented quaternion estimator (Crassidis & Markley 2003, "Unscented filtering for
spacecraft attitude estimation", J. Guid. Control Dyn. 26(4) 536-542), in the project's
convention, with the same state and interface as the MEKF (:mod:`.mekf`).

Attitude error as generalised Rodrigues parameters (GRP, Schaub & Junkins 1996) of the
body-axes error quaternion ``dq = conj(q_hat) (x) q = [dq0, drho]`` (q = q_hat (x) dq):

    dp = f drho / (a + dq0),
    dq0 = (-a |dp|^2 + f sqrt(f^2 + (1 - a^2) |dp|^2)) / (f^2 + |dp|^2),  drho = (a + dq0) dp / f

with a = 1, f = 2 (a + 1) = 4 (C&M 2003), so ``dp ~ delta_alpha`` (rotation-vector units) for
small errors and the covariance P (6, 6) of ``[dp, delta_beta]`` means what the MEKF's means.
The GRP with a = 1 is singular only at 360 degrees, so sigma points spread over a 90-degree
uncertainty stay representable.

Sigma points (n = 6, spread lambda, default 1 as in C&M 2003): ``chi_0 = 0``,
``chi_{i}, chi_{i+n} = +-col_i(sqrt((n + lambda) P))`` (Cholesky), weights
``W_0 = lambda/(n + lambda)``, ``W_i = 1/(2 (n + lambda))``.

Propagation: each sigma point's quaternion ``q_i = q_hat (x) dq(dp_i)`` is propagated with
Omega-bar at its own bias, ``omega_i = omega_meas - beta_hat - dbeta_i``; the propagated
errors are re-expressed as GRPs relative to the propagated centre point ``q_0``, and
``x_bar = sum W_i chi_i``, ``P = sum W_i (chi_i - x_bar)(chi_i - x_bar)^T + Q`` with the same
discrete Q as the MEKF (additive process noise, added once after the transform; C&M 2003 use a
noise matrix Q-bar ~ Q/2 both inside the sigma spread and after, equivalent to first order).
The mean error is then folded into the quaternion, ``q_hat = q_0 (x) dq(x_bar[0:3])``.

Vector update (b = dcm(q) r + v): predicted ``gamma_i = dcm(q_hat (x) dq(dp_i)) r``,
``y_bar = sum W gamma_i``, ``P_yy = sum W (gamma - y_bar)(...)^T + R``,
``P_xy = sum W chi_i (gamma_i - y_bar)^T``, ``K = P_xy P_yy^-1``, ``P <- P - K P_yy K^T``.
Star tracker: the measurement ``y = GRP(quat_error(q_meas, q_hat))`` is linear in the error
state (``y = dp + theta``), for which the unscented update *is* the linear one: it uses the
shared Joseph update with H = [I, 0]. After every update the correction is folded in
(``q_hat <- q_hat (x) dq(dp)``, ``beta_hat <- beta_hat + dbeta``) and the error reset to
zero, as in C&M 2003.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..rotations import quat_error_k, quat_mul_k, quat_propagate_exact_k, quat_rotate_k
from ._common import (
    AttitudeFilterBase,
    batch,
    batch_gate,
    batch_scalar,
    batch_valid,
    linear_update_k,
    noise_cov,
    unit_quats,
)
from ._linalg import chol_k, inv3_k, quad3_k, symmetrize_k

__all__ = [
    "USQUE",
    "USQUE_WORK_ROWS",
    "grp_to_quat_k",
    "quat_to_grp_k",
    "usque_propagate_k",
    "usque_propagate_batch",
    "usque_update_vector_k",
    "usque_update_vector_batch",
    "usque_update_star_tracker_k",
    "usque_update_star_tracker_batch",
]

#: Rows of the (USQUE_WORK_ROWS, 6) work buffer of the USQUE kernels.
USQUE_WORK_ROWS = 90
_NS = 13  # 2 n + 1 sigma points for n = 6


@njit(cache=True)
def grp_to_quat_k(dp, a, f, out):
    """Error quaternion (4,) from generalised Rodrigues parameters dp (3,) (C&M 2003 eq 33)."""
    p2 = dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]
    q0 = (-a * p2 + f * math.sqrt(f * f + (1.0 - a * a) * p2)) / (f * f + p2)
    out[0] = q0
    c = (a + q0) / f
    for i in range(3):
        out[1 + i] = c * dp[i]


@njit(cache=True)
def quat_to_grp_k(dq, a, f, out):
    """GRPs dp (3,) = f drho / (a + dq0) of an error quaternion, sign as given (C&M 2003 eq 32).

    With a = 1 every rotation short of 360 degrees is represented (dq0 > -1), so a sigma point
    spread beyond 180 degrees keeps its side; pass a canonical (dq0 >= 0) quaternion for the
    shortest rotation (``rotations.quat_error_k`` returns one).
    """
    c = f / (a + dq[0])
    for i in range(3):
        out[i] = c * dq[1 + i]


@njit(cache=True)
def _sigma_devs_k(p, lam, work):
    """Sigma-point deviations chi (13, 6) into work[30:43] from P; False if P is not PD."""
    low = work[69:75]
    if not chol_k(p, low):
        return False
    c = math.sqrt(6.0 + lam)
    chi = work[30:43]
    for j in range(6):
        chi[0, j] = 0.0
    for i in range(6):
        for j in range(6):
            d = c * low[j, i]
            chi[1 + i, j] = d
            chi[7 + i, j] = -d
    return True


@njit(cache=True)
def _mul_reset_grp_k(q, dp, a, f, work):
    """q <- normalise(q (x) dq(dp)) with dq from GRPs."""
    dq = work[76, 0:4]
    grp_to_quat_k(dp, a, f, dq)
    t = work[77, 0:4]
    quat_mul_k(q, dq, t)
    nrm = math.sqrt(t[0] ** 2 + t[1] ** 2 + t[2] ** 2 + t[3] ** 2)
    for i in range(4):
        q[i] = t[i] / nrm


@njit(cache=True)
def usque_propagate_k(q, beta, p, omega_meas, dt, sigma_v, sigma_u, lam, a, f, work):
    """Propagate one USQUE over dt [s] with the gyro sample omega_meas (3,) [rad/s] (in place).

    lam the sigma-point spread (> -6), a, f the GRP parameters; work (USQUE_WORK_ROWS, 6).
    Returns False (state unchanged) when P is not positive definite.
    """
    if not _sigma_devs_k(p, lam, work):
        return False
    chi = work[30:43]
    qs = work[43:56, 0:4]
    dq = work[76, 0:4]
    qi = work[77, 0:4]
    w = work[78, 0:3]
    for i in range(_NS):
        grp_to_quat_k(chi[i, 0:3], a, f, dq)
        quat_mul_k(q, dq, qi)
        for j in range(3):
            w[j] = omega_meas[j] - beta[j] - chi[i, 3 + j]
        quat_propagate_exact_k(qi, w, dt, qs[i])
    # errors relative to the propagated centre point, as GRPs
    q0c = work[79, 0:4]
    q0c[0] = qs[0, 0]
    for j in range(3):
        q0c[1 + j] = -qs[0, 1 + j]
    for i in range(1, _NS):
        quat_mul_k(q0c, qs[i], dq)
        quat_to_grp_k(dq, a, f, chi[i, 0:3])
    wm0 = lam / (6.0 + lam)
    wi = 0.5 / (6.0 + lam)
    xbar = work[75]
    for j in range(6):
        acc = wm0 * chi[0, j]
        for i in range(1, _NS):
            acc += wi * chi[i, j]
        xbar[j] = acc
    for r in range(6):
        for c in range(r, 6):
            acc = wm0 * (chi[0, r] - xbar[r]) * (chi[0, c] - xbar[c])
            for i in range(1, _NS):
                acc += wi * (chi[i, r] - xbar[r]) * (chi[i, c] - xbar[c])
            p[r, c] = acc
            p[c, r] = acc
    dt2 = dt * dt
    for i in range(3):
        su2 = sigma_u[i] * sigma_u[i]
        p[i, i] += sigma_v[i] * sigma_v[i] * dt + su2 * dt2 * dt / 3.0
        p[i, 3 + i] -= 0.5 * su2 * dt2
        p[3 + i, i] -= 0.5 * su2 * dt2
        p[3 + i, 3 + i] += su2 * dt
    for j in range(4):
        q[j] = qs[0, j]
    _mul_reset_grp_k(q, xbar[0:3], a, f, work)
    for j in range(3):
        beta[j] += xbar[3 + j]
    return True


@njit(cache=True)
def usque_update_vector_k(q, beta, p, b, r, sigma, lam, a, f, gate, work):
    """Unscented vector update b = dcm(q) r + v, E{v v^T} = diag(sigma^2) (in place).

    b (3,) body, r (3,) ECI, sigma (3,) per body axis in the units of b. Returns the NIS
    (NaN and no update when P is not PD); skipped when it exceeds gate.
    """
    if not _sigma_devs_k(p, lam, work):
        return math.nan
    chi = work[30:43]
    gam = work[56:69, 0:3]
    dq = work[76, 0:4]
    qi = work[77, 0:4]
    for i in range(_NS):
        grp_to_quat_k(chi[i, 0:3], a, f, dq)
        quat_mul_k(q, dq, qi)
        quat_rotate_k(qi, r, gam[i])
    wm0 = lam / (6.0 + lam)
    wi = 0.5 / (6.0 + lam)
    ybar = work[78, 0:3]
    for j in range(3):
        acc = wm0 * gam[0, j]
        for i in range(1, _NS):
            acc += wi * gam[i, j]
        ybar[j] = acc
    pyy = work[80:83, 0:3]
    pyi = work[80:83, 3:6]
    pxy = work[83:89, 0:3]
    k = work[83:89, 3:6]
    for rr in range(3):
        for c in range(3):
            acc = wm0 * (gam[0, rr] - ybar[rr]) * (gam[0, c] - ybar[c])
            for i in range(1, _NS):
                acc += wi * (gam[i, rr] - ybar[rr]) * (gam[i, c] - ybar[c])
            if rr == c:
                acc += sigma[rr] * sigma[rr]
            pyy[rr, c] = acc
    det = inv3_k(pyy, pyi)
    if not (det > 0.0 and math.isfinite(det)):
        return math.nan
    y = work[79, 0:3]
    for j in range(3):
        y[j] = b[j] - ybar[j]
    nis = quad3_k(pyi, y)
    if not nis <= gate:
        return nis
    si = pyi
    sy = pyy
    for rr in range(6):
        for c in range(3):
            acc = 0.0
            for i in range(1, _NS):
                acc += wi * chi[i, rr] * (gam[i, c] - ybar[c])
            pxy[rr, c] = acc
    dx = work[75]
    for rr in range(6):
        acc = 0.0
        for c in range(3):
            kk = 0.0
            for m in range(3):
                kk += pxy[rr, m] * si[m, c]
            k[rr, c] = kk
            acc += kk * y[c]
        dx[rr] = acc
    # P <- P - K P_yy K^T
    kp = work[0:6, 0:3]
    for rr in range(6):
        for c in range(3):
            acc = 0.0
            for m in range(3):
                acc += k[rr, m] * sy[m, c]
            kp[rr, c] = acc
    for rr in range(6):
        for c in range(6):
            acc = 0.0
            for m in range(3):
                acc += kp[rr, m] * k[c, m]
            p[rr, c] -= acc
    symmetrize_k(p)
    _mul_reset_grp_k(q, dx[0:3], a, f, work)
    for j in range(3):
        beta[j] += dx[3 + j]
    return nis


@njit(cache=True)
def usque_update_star_tracker_k(q, beta, p, q_meas, r_cov, a, f, gate, work):
    """Star-tracker update, residual GRP(quat_error(q_meas, q_hat)), H = [I, 0] (in place).

    r_cov (3,3) [rad^2] in body axes. Returns the NIS; skipped when it exceeds gate.
    """
    dq = work[76, 0:4]
    quat_error_k(q_meas, q, dq)
    y = work[79, 0:3]
    quat_to_grp_k(dq, a, f, y)
    hm = work[15:18, 0:3]
    for i in range(3):
        for j in range(3):
            hm[i, j] = 1.0 if i == j else 0.0
    nis = linear_update_k(q, beta, p, y, hm, r_cov, gate, work)
    if nis <= gate:
        dx = work[24]
        _mul_reset_grp_k(q, dx[0:3], a, f, work)
        for j in range(3):
            beta[j] += dx[3 + j]
    return nis


# ------------------------------------------------------------------------------------------
# batched loops
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def usque_propagate_batch(q, beta, p, omega_meas, dt, sigma_v, sigma_u, lam, a, f, valid, ok):
    """N filters (arrays as mekf_propagate_batch); lam, a, f scalars; ok (N,) bool written."""
    work = np.empty((USQUE_WORK_ROWS, 6))
    for n in range(q.shape[0]):
        ok[n] = True
        if valid[n]:
            ok[n] = usque_propagate_k(q[n], beta[n], p[n], omega_meas[n], dt[n], sigma_v[n],
                                      sigma_u[n], lam, a, f, work)


@njit(cache=True)
def usque_update_vector_batch(q, beta, p, b, r, sigma, lam, a, f, gate, valid, nis):
    """N unscented vector updates (arrays as mekf_update_vector_batch)."""
    work = np.empty((USQUE_WORK_ROWS, 6))
    for n in range(q.shape[0]):
        if valid[n]:
            nis[n] = usque_update_vector_k(q[n], beta[n], p[n], b[n], r[n], sigma[n], lam, a,
                                           f, gate[n], work)
        else:
            nis[n] = math.nan


@njit(cache=True)
def usque_update_star_tracker_batch(q, beta, p, q_meas, r_cov, a, f, gate, valid, nis):
    """N star-tracker updates (arrays as mekf_update_star_tracker_batch)."""
    work = np.empty((USQUE_WORK_ROWS, 6))
    for n in range(q.shape[0]):
        if valid[n]:
            nis[n] = usque_update_star_tracker_k(q[n], beta[n], p[n], q_meas[n], r_cov[n], a,
                                                 f, gate[n], work)
        else:
            nis[n] = math.nan


class USQUE(AttitudeFilterBase):
    """N unscented quaternion estimators (module docstring), interface of :class:`MEKF`.

    Extra arguments: ``lam`` sigma-point spread (default 1), GRP ``a`` (default 1) and
    ``f`` (default 2 (a + 1)).
    """

    def __init__(self, n: int, sigma_v_rad_per_sqrt_s: ArrayLike,
                 sigma_u_rad_per_s_sqrt_s: ArrayLike, q_hat: ArrayLike | None = None,
                 beta_hat: ArrayLike | None = None, p: ArrayLike | None = None,
                 lam: float = 1.0, a: float = 1.0, f: float | None = None, **kw) -> None:
        if not (math.isfinite(lam) and lam > -6.0):
            raise ValueError(f"lam must be > -6 (n + lambda > 0), got {lam}")
        if not (math.isfinite(a) and 0.0 <= a <= 1.0):
            raise ValueError(f"GRP a must be in [0, 1], got {a}")
        self.lam = float(lam)
        self.a = float(a)
        self.f = 2.0 * (self.a + 1.0) if f is None else float(f)
        if not self.f > 0:
            raise ValueError(f"GRP f must be > 0, got {self.f}")
        super().__init__(n, sigma_v_rad_per_sqrt_s, sigma_u_rad_per_s_sqrt_s, q_hat, beta_hat,
                         p, **kw)

    def propagate(self, omega_meas: ArrayLike, dt_s: ArrayLike,
                  valid: ArrayLike | None = None) -> None:
        """Propagate over dt_s [s] with the gyro samples (N, 3) [rad/s]; raises if a lane's P
        lost positive definiteness."""
        ok = np.empty(self.n, dtype=np.bool_)
        usque_propagate_batch(self.q_hat, self.beta_hat, self.P,
                          batch("omega_meas", omega_meas, self.n, (3,)),
                          batch_scalar("dt_s", dt_s, self.n), self.sigma_v, self.sigma_u,
                          self.lam, self.a, self.f, batch_valid(valid, self.n), ok)
        if not ok.all():
            raise ValueError(f"P is not positive definite in lanes {np.flatnonzero(~ok)[:5]}")

    def update_vector(self, b: ArrayLike, r: ArrayLike, sigma: ArrayLike,
                      valid: ArrayLike | None = None, gate: ArrayLike = np.inf
                      ) -> NDArray[np.float64]:
        """Vector update (as :meth:`MEKF.update_vector`); returns the NIS (N,)."""
        s = batch("sigma", sigma, self.n, (3,))
        if np.any(s <= 0):
            raise ValueError("sigma must be > 0")
        nis = np.empty(self.n)
        usque_update_vector_batch(self.q_hat, self.beta_hat, self.P, batch("b", b, self.n, (3,)),
                              batch("r", r, self.n, (3,)), s, self.lam, self.a, self.f,
                              batch_gate(gate, self.n), batch_valid(valid, self.n), nis)
        return nis

    def update_star_tracker(self, q_meas: ArrayLike, sigma: ArrayLike | None = None,
                            valid: ArrayLike | None = None, gate: ArrayLike = np.inf,
                            r_cov: ArrayLike | None = None) -> NDArray[np.float64]:
        """Star-tracker update (as :meth:`MEKF.update_star_tracker`); returns the NIS (N,)."""
        rc = noise_cov("sigma", sigma, r_cov, self.n)
        nis = np.empty(self.n)
        usque_update_star_tracker_batch(self.q_hat, self.beta_hat, self.P,
                                    unit_quats("q_meas", q_meas, self.n), rc, self.a, self.f,
                                    batch_gate(gate, self.n), batch_valid(valid, self.n), nis)
        return nis
