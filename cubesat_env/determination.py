"""Static attitude determination from vector observations: TRIAD, Davenport, QUEST, SVD.

Every solver returns the scalar-first attitude ``q_bi`` (``q0 >= 0``) for which
``b_i ~= dcm_bi @ r_i``: ``b`` are measured directions in body axes, ``r`` the same directions
in the reference frame (ECI), ``w`` positive weights. Inputs need not be unit vectors (a
magnetometer reading in tesla is fine): every vector is normalised first.

Methods
-------
* ``triad``: TRIAD-1 (Black 1964; seed 000 "TRIAD", seed 001 eqs 86-88 with the cross product
  normalised, seed 002 ch. 9). ``A = D C^T`` with the triads ``d = [b1, b1 x b2 / |.|, ...]``
  and ``c`` likewise from ``r``. The first vector is matched exactly: pass the more accurate
  one first. Not optimal in Wahba's sense.
* ``davenport``: Davenport's q-method (seed 002 ch. 11, seed 000): the eigenvector of the
  largest eigenvalue of ``K = -sum w_i Omega(b_i) Gamma(r_i)`` (seed 000, valid unchanged in
  this project's convention) ``= [[sigma, z^T], [z, S - sigma I]]`` with ``B = sum w b r^T``,
  ``sigma = tr B``, ``S = B + B^T``, ``z = sum w b x r`` (seed 002 ch. 11, scalar first).
* ``quest``: QUEST (Shuster & Oh 1981, J. Guid. Control 4(1) 70-77; seed 002 ch. 12).
  ``lambda_max`` by Newton-Raphson on the characteristic quartic of ``K``, written with
  Shuster's coefficients ``f(l) = (l^2 - a)(l^2 - b) - c (l - sigma) - d``, ``a = sigma^2 -
  kappa``, ``b = sigma^2 + z.z``, ``c = det S + z.S z``, ``d = z.S^2 z``, ``kappa = tr adj S``,
  starting from ``sum w`` (an upper bound, so the iteration decreases monotonically onto the
  largest root). The quaternion is ``[gamma, x] / |.|`` with ``gamma = det(M)``, ``x =
  adj(M) z``, ``M = (lambda + sigma) I - S`` (the Gibbs vector ``x / gamma``, seed 002 12.3,
  in the form that never divides). Near 180 degrees ``gamma -> 0`` and ``x -> 0`` together:
  Shuster's method of sequential rotations re-solves with the reference frame turned by 180
  degrees about x, y or z (``r -> T r``, i.e. ``B -> B T``) and undoes the turn afterwards
  (``q = [0, e_k] (x) q'``). The denominators of the four frames are the diagonal of
  ``adj(lambda I - K) = p q q^T``: ``gamma_k = p q_k^2``; the frame with the largest
  ``gamma_k`` is used (Markley & Mortari 2000, J. Astronaut. Sci. 48, 359-380), so the
  chosen scalar part is always ``>= 1/2`` and no accuracy is lost near 180 degrees.
  Near-parallel observations: Newton's root carries ~10 eps / f' of rounding and the adjugate
  turns a root error ``dl`` into an eigenvector error ``dl / gap`` (gap = ``lambda_1 -
  lambda_2``, ~theta^2 / 2 for a pair theta apart), i.e. ``eps / gap^2`` (7 deg at 0.01 deg).
  So ``lambda`` is refined by Rayleigh quotients of the QUEST vector (each round squares the
  vector's error), and where the quartic cannot certify a separated largest root (``f' <
  QUEST_FALLBACK_FP``, a gap below ~1e-6, or a root above Newton's) the eigenvector comes from
  the symmetric eigensolver, as in the q-method. Accuracy, tested from 1e-3 deg to 90 deg
  separations, 2 and 4 vectors, equal and unequal weights, with and without noise, against
  numpy's SVD: within ``64 eps / gap`` rad, the bound the q-method and SVD meet too (every
  method that goes through ``B`` resolves the rotation about the common direction only to
  ``~eps / gap``: 1e-6 rad at 1e-3 deg; TRIAD, which does not form ``B``, keeps ``~eps /
  theta``).
* ``svd_method``: Markley's SVD solution (J. Astronaut. Sci. 36(3) 245-258, 1988):
  ``B = U s V^T``, ``A = U diag(1, 1, det U det V) V^T``; the robust reference.
* ``quest_covariance``: the QUEST measurement model's error covariance (Shuster & Oh 1981;
  Markley & Crassidis 2014, sec. 5.5): ``P = [sum sigma_i^-2 (I - b_i b_i^T)]^-1`` [rad^2]
  of the small rotation vector ``dtheta`` in body axes, ``dcm(q_est) = exp(-[dtheta x]) dcm_bi``,
  i.e. ``dtheta = 2 vec(quat_error(q_est, q_bi))``. The seed 000 form ``[-sum sigma_i^2 [A n_i
  x]]^-1`` is garbled: the weight is ``sigma_i^-2`` and the skew matrix is squared
  (``-[b x]^2 = I - b b^T`` for a unit ``b``). It is optimal for weights ``w_i ~ sigma_i^-2``.

Degenerate input
----------------
An attitude needs two non-parallel directions. "Parallel" means every used body (or every
used reference) direction lies within ``PARALLEL_TOL`` of the first one:
``|u_1 x u_i| < PARALLEL_TOL = 1e-6`` (sine of the angle, ~0.2 arcsec) for all ``i``. Kernels
never raise: they return a status code (``STATUS_OK`` = 0, meanings in ``STATUS_MESSAGES``),
write NaN into ``out`` on failure, and skip vectors whose weight is ``<= 0`` (an absent
sensor). Public functions raise ``ValueError`` with the reason instead, and refuse weights
``<= 0``.

Shapes: ``b``, ``r`` ``(..., n, 3)`` (broadcast against each other, so one reference catalogue
``(n, 3)`` can serve a batch), ``w`` ``(..., n)``, results ``(..., 4)``. Batch loops (``_b``)
run over a flat leading axis ``N`` of independent problems with the same ``n``.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from cubesat_env.rotations import cross_k, dcm_to_quat_k, quat_mul_k, quat_rotate_k

__all__ = [
    "METHODS",
    "PARALLEL_TOL",
    "STATUS_MESSAGES",
    "triad",
    "davenport",
    "quest",
    "svd_method",
    "determine",
    "quest_covariance",
    "davenport_matrix",
    "wahba_loss",
]

#: Method codes for :func:`determine_k` (configuration selects them by name).
METHODS = {"triad": 0, "davenport": 1, "quest": 2, "svd": 3}
TRIAD, DAVENPORT, QUEST, SVD = 0, 1, 2, 3

#: Two directions closer than this (sine of the angle between them) count as parallel.
PARALLEL_TOL = 1e-6

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_ZERO_VECTOR = 2
STATUS_FEW_VECTORS = 3
STATUS_PARALLEL_BODY = 4
STATUS_PARALLEL_REF = 5
STATUS_MESSAGES = {
    STATUS_OK: "ok",
    STATUS_NONFINITE: "non-finite value in a used vector or weight",
    STATUS_ZERO_VECTOR: "zero-length vector",
    STATUS_FEW_VECTORS: "fewer than 2 vectors with positive weight",
    STATUS_PARALLEL_BODY: (
        f"body vectors are parallel (|b_1 x b_i| < {PARALLEL_TOL:g} for all i): the rotation "
        "about their common direction is unobservable"
    ),
    STATUS_PARALLEL_REF: (
        f"reference vectors are parallel (|r_1 x r_i| < {PARALLEL_TOL:g} for all i): the "
        "rotation about their common direction is unobservable"
    ),
}
_PARALLEL = -1  # internal: _rows_status_k found parallel rows (mapped to body/ref by callers)

# --------------------------------------------------------------------------------------
# element kernels
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _norm3(v):
    return np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


@njit(cache=True)
def _nan_out(out):
    for i in range(out.size):
        out.flat[i] = np.nan


@njit(cache=True)
def _rows_status_k(v, w):
    """Status of the rows of v (n,3) with weight w > 0: finite, non-zero, >= 2, not parallel."""
    first = -1
    m = 0
    sin_max = 0.0
    for i in range(v.shape[0]):
        if not np.isfinite(w[i]):
            return STATUS_NONFINITE
        if w[i] <= 0.0:
            continue
        if not (np.isfinite(v[i, 0]) and np.isfinite(v[i, 1]) and np.isfinite(v[i, 2])):
            return STATUS_NONFINITE
        ni = _norm3(v[i])
        if ni == 0.0:
            return STATUS_ZERO_VECTOR
        m += 1
        if first < 0:
            first = i
            n0 = ni
        else:
            c0 = v[first, 1] * v[i, 2] - v[first, 2] * v[i, 1]
            c1 = v[first, 2] * v[i, 0] - v[first, 0] * v[i, 2]
            c2 = v[first, 0] * v[i, 1] - v[first, 1] * v[i, 0]
            s = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2) / (n0 * ni)
            sin_max = max(sin_max, s)
    if m < 2:
        return STATUS_FEW_VECTORS
    if sin_max < PARALLEL_TOL:
        return _PARALLEL
    return STATUS_OK


@njit(cache=True)
def attitude_profile_k(b, r, w, out):
    """Attitude profile matrix B (3,3) = sum w_i b_i r_i^T of the unit vectors (Wahba, Davenport).

    Vectors with ``w <= 0`` are skipped. Returns ``(status, sum of the used weights)``.
    """
    for i in range(3):
        for j in range(3):
            out[i, j] = 0.0
    st = _rows_status_k(b, w)
    if st == _PARALLEL:
        st = STATUS_PARALLEL_BODY
    if st == STATUS_OK:
        st = _rows_status_k(r, w)
        if st == _PARALLEL:
            st = STATUS_PARALLEL_REF
    if st != STATUS_OK:
        _nan_out(out)
        return st, 0.0
    wsum = 0.0
    for k in range(b.shape[0]):
        if w[k] <= 0.0:
            continue
        wsum += w[k]
        sb = w[k] / _norm3(b[k])
        sr = 1.0 / _norm3(r[k])
        for i in range(3):
            bi = sb * b[k, i]
            for j in range(3):
                out[i, j] += bi * (sr * r[k, j])
    return STATUS_OK, wsum


@njit(cache=True)
def davenport_matrix_k(bmat, out):
    """Davenport's K (4,4) = [[sigma, z^T], [z, S - sigma I]] from B (seed 002 ch. 11).

    Equal to ``-sum w_i Omega(b_i) Gamma(r_i)`` (seed 000) in this convention; its largest
    eigenvector is ``q_bi``.
    """
    sig = bmat[0, 0] + bmat[1, 1] + bmat[2, 2]
    out[0, 0] = sig
    out[0, 1] = out[1, 0] = bmat[1, 2] - bmat[2, 1]
    out[0, 2] = out[2, 0] = bmat[2, 0] - bmat[0, 2]
    out[0, 3] = out[3, 0] = bmat[0, 1] - bmat[1, 0]
    for i in range(3):
        for j in range(3):
            out[i + 1, j + 1] = bmat[i, j] + bmat[j, i]
        out[i + 1, i + 1] -= sig


@njit(cache=True)
def _canonical_k(q, out):
    """out = +-q / |q| with out[0] >= 0."""
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[0] < 0.0:
        n = -n
    for i in range(4):
        out[i] = q[i] / n


@njit(cache=True)
def _vec_status_k(v):
    """STATUS_NONFINITE / STATUS_ZERO_VECTOR / STATUS_OK of one 3-vector."""
    if not (np.isfinite(v[0]) and np.isfinite(v[1]) and np.isfinite(v[2])):
        return STATUS_NONFINITE
    if _norm3(v) == 0.0:
        return STATUS_ZERO_VECTOR
    return STATUS_OK


@njit(cache=True)
def _triad_frame_k(v1, v2, out):
    """Triad (3,3), columns t1 = v1/|v1|, t2 = v1 x v2/|.|, t3 = t1 x t2; False if parallel."""
    t = np.empty(3)
    cross_k(v1, v2, t)
    n1 = _norm3(v1)
    nt = _norm3(t)
    if nt / (n1 * _norm3(v2)) < PARALLEL_TOL:
        return False
    for i in range(3):
        out[i, 0] = v1[i] / n1
        out[i, 1] = t[i] / nt
    out[0, 2] = out[1, 0] * out[2, 1] - out[2, 0] * out[1, 1]
    out[1, 2] = out[2, 0] * out[0, 1] - out[0, 0] * out[2, 1]
    out[2, 2] = out[0, 0] * out[1, 1] - out[1, 0] * out[0, 1]
    return True


@njit(cache=True)
def triad_k(b1, b2, r1, r2, out):
    """TRIAD q_bi (4,) from two body/reference pairs; b1 <-> r1 is matched exactly.

    ``dcm_bi = [d1 d2 d3] [c1 c2 c3]^T``, ``d1 = b1``, ``d2 = b1 x b2 / |b1 x b2|``,
    ``d3 = d1 x d2`` (c from r likewise) (seed 000 sec. 6; seed 001 eqs 86-88; seed 002 9.1).
    Returns a status code (``STATUS_OK`` = 0); NaN in ``out`` on failure.
    """
    st = max(_vec_status_k(b1), _vec_status_k(b2), _vec_status_k(r1), _vec_status_k(r2))
    if st == STATUS_OK:
        d = np.empty((3, 3))
        c = np.empty((3, 3))
        if not _triad_frame_k(b1, b2, d):
            st = STATUS_PARALLEL_BODY
        elif not _triad_frame_k(r1, r2, c):
            st = STATUS_PARALLEL_REF
    if st != STATUS_OK:
        _nan_out(out)
        return st
    a = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            a[i, j] = d[i, 0] * c[j, 0] + d[i, 1] * c[j, 1] + d[i, 2] * c[j, 2]
    dcm_to_quat_k(a, out)
    return STATUS_OK


@njit(cache=True)
def davenport_k(b, r, w, out):
    """Davenport q-method q_bi (4,): largest eigenvector of K (symmetric eigh, LAPACK).

    b, r (n, 3); w (n,), rows with w <= 0 skipped. Returns a status code.
    """
    bmat = np.empty((3, 3))
    st, wsum = attitude_profile_k(b, r, w, bmat)
    if st != STATUS_OK:
        _nan_out(out)
        return st
    kmat = np.empty((4, 4))
    davenport_matrix_k(bmat / wsum, kmat)
    _, vecs = np.linalg.eigh(kmat)  # ascending eigenvalues
    _canonical_k(vecs[:, 3].copy(), out)
    return STATUS_OK


@njit(cache=True)
def quest_lambda_k(bmat):
    """Largest eigenvalue of K(B): Newton-Raphson on Shuster's quartic from l0 = sum w = 1.

    ``bmat`` must be normalised to unit total weight (then ``lambda_max <= 1 = l0``).
    """
    return _quest_newton_k(bmat)[0]


@njit(cache=True)
def _quest_newton_k(bmat):
    """(lambda, f'(lambda), top) for Shuster's quartic f of K(B) (see quest_lambda_k).

    Newton from ``l0 = 1`` decreases monotonically onto the largest root; it stops at a step
    <= 1e-15 or when rounding turns the step round (then lambda sits at the rounding floor,
    ~10 eps / f'). ``top`` certifies that no root of f lies above ``lambda`` (in floating point
    a near-double top root can become a complex pair that Newton jumps over, onto a lower
    root): ``f = (l - lambda) g``, and the deflated cubic ``g`` must stay positive on
    ``[lambda, 1]``: with real roots ``lambda_2..4 <= lambda`` its local minimum lies below
    ``lambda_2``, so a minimum above ``lambda`` means roots (or a complex pair) above. For the
    largest root ``f'(lambda_1) = prod_{j > 1} (lambda_1 - lambda_j)`` and, with ``|lambda_j|
    <= 1``, the gap ``lambda_1 - lambda_2 >= f' / 4``.
    """
    sig = bmat[0, 0] + bmat[1, 1] + bmat[2, 2]
    s00 = 2.0 * bmat[0, 0]
    s11 = 2.0 * bmat[1, 1]
    s22 = 2.0 * bmat[2, 2]
    s01 = bmat[0, 1] + bmat[1, 0]
    s02 = bmat[0, 2] + bmat[2, 0]
    s12 = bmat[1, 2] + bmat[2, 1]
    z0 = bmat[1, 2] - bmat[2, 1]
    z1 = bmat[2, 0] - bmat[0, 2]
    z2 = bmat[0, 1] - bmat[1, 0]
    kappa = (s11 * s22 - s12 * s12) + (s00 * s22 - s02 * s02) + (s00 * s11 - s01 * s01)
    det_s = s00 * (s11 * s22 - s12 * s12) - s01 * (s01 * s22 - s12 * s02) \
        + s02 * (s01 * s12 - s11 * s02)
    sz0 = s00 * z0 + s01 * z1 + s02 * z2
    sz1 = s01 * z0 + s11 * z1 + s12 * z2
    sz2 = s02 * z0 + s12 * z1 + s22 * z2
    a = sig * sig - kappa
    bb = sig * sig + z0 * z0 + z1 * z1 + z2 * z2
    c = det_s + z0 * sz0 + z1 * sz1 + z2 * sz2
    d = sz0 * sz0 + sz1 * sz1 + sz2 * sz2
    lam = 1.0
    for it in range(50):
        l2 = lam * lam
        f = (l2 - a) * (l2 - bb) - c * (lam - sig) - d
        fp = 2.0 * lam * (2.0 * l2 - a - bb) - c
        if fp == 0.0:
            break
        step = f / fp
        if it > 0 and step < 0.0:  # rounding floor (or a jump below a complex pair)
            break
        lam -= step
        if abs(step) <= 1e-15:
            break
    l2 = lam * lam
    fp = 2.0 * lam * (2.0 * l2 - a - bb) - c
    return lam, fp, _quest_top_root_k(lam, fp, a, bb)


@njit(cache=True)
def _quest_top_root_k(lam, fp, a, bb):
    """True if the root ``lam`` of ``f = l^4 - (a + b) l^2 - c l + e`` (f' = fp there) is the
    largest: ``fp > 0`` and the deflated cubic ``g = f / (l - lam) = l^3 + lam l^2 + (lam^2 -
    a - b) l + ...`` has its local minimum (the larger root of g') at or below ``lam``."""
    g1 = lam * lam - (a + bb)
    disc = lam * lam - 3.0 * g1
    if disc > 0.0 and (-lam + np.sqrt(disc)) / 3.0 > lam:
        return False
    return fp > 0.0


#: QUEST falls back to the symmetric eigensolver (the q-method) when ``f'(lambda_max)`` of the
#: quartic is below this: there the gap ``lambda_1 - lambda_2 >= f'/4`` may be too small for
#: the Newton root (error ~ 10 eps / f') to separate the two largest eigenvalues.
QUEST_FALLBACK_FP = 1e-6
#: At most this many Rayleigh-quotient refinements of the QUEST eigenvector (each squares its
#: relative error, at most ~1e-2 where the fallback lets QUEST run: a handful suffice).
QUEST_REFINE_MAX = 10


@njit(cache=True)
def _quest_vector_k(bk, lam, m, qp):
    """qp (4,) = [gamma, adj(M) z] (unnormalised), M = (lam + tr B) I - (B + B^T), B = bk.

    This is the scalar-part column of ``adj(lam I - K)``: ``sum_i prod_{j != i} (lam -
    lambda_j) v_i v_i[0]``; at ``lam = lambda_1`` only ``v_1`` survives.
    """
    _gamma_matrix_k(bk, lam, m)
    a00 = m[1, 1] * m[2, 2] - m[1, 2] * m[1, 2]
    a11 = m[0, 0] * m[2, 2] - m[0, 2] * m[0, 2]
    a22 = m[0, 0] * m[1, 1] - m[0, 1] * m[0, 1]
    a01 = m[0, 2] * m[1, 2] - m[0, 1] * m[2, 2]
    a02 = m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]
    a12 = m[0, 1] * m[0, 2] - m[0, 0] * m[1, 2]
    z0 = bk[1, 2] - bk[2, 1]
    z1 = bk[2, 0] - bk[0, 2]
    z2 = bk[0, 1] - bk[1, 0]
    qp[0] = m[0, 0] * a00 + m[0, 1] * a01 + m[0, 2] * a02
    qp[1] = a00 * z0 + a01 * z1 + a02 * z2
    qp[2] = a01 * z0 + a11 * z1 + a12 * z2
    qp[3] = a02 * z0 + a12 * z1 + a22 * z2


@njit(cache=True)
def _rayleigh_k(kmat, q):
    """q^T K q / q^T q for K (4,4), q (4,)."""
    num = 0.0
    den = 0.0
    for i in range(4):
        t = 0.0
        for j in range(4):
            t += kmat[i, j] * q[j]
        num += q[i] * t
        den += q[i] * q[i]
    return num / den


@njit(cache=True)
def quest_k(b, r, w, out):
    """QUEST q_bi (4,) with Shuster's sequential rotations (see the module docstring).

    Newton's ``lambda_max`` is refined by Rayleigh quotients of the QUEST vector (each round
    squares its error); when ``f'(lambda_max) < QUEST_FALLBACK_FP`` (a gap below ~1e-6,
    near-parallel observations) the eigenvector comes from the symmetric eigensolver instead.
    b, r (n, 3); w (n,), rows with w <= 0 skipped. Returns a status code.
    """
    bmat = np.empty((3, 3))
    st, wsum = attitude_profile_k(b, r, w, bmat)
    if st != STATUS_OK:
        _nan_out(out)
        return st
    for i in range(3):
        for j in range(3):
            bmat[i, j] /= wsum
    lam, fp, top = _quest_newton_k(bmat)
    kmat = np.empty((4, 4))
    if not (top and fp >= QUEST_FALLBACK_FP):  # also NaN
        davenport_matrix_k(bmat, kmat)
        _, vecs = np.linalg.eigh(kmat)  # the q-method (ascending eigenvalues)
        _canonical_k(vecs[:, 3].copy(), out)
        return STATUS_OK
    # Frame k = 0: reference frame as given; k = 1, 2, 3: turned 180 deg about x, y, z, which
    # flips the signs of the other two columns of B. gamma_k = det((lam + sigma_k) I - S_k).
    bk = np.empty((3, 3))
    m = np.empty((3, 3))
    best_k = 0
    best_g = -np.inf
    for k in range(4):
        _rotated_profile_k(bmat, k, bk)
        g = _gamma_matrix_k(bk, lam, m)
        if g > best_g:
            best_g = g
            best_k = k
    _rotated_profile_k(bmat, best_k, bk)
    qp = np.empty(4)
    _quest_vector_k(bk, lam, m, qp)
    # Refinement: Newton's root carries ~10 eps / f' of rounding, which the adjugate passes
    # to the vector as (lam - lambda_1) / gap ~ eps / gap^2 (7 deg at 0.01 deg separation).
    # The Rayleigh quotient of a vector with relative error e is lambda_1 - gap e^2, and the
    # adjugate there has error e^2: iterate until lam stops moving.
    davenport_matrix_k(bk, kmat)
    for _ in range(QUEST_REFINE_MAX):
        lam_r = _rayleigh_k(kmat, qp)
        if abs(lam_r - lam) <= 4e-16:
            break
        lam = lam_r
        _quest_vector_k(bk, lam, m, qp)
    if best_k == 0:
        _canonical_k(qp, out)
    else:
        # dcm_bi = dcm(q') T_k = dcm([0, e_k] (x) q')
        t = np.zeros(4)
        t[best_k] = 1.0
        q = np.empty(4)
        quat_mul_k(t, qp, q)
        _canonical_k(q, out)
    return STATUS_OK


@njit(cache=True)
def _rotated_profile_k(bmat, k, out):
    """B T_k: T_0 = I, T_k (k = 1..3) the 180-degree turn about axis k-1 (reference frame)."""
    for j in range(3):
        s = 1.0 if (k == 0 or j == k - 1) else -1.0
        for i in range(3):
            out[i, j] = bmat[i, j] * s


@njit(cache=True)
def _gamma_matrix_k(bmat, lam, out):
    """M = (lam + tr B) I - (B + B^T) (3,3) into out; returns gamma = det M."""
    sig = bmat[0, 0] + bmat[1, 1] + bmat[2, 2]
    for i in range(3):
        for j in range(3):
            out[i, j] = -(bmat[i, j] + bmat[j, i])
        out[i, i] += lam + sig
    return (out[0, 0] * (out[1, 1] * out[2, 2] - out[1, 2] * out[1, 2])
            - out[0, 1] * (out[0, 1] * out[2, 2] - out[1, 2] * out[0, 2])
            + out[0, 2] * (out[0, 1] * out[1, 2] - out[1, 1] * out[0, 2]))


@njit(cache=True)
def svd_method_k(b, r, w, out):
    """Markley's SVD solution q_bi (4,): B = U s V^T, dcm_bi = U diag(1, 1, det U det V) V^T.

    b, r (n, 3); w (n,), rows with w <= 0 skipped. Returns a status code.
    """
    bmat = np.empty((3, 3))
    st, wsum = attitude_profile_k(b, r, w, bmat)
    if st != STATUS_OK:
        _nan_out(out)
        return st
    u, _, vt = np.linalg.svd(bmat / wsum)
    d = np.linalg.det(u) * np.linalg.det(vt)
    for i in range(3):
        u[i, 2] *= d
    dcm_to_quat_k(u @ vt, out)
    return STATUS_OK


@njit(cache=True)
def determine_k(method, b, r, w, out):
    """q_bi (4,) by ``method`` (a ``METHODS`` code); TRIAD uses the first two rows with w > 0."""
    if method == TRIAD:
        i1 = -1
        i2 = -1
        for i in range(b.shape[0]):
            if not np.isfinite(w[i]):
                _nan_out(out)
                return STATUS_NONFINITE
            if w[i] > 0.0:
                if i1 < 0:
                    i1 = i
                elif i2 < 0:
                    i2 = i
        if i2 < 0:
            _nan_out(out)
            return STATUS_FEW_VECTORS
        return triad_k(b[i1], b[i2], r[i1], r[i2], out)
    if method == DAVENPORT:
        return davenport_k(b, r, w, out)
    if method == QUEST:
        return quest_k(b, r, w, out)
    return svd_method_k(b, r, w, out)


@njit(cache=True)
def quest_covariance_k(b, sigma, out):
    """QUEST error covariance (3,3) [rad^2] of dtheta in body axes: [sum s^-2 (I - b b^T)]^-1.

    b (n, 3) body directions (measured, or dcm_bi r), sigma (n,) [rad] per-axis noise of each
    direction; rows with sigma <= 0 or sigma = inf skipped. Shuster & Oh 1981 (QUEST
    measurement model); Markley & Crassidis 2014 sec. 5.5. Returns a status code.
    """
    n = b.shape[0]
    info = np.empty(n)
    for i in range(n):
        s = sigma[i]
        if np.isnan(s):
            _nan_out(out)
            return STATUS_NONFINITE
        info[i] = 1.0 / (s * s) if (s > 0.0 and np.isfinite(s)) else 0.0
    st = _rows_status_k(b, info)
    if st != STATUS_OK:
        _nan_out(out)
        return STATUS_PARALLEL_BODY if st == _PARALLEL else st
    f = np.zeros((3, 3))
    for k in range(n):
        if info[k] <= 0.0:
            continue
        nb2 = b[k, 0] * b[k, 0] + b[k, 1] * b[k, 1] + b[k, 2] * b[k, 2]
        for i in range(3):
            f[i, i] += info[k]
            for j in range(3):
                f[i, j] -= info[k] * b[k, i] * b[k, j] / nb2
    a00 = f[1, 1] * f[2, 2] - f[1, 2] * f[1, 2]
    a11 = f[0, 0] * f[2, 2] - f[0, 2] * f[0, 2]
    a22 = f[0, 0] * f[1, 1] - f[0, 1] * f[0, 1]
    a01 = f[0, 2] * f[1, 2] - f[0, 1] * f[2, 2]
    a02 = f[0, 1] * f[1, 2] - f[0, 2] * f[1, 1]
    a12 = f[0, 1] * f[0, 2] - f[0, 0] * f[1, 2]
    det = f[0, 0] * a00 + f[0, 1] * a01 + f[0, 2] * a02
    out[0, 0] = a00 / det
    out[1, 1] = a11 / det
    out[2, 2] = a22 / det
    out[0, 1] = out[1, 0] = a01 / det
    out[0, 2] = out[2, 0] = a02 / det
    out[1, 2] = out[2, 1] = a12 / det
    return STATUS_OK


@njit(cache=True)
def wahba_loss_k(q, b, r, w):
    """Wahba's loss 0.5 sum w_i |b_i - dcm(q) r_i|^2 of the unit vectors (seed 002 10.1.1)."""
    t = np.empty(3)
    rr = np.empty(3)
    loss = 0.0
    for k in range(b.shape[0]):
        if w[k] <= 0.0:
            continue
        nr = _norm3(r[k])
        for i in range(3):
            rr[i] = r[k, i] / nr
        quat_rotate_k(q, rr, t)
        nb = _norm3(b[k])
        e = 0.0
        for i in range(3):
            e += (b[k, i] / nb - t[i]) ** 2
        loss += 0.5 * w[k] * e
    return loss


# --------------------------------------------------------------------------------------
# batch loops over a flat leading axis (contiguous float64; status int64 (N,))
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _triad_batch(b1, b2, r1, r2, out, status):
    for k in range(out.shape[0]):
        status[k] = triad_k(b1[k], b2[k], r1[k], r2[k], out[k])


@njit(cache=True)
def _determine_batch(method, b, r, w, out, status):
    for k in range(out.shape[0]):
        status[k] = determine_k(method, b[k], r[k], w[k], out[k])


@njit(cache=True)
def _quest_covariance_batch(b, sigma, out, status):
    for k in range(out.shape[0]):
        status[k] = quest_covariance_k(b[k], sigma[k], out[k])


@njit(cache=True)
def _davenport_matrix_batch(b, r, w, out, status):
    bmat = np.empty((3, 3))
    for k in range(out.shape[0]):
        st, _ = attitude_profile_k(b[k], r[k], w[k], bmat)
        status[k] = st
        davenport_matrix_k(bmat, out[k])


@njit(cache=True)
def _wahba_loss_batch(q, b, r, w, out):
    for k in range(out.shape[0]):
        out[k] = wahba_loss_k(q[k], b[k], r[k], w[k])


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------


def _raise_status(status: NDArray[np.int64], what: str) -> None:
    bad = np.flatnonzero(status != STATUS_OK)
    if bad.size:
        k = int(bad[0])
        where = ""
        if status.size > 1:
            where = f" (problem {k} of the flattened batch; {bad.size} failed)"
        raise ValueError(f"{what}: {STATUS_MESSAGES[int(status[k])]}{where}")


def _check_finite(name: str, x: NDArray[np.float64]) -> None:
    if not np.isfinite(x).all():
        raise ValueError(f"{name} contains non-finite values (NaN or inf)")


def _flat(x: NDArray[np.float64], shape: tuple[int, ...], core: tuple[int, ...]):
    """x broadcast to (*shape, *core), as a contiguous (N, *core) array."""
    if x.shape != (*shape, *core):
        x = np.broadcast_to(x, (*shape, *core))
    return np.ascontiguousarray(x).reshape(-1, *core)


def _vector_sets(
    b: ArrayLike, r: ArrayLike | None, w: ArrayLike | None, wname: str = "w"
) -> tuple[tuple[int, ...], list[NDArray[np.float64]]]:
    """Validate and flatten b, r (..., n, 3) and w (..., n); returns batch shape and arrays."""
    arrays = {"b": np.asarray(b, dtype=np.float64)}
    if r is not None:
        arrays["r"] = np.asarray(r, dtype=np.float64)
    for name, x in arrays.items():
        if x.ndim < 2 or x.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., n, 3), got {x.shape}")
    n = arrays["b"].shape[-2]
    if r is not None and arrays["r"].shape[-2] != n:
        raise ValueError(f"b has {n} vectors but r has {arrays['r'].shape[-2]}")
    if n < 2:
        raise ValueError(f"at least 2 vectors are needed to determine an attitude, got {n}")
    wa = np.ones(n) if w is None else np.asarray(w, dtype=np.float64)
    if wa.ndim == 0 or wa.shape[-1] != n:
        raise ValueError(f"{wname} must have shape (..., {n}) to match the {n} vectors, "
                         f"got {wa.shape}")
    arrays[wname] = wa
    try:
        shape = np.broadcast_shapes(*(x.shape[:-2] for k, x in arrays.items() if k != wname),
                                    wa.shape[:-1])
    except ValueError as exc:
        raise ValueError("batch shapes of " + ", ".join(
            f"{k} {x.shape}" for k, x in arrays.items()) + " do not broadcast") from exc
    for name, x in arrays.items():  # zero-length vectors are reported by the kernels
        _check_finite(name, x)
    if (wa <= 0.0).any():
        raise ValueError(f"{wname} must be > 0 (smallest given: {wa.min():g})")
    flat = [_flat(x, shape, (n, 3)) for k, x in arrays.items() if k != wname]
    flat.append(_flat(wa, shape, (n,)))
    return shape, flat


def _solve(method: int, b, r, w) -> NDArray[np.float64]:
    shape, (bf, rf, wf) = _vector_sets(b, r, w)
    out = np.empty((bf.shape[0], 4))
    status = np.empty(bf.shape[0], dtype=np.int64)
    _determine_batch(method, bf, rf, wf, out, status)
    _raise_status(status, {v: k for k, v in METHODS.items()}[method])
    return out.reshape((*shape, 4))


def triad(b1: ArrayLike, b2: ArrayLike, r1: ArrayLike, r2: ArrayLike) -> NDArray[np.float64]:
    """TRIAD q_bi (..., 4) from body b1, b2 and reference r1, r2 directions (..., 3).

    b1 <-> r1 is matched exactly: give the more accurate observation first. Raises
    ValueError for non-finite, zero or parallel (``|b1 x b2| < PARALLEL_TOL``) vectors.
    """
    vs = [np.asarray(v, dtype=np.float64) for v in (b1, b2, r1, r2)]
    names = ("b1", "b2", "r1", "r2")
    for name, v in zip(names, vs):
        if v.ndim == 0 or v.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., 3), got {v.shape}")
        _check_finite(name, v)
    try:
        shape = np.broadcast_shapes(*(v.shape[:-1] for v in vs))
    except ValueError as exc:
        raise ValueError("shapes " + ", ".join(f"{k} {v.shape}" for k, v in zip(names, vs))
                         + " do not broadcast") from exc
    flat = [_flat(v, shape, (3,)) for v in vs]
    out = np.empty((flat[0].shape[0], 4))
    status = np.empty(flat[0].shape[0], dtype=np.int64)
    _triad_batch(*flat, out, status)
    _raise_status(status, "triad")
    return out.reshape((*shape, 4))


