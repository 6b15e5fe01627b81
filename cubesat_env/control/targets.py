"""Pointing targets: reference attitude q_ri with its rate omega_ri_r and acceleration
alpha_ri_r (reference axes), as the quaternion PD consumes them.

The reference frame R is the desired body frame: q_ri = q_bi when the target is met.

* inertial: q_ri fixed, omega = alpha = 0.
* nadir: body +z to nadir, +x along-track (along the velocity for a circular orbit), +y to
  the negative orbit normal: R = LVLH (``frames.dcm_lvlh_i_k``). It turns about the orbit
  normal -y_lvlh at theta_dot = |r x v| / r^2, so omega_ri_r = [0, -|h|/r^2, 0] and
  alpha_ri_r = [0, 2 |h| (r . v) / r^4, 0] (exact for a Keplerian orbit of any
  eccentricity; perturbations turning the orbit plane, J2 ~1e-6 rad/s at LEO, are ignored).
* sun: a chosen body axis a_b (e.g. the solar-panel normal +z) on the spacecraft->Sun line, and
  a secondary body axis c_b as close as the primary allows to a secondary inertial direction
  d_i (the orbit normal by default in :func:`pointing_target_k`). TRIAD (Markley & Crassidis
  2014, ch. 5): t1 = a, t2 = unit(a x c), t3 = t1 x t2 in each frame; dcm_ri =
  [t1_b t2_b t3_b] [t1_i t2_i t3_i]^T. The Sun moves ~1 deg/day and the orbit normal
  precesses ~5 deg/day at 500 km: omega_ri_r = 0 is returned (~1e-6 rad/s neglected).

This module is the one definition of the targets and of their kind codes (``TARGETS``): the
environments' reference attitudes come from :func:`pointing_target_i_k` (the same targets with
the rate in ECI axes, as the envs store it; the sun target with ``SUN_AXIS_B`` on the Sun and
``SUN_SECONDARY_B`` towards the orbit normal) and ``envs.spec.TARGET_KINDS`` are the names of
``TARGETS``. The kernels use stack scratch only (no allocation), so the task steps can call
them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .._stack import stack_empty, stack_zeros
from ..frames import dcm_lvlh_i_k
from ..rotations import cross_k, dcm_to_quat_k
from ._common import arr, broadcast, code, unit, unit_quat

__all__ = [
    "TARGETS",
    "TARGET_INERTIAL",
    "TARGET_NADIR",
    "TARGET_SUN",
    "SUN_AXIS_B",
    "SUN_SECONDARY_B",
    "nadir_target",
    "nadir_target_k",
    "pointing_target",
    "pointing_target_batch",
    "pointing_target_i_k",
    "pointing_target_k",
    "sun_target",
    "sun_target_k",
]

TARGET_INERTIAL = 0
TARGET_NADIR = 1
TARGET_SUN = 2
TARGETS = {"inertial": TARGET_INERTIAL, "nadir": TARGET_NADIR, "sun": TARGET_SUN}
#: the sun target's body axes (the defaults of :func:`pointing_target`): +z (e.g. the solar
#: panels' normal) on the Sun, +x towards the orbit normal
SUN_AXIS_B = np.array([0.0, 0.0, 1.0])
SUN_SECONDARY_B = np.array([1.0, 0.0, 0.0])


@njit(cache=True)
def nadir_target_k(r_i, v_i, q_ri_out, omega_ri_r_out, alpha_ri_r_out):
    """Nadir target (LVLH): q_ri (4,), omega_ri_r (3,) [rad/s], alpha_ri_r (3,) [rad/s^2]
    from the position r_i (3,) [m] and velocity v_i (3,) [m/s] (navigation solution)."""
    dcm = stack_empty((3, 3))
    dcm_lvlh_i_k(r_i, v_i, dcm)
    dcm_to_quat_k(dcm, q_ri_out)
    h = stack_empty(3)
    cross_k(r_i, v_i, h)
    hn = math.sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2])
    r2 = r_i[0] * r_i[0] + r_i[1] * r_i[1] + r_i[2] * r_i[2]
    rv = r_i[0] * v_i[0] + r_i[1] * v_i[1] + r_i[2] * v_i[2]
    omega_ri_r_out[0] = 0.0
    omega_ri_r_out[1] = -hn / r2
    omega_ri_r_out[2] = 0.0
    alpha_ri_r_out[0] = 0.0
    alpha_ri_r_out[1] = 2.0 * hn * rv / (r2 * r2)
    alpha_ri_r_out[2] = 0.0


@njit(cache=True)
def _triad_k(v1, v2, t):
    """Rows t[0..2] = t1 = unit(v1), t2 = unit(v1 x v2), t3 = t1 x t2; v2 parallel to v1:
    t2 from the basis vector least aligned with v1."""
    n1 = math.sqrt(v1[0] ** 2 + v1[1] ** 2 + v1[2] ** 2)
    for j in range(3):
        t[0, j] = v1[j] / n1
    cross_k(t[0], v2, t[1])
    n2 = math.sqrt(t[1, 0] ** 2 + t[1, 1] ** 2 + t[1, 2] ** 2)
    n2v = math.sqrt(v2[0] ** 2 + v2[1] ** 2 + v2[2] ** 2)
    if n2 <= 1e-12 * n2v or n2 == 0.0:
        k = 0
        for j in range(1, 3):
            if abs(t[0, j]) < abs(t[0, k]):
                k = j
        e = stack_zeros(3)
        e[k] = 1.0
        cross_k(t[0], e, t[1])
        n2 = math.sqrt(t[1, 0] ** 2 + t[1, 1] ** 2 + t[1, 2] ** 2)
    for j in range(3):
        t[1, j] /= n2
    cross_k(t[0], t[1], t[2])


@njit(cache=True)
def sun_target_k(sun_rel_i, secondary_i, axis_b, secondary_b, q_ri_out, omega_ri_r_out,
                 alpha_ri_r_out):
    """Sun-pointing target: body axis_b (3,) along sun_rel_i (3,) (spacecraft->Sun, any
    length), body secondary_b (3,) towards secondary_i (3,); omega = alpha = 0."""
    ti = stack_empty((3, 3))
    tb = stack_empty((3, 3))
    _triad_k(sun_rel_i, secondary_i, ti)
    _triad_k(axis_b, secondary_b, tb)
    dcm = stack_empty((3, 3))
    for r in range(3):
        for c in range(3):
            dcm[r, c] = tb[0, r] * ti[0, c] + tb[1, r] * ti[1, c] + tb[2, r] * ti[2, c]
    dcm_to_quat_k(dcm, q_ri_out)
    for j in range(3):
        omega_ri_r_out[j] = 0.0
        alpha_ri_r_out[j] = 0.0


@njit(cache=True)
def pointing_target_k(kind, q_fixed_ri, r_i, v_i, sun_rel_i, axis_b, secondary_b, q_ri_out,
                      omega_ri_r_out, alpha_ri_r_out):
    """Target of a TARGET_* kind: inertial (q_fixed_ri (4,)), nadir (r_i, v_i) or sun
    (sun_rel_i, axis_b, secondary_b, with the orbit normal r x v as the secondary)."""
    if kind == TARGET_NADIR:
        nadir_target_k(r_i, v_i, q_ri_out, omega_ri_r_out, alpha_ri_r_out)
    elif kind == TARGET_SUN:
        h = stack_empty(3)
        cross_k(r_i, v_i, h)
        sun_target_k(sun_rel_i, h, axis_b, secondary_b, q_ri_out, omega_ri_r_out,
                     alpha_ri_r_out)
    else:
        for j in range(4):
            q_ri_out[j] = q_fixed_ri[j]
        for j in range(3):
            omega_ri_r_out[j] = 0.0
            alpha_ri_r_out[j] = 0.0


@njit(cache=True)
def pointing_target_i_k(kind, q_fixed_ri, r_i, v_i, sun_rel_i, axis_b, secondary_b, q_ri_out,
                        omega_ri_i_out):
    """:func:`pointing_target_k` with the target's rate omega_ri (3,) [rad/s] in ECI axes
    (what the environments store) and no acceleration: nadir h / |r|^2 (h = r x v, the
    LVLH rate about the orbit normal; the same vector as omega_ri_r = [0, -|h|/r^2, 0]),
    zero for the sun and inertial targets. q_ri_out may be q_fixed_ri (inertial: kept)."""
    if kind == TARGET_NADIR:
        dcm = stack_empty((3, 3))
        dcm_lvlh_i_k(r_i, v_i, dcm)
        dcm_to_quat_k(dcm, q_ri_out)
        r2 = r_i[0] * r_i[0] + r_i[1] * r_i[1] + r_i[2] * r_i[2]
        omega_ri_i_out[0] = (r_i[1] * v_i[2] - r_i[2] * v_i[1]) / r2
        omega_ri_i_out[1] = (r_i[2] * v_i[0] - r_i[0] * v_i[2]) / r2
        omega_ri_i_out[2] = (r_i[0] * v_i[1] - r_i[1] * v_i[0]) / r2
    elif kind == TARGET_SUN:
        h = stack_empty(3)
        cross_k(r_i, v_i, h)
        sun_target_k(sun_rel_i, h, axis_b, secondary_b, q_ri_out, omega_ri_i_out,
                     omega_ri_i_out)
    else:
        for j in range(4):
            q_ri_out[j] = q_fixed_ri[j]
        for j in range(3):
            omega_ri_i_out[j] = 0.0


@njit(cache=True)
def pointing_target_batch(kind, q_fixed_ri, r_i, v_i, sun_rel_i, axis_b, secondary_b, q_ri_out,
                          omega_ri_r_out, alpha_ri_r_out):
    """Batched :func:`pointing_target_k`; kind (N,) int64."""
    for n in range(kind.shape[0]):
        pointing_target_k(kind[n], q_fixed_ri[n], r_i[n], v_i[n], sun_rel_i[n], axis_b[n],
                          secondary_b[n], q_ri_out[n], omega_ri_r_out[n], alpha_ri_r_out[n])


# ------------------------------------------------------------------------------------------
# public API
# ------------------------------------------------------------------------------------------


def _orbit(r_i: ArrayLike, v_i: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r = arr("r_i", r_i, (3,))
    v = arr("v_i", v_i, (3,))
    if np.any(np.linalg.norm(np.cross(r, v), axis=-1) == 0.0):
        raise ValueError("r_i x v_i must be non-zero (no orbit plane)")
    return r, v


def pointing_target(kind: ArrayLike, r_i: ArrayLike = (7e6, 0.0, 0.0),
                    v_i: ArrayLike = (0.0, 7.5e3, 0.0), sun_rel_i: ArrayLike = (1.0, 0.0, 0.0),
                    q_fixed_ri: ArrayLike = (1.0, 0.0, 0.0, 0.0),
                    axis_b: ArrayLike = (0.0, 0.0, 1.0), secondary_b: ArrayLike = (1.0, 0.0, 0.0)
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(q_ri (..., 4), omega_ri_r (..., 3) [rad/s], alpha_ri_r (..., 3) [rad/s^2]).

    kind (...) a name or code of ``TARGETS`` (names only as a scalar string); r_i, v_i
    (..., 3) [m, m/s] navigation state (nadir, and the sun target's orbit-normal secondary);
    sun_rel_i (..., 3) spacecraft->Sun in ECI; q_fixed_ri (..., 4) inertial target; axis_b,
    secondary_b (..., 3) unit body axes of the sun target.
    """
    if isinstance(kind, str):
        k = np.asarray(code("target", kind, TARGETS), dtype=np.int64)
    else:
        k = np.asarray(kind, dtype=np.int64)
        for c in np.unique(k):
            code("target", int(c), TARGETS)
    r, v = _orbit(r_i, v_i)
    s = arr("sun_rel_i", sun_rel_i, (3,))
    if np.any(np.linalg.norm(s, axis=-1) == 0.0):
        raise ValueError("sun_rel_i must be non-zero")
    lead, (kk, q, rr, vv, ss, a, c2) = broadcast(
        (k, ()), (unit_quat("q_fixed_ri", q_fixed_ri), (4,)), (r, (3,)), (v, (3,)), (s, (3,)),
        (unit("axis_b", axis_b), (3,)), (unit("secondary_b", secondary_b), (3,)))
    n = kk.shape[0]
    q_out, w_out, a_out = np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3))
    pointing_target_batch(kk, q, rr, vv, ss, a, c2, q_out, w_out, a_out)
    return q_out.reshape((*lead, 4)), w_out.reshape((*lead, 3)), a_out.reshape((*lead, 3))


