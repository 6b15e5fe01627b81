"""Shared pieces of the sensor models: sample clock, hold logic, small geometry, validation.

Sample clock and hold semantics (every sensor)
----------------------------------------------
Each lane of each sensor owns a ``clock`` row (3,) float64:

    clock[CLK_NEXT]   next sample instant t_next [s]
    clock[CLK_LAST]   instant of the last sample [s] (NaN before the first one)
    clock[CLK_VALID]  1.0 if the last sample was valid, else 0.0

and a ``held`` row with the last output. A kernel called at time ``t_s``

* samples when ``t_s >= t_next - 1e-6 period_s`` (the tolerance absorbs the rounding of a time
  accumulated by repeated additions, e.g. ten steps of 0.1 s). It then computes the reading from
  the truth passed in *at this call* (so the sample instant is the call instant, at most one
  caller step late), stores it in ``held`` and advances ``t_next`` along the grid
  ``t_first + k period_s`` to the first grid instant after ``t_s`` (a caller slower than the
  sensor skips the missed instants; the grid never drifts);
* otherwise writes ``held`` into ``out`` and returns the flag of that held sample.

A sample that cannot be taken (sensor disabled, body out of the field of view, blinded, in
eclipse) is an *invalid sample*: ``out`` is all zeros (never NaN) and the kernel returns False
until the next valid sample. Consumers must read the flag; zeros are not a measurement.

Every sample instant draws the same number of normals from the lane's stream whether or not the
sample is valid (or the sensor enabled), so the noise sequence does not depend on geometry.
Give every sensor its own stream (its own ``rng.seed_states`` array, e.g. from a per-sensor
child seed), so that switching one sensor off leaves the others' noise unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import fields
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .._checks import interval_text, non_finite, outside
from .._stack import stack_empty
from ..rng import normal_k

CLK_NEXT = 0
CLK_LAST = 1
CLK_VALID = 2
CLOCK_SIZE = 3
#: Relative tolerance of the sample-due test, as a fraction of the sample period.
SAMPLE_TOL = 1e-6


# ------------------------------------------------------------------------------------------
# compiled helpers
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def sample_due_k(clock, t_s, period_s):
    """True when a sample is due at t_s (t_s >= t_next - SAMPLE_TOL * period_s)."""
    return t_s >= clock[CLK_NEXT] - SAMPLE_TOL * period_s


@njit(cache=True)
def advance_clock_k(clock, t_s, period_s, valid):
    """Record a sample at t_s with flag ``valid`` and move t_next past t_s along the grid."""
    k = math.floor((t_s - clock[CLK_NEXT]) / period_s + SAMPLE_TOL)
    if k < 0.0:
        k = 0.0
    clock[CLK_NEXT] = clock[CLK_NEXT] + (k + 1.0) * period_s
    clock[CLK_LAST] = t_s
    clock[CLK_VALID] = 1.0 if valid else 0.0


@njit(cache=True)
def hold_k(clock, held, out):
    """Copy the held sample into out; return its flag."""
    for j in range(out.shape[0]):
        out[j] = held[j]
    return clock[CLK_VALID] != 0.0


@njit(cache=True)
def finish_sample_k(clock, held, out, t_s, period_s, valid):
    """End of a sample: zero ``out`` if invalid, store it in ``held``, advance the clock."""
    for j in range(out.shape[0]):
        if not valid:
            out[j] = 0.0
        held[j] = out[j]
    advance_clock_k(clock, t_s, period_s, valid)
    return valid


@njit(cache=True)
def dot3_k(a, b):
    """a . b for 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def norm3_k(a):
    """|a| for a 3-vector."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit(cache=True)
def angle_between_k(a, b):
    """Angle [rad] in [0, pi] between two non-zero 3-vectors, atan2(|a x b|, a . b).

    Accurate to ~1e-16 rad at every angle (acos loses half the digits near 0 and pi).
    """
    cx = a[1] * b[2] - a[2] * b[1]
    cy = a[2] * b[0] - a[0] * b[2]
    cz = a[0] * b[1] - a[1] * b[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot3_k(a, b))


@njit(cache=True)
def mat3_vec_k(m, v, out):
    """out = m @ v for (3,3) m and (3,) v (out must not alias v)."""
    for r in range(3):
        out[r] = m[r, 0] * v[0] + m[r, 1] * v[1] + m[r, 2] * v[2]


@njit(cache=True)
def mat3t_vec_k(m, v, out):
    """out = m.T @ v for (3,3) m and (3,) v (out must not alias v)."""
    for r in range(3):
        out[r] = m[0, r] * v[0] + m[1, r] * v[1] + m[2, r] * v[2]


@njit(cache=True)
def scale_misalign_k(scale_factor, misalignment_rad, v, out):
    """out = (I + diag(scale_factor)) (I + [theta x]) v, theta = misalignment_rad.

    The small-angle misalignment M = I + [theta x] (first order in theta; not orthogonal) and
    the scale-factor error S = diag(scale_factor) of the usual calibration model (Markley &
    Crassidis 2014, ch. 4; Crassidis & Junkins 2012, ch. 7).
    """
    t = misalignment_rad
    w0 = v[0] + (t[1] * v[2] - t[2] * v[1])
    w1 = v[1] + (t[2] * v[0] - t[0] * v[2])
    w2 = v[2] + (t[0] * v[1] - t[1] * v[0])
    out[0] = (1.0 + scale_factor[0]) * w0
    out[1] = (1.0 + scale_factor[1]) * w1
    out[2] = (1.0 + scale_factor[2]) * w2


@njit(cache=True)
def tangent_basis_k(u, e1, e2):
    """Orthonormal e1, e2 perpendicular to the unit vector u, with (e1, e2, u) right-handed."""
    # cross u with the coordinate axis least aligned with it
    ax, ay, az = abs(u[0]), abs(u[1]), abs(u[2])
    if ax <= ay and ax <= az:
        e1[0], e1[1], e1[2] = 0.0, u[2], -u[1]
    elif ay <= az:
        e1[0], e1[1], e1[2] = -u[2], 0.0, u[0]
    else:
        e1[0], e1[1], e1[2] = u[1], -u[0], 0.0
    n = norm3_k(e1)
    for j in range(3):
        e1[j] /= n
    e2[0] = u[1] * e1[2] - u[2] * e1[1]
    e2[1] = u[2] * e1[0] - u[0] * e1[2]
    e2[2] = u[0] * e1[1] - u[1] * e1[0]


@njit(cache=True)
def perturb_direction_k(u, sigma_rad, rng_state, out):
    """Rotate the unit vector u by a random small angle: out = cos|d| u + sin|d| d/|d|.

    d = sigma (N1 e1 + N2 e2) is a tangent-plane deviation with e1, e2 from
    :func:`tangent_basis_k`, so each tangent-plane angle component has std ``sigma_rad`` and
    the total angle |d| is Rayleigh distributed. Draws exactly two normals.
    """
    e1 = stack_empty(3)
    e2 = stack_empty(3)
    tangent_basis_k(u, e1, e2)
    d1 = sigma_rad * normal_k(rng_state)
    d2 = sigma_rad * normal_k(rng_state)
    a = math.sqrt(d1 * d1 + d2 * d2)
    c = math.cos(a)
    s_over_a = 1.0 - a * a / 6.0 if a < 1e-8 else math.sin(a) / a
    for j in range(3):
        out[j] = c * u[j] + s_over_a * (d1 * e1[j] + d2 * e2[j])


# ------------------------------------------------------------------------------------------
# Python-side validation and parameter stacking
# ------------------------------------------------------------------------------------------


def _fmt_range(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {interval_text(lo, hi, lo_open, hi_open)}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return "finite"


def check_array(
    owner: str,
    name: str,
    value: ArrayLike,
    shape: tuple[int, ...],
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    allow_inf: bool = False,
    unit: str = "",
) -> NDArray[np.float64]:
    """Float64 array of ``shape`` from a scalar or array; ValueError naming ``owner.name``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{owner}.{name} must be numeric, got {value!r}") from exc
    if arr.shape != shape:
        if arr.ndim == 0:
            arr = np.full(shape, float(arr))
        else:
            raise ValueError(f"{owner}.{name} must be a scalar or have shape {shape}, "
                             f"got {arr.shape}")
    if non_finite(arr, allow_inf):
        raise ValueError(f"{owner}.{name} must be finite, got {arr.tolist()}")
    if np.any(outside(arr, lo, hi, lo_open, hi_open)):
        rng_txt = _fmt_range(lo, hi, lo_open, hi_open)
        u = f" {unit}" if unit else ""
        raise ValueError(f"{owner}.{name} must be {rng_txt}{u}, got {arr.tolist()}")
    return arr.copy(order="C")