def davenport(b: ArrayLike, r: ArrayLike, w: ArrayLike | None = None) -> NDArray[np.float64]:
    """Davenport q-method q_bi (..., 4); b, r (..., n, 3), w (..., n) > 0 (default equal)."""
    return _solve(DAVENPORT, b, r, w)


def quest(b: ArrayLike, r: ArrayLike, w: ArrayLike | None = None) -> NDArray[np.float64]:
    """QUEST q_bi (..., 4) with sequential rotations (exact to 180 deg); shapes as davenport.

    Within ``64 eps / gap`` rad of the Wahba optimum, as the q-method (see the module
    docstring: near-parallel observations are refined or solved by the eigensolver).
    """
    return _solve(QUEST, b, r, w)


def svd_method(b: ArrayLike, r: ArrayLike, w: ArrayLike | None = None) -> NDArray[np.float64]:
    """Markley's SVD solution of Wahba's problem q_bi (..., 4); shapes as davenport."""
    return _solve(SVD, b, r, w)


def determine(method: str, b: ArrayLike, r: ArrayLike,
              w: ArrayLike | None = None) -> NDArray[np.float64]:
    """q_bi (..., 4) by a method named in ``METHODS``; TRIAD takes the first two vectors."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {sorted(METHODS)}")
    return _solve(METHODS[method], b, r, w)


def quest_covariance(b: ArrayLike, sigma: ArrayLike) -> NDArray[np.float64]:
    """QUEST attitude-error covariance (..., 3, 3) [rad^2], body axes.

    ``P = [sum sigma_i^-2 (I - b_i b_i^T)]^-1`` (Shuster & Oh 1981) for body directions b
    (..., n, 3) (measured, or ``dcm_bi @ r``: the difference is second order) with per-axis
    noise sigma (..., n) or scalar [rad] > 0. The reference vectors do not enter.
    """
    ba = np.asarray(b, dtype=np.float64)
    if ba.ndim < 2 or ba.shape[-1] != 3:
        raise ValueError(f"b must have shape (..., n, 3), got {ba.shape}")
    sa = np.asarray(sigma, dtype=np.float64)
    if sa.ndim == 0:
        sa = np.full(ba.shape[-2], float(sa))
    shape, (bf, sf) = _vector_sets(ba, None, sa, wname="sigma")
    out = np.empty((bf.shape[0], 3, 3))
    status = np.empty(bf.shape[0], dtype=np.int64)
    _quest_covariance_batch(bf, sf, out, status)
    _raise_status(status, "quest_covariance")
    return out.reshape((*shape, 3, 3))


def davenport_matrix(b: ArrayLike, r: ArrayLike, w: ArrayLike | None = None) -> NDArray[np.float64]:
    """Davenport's K (..., 4, 4) = -sum w_i Omega(b_i) Gamma(r_i) of the unit vectors."""
    shape, (bf, rf, wf) = _vector_sets(b, r, w)
    out = np.empty((bf.shape[0], 4, 4))
    status = np.empty(bf.shape[0], dtype=np.int64)
    _davenport_matrix_batch(bf, rf, wf, out, status)
    _raise_status(status, "davenport_matrix")
    return out.reshape((*shape, 4, 4))


