"""Horizon (Earth) sensor, Moon sensor and GPS receiver.

Direction sensors (horizon, Moon; Wertz 1978, ch. 6; Montalvo sec. 9.1, 9.3): the true unit
vector u_b in body axes (nadir -r_i/|r_i|, or the spacecraft-to-Moon direction
(moon_i - r_i)/|moon_i - r_i|, rotated by dcm_bi) is turned by a random small angle,

    u_meas = cos|d| u + sin|d| d/|d|,   d = sigma (N_1 e_1 + N_2 e_2),

e_1, e_2 an orthonormal tangent basis (:func:`cubesat_env.sensors._common.perturb_direction_k`):
each tangent-plane angle component has std ``noise_std_rad``. A sample is valid when the true
direction is within ``fov_half_angle_rad`` of the sensor boresight (sensor +z, from
``dcm_sb``); the Moon sensor also needs the Moon not hidden by the Earth (its direction more
than asin(R_E/|r|) from nadir). The Moon's phase (a sensor needs a lit Moon) and the horizon
sensor's dependence on the atmosphere's infrared radiance are ignored. Two normals per sample.

GPS: ECI position and velocity with white Gaussian noise per axis,

    r_meas = r_i + sigma_r N,   v_meas = v_i + sigma_v N,   output [r_meas, v_meas] (6,),

six normals per sample (receiver clock errors, latency and outages not modelled).

Sample clock, hold and invalid-sample rules: :mod:`cubesat_env.sensors._common`.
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
from ..rotations import quat_rotate_k
from ._common import (
    SensorState,
    angle_between_k,
    batch_size,
    check_config_fields,
    check_input,
    check_rng,
    check_state,
    check_time,
    finish_sample_k,
    hold_k,
    new_state,
    norm3_k,
    perturb_direction_k,
    sample_due_k,
    stack_params,
)

__all__ = [
    "DirectionSensorConfig",
    "DirectionSensorParams",
    "direction_sensor_params",
    "direction_sensor_state",
    "horizon_sample",
    "horizon_sample_k",
    "horizon_sample_batch",
    "moon_sensor_sample",
    "moon_sensor_sample_k",
    "moon_sensor_sample_batch",
    "GpsConfig",
    "GpsParams",
    "gps_params",
    "gps_state",
    "gps_sample",
    "gps_sample_k",
    "gps_sample_batch",
]


@dataclass(frozen=True, eq=False)
class DirectionSensorConfig:
    """A horizon (nadir) sensor or a Moon sensor (boresight = sensor +z).

    enabled              sensor on
    period_s             sample period [s], > 0
    dcm_sb               (3, 3) body -> sensor rotation
    fov_half_angle_rad   field-of-view half-angle [rad], in (0, pi]
    noise_std_rad        angular noise std per tangent axis [rad], >= 0

    Defaults: an Earth sensor of CubeSat class, 1 Hz, 60 deg half-angle, 0.25 deg (1 sigma).
    """

    enabled: bool = True
    period_s: float = 1.0
    dcm_sb: ArrayLike = field(default_factory=lambda: np.eye(3))
    fov_half_angle_rad: float = math.radians(60.0)
    noise_std_rad: float = math.radians(0.25)

    def __post_init__(self) -> None:
        check_config_fields(self, {
            "period_s": dict(shape=(), lo=0.0, lo_open=True, unit="s"),
            "dcm_sb": dict(kind="dcm"),
            "fov_half_angle_rad": dict(shape=(), lo=0.0, hi=math.pi, lo_open=True, unit="rad"),
            "noise_std_rad": dict(shape=(), lo=0.0, hi=0.5, unit="rad"),
        })


class DirectionSensorParams(NamedTuple):
    """Batched direction-sensor parameters, batch axis first."""

    enabled: NDArray[np.bool_]  # (N,)
    period_s: NDArray[np.float64]  # (N,)
    dcm_sb: NDArray[np.float64]  # (N, 3, 3)
    fov_half_angle_rad: NDArray[np.float64]  # (N,)
    noise_std_rad: NDArray[np.float64]  # (N,)


def direction_sensor_params(configs: DirectionSensorConfig | list[DirectionSensorConfig],
                            n: int | None = None) -> DirectionSensorParams:
    """Stack one config (repeated n times) or a list of configs into batched parameters."""
    return stack_params(DirectionSensorParams, configs, n, DirectionSensorConfig)


def direction_sensor_state(n: int, first_sample_t_s: ArrayLike = 0.0) -> SensorState:
    """Fresh state of n horizon or Moon sensors (held output (n, 3))."""
    return new_state(n, 3, first_sample_t_s)


@njit(cache=True)
def _direction_sample_k(dir_i, visible, q_bi, enabled, period_s, dcm_sb, fov_half_angle_rad,
                        noise_std_rad, clock, held, rng_state, t_s, out):
    """Shared body of the horizon and Moon sensors: dir_i (3,) any-length true direction."""
    u = stack_empty(3)
    quat_rotate_k(q_bi, dir_i, u)
    un = norm3_k(u)
    for j in range(3):
        u[j] /= un
    perturb_direction_k(u, noise_std_rad, rng_state, out)
    bore_b = stack_empty(3)
    for j in range(3):
        bore_b[j] = dcm_sb[2, j]  # dcm_sb^T e_z
    ok = enabled and visible and angle_between_k(bore_b, u) <= fov_half_angle_rad
    return finish_sample_k(clock, held, out, t_s, period_s, ok)


@njit(cache=True, inline="always")
def horizon_sample_k(p, s, i, q_bi, r_i, rng_state, t_s, out):
    """Horizon sensor i of the batch (p: DirectionSensorParams, s: SensorState, row i) at
    t_s: measured nadir unit vector (3,) in body axes; returns valid. q_bi (4,) true
    attitude; r_i (3,) ECI position [m]."""
    return _horizon_sample_k(q_bi, r_i, p.enabled[i], p.period_s[i], p.dcm_sb[i],
                             p.fov_half_angle_rad[i], p.noise_std_rad[i], s.clock[i], s.held[i],
                             rng_state, t_s, out)


@njit(cache=True)
def _horizon_sample_k(q_bi, r_i, enabled, period_s, dcm_sb, fov_half_angle_rad, noise_std_rad,
                      clock, held, rng_state, t_s, out):
    """:func:`horizon_sample_k` on one sensor's fields."""
    if not sample_due_k(clock, t_s, period_s):
        return hold_k(clock, held, out)
    d = stack_empty(3)
    for j in range(3):
        d[j] = -r_i[j]
    return _direction_sample_k(d, True, q_bi, enabled, period_s, dcm_sb, fov_half_angle_rad,
                               noise_std_rad, clock, held, rng_state, t_s, out)


