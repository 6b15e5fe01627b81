"""Sun sensors: coarse cosine (photodiode) sensors on a set of faces, and a fine two-axis sensor.

Inputs: ``sun_b`` (3,), the direction from the spacecraft to the Sun in body axes (any
length; only the direction is used, a zero vector means no Sun) and the illuminated fraction
``nu`` in [0, 1] of :func:`cubesat_env.eclipse.shadow_fraction_k`. Earth albedo (reflected
sunlight, up to ~30 % of the direct signal on an Earth-facing coarse sensor in LEO) is ignored:
every sensor sees the Sun only.

Coarse sensors (Wertz 1978, ch. 6; Markley & Crassidis 2014, ch. 4): K photodiodes with
outward unit normals n_k (body axes), each a normalised current (1 = full Sun at normal
incidence)

    I_k = nu (1 + scale_factor_k) max(0, n_k . s_hat) [n_k . s_hat >= cos(fov_k)] + noise_k,

white Gaussian noise of std ``noise_std`` (the readout noise, present in sunlight and shadow
alike; not clipped). A sample is invalid (all zeros) when nu = 0 or nu < min_sun_fraction.
:func:`coarse_sun_vector` rebuilds s_hat by least squares over the lit sensors
(I_k > threshold): s = (sum n n^T)^-1 sum I_k n_k, normalised. It needs the lit normals to span
three dimensions (the smallest eigenvalue of sum n n^T above ``min_eigenvalue``), i.e. at least
three non-coplanar lit sensors; on a six-face cube that means the Sun off every face plane by
more than the threshold. With fewer the direction is not observable from the lit set alone
and the result is flagged invalid. (Opposite face pairs with a 90 deg field of view also give
s = I_+ - I_- per axis; that trick is specific to the cube and not used here.)

Fine sensor (a digital two-axis sensor, boresight = sensor +z, sensor frame from ``dcm_sb``):
with s_s = dcm_sb s_hat,

    alpha = atan2(s_x, s_z) + bias_0 + noise_0,    beta = atan2(s_y, s_z) + bias_1 + noise_1,

valid when the Sun lies inside the cone of half-angle ``fov_half_angle_rad`` (< pi/2) about
+z and nu >= min_sun_fraction (default 0.5: a partly eclipsed disc shifts the centroid).
Output (5,): [alpha, beta, u_b], u_b = dcm_sb^T normalise([tan alpha, tan beta, 1]) the unit
Sun vector in body axes rebuilt from the noisy angles.

Sample clock, hold and invalid-sample rules: :mod:`cubesat_env.sensors._common`. Draws: K
normals per coarse sample, 2 per fine sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .._stack import stack_empty, stack_zeros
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
    dot3_k,
    finish_sample_k,
    hold_k,
    mat3_vec_k,
    mat3t_vec_k,
    new_state,
    norm3_k,
    sample_due_k,
    stack_params,
)

__all__ = [
    "FACE_NORMALS_B",
    "CoarseSunConfig",
    "CoarseSunParams",
    "coarse_sun_params",
    "coarse_sun_state",
    "coarse_sun_sample",
    "coarse_sun_sample_k",
    "coarse_sun_sample_batch",
    "coarse_sun_vector",
    "coarse_sun_vector_k",
    "FineSunConfig",
    "FineSunParams",
    "fine_sun_params",
    "fine_sun_state",
    "fine_sun_sample",
    "fine_sun_sample_k",
    "fine_sun_sample_batch",
    "FINE_SUN_SIZE",
]

#: Outward normals of the six faces of a box: +x, -x, +y, -y, +z, -z.
FACE_NORMALS_B = np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
#: Width of the fine sun sensor output [alpha, beta, u_b(3)].
FINE_SUN_SIZE = 5


# ------------------------------------------------------------------------------------------
# coarse sensors
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CoarseSunConfig:
    """K coarse cosine sun sensors (one per normal). Per-sensor arrays (K,); scalars broadcast.

    enabled              sensors on
    period_s             sample period [s], > 0
    normals_b            (K, 3) outward unit normals in body axes (default: the six faces)
    fov_half_angle_rad   field-of-view half-angle per sensor [rad], in (0, pi]
    scale_factor         scale-factor error per sensor [-], > -1
    noise_std            readout noise std per sensor [-, fraction of full-Sun normal signal]
    min_sun_fraction     samples with nu < this (or nu = 0) are invalid [-], in [0, 1]
    """

    enabled: bool = True
    period_s: float = 0.1
    normals_b: ArrayLike = field(default_factory=lambda: FACE_NORMALS_B.copy())
    fov_half_angle_rad: ArrayLike = 0.5 * math.pi
    scale_factor: ArrayLike = 0.0
    noise_std: ArrayLike = 0.01
    min_sun_fraction: float = 0.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        nrm = np.asarray(self.normals_b, dtype=np.float64)
        if nrm.ndim != 2 or nrm.shape[1] != 3 or nrm.shape[0] < 1:
            raise ValueError(f"{owner}.normals_b must have shape (K, 3) with K >= 1, "
                             f"got {nrm.shape}")
        k = nrm.shape[0]
        check_config_fields(self, {
            "period_s": dict(shape=(), lo=0.0, lo_open=True, unit="s"),
            "normals_b": dict(shape=(k, 3)),
            "fov_half_angle_rad": dict(shape=(k,), lo=0.0, hi=math.pi, lo_open=True,
                                       unit="rad"),
            "scale_factor": dict(shape=(k,), lo=-1.0, lo_open=True),
            "noise_std": dict(shape=(k,), lo=0.0),
            "min_sun_fraction": dict(shape=(), lo=0.0, hi=1.0),
        })
        if np.max(np.abs(np.linalg.norm(self.normals_b, axis=1) - 1.0)) > 1e-9:
            raise ValueError(f"{owner}.normals_b must be unit vectors")


class CoarseSunParams(NamedTuple):
    """Batched coarse-sensor parameters (batch axis first; K equal across the batch)."""

    enabled: NDArray[np.bool_]  # (N,)
    period_s: NDArray[np.float64]  # (N,)
    normals_b: NDArray[np.float64]  # (N, K, 3)
    fov_half_angle_rad: NDArray[np.float64]  # (N, K)
    scale_factor: NDArray[np.float64]  # (N, K)
    noise_std: NDArray[np.float64]  # (N, K)
    min_sun_fraction: NDArray[np.float64]  # (N,)


def coarse_sun_params(configs: CoarseSunConfig | list[CoarseSunConfig],
                      n: int | None = None) -> CoarseSunParams:
    """Stack one config (repeated n times) or a list of configs (same K) into batched params."""
    return stack_params(CoarseSunParams, configs, n, CoarseSunConfig)


def coarse_sun_state(n: int, k: int = 6, first_sample_t_s: ArrayLike = 0.0) -> SensorState:
    """Fresh state of n sets of k coarse sensors (held output (n, k))."""
    return new_state(n, k, first_sample_t_s)


@njit(cache=True, inline="always")
def coarse_sun_sample_k(p, s, i, sun_b, nu, rng_state, t_s, out):
    """Coarse-sensor set i of the batch (p: CoarseSunParams, s: SensorState, row i) at t_s:
    K normalised currents into out (K,); sun_b (3,) Sun direction in body axes (any length),
    nu illuminated fraction; returns valid."""
    return _coarse_sun_sample_k(sun_b, nu, p.enabled[i], p.period_s[i], p.normals_b[i],
                                p.fov_half_angle_rad[i], p.scale_factor[i], p.noise_std[i],
                                p.min_sun_fraction[i], s.clock[i], s.held[i], rng_state, t_s,
                                out)


@njit(cache=True)
def _coarse_sun_sample_k(sun_b, nu, enabled, period_s, normals_b, fov_half_angle_rad,
                         scale_factor, noise_std, min_sun_fraction, clock, held, rng_state,
                         t_s, out):
    """:func:`coarse_sun_sample_k` on one set's fields."""
    if not sample_due_k(clock, t_s, period_s):
        return hold_k(clock, held, out)
    s_norm = norm3_k(sun_b)
    lit = s_norm > 0.0 and nu > 0.0 and nu >= min_sun_fraction
    for k in range(out.shape[0]):
        sig = 0.0
        if lit:
            c = dot3_k(normals_b[k], sun_b) / s_norm
            if c > 0.0 and c >= math.cos(fov_half_angle_rad[k]):
                sig = nu * (1.0 + scale_factor[k]) * c
        out[k] = sig + noise_std[k] * normal_k(rng_state)
    return finish_sample_k(clock, held, out, t_s, period_s, enabled and lit)