def wahba_loss(q_bi: ArrayLike, b: ArrayLike, r: ArrayLike,
               w: ArrayLike | None = None) -> NDArray[np.float64]:
    """Wahba's loss (...) = 0.5 sum w_i |b_i - dcm(q_bi) r_i|^2 of the unit vectors."""
    shape, (bf, rf, wf) = _vector_sets(b, r, w)
    qa = np.asarray(q_bi, dtype=np.float64)
    if qa.ndim == 0 or qa.shape[-1] != 4:
        raise ValueError(f"q_bi must have shape (..., 4), got {qa.shape}")
    _check_finite("q_bi", qa)
    try:
        full = np.broadcast_shapes(shape, qa.shape[:-1])
    except ValueError as exc:
        raise ValueError(f"q_bi {qa.shape} does not broadcast with the batch {shape}") from exc
    n = bf.shape[1]

    def flat(x, core):
        x = np.broadcast_to(x.reshape(*shape, *core), (*full, *core))
        return np.ascontiguousarray(x).reshape(-1, *core)

    qf = np.ascontiguousarray(np.broadcast_to(qa, (*full, 4))).reshape(-1, 4)
    out = np.empty(qf.shape[0])
    _wahba_loss_batch(qf, flat(bf, (n, 3)), flat(rf, (n, 3)), flat(wf, (n,)), out)
    return out.reshape(full)[()]
