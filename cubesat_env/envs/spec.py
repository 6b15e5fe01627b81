"""Resolve a configuration (spacecraft, orbit, task) into a :class:`TaskConfig` of validated
values and component configs; all checking happens here, once, at construction.

The task's keys, ranges, hardware and reward terms come from its declaration in
:mod:`cubesat_env.tasks`. (A ``TaskConfig`` is what one env instance runs; Gymnasium's
``EnvSpec`` is the registration of an id: ``env.spec``.)"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any

import numpy as np

from ..actuators import MagnetorquerConfig, ReactionWheelConfig
from ..atmosphere import ATMOSPHERE_MODELS
from ..config import SENSOR_CONFIGS, ConfigError, Section, component, deep_merge, inertia_matrix
from ..config import load_section as _load
from ..constants import WGS84_A_M
from ..control.targets import TARGET_GROUND, TARGETS
from ..disturbances import DISTURBANCE_FLAGS, Facets, box_facets
from ..eclipse import SHADOW_MODELS
from ..faults import FaultConfig
from ..gravity import GRAVITY_MODELS
from ..magnetic import MAG_MODELS
from ..power import PowerConfig
from ..tasks import TASKS, TaskDef
from ..tasks import mission as _mission_task
from ..tasks import pointing as _pointing_task
from ..timescale import jd_from_datetime
from . import limits
from .kernels import MAX_COILS, MAX_WHEELS

OBSERVATION_SOURCES = ("estimate", "sensors", "truth")
#: the names of control.targets' kind codes, indexed by code (info "target" = TARGET_KINDS[code])
TARGET_KINDS = tuple(sorted(TARGETS, key=TARGETS.__getitem__))
if [TARGETS[k] for k in TARGET_KINDS] != list(range(len(TARGETS))):
    raise ImportError(f"control.targets.TARGETS codes must be 0..{len(TARGETS) - 1}: {TARGETS}")
#: every target kind, indexed by code: TARGET_KINDS (drawn by the pointing and mission tasks)
#: and "ground" (control.targets.TARGET_GROUND: the ground-target task's site)
TARGET_KIND_CODES = TARGET_KINDS + ("ground",)
if TARGET_KIND_CODES.index("ground") != TARGET_GROUND:
    raise ImportError("control.targets.TARGET_GROUND must follow the TARGETS codes")
#: vector keys of the ground-target task: name -> default (a body axis, normalised)
GROUND_AXES = {"instrument_axis_b": (0.0, 0.0, 1.0), "secondary_axis_b": (0.0, 1.0, 0.0)}
#: The models' common validity [UTC Julian date]: 2000-01-01 .. 2030-01-01 (IGRF-14 ends in
#: 2030, its predictive secular variation starting in 2025; the Sun and Moon ephemerides hold
#: over 1800-2050 and are verified over 2000-2050). Every episode lies inside it.
SIM_JD_UTC_MIN = 2451544.5
SIM_JD_UTC_MAX = 2462502.5
#: Lowest altitude above the equatorial radius of an orbit's perigee or a reset position [m].
MIN_ALTITUDE_M = 100e3
#: Largest rotation per physics step [rad] (a quarter turn): the fastest rate an episode can
#: reach times physics_dt_s stays below it, so the RK4 step resolves the rotation (its
#: kinematic error per step, ~(w dt)^5 / 3840, is ~2.5e-3 rad there).
MAX_TURN_PER_STEP_RAD = math.pi / 2
#: the spacecraft section a task's ``actuators`` name -> the SpacecraftSpec field holding it
_ACTUATOR_FIELDS = {"magnetorquers": "magnetorquers", "reaction_wheels": "wheels"}


@dataclass(frozen=True)
class SpacecraftSpec:
    name: str
    mass_kg: float
    inertia_b: np.ndarray  # (3, 3) total, wheels locked
    facets: Facets
    residual_dipole_am2: np.ndarray
    magnetorquers: MagnetorquerConfig | None
    wheels: ReactionWheelConfig | None
    sensors: dict[str, Any]  # name -> sensor config dataclass (star_tracker: one or a tuple)
    power: PowerConfig | None = None  # the ``power:`` section (cubesat_env.power)
    faults: FaultConfig | None = None  # the ``faults:`` section (cubesat_env.faults)
    eddy_current_k_m4_ohm: float = 0.0  # eddy-current damping k_e [m^4/Ohm] (disturbances.py)


@dataclass(frozen=True)
class OrbitSpec:
    alt_km: float
    ecc: float
    inc_deg: float
    raan_deg: float
    argp_deg: float
    true_anom_deg: float
    epoch_jd_utc: float
    randomize_raan: bool
    randomize_anomaly: bool
    epoch_spread_days: float


@dataclass(frozen=True)
class TaskConfig:
    """The validated configuration of one env instance: the task's name, the spacecraft, the
    orbit, the space-environment models (the task file's ``environment:`` section), the
    timing, the observation source, the task's numbers (``params``, keys of its
    :class:`~cubesat_env.tasks.TaskDef`), its reward weights, its targets and where each
    section came from."""

    task: str
    spacecraft: SpacecraftSpec
    orbit: OrbitSpec
    models: dict[str, Any]
    control_period_s: float
    physics_dt_s: float
    max_episode_s: float
    observation_source: str
    params: dict[str, Any] = field(default_factory=dict)  # task-specific numbers and flags
    targets: tuple[str, ...] = ("inertial",)
    sources: dict[str, str] = field(default_factory=dict)
    reward_weights: dict[str, float] = field(default_factory=dict)  # term name -> weight
    #: the task's ``power:`` options: enabled, terminate_on_depletion, observe
    power: dict[str, Any] = field(default_factory=dict)

    @property
    def obs_switches(self) -> dict[str, bool]:
        """The optional observation groups' keys (``TaskDef.obs_groups``) -> on."""
        return {"obs_error_features": bool(self.params.get("obs_error_features", False)),
                "obs_last_action": bool(self.params.get("obs_last_action", False)),
                "power.observe": bool(self.power.get("observe", False))}

    @property
    def obs_layout(self) -> dict[str, slice]:
        """name -> slice of every field of this env's observation (the task's declared
        fields, then the optional groups switched on), for its spacecraft's wheel and coil
        counts: what the baselines read (never fixed column numbers)."""
        td, sc = self.task_def, self.spacecraft
        n_w = (sc.wheels.axes_b.shape[0]
               if sc.wheels is not None and "reaction_wheels" in td.actuators else 0)
        n_c = sc.magnetorquers.n_coils if "magnetorquers" in td.actuators else 0
        return td.obs_layout(n_w, n_c, self.obs_switches)

    @property
    def n_substeps(self) -> int:
        return int(round(self.control_period_s / self.physics_dt_s))

    @property
    def task_def(self) -> TaskDef:
        """The task's declaration (:mod:`cubesat_env.tasks`)."""
        return TASKS[self.task]