@njit(cache=True)
def coarse_sun_sample_batch(p, s, rng_states, t_s, sun_b, nu, out, valid):
    """N sets of coarse sensors: :func:`coarse_sun_sample_k` of every row; sun_b (N, 3),
    nu (N,), t_s (N,); out (N, K), valid (N,)."""
    for n in range(sun_b.shape[0]):
        valid[n] = coarse_sun_sample_k(p, s, n, sun_b[n], nu[n], rng_states[n], t_s[n], out[n])


def coarse_sun_sample(
    params: CoarseSunParams,
    state: SensorState,
    rng_states: NDArray[np.uint64],
    t_s: ArrayLike,
    sun_b: ArrayLike,
    nu: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Currents (N, K) [-] and valid flags (N,) of N coarse-sensor sets at t_s [s].

    sun_b (N, 3) or (3,) spacecraft-to-Sun direction in body axes; nu (N,) or scalar in [0, 1].
    """
    n = batch_size(params)
    k = params.normals_b.shape[1]
    check_state(state.clock, state.held, n, k)
    check_rng(rng_states, n)
    s = check_input("sun_b", sun_b, n, (3,))
    nu_a = _check_nu(nu, n)
    out = np.empty((n, k))
    valid = np.empty(n, dtype=np.bool_)
    coarse_sun_sample_batch(params, state, rng_states, check_time(t_s, n), s, nu_a, out, valid)
    return out, valid


def _check_nu(nu: ArrayLike, n: int) -> NDArray[np.float64]:
    a = np.asarray(nu, dtype=np.float64)
    if a.shape not in ((), (n,)):
        raise ValueError(f"nu must be a scalar or have shape ({n},), got {a.shape}")
    if not np.all((a >= 0.0) & (a <= 1.0)):
        raise ValueError("nu must lie in [0, 1]")
    return np.ascontiguousarray(np.broadcast_to(a, (n,)))


@njit(cache=True)
def coarse_sun_vector_k(readings, normals_b, threshold, min_eigenvalue, out):
    """Least-squares unit Sun vector (3,) in body axes from K coarse readings; returns valid.

    Uses the sensors with reading > threshold; invalid (out zeros) unless their normals span
    3-D (smallest eigenvalue of sum n n^T > min_eigenvalue) and the solution is non-zero.
    """
    a = stack_zeros((3, 3))
    b = stack_zeros(3)
    for k in range(readings.shape[0]):
        if readings[k] > threshold:
            for r in range(3):
                b[r] += readings[k] * normals_b[k, r]
                for c in range(3):
                    a[r, c] += normals_b[k, r] * normals_b[k, c]
    for j in range(3):
        out[j] = 0.0
    if np.linalg.eigvalsh(a)[0] <= min_eigenvalue:
        return False
    s = np.linalg.solve(a, b)
    sn = norm3_k(s)
    if not sn > 0.0:
        return False
    for j in range(3):
        out[j] = s[j] / sn
    return True


@njit(cache=True)
def _coarse_sun_vector_batch(readings, normals_b, threshold, min_eigenvalue, out, valid):
    for n in range(readings.shape[0]):
        valid[n] = coarse_sun_vector_k(readings[n], normals_b[n], threshold, min_eigenvalue,
                                       out[n])


def coarse_sun_vector(
    readings: ArrayLike,
    normals_b: ArrayLike = FACE_NORMALS_B,
    threshold: float = 0.0,
    min_eigenvalue: float = 1e-2,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Unit Sun vectors (..., 3) and valid flags (...) from coarse readings (..., K).

    normals_b (K, 3) or (..., K, 3) unit normals; threshold: a sensor counts as lit when its
    reading exceeds it (a few noise stds in practice); min_eigenvalue > 0 bounds the geometry
    (noise amplification ~ 1/sqrt(min eigenvalue)).
    """
    r = np.asarray(readings, dtype=np.float64)
    if r.ndim == 0:
        raise ValueError("readings must have shape (..., K)")
    nrm = np.asarray(normals_b, dtype=np.float64)
    if nrm.ndim < 2 or nrm.shape[-2:] != (r.shape[-1], 3):
        raise ValueError(f"normals_b must have shape (..., {r.shape[-1]}, 3), got {nrm.shape}")
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(nrm))):
        raise ValueError("readings and normals_b must be finite")
    thr = float(check_array("coarse_sun_vector", "threshold", threshold, ()))
    eig = float(check_array("coarse_sun_vector", "min_eigenvalue", min_eigenvalue, (),
                            lo=0.0, lo_open=True))
    shape = np.broadcast_shapes(r.shape[:-1], nrm.shape[:-2])
    k = r.shape[-1]
    r_f = np.ascontiguousarray(np.broadcast_to(r, (*shape, k))).reshape(-1, k)
    n_f = np.ascontiguousarray(np.broadcast_to(nrm, (*shape, k, 3))).reshape(-1, k, 3)
    out = np.empty((r_f.shape[0], 3))
    valid = np.empty(r_f.shape[0], dtype=np.bool_)
    _coarse_sun_vector_batch(r_f, n_f, thr, eig, out, valid)
    return out.reshape((*shape, 3)), valid.reshape(shape)[()]


