"""Attitude mathematics in the project's convention (see docs/conventions.md).

Quaternions are scalar-first, ``q_bi = [q0, q1, q2, q3]``, and ``quat_to_dcm(q_bi) = dcm_bi``
maps ECI components to body components (Montalvo eq 34). The product is Hamilton's:
``quat_mul(p, q)`` has vector part ``p0 q_v + q0 p_v + p_v x q_v``, so that

    quat_to_dcm(quat_mul(p, q)) == quat_to_dcm(q) @ quat_to_dcm(p)

and attitudes compose as ``q_ci = quat_mul(q_bi, q_cb)``.

Every formula is written once, as a numba kernel on one element (suffix ``_k``, writing into
``out``); the compiled simulation calls the kernels, and the public functions are numba
gufuncs over those kernels, so they broadcast over any leading axes.
"""

from __future__ import annotations

import numpy as np
from numba import guvectorize, njit

from ._stack import stack_empty

__all__ = [
    "skew",
    "quat_mul",
    "quat_conj",
    "quat_normalize",
    "quat_to_dcm",
    "dcm_to_quat",
    "quat_rotate",
    "euler321_to_quat",
    "quat_to_euler321",
    "euler321_to_dcm",
    "dcm_to_euler321",
    "euler_rate_matrix",
    "quat_to_prv",
    "prv_to_quat",
    "prv_to_dcm",
    "dcm_to_prv",
    "quat_to_crp",
    "crp_to_quat",
    "xi_matrix",
    "psi_matrix",
    "omega_matrix",
    "gamma_matrix",
    "omega_bar_matrix",
    "quat_propagate_exact",
    "quat_error",
    "quat_angle",
    "to_xyzw",
    "from_xyzw",
]

_F8 = "float64"

# --------------------------------------------------------------------------------------
# element kernels (njit, one element, results written into `out`)
# --------------------------------------------------------------------------------------


@njit(cache=True)
def skew_k(v, out):
    """[v x] (3,3) with [v x] w = v x w."""
    out[0, 0] = 0.0
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 1] = 0.0
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    out[2, 2] = 0.0


@njit(cache=True)
def cross_k(a, b, out):
    """out = a x b for 3-vectors (out must not alias a or b)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def quat_mul_k(p, q, out):
    """Hamilton product p (x) q, scalar-first (out must not alias p or q)."""
    out[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
    out[1] = p[0] * q[1] + q[0] * p[1] + p[2] * q[3] - p[3] * q[2]
    out[2] = p[0] * q[2] + q[0] * p[2] + p[3] * q[1] - p[1] * q[3]
    out[3] = p[0] * q[3] + q[0] * p[3] + p[1] * q[2] - p[2] * q[1]


@njit(cache=True)
def quat_conj_k(q, out):
    """Conjugate [q0, -q_v] (Montalvo eq 37); the inverse of a unit quaternion."""
    out[0] = q[0]
    out[1] = -q[1]
    out[2] = -q[2]
    out[3] = -q[3]


@njit(cache=True)
def quat_normalize_k(q, out):
    """q / |q|; raises nothing, a zero quaternion gives NaN (callers check finiteness)."""
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        out[i] = q[i] / n


@njit(cache=True)
def quat_to_dcm_k(q, out):
    """dcm_bi from q_bi (Montalvo eq 34; Leung 6.4). Assumes |q| = 1."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    out[0, 0] = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    out[0, 1] = 2.0 * (q1 * q2 + q0 * q3)
    out[0, 2] = 2.0 * (q1 * q3 - q0 * q2)
    out[1, 0] = 2.0 * (q1 * q2 - q0 * q3)
    out[1, 1] = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    out[1, 2] = 2.0 * (q0 * q1 + q2 * q3)
    out[2, 0] = 2.0 * (q0 * q2 + q1 * q3)
    out[2, 1] = 2.0 * (q2 * q3 - q0 * q1)
    out[2, 2] = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3