def _spacecraft(data: dict, source: str) -> SpacecraftSpec:
    s = Section(data, source, "spacecraft")
    name = str(s.raw("name", "custom"))
    mass = s.number("mass_kg", lo=0.0, lo_open=True, hi=limits.RANGES["mass_kg"][1])
    inertia = inertia_matrix(s, "inertia_kgm2")
    size = s.vector("size_m", 3)
    if np.any(size <= 0) or np.any(size > 10):
        raise s.error("size_m", f"edges must be in (0, 10] m, got {size.tolist()}")
    com = s.vector("com_offset_m", 3, (0.0, 0.0, 0.0))
    if np.any(np.abs(com) > size / 2):
        raise s.error("com_offset_m", "centre of mass must lie inside the box")
    cd = s.number("cd", 2.2, lo=0.0, hi=10.0)
    rho_s = s.number("rho_s", 0.0, lo=0.0, hi=1.0)
    rho_d = s.number("rho_d", 0.0, lo=0.0, hi=1.0)
    if rho_s + rho_d > 1.0:
        raise s.error("rho_d", f"rho_s + rho_d = {rho_s + rho_d} must be <= 1")
    m_res = s.vector("residual_dipole_am2", 3, (0.0, 0.0, 0.0))
    eddy_k = s.number("eddy_current_k_m4_ohm", 0.0, lo=0.0, hi=100.0)
    mtq = component(s.sub("magnetorquers"), MagnetorquerConfig) if s.has("magnetorquers") else None
    rw = component(s.sub("reaction_wheels"), ReactionWheelConfig) if s.has(
        "reaction_wheels") else None
    sens = s.sub("sensors")
    sensors = {}
    for key in list(sens.data):
        if key not in SENSOR_CONFIGS:
            raise ConfigError(f"{source}: spacecraft.sensors: unknown sensor {key!r}; allowed: "
                              f"{sorted(SENSOR_CONFIGS)}")
        raw = sens.data[key]
        if key == "star_tracker" and isinstance(raw, list):
            # several heads: a list of star tracker sections
            if not raw or len(raw) > 4:
                raise sens.error(key, f"expected 1 to 4 heads, got {len(raw)}")
            if not all(isinstance(h, dict) for h in raw):
                raise sens.error(key, "each head must be a mapping of star tracker keys")
            heads = tuple(component(Section(h, source, f"{sens.key(key)}[{i}]"),
                                    SENSOR_CONFIGS[key]) for i, h in enumerate(raw))
            sensors[key] = heads if len(heads) > 1 else heads[0]
        else:
            sensors[key] = component(sens.sub(key), SENSOR_CONFIGS[key])
        sens.used.add(key)
    power = None
    if s.has("power"):
        try:
            power = PowerConfig.from_dict(s.raw("power"), "spacecraft.power")
        except ValueError as e:
            raise ConfigError(f"{source}: {e}") from None
    faults = None
    if s.has("faults") and s.raw("faults") is not None:
        try:
            faults = FaultConfig.from_dict(s.raw("faults"), "spacecraft.faults")
        except ValueError as e:
            raise ConfigError(f"{source}: {e}") from None
    s.used.add("faults")
    s.finish()
    facets = box_facets(size, com, cd=cd, rho_s=rho_s, rho_d=rho_d)
    spec = SpacecraftSpec(name, mass, inertia, facets, m_res, mtq, rw, sensors, power,
                          faults, eddy_k)
    limits.check_spacecraft(spec, source)
    return spec


