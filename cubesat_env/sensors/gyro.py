"""Rate gyro: Farrenkopf noise model (ARW + bias random walk) simulated exactly, plus scale
factor, misalignment, saturation and quantisation.

Continuous model (Farrenkopf 1978; seed 000 sec. 7, Murrell's form; Markley & Crassidis 2014,
ch. 4; Crassidis & Junkins 2012, ch. 7):

    omega_meas = omega_true + beta + eta_v,     beta_dot = eta_u,
    E{eta_v eta_v^T} = sigma_v^2 I delta(t),    E{eta_u eta_u^T} = sigma_u^2 I delta(t)

with sigma_v the angle random walk [rad/s^(1/2)] and sigma_u the rate random walk
[rad/s^(3/2)]. (Seed 000 prints the units swapped -- "sigma_v = sqrt(10)e-10 rad/s^(3/2),
sigma_u = sqrt(10)e-7 rad/s^(1/2)" -- and with them the two values: the classical example of
Crassidis & Junkins is sigma_v = sqrt(10)e-7 rad/s^(1/2), sigma_u = sqrt(10)e-10 rad/s^(3/2).
The units here follow from the model: eta_v is a rate density, eta_u a rate-derivative one.)

Exact discrete form over a sample interval dt (Crassidis & Junkins 2012, *Optimal Estimation of
Dynamic Systems*, 2nd ed., ch. 7, gyro simulation; Markley & Crassidis 2014, ch. 4): the output
is the *average* of the continuous measurement over the interval,

    beta_{k+1}  = beta_k + sigma_u sqrt(dt) N_u
    omega_{k+1} = omega_true + 0.5 (beta_{k+1} + beta_k)
                  + sqrt(sigma_v^2 / dt + sigma_u^2 dt / 12) N_v,

N_u, N_v independent standard normal 3-vectors. These are exact for the noise part, so the
Allan deviation of the output is sigma(tau)^2 = sigma_v^2 / tau + sigma_u^2 tau / 3 at every
tau = m dt. Approximation: omega_true is the true rate *at the sample instant*, not its
average over the interval (error ~ omega_dot dt / 2).

Then the deterministic errors and the electronics, in this order:

    w = (I + S)(I + [theta x]) omega_true + 0.5 (beta_{k+1} + beta_k) + ARW term
    w = clip(w, -max_rate_rad_s, max_rate_rad_s)              (saturation; inf = none)
    w = lsb_rad_s * round(w / lsb_rad_s)                       (mid-tread quantiser; 0 = none)

dt is the time since the previous sample (the sample period when the caller steps at the
sensor rate or a divisor of it; ``period_s`` for the first sample). The bias walks and six
normals are drawn at every sample instant, also when the gyro is disabled. Sample clock, hold
and invalid-sample rules: :mod:`cubesat_env.sensors._common`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..rng import normal_k
from ._common import (
    CLK_LAST,
    batch_size,
    check_config_fields,
    check_input,
    check_rng,
    check_state,
    check_time,
    finish_sample_k,
    hold_k,
    new_clock,
    reset_lanes,
    sample_due_k,
    scale_misalign_k,
    stack_params,
)

__all__ = [
    "GyroConfig",
    "GyroParams",
    "GyroState",
    "gyro_params",
    "gyro_state",
    "gyro_reset_lanes",
    "gyro_sample",
    "gyro_sample_k",
    "gyro_sample_batch",
]


@dataclass(frozen=True, eq=False)
class GyroConfig:
    """One three-axis rate gyro. Vectors are per axis; a scalar applies to all three.

    enabled                     sensor on
    period_s                    sample period [s], > 0
    sigma_v_rad_per_sqrt_s      angle random walk sigma_v [rad/s^(1/2)], >= 0
    sigma_u_rad_per_s_sqrt_s    rate (bias) random walk sigma_u [rad/s^(3/2)], >= 0
    bias_rad_s                  mean turn-on bias [rad/s]
    bias_std_rad_s              std of the turn-on bias drawn at reset [rad/s], >= 0
    scale_factor                scale-factor error S per axis [-], > -1 (0 = ideal)
    misalignment_rad            small-angle misalignment theta [rad], |theta_j| <= 0.1
    lsb_rad_s                   quantisation step [rad/s], >= 0 (0: no quantisation)
    max_rate_rad_s              saturation [rad/s], > 0 (inf: none)

    Defaults: a good MEMS gyro (ARW 1e-4 rad/s^0.5 = 0.34 deg/h^0.5, RRW 1e-6 rad/s^1.5,
    10 Hz, 16-bit over +-250 deg/s: LSB 1.33e-4 rad/s, saturation 4.36 rad/s).
    """

    enabled: bool = True
    period_s: float = 0.1
    sigma_v_rad_per_sqrt_s: ArrayLike = 1.0e-4
    sigma_u_rad_per_s_sqrt_s: ArrayLike = 1.0e-6
    bias_rad_s: ArrayLike = 0.0
    bias_std_rad_s: ArrayLike = 0.0
    scale_factor: ArrayLike = 0.0
    misalignment_rad: ArrayLike = 0.0
    lsb_rad_s: float = 2.0 * math.radians(250.0) / 65536.0
    max_rate_rad_s: float = math.radians(250.0)

    def __post_init__(self) -> None:
        check_config_fields(self, {
            "period_s": dict(shape=(), lo=0.0, lo_open=True, unit="s"),
            "sigma_v_rad_per_sqrt_s": dict(shape=(3,), lo=0.0, unit="rad/s^(1/2)"),
            "sigma_u_rad_per_s_sqrt_s": dict(shape=(3,), lo=0.0, unit="rad/s^(3/2)"),
            "bias_rad_s": dict(shape=(3,), unit="rad/s"),
            "bias_std_rad_s": dict(shape=(3,), lo=0.0, unit="rad/s"),
            "scale_factor": dict(shape=(3,), lo=-1.0, lo_open=True),
            "misalignment_rad": dict(shape=(3,), lo=-0.1, hi=0.1, unit="rad"),
            "lsb_rad_s": dict(shape=(), lo=0.0, unit="rad/s"),
            "max_rate_rad_s": dict(shape=(), lo=0.0, lo_open=True, allow_inf=True,
                                   unit="rad/s"),
        })


class GyroParams(NamedTuple):
    """Batched gyro parameters, batch axis first (see :class:`GyroConfig`)."""

    enabled: NDArray[np.bool_]  # (N,)
    period_s: NDArray[np.float64]  # (N,)
    sigma_v_rad_per_sqrt_s: NDArray[np.float64]  # (N, 3)
    sigma_u_rad_per_s_sqrt_s: NDArray[np.float64]  # (N, 3)
    bias_rad_s: NDArray[np.float64]  # (N, 3)
    bias_std_rad_s: NDArray[np.float64]  # (N, 3)
    scale_factor: NDArray[np.float64]  # (N, 3)
    misalignment_rad: NDArray[np.float64]  # (N, 3)
    lsb_rad_s: NDArray[np.float64]  # (N,)
    max_rate_rad_s: NDArray[np.float64]  # (N,)


class GyroState(NamedTuple):
    """Per-lane gyro state: clock (N, 3), held output (N, 3), present bias beta (N, 3)."""

    clock: NDArray[np.float64]
    held: NDArray[np.float64]
    bias_rad_s: NDArray[np.float64]


def gyro_params(configs: GyroConfig | list[GyroConfig], n: int | None = None) -> GyroParams:
    """Stack one config (repeated n times) or a list of configs into batched parameters."""
    return stack_params(GyroParams, configs, n, GyroConfig)


@njit(cache=True)
def _draw_turn_on_bias_batch(bias_mean, bias_std, rng_states, out):
    for n in range(out.shape[0]):
        for j in range(3):
            out[n, j] = bias_mean[n, j] + bias_std[n, j] * normal_k(rng_states[n])


def gyro_state(params: GyroParams, rng_states: NDArray[np.uint64],
               first_sample_t_s: ArrayLike = 0.0) -> GyroState:
    """Fresh gyro state; the turn-on bias N(bias_rad_s, bias_std_rad_s^2) is drawn per axis
    from each lane's stream (three normals, advancing rng_states)."""
    n = batch_size(params)
    check_rng(rng_states, n)
    bias = np.empty((n, 3))
    _draw_turn_on_bias_batch(params.bias_rad_s, params.bias_std_rad_s, rng_states, bias)
    return GyroState(new_clock(n, first_sample_t_s), np.zeros((n, 3)), bias)


