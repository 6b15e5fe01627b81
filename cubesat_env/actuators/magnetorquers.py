"""Magnetorquers: coil dipole, current and power limits, first-order coil lag, m x B torque.

Model (Montalvo eqs 65-67, generalised to K coils on arbitrary axes), per coil k:
    gain_k = n_k A_k                      dipole per ampere [A m^2 / A] (eq 65: mu = n A i);
                                          a rod with a ferromagnetic core is given directly as
                                          ``dipole_per_amp_am2_a`` (n A mu_eff)
    m_lim,k = min(max_dipole_am2_k, gain_k max_current_a_k)          reachable dipole [A m^2]
    target  = clip(cmd_k, -m_lim, m_lim)            command mode "dipole" [A m^2]
            = clip(cmd_k, -1, 1) m_lim              command mode "normalized" [-]
    m_{j+1} = target + (m_j - target) exp(-dt / tau_k)     exact first-order coil response
                                                           (tau_k = 0: m_{j+1} = target)
    i_k     = m_k / gain_k,  |i_k| <= max_current_a_k (guaranteed: |m| <= m_lim throughout)
The step is held by the integrators with a constant torque, so the kernel returns the exact
step means for a field B_b constant over the step (x = dt / tau, d = m_j - target):
    m_mean   = target + d (1 - e^-x) / x
    (m^2)_mean = target^2 + 2 target d (1 - e^-x) / x + d^2 (1 - e^-2x) / (2 x)
    dipole_b = sum_k m_mean,k axis_k          [A m^2]
    torque_b = dipole_b x mag_b_t             [N m]        (eq 66; eq 67 for identity axes)
The cross product is evaluated with error-free products (Dekker 1971) so that each component
is accurate to its own last bits: torque_b . mag_b_t = 0 to ~2 eps |torque_b||mag_b_t| at any
angle between dipole and field (the plain form only reaches eps |m||B|^2, i.e. eps / sin).
    power_w  = sum_k R_k (m^2)_mean,k / gain_k^2          resistive loss i^2 R [W]
The task steps' attitude integration takes the step-mean dipole_b into every RK4 stage and
crosses it there with the field in that stage's body frame (``cubesat_env.coupled``); torque_b
above, with the field at the step's start attitude, is reported, not integrated.
The seed's example: 84 turns, 0.02 m^2, 0.04 A -> 0.0672 A m^2; in 40 000 nT the largest torque
(dipole perpendicular to B) is 2.69e-6 N m (the seed rounds to 3e-6).

Layers: element kernel ``magnetorquer_k`` (one spacecraft, no validation), batched kernel
``magnetorquer_batch`` (loop over the batch axis), and ``magnetorquer_step`` (validates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ._common import batch_array, field, model_code, positive_scalar, tile, unit_axes

__all__ = [
    "MTQ_CMD_DIPOLE",
    "MTQ_CMD_NORMALIZED",
    "MTQ_COMMAND_MODES",
    "MagnetorquerConfig",
    "MagnetorquerOutput",
    "MagnetorquerParams",
    "magnetorquer_batch",
    "magnetorquer_k",
    "magnetorquer_step",
]

#: Command modes: desired dipole per coil [A m^2], or a fraction in [-1, 1] of its limit.
MTQ_CMD_DIPOLE = 0
MTQ_CMD_NORMALIZED = 1
MTQ_COMMAND_MODES = {"dipole": MTQ_CMD_DIPOLE, "normalized": MTQ_CMD_NORMALIZED}


_SPLIT = 134217729.0  # 2^27 + 1, Veltkamp's splitting constant for float64


@njit(cache=True)
def _two_product(a, b):
    """(p, e) with p = fl(a b) and p + e = a b exactly (Dekker 1971, Veltkamp splitting)."""
    p = a * b
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@njit(cache=True)
def _diff_of_products(a, b, c, d):
    """a b - c d to a few ulp of the result, however much the two products cancel."""
    p, ep = _two_product(a, b)
    q, eq = _two_product(c, d)
    return (p - q) + (ep - eq)


@njit(cache=True)
def _cross_accurate_k(a, b, out):
    """a x b with each component accurate to a few ulp of itself (not of |a||b|, as the plain
    cross product): then |(a x b) . b| <= ~2 eps |a x b||b| even for a nearly parallel to b.
    """
    x = _diff_of_products(a[1], b[2], a[2], b[1])
    y = _diff_of_products(a[2], b[0], a[0], b[2])
    z = _diff_of_products(a[0], b[1], a[1], b[0])
    out[0], out[1], out[2] = x, y, z


@njit(cache=True, inline="always")
def magnetorquer_k(cmd, mode, axes_b, dipole_per_amp_am2_a, resistance_ohm, max_current_a,
                   max_dipole_am2, tau_s, dt_s, mag_b_t, m_coil_am2, dipole_b, torque_b,
                   current_a):
    """One spacecraft's K coils over one step; returns the mean electrical power [W].

    cmd (K,) in the units of ``mode`` (MTQ_COMMAND_MODES); axes_b (K, 3) unit coil axes;
    dipole_per_amp_am2_a, resistance_ohm, max_current_a, max_dipole_am2, tau_s (K,);
    dt_s [s]; mag_b_t (3,) field in body axes [T]. State m_coil_am2 (K,) (coil dipole at the
    step start) is advanced in place. Written: dipole_b (3,) step-mean total dipole [A m^2],
    torque_b (3,) [N m], current_a (K,) coil current at the step end [A].
    """
    dipole_b[0] = 0.0
    dipole_b[1] = 0.0
    dipole_b[2] = 0.0
    power = 0.0
    tau_prev, e1, f1, f2 = -1.0, 0.0, 0.0, 0.0
    for k in range(cmd.shape[0]):
        gain = dipole_per_amp_am2_a[k]
        m_lim = min(max_dipole_am2[k], gain * max_current_a[k])
        c = cmd[k]
        if mode == MTQ_CMD_NORMALIZED:
            c = min(max(c, -1.0), 1.0) * m_lim
        target = min(max(c, -m_lim), m_lim)
        m0 = m_coil_am2[k]
        if tau_s[k] > 0.0 and dt_s > 0.0:
            if tau_s[k] != tau_prev:  # coils usually share one time constant
                tau_prev = tau_s[k]
                x = dt_s / tau_prev
                e1 = math.exp(-x)
                f1 = -math.expm1(-x) / x
                f2 = -math.expm1(-2.0 * x) / (2.0 * x)
            d = m0 - target
            m1 = target + d * e1
            m_mean = target + d * f1
            m2_mean = target * target + 2.0 * target * d * f1 + d * d * f2
        else:
            m1 = target
            m_mean = target
            m2_mean = target * target
        m_coil_am2[k] = m1
        current_a[k] = m1 / gain
        power += resistance_ohm[k] * m2_mean / (gain * gain)
        dipole_b[0] += m_mean * axes_b[k, 0]
        dipole_b[1] += m_mean * axes_b[k, 1]
        dipole_b[2] += m_mean * axes_b[k, 2]
    _cross_accurate_k(dipole_b, mag_b_t, torque_b)
    return power


@njit(cache=True)
def magnetorquer_batch(cmd, mode, axes_b, dipole_per_amp_am2_a, resistance_ohm, max_current_a,
                       max_dipole_am2, tau_s, dt_s, mag_b_t, m_coil_am2, dipole_b, torque_b,
                       current_a, power_w):
    """Batched :func:`magnetorquer_k`: every array gains a leading batch axis N.

    cmd, parameters and m_coil_am2 (N, K) (axes_b (N, K, 3)), mag_b_t (N, 3); written:
    dipole_b, torque_b (N, 3), current_a (N, K), power_w (N,).
    """
    for n in range(cmd.shape[0]):
        power_w[n] = magnetorquer_k(cmd[n], mode, axes_b[n], dipole_per_amp_am2_a[n],
                                    resistance_ohm[n], max_current_a[n], max_dipole_am2[n],
                                    tau_s[n], dt_s, mag_b_t[n], m_coil_am2[n], dipole_b[n],
                                    torque_b[n], current_a[n])


# ------------------------------------------------------------------------------------------
# configuration
# ------------------------------------------------------------------------------------------


class MagnetorquerParams(NamedTuple):
    """Batch-first parameter arrays of N spacecraft with K coils each (kernel argument order).

    ``max_dipole_am2`` is the effective limit min(configured limit, gain * max_current_a).
    """

    axes_b: NDArray[np.float64]  # (N, K, 3)
    dipole_per_amp_am2_a: NDArray[np.float64]  # (N, K)
    resistance_ohm: NDArray[np.float64]  # (N, K)
    max_current_a: NDArray[np.float64]  # (N, K)
    max_dipole_am2: NDArray[np.float64]  # (N, K)
    tau_s: NDArray[np.float64]  # (N, K)


@dataclass(frozen=True)
class MagnetorquerConfig:
    """K magnetorquer coils of one spacecraft (scalars broadcast to all coils).

    The dipole gain is either ``turns`` x ``area_m2`` (air coil, eq 65) or given directly as
    ``dipole_per_amp_am2_a`` (e.g. a torque rod with core gain); not both. ``max_dipole_am2``
    defaults to no limit beyond gain * max_current_a. ``tau_s`` = 0: instantaneous coils.
    """

    max_current_a: ArrayLike
    resistance_ohm: ArrayLike
    turns: ArrayLike | None = None
    area_m2: ArrayLike | None = None
    dipole_per_amp_am2_a: ArrayLike | None = None
    max_dipole_am2: ArrayLike = math.inf
    tau_s: ArrayLike = 0.0
    axes_b: ArrayLike = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    def __post_init__(self) -> None:
        axes = unit_axes("axes_b", self.axes_b)
        k = axes.shape[0]
        coil = self.turns is not None or self.area_m2 is not None
        if coil == (self.dipole_per_amp_am2_a is not None):
            raise ValueError("give either turns and area_m2, or dipole_per_amp_am2_a (not both)")
        if coil:
            if self.turns is None or self.area_m2 is None:
                raise ValueError("turns and area_m2 must be given together")
            turns = field("turns", self.turns, k, lo=0.0, lo_open=True)
            area = field("area_m2", self.area_m2, k, lo=0.0, lo_open=True)
            gain = turns * area
            object.__setattr__(self, "turns", turns)
            object.__setattr__(self, "area_m2", area)
        else:
            gain = field("dipole_per_amp_am2_a", self.dipole_per_amp_am2_a, k, lo=0.0,
                         lo_open=True)
        object.__setattr__(self, "dipole_per_amp_am2_a", gain)
        object.__setattr__(self, "axes_b", axes)
        object.__setattr__(self, "max_current_a",
                           field("max_current_a", self.max_current_a, k, lo=0.0, lo_open=True))
        object.__setattr__(self, "resistance_ohm",
                           field("resistance_ohm", self.resistance_ohm, k, lo=0.0))
        object.__setattr__(self, "max_dipole_am2",
                           field("max_dipole_am2", self.max_dipole_am2, k, lo=0.0, lo_open=True,
                                 allow_inf=True))
        object.__setattr__(self, "tau_s", field("tau_s", self.tau_s, k, lo=0.0))

    @property
    def n_coils(self) -> int:
        """Number of coils K."""
        return int(np.shape(self.axes_b)[0])

    @property
    def dipole_limit_am2(self) -> NDArray[np.float64]:
        """Reachable dipole per coil (K,) [A m^2]: min(max_dipole_am2, gain * max_current_a)."""
        return np.minimum(self.max_dipole_am2, self.dipole_per_amp_am2_a * self.max_current_a)

    def params(self, n_spacecraft: int = 1) -> MagnetorquerParams:
        """This configuration repeated for n_spacecraft (batch-first arrays)."""
        return MagnetorquerParams(
            tile(self.axes_b, n_spacecraft), tile(self.dipole_per_amp_am2_a, n_spacecraft),
            tile(self.resistance_ohm, n_spacecraft), tile(self.max_current_a, n_spacecraft),
            tile(self.dipole_limit_am2, n_spacecraft), tile(self.tau_s, n_spacecraft))


class MagnetorquerOutput(NamedTuple):
    """What :func:`magnetorquer_step` returns (batch axis first)."""

    dipole_b: NDArray[np.float64]  # (N, 3) step-mean total dipole [A m^2]
    torque_b: NDArray[np.float64]  # (N, 3) [N m]
    current_a: NDArray[np.float64]  # (N, K) coil currents at the step end [A]
    power_w: NDArray[np.float64]  # (N,) mean resistive power over the step [W]
    m_coil_am2: NDArray[np.float64]  # (N, K) coil dipole state at the step end [A m^2]


def magnetorquer_step(
    params: MagnetorquerParams,
    cmd: ArrayLike,
    mag_b_t: ArrayLike,
    dt_s: float,
    m_coil_am2: ArrayLike | None = None,
    command_mode: int | str = "dipole",
) -> MagnetorquerOutput:
    """One step of N spacecraft's coils (validated front end of :func:`magnetorquer_batch`).

    cmd (N, K) desired dipole [A m^2] (mode "dipole") or fraction of the limit (mode
    "normalized", |cmd| <= 1); mag_b_t (N, 3) [T]; dt_s >= 0; m_coil_am2 (N, K) the coil state
    at the step start (zeros if None; not modified). Commands beyond the limits are clipped.
    """
    mode = model_code("command_mode", command_mode, MTQ_COMMAND_MODES)
    n, k = params.dipole_per_amp_am2_a.shape
    c = batch_array("cmd", cmd, (n, k))
    if mode == MTQ_CMD_NORMALIZED and np.any(np.abs(c) > 1.0):
        raise ValueError("normalized cmd must lie in [-1, 1]")
    b = batch_array("mag_b_t", mag_b_t, (n, 3))
    dt = positive_scalar("dt_s", dt_s, allow_zero=True)
    state = (np.zeros((n, k)) if m_coil_am2 is None
             else batch_array("m_coil_am2", m_coil_am2, (n, k)).copy())
    dipole, torque, current, power = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, k)), \
        np.empty(n)
    magnetorquer_batch(c, mode, *params, dt, b, state, dipole, torque, current, power)
    return MagnetorquerOutput(dipole, torque, current, power, state)
