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
from ..constants import DAY_S, MU_EARTH_M3_S2, WGS84_A_M
from ..frames import (
    dcm_lvlh_i_k,
    ecef_to_eci_k,
    ecef_to_geodetic,
    eci_to_ecef,
    geodetic_to_ecef_k,
)
from ..rotations import cross_k, dcm_to_quat_k, quat_to_dcm
from ..timescale import gmst_rate_rad_s_k
from ._common import arr, broadcast, code, unit, unit_quat

__all__ = [
    "TARGETS",
    "TARGET_INERTIAL",
    "TARGET_NADIR",
    "TARGET_SUN",
    "SUN_AXIS_B",
    "SUN_SECONDARY_B",
    "TARGET_GROUND",
    "ground_site_eci_k",
    "ground_site_k",
    "ground_target",
    "ground_target_i_k",
    "ground_track_target_i_k",
    "line_of_sight_k",
    "pass_central_angle",
    "sample_ground_target",
    "visible",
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


# ------------------------------------------------------------------------------------------
# ground target (CubeSat/GroundTarget-v0)
# ------------------------------------------------------------------------------------------
# A site at WGS-84 geodetic latitude, longitude and height, fixed in ECEF (frames.py: ECEF =
# R3(GMST) ECI, turning about ECI z at the GMST rate w). In ECI the site moves on a circle:
#     s_i = R3(-GMST) s_e,   s_i' = w x s_i,   s_i'' = w x (w x s_i)     (w = [0, 0, w]).
# Line of sight rho = s_i - r_i (spacecraft -> site), rho' = s_i' - v_i, rho'' = s_i'' - a_i
# with the two-body acceleration a_i = -mu r_i / |r_i|^3 (J2 and drag, ~1e-3 of it at LEO,
# are left out of the feed-forward). Reference attitude by TRIAD: the instrument axis
# axis_b on e1 = unit(rho), the secondary body axis secondary_b as close as the primary
# allows to d = v_i x r_i (the negative orbit normal; held constant: it is for the two-body
# orbit, and J2 turns it at ~1e-6 rad/s): e2 = unit(e1 x d), e3 = e1 x e2. With the defaults
# (+z instrument, +y secondary) the reference is LVLH when the site is at nadir. The triad
# frame's rate and acceleration are exact for that motion (unit-vector derivatives below):
#     omega_ri_i = 1/2 sum_k e_k x e_k',    alpha_ri_i = 1/2 sum_k e_k x e_k''.
# Every surface point is inside the Earth's disc seen from orbit (<= asin(R_E / r) from
# nadir, 68 deg at 500 km) and d is 90 deg from nadir, so e1 x d never vanishes.
# Elevation: sin(el) = up_i . (r_i - s_i) / |rho| with up the ellipsoid normal at the site.

TARGET_GROUND = 3  # kind code of the ground target (after TARGETS' codes; own functions)


@njit(cache=True)
def ground_site_k(lat_rad, lon_rad, alt_m, r_e_out, up_e_out):
    """WGS-84 site: ECEF position r_e_out (3,) [m] and unit geodetic up (ellipsoid normal)
    up_e_out (3,) of geodetic latitude, longitude [rad] and ellipsoidal height [m]."""
    geodetic_to_ecef_k(lat_rad, lon_rad, alt_m, r_e_out)
    cl = math.cos(lat_rad)
    up_e_out[0] = cl * math.cos(lon_rad)
    up_e_out[1] = cl * math.sin(lon_rad)
    up_e_out[2] = math.sin(lat_rad)


@njit(cache=True)
def ground_site_eci_k(r_e, jd_ut1, r_i_out, v_i_out, a_i_out):
    """ECI position [m], velocity [m/s] and acceleration [m/s^2] (3,) each of the Earth-fixed
    point r_e (3,) [m] at UT1 Julian date jd_ut1 (rotation about z at the GMST rate)."""
    ecef_to_eci_k(r_e, jd_ut1, r_i_out)
    w = gmst_rate_rad_s_k(jd_ut1)
    v_i_out[0] = -w * r_i_out[1]
    v_i_out[1] = w * r_i_out[0]
    v_i_out[2] = 0.0
    a_i_out[0] = -w * w * r_i_out[0]
    a_i_out[1] = -w * w * r_i_out[1]
    a_i_out[2] = 0.0


@njit(cache=True)
def _unit_derivs_k(p, pd, pdd, u, ud, udd):
    """u = p/|p| (3,) and its first two time derivatives from those of p (3,) each:
    u' = (p' - u s')/s, u'' = (p'' - 2 u' s' - u s'')/s with s = |p|, s' = u.p',
    s'' = u'.p' + u.p''."""
    s = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    for j in range(3):
        u[j] = p[j] / s
    sd = u[0] * pd[0] + u[1] * pd[1] + u[2] * pd[2]
    for j in range(3):
        ud[j] = (pd[j] - u[j] * sd) / s
    sdd = (ud[0] * pd[0] + ud[1] * pd[1] + ud[2] * pd[2]
           + u[0] * pdd[0] + u[1] * pdd[1] + u[2] * pdd[2])
    for j in range(3):
        udd[j] = (pdd[j] - 2.0 * ud[j] * sd - u[j] * sdd) / s


@njit(cache=True)
def line_of_sight_k(site_i, site_v_i, site_a_i, r_i, v_i, mu_m3_s2, rho_out, rho_d_out,
                    rho_dd_out):
    """Spacecraft -> site line of sight rho (3,) [m] in ECI and its first two derivatives
    [m/s, m/s^2], the spacecraft's acceleration two-body (-mu r / |r|^3)."""
    r3 = math.sqrt(r_i[0] * r_i[0] + r_i[1] * r_i[1] + r_i[2] * r_i[2]) ** 3
    for j in range(3):
        rho_out[j] = site_i[j] - r_i[j]
        rho_d_out[j] = site_v_i[j] - v_i[j]
        rho_dd_out[j] = site_a_i[j] + mu_m3_s2 * r_i[j] / r3


@njit(cache=True)
def ground_track_target_i_k(rho, rho_d, rho_dd, secondary_i, axis_b, secondary_b, q_ri_out,
                            omega_ri_i_out, alpha_ri_i_out):
    """Tracking target of the line of sight rho, rho', rho'' (3,) each (ECI): q_ri (4,) with
    axis_b (3,) on rho and secondary_b (3,) towards secondary_i (3,, held fixed), its rate
    omega_ri_i [rad/s] and acceleration alpha_ri_i [rad/s^2] in ECI axes (3,) each."""
    e = stack_empty((3, 3))
    ed = stack_empty((3, 3))
    edd = stack_empty((3, 3))
    _unit_derivs_k(rho, rho_d, rho_dd, e[0], ed[0], edd[0])
    w = stack_empty(3)
    wd = stack_empty(3)
    wdd = stack_empty(3)
    cross_k(e[0], secondary_i, w)
    cross_k(ed[0], secondary_i, wd)
    cross_k(edd[0], secondary_i, wdd)
    _unit_derivs_k(w, wd, wdd, e[1], ed[1], edd[1])
    tmp = stack_empty(3)
    cross_k(e[0], e[1], e[2])
    cross_k(ed[0], e[1], ed[2])
    cross_k(e[0], ed[1], tmp)
    for j in range(3):
        ed[2, j] += tmp[j]
    cross_k(edd[0], e[1], edd[2])
    cross_k(e[0], edd[1], tmp)
    for j in range(3):
        edd[2, j] += tmp[j]
    cross_k(ed[0], ed[1], tmp)
    for j in range(3):
        edd[2, j] += 2.0 * tmp[j]
    for j in range(3):
        omega_ri_i_out[j] = 0.0
        alpha_ri_i_out[j] = 0.0
    for k in range(3):
        cross_k(e[k], ed[k], tmp)
        for j in range(3):
            omega_ri_i_out[j] += 0.5 * tmp[j]
        cross_k(e[k], edd[k], tmp)
        for j in range(3):
            alpha_ri_i_out[j] += 0.5 * tmp[j]
    tb = stack_empty((3, 3))  # body triad: axis_b, unit(axis_b x secondary_b), their cross
    for j in range(3):
        tb[0, j] = axis_b[j]
    cross_k(axis_b, secondary_b, tb[1])
    nb = math.sqrt(tb[1, 0] * tb[1, 0] + tb[1, 1] * tb[1, 1] + tb[1, 2] * tb[1, 2])
    for j in range(3):
        tb[1, j] /= nb
    cross_k(tb[0], tb[1], tb[2])
    dcm = stack_empty((3, 3))
    for r in range(3):
        for c in range(3):
            dcm[r, c] = tb[0, r] * e[0, c] + tb[1, r] * e[1, c] + tb[2, r] * e[2, c]
    dcm_to_quat_k(dcm, q_ri_out)


@njit(cache=True)
def ground_target_i_k(r_e, up_e, jd_ut1, r_i, v_i, mu_m3_s2, axis_b, secondary_b, q_ri_out,
                      omega_ri_i_out, alpha_ri_i_out, geo_out):
    """Ground-target tracking reference of the site r_e, up_e (3,) (:func:`ground_site_k`) from
    the spacecraft at r_i, v_i (3,) [m, m/s] at UT1 Julian date jd_ut1: q_ri (4,), omega_ri_i
    and alpha_ri_i (3,) in ECI axes. geo_out (3,): [elevation of the spacecraft seen from the
    site (geodetic) [rad], range [m], linear time to closest approach -rho.rho'/|rho'|^2 [s]]."""
    s = stack_empty(3)
    sv = stack_empty(3)
    sa = stack_empty(3)
    ground_site_eci_k(r_e, jd_ut1, s, sv, sa)
    rho = stack_empty(3)
    rho_d = stack_empty(3)
    rho_dd = stack_empty(3)
    line_of_sight_k(s, sv, sa, r_i, v_i, mu_m3_s2, rho, rho_d, rho_dd)
    d = stack_empty(3)
    cross_k(v_i, r_i, d)
    ground_track_target_i_k(rho, rho_d, rho_dd, d, axis_b, secondary_b, q_ri_out,
                            omega_ri_i_out, alpha_ri_i_out)
    up = stack_empty(3)
    ecef_to_eci_k(up_e, jd_ut1, up)
    rn = math.sqrt(rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2])
    sin_el = -(up[0] * rho[0] + up[1] * rho[1] + up[2] * rho[2]) / rn
    geo_out[0] = math.asin(min(1.0, max(-1.0, sin_el)))
    geo_out[1] = rn
    vv = rho_d[0] * rho_d[0] + rho_d[1] * rho_d[1] + rho_d[2] * rho_d[2]
    geo_out[2] = -(rho[0] * rho_d[0] + rho[1] * rho_d[1] + rho[2] * rho_d[2]) / vv