def _orbit(data: dict, source: str) -> OrbitSpec:
    s = Section(data, source, "orbit")
    alt = s.number("alt_km", lo=150.0, hi=40000.0)
    ecc = s.number("ecc", 0.0, lo=0.0, hi=0.9)
    if (WGS84_A_M + alt * 1e3) * (1 - ecc) < WGS84_A_M + MIN_ALTITUDE_M:
        ecc_max = 1 - (WGS84_A_M + MIN_ALTITUDE_M) / (WGS84_A_M + alt * 1e3)
        raise s.error("ecc", f"perigee would be below {MIN_ALTITUDE_M / 1e3:g} km: ecc in "
                             f"[0, {ecc_max:.6g}] at alt_km = {alt:g}")
    epoch = s.raw("epoch_utc", "2025-03-20T12:00:00")
    try:
        dt = datetime.fromisoformat(str(epoch).replace("Z", "+00:00"))
    except ValueError:
        raise s.error("epoch_utc", f"not an ISO date-time: {epoch!r}") from None
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=timezone.utc)
    jd = jd_from_datetime(dt)
    if not SIM_JD_UTC_MIN <= jd < SIM_JD_UTC_MAX:
        raise s.error("epoch_utc", f"{epoch!s} outside 2000-01-01 .. 2030-01-01 UTC (IGRF-14 and "
                                   "the ephemerides' validity)")
    spec = OrbitSpec(alt, ecc, s.number("inc_deg", lo=0.0, hi=180.0),
                     s.number("raan_deg", 0.0, lo=-360.0, hi=360.0),
                     s.number("argp_deg", 0.0, lo=-360.0, hi=360.0),
                     s.number("true_anom_deg", 0.0, lo=-360.0, hi=360.0), jd,
                     s.flag("randomize_raan", True), s.flag("randomize_anomaly", True),
                     s.number("epoch_spread_days", 365.0, lo=0.0, hi=1500.0))
    s.finish()
    return spec


