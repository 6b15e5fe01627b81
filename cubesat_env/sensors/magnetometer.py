"""Three-axis magnetometer with scale factor, misalignment, bias, noise and magnetorquer coupling.

Model (body axes; the sensor axes are the body axes up to the small misalignment):

    m = (I + S) M (B_b + B_mtq) + b + eta,    eta ~ N(0, diag(noise_std_t^2))
    S = diag(scale_factor),  M = I + [theta x]  (theta = misalignment_rad, first order),
    B_mtq = C dipole_b_am2   (C = coupling_t_per_am2, the field the spacecraft's own
                              magnetorquers make at the sensor per unit dipole) [T]

(Markley & Crassidis 2014, ch. 4, magnetometer model with calibration errors; Montalvo
sec. 9.1 for the magnetorquer interference.) The bias b is constant. Sample clock, hold and
invalid-sample rules: :mod:`cubesat_env.sensors._common`. Three normals per sample.

Duty cycling (seed 001 sec. 9.1: measure only while the torquers are off): the control period
``period_s`` is split into an actuation window followed by a measurement window of length
``measure_fraction * period_s``. An environment asks :func:`mtm_duty_phase` every step; while
it returns True it commands zero dipole to the magnetorquers (so ``dipole_b_am2`` = the coils'
decaying dipole, zero once it has decayed) and uses the magnetometer reading; while it returns
False it actuates and ignores (or does not sample) the magnetometer. With a coil time constant
tau, start the window several tau after switch-off or the coupling will still show.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .._stack import stack_empty
from ..rng import normal_k
from ._common import (
    SensorState,
    batch_size,
    check_array,
    check_config_fields,
    check_input,
    check_rng,
    check_state,
    check_time,
    finish_sample_k,
    hold_k,
    mat3_vec_k,
    new_state,
    sample_due_k,
    scale_misalign_k,
    stack_params,
)

__all__ = [
    "MagnetometerConfig",
    "MagnetometerParams",
    "magnetometer_params",
    "magnetometer_state",
    "magnetometer_sample",
    "magnetometer_sample_k",
    "magnetometer_sample_batch",
    "mtm_duty_phase",
    "mtm_duty_phase_k",
]


@dataclass(frozen=True, eq=False)
class MagnetometerConfig:
    """One magnetometer. Vectors are per body axis; a scalar applies to all three.

    enabled             sensor on (False: every sample invalid)
    period_s            sample period [s], > 0
    noise_std_t         white-noise std per axis [T], >= 0
    bias_t              constant bias per axis [T]
    scale_factor        scale-factor error S per axis [-], > -1 (0 = ideal)
    misalignment_rad    small-angle misalignment vector theta [rad], |theta_j| <= 0.1
    coupling_t_per_am2  (3, 3) field at the sensor per unit magnetorquer dipole [T/(A m^2)]
    """

    enabled: bool = True
    period_s: float = 0.1
    noise_std_t: ArrayLike = 1.0e-7
    bias_t: ArrayLike = 0.0
    scale_factor: ArrayLike = 0.0
    misalignment_rad: ArrayLike = 0.0
    coupling_t_per_am2: ArrayLike = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self) -> None:
        check_config_fields(self, {
            "period_s": dict(shape=(), lo=0.0, lo_open=True, unit="s"),
            "noise_std_t": dict(shape=(3,), lo=0.0, unit="T"),
            "bias_t": dict(shape=(3,), unit="T"),
            "scale_factor": dict(shape=(3,), lo=-1.0, lo_open=True),
            "misalignment_rad": dict(shape=(3,), lo=-0.1, hi=0.1, unit="rad"),
            "coupling_t_per_am2": dict(shape=(3, 3), unit="T/(A m^2)"),
        })


class MagnetometerParams(NamedTuple):
    """Batched magnetometer parameters, batch axis first (see :class:`MagnetometerConfig`)."""

    enabled: NDArray[np.bool_]  # (N,)
    period_s: NDArray[np.float64]  # (N,)
    noise_std_t: NDArray[np.float64]  # (N, 3)
    bias_t: NDArray[np.float64]  # (N, 3)
    scale_factor: NDArray[np.float64]  # (N, 3)
    misalignment_rad: NDArray[np.float64]  # (N, 3)
    coupling_t_per_am2: NDArray[np.float64]  # (N, 3, 3)


def magnetometer_params(
    configs: MagnetometerConfig | list[MagnetometerConfig], n: int | None = None
) -> MagnetometerParams:
    """Stack one config (repeated n times) or a list of configs into batched parameters."""
    return stack_params(MagnetometerParams, configs, n, MagnetometerConfig)


def magnetometer_state(n: int, first_sample_t_s: ArrayLike = 0.0) -> SensorState:
    """Fresh state of n magnetometers (held output (n, 3)); first sample at first_sample_t_s."""
    return new_state(n, 3, first_sample_t_s)


@njit(cache=True, inline="always")
def magnetometer_sample_k(p, s, i, mag_b_t, dipole_b_am2, rng_state, t_s, out):
    """Magnetometer i of the batch (p: MagnetometerParams, s: SensorState, row i) at time
    t_s; writes the reading [T] (3,) into out, returns valid. mag_b_t (3,) geomagnetic field
    in body axes [T]; dipole_b_am2 (3,) the magnetorquers' present dipole [A m^2] (zeros when
    off). Holds between samples (module docstring)."""
    return _magnetometer_sample_k(mag_b_t, dipole_b_am2, p.enabled[i], p.period_s[i],
                                  p.noise_std_t[i], p.bias_t[i], p.scale_factor[i],
                                  p.misalignment_rad[i], p.coupling_t_per_am2[i], s.clock[i],
                                  s.held[i], rng_state, t_s, out)


@njit(cache=True)
def _magnetometer_sample_k(mag_b_t, dipole_b_am2, enabled, period_s, noise_std_t, bias_t,
                           scale_factor, misalignment_rad, coupling_t_per_am2, clock, held,
                           rng_state, t_s, out):
    """:func:`magnetometer_sample_k` on one magnetometer's fields."""
    if not sample_due_k(clock, t_s, period_s):
        return hold_k(clock, held, out)
    b_mtq = stack_empty(3)
    mat3_vec_k(coupling_t_per_am2, dipole_b_am2, b_mtq)
    total = stack_empty(3)
    for j in range(3):
        total[j] = mag_b_t[j] + b_mtq[j]
    scale_misalign_k(scale_factor, misalignment_rad, total, out)
    for j in range(3):
        out[j] += bias_t[j] + noise_std_t[j] * normal_k(rng_state)
    return finish_sample_k(clock, held, out, t_s, period_s, enabled)