def gyro_reset_lanes(params: GyroParams, state: GyroState, rng_states: NDArray[np.uint64],
                     lanes: ArrayLike, first_sample_t_s: ArrayLike = 0.0) -> None:
    """Reset the given lanes in place (clock, held output, a fresh turn-on bias drawn from
    those lanes' streams), e.g. on a vector environment's auto-reset. rng_states (N, 4) may be
    a strided view (one stream of a (N, S, 4) array): the lanes' rows are copied out, advanced
    and written back."""
    n = batch_size(params)
    check_rng(rng_states, n, contiguous=False)
    idx = reset_lanes(state, lanes, first_sample_t_s)
    bias = np.empty((idx.size, 3))
    sub = np.ascontiguousarray(rng_states[idx])
    _draw_turn_on_bias_batch(np.ascontiguousarray(params.bias_rad_s[idx]),
                         np.ascontiguousarray(params.bias_std_rad_s[idx]), sub, bias)
    rng_states[idx] = sub
    state.bias_rad_s[idx] = bias


@njit(cache=True, inline="always")
def gyro_sample_k(p, s, i, omega_bi_b, rng_state, t_s, out):
    """Gyro i of the batch (p: GyroParams, s: GyroState, row i) at time t_s: measured rate
    [rad/s] (3,) into out; returns valid. omega_bi_b (3,) true body rate [rad/s]; the walking
    bias s.bias_rad_s[i] is updated in place at each sample."""
    return _gyro_sample_k(omega_bi_b, p.enabled[i], p.period_s[i], p.sigma_v_rad_per_sqrt_s[i],
                          p.sigma_u_rad_per_s_sqrt_s[i], p.scale_factor[i],
                          p.misalignment_rad[i], p.lsb_rad_s[i], p.max_rate_rad_s[i],
                          s.clock[i], s.held[i], s.bias_rad_s[i], rng_state, t_s, out)