def _models(s: Section) -> dict[str, Any]:
    m = {
        "gravity": s.choice("gravity", GRAVITY_MODELS, "j2"),
        "magnetic": s.choice("magnetic", MAG_MODELS, "igrf"),
        "shadow": s.choice("shadow", SHADOW_MODELS, "conical"),
        "atmosphere": s.choice("atmosphere", ATMOSPHERE_MODELS, "exponential"),
    }
    dist = s.raw("disturbances", "all")
    known = sorted(DISTURBANCE_FLAGS) + ["all", "none"]
    names = [dist] if isinstance(dist, str) else dist
    if not isinstance(names, list) or not all(isinstance(d, str) for d in names):
        raise s.error("disturbances", f"= {dist!r}: expected a name or a list of names of "
                                      f"{known}")
    for d in names:
        if d not in known:
            raise s.error("disturbances", f"{d!r} is not one of {known}")
    m["disturbances"] = dist
    s.finish()
    return m


#: task name -> its numeric keys: (default, lo, hi) (declared by the task modules)
TASK_NUMBERS: dict[str, dict[str, tuple[float, float, float]]] = {
    name: t.numbers for name, t in TASKS.items()}
#: task name -> its flags: name -> default (the error features, envs/error_terms.py)
TASK_FLAGS: dict[str, dict[str, bool]] = {"pointing": _pointing_task.FLAGS,
                                          "mission": _mission_task.FLAGS}
#: task name -> its choices: name -> (default, allowed values); the inertial target's roll
#: (control/target_roll.py; the mission keeps the uniformly drawn roll by default)
TASK_CHOICES: dict[str, dict[str, tuple[str, tuple[str, ...]]]] = {
    "pointing": _pointing_task.CHOICES,
    "mission": {"target_roll": ("random", _pointing_task.TARGET_ROLLS)}}
#: old spellings of reward weights, still accepted: old key -> term (task.reward.<term>)
WEIGHT_ALIASES = {"effort_weight": "effort", "reward_log_error_weight": "log_error"}
EFFORT_ALIAS = "effort_weight"


def _effort_alias(data: dict | None, source: str) -> dict | None:
    """A task mapping with an old weight key (``effort_weight``, ``reward_log_error_weight``)
    moved to ``reward.<term>``, before the file and the overrides merge (so either spelling in
    the overrides replaces either in the file); ConfigError if one mapping spells both."""
    if not isinstance(data, dict) or not WEIGHT_ALIASES.keys() & data.keys():
        return data
    out = dict(data)
    reward = out.get("reward", {})
    if not isinstance(reward, dict):
        return data  # the reward section's own check names it
    reward = dict(reward)
    for old, term in WEIGHT_ALIASES.items():
        if old not in out:
            continue
        if term in reward:
            raise ConfigError(f"{source}: task.{old}: given twice, with task.reward.{term} "
                              f"({old} is its old name): keep one")
        reward[term] = out.pop(old)
    out["reward"] = reward
    return out


#: the old spelling of the depletion term's weight, still accepted: task.power.<key>
DEPLETION_ALIAS = "depletion_penalty"


def _depletion_alias(data: dict | None, source: str) -> dict | None:
    """A task mapping with ``power.depletion_penalty`` (the old key) moved to
    ``reward.depletion``, before the file and the overrides merge; ConfigError if one mapping
    spells both."""
    if not isinstance(data, dict) or not isinstance(data.get("power"), dict) or (
            DEPLETION_ALIAS not in data["power"]):
        return data
    reward = data.get("reward", {})
    if not isinstance(reward, dict):
        return data  # the reward section's own check names it
    if "depletion" in reward:
        raise ConfigError(f"{source}: task.power.{DEPLETION_ALIAS}: given twice, with "
                          f"task.reward.depletion ({DEPLETION_ALIAS} is its old name): keep one")
    power = dict(data["power"])
    out = dict(data, power=power, reward=dict(reward, depletion=power.pop(DEPLETION_ALIAS)))
    return out