# ------------------------------------------------------------------------------------------
# fine two-axis sensor
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FineSunConfig:
    """A fine two-axis digital sun sensor, boresight = sensor +z.

    enabled              sensor on
    period_s             sample period [s], > 0
    dcm_sb               (3, 3) body -> sensor rotation
    fov_half_angle_rad   cone half-angle of the field of view [rad], in (0, pi/2)
    noise_std_rad        (2,) white-noise std of alpha, beta [rad], >= 0
    bias_rad             (2,) constant bias of alpha, beta [rad]
    min_sun_fraction     samples with nu below this are invalid [-], in (0, 1]

    Defaults: a typical CubeSat fine sensor, 60 deg half-angle, 0.05 deg (1 sigma) per axis.
    """

    enabled: bool = True
    period_s: float = 0.1
    dcm_sb: ArrayLike = field(default_factory=lambda: np.eye(3))
    fov_half_angle_rad: float = math.radians(60.0)
    noise_std_rad: ArrayLike = math.radians(0.05)
    bias_rad: ArrayLike = 0.0
    min_sun_fraction: float = 0.5

    def __post_init__(self) -> None:
        check_config_fields(self, {
            "period_s": dict(shape=(), lo=0.0, lo_open=True, unit="s"),
            "dcm_sb": dict(kind="dcm"),
            "fov_half_angle_rad": dict(shape=(), lo=0.0, hi=0.5 * math.pi, lo_open=True,
                                       hi_open=True, unit="rad"),
            "noise_std_rad": dict(shape=(2,), lo=0.0, unit="rad"),
            "bias_rad": dict(shape=(2,), lo=-0.1, hi=0.1, unit="rad"),
            "min_sun_fraction": dict(shape=(), lo=0.0, hi=1.0, lo_open=True),
        })