def check_dcm(owner: str, name: str, value: ArrayLike, tol: float = 1e-9) -> NDArray[np.float64]:
    """A proper orthonormal (3, 3) matrix (a dcm_sb); ValueError naming ``owner.name``."""
    m = check_array(owner, name, value, (3, 3))
    # |m_ij| <= 1 in a rotation matrix (tested first: m @ m.T of huge entries overflows)
    if np.max(np.abs(m)) > 1.0 + tol or np.max(np.abs(m @ m.T - np.eye(3))) > tol \
            or np.linalg.det(m) < 0.0:
        raise ValueError(f"{owner}.{name} must be a rotation matrix (orthonormal, det +1)")
    return m


def check_config_fields(obj: Any, spec: dict[str, dict[str, Any]]) -> None:
    """Validate and normalise the fields of a frozen config dataclass in place."""
    owner = type(obj).__name__
    if not isinstance(obj.enabled, (bool, np.bool_)):
        raise ValueError(f"{owner}.enabled must be a bool, got {obj.enabled!r}")
    for name, kw in spec.items():
        kw = dict(kw)
        kind = kw.pop("kind", "array")
        if kind == "dcm":
            val = check_dcm(owner, name, getattr(obj, name))
        else:
            val = check_array(owner, name, getattr(obj, name), **kw)
            if val.shape == ():
                val = float(val)
        object.__setattr__(obj, name, val)