def _reward_weights(t: Section, task: TaskDef) -> dict[str, float]:
    """The weight of each reward term: the task's ``reward:`` mapping (term name -> weight in
    [0, max_weight]) over the declared defaults."""
    weights = task.reward_weights
    terms = {r.name: r for r in task.reward}
    r = t.sub("reward")
    for name in list(r.data):
        if name not in terms:
            raise r.error(name, f"unknown reward term; the {task.name} task's terms: "
                                f"{list(terms)}")
        weights[name] = r.number(name, lo=0.0, hi=terms[name].max_weight)
    r.finish()
    return weights


def _check_consistency(t: Section, task: str, p: dict[str, float], dt: float, max_s: float,
                       orbit: OrbitSpec, orbit_source: str) -> None:
    """Cross-key rules of a task: thresholds in order, the fastest rate an episode reaches
    resolved by the physics step, every episode inside the models' validity."""
    fail = p["failure_rate_deg_s"]
    if p["initial_rate_max_deg_s"] >= fail:
        raise t.error("initial_rate_max_deg_s", f"= {p['initial_rate_max_deg_s']:g} must be "
                                                f"below failure_rate_deg_s = {fail:g}: an "
                                                "allowed range [0, failure_rate_deg_s)")
    if "success_rate_deg_s" in p and p["success_rate_deg_s"] >= fail:
        raise t.error("success_rate_deg_s", f"= {p['success_rate_deg_s']:g} must be below "
                                            f"failure_rate_deg_s = {fail:g}: an allowed range "
                                            "(0, failure_rate_deg_s)")
    fail_max = math.degrees(MAX_TURN_PER_STEP_RAD / dt)
    if fail > fail_max:
        raise t.error("failure_rate_deg_s", f"= {fail:g} with physics_dt_s = {dt:g} s turns the "
                                            "body more than a quarter turn per physics step: "
                                            f"allowed range [.., {fail_max:.6g}] deg/s (or a "
                                            "shorter physics_dt_s)")
    spread_max = SIM_JD_UTC_MAX - orbit.epoch_jd_utc - max_s / 86400.0
    if spread_max < 0:
        raise ConfigError(f"{orbit_source}: orbit.epoch_utc: an episode of max_episode_s = "
                          f"{max_s:g} s from this epoch ends after 2030-01-01 UTC, the end of "
                          "the field and ephemeris models' validity")
    if orbit.epoch_spread_days > spread_max:
        raise ConfigError(f"{orbit_source}: orbit.epoch_spread_days: = "
                          f"{orbit.epoch_spread_days:g} lets an episode (max_episode_s = "
                          f"{max_s:g} s) end after 2030-01-01 UTC, the end of the field and "
                          f"ephemeris models' validity: allowed range [0, {max(spread_max, 0):.6g}]"
                          " days from this epoch_utc")


def _ground_keys(t: Section, p: dict[str, float], max_s: float) -> dict[str, Any]:
    """The ground-target task's cross-key rules and its body axes (unit, not parallel)."""
    if p["pass_time_min_s"] > p["pass_time_max_s"]:
        raise t.error("pass_time_min_s", f"= {p['pass_time_min_s']:g} must be <= "
                                         f"pass_time_max_s = {p['pass_time_max_s']:g}")
    if p["pass_time_max_s"] > max_s:
        raise t.error("pass_time_max_s", f"= {p['pass_time_max_s']:g} must be <= "
                                         f"max_episode_s = {max_s:g} (the pass inside the "
                                         "episode)")
    if p["peak_elevation_min_deg"] > p["peak_elevation_max_deg"]:
        raise t.error("peak_elevation_min_deg", f"= {p['peak_elevation_min_deg']:g} must be "
                                                "<= peak_elevation_max_deg = "
                                                f"{p['peak_elevation_max_deg']:g}")
    if p["peak_elevation_min_deg"] < p["min_elevation_deg"]:
        raise t.error("peak_elevation_min_deg", f"= {p['peak_elevation_min_deg']:g} must be "
                                                f">= min_elevation_deg = "
                                                f"{p['min_elevation_deg']:g} (a pass that is "
                                                "never visible)")
    axes: dict[str, Any] = {}
    for key, default in GROUND_AXES.items():
        a = t.vector(key, 3, default)
        norm = float(np.linalg.norm(a))
        if norm == 0.0:
            raise t.error(key, "must be a non-zero vector (it is normalised)")
        axes[key] = tuple((a / norm).tolist())
    sin = float(np.linalg.norm(np.cross(axes["instrument_axis_b"], axes["secondary_axis_b"])))
    if sin < 1e-3:
        raise t.error("secondary_axis_b", f"= {list(axes['secondary_axis_b'])} is parallel to "
                                          f"instrument_axis_b = {list(axes['instrument_axis_b'])}"
                                          " (it must fix the roll about it)")
    return axes


