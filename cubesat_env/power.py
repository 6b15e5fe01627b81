"""Electrical power: faceted solar panels, a battery, loads, and orbit-average budgets.

Model (SI inside: W, J, m^2; the YAML gives the capacity in Wh and says so), per spacecraft:

* **Panels** (body-mounted or deployed, each a flat facet fixed in body axes): facet k has a
  cell area ``A_k`` [m^2], an outward normal ``n_k`` (body axes, unit) and an efficiency
  ``eta_k`` (cell x packing x MPPT: the electrical power delivered per W of sunlight on the
  area). With ``s_b`` the unit vector to the Sun in body axes, ``nu`` the illuminated fraction
  of the solar disc (:mod:`cubesat_env.eclipse`) and ``S = S0 (AU / d)^2`` the irradiance at
  the Sun distance d (``S0`` = 1361 W/m^2,
  :data:`cubesat_env.radiation.SOLAR_IRRADIANCE_1AU_W_M2`)::

      P_gen = S nu sum_k eta_k A_k max(0, n_k . s_b)                               [W]

  Self-shadowing (one facet shading another, e.g. a deployed wing shading a body face) and
  the albedo and Earth-infrared input are ignored; cell temperature and degradation enter only
  through ``eta_k``.
* **Loads**: ``P_load = base_load_w + P_coils + P_wheels``, the actuators' own mean
  electrical power over the step (magnetorquers: resistive ``i^2 R``,
  :mod:`cubesat_env.actuators.magnetorquers`; wheels: ``|u w| / eta + k_cu u^2 + P_idle``,
  :mod:`cubesat_env.actuators.wheels`).
* **Battery** of capacity ``C`` [J] holding the energy ``E``; state of charge ``soc = E / C``
  kept in ``[soc_min, soc_max]``. With powers held constant over a step of ``dt`` and
  ``P_net = P_gen - P_load``:

  - ``P_net >= 0`` (charging): ``P_in = min(P_net, max_charge_power_w)``;
    ``E += eta_c P_in dt``, stopped at ``soc_max C``; the rest of ``P_net dt`` is shunted
    (``spilled_j``).
  - ``P_net < 0`` (discharging): the battery delivers ``P_out = min(-P_net,
    max_discharge_power_w)``, ``E -= P_out dt / eta_d``, stopped at ``soc_min C``; the load
    energy it could not deliver is ``unmet_j`` (> 0: the bus is *depleted*).

  The step is exact for constant powers (the energy is linear in time until a limit, then
  constant).

Analytic budgets (used by the tests as the independent reference and by users for sizing):
:func:`eclipse_fraction_circular` (cylindrical shadow, circular orbit, from the beta angle),
:func:`critical_beta_rad`, :func:`mean_tumbling_area_m2` (Cauchy: the mean projected area of a
convex body over uniformly distributed directions is a quarter of its surface area; with
self-shadowing ignored every facet contributes ``A_k / 4`` whatever the shape).

Layers: lane kernels :func:`solar_power_k`, :func:`battery_step_k` (no validation), batched
:func:`power_step_batch`, and the NumPy API :func:`solar_power`, :func:`battery_step` on a
validated :class:`PowerConfig`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .constants import AU_M, R_EARTH_EQ_M
from .radiation import SOLAR_IRRADIANCE_1AU_W_M2

__all__ = [
    "WH_J",
    "SolarPanel",
    "BatteryConfig",
    "PowerConfig",
    "solar_power_k",
    "battery_step_k",
    "power_step_batch",
    "solar_flux_w_m2",
    "solar_power",
    "battery_step",
    "BatteryStep",
    "eclipse_fraction_circular",
    "critical_beta_rad",
    "mean_tumbling_area_m2",
]

#: Joules per watt-hour.
WH_J = 3600.0


# ------------------------------------------------------------------------------ kernels
@njit(cache=True)
def solar_power_k(normal_b, area_eff_m2, sun_b, flux_w_m2, nu):
    """Generated power [W] of F facets: normal_b (F, 3) unit, area_eff_m2 (F,) = eta_k A_k,
    sun_b (3,) unit vector to the Sun in body axes, flux [W/m^2], nu illuminated fraction."""
    p = 0.0
    for k in range(normal_b.shape[0]):
        c = normal_b[k, 0] * sun_b[0] + normal_b[k, 1] * sun_b[1] + normal_b[k, 2] * sun_b[2]
        if c > 0.0:
            p += area_eff_m2[k] * c
    return p * flux_w_m2 * nu


@njit(cache=True)
def battery_step_k(energy_j, gen_w, load_w, dt_s, eta_c, eta_d, charge_max_w, discharge_max_w,
                   e_min_j, e_max_j):
    """One battery step at constant powers (module docstring).

    Returns (energy_j, battery_w, spilled_j, unmet_j): the new stored energy [J], the mean
    rate of change of the stored energy [W] (> 0 charging), the generated energy shunted [J]
    and the load energy not delivered [J]."""
    net = gen_w - load_w
    spilled = 0.0
    unmet = 0.0
    if net >= 0.0:
        p_in = min(net, charge_max_w)
        d_e = min(eta_c * p_in * dt_s, max(e_max_j - energy_j, 0.0))
        spilled = net * dt_s - d_e / eta_c
        e_new = energy_j + d_e
    else:
        demand = -net
        p_out = min(demand, discharge_max_w)
        d_e = min(p_out * dt_s / eta_d, max(energy_j - e_min_j, 0.0))
        unmet = demand * dt_s - d_e * eta_d
        e_new = energy_j - d_e
        d_e = -d_e
    return e_new, d_e / dt_s, max(spilled, 0.0), max(unmet, 0.0)


@njit(cache=True)
def _solar_power_batch(normal_b, area_eff_m2, sun_b, flux_w_m2, nu, out):
    for n in range(sun_b.shape[0]):
        out[n] = solar_power_k(normal_b, area_eff_m2, sun_b[n], flux_w_m2[n], nu[n])


@njit(cache=True)
def power_step_batch(normal_b, area_eff_m2, sun_b, flux_w_m2, nu, load_w, dt_s, eta_c, eta_d,
                     charge_max_w, discharge_max_w, e_min_j, e_max_j, energy_j, gen_w,
                     battery_w, spilled_j, unmet_j):
    """N lanes (one panel set shared): sun_b (N, 3), flux_w_m2, nu, load_w (N,); energy_j
    (N,) updated in place; gen_w, battery_w, spilled_j, unmet_j (N,) written."""
    for n in range(sun_b.shape[0]):
        g = solar_power_k(normal_b, area_eff_m2, sun_b[n], flux_w_m2[n], nu[n])
        e, b, s, u = battery_step_k(energy_j[n], g, load_w[n], dt_s, eta_c, eta_d, charge_max_w,
                                    discharge_max_w, e_min_j, e_max_j)
        energy_j[n], gen_w[n], battery_w[n], spilled_j[n], unmet_j[n] = e, g, b, s, u


# ------------------------------------------------------------------------------ configs
def _number(owner: str, name: str, v: Any, lo: float, hi: float, lo_open: bool = False,
            allow_inf: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{owner}{name}: expected a number, got {v!r}")
    v = float(v)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{owner}{name}: must be finite, got {v}")
    if v < lo or v > hi or (lo_open and v == lo):
        left = "(" if lo_open else "["
        raise ValueError(f"{owner}{name}: = {v:g} outside the allowed range {left}{lo:g}, {hi:g}]")
    return v


@dataclass(frozen=True)
class SolarPanel:
    """One flat facet of cells: area_m2 [m^2] of cells, normal_b (3,) outward unit normal in
    body axes, efficiency in (0, 1] (electrical W per W of sunlight on the cells); deployable
    is a label (a deployed wing is a facet fixed in body axes like a body panel)."""

    area_m2: float
    normal_b: ArrayLike
    efficiency: float
    deployable: bool = False
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "area_m2", _number("", "area_m2", self.area_m2, 0.0, 100.0,
                                                    lo_open=True))
        object.__setattr__(self, "efficiency", _number("", "efficiency", self.efficiency, 0.0,
                                                       1.0, lo_open=True))
        try:
            n = np.asarray(self.normal_b, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"normal_b: expected 3 numbers, got {self.normal_b!r}") from None
        if n.shape != (3,) or not np.all(np.isfinite(n)):
            raise ValueError(f"normal_b: expected 3 finite numbers, got {self.normal_b!r}")
        norm = float(np.linalg.norm(n))
        if abs(norm - 1.0) > 1e-6:
            raise ValueError(f"normal_b: {n.tolist()} is not a unit vector (|n| = {norm:.9g}; "
                             "allowed | |n| - 1 | <= 1e-6)")
        object.__setattr__(self, "normal_b", n / norm)
        if not isinstance(self.deployable, bool):
            raise ValueError(f"deployable: expected true or false, got {self.deployable!r}")
        object.__setattr__(self, "name", str(self.name))


@dataclass(frozen=True)
class BatteryConfig:
    """capacity_wh [Wh] (``capacity_j`` in J); charge_efficiency and discharge_efficiency in
    (0, 1]; max_charge_power_w and max_discharge_power_w [W] (inf: no limit); soc_min <=
    initial_soc <= soc_max in [0, 1]."""

    capacity_wh: float
    charge_efficiency: float = 0.95
    discharge_efficiency: float = 0.95
    max_charge_power_w: float = math.inf
    max_discharge_power_w: float = math.inf
    soc_min: float = 0.0
    soc_max: float = 1.0
    initial_soc: float = 1.0

    def __post_init__(self) -> None:
        rules = {"capacity_wh": (0.0, 1e5, True, False),
                 "charge_efficiency": (0.0, 1.0, True, False),
                 "discharge_efficiency": (0.0, 1.0, True, False),
                 "max_charge_power_w": (0.0, math.inf, True, True),
                 "max_discharge_power_w": (0.0, math.inf, True, True),
                 "soc_min": (0.0, 1.0, False, False), "soc_max": (0.0, 1.0, True, False),
                 "initial_soc": (0.0, 1.0, False, False)}
        for name, (lo, hi, lo_open, inf) in rules.items():
            object.__setattr__(self, name, _number("", name, getattr(self, name), lo, hi,
                                                   lo_open, inf))
        if self.soc_min >= self.soc_max:
            raise ValueError(f"soc_min: = {self.soc_min:g} must be below soc_max = "
                             f"{self.soc_max:g}")
        if not self.soc_min <= self.initial_soc <= self.soc_max:
            raise ValueError(f"initial_soc: = {self.initial_soc:g} outside [soc_min, soc_max] = "
                             f"[{self.soc_min:g}, {self.soc_max:g}]")

    @property
    def capacity_j(self) -> float:
        """Capacity [J]."""
        return self.capacity_wh * WH_J


@dataclass(frozen=True)
class PowerConfig:
    """The power system of one spacecraft: panels (tuple of :class:`SolarPanel`), battery
    (:class:`BatteryConfig`) and base_load_w [W], the load besides the actuators (computer,
    radio receiver, sensors, heaters)."""

    panels: tuple[SolarPanel, ...]
    battery: BatteryConfig
    base_load_w: float = 0.0

    def __post_init__(self) -> None:
        if not self.panels:
            raise ValueError("panels: at least one panel is needed")
        object.__setattr__(self, "panels", tuple(self.panels))
        object.__setattr__(self, "base_load_w", _number("", "base_load_w", self.base_load_w,
                                                        0.0, 1e4))

    @property
    def normal_b(self) -> NDArray[np.float64]:
        """(F, 3) facet normals in body axes."""
        return np.array([p.normal_b for p in self.panels])

    @property
    def area_eff_m2(self) -> NDArray[np.float64]:
        """(F,) eta_k A_k [m^2]."""
        return np.array([p.efficiency * p.area_m2 for p in self.panels])

    @property
    def cell_area_m2(self) -> float:
        """Total cell area [m^2]."""
        return float(sum(p.area_m2 for p in self.panels))

    @classmethod
    def from_dict(cls, data: Any, where: str = "power") -> PowerConfig:
        """Build from a YAML mapping (``panels`` list, ``battery`` mapping, ``base_load_w``);
        ValueError reading ``<key.path>: <reason>`` (the config layer adds the file)."""
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a mapping, got {data!r}")
        unknown = sorted(set(data) - {"panels", "battery", "base_load_w"})
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: "
                             "['base_load_w', 'battery', 'panels']")
        raw = data.get("panels")
        if not isinstance(raw, list) or not raw:
            raise ValueError(f"{where}.panels: expected a non-empty list of panel mappings, got "
                             f"{raw!r}")
        panels = [_build(SolarPanel, p, f"{where}.panels[{i}]") for i, p in enumerate(raw)]
        if "battery" not in data:
            raise ValueError(f"{where}.battery: required key is missing")
        battery = _build(BatteryConfig, data["battery"], f"{where}.battery")
        try:
            return cls(tuple(panels), battery, data.get("base_load_w", 0.0))
        except ValueError as e:
            raise ValueError(f"{where}.{e}") from None


def _build(cls: type, data: Any, where: str) -> Any:
    import dataclasses

    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping, got {data!r}")
    allowed = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    try:
        return cls(**data)
    except TypeError as e:
        raise ValueError(f"{where}: {e}") from None
    except ValueError as e:
        raise ValueError(f"{where}.{e}") from None


# ------------------------------------------------------------------------------ NumPy API
def solar_flux_w_m2(r_i: ArrayLike, sun_i: ArrayLike) -> float | NDArray[np.float64]:
    """Solar irradiance [W/m^2] at ECI positions r_i (..., 3) [m] for the geocentric Sun
    position sun_i (..., 3) [m]: S0 (AU / |sun_i - r_i|)^2."""
    d = np.asarray(sun_i, dtype=np.float64) - np.asarray(r_i, dtype=np.float64)
    return (SOLAR_IRRADIANCE_1AU_W_M2 * AU_M**2 / np.sum(d * d, axis=-1))[()]


def solar_power(config: PowerConfig, sun_b: ArrayLike,
                flux_w_m2: ArrayLike = SOLAR_IRRADIANCE_1AU_W_M2,
                nu: ArrayLike = 1.0) -> float | NDArray[np.float64]:
    """Generated power [W], shape (...), for unit Sun directions sun_b (..., 3) in body axes,
    irradiance flux_w_m2 [W/m^2] and illuminated fraction nu (broadcast against sun_b's
    leading axes)."""
    s = np.asarray(sun_b, dtype=np.float64)
    if s.ndim == 0 or s.shape[-1] != 3 or not np.all(np.isfinite(s)):
        raise ValueError(f"sun_b must be finite with shape (..., 3), got {s.shape}")
    if np.any(np.abs(np.linalg.norm(s, axis=-1) - 1.0) > 1e-6):
        raise ValueError("sun_b must be unit vectors")
    nu_a = np.asarray(nu, dtype=np.float64)
    if np.any((nu_a < 0) | (nu_a > 1)):
        raise ValueError("nu must be in [0, 1]")
    flux = np.asarray(flux_w_m2, dtype=np.float64)
    if np.any(~np.isfinite(flux) | (flux < 0)):
        raise ValueError("flux_w_m2 must be finite and >= 0")
    shape = np.broadcast_shapes(s.shape[:-1], nu_a.shape, flux.shape)
    s_f = np.ascontiguousarray(np.broadcast_to(s, (*shape, 3))).reshape(-1, 3)
    nu_f = np.ascontiguousarray(np.broadcast_to(nu_a, shape)).reshape(-1)
    fl_f = np.ascontiguousarray(np.broadcast_to(flux, shape)).reshape(-1)
    out = np.empty(s_f.shape[0])
    _solar_power_batch(config.normal_b, config.area_eff_m2, s_f, fl_f, nu_f, out)
    return out.reshape(shape)[()]


class BatteryStep(dict):
    """Result of :func:`battery_step`: energy_j, soc, battery_w, spilled_j, unmet_j arrays."""


def battery_step(config: PowerConfig, energy_j: ArrayLike, gen_w: ArrayLike, load_w: ArrayLike,
                 dt_s: float) -> BatteryStep:
    """One battery step (module docstring) for arrays of energies [J], generated and load
    powers [W] held over dt_s [s] (broadcast together)."""
    if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0):
        raise ValueError(f"dt_s must be a finite number > 0, got {dt_s!r}")
    b = config.battery
    e, g, lo = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64)
                                     for x in (energy_j, gen_w, load_w)))
    for name, a in (("energy_j", e), ("gen_w", g), ("load_w", lo)):
        if not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ValueError(f"{name} must be finite and >= 0")
    shape = e.shape
    flat = [np.ascontiguousarray(a).reshape(-1).copy() for a in (e, g, lo)]
    out = [np.empty(flat[0].size) for _ in range(3)]
    c = b.capacity_j
    for n in range(flat[0].size):
        en, bw, sp, un = battery_step_k(flat[0][n], flat[1][n], flat[2][n], float(dt_s),
                                        b.charge_efficiency, b.discharge_efficiency,
                                        b.max_charge_power_w, b.max_discharge_power_w,
                                        b.soc_min * c, b.soc_max * c)
        flat[0][n], out[0][n], out[1][n], out[2][n] = en, bw, sp, un
    r = BatteryStep(energy_j=flat[0].reshape(shape), battery_w=out[0].reshape(shape),
                    spilled_j=out[1].reshape(shape), unmet_j=out[2].reshape(shape))
    r["soc"] = r["energy_j"] / c
    return r


# ------------------------------------------------------------------------------ budgets
def critical_beta_rad(alt_m: float) -> float:
    """Beta angle [rad] above which a circular orbit of altitude alt_m [m] (above the
    equatorial radius) has no eclipse (cylindrical shadow): asin(R / (R + h))."""
    return math.asin(R_EARTH_EQ_M / (R_EARTH_EQ_M + alt_m))


def eclipse_fraction_circular(alt_m: float, beta_rad: ArrayLike) -> float | NDArray[np.float64]:
    """Fraction of a circular orbit's period spent in the cylindrical shadow, for the beta
    angle (Sun above the orbit plane) beta_rad [rad]:

        f = acos( sqrt(h^2 + 2 R h) / ((R + h) cos beta) ) / pi   for |beta| < beta*, else 0

    (the standard cylindrical-shadow relation, e.g. S. Rickman, NASA TFAWS short course
    "Introduction to On-Orbit Thermal Environments"). R = R_EARTH_EQ_M, h = alt_m; no
    penumbra, a spherical Earth."""
    r = R_EARTH_EQ_M + alt_m
    b = np.abs(np.asarray(beta_rad, dtype=np.float64))
    lit = b >= critical_beta_rad(alt_m)
    cos_b = np.where(lit, 1.0, np.cos(b))
    c = np.sqrt(alt_m * alt_m + 2.0 * R_EARTH_EQ_M * alt_m) / (r * cos_b)
    f = np.where(lit, 0.0, np.arccos(np.clip(c, -1.0, 1.0)) / np.pi)
    return f[()]


def mean_tumbling_area_m2(config: PowerConfig) -> float:
    """Mean over uniformly distributed Sun directions of sum_k eta_k A_k max(0, n_k . s):
    sum_k eta_k A_k / 4 (each facet: the mean of max(0, cos) over the sphere is 1/4)."""
    return float(np.sum(config.area_eff_m2)) / 4.0