def stack_params(params_cls: type, configs: Any, n: int | None, config_cls: type,
                 derive: Callable[[dict[str, Any]], dict[str, Any]] | None = None) -> Any:
    """Stack per-spacecraft configs into a NamedTuple of arrays with the batch axis first.

    ``configs`` is one config (repeated ``n`` times, default 1) or a sequence of them (whose
    length must equal ``n`` when ``n`` is given). Field names of ``params_cls`` are the config
    field names; ``enabled`` becomes a bool array, everything else float64. ``derive`` maps the
    stacked fields to the params' further (derived) fields.
    """
    if isinstance(configs, config_cls):
        cfgs: Sequence[Any] = [configs] * (1 if n is None else int(n))
    else:
        cfgs = list(configs)
        if n is not None and len(cfgs) != n:
            raise ValueError(f"got {len(cfgs)} configs for n = {n}")
    if len(cfgs) < 1:
        raise ValueError("need at least one config (n >= 1)")
    for c in cfgs:
        if not isinstance(c, config_cls):
            raise ValueError(f"expected {config_cls.__name__}, got {type(c).__name__}")
    names = [f.name for f in fields(config_cls)]
    out = {}
    for name in names:
        vals = [getattr(c, name) for c in cfgs]
        if name == "enabled":
            out[name] = np.array(vals, dtype=np.bool_)
        else:
            try:
                out[name] = np.ascontiguousarray(np.stack([np.asarray(v, np.float64)
                                                           for v in vals]))
            except ValueError as exc:
                raise ValueError(f"{config_cls.__name__}.{name} has different shapes across "
                                 "the batch") from exc
    if derive is not None:
        out.update(derive(out))
    return params_cls(**out)