@njit(cache=True)
def magnetometer_sample_batch(p, s, rng_states, t_s, mag_b_t, dipole_b_am2, out, valid):
    """N magnetometers: :func:`magnetometer_sample_k` of every row of p and s; t_s (N,),
    mag_b_t, dipole_b_am2 (N, 3); out (N, 3), valid (N,) bool written."""
    for n in range(mag_b_t.shape[0]):
        valid[n] = magnetometer_sample_k(p, s, n, mag_b_t[n], dipole_b_am2[n], rng_states[n],
                                         t_s[n], out[n])


def magnetometer_sample(
    params: MagnetometerParams,
    state: SensorState,
    rng_states: NDArray[np.uint64],
    t_s: ArrayLike,
    mag_b_t: ArrayLike,
    dipole_b_am2: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Readings (N, 3) [T] and valid flags (N,) of N magnetometers at t_s (scalar or (N,)) [s].

    mag_b_t (N, 3) or (3,) [T]; dipole_b_am2 likewise [A m^2] (None: torquers off). ``state``
    and ``rng_states`` (N, 4) are advanced in place.
    """
    n = batch_size(params)
    check_state(state.clock, state.held, n, 3)
    check_rng(rng_states, n)
    mag = check_input("mag_b_t", mag_b_t, n, (3,))
    dip = np.zeros((n, 3)) if dipole_b_am2 is None else check_input(
        "dipole_b_am2", dipole_b_am2, n, (3,))
    out = np.empty((n, 3))
    valid = np.empty(n, dtype=np.bool_)
    magnetometer_sample_batch(params, state, rng_states, check_time(t_s, n), mag, dip, out, valid)
    return out, valid


@njit(cache=True)
def mtm_duty_phase_k(t_s, period_s, measure_fraction):
    """True inside the measurement window (torquers off) of the actuate-then-measure cycle.

    The cycle starting at k period_s actuates for (1 - measure_fraction) period_s, then
    measures until (k + 1) period_s: True when frac(t_s / period_s) >= 1 - measure_fraction.
    """
    phase = t_s / period_s - math.floor(t_s / period_s)
    return phase >= 1.0 - measure_fraction


def mtm_duty_phase(t_s: ArrayLike, period_s: float, measure_fraction: float) -> NDArray[np.bool_]:
    """Measurement-window flag(s) of :func:`mtm_duty_phase_k`, broadcast over t_s [s].

    period_s > 0 is the duty-cycle period [s]; measure_fraction in [0, 1] (0: never measure,
    1: always, i.e. no duty cycling).
    """
    p = float(check_array("mtm_duty_phase", "period_s", period_s, (), lo=0.0, lo_open=True))
    f = float(check_array("mtm_duty_phase", "measure_fraction", measure_fraction, (),
                          lo=0.0, hi=1.0))
    t = np.asarray(t_s, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise ValueError("t_s must be finite")
    flat = np.ascontiguousarray(t.reshape(-1))
    out = np.empty(flat.shape[0], dtype=np.bool_)
    _mtm_duty_phase_batch(flat, p, f, out)
    return out.reshape(t.shape)[()]


@njit(cache=True)
def _mtm_duty_phase_batch(t_s, period_s, measure_fraction, out):
    for n in range(t_s.shape[0]):
        out[n] = mtm_duty_phase_k(t_s[n], period_s, measure_fraction)
