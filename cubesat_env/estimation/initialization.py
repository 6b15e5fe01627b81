"""Filter initialisation without a prior: attitude from TRIAD or QUEST (cubesat_env.determination)
on simultaneous vector pairs, covariance from the determination's error model.

Measurement model (Shuster & Oh 1981, J. Guid. Control 4(1) 70-77): each measured unit
direction is ``b_i = dcm_bi r_i + n_i`` with ``n_i`` perpendicular to ``b_i``,
``E{n n^T} = sigma_i^2 (I - b_i b_i^T)``. The attitude-error covariance (body-axes rotation
vector, the filters' ``delta_alpha``) is

* QUEST / q-method / SVD (optimal, weights sigma^-2): ``[sum sigma_i^-2 (I - b_i b_i^T)]^-1``
  (``determination.quest_covariance_k``);
* TRIAD (b_1 matched exactly, Shuster & Oh 1981 eq 47; derived in docs/estimation.md):
  ``sigma_1^2 I + |b_1 x b_2|^-2 [(sigma_2^2 - sigma_1^2) b_1 b_1^T
  + sigma_1^2 (b_1 . b_2)(b_1 b_2^T + b_2 b_1^T)]``.

The bias block is ``diag(sigma_beta^2)`` (the gyro's turn-on uncertainty), uncorrelated.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..determination import (
    METHODS,
    STATUS_FEW_VECTORS,
    STATUS_MESSAGES,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_PARALLEL_BODY,
    determine_k,
    quest_covariance_k,
)

__all__ = [
    "INIT_METHODS",
    "triad_covariance_k",
    "attitude_init_k",
    "attitude_init_batch",
    "initialize_from_vectors",
]

#: Initialisation methods (codes of ``determination.METHODS``).
INIT_METHODS = {"triad": METHODS["triad"], "davenport": METHODS["davenport"],
                "quest": METHODS["quest"], "svd": METHODS["svd"]}
_TRIAD = METHODS["triad"]


@njit(cache=True)
def triad_covariance_k(b1, b2, sigma1, sigma2, out):
    """TRIAD attitude-error covariance (3,3) [rad^2] for unit-normalised b1, b2 (3,) with
    per-axis noise sigma1, sigma2 [rad] (module docstring). Returns a status code."""
    n1 = np.sqrt(b1[0] ** 2 + b1[1] ** 2 + b1[2] ** 2)
    n2 = np.sqrt(b2[0] ** 2 + b2[1] ** 2 + b2[2] ** 2)
    u = b1 / n1
    v = b2 / n2
    c = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    s2 = 1.0 - c * c
    if not s2 > 1e-12:
        return STATUS_PARALLEL_BODY
    s1q = sigma1 * sigma1
    s2q = sigma2 * sigma2
    for i in range(3):
        for j in range(3):
            out[i, j] = ((s2q - s1q) * u[i] * u[j] + s1q * c * (u[i] * v[j] + v[i] * u[j])) / s2
        out[i, i] += s1q
    return STATUS_OK


@njit(cache=True)
def attitude_init_k(b, r, sigma, method, beta0, sigma_beta0, q, beta, p):
    """Initial q (4,), beta (3,), P (6,6) from vector pairs b, r (m, 3) with noise sigma (m,)
    [rad] (rows with sigma <= 0 or inf are absent) by ``method`` (INIT_METHODS code); beta0,
    sigma_beta0 (3,) [rad/s]. TRIAD uses the first two present rows. Returns a status code
    (determination.STATUS_*), NaN written on failure."""
    m = b.shape[0]
    w = np.empty(m)
    for i in range(m):
        s = sigma[i]
        if np.isnan(s):
            return STATUS_NONFINITE
        w[i] = 1.0 / (s * s) if (s > 0.0 and np.isfinite(s)) else 0.0
    st = determine_k(method, b, r, w, q)
    if st != STATUS_OK:
        p[:, :] = np.nan
        return st
    for i in range(6):
        for j in range(6):
            p[i, j] = 0.0
    cov = np.empty((3, 3))
    if method == _TRIAD:
        i1 = -1
        i2 = -1
        for i in range(m):
            if w[i] > 0.0:
                if i1 < 0:
                    i1 = i
                elif i2 < 0:
                    i2 = i
        if i2 < 0:
            return STATUS_FEW_VECTORS
        st = triad_covariance_k(b[i1], b[i2], sigma[i1], sigma[i2], cov)
    else:
        st = quest_covariance_k(b, sigma, cov)
    if st != STATUS_OK:
        p[:, :] = np.nan
        return st
    for i in range(3):
        for j in range(3):
            p[i, j] = cov[i, j]
        p[3 + i, 3 + i] = sigma_beta0[i] * sigma_beta0[i]
        beta[i] = beta0[i]
    return STATUS_OK


@njit(cache=True)
def attitude_init_batch(b, r, sigma, method, beta0, sigma_beta0, q, beta, p, status):
    """N initialisations: b, r (N, m, 3), sigma (N, m), beta0, sigma_beta0 (N, 3)."""
    for n in range(q.shape[0]):
        status[n] = attitude_init_k(b[n], r[n], sigma[n], method, beta0[n], sigma_beta0[n],
                                    q[n], beta[n], p[n])


def initialize_from_vectors(b: ArrayLike, r: ArrayLike, sigma: ArrayLike, method: str = "quest",
                            beta_hat: ArrayLike = 0.0, sigma_beta_rad_s: ArrayLike = 1e-3,
                            n: int | None = None
                            ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                       NDArray[np.float64]]:
    """(q_hat (N, 4), beta_hat (N, 3), P (N, 6, 6)) from vector pairs, no prior needed.

    b (N, m, 3) measured body vectors (any length: normalised), r (N, m, 3) or (m, 3) their
    reference (ECI) vectors, sigma (m,) or (N, m) per-axis noise of each unit direction [rad]
    (for a magnetometer: noise_std_t / |B|); method "quest" (default), "triad" (first vector
    matched exactly: give the more accurate first), "davenport" or "svd". beta_hat,
    sigma_beta_rad_s scalar or (3,) [rad/s]. n: batch size when b has no batch axis.
    """
    if method not in INIT_METHODS:
        raise ValueError(f"unknown method {method!r}; allowed: {sorted(INIT_METHODS)}")
    ba = np.asarray(b, dtype=np.float64)
    if ba.ndim == 2:
        ba = np.broadcast_to(ba, (1 if n is None else n, *ba.shape))
    if ba.ndim != 3 or ba.shape[-1] != 3:
        raise ValueError(f"b must have shape (N, m, 3) or (m, 3), got {np.shape(b)}")
    nn, m = ba.shape[0], ba.shape[1]
    if n is not None and nn != n:
        raise ValueError(f"b has {nn} lanes, expected {n}")
    if m < 2:
        raise ValueError(f"at least 2 vectors are needed, got {m}")
    ra = np.asarray(r, dtype=np.float64)
    if ra.shape not in ((m, 3), (nn, m, 3)):
        raise ValueError(f"r must have shape ({nn}, {m}, 3) or ({m}, 3), got {ra.shape}")
    sa = np.asarray(sigma, dtype=np.float64)
    if sa.shape not in ((m,), (nn, m)):
        raise ValueError(f"sigma must have shape ({m},) or ({nn}, {m}), got {sa.shape}")
    if not (np.all(np.isfinite(ba)) and np.all(np.isfinite(ra)) and np.all(np.isfinite(sa))):
        raise ValueError("b, r and sigma must be finite")
    if np.any(sa <= 0):
        raise ValueError("sigma must be > 0")
    bb = np.ascontiguousarray(ba)
    rr = np.ascontiguousarray(np.broadcast_to(ra, (nn, m, 3)))
    ss = np.ascontiguousarray(np.broadcast_to(sa, (nn, m)))

    def vec3(name, x):
        a = np.asarray(x, dtype=np.float64)
        a = np.full(3, float(a)) if a.ndim == 0 else a
        if a.shape not in ((3,), (nn, 3)) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be a finite scalar, (3,) or ({nn}, 3)")
        return np.ascontiguousarray(np.broadcast_to(a, (nn, 3)))

    sb = vec3("sigma_beta_rad_s", sigma_beta_rad_s)
    if np.any(sb <= 0):
        raise ValueError("sigma_beta_rad_s must be > 0")
    q = np.empty((nn, 4))
    beta = np.empty((nn, 3))
    p = np.empty((nn, 6, 6))
    status = np.empty(nn, dtype=np.int64)
    attitude_init_batch(bb, rr, ss, INIT_METHODS[method], vec3("beta_hat", beta_hat), sb, q, beta,
                    p, status)
    bad = np.flatnonzero(status != STATUS_OK)
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"initialisation ({method}) failed in lane {k}: "
                         f"{STATUS_MESSAGES[int(status[k])]}")
    return q, beta, p