@njit(cache=True, inline="always")
def moon_sensor_sample_k(p, s, i, q_bi, r_i, moon_i, rng_state, t_s, out):
    """Moon sensor i of the batch (p: DirectionSensorParams, s: SensorState, row i) at t_s:
    measured spacecraft-to-Moon unit vector (3,) in body axes; moon_i (3,) geocentric Moon
    position [m]; invalid when the Earth hides the Moon."""
    return _moon_sensor_sample_k(q_bi, r_i, moon_i, p.enabled[i], p.period_s[i], p.dcm_sb[i],
                                 p.fov_half_angle_rad[i], p.noise_std_rad[i], s.clock[i],
                                 s.held[i], rng_state, t_s, out)


@njit(cache=True)
def _moon_sensor_sample_k(q_bi, r_i, moon_i, enabled, period_s, dcm_sb, fov_half_angle_rad,
                          noise_std_rad, clock, held, rng_state, t_s, out):
    """:func:`moon_sensor_sample_k` on one sensor's fields."""
    if not sample_due_k(clock, t_s, period_s):
        return hold_k(clock, held, out)
    d = stack_empty(3)
    nadir = stack_empty(3)
    for j in range(3):
        d[j] = moon_i[j] - r_i[j]
        nadir[j] = -r_i[j]
    rho = math.asin(min(1.0, R_EARTH_EQ_M / norm3_k(r_i)))
    visible = angle_between_k(d, nadir) > rho
    return _direction_sample_k(d, visible, q_bi, enabled, period_s, dcm_sb,
                               fov_half_angle_rad, noise_std_rad, clock, held, rng_state, t_s,
                               out)


@njit(cache=True)
def horizon_sample_batch(p, s, rng_states, t_s, q_bi, r_i, out, valid):
    """N horizon sensors: :func:`horizon_sample_k` of every row; out (N, 3)."""
    for n in range(q_bi.shape[0]):
        valid[n] = horizon_sample_k(p, s, n, q_bi[n], r_i[n], rng_states[n], t_s[n], out[n])


@njit(cache=True)
def moon_sensor_sample_batch(p, s, rng_states, t_s, q_bi, r_i, moon_i, out, valid):
    """N Moon sensors: :func:`moon_sensor_sample_k` of every row; out (N, 3)."""
    for n in range(q_bi.shape[0]):
        valid[n] = moon_sensor_sample_k(p, s, n, q_bi[n], r_i[n], moon_i[n], rng_states[n],
                                        t_s[n], out[n])


def _prep_direction(params, state, rng_states, q_bi, r_i):
    n = batch_size(params)
    check_state(state.clock, state.held, n, 3)
    check_rng(rng_states, n)
    q = check_input("q_bi", q_bi, n, (4,))
    if np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) > 1e-6:
        raise ValueError("q_bi must be unit quaternions")
    r = check_input("r_i", r_i, n, (3,))
    if np.any(np.linalg.norm(r, axis=1) <= R_EARTH_EQ_M):
        raise ValueError("r_i must lie outside the Earth (|r_i| > R_EARTH_EQ_M)")
    return n, q, r