@njit(cache=True)
def dcm_to_quat_k(c, out):
    """q_bi from dcm_bi by Sheppard's method (Leung 6.5): exact at 180 degrees; q0 >= 0."""
    tr = c[0, 0] + c[1, 1] + c[2, 2]
    b0 = 0.25 * (1.0 + tr)
    b1 = 0.25 * (1.0 + 2.0 * c[0, 0] - tr)
    b2 = 0.25 * (1.0 + 2.0 * c[1, 1] - tr)
    b3 = 0.25 * (1.0 + 2.0 * c[2, 2] - tr)
    if b0 >= b1 and b0 >= b2 and b0 >= b3:
        q0 = np.sqrt(b0)
        out[0] = q0
        out[1] = (c[1, 2] - c[2, 1]) / (4.0 * q0)
        out[2] = (c[2, 0] - c[0, 2]) / (4.0 * q0)
        out[3] = (c[0, 1] - c[1, 0]) / (4.0 * q0)
    elif b1 >= b2 and b1 >= b3:
        q1 = np.sqrt(b1)
        out[0] = (c[1, 2] - c[2, 1]) / (4.0 * q1)
        out[1] = q1
        out[2] = (c[0, 1] + c[1, 0]) / (4.0 * q1)
        out[3] = (c[2, 0] + c[0, 2]) / (4.0 * q1)
    elif b2 >= b3:
        q2 = np.sqrt(b2)
        out[0] = (c[2, 0] - c[0, 2]) / (4.0 * q2)
        out[1] = (c[0, 1] + c[1, 0]) / (4.0 * q2)
        out[2] = q2
        out[3] = (c[1, 2] + c[2, 1]) / (4.0 * q2)
    else:
        q3 = np.sqrt(b3)
        out[0] = (c[0, 1] - c[1, 0]) / (4.0 * q3)
        out[1] = (c[2, 0] + c[0, 2]) / (4.0 * q3)
        out[2] = (c[1, 2] + c[2, 1]) / (4.0 * q3)
        out[3] = q3
    if out[0] < 0.0:
        for i in range(4):
            out[i] = -out[i]
    tmp = stack_empty(4)
    tmp[:] = out
    quat_normalize_k(tmp, out)


@njit(cache=True)
def quat_rotate_k(q, v, out):
    """dcm(q) @ v without forming the matrix: v_b = quat_rotate(q_bi, v_i)."""
    # A v = v - 2 q0 (q_v x v) + 2 q_v x (q_v x v)
    q0 = q[0]
    tx = q[2] * v[2] - q[3] * v[1]
    ty = q[3] * v[0] - q[1] * v[2]
    tz = q[1] * v[1] - q[2] * v[0]
    ux = q[2] * tz - q[3] * ty
    uy = q[3] * tx - q[1] * tz
    uz = q[1] * ty - q[2] * tx
    out[0] = v[0] - 2.0 * q0 * tx + 2.0 * ux
    out[1] = v[1] - 2.0 * q0 * ty + 2.0 * uy
    out[2] = v[2] - 2.0 * q0 * tz + 2.0 * uz


@njit(cache=True)
def euler321_to_quat_k(rpy, out):
    """q_bi from 3-2-1 angles [roll, pitch, yaw] (Montalvo eq 36)."""
    cr, sr = np.cos(0.5 * rpy[0]), np.sin(0.5 * rpy[0])
    cp, sp = np.cos(0.5 * rpy[1]), np.sin(0.5 * rpy[1])
    cy, sy = np.cos(0.5 * rpy[2]), np.sin(0.5 * rpy[2])
    out[0] = cr * cp * cy + sr * sp * sy
    out[1] = sr * cp * cy - cr * sp * sy
    out[2] = cr * sp * cy + sr * cp * sy
    out[3] = cr * cp * sy - sr * sp * cy


