"""The power and fault stages of a BatchCore, run in Python around the compiled step.

* Faults (:mod:`cubesat_env.faults`): drawn at each lane's reset, applied at control-step
  boundaries by rewriting the lane's own actuator and sensor parameter arrays (the kernels
  read them, so they need no fault code) from their nominal values; a gyro bias jump is added
  to the gyro's bias state once, at onset.
* Power (:mod:`cubesat_env.power`), when the task's ``power.enabled`` is true: after every
  control period the battery integrates the generated power (panels, from the period-end
  attitude, Sun direction and illuminated fraction) against the load (``base_load_w`` plus the
  actuators' mean electrical power over the period), both held over the period; optional
  termination on depletion and a reward term.

Every per-lane array lives on the core (``faults``, ``battery``), so snapshots, copies and
pickles carry it; the configuration (``fault_cfg``, ``power_cfg``) and the nominal parameters
are shared by the lanes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numba import njit

from .. import faults as F
from ..constants import AU_M
from ..power import battery_step_k, solar_power_k
from ..radiation import SOLAR_IRRADIANCE_1AU_W_M2
from . import kernels as K

if TYPE_CHECKING:
    from .core import BatchCore

#: BatchCore attributes of these stages that are not per-lane state.
SHARED = frozenset({"fault_cfg", "_fault_nominal", "power_cfg", "power_opts", "_power_arrays",
                    "_all_lanes"})


class BatteryLanes(NamedTuple):
    """Per-lane power state and the last period's figures, (N,) each."""

    energy_j: np.ndarray
    solar_power_w: np.ndarray
    load_power_w: np.ndarray
    battery_power_w: np.ndarray
    spilled_j: np.ndarray
    unmet_j: np.ndarray


# ------------------------------------------------------------------------------ set-up
def init(core: BatchCore) -> None:
    """Attach the stages' configuration and arrays to a new core."""
    sc, n = core.spec.spacecraft, core.n
    core.fault_cfg = sc.faults
    core.faults = None
    if sc.faults is not None and sc.faults.entries:
        n_w = core.n_wheels if core.is_pointing else 0
        k = core.m_coil.shape[1]
        core.faults = F.fault_state(n, n_w, k, core.n_heads if core.is_pointing else 0)
        core._fault_nominal = _lane_params(core, 0)
    else:
        core._fault_nominal = None
    opts = core.spec.power
    core.power_opts = opts
    core.power_cfg = sc.power if opts.get("enabled") else None
    core.battery = None
    core._power_arrays = None
    core._all_lanes = np.arange(n)
    if core.power_cfg is not None:
        core.battery = BatteryLanes(*(np.zeros(n) for _ in range(6)))
        cfg, b = core.power_cfg, core.power_cfg.battery
        c = b.capacity_j
        core._power_arrays = (cfg.normal_b, cfg.area_eff_m2, np.array([
            cfg.base_load_w, b.charge_efficiency, b.discharge_efficiency, b.max_charge_power_w,
            b.max_discharge_power_w, b.soc_min * c, b.soc_max * c]))


def _lane_params(core: BatchCore, k: int) -> dict[str, np.ndarray]:
    """The fault-affected parameters of lane k (copies)."""
    d: dict[str, np.ndarray] = {"gyro": np.array(core.gyro_p.enabled[k]),
                                "magnetometer": np.array(core.mtm_p.enabled[k])}
    if core.is_pointing:
        rw = core.rw
        d.update(max_torque_nm=rw.max_torque_nm[k].copy(), coulomb_nm=rw.coulomb_nm[k].copy(),
                 viscous_nms=rw.viscous_nms[k].copy(), fine_sun=np.array(core.fs_p.enabled[k]),
                 star_tracker=core.st_p.enabled[k * core.n_heads:(k + 1) * core.n_heads].copy())
    if core.m_coil.shape[1]:
        d["max_dipole_am2"] = core.mtq.max_dipole_am2[k].copy()
    return d


def _write_lane(core: BatchCore, k: int, d: dict[str, np.ndarray]) -> None:
    core.gyro_p.enabled[k] = d["gyro"]
    core.mtm_p.enabled[k] = d["magnetometer"]
    if core.is_pointing:
        rw = core.rw
        rw.max_torque_nm[k] = d["max_torque_nm"]
        rw.coulomb_nm[k] = d["coulomb_nm"]
        rw.viscous_nms[k] = d["viscous_nms"]
        core.fs_p.enabled[k] = d["fine_sun"]
        core.st_p.enabled[k * core.n_heads:(k + 1) * core.n_heads] = d["star_tracker"]
    if "max_dipole_am2" in d:
        core.mtq.max_dipole_am2[k] = d["max_dipole_am2"]


# ------------------------------------------------------------------------------ reset
def reset_lane(core: BatchCore, k: int, gen: np.random.Generator) -> None:
    """Lane k's draws and initial values (after its initial state: the last draws)."""
    if core.faults is not None:
        F.sample_lane(core.fault_cfg, gen, core.faults, k)
        apply_lane(core, k, 0.0)
    if core.battery is not None:
        b = core.power_cfg.battery
        core.battery.energy_j[k] = b.initial_soc * b.capacity_j
        for arr in core.battery[1:]:
            arr[k] = 0.0