class FineSunParams(NamedTuple):
    """Batched fine-sun-sensor parameters, batch axis first."""

    enabled: NDArray[np.bool_]  # (N,)
    period_s: NDArray[np.float64]  # (N,)
    dcm_sb: NDArray[np.float64]  # (N, 3, 3)
    fov_half_angle_rad: NDArray[np.float64]  # (N,)
    noise_std_rad: NDArray[np.float64]  # (N, 2)
    bias_rad: NDArray[np.float64]  # (N, 2)
    min_sun_fraction: NDArray[np.float64]  # (N,)


def fine_sun_params(configs: FineSunConfig | list[FineSunConfig],
                    n: int | None = None) -> FineSunParams:
    """Stack one config (repeated n times) or a list of configs into batched parameters."""
    return stack_params(FineSunParams, configs, n, FineSunConfig)


def fine_sun_state(n: int, first_sample_t_s: ArrayLike = 0.0) -> SensorState:
    """Fresh state of n fine sun sensors (held output (n, 5))."""
    return new_state(n, FINE_SUN_SIZE, first_sample_t_s)


@njit(cache=True, inline="always")
def fine_sun_sample_k(p, s, i, sun_b, nu, rng_state, t_s, out):
    """Fine sun sensor i of the batch (p: FineSunParams, s: SensorState, row i) at t_s:
    out (5,) = [alpha, beta [rad], u_b (3,)]; sun_b (3,) Sun direction in body axes, nu the
    illuminated fraction; returns valid."""
    return _fine_sun_sample_k(sun_b, nu, p.enabled[i], p.period_s[i], p.dcm_sb[i],
                              p.fov_half_angle_rad[i], p.noise_std_rad[i], p.bias_rad[i],
                              p.min_sun_fraction[i], s.clock[i], s.held[i], rng_state, t_s, out)