@njit(cache=True)
def quat_to_euler321_k(q, out):
    """[roll, pitch, yaw] from q_bi (Montalvo eq 35); pitch clipped to [-pi/2, pi/2]."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    out[0] = np.arctan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    s = 2.0 * (q0 * q2 - q3 * q1)
    out[1] = np.arcsin(min(1.0, max(-1.0, s)))
    out[2] = np.arctan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))


@njit(cache=True)
def euler321_to_dcm_k(rpy, out):
    """dcm_bi = T_BI = T_IB(roll, pitch, yaw)^T (Montalvo eq 25 transposed)."""
    cf, sf = np.cos(rpy[0]), np.sin(rpy[0])
    ct, st = np.cos(rpy[1]), np.sin(rpy[1])
    cp, sp = np.cos(rpy[2]), np.sin(rpy[2])
    out[0, 0] = ct * cp
    out[1, 0] = sf * st * cp - cf * sp
    out[2, 0] = cf * st * cp + sf * sp
    out[0, 1] = ct * sp
    out[1, 1] = sf * st * sp + cf * cp
    out[2, 1] = cf * st * sp - sf * cp
    out[0, 2] = -st
    out[1, 2] = sf * ct
    out[2, 2] = cf * ct


@njit(cache=True)
def dcm_to_euler321_k(c, out):
    """[roll, pitch, yaw] from dcm_bi (Montalvo eq 31, with atan2 for the quadrant)."""
    out[0] = np.arctan2(c[1, 2], c[2, 2])
    out[1] = -np.arcsin(min(1.0, max(-1.0, c[0, 2])))
    out[2] = np.arctan2(c[0, 1], c[0, 0])


@njit(cache=True)
def euler_rate_matrix_k(rpy, out):
    """H: d/dt [roll, pitch, yaw] = H omega_bi_b (Montalvo eq 29); singular at pitch +-90 deg."""
    cf, sf = np.cos(rpy[0]), np.sin(rpy[0])
    ct, tt = np.cos(rpy[1]), np.tan(rpy[1])
    out[0, 0] = 1.0
    out[0, 1] = sf * tt
    out[0, 2] = cf * tt
    out[1, 0] = 0.0
    out[1, 1] = cf
    out[1, 2] = -sf
    out[2, 0] = 0.0
    out[2, 1] = sf / ct
    out[2, 2] = cf / ct


@njit(cache=True)
def quat_to_prv_k(q, out):
    """Principal rotation vector phi*e_hat [rad] (Leung 5, 6.2), angle in [0, pi]."""
    s = np.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = 1.0 if q[0] >= 0.0 else -1.0
    phi = 2.0 * np.arctan2(s, abs(q[0]))
    # phi / sin(phi/2) -> 2 as phi -> 0; use the series below 1e-8.
    scale = 2.0 if s < 1e-8 else phi / s
    for i in range(3):
        out[i] = sign * scale * q[i + 1]


@njit(cache=True)
def prv_to_quat_k(prv, out):
    """Quaternion of the rotation phi*e_hat (Leung 6.2), q0 = cos(phi/2) >= 0 for phi <= pi."""
    phi = np.sqrt(prv[0] * prv[0] + prv[1] * prv[1] + prv[2] * prv[2])
    half = 0.5 * phi
    # sin(phi/2)/phi -> 1/2 as phi -> 0
    k = 0.5 - phi * phi / 48.0 if phi < 1e-4 else np.sin(half) / phi
    out[0] = np.cos(half)
    out[1] = k * prv[0]
    out[2] = k * prv[1]
    out[3] = k * prv[2]


@njit(cache=True)
def prv_to_dcm_k(prv, out):
    """dcm_bi of the principal rotation phi*e_hat (Leung 5.1, through the quaternion)."""
    q = stack_empty(4)
    prv_to_quat_k(prv, q)
    quat_to_dcm_k(q, out)


@njit(cache=True)
def dcm_to_prv_k(c, out):
    """Principal rotation vector of dcm_bi; robust at 0 and 180 degrees (via Sheppard)."""
    q = stack_empty(4)
    dcm_to_quat_k(c, q)
    quat_to_prv_k(q, out)


@njit(cache=True)
def quat_to_crp_k(q, out):
    """Classical Rodrigues parameters q_v / q0 = tan(phi/2) e_hat (Leung 7.1); inf at 180 deg."""
    for i in range(3):
        out[i] = q[i + 1] / q[0]


@njit(cache=True)
def crp_to_quat_k(g, out):
    """Quaternion from CRPs (Leung 7.2), q0 > 0."""
    d = 1.0 / np.sqrt(1.0 + g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    out[0] = d
    for i in range(3):
        out[i + 1] = g[i] * d


@njit(cache=True)
def xi_matrix_k(q, out):
    """Xi(q) (4,3): q-dot = 0.5 Xi(q) omega_bi_b, Xi(q) w = q (x) [0, w] (Markley, converted)."""
    out[0, 0] = -q[1]
    out[0, 1] = -q[2]
    out[0, 2] = -q[3]
    out[1, 0] = q[0]
    out[1, 1] = -q[3]
    out[1, 2] = q[2]
    out[2, 0] = q[3]
    out[2, 1] = q[0]
    out[2, 2] = -q[1]
    out[3, 0] = -q[2]
    out[3, 1] = q[1]
    out[3, 2] = q[0]


@njit(cache=True)
def psi_matrix_k(q, out):
    """Psi(q) (4,3): Psi(q) w = [0, w] (x) q; dcm(q) = Xi(q)^T Psi(q)."""
    out[0, 0] = -q[1]
    out[0, 1] = -q[2]
    out[0, 2] = -q[3]
    out[1, 0] = q[0]
    out[1, 1] = q[3]
    out[1, 2] = -q[2]
    out[2, 0] = -q[3]
    out[2, 1] = q[0]
    out[2, 2] = q[1]
    out[3, 0] = q[2]
    out[3, 1] = -q[1]
    out[3, 2] = q[0]


@njit(cache=True)
def omega_matrix_k(w, out):
    """Omega(w) (4,4): q-dot = 0.5 Omega(omega) q, Omega(w) q = q (x) [0, w] (Montalvo eq 47)."""
    out[0, 0] = 0.0
    out[0, 1] = -w[0]
    out[0, 2] = -w[1]
    out[0, 3] = -w[2]
    out[1, 0] = w[0]
    out[1, 1] = 0.0
    out[1, 2] = w[2]
    out[1, 3] = -w[1]
    out[2, 0] = w[1]
    out[2, 1] = -w[2]
    out[2, 2] = 0.0
    out[2, 3] = w[0]
    out[3, 0] = w[2]
    out[3, 1] = w[1]
    out[3, 2] = -w[0]
    out[3, 3] = 0.0


@njit(cache=True)
def gamma_matrix_k(n, out):
    """Gamma(n) (4,4): Gamma(n) q = [0, n] (x) q. Omega and Gamma commute; both skew."""
    out[0, 0] = 0.0
    out[0, 1] = -n[0]
    out[0, 2] = -n[1]
    out[0, 3] = -n[2]
    out[1, 0] = n[0]
    out[1, 1] = 0.0
    out[1, 2] = -n[2]
    out[1, 3] = n[1]
    out[2, 0] = n[1]
    out[2, 1] = n[2]
    out[2, 2] = 0.0
    out[2, 3] = -n[0]
    out[3, 0] = n[2]
    out[3, 1] = -n[1]
    out[3, 2] = n[0]
    out[3, 3] = 0.0


@njit(cache=True)
def _half_angle_terms(w, dt):
    """cos(|w| dt/2) and sin(|w| dt/2)/|w| (the latter by series below 1e-6 rad)."""
    wn = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    x = 0.5 * wn * dt
    c = np.cos(x)
    s_over_w = 0.5 * dt * (1.0 - x * x / 6.0) if x < 1e-6 else np.sin(x) / wn
    return c, s_over_w


@njit(cache=True)
def omega_bar_matrix_k(w, dt, out):
    """Omega-bar(w, dt) (4,4) = cos(|w|dt/2) I + sin(|w|dt/2)/|w| Omega(w) (Markley, converted).

    The exact propagator for constant omega: q_{k+1} = Omega-bar q_k.
    """
    c, s = _half_angle_terms(w, dt)
    psi = stack_empty(3)
    for i in range(3):
        psi[i] = s * w[i]
    omega_matrix_k(psi, out)
    for i in range(4):
        out[i, i] = c


@njit(cache=True)
def quat_propagate_exact_k(q, w, dt, out):
    """q_{k+1} = Omega-bar(w, dt) q_k = q_k (x) [cos(|w|dt/2), sin(|w|dt/2) w/|w|]."""
    c, s = _half_angle_terms(w, dt)
    dq = stack_empty(4)
    dq[0] = c
    for i in range(3):
        dq[i + 1] = s * w[i]
    quat_mul_k(q, dq, out)


@njit(cache=True)
def quat_error_k(q_bi, q_ri, out):
    """q_br = conj(q_ri) (x) q_bi: the body attitude relative to a reference, q0 >= 0.

    dcm(q_br) = dcm_bi dcm_ri^T, so the vector part is expressed in body axes. This is the
    error of Montalvo eq 38 (q (x) q_ref^* there: the same rotation seen in ECI axes; the
    printed scalar part has a sign slip) taken about the body axes, as a controller wants it.
    """
    c = stack_empty(4)
    quat_conj_k(q_ri, c)
    quat_mul_k(c, q_bi, out)
    if out[0] < 0.0:
        for i in range(4):
            out[i] = -out[i]


@njit(cache=True)
def quat_angle_k(q):
    """Rotation angle [rad] in [0, pi] of a unit quaternion (sign-insensitive)."""
    s = np.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return 2.0 * np.arctan2(s, abs(q[0]))


# --------------------------------------------------------------------------------------
# batched gufuncs over the kernels (broadcast over leading axes)
# --------------------------------------------------------------------------------------
# Numba gufunc layouts cannot name an output dimension absent from the inputs, so functions
# whose output core shape differs from the input take a dimension carrier (_C3, _C4).
_C3 = np.empty(3)
_C4 = np.empty(4)


@guvectorize([f"void({_F8}[:], {_F8}[:,:])"], "(n)->(n,n)", cache=True)
def _skew_g(v, out):
    skew_k(v, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(n),(n)->(n)", cache=True)
def _quat_mul_g(p, q, out):
    quat_mul_k(p, q, out)


@guvectorize([f"void({_F8}[:], {_F8}[:])"], "(n)->(n)", cache=True)
def _quat_conj_g(q, out):
    quat_conj_k(q, out)


@guvectorize([f"void({_F8}[:], {_F8}[:])"], "(n)->(n)", cache=True)
def _quat_normalize_g(q, out):
    quat_normalize_k(q, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:,:])"], "(n),(m)->(m,m)", cache=True)
def _quat_to_dcm_g(q, carrier, out):
    quat_to_dcm_k(q, out)


@guvectorize([f"void({_F8}[:,:], {_F8}[:], {_F8}[:])"], "(m,m),(n)->(n)", cache=True)
def _dcm_to_quat_g(c, carrier, out):
    dcm_to_quat_k(c, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(n),(m)->(m)", cache=True)
def _quat_rotate_g(q, v, out):
    quat_rotate_k(q, v, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(m),(n)->(n)", cache=True)
def _euler321_to_quat_g(rpy, carrier, out):
    euler321_to_quat_k(rpy, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(n),(m)->(m)", cache=True)
def _quat_to_euler321_g(q, carrier, out):
    quat_to_euler321_k(q, out)


@guvectorize([f"void({_F8}[:], {_F8}[:,:])"], "(n)->(n,n)", cache=True)
def _euler321_to_dcm_g(rpy, out):
    euler321_to_dcm_k(rpy, out)


@guvectorize([f"void({_F8}[:,:], {_F8}[:])"], "(n,n)->(n)", cache=True)
def _dcm_to_euler321_g(c, out):
    dcm_to_euler321_k(c, out)


@guvectorize([f"void({_F8}[:], {_F8}[:,:])"], "(n)->(n,n)", cache=True)
def _euler_rate_matrix_g(rpy, out):
    euler_rate_matrix_k(rpy, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(n),(m)->(m)", cache=True)
def _quat_to_prv_g(q, carrier, out):
    quat_to_prv_k(q, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(m),(n)->(n)", cache=True)
def _prv_to_quat_g(prv, carrier, out):
    prv_to_quat_k(prv, out)


@guvectorize([f"void({_F8}[:], {_F8}[:,:])"], "(n)->(n,n)", cache=True)
def _prv_to_dcm_g(prv, out):
    prv_to_dcm_k(prv, out)


@guvectorize([f"void({_F8}[:,:], {_F8}[:])"], "(n,n)->(n)", cache=True)
def _dcm_to_prv_g(c, out):
    dcm_to_prv_k(c, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(n),(m)->(m)", cache=True)
def _quat_to_crp_g(q, carrier, out):
    quat_to_crp_k(q, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(m),(n)->(n)", cache=True)
def _crp_to_quat_g(g, carrier, out):
    crp_to_quat_k(g, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:,:])"], "(n),(m)->(n,m)", cache=True)
def _xi_matrix_g(q, carrier, out):
    xi_matrix_k(q, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:,:])"], "(n),(m)->(n,m)", cache=True)
def _psi_matrix_g(q, carrier, out):
    psi_matrix_k(q, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:,:])"], "(m),(n)->(n,n)", cache=True)
def _omega_matrix_g(w, carrier, out):
    omega_matrix_k(w, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:,:])"], "(m),(n)->(n,n)", cache=True)
def _gamma_matrix_g(v, carrier, out):
    gamma_matrix_k(v, out)


@guvectorize([f"void({_F8}[:], {_F8}, {_F8}[:], {_F8}[:,:])"], "(m),(),(n)->(n,n)", cache=True)
def _omega_bar_matrix_g(w, dt, carrier, out):
    omega_bar_matrix_k(w, dt, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}, {_F8}[:])"], "(n),(m),()->(n)", cache=True)
def _quat_propagate_exact_g(q, w, dt, out):
    quat_propagate_exact_k(q, w, dt, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(n),(n)->(n)", cache=True)
def _quat_error_g(q, q_ref, out):
    quat_error_k(q, q_ref, out)


@guvectorize([f"void({_F8}[:], {_F8}[:])"], "(n)->()", cache=True)
def _quat_angle_g(q, out):
    out[0] = quat_angle_k(q)


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------


def _f8(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def skew(v) -> np.ndarray:
    """[v x] (..., 3, 3) for v (..., 3)."""
    return _skew_g(_f8(v))


def quat_mul(p, q) -> np.ndarray:
    """Hamilton product p (x) q (..., 4); dcm(quat_mul(p, q)) = dcm(q) @ dcm(p)."""
    return _quat_mul_g(_f8(p), _f8(q))


def quat_conj(q) -> np.ndarray:
    """Conjugate (..., 4) (Montalvo eq 37)."""
    return _quat_conj_g(_f8(q))


def quat_normalize(q) -> np.ndarray:
    """Unit quaternion (..., 4)."""
    return _quat_normalize_g(_f8(q))


def quat_to_dcm(q_bi) -> np.ndarray:
    """dcm_bi (..., 3, 3) from q_bi (..., 4) (Montalvo eq 34)."""
    return _quat_to_dcm_g(_f8(q_bi), _C3)


def dcm_to_quat(dcm_bi) -> np.ndarray:
    """q_bi (..., 4) with q0 >= 0 from dcm_bi (..., 3, 3) (Sheppard's method)."""
    return _dcm_to_quat_g(_f8(dcm_bi), _C4)


def quat_rotate(q_bi, v_i) -> np.ndarray:
    """v_b = dcm_bi @ v_i (..., 3), computed from the quaternion directly."""
    return _quat_rotate_g(_f8(q_bi), _f8(v_i))


def _stack3(a, b, c) -> np.ndarray:
    return np.stack(np.broadcast_arrays(_f8(a), _f8(b), _f8(c)), axis=-1)


def euler321_to_quat(roll, pitch, yaw) -> np.ndarray:
    """q_bi (..., 4) from 3-2-1 Euler angles [rad] (Montalvo eq 36)."""
    return _euler321_to_quat_g(_stack3(roll, pitch, yaw), _C4)


def quat_to_euler321(q_bi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(roll, pitch, yaw) [rad] from q_bi (Montalvo eq 35)."""
    e = _quat_to_euler321_g(_f8(q_bi), _C3)
    return e[..., 0], e[..., 1], e[..., 2]


def euler321_to_dcm(roll, pitch, yaw) -> np.ndarray:
    """dcm_bi (..., 3, 3) from 3-2-1 Euler angles [rad] (Montalvo eq 25, transposed)."""
    return _euler321_to_dcm_g(_stack3(roll, pitch, yaw))


def dcm_to_euler321(dcm_bi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(roll, pitch, yaw) [rad] from dcm_bi (Montalvo eq 31)."""
    e = _dcm_to_euler321_g(_f8(dcm_bi))
    return e[..., 0], e[..., 1], e[..., 2]


def euler_rate_matrix(roll, pitch) -> np.ndarray:
    """H (..., 3, 3): d/dt [roll, pitch, yaw] = H @ omega_bi_b (Montalvo eq 29)."""
    roll, pitch = np.broadcast_arrays(_f8(roll), _f8(pitch))
    return _euler_rate_matrix_g(_stack3(roll, pitch, 0.0))


def quat_to_prv(q) -> np.ndarray:
    """Principal rotation vector phi * e_hat [rad] (..., 3), phi in [0, pi]."""
    return _quat_to_prv_g(_f8(q), _C3)


def prv_to_quat(prv) -> np.ndarray:
    """Quaternion (..., 4) of the principal rotation vector phi * e_hat [rad]."""
    return _prv_to_quat_g(_f8(prv), _C4)


def prv_to_dcm(prv) -> np.ndarray:
    """DCM (..., 3, 3) of the principal rotation vector (Leung 5.1)."""
    return _prv_to_dcm_g(_f8(prv))


def dcm_to_prv(dcm) -> np.ndarray:
    """Principal rotation vector (..., 3) of a DCM (Leung 5.2, robust at 0 and pi)."""
    return _dcm_to_prv_g(_f8(dcm))


def quat_to_crp(q) -> np.ndarray:
    """Classical Rodrigues parameters (..., 3) = q_v / q0 (infinite at 180 degrees)."""
    return _quat_to_crp_g(_f8(q), _C3)


def crp_to_quat(crp) -> np.ndarray:
    """Quaternion (..., 4), q0 > 0, from classical Rodrigues parameters."""
    return _crp_to_quat_g(_f8(crp), _C4)


def xi_matrix(q) -> np.ndarray:
    """Xi(q) (..., 4, 3): q-dot = 0.5 Xi(q) omega_bi_b."""
    return _xi_matrix_g(_f8(q), _C3)


def psi_matrix(q) -> np.ndarray:
    """Psi(q) (..., 4, 3): dcm(q) = Xi(q)^T Psi(q)."""
    return _psi_matrix_g(_f8(q), _C3)


def omega_matrix(omega) -> np.ndarray:
    """Omega(omega) (..., 4, 4): q-dot = 0.5 Omega(omega_bi_b) q."""
    return _omega_matrix_g(_f8(omega), _C4)


def gamma_matrix(n) -> np.ndarray:
    """Gamma(n) (..., 4, 4): Gamma(n) q = [0, n] (x) q; Davenport K = -sum w Omega(b) Gamma(n)."""
    return _gamma_matrix_g(_f8(n), _C4)


def omega_bar_matrix(omega, dt_s) -> np.ndarray:
    """Exact discrete propagator Omega-bar(omega, dt) (..., 4, 4) for constant omega."""
    return _omega_bar_matrix_g(_f8(omega), _f8(dt_s), _C4)


def quat_propagate_exact(q_bi, omega_bi_b, dt_s) -> np.ndarray:
    """q_{k+1} = Omega-bar(omega, dt) q_k (..., 4), exact for constant body rate."""
    return _quat_propagate_exact_g(_f8(q_bi), _f8(omega_bi_b), _f8(dt_s))


def quat_error(q_bi, q_ri) -> np.ndarray:
    """q_br = conj(q_ri) (x) q_bi (..., 4), q0 >= 0: body attitude relative to the reference."""
    return _quat_error_g(_f8(q_bi), _f8(q_ri))


def quat_angle(q) -> np.ndarray:
    """Rotation angle [rad] in [0, pi] (...,) of a unit quaternion."""
    return _quat_angle_g(_f8(q))


def to_xyzw(q) -> np.ndarray:
    """Scalar-last copy [q1, q2, q3, q0] for libraries that want it (scipy, rerun)."""
    return np.roll(_f8(q), -1, axis=-1)


def from_xyzw(q_xyzw) -> np.ndarray:
    """Scalar-first copy of a scalar-last quaternion."""
    return np.roll(_f8(q_xyzw), 1, axis=-1)
