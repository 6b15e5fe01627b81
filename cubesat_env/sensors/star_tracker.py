"""Star tracker: attitude quaternion with cross-boresight and roll noise, exclusion angles and a
maximum tracking rate.

Error definition (project convention, docs/conventions.md): the error rotation vector
``theta_s`` is drawn in the sensor frame (boresight = sensor +z),

    theta_s = misalignment_rad + [sigma_cross N_1, sigma_cross N_2, sigma_roll N_3],

rotated to body axes, theta_b = dcm_sb^T theta_s, and applied on the body side:

    q_meas = q_bi (x) dq(theta_b),    dq(theta) = [cos(|theta|/2), sin(|theta|/2) theta/|theta|]

so that ``rotations.quat_error(q_meas, q_bi) = conj(q_bi) (x) q_meas = dq(theta_b)`` (q0 >= 0):
the measured body frame is the true one turned by theta_b about body axes, and
``dcm(q_meas) = dcm(dq) dcm_bi``. ``misalignment_rad`` is a constant error rotation (mounting
knowledge error) added to the noise as one rotation vector. Roll (about the boresight) is
typically several times worse than cross-boresight (Markley & Crassidis 2014, ch. 4; Liebe
2002, "Accuracy performance of star trackers -- a tutorial", IEEE TAES 38(2)).

Blinding (sample invalid; output zeros, flag False), with b the boresight and all directions
taken from the spacecraft (geocentric sun_i, moon_i minus r_i; nadir = -r_i):

    angle(b, Sun)  < max(sun_exclusion_rad,  fov_half_angle_rad)
    angle(b, Moon) < max(moon_exclusion_rad, fov_half_angle_rad)
    angle(b, nadir) - asin(R_E / |r|) < max(earth_exclusion_rad, fov_half_angle_rad)
                                   (the Earth limb within the exclusion angle; R_E equatorial,
                                    spherical Earth, no atmosphere: put any atmosphere margin
                                    into earth_exclusion_rad)
    |omega_bi_b| > max_rate_rad_s  (star images smear: the tracker loses lock)

A body inside the field of view always blinds (hence the max with the FOV half-angle). The
Sun exclusion ignores eclipses (an occulted Sun behind a limb in the cone still counts; in LEO
the Earth exclusion then fires as well). Each test compares cosines, a . b > |a| |b| cos(cone),
with the cones' cosines computed once in :func:`star_tracker_params` (the Earth's as
cos(cone + rho) = cos(cone) cos(rho) - sin(cone) sin(rho), sin(rho) = R_E / |r|): the decision
is exact to ~1e-16 / sin(cone) rad at the edges, no trigonometry per sample. Three normals per
sample. Sample clock, hold and
invalid-sample rules: :mod:`cubesat_env.sensors._common`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .._stack import stack_empty
from ..constants import R_EARTH_EQ_M
from ..rng import normal_k
from ..rotations import prv_to_quat_k, quat_conj_k, quat_mul_k, quat_rotate_k
from ._common import (
    SensorState,
    batch_size,
    check_config_fields,
    check_input,
    check_rng,
    check_state,
    check_time,
    dot3_k,
    finish_sample_k,
    hold_k,
    mat3t_vec_k,
    new_state,
    norm3_k,
    sample_due_k,
    stack_params,
)

__all__ = [
    "StarTrackerConfig",
    "StarTrackerParams",
    "star_tracker_params",
    "star_tracker_state",
    "star_tracker_sample",
    "star_tracker_sample_k",
    "star_tracker_sample_batch",
    "star_tracker_blinded_k",
]

_ARCSEC = math.pi / (180.0 * 3600.0)


@dataclass(frozen=True, eq=False)
class StarTrackerConfig:
    """One star tracker (boresight = sensor +z).

    enabled               sensor on
    period_s              update period [s], > 0
    dcm_sb                (3, 3) body -> sensor rotation
    fov_half_angle_rad    field-of-view half-angle [rad], in (0, pi/2)
    sigma_cross_rad       cross-boresight noise std per axis (sensor x, y) [rad], >= 0
    sigma_roll_rad        roll (about boresight) noise std [rad], >= 0
    misalignment_rad      (3,) constant error rotation in the sensor frame [rad], |.| <= 0.1
    sun_exclusion_rad     Sun exclusion half-angle [rad], in [0, pi]
    moon_exclusion_rad    Moon exclusion half-angle [rad], in [0, pi]
    earth_exclusion_rad   Earth-limb exclusion angle [rad], in [0, pi]
    max_rate_rad_s        maximum tracking rate [rad/s], > 0 (inf: no limit)

    Defaults: a CubeSat tracker, 5 Hz, 10 deg half-angle, 10 arcsec cross / 70 arcsec roll
    (1 sigma), Sun 45 deg, Moon 15 deg, Earth limb 25 deg, 1 deg/s.
    """

    enabled: bool = True
    period_s: float = 0.2
    dcm_sb: ArrayLike = field(default_factory=lambda: np.eye(3))
    fov_half_angle_rad: float = math.radians(10.0)
    sigma_cross_rad: float = 10.0 * _ARCSEC
    sigma_roll_rad: float = 70.0 * _ARCSEC
    misalignment_rad: ArrayLike = 0.0
    sun_exclusion_rad: float = math.radians(45.0)
    moon_exclusion_rad: float = math.radians(15.0)
    earth_exclusion_rad: float = math.radians(25.0)
    max_rate_rad_s: float = math.radians(1.0)

    def __post_init__(self) -> None:
        ang = dict(shape=(), lo=0.0, hi=math.pi, unit="rad")
        check_config_fields(self, {
            "period_s": dict(shape=(), lo=0.0, lo_open=True, unit="s"),
            "dcm_sb": dict(kind="dcm"),
            "fov_half_angle_rad": dict(shape=(), lo=0.0, hi=0.5 * math.pi, lo_open=True,
                                       hi_open=True, unit="rad"),
            "sigma_cross_rad": dict(shape=(), lo=0.0, unit="rad"),
            "sigma_roll_rad": dict(shape=(), lo=0.0, unit="rad"),
            "misalignment_rad": dict(shape=(3,), lo=-0.1, hi=0.1, unit="rad"),
            "sun_exclusion_rad": ang,
            "moon_exclusion_rad": ang,
            "earth_exclusion_rad": ang,
            "max_rate_rad_s": dict(shape=(), lo=0.0, lo_open=True, allow_inf=True,
                                   unit="rad/s"),
        })


class StarTrackerParams(NamedTuple):
    """Batched star-tracker parameters, batch axis first."""

    enabled: NDArray[np.bool_]  # (N,)
    period_s: NDArray[np.float64]  # (N,)
    dcm_sb: NDArray[np.float64]  # (N, 3, 3)
    fov_half_angle_rad: NDArray[np.float64]  # (N,)
    sigma_cross_rad: NDArray[np.float64]  # (N,)
    sigma_roll_rad: NDArray[np.float64]  # (N,)
    misalignment_rad: NDArray[np.float64]  # (N, 3)
    sun_exclusion_rad: NDArray[np.float64]  # (N,)
    moon_exclusion_rad: NDArray[np.float64]  # (N,)
    earth_exclusion_rad: NDArray[np.float64]  # (N,)
    max_rate_rad_s: NDArray[np.float64]  # (N,)
    # derived by star_tracker_params: cosines of the blinding cones (module docstring); they
    # go stale if the angles are changed with _replace: rebuild through star_tracker_params
    cos_sun_cone: NDArray[np.float64]  # (N,) cos(max(sun_exclusion_rad, fov_half_angle_rad))
    cos_moon_cone: NDArray[np.float64]  # (N,) the same for the Moon
    cos_earth_cone: NDArray[np.float64]  # (N,) cos(max(earth_exclusion_rad, fov_half_angle_rad))
    sin_earth_cone: NDArray[np.float64]  # (N,) its sine


def _cone_cosines(p: dict[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
    fov = p["fov_half_angle_rad"]
    earth = np.maximum(p["earth_exclusion_rad"], fov)
    return {"cos_sun_cone": np.cos(np.maximum(p["sun_exclusion_rad"], fov)),
            "cos_moon_cone": np.cos(np.maximum(p["moon_exclusion_rad"], fov)),
            "cos_earth_cone": np.cos(earth), "sin_earth_cone": np.sin(earth)}


def star_tracker_params(configs: StarTrackerConfig | list[StarTrackerConfig],
                        n: int | None = None) -> StarTrackerParams:
    """Stack one config (repeated n times) or a list of configs into batched parameters
    (with the cones' cosines derived from them)."""
    return stack_params(StarTrackerParams, configs, n, StarTrackerConfig, derive=_cone_cosines)


def star_tracker_state(n: int, first_sample_t_s: ArrayLike = 0.0) -> SensorState:
    """Fresh state of n star trackers (held output (n, 4))."""
    return new_state(n, 4, first_sample_t_s)


@njit(cache=True, inline="always")
def _inside_cone_k(a, d, cos_cone):
    """angle(a, d) < cone for non-zero 3-vectors a, d, given cos(cone): a . d > |a| |d| cos."""
    return dot3_k(a, d) > math.sqrt(dot3_k(a, a) * dot3_k(d, d)) * cos_cone


@njit(cache=True)
def star_tracker_blinded_k(q_bi, omega_bi_b, r_i, sun_i, moon_i, dcm_sb, cos_sun_cone,
                           cos_moon_cone, cos_earth_cone, sin_earth_cone, max_rate_rad_s):
    """True when the Sun, Moon or Earth limb violates its exclusion cone or the rate is too
    high (module docstring); positions [m] in ECI, geocentric Sun and Moon; the cones'
    cosines from :func:`star_tracker_params`."""
    if norm3_k(omega_bi_b) > max_rate_rad_s:
        return True
    bore_b = stack_empty(3)
    for j in range(3):
        bore_b[j] = dcm_sb[2, j]  # dcm_sb^T e_z
    qc = stack_empty(4)
    quat_conj_k(q_bi, qc)
    bore_i = stack_empty(3)
    quat_rotate_k(qc, bore_b, bore_i)  # dcm_bi^T bore_b
    d = stack_empty(3)
    for j in range(3):
        d[j] = sun_i[j] - r_i[j]
    if _inside_cone_k(bore_i, d, cos_sun_cone):
        return True
    for j in range(3):
        d[j] = moon_i[j] - r_i[j]
    if _inside_cone_k(bore_i, d, cos_moon_cone):
        return True
    for j in range(3):
        d[j] = -r_i[j]
    # Earth: angle(b, nadir) < cone + rho, rho = asin(R_E / |r|) the limb's angular radius
    sin_rho = min(1.0, R_EARTH_EQ_M / norm3_k(r_i))
    cos_rho = math.sqrt(1.0 - sin_rho * sin_rho)
    if cos_earth_cone <= -cos_rho:  # cone + rho >= pi: every direction is inside
        return True
    return _inside_cone_k(bore_i, d, cos_earth_cone * cos_rho - sin_earth_cone * sin_rho)


@njit(cache=True, inline="always")
def star_tracker_sample_k(p, s, i, q_bi, omega_bi_b, r_i, sun_i, moon_i, rng_state, t_s, out):
    """Star tracker i of the batch (p: StarTrackerParams, s: SensorState, row i) at t_s:
    measured q_bi (4,) (scalar first, q0 >= 0) into out; returns valid. q_bi (4,) true
    attitude; omega_bi_b (3,) [rad/s]; r_i, sun_i, moon_i (3,) [m] ECI (geocentric Sun and
    Moon)."""
    return _star_tracker_sample_k(
        q_bi, omega_bi_b, r_i, sun_i, moon_i, p.enabled[i], p.period_s[i], p.dcm_sb[i],
        p.sigma_cross_rad[i], p.sigma_roll_rad[i], p.misalignment_rad[i], p.max_rate_rad_s[i],
        p.cos_sun_cone[i], p.cos_moon_cone[i], p.cos_earth_cone[i], p.sin_earth_cone[i],
        s.clock[i], s.held[i], rng_state, t_s, out)


@njit(cache=True)
def _star_tracker_sample_k(q_bi, omega_bi_b, r_i, sun_i, moon_i, enabled, period_s, dcm_sb,
                           sigma_cross_rad, sigma_roll_rad, misalignment_rad, max_rate_rad_s,
                           cos_sun_cone, cos_moon_cone, cos_earth_cone, sin_earth_cone, clock,
                           held, rng_state, t_s, out):
    """:func:`star_tracker_sample_k` on one head's fields (the cones' cosines as in
    :class:`StarTrackerParams`)."""
    if not sample_due_k(clock, t_s, period_s):
        return hold_k(clock, held, out)
    th_s = stack_empty(3)
    th_s[0] = misalignment_rad[0] + sigma_cross_rad * normal_k(rng_state)
    th_s[1] = misalignment_rad[1] + sigma_cross_rad * normal_k(rng_state)
    th_s[2] = misalignment_rad[2] + sigma_roll_rad * normal_k(rng_state)
    ok = enabled and not star_tracker_blinded_k(
        q_bi, omega_bi_b, r_i, sun_i, moon_i, dcm_sb, cos_sun_cone, cos_moon_cone,
        cos_earth_cone, sin_earth_cone, max_rate_rad_s)
    if ok:
        th_b = stack_empty(3)
        mat3t_vec_k(dcm_sb, th_s, th_b)
        dq = stack_empty(4)
        prv_to_quat_k(th_b, dq)
        quat_mul_k(q_bi, dq, out)
        qn = math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
        sgn = 1.0 if out[0] >= 0.0 else -1.0
        for j in range(4):
            out[j] = sgn * out[j] / qn
    return finish_sample_k(clock, held, out, t_s, period_s, ok)


@njit(cache=True)
def star_tracker_sample_batch(p, s, rng_states, t_s, q_bi, omega_bi_b, r_i, sun_i, moon_i, out,
                          valid):
    """N star trackers: :func:`star_tracker_sample_k` of every row of p and s; out (N, 4)."""
    for n in range(q_bi.shape[0]):
        valid[n] = star_tracker_sample_k(p, s, n, q_bi[n], omega_bi_b[n], r_i[n], sun_i[n],
                                         moon_i[n], rng_states[n], t_s[n], out[n])


def star_tracker_sample(
    params: StarTrackerParams,
    state: SensorState,
    rng_states: NDArray[np.uint64],
    t_s: ArrayLike,
    q_bi: ArrayLike,
    omega_bi_b: ArrayLike,
    r_i: ArrayLike,
    sun_i: ArrayLike,
    moon_i: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Measured quaternions (N, 4) and valid flags (N,) of N star trackers at t_s [s].

    q_bi (N, 4) unit quaternions; omega_bi_b (N, 3) [rad/s]; r_i, sun_i, moon_i (N, 3) [m]
    (each also accepted as a single (4,)/(3,) row). r_i must be outside the Earth.
    """
    n = batch_size(params)
    check_state(state.clock, state.held, n, 4)
    check_rng(rng_states, n)
    q = check_input("q_bi", q_bi, n, (4,))
    if np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) > 1e-6:
        raise ValueError("q_bi must be unit quaternions")
    r = check_input("r_i", r_i, n, (3,))
    if np.any(np.linalg.norm(r, axis=1) <= R_EARTH_EQ_M):
        raise ValueError("r_i must lie outside the Earth (|r_i| > R_EARTH_EQ_M)")
    w = check_input("omega_bi_b", omega_bi_b, n, (3,))
    s = check_input("sun_i", sun_i, n, (3,))
    m = check_input("moon_i", moon_i, n, (3,))
    out = np.empty((n, 4))
    valid = np.empty(n, dtype=np.bool_)
    star_tracker_sample_batch(params, state, rng_states, check_time(t_s, n), q, w, r, s, m, out,
                          valid)
    return out, valid