def resolve(task: str, spacecraft: Any = "3U", orbit: Any = "leo_500", task_config: Any = None,
            overrides: dict | None = None, observation_source: str | None = None) -> TaskConfig:
    """Build a TaskConfig. spacecraft / orbit / task_config: name, path or dict; overrides: a
    dict {"spacecraft": {...}, "orbit": {...}, "task": {...}} deep-merged on top."""
    if task not in TASKS:
        raise ConfigError(f"<kwargs>: task: {task!r} is not one of {sorted(TASKS)}")
    tdef = TASKS[task]
    overrides = overrides or {}
    unknown = set(overrides) - {"spacecraft", "orbit", "task"}
    if unknown:
        raise ConfigError(f"<kwargs>: overrides: unknown section(s) {sorted(unknown)}; allowed: "
                          "['orbit', 'spacecraft', 'task']")
    sc, sc_src = _load("spacecraft", spacecraft)
    orb, orb_src = _load("orbit", orbit)
    tk, tk_src = _load("task", tdef.config if task_config is None else task_config)
    tk = _depletion_alias(_effort_alias(tk, tk_src), tk_src)
    task_over = _depletion_alias(_effort_alias(overrides.get("task"), "<kwargs>"), "<kwargs>")
    sc, orb, tk = (deep_merge(d, o) for d, o in
                   ((sc, overrides.get("spacecraft")), (orb, overrides.get("orbit")),
                    (tk, task_over)))
    sc_spec = _spacecraft(sc, sc_src)
    orbit_spec = _orbit(orb, orb_src)
    t = Section(tk, tk_src, "task")
    t.raw("name", task)
    period = t.number("control_period_s", 1.0, lo=1e-3, hi=60.0)
    dt = t.number("physics_dt_s", 0.1, lo=1e-4, hi=10.0)
    if abs(period / dt - round(period / dt)) > 1e-9 or dt > period:
        raise t.error("physics_dt_s", f"must divide control_period_s = {period} s exactly")
    max_s = t.number("max_episode_s", lo=period, hi=1e7)
    src = observation_source or t.choice("observation_source", OBSERVATION_SOURCES, "sensors")
    if src not in OBSERVATION_SOURCES:
        raise ConfigError(f"<kwargs>: observation_source: {src!r} is not one of "
                          f"{list(OBSERVATION_SOURCES)}")
    t.used.add("observation_source")
    numbers = {k: t.number(k, d, lo=lo, hi=hi) for k, (d, lo, hi) in tdef.numbers.items()}
    numbers.update({k: t.flag(k, d) for k, d in TASK_FLAGS.get(task, {}).items()})
    numbers.update({k: t.choice(k, allowed, d) for k, (d, allowed) in
                    TASK_CHOICES.get(task, {}).items()})
    weights = _reward_weights(t, tdef)
    targets: tuple[str, ...] = ("inertial",)
    if tdef.extra.get("target") == "ground":  # the ground-target task: one site per episode
        numbers.update(_ground_keys(t, numbers, max_s))
        targets = ("ground",)
    elif tdef.targets:
        raw = t.raw("targets", ["inertial"])
        targets = tuple([raw] if isinstance(raw, str) else raw) if isinstance(
            raw, (str, list)) else ()
        bad = [x for x in targets if not isinstance(x, str) or x not in TARGET_KINDS]
        if bad or not targets:
            raise t.error("targets", f"= {raw!r}: expected a non-empty list of names of "
                                     f"{list(TARGET_KINDS)}")
    if sc_spec.wheels is not None and sc_spec.wheels.axes_b.shape[0] > MAX_WHEELS:
        raise ConfigError(f"{sc_src}: spacecraft.reaction_wheels.axes_b: "
                          f"{sc_spec.wheels.axes_b.shape[0]} wheels; the task kernels take 1 to "
                          f"{MAX_WHEELS}")
    for part in tdef.actuators:
        if getattr(sc_spec, _ACTUATOR_FIELDS[part]) is None:
            raise ConfigError(f"{sc_src}: spacecraft.{part}: the {task} task needs "
                              f"{part.replace('_', ' ')}")
    if "magnetorquers" in tdef.actuators:
        if sc_spec.magnetorquers.n_coils > MAX_COILS:
            raise ConfigError(f"{sc_src}: spacecraft.magnetorquers: {sc_spec.magnetorquers.n_coils}"
                              f" coils; the task kernels take 1 to {MAX_COILS}")
    if "initial_rate_min_deg_s" in numbers:
        if numbers["initial_rate_min_deg_s"] > numbers["initial_rate_max_deg_s"]:
            raise t.error("initial_rate_min_deg_s", "must be <= initial_rate_max_deg_s")
    _check_consistency(t, task, numbers, dt, max_s, orbit_spec, orb_src)
    limits.check_resolution(sc_spec, task, math.radians(numbers["failure_rate_deg_s"]), period,
                            dt, MAX_TURN_PER_STEP_RAD, sc_src, tk_src)
    if sc_spec.wheels is not None:
        try:  # the speed guard's band must stay below the limit over one physics step
            sc_spec.wheels.params(1, inertia_b=sc_spec.inertia_b, dt_max_s=dt)
        except ValueError as e:
            raise t.error("physics_dt_s", f"= {dt:g} s with the reaction wheels of {sc_src}: "
                                          f"{e}") from None
    models = _models(t.sub("environment"))
    power = _power_options(t.sub("power"), sc_spec, sc_src)
    if weights.get("depletion", 0.0) != 0.0 and not power["enabled"]:
        raise t.error("reward.depletion", f"= {weights['depletion']:g} needs task.power.enabled "
                                          "(no battery, no depletion)")
    t.finish()
    if src != "truth":
        missing = [x for x in tdef.sensors if x not in sc_spec.sensors]
        if missing:
            raise ConfigError(f"{sc_src}: spacecraft.sensors: observation_source {src!r} of the "
                              f"{task} task needs sensors {missing}")
    if not math.isfinite(max_s):
        raise t.error("max_episode_s", "must be finite")
    return TaskConfig(task, sc_spec, orbit_spec, models, period, dt, max_s, src, numbers,
                      targets, {"spacecraft": sc_src, "orbit": orb_src, "task": tk_src}, weights,
                      power)


def _power_options(s: Section, sc: SpacecraftSpec, sc_source: str) -> dict[str, Any]:
    """The task's ``power:`` section: the power stage (``enabled``, default false: no
    battery, no power keys in ``info``), ``terminate_on_depletion`` (a step whose load the
    battery could not meet ends the episode) and ``observe`` (the state of charge and the
    generated power as observation fields, ``tasks.POWER_OBS``). The depletion reward is the
    task's reward term ``reward.depletion`` (its old key ``power.depletion_penalty`` is moved
    there by :func:`_depletion_alias`)."""
    opts = {"enabled": s.flag("enabled", False),
            "terminate_on_depletion": s.flag("terminate_on_depletion", False),
            "observe": s.flag("observe", False)}
    s.finish()
    if opts["enabled"] and sc.power is None:
        raise ConfigError(f"{sc_source}: spacecraft.power: the task's power.enabled needs a "
                          "power section in the spacecraft")
    for key in ("observe", "terminate_on_depletion"):
        if opts[key] and not opts["enabled"]:
            raise s.error(key, "needs task.power.enabled: true (no battery to observe or "
                               "deplete)")
    return opts