@njit(cache=True)
def _gyro_sample_k(omega_bi_b, enabled, period_s, sigma_v, sigma_u, scale_factor,
                   misalignment_rad, lsb_rad_s, max_rate_rad_s, clock, held, bias_rad_s,
                   rng_state, t_s, out):
    """:func:`gyro_sample_k` on one gyro's fields: sigma_v, sigma_u (3,) [rad/s^0.5],
    [rad/s^1.5]; bias_rad_s (3,) the walking bias state."""
    if not sample_due_k(clock, t_s, period_s):
        return hold_k(clock, held, out)
    last = clock[CLK_LAST]
    dt = period_s if math.isnan(last) else t_s - last
    if dt <= 0.0:
        dt = period_s
    sqdt = math.sqrt(dt)
    scale_misalign_k(scale_factor, misalignment_rad, omega_bi_b, out)
    for j in range(3):
        b_old = bias_rad_s[j]
        b_new = b_old + sigma_u[j] * sqdt * normal_k(rng_state)
        bias_rad_s[j] = b_new
        arw = math.sqrt(sigma_v[j] * sigma_v[j] / dt + sigma_u[j] * sigma_u[j] * dt / 12.0)
        w = out[j] + 0.5 * (b_old + b_new) + arw * normal_k(rng_state)
        if w > max_rate_rad_s:
            w = max_rate_rad_s
        elif w < -max_rate_rad_s:
            w = -max_rate_rad_s
        if lsb_rad_s > 0.0:
            w = lsb_rad_s * math.floor(w / lsb_rad_s + 0.5)
        out[j] = w
    return finish_sample_k(clock, held, out, t_s, period_s, enabled)


@njit(cache=True)
def gyro_sample_batch(p, s, rng_states, t_s, omega_bi_b, out, valid):
    """N gyros: :func:`gyro_sample_k` of every row of p (GyroParams) and s (GyroState);
    rng_states (N, 4), t_s (N,), omega_bi_b (N, 3); out (N, 3), valid (N,) written."""
    for n in range(omega_bi_b.shape[0]):
        valid[n] = gyro_sample_k(p, s, n, omega_bi_b[n], rng_states[n], t_s[n], out[n])


def gyro_sample(
    params: GyroParams,
    state: GyroState,
    rng_states: NDArray[np.uint64],
    t_s: ArrayLike,
    omega_bi_b: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Measured rates (N, 3) [rad/s] and valid flags (N,) of N gyros at t_s [s].

    omega_bi_b (N, 3) or (3,) true body rates [rad/s]; state and rng_states advance in place.
    """
    n = batch_size(params)
    check_state(state.clock, state.held, n, 3)
    check_state(state.clock, state.bias_rad_s, n, 3)
    check_rng(rng_states, n)
    w = check_input("omega_bi_b", omega_bi_b, n, (3,))
    out = np.empty((n, 3))
    valid = np.empty(n, dtype=np.bool_)
    gyro_sample_batch(params, state, rng_states, check_time(t_s, n), w, out, valid)
    return out, valid