@njit(cache=True)
def _ground_target_batch(r_e, up_e, jd, r_i, v_i, mu, axis_b, secondary_b, q_out, w_out, a_out,
                         geo_out):
    for n in range(jd.shape[0]):
        ground_target_i_k(r_e[n], up_e[n], jd[n], r_i[n], v_i[n], mu, axis_b[n], secondary_b[n],
                          q_out[n], w_out[n], a_out[n], geo_out[n])


def ground_target(lat_rad: ArrayLike, lon_rad: ArrayLike, alt_m: ArrayLike, jd_ut1: ArrayLike,
                  r_i: ArrayLike, v_i: ArrayLike, axis_b: ArrayLike = (0.0, 0.0, 1.0),
                  secondary_b: ArrayLike = (0.0, 1.0, 0.0)) -> dict[str, NDArray[np.float64]]:
    """Tracking reference of a WGS-84 ground site seen from the spacecraft.

    lat_rad, lon_rad (...) geodetic [rad], alt_m (...) ellipsoidal height [m]; jd_ut1 (...)
    [day]; r_i, v_i (..., 3) [m, m/s] ECI; axis_b (instrument, default +z) and secondary_b
    (default +y, towards the negative orbit normal v x r) (..., 3) unit body axes, not
    parallel. Returns a dict of arrays: ``q_ri`` (..., 4), ``omega_ri_r`` and ``alpha_ri_r``
    (..., 3) in reference axes [rad/s, rad/s^2] (what the quaternion PD takes),
    ``omega_ri_i`` and ``alpha_ri_i`` in ECI axes, ``elevation_rad``, ``range_m`` and
    ``t_closest_s`` (...) (linear time to closest approach)."""
    r, v = _orbit(r_i, v_i)
    a = unit("axis_b", axis_b)
    c2 = unit("secondary_b", secondary_b)
    if np.any(np.linalg.norm(np.cross(a, c2), axis=-1) < 1e-6):
        raise ValueError("axis_b and secondary_b must not be parallel")
    lat = arr("lat_rad", lat_rad, ())
    if np.any(np.abs(lat) > math.pi / 2):
        raise ValueError(f"lat_rad must be in [-pi/2, pi/2], got {lat.max():g} / {lat.min():g}")
    lon = arr("lon_rad", lon_rad, ())
    alt = arr("alt_m", alt_m, (), lo=-1.1e4)
    jd = arr("jd_ut1", jd_ut1, ())
    lead, (la, lo_, al, jj, rr, vv, aa, cc) = broadcast(
        (lat, ()), (lon, ()), (alt, ()), (jd, ()), (r, (3,)), (v, (3,)), (a, (3,)), (c2, (3,)))
    n = jj.shape[0]
    r_e, up_e = np.empty((n, 3)), np.empty((n, 3))
    for k in range(n):
        ground_site_k(la[k], lo_[k], al[k], r_e[k], up_e[k])
    q, w, al_i, geo = np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    _ground_target_batch(r_e, up_e, jj, rr, vv, MU_EARTH_M3_S2, aa, cc, q, w, al_i, geo)
    dcm = quat_to_dcm(q)
    out = {"q_ri": q, "omega_ri_i": w, "alpha_ri_i": al_i,
           "omega_ri_r": np.einsum("nij,nj->ni", dcm, w),
           "alpha_ri_r": np.einsum("nij,nj->ni", dcm, al_i),
           "elevation_rad": geo[:, 0], "range_m": geo[:, 1], "t_closest_s": geo[:, 2]}
    return {k: x.reshape((*lead, *x.shape[1:])) for k, x in out.items()}