@njit(cache=True)
def _fine_sun_sample_k(sun_b, nu, enabled, period_s, dcm_sb, fov_half_angle_rad, noise_std_rad,
                       bias_rad, min_sun_fraction, clock, held, rng_state, t_s, out):
    """:func:`fine_sun_sample_k` on one sensor's fields."""
    if not sample_due_k(clock, t_s, period_s):
        return hold_k(clock, held, out)
    s_s = stack_empty(3)
    mat3_vec_k(dcm_sb, sun_b, s_s)
    n0 = noise_std_rad[0] * normal_k(rng_state)
    n1 = noise_std_rad[1] * normal_k(rng_state)
    ok = enabled and nu >= min_sun_fraction and nu > 0.0 and norm3_k(s_s) > 0.0
    if ok:
        off = math.atan2(math.sqrt(s_s[0] * s_s[0] + s_s[1] * s_s[1]), s_s[2])
        ok = off <= fov_half_angle_rad
    if ok:
        alpha = math.atan2(s_s[0], s_s[2]) + bias_rad[0] + n0
        beta = math.atan2(s_s[1], s_s[2]) + bias_rad[1] + n1
        out[0] = alpha
        out[1] = beta
        ca, cb = math.cos(alpha), math.cos(beta)
        ok = ca > 0.0 and cb > 0.0
        if ok:
            v = stack_empty(3)
            v[0] = math.sin(alpha) / ca
            v[1] = math.sin(beta) / cb
            v[2] = 1.0
            vn = norm3_k(v)
            for j in range(3):
                v[j] /= vn
            u = stack_empty(3)
            mat3t_vec_k(dcm_sb, v, u)
            out[2] = u[0]
            out[3] = u[1]
            out[4] = u[2]
    return finish_sample_k(clock, held, out, t_s, period_s, ok)


@njit(cache=True)
def fine_sun_sample_batch(p, s, rng_states, t_s, sun_b, nu, out, valid):
    """N fine sun sensors: :func:`fine_sun_sample_k` of every row; out (N, 5)."""
    for n in range(sun_b.shape[0]):
        valid[n] = fine_sun_sample_k(p, s, n, sun_b[n], nu[n], rng_states[n], t_s[n], out[n])


def fine_sun_sample(
    params: FineSunParams,
    state: SensorState,
    rng_states: NDArray[np.uint64],
    t_s: ArrayLike,
    sun_b: ArrayLike,
    nu: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Outputs (N, 5) = [alpha, beta, u_b] and valid flags (N,) of N fine sun sensors."""
    n = batch_size(params)
    check_state(state.clock, state.held, n, FINE_SUN_SIZE)
    check_rng(rng_states, n)
    s = check_input("sun_b", sun_b, n, (3,))
    nu_a = _check_nu(nu, n)
    out = np.empty((n, FINE_SUN_SIZE))
    valid = np.empty(n, dtype=np.bool_)
    fine_sun_sample_batch(params, state, rng_states, check_time(t_s, n), s, nu_a, out, valid)
    return out, valid
