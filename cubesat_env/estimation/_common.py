"""Shared pieces of the attitude filters: the error-state convention, kernels both filters use
(multiplicative reset, the linear Joseph update, estimation errors, NEES) and the Python-side
validation and base class.

Error state (both filters, docs/estimation.md): ``x = [delta_alpha (3), delta_beta (3)]`` with

    q_true = q_hat (x) dq(delta_alpha),    dq(a) ~ [1, a/2]    (body-axes rotation vector)
    beta_true = beta_hat + delta_beta

so ``delta_alpha = prv(quat_error(q_true, q_hat))`` and ``dcm(q_true) = (I - [da x]) dcm(q_hat)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .._checks import check_finite, check_unit
from .._stack import stack_empty
from ..rotations import quat_error_k, quat_to_prv_k
from ._linalg import chol_k, chol_quad_k, inv3_k, quad3_k, symmetrize_k

#: Rows of the per-spacecraft work buffer (shape (WORK_ROWS, 6)) of the MEKF kernels.
WORK_ROWS = 30


@njit(cache=True)
def make_work():
    """A fresh (WORK_ROWS, 6) work buffer for the MEKF / shared kernels."""
    return np.empty((WORK_ROWS, 6))


@njit(cache=True)
def multiplicative_reset_k(q, beta, dx, tmp4):
    """Fold an error-state correction dx (6,) into the estimate (in place).

    q <- normalise(q (x) [1, dx[0:3]/2]) (seed 000 state update, body-axes form),
    beta <- beta + dx[3:6]; tmp4 (4,) scratch (quat_mul_k's out must not alias).
    """
    dq0 = tmp4
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    a0 = 0.5 * dx[0]
    a1 = 0.5 * dx[1]
    a2 = 0.5 * dx[2]
    # q (x) [1, a] (Hamilton, scalar first)
    dq0[0] = q0 - q1 * a0 - q2 * a1 - q3 * a2
    dq0[1] = q1 + q0 * a0 + q2 * a2 - q3 * a1
    dq0[2] = q2 + q0 * a1 + q3 * a0 - q1 * a2
    dq0[3] = q3 + q0 * a2 + q1 * a1 - q2 * a0
    nrm = math.sqrt(dq0[0] ** 2 + dq0[1] ** 2 + dq0[2] ** 2 + dq0[3] ** 2)
    for i in range(4):
        q[i] = dq0[i] / nrm
    for i in range(3):
        beta[i] += dx[3 + i]


@njit(cache=True)
def linear_update_k(q, beta, p, y, h_att, r, gate, work):
    """Kalman update of the error state with H = [h_att (3,3), 0], residual y (3,), noise R (3,3).

    Joseph form ``P+ = (I - K H) P (I - K H)^T + K R K^T``, evaluated as
    ``T = P - K (P H^T)^T``, ``P+ = T + (K R - T H^T) K^T`` (Bucy & Joseph 1968; Markley &
    Crassidis 2014 eq 6.27b), then symmetrised. The correction ``dx = K y`` is left in
    ``work[24]``, the only row of work used (not folded in: the caller resets with its own
    attitude parametrisation).
    Returns the normalised innovation squared ``y^T S^-1 y``; the update is skipped (P
    unchanged, dx = 0) when it exceeds ``gate`` or S is singular (NaN returned).
    """
    pht = stack_empty((6, 3))  # temporaries on the stack: constant shapes, no aliasing
    k = stack_empty((6, 3))
    s = stack_empty((3, 3))
    si = stack_empty((3, 3))
    t = stack_empty((6, 6))
    dx = work[24]
    for i in range(6):
        dx[i] = 0.0
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += p[i, m] * h_att[j, m]
            pht[i, j] = acc
    for i in range(3):
        for j in range(3):
            acc = r[i, j]
            for m in range(3):
                acc += h_att[i, m] * pht[m, j]
            s[i, j] = acc
    det = inv3_k(s, si)
    if not (det > 0.0 and math.isfinite(det)):
        return math.nan
    nis = quad3_k(si, y)
    if not nis <= gate:
        return nis
    for i in range(6):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += pht[i, m] * si[m, j]
            k[i, j] = acc
        acc = 0.0
        for j in range(3):
            acc += k[i, j] * y[j]
        dx[i] = acc
    for i in range(6):
        for j in range(6):
            acc = p[i, j]
            for m in range(3):
                acc -= k[i, m] * pht[j, m]
            t[i, j] = acc
    # G = K R - T H^T, stored over pht (no longer needed)
    g = pht
    for i in range(6):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += k[i, m] * r[m, j] - t[i, m] * h_att[j, m]
            g[i, j] = acc
    for i in range(6):
        for j in range(6):
            acc = t[i, j]
            for m in range(3):
                acc += g[i, m] * k[j, m]
            p[i, j] = acc
    symmetrize_k(p)
    return nis


@njit(cache=True)
def estimation_error_k(q_true, beta_true, q_hat, beta_hat, out):
    """Error state (6,) = [prv(quat_error(q_true, q_hat)), beta_true - beta_hat] [rad, rad/s]."""
    dq = stack_empty(4)
    quat_error_k(q_true, q_hat, dq)
    quat_to_prv_k(dq, out[0:3])
    for i in range(3):
        out[3 + i] = beta_true[i] - beta_hat[i]


@njit(cache=True)
def nees_k(e, p, work):
    """Normalised estimation error squared e^T P^-1 e for e (n,), P (n,n), n <= 6.

    NaN when P is not positive definite. Uses work rows 0..n-1 and row 25.
    """
    n = e.shape[0]
    low = work[0:n, 0:n]
    if not chol_k(p, low):
        return math.nan
    return chol_quad_k(low, e, work[25, 0:n])


# ------------------------------------------------------------------------------------------
# batch helpers
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def estimation_error_batch(q_true, beta_true, q_hat, beta_hat, out):
    """(N, 6) errors of :func:`estimation_error_k`."""
    for n in range(q_true.shape[0]):
        estimation_error_k(q_true[n], beta_true[n], q_hat[n], beta_hat[n], out[n])


@njit(cache=True)
def nees_batch(q_true, beta_true, q_hat, beta_hat, p, out, out_att):
    """(N,) NEES of the full 6-state and (N,) of the attitude block (3 dof)."""
    work = np.empty((WORK_ROWS, 6))
    e = stack_empty(6)
    for n in range(q_true.shape[0]):
        estimation_error_k(q_true[n], beta_true[n], q_hat[n], beta_hat[n], e)
        out[n] = nees_k(e, p[n], work)
        out_att[n] = nees_k(e[0:3], p[n, 0:3, 0:3], work)


# ------------------------------------------------------------------------------------------
# Python-side validation and the filter base class
# ------------------------------------------------------------------------------------------


def batch(name: str, x: ArrayLike, n: int, tail: tuple[int, ...]) -> NDArray[np.float64]:
    """Finite float64 C-contiguous (n, *tail); a single (*tail) value (or scalar where tail
    has one axis of 3 and a scalar is given) is broadcast."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0 and len(tail) == 1:
        a = np.full(tail, float(a))
    if a.shape == tail:
        a = np.broadcast_to(a, (n, *tail))
    if a.shape != (n, *tail):
        raise ValueError(f"{name} must have shape {(n, *tail)} or {tail}, got {a.shape}")
    check_finite(name, a)
    return np.ascontiguousarray(a)


def batch_scalar(name: str, x: ArrayLike, n: int, positive: bool = True) -> NDArray[np.float64]:
    """(n,) float64 from a scalar or (n,) array; > 0 when positive."""
    a = np.asarray(x, dtype=np.float64)
    if a.shape not in ((), (n,)):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got {a.shape}")
    check_finite(name, a)
    if positive and np.any(a <= 0.0):
        raise ValueError(f"{name} must be > 0, got {a.min():g}")
    return np.ascontiguousarray(np.broadcast_to(a, (n,)))


def batch_gate(gate: ArrayLike, n: int) -> NDArray[np.float64]:
    """(n,) innovation gates (NIS thresholds) > 0 from a scalar or (n,); inf = no gating."""
    g = np.asarray(gate, dtype=np.float64)
    if g.shape not in ((), (n,)):
        raise ValueError(f"gate must be a scalar or have shape ({n},), got {g.shape}")
    if np.any(np.isnan(g)) or np.any(g <= 0.0):
        raise ValueError("gate must be > 0 (inf: no gating)")
    return np.ascontiguousarray(np.broadcast_to(g, (n,)))


def batch_valid(valid: ArrayLike | None, n: int) -> NDArray[np.bool_]:
    """(n,) bool mask (None: all True)."""
    if valid is None:
        return np.ones(n, dtype=np.bool_)
    v = np.asarray(valid)
    if v.shape not in ((), (n,)):
        raise ValueError(f"valid must be a scalar or have shape ({n},), got {v.shape}")
    return np.ascontiguousarray(np.broadcast_to(v.astype(np.bool_), (n,)))


def unit_quats(name: str, q: ArrayLike, n: int) -> NDArray[np.float64]:
    """(n, 4) unit quaternions (|q| within 1e-6 of 1), normalised exactly."""
    a = batch(name, q, n, (4,)).copy()
    check_unit(name, a, 1e-6, "unit quaternions")
    nrm = np.linalg.norm(a, axis=1)
    return np.ascontiguousarray(a / nrm[:, None])


def covariances(name: str, p: ArrayLike, n: int, dim: int) -> NDArray[np.float64]:
    """(n, dim, dim) symmetric positive-definite matrices."""
    a = batch(name, p, n, (dim, dim)).copy()
    if not np.allclose(a, np.swapaxes(a, 1, 2), rtol=1e-9, atol=0.0):
        raise ValueError(f"{name} must be symmetric")
    a = 0.5 * (a + np.swapaxes(a, 1, 2))
    if np.any(np.linalg.eigvalsh(a) <= 0.0):
        raise ValueError(f"{name} must be positive definite")
    return np.ascontiguousarray(a)


def noise_cov(name: str, sigma: ArrayLike | None, r_cov: ArrayLike | None,
              n: int) -> NDArray[np.float64]:
    """(n, 3, 3) measurement covariance from per-axis standard deviations ``sigma`` (scalar,
    (3,) or (n, 3)) or from a covariance ``r_cov`` ((3, 3) or (n, 3, 3)); exactly one given."""
    if (sigma is None) == (r_cov is None):
        raise ValueError(f"give exactly one of {name} (standard deviation) or r_cov")
    if r_cov is not None:
        return covariances("r_cov", r_cov, n, 3)
    s = batch(name, sigma, n, (3,))
    if np.any(s <= 0.0):
        raise ValueError(f"{name} must be > 0 (per-axis standard deviation)")
    out = np.zeros((n, 3, 3))
    out[:, [0, 1, 2], [0, 1, 2]] = s * s
    return out


class AttitudeFilterBase:
    """State arrays shared by the attitude filters: q_hat (N, 4), beta_hat (N, 3), P (N, 6, 6).

    sigma_v_rad_per_sqrt_s, sigma_u_rad_per_s_sqrt_s: the gyro's angle and rate random walk
    (scalar, (3,) per axis or (N, 3)). Initial state: identity attitude, zero bias and
    ``P = diag(p0_att_rad^2 I, p0_bias_rad_s^2 I)`` unless given.
    """

    def __init__(self, n: int, sigma_v_rad_per_sqrt_s: ArrayLike,
                 sigma_u_rad_per_s_sqrt_s: ArrayLike, q_hat: ArrayLike | None = None,
                 beta_hat: ArrayLike | None = None, p: ArrayLike | None = None,
                 p0_att_rad: float = math.radians(10.0), p0_bias_rad_s: float = 1e-3) -> None:
        n = int(n)
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self.sigma_v = batch("sigma_v_rad_per_sqrt_s", sigma_v_rad_per_sqrt_s, n, (3,))
        self.sigma_u = batch("sigma_u_rad_per_s_sqrt_s", sigma_u_rad_per_s_sqrt_s, n, (3,))
        if np.any(self.sigma_v < 0) or np.any(self.sigma_u < 0):
            raise ValueError("gyro noise densities sigma_v, sigma_u must be >= 0")
        if p is None:
            p = np.diag([p0_att_rad ** 2] * 3 + [p0_bias_rad_s ** 2] * 3)
        self.initialize(np.array([1.0, 0, 0, 0]) if q_hat is None else q_hat,
                        np.zeros(3) if beta_hat is None else beta_hat, p)

    def initialize(self, q_hat: ArrayLike, beta_hat: ArrayLike, p: ArrayLike) -> None:
        """Set the estimate: q_hat (N, 4) or (4,), beta_hat [rad/s], P (6, 6) or (N, 6, 6)."""
        self.q_hat = unit_quats("q_hat", q_hat, self.n)
        self.beta_hat = batch("beta_hat", beta_hat, self.n, (3,)).copy()
        self.P = covariances("P", p, self.n, 6)

    def initialize_from_vectors(self, b: ArrayLike, r: ArrayLike, sigma: ArrayLike,
                                method: str = "quest", beta_hat: ArrayLike = 0.0,
                                sigma_beta_rad_s: ArrayLike = 1e-3) -> None:
        """No prior: attitude from TRIAD/QUEST on vector pairs, P from their error covariance.

        b (N, m, 3) body and r (N, m, 3) reference vectors (or (m, 3) shared), sigma (m,) or
        (N, m) per-axis noise of each *unit* direction [rad]; see
        :func:`cubesat_env.estimation.initialize_from_vectors`.
        """
        from .initialization import initialize_from_vectors

        q, beta, p = initialize_from_vectors(b, r, sigma, method, beta_hat, sigma_beta_rad_s,
                                             n=self.n)
        self.q_hat, self.beta_hat, self.P = q, beta, p

    def omega_hat(self, omega_meas: ArrayLike) -> NDArray[np.float64]:
        """Bias-corrected rate omega_meas - beta_hat (N, 3) [rad/s]."""
        return batch("omega_meas", omega_meas, self.n, (3,)) - self.beta_hat

    def sigma_att_rad(self) -> NDArray[np.float64]:
        """(N, 3) 1-sigma attitude uncertainty per body axis [rad]."""
        return np.sqrt(np.diagonal(self.P, axis1=1, axis2=2)[:, 0:3])

    def nees(self, q_true: ArrayLike, beta_true: ArrayLike
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(N,) NEES of the 6-state error and (N,) of the attitude block against the truth."""
        return nees(q_true, beta_true, self.q_hat, self.beta_hat, self.P)


def estimation_error(q_true: ArrayLike, beta_true: ArrayLike, q_hat: ArrayLike,
                     beta_hat: ArrayLike) -> NDArray[np.float64]:
    """Error state (..., 6) = [prv(quat_error(q_true, q_hat)) [rad], beta_true - beta_hat].

    The attitude part is the body-axes rotation vector with q_true = q_hat (x) dq(err).
    """
    qt = np.asarray(q_true, dtype=np.float64)
    shape = qt.shape[:-1]
    n = int(np.prod(shape)) if shape else 1
    f = lambda name, x, k: batch(name, np.reshape(  # noqa: E731
        np.broadcast_to(np.asarray(x, dtype=np.float64), (*shape, k)), (n, k)), n, (k,))
    out = np.empty((n, 6))
    estimation_error_batch(f("q_true", qt, 4), f("beta_true", beta_true, 3), f("q_hat", q_hat, 4),
                       f("beta_hat", beta_hat, 3), out)
    return out.reshape((*shape, 6))


def nees(q_true: ArrayLike, beta_true: ArrayLike, q_hat: ArrayLike, beta_hat: ArrayLike,
         p: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(NEES (...), attitude NEES (...)): e^T P^-1 e of the 6-state error and of its attitude
    block, for P (..., 6, 6). Consistent filters give chi-square(6) and chi-square(3)."""
    qt = np.asarray(q_true, dtype=np.float64)
    shape = qt.shape[:-1]
    n = int(np.prod(shape)) if shape else 1

    def f(name, x, core):
        a = np.broadcast_to(np.asarray(x, dtype=np.float64), (*shape, *core))
        return batch(name, np.reshape(a, (n, *core)), n, core)

    out = np.empty(n)
    out_att = np.empty(n)
    nees_batch(f("q_true", qt, (4,)), f("beta_true", beta_true, (3,)), f("q_hat", q_hat, (4,)),
           f("beta_hat", beta_hat, (3,)), f("P", p, (6, 6)), out, out_att)
    return out.reshape(shape)[()], out_att.reshape(shape)[()]


def chi2_bounds(dof: int, n_runs: int = 1, prob: float = 0.95) -> tuple[float, float]:
    """Two-sided ``prob`` bounds of the run-averaged NEES: chi2(dof * n_runs) / n_runs.

    Wilson-Hilferty approximation of the chi-square quantiles (Wilson & Hilferty 1931; relative
    error < 1e-3 for dof * n_runs >= 10, < 1e-5 at 600), so no scipy is needed at run time.
    Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4.2 (the NEES test).
    """
    from statistics import NormalDist

    k = float(dof) * float(n_runs)
    if k <= 0 or not 0.0 < prob < 1.0:
        raise ValueError("dof * n_runs must be > 0 and prob in (0, 1)")
    z = NormalDist().inv_cdf(0.5 + 0.5 * prob)
    c = 2.0 / (9.0 * k)

    def q(zz: float) -> float:
        return k * (1.0 - c + zz * math.sqrt(c)) ** 3 / n_runs

    return q(-z), q(z)
