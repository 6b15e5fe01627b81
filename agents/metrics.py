"""Episode metrics, one definition for every task (docs/agents_benchmark.md#metrics).

All functions take one episode's samples as 1-D arrays: ``t`` (T+1,) [s] with row 0 the reset
and row i the end of control period i, and a signal ``x`` (T+1,) sampled at the same times
(true rate [deg/s] for detumbling, true attitude error [deg] for pointing). Sample i (i >= 1)
stands for the control period (t[i-1], t[i]].

settle time        start of the first run of samples below the threshold that lasts the dwell:
                   samples i..r all below, t[r] - t[i-1] >= dwell; the settle time is t[i-1]
                   (what the envs' success timer measures: time below the threshold, summed
                   per control period, reset on leaving). Detumble time is the settle time of
                   the rate signal; NaN when the signal never settles.
steady-state error median of the signal over the settling dwell: the samples in
                   (t_settle, t_settle + dwell]. The same window in every task, whether or not
                   success ends the episode; NaN when unsettled.
final error        median of the signal over the episode's last dwell: samples in
                   (t_end - dwell, t_end] (every episode, settled or not).
overshoot          the largest signal value from its first sample below the threshold to the
                   end of the settling dwell: how far it came back out after first arriving
                   (<= threshold when it never left); NaN when unsettled.
energy             sum over the episode's control periods of the period-mean electrical power
                   [W] times the control period [s] -> [J].
pareto front       of (time, energy) points: those no other point beats in both (<= in both,
                   < in one), sorted by time.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

_TOL_S = 1e-9  # the envs' success timer compares with the dwell minus 1e-9 s


def _check(t: ArrayLike, x: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if t.ndim != 1 or x.shape != t.shape or t.size < 2:
        raise ValueError(f"t and x must be 1-D of the same length >= 2, got shapes "
                         f"{t.shape} and {x.shape}")
    return t, x


def settle_index(t: ArrayLike, x: ArrayLike, threshold: float, dwell_s: float) -> int:
    """Index i of the first sample of the first below-threshold run lasting ``dwell_s``
    (t[r] - t[i-1] >= dwell_s for some r with x[i..r] < threshold); -1 when there is none.
    Row 0 (the reset) never starts a run: it stands for no control period."""
    t, x = _check(t, x)
    below = x < threshold
    start = -1
    for i in range(1, t.size):
        if not below[i]:
            start = -1
            continue
        if start < 0:
            start = i
        if t[i] - t[start - 1] >= dwell_s - _TOL_S:
            return start
    return -1


def settle_time_s(t: ArrayLike, x: ArrayLike, threshold: float, dwell_s: float) -> float:
    """Settle (or detumble) time [s]: t[i-1] for the run of :func:`settle_index`; NaN if none."""
    i = settle_index(t, x, threshold, dwell_s)
    return float(np.asarray(t, dtype=np.float64)[i - 1]) if i > 0 else float("nan")


def steady_state(t: ArrayLike, x: ArrayLike, threshold: float, dwell_s: float) -> float:
    """Median of x over the settling dwell, samples with t in (t_settle, t_settle + dwell];
    NaN when x never settles."""
    t, x = _check(t, x)
    i = settle_index(t, x, threshold, dwell_s)
    if i < 0:
        return float("nan")
    t0 = t[i - 1]
    win = (t > t0) & (t <= t0 + dwell_s + _TOL_S)
    return float(np.median(x[win]))


def final_value(t: ArrayLike, x: ArrayLike, dwell_s: float) -> float:
    """Median of x over the episode's last dwell: samples with t in (t_end - dwell, t_end],
    reset row excluded (the last sample when the episode is shorter than one period)."""
    t, x = _check(t, x)
    win = t > t[-1] - dwell_s + _TOL_S
    win[0] = False
    win[-1] = True
    return float(np.median(x[win]))


def overshoot(t: ArrayLike, x: ArrayLike, threshold: float, dwell_s: float) -> float:
    """Largest x from its first below-threshold sample (after the reset) to the end of the
    settling dwell; NaN when x never settles."""
    t, x = _check(t, x)
    i = settle_index(t, x, threshold, dwell_s)
    if i < 0:
        return float("nan")
    below = np.flatnonzero(x[1:] < threshold)
    first = 1 + int(below[0])
    end = t[i - 1] + dwell_s + _TOL_S
    win = np.arange(t.size)
    win = (win >= first) & (t <= end)
    return float(np.max(x[win]))


def energy_j(power_w: ArrayLike, control_period_s: float) -> float:
    """Electrical energy [J] from the period-mean powers (T,) [W] of an episode's periods."""
    p = np.asarray(power_w, dtype=np.float64)
    if p.ndim != 1:
        raise ValueError(f"power_w must be 1-D (one value per control period), got {p.shape}")
    if not control_period_s > 0:
        raise ValueError(f"control_period_s must be > 0, got {control_period_s}")
    return float(np.sum(p) * control_period_s)


def pareto_front(time: ArrayLike, energy: ArrayLike) -> NDArray[np.int64]:
    """Indices of the non-dominated (time, energy) points, sorted by time (both minimised;
    a point is dominated when another is <= in both and < in one). NaNs are never on it."""
    tm = np.asarray(time, dtype=np.float64)
    en = np.asarray(energy, dtype=np.float64)
    if tm.shape != en.shape or tm.ndim != 1:
        raise ValueError(f"time and energy must be 1-D of one shape, got {tm.shape}, {en.shape}")
    ok = np.flatnonzero(np.isfinite(tm) & np.isfinite(en))
    keep = [i for i in ok
            if not np.any((tm[ok] <= tm[i]) & (en[ok] <= en[i])
                          & ((tm[ok] < tm[i]) | (en[ok] < en[i])))]
    return np.array(sorted(keep, key=lambda i: (tm[i], en[i])), dtype=np.int64)


def dominated_by(time: float, energy: float, front_time: ArrayLike,
                 front_energy: ArrayLike) -> bool:
    """Whether (time, energy) is dominated by a point of the front (<= in both, < in one)."""
    ft = np.asarray(front_time, dtype=np.float64)
    fe = np.asarray(front_energy, dtype=np.float64)
    return bool(np.any((ft <= time) & (fe <= energy) & ((ft < time) | (fe < energy))))


def front_value_at(x: float, front_x: ArrayLike, front_y: ArrayLike) -> float:
    """The front's y at x by linear interpolation between its points (sorted by x); NaN
    outside the front's x range. E.g. the tuned family's time at an agent's energy."""
    fx = np.asarray(front_x, dtype=np.float64)
    fy = np.asarray(front_y, dtype=np.float64)
    order = np.argsort(fx)
    fx, fy = fx[order], fy[order]
    if fx.size == 0 or not (fx[0] <= x <= fx[-1]):
        return float("nan")
    return float(np.interp(x, fx, fy))