def nadir_target(r_i: ArrayLike, v_i: ArrayLike
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Nadir (LVLH) target (q_ri, omega_ri_r, alpha_ri_r) of r_i, v_i (..., 3) [m, m/s]."""
    return pointing_target(TARGET_NADIR, r_i=r_i, v_i=v_i)


def sun_target(sun_rel_i: ArrayLike, secondary_i: ArrayLike,
               axis_b: ArrayLike = (0.0, 0.0, 1.0), secondary_b: ArrayLike = (1.0, 0.0, 0.0)
               ) -> NDArray[np.float64]:
    """Sun-pointing q_ri (..., 4): unit body axis_b along sun_rel_i (..., 3), body
    secondary_b as close as possible to the inertial secondary_i (..., 3) (rate zero)."""
    s = arr("sun_rel_i", sun_rel_i, (3,))
    d = arr("secondary_i", secondary_i, (3,))
    if np.any(np.linalg.norm(s, axis=-1) == 0.0) or np.any(np.linalg.norm(d, axis=-1) == 0.0):
        raise ValueError("sun_rel_i and secondary_i must be non-zero")
    lead, (ss, dd, a, c2) = broadcast((s, (3,)), (d, (3,)), (unit("axis_b", axis_b), (3,)),
                                      (unit("secondary_b", secondary_b), (3,)))
    n = ss.shape[0]
    q = np.empty((n, 4))
    w = np.empty(3)
    for i in range(n):
        sun_target_k(ss[i], dd[i], a[i], c2[i], q[i], w, w)
    return q.reshape((*lead, 4))