def new_clock(n: int, first_sample_t_s: ArrayLike = 0.0) -> NDArray[np.float64]:
    """(n, 3) clock rows: first sample due at ``first_sample_t_s`` (scalar or (n,)) [s]."""
    if isinstance(first_sample_t_s, (int, float)):  # the common case, without numpy calls
        if not math.isfinite(first_sample_t_s):
            raise ValueError("first_sample_t_s must be finite")
        t0 = float(first_sample_t_s)
    else:
        t0 = np.broadcast_to(np.asarray(first_sample_t_s, dtype=np.float64), (n,))
        if not np.all(np.isfinite(t0)):
            raise ValueError("first_sample_t_s must be finite")
    clock = np.empty((n, CLOCK_SIZE))
    clock[:, CLK_NEXT] = t0
    clock[:, CLK_LAST] = np.nan
    clock[:, CLK_VALID] = 0.0
    return clock


def batch_size(params: Any) -> int:
    """N of a params NamedTuple (length of its ``enabled`` array)."""
    return int(params.enabled.shape[0])


def check_input(name: str, value: ArrayLike, n: int, tail: tuple[int, ...]) -> NDArray:
    """Finite float64 C-contiguous (n, *tail) array; a single (*tail) value is broadcast."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == tail:
        arr = np.broadcast_to(arr, (n, *tail))
    if arr.shape != (n, *tail):
        raise ValueError(f"{name} must have shape {(n, *tail)} or {tail}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return np.ascontiguousarray(arr)


def check_time(t_s: ArrayLike, n: int) -> NDArray[np.float64]:
    """(n,) finite sample times from a scalar or (n,) array."""
    t = np.asarray(t_s, dtype=np.float64)
    if t.shape not in ((), (n,)):
        raise ValueError(f"t_s must be a scalar or have shape ({n},), got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t_s must be finite")
    return np.ascontiguousarray(np.broadcast_to(t, (n,)))


def check_state(clock: NDArray, held: NDArray, n: int, k: int) -> None:
    """Clock (n, 3) and held (n, k) float64 C-contiguous arrays (mutated in place)."""
    for name, arr, shape in (("clock", clock, (n, CLOCK_SIZE)), ("held", held, (n, k))):
        if not isinstance(arr, np.ndarray) or arr.dtype != np.float64 or arr.shape != shape \
                or not arr.flags.c_contiguous:
            raise ValueError(f"state.{name} must be a C-contiguous float64 array of shape "
                             f"{shape}")


def check_rng(rng_states: NDArray, n: int, contiguous: bool = True) -> None:
    """(n, 4) uint64 xoshiro states, C-contiguous unless contiguous=False (advanced in place)."""
    if not isinstance(rng_states, np.ndarray) or rng_states.dtype != np.uint64 \
            or rng_states.shape != (n, 4) or (contiguous and not rng_states.flags.c_contiguous):
        kind = "a C-contiguous" if contiguous else "a"
        raise ValueError(f"rng_states must be {kind} uint64 array of shape ({n}, 4) "
                         "(cubesat_env.rng.seed_states)")


class SensorState(NamedTuple):
    """Mutable per-lane state of a sensor: clock (N, 3) and held output (N, K)."""

    clock: NDArray[np.float64]
    held: NDArray[np.float64]


def new_state(n: int, k: int, first_sample_t_s: ArrayLike = 0.0) -> SensorState:
    """Fresh state of n lanes with a K-wide output; first sample due at first_sample_t_s."""
    if int(n) < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    return SensorState(new_clock(int(n), first_sample_t_s), np.zeros((int(n), k)))


def reset_lanes(state: Any, lanes: ArrayLike, first_sample_t_s: ArrayLike = 0.0
                ) -> NDArray[np.int64]:
    """Reset the clock and held output of the given lanes in place (a vector environment's
    auto-reset); first sample due at first_sample_t_s (scalar or one per lane). Returns the
    lane indices. The gyro also needs a fresh bias: :func:`gyro_reset_lanes`."""
    n = state.clock.shape[0]
    idx = np.asarray(lanes)
    idx = np.flatnonzero(idx) if idx.dtype == np.bool_ else idx.astype(np.int64).reshape(-1)
    if idx.size and (idx.min() < -n or idx.max() >= n):
        raise ValueError(f"lanes must index a batch of {n}")
    state.clock[idx] = new_clock(idx.size, first_sample_t_s)
    state.held[idx] = 0.0
    return idx