def horizon_sample(
    params: DirectionSensorParams,
    state: SensorState,
    rng_states: NDArray[np.uint64],
    t_s: ArrayLike,
    q_bi: ArrayLike,
    r_i: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Nadir unit vectors (N, 3) in body axes and valid flags (N,) of N horizon sensors."""
    n, q, r = _prep_direction(params, state, rng_states, q_bi, r_i)
    out = np.empty((n, 3))
    valid = np.empty(n, dtype=np.bool_)
    horizon_sample_batch(params, state, rng_states, check_time(t_s, n), q, r, out, valid)
    return out, valid


def moon_sensor_sample(
    params: DirectionSensorParams,
    state: SensorState,
    rng_states: NDArray[np.uint64],
    t_s: ArrayLike,
    q_bi: ArrayLike,
    r_i: ArrayLike,
    moon_i: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Moon unit vectors (N, 3) in body axes and valid flags (N,) of N Moon sensors."""
    n, q, r = _prep_direction(params, state, rng_states, q_bi, r_i)
    m = check_input("moon_i", moon_i, n, (3,))
    out = np.empty((n, 3))
    valid = np.empty(n, dtype=np.bool_)
    moon_sensor_sample_batch(params, state, rng_states, check_time(t_s, n), q, r, m, out, valid)
    return out, valid


# ------------------------------------------------------------------------------------------
# GPS
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GpsConfig:
    """A GPS receiver giving ECI position and velocity.

    enabled              receiver on
    period_s             fix period [s], > 0
    pos_noise_std_m      (3,) position noise std per ECI axis [m], >= 0
    vel_noise_std_m_s    (3,) velocity noise std per ECI axis [m/s], >= 0

    Defaults: a CubeSat receiver, 1 Hz, 10 m and 0.1 m/s per axis (1 sigma).
    """

    enabled: bool = True
    period_s: float = 1.0
    pos_noise_std_m: ArrayLike = 10.0
    vel_noise_std_m_s: ArrayLike = 0.1

    def __post_init__(self) -> None:
        check_config_fields(self, {
            "period_s": dict(shape=(), lo=0.0, lo_open=True, unit="s"),
            "pos_noise_std_m": dict(shape=(3,), lo=0.0, unit="m"),
            "vel_noise_std_m_s": dict(shape=(3,), lo=0.0, unit="m/s"),
        })


class GpsParams(NamedTuple):
    """Batched GPS parameters, batch axis first."""

    enabled: NDArray[np.bool_]  # (N,)
    period_s: NDArray[np.float64]  # (N,)
    pos_noise_std_m: NDArray[np.float64]  # (N, 3)
    vel_noise_std_m_s: NDArray[np.float64]  # (N, 3)


def gps_params(configs: GpsConfig | list[GpsConfig], n: int | None = None) -> GpsParams:
    """Stack one config (repeated n times) or a list of configs into batched parameters."""
    return stack_params(GpsParams, configs, n, GpsConfig)


def gps_state(n: int, first_sample_t_s: ArrayLike = 0.0) -> SensorState:
    """Fresh state of n GPS receivers (held output (n, 6))."""
    return new_state(n, 6, first_sample_t_s)


@njit(cache=True, inline="always")
def gps_sample_k(p, s, i, r_i, v_i, rng_state, t_s, out):
    """GPS receiver i of the batch (p: GpsParams, s: SensorState, row i) at t_s: out (6,) =
    [r_i [m], v_i [m/s]] with noise; returns valid."""
    return _gps_sample_k(r_i, v_i, p.enabled[i], p.period_s[i], p.pos_noise_std_m[i],
                         p.vel_noise_std_m_s[i], s.clock[i], s.held[i], rng_state, t_s, out)


@njit(cache=True)
def _gps_sample_k(r_i, v_i, enabled, period_s, pos_noise_std_m, vel_noise_std_m_s, clock,
                  held, rng_state, t_s, out):
    """:func:`gps_sample_k` on one receiver's fields."""
    if not sample_due_k(clock, t_s, period_s):
        return hold_k(clock, held, out)
    for j in range(3):
        out[j] = r_i[j] + pos_noise_std_m[j] * normal_k(rng_state)
    for j in range(3):
        out[3 + j] = v_i[j] + vel_noise_std_m_s[j] * normal_k(rng_state)
    return finish_sample_k(clock, held, out, t_s, period_s, enabled)


@njit(cache=True)
def gps_sample_batch(p, s, rng_states, t_s, r_i, v_i, out, valid):
    """N GPS receivers: :func:`gps_sample_k` of every row; out (N, 6)."""
    for n in range(r_i.shape[0]):
        valid[n] = gps_sample_k(p, s, n, r_i[n], v_i[n], rng_states[n], t_s[n], out[n])


def gps_sample(
    params: GpsParams,
    state: SensorState,
    rng_states: NDArray[np.uint64],
    t_s: ArrayLike,
    r_i: ArrayLike,
    v_i: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Fixes (N, 6) = [r_i, v_i] and valid flags (N,) of N GPS receivers at t_s [s]."""
    n = batch_size(params)
    check_state(state.clock, state.held, n, 6)
    check_rng(rng_states, n)
    r = check_input("r_i", r_i, n, (3,))
    v = check_input("v_i", v_i, n, (3,))
    out = np.empty((n, 6))
    valid = np.empty(n, dtype=np.bool_)
    gps_sample_batch(params, state, rng_states, check_time(t_s, n), r, v, out, valid)
    return out, valid