def after_reset(core: BatchCore, lanes: np.ndarray) -> None:
    """The generated power at t = 0 of the reset lanes (the battery unchanged)."""
    if core.battery is not None:
        _power(core, np.asarray(lanes, dtype=np.int64), 0.0)


# ------------------------------------------------------------------------------ step
def apply_lane(core: BatchCore, k: int, t: float) -> None:
    """Lane k's parameters at time t from the nominal ones and its faults."""
    st = core.faults
    _write_lane(core, k, F.effective_lane(st, k, t, core._fault_nominal))
    if st.gyro_jump_s[k] <= t and not st.gyro_jump_done[k]:
        core.gyro_s.bias_rad_s[k] += st.gyro_jump_rad_s[k]
        st.gyro_jump_done[k] = 1.0
    st.next_s[k] = F._next_event(st, k, t)
    st.n_active[k] = F.active_count(st, k, t)  # changes only at events


def before_step(core: BatchCore) -> None:
    """Faults due by the start of this control period take effect."""
    if core.faults is None:
        return
    t = core.state.t_s
    for k in np.flatnonzero(core.faults.next_s <= t):
        apply_lane(core, int(k), float(t[k]))


def after_step(core: BatchCore) -> None:
    """The battery over the control period just stepped; depletion ends an episode and
    costs reward when the task asks for it."""
    if core.battery is None:
        return
    _power(core, core._all_lanes, core.spec.control_period_s)
    depleted = core.battery.unmet_j > 0
    w = core.power_opts.get("depletion_penalty", 0.0)
    if w:
        core.reward[depleted] -= w
        core.stats[depleted, 0] -= w
    if core.power_opts.get("terminate_on_depletion"):
        core.terminated |= depleted


_FLUX_AU2 = SOLAR_IRRADIANCE_1AU_W_M2 * AU_M * AU_M


@njit(cache=True)
def _power_lanes(lanes, inf, sun_i, r_i, power_w, normal_b, area_eff_m2, prm, dt_s, energy_j,
                 solar_w, load_w, battery_w, spilled_j, unmet_j):
    """The lanes' generated power (period-end info row: Sun direction, illuminated
    fraction; flux at the Sun distance) and, for dt_s > 0, one battery step."""
    for i in range(lanes.shape[0]):
        n = lanes[i]
        d0, d1, d2 = sun_i[n, 0] - r_i[n, 0], sun_i[n, 1] - r_i[n, 1], sun_i[n, 2] - r_i[n, 2]
        flux = _FLUX_AU2 / (d0 * d0 + d1 * d1 + d2 * d2)
        g = solar_power_k(normal_b, area_eff_m2, inf[n, K.I_SUN_B:K.I_SUN_B + 3], flux,
                          inf[n, K.I_SUN_FRACTION])
        load = prm[0] + power_w[n]
        solar_w[n], load_w[n] = g, load
        if dt_s > 0.0:
            e, b, s, u = battery_step_k(energy_j[n], g, load, dt_s, prm[1], prm[2], prm[3],
                                        prm[4], prm[5], prm[6])
            energy_j[n], battery_w[n], spilled_j[n], unmet_j[n] = e, b, s, u


def _power(core: BatchCore, lanes: np.ndarray, dt_s: float) -> None:
    normal_b, area_eff, prm = core._power_arrays
    _power_lanes(lanes, core.inf, core.state.sun_i, core.state.r_i, core.power_w, normal_b,
                 area_eff, prm, float(dt_s), *core.battery)


# ------------------------------------------------------------------------------ info
def info_lane(core: BatchCore, k: int, d: dict[str, Any]) -> None:
    """Add lane k's power and fault keys to its info dict."""
    if core.battery is not None:
        bl, c = core.battery, core.power_cfg.battery.capacity_j
        d["battery_soc"] = float(bl.energy_j[k] / c)
        d["solar_power_w"] = float(bl.solar_power_w[k])
        d["load_power_w"] = float(bl.load_power_w[k])
        d["battery_power_w"] = float(bl.battery_power_w[k])
        d["power_depleted"] = bool(bl.unmet_j[k] > 0)
    if core.faults is not None:
        d["faults_active"] = int(core.faults.n_active[k])


def info_batch(core: BatchCore, d: dict[str, Any]) -> None:
    """The batched form of :func:`info_lane` (masks added by the caller)."""
    if core.battery is not None:
        bl, c = core.battery, core.power_cfg.battery.capacity_j
        d["battery_soc"] = bl.energy_j / c
        d["solar_power_w"] = bl.solar_power_w.copy()
        d["load_power_w"] = bl.load_power_w.copy()
        d["battery_power_w"] = bl.battery_power_w.copy()
        d["power_depleted"] = bl.unmet_j > 0
    if core.faults is not None:
        d["faults_active"] = core.faults.n_active.astype(np.int64)
