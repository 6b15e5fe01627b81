"""Physical ranges of a CubeSat-class spacecraft, and the rules that keep an episode's physics
resolved by the task's steps; checked once, when a configuration is resolved.

The component configs (:mod:`cubesat_env.actuators`) accept any positive value: they also model
larger spacecraft. The envs simulate CubeSat-class ones, from a 1U (or a PocketQube) to a 27U or
a 100-kg-class microsatellite, with margin, so the ranges below (docs/environment.md,
"Physical ranges") admit every such design, a 12U with large torque rods included, and refuse
values no such spacecraft has (a 1e6 A m^2 coil, a 1e6 A current) that would make the physics
diverge within an episode.

Two derived rules tie the actuators to the integration steps:

* authority: the largest angular acceleration the actuators can command, ``alpha = (sum_k
  m_k B_MAX_T + sum_w tau_net_w) / I_min``, may add at most ``MAX_TURN_PER_STEP_RAD /
  physics_dt_s - failure_rate`` of rate within one control period, so the fastest rate an
  episode reaches before it ends (failure rate plus one control period of full authority) turns
  the body by at most a quarter turn per physics step;
* friction: viscous friction may not reverse a wheel within a physics step (``viscous_nms x
  physics_dt_s <= inertia_kgm2``; the friction torque is held over the step).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..config import ConfigError
from ..tasks import TASKS
from ..tasks import pointing as _pointing

if TYPE_CHECKING:
    from .spec import SpacecraftSpec

#: The largest geomagnetic field magnitude at or above 100 km [T] (IGRF: about 6.6e-5 T at the
#: surface near the south magnetic pole), with margin.
B_MAX_T = 7.0e-5

#: key -> (lo, hi, unit, what): CubeSat-class ranges, both ends inclusive (lo > 0 means the
#: value must be positive).
RANGES: dict[str, tuple[float, float, str]] = {
    "mass_kg": (0.01, 200.0, "kg"),
    "principal_moments": (1e-6, 100.0, "kg m^2"),
    "residual_dipole_am2": (0.0, 10.0, "A m^2"),
    "magnetorquers.max_current_a": (1e-6, 10.0, "A"),
    "magnetorquers.dipole_per_amp_am2_a": (1e-9, 1e4, "A m^2 / A"),
    "magnetorquers.dipole_limit_am2": (1e-9, 200.0, "A m^2"),
    "magnetorquers.resistance_ohm": (0.0, 1e4, "ohm"),
    "magnetorquers.tau_s": (0.0, 60.0, "s"),
    "reaction_wheels.inertia_kgm2": (1e-9, 0.1, "kg m^2"),
    "reaction_wheels.max_torque_nm": (1e-9, 1.0, "N m"),
    "reaction_wheels.max_speed_rad_s": (1e-3, 2100.0, "rad/s"),
    "reaction_wheels.coulomb_nm": (0.0, 0.1, "N m"),
    "reaction_wheels.viscous_nms": (0.0, 1e-3, "N m s/rad"),
    "reaction_wheels.idle_power_w": (0.0, 100.0, "W"),
    "reaction_wheels.winding_loss_w_nm2": (0.0, 1e9, "W/(N m)^2"),
    # power: a PocketQube's few cm^2 to a 100-kg-class microsatellite's deployed arrays
    "power.panels.area_m2": (1e-4, 20.0, "m^2"),
    # the best space cells reach ~0.32 at beginning of life (AM0); 0.5 leaves margin
    "power.panels.efficiency": (1e-3, 0.5, ""),
    "power.battery.capacity_wh": (0.1, 1e4, "Wh"),
    "power.base_load_w": (0.0, 1e3, "W"),
}


#: Task keys of the pointing tasks' error-shaping terms (:mod:`.error_terms`): key -> (lo, hi),
#: both ends inclusive (declared with the task, cubesat_env/tasks/pointing.py).
ERROR_TERM_RANGES: dict[str, tuple[float, float]] = _pointing.ERROR_TERM_RANGES


def _in_range(source: str, key: str, values: np.ndarray, what: str = "") -> None:
    lo, hi, unit = RANGES[key]
    v = np.atleast_1d(np.asarray(values, dtype=np.float64))
    bad = np.flatnonzero(~((v >= lo) & (v <= hi)))
    if bad.size:
        j = int(bad[0])
        idx = f"[{j}]" if v.size > 1 else ""
        raise ConfigError(f"{source}: spacecraft.{key}{idx}: = {v[j]:g} {unit}{what} outside the "
                          f"CubeSat-class range [{lo:g}, {hi:g}] {unit} (cubesat_env.envs.limits)")


def check_spacecraft(sc: SpacecraftSpec, source: str) -> None:
    """ConfigError naming the key for a value outside its CubeSat-class range."""
    _in_range(source, "mass_kg", sc.mass_kg)
    p = np.linalg.eigvalsh(sc.inertia_b)
    lo, hi, unit = RANGES["principal_moments"]
    if p[0] < lo or p[-1] > hi:
        raise ConfigError(f"{source}: spacecraft.inertia_kgm2: principal moments {p.tolist()} "
                          f"outside the CubeSat-class range [{lo:g}, {hi:g}] {unit}")
    _in_range(source, "residual_dipole_am2", np.abs(sc.residual_dipole_am2))
    m = sc.magnetorquers
    if m is not None:
        for name in ("max_current_a", "dipole_per_amp_am2_a", "resistance_ohm", "tau_s"):
            _in_range(source, f"magnetorquers.{name}", getattr(m, name))
        _in_range(source, "magnetorquers.dipole_limit_am2", m.dipole_limit_am2,
                  " (reachable: min(max_dipole_am2, dipole_per_amp_am2_a x max_current_a))")
    w = sc.wheels
    if w is not None:
        for name in ("inertia_kgm2", "max_torque_nm", "max_speed_rad_s", "coulomb_nm",
                     "viscous_nms", "idle_power_w", "winding_loss_w_nm2"):
            _in_range(source, f"reaction_wheels.{name}", getattr(w, name))
    p = sc.power
    if p is not None:
        for i, panel in enumerate(p.panels):
            for name in ("area_m2", "efficiency"):
                lo, hi, unit = RANGES[f"power.panels.{name}"]
                v = getattr(panel, name)
                if not lo <= v <= hi:
                    raise ConfigError(f"{source}: spacecraft.power.panels[{i}].{name}: = {v:g} "
                                      f"{unit} outside the CubeSat-class range [{lo:g}, {hi:g}] "
                                      f"{unit} (cubesat_env.envs.limits)")
        _in_range(source, "power.battery.capacity_wh", p.battery.capacity_wh)
        _in_range(source, "power.base_load_w", p.base_load_w)


def max_angular_acceleration(sc: SpacecraftSpec, coils: bool, wheels: bool) -> float:
    """Bound on the body's angular acceleration the actuators can command [rad/s^2]: every
    coil at its dipole limit in a field of B_MAX_T (if ``coils``) plus every wheel's net torque
    limit (if ``wheels``), over the smallest principal moment."""
    torque = 0.0
    if coils and sc.magnetorquers is not None:
        torque += float(np.sum(sc.magnetorquers.dipole_limit_am2)) * B_MAX_T
    if wheels and sc.wheels is not None:
        torque += float(np.sum(sc.wheels.max_net_torque_nm))
    return torque / float(np.linalg.eigvalsh(sc.inertia_b)[0])


def check_resolution(sc: SpacecraftSpec, task: str, failure_rate_rad_s: float, period_s: float,
                     dt_s: float, turn_rad: float, sc_source: str, task_source: str) -> None:
    """ConfigError when the actuators or the wheel friction outrun the task's steps (module
    docstring)."""
    parts = TASKS[task].actuators
    alpha = max_angular_acceleration(sc, coils="magnetorquers" in parts,
                                     wheels="reaction_wheels" in parts)
    room = turn_rad / dt_s - failure_rate_rad_s
    if alpha * period_s > room:
        raise ConfigError(
            f"{sc_source}: spacecraft: the actuators command up to {alpha:.3g} rad/s^2 (coil "
            f"dipole limits x {B_MAX_T:g} T plus wheel torque limits, over the smallest "
            f"principal moment), {alpha * period_s:.3g} rad/s per control period of "
            f"{period_s:g} s; with failure_rate_deg_s = {math.degrees(failure_rate_rad_s):g} of "
            f"{task_source} the rate may reach {failure_rate_rad_s + alpha * period_s:.3g} "
            f"rad/s, more than a quarter turn per physics step of {dt_s:g} s allows "
            f"({turn_rad / dt_s:.3g} rad/s): allowed authority x control period <= "
            f"{room:.3g} rad/s (smaller actuators, a larger inertia or shorter steps)")
    w = sc.wheels
    if w is not None and "reaction_wheels" in parts:  # a task without them locks them
        ratio = np.asarray(w.viscous_nms) * dt_s / np.asarray(w.inertia_kgm2)
        bad = np.flatnonzero(ratio > 1.0)
        if bad.size:
            j = int(bad[0])
            raise ConfigError(
                f"{sc_source}: spacecraft.reaction_wheels.viscous_nms[{j}]: = "
                f"{w.viscous_nms[j]:g} N m s/rad reverses the wheel within a physics step of "
                f"{dt_s:g} s: allowed range [0, inertia_kgm2 / physics_dt_s = "
                f"{w.inertia_kgm2[j] / dt_s:.3g}]")