def visible(elevation_rad: ArrayLike, min_elevation_deg: float = 10.0) -> NDArray[np.bool_]:
    """Whether a site sees the spacecraft: elevation (...) [rad] >= min_elevation_deg [deg]."""
    return np.asarray(elevation_rad) >= math.radians(min_elevation_deg)


def pass_central_angle(r_m: float, peak_elevation_rad: float, site_radius_m: float = WGS84_A_M
                       ) -> float:
    """Earth central angle [rad] between the sub-satellite point and a site that sees a
    spacecraft at radius r_m at elevation peak_elevation_rad (spherical Earth of radius
    site_radius_m): lambda = acos(R cos(el) / r) - el."""
    return math.acos(site_radius_m * math.cos(peak_elevation_rad) / r_m) - peak_elevation_rad


def sample_ground_target(gen: np.random.Generator, r_i: ArrayLike, v_i: ArrayLike,
                         epoch_jd_utc: float, pass_time_s: tuple[float, float],
                         peak_elevation_deg: tuple[float, float], alt_m: float = 0.0
                         ) -> tuple[float, float, float, float, float]:
    """A site under the ground track: the spacecraft (r_i, v_i (3,) at epoch_jd_utc) passes it
    at t_pass ~ U(pass_time_s) [s] at a peak elevation ~ U(peak_elevation_deg) [deg], on a
    side drawn at random. The site is the surface point at central angle
    :func:`pass_central_angle` from the sub-satellite point of the two-body orbit at t_pass,
    across the track. Returns (lat_rad, lon_rad, alt_m, t_pass_s, peak_elevation_rad); the
    realised peak is within ~1 deg of the drawn one (oblate Earth, the Earth's rotation during
    the pass) and near t_pass."""
    from ..orbit import kepler_propagate

    t_pass = float(gen.uniform(*pass_time_s))
    el = math.radians(float(gen.uniform(*peak_elevation_deg)))
    side = 1.0 if gen.uniform() < 0.5 else -1.0
    r = np.asarray(r_i, dtype=np.float64)
    v = np.asarray(v_i, dtype=np.float64)
    r1, v1 = kepler_propagate(r, v, t_pass, MU_EARTH_M3_S2)
    r1, v1 = np.asarray(r1), np.asarray(v1)
    rn = float(np.linalg.norm(r1))
    u = r1 / rn
    h = np.cross(r1, v1)
    h /= np.linalg.norm(h)
    lam = pass_central_angle(rn, el)
    site_dir_i = math.cos(lam) * u + side * math.sin(lam) * h
    jd = epoch_jd_utc + t_pass / DAY_S
    site_e = np.asarray(eci_to_ecef(site_dir_i * WGS84_A_M, jd))
    lat, lon, _ = ecef_to_geodetic(site_e)
    return float(lat), float(lon), float(alt_m), t_pass, el
