"""Fault injection: the ``faults:`` schema, the per-episode sampler and the per-lane fault state.

A ``faults:`` section (in the spacecraft YAML, or ``overrides={"spacecraft": {"faults":
...}}``) maps a fault kind to one entry or a list of entries; every entry is drawn
independently at each reset:

    faults:
      wheel_stuck:        {probability: 0.2, onset_s: [0, 600]}
      wheel_torque_limit: {probability: 0.2, onset_s: [0, 600], fraction: [0.1, 0.5]}
      wheel_friction:     {probability: 0.2, onset_s: [0, 600], factor: [10, 100]}
      coil_open:          {probability: 0.2, onset_s: [0, 600]}
      gyro_bias_jump:     {probability: 0.2, onset_s: [0, 600], magnitude_deg_s: [0.05, 0.5]}
      star_tracker_loss:  {probability: 0.2, onset_s: [0, 600], duration_s: [60, 600]}
      sensor_dropout:     {probability: 0.2, onset_s: [0, 600], duration_s: [10, 100],
                           sensor: magnetometer}

Keys of every entry: ``probability`` in [0, 1] (the chance the fault happens in an episode);
``onset_s`` [s] a number or a range ``[lo, hi]`` drawn uniformly; ``duration_s`` [s] (the same
form; default ``.inf``: permanent); ``unit`` (which wheel, coil or star-tracker head, from 0;
default: drawn uniformly). Kind-specific ranges, drawn uniformly: ``fraction`` (torque limit
kept, [0, 1]), ``factor`` (friction multiplier, [1, 1e4]), ``magnitude_deg_s`` (bias jump, in
a uniformly random direction, [0, 30]); ``sensor`` names the sensor of a dropout (gyro,
magnetometer, star_tracker, fine_sun).

Effects (on the lane's own parameter arrays, so the numba kernels need no fault code):

* ``wheel_stuck``: the wheel's drive delivers no torque (its torque limit is 0): the command
  is ignored and the rotor coasts down under its friction.
* ``wheel_torque_limit``: the torque limit becomes ``fraction`` x nominal. The task maps an
  action in [-1, 1] to a torque as a fraction of the wheel's limit, so a controller that
  normalised its torque by the nominal limit gets its command scaled by ``fraction``.
* ``wheel_friction``: Coulomb and viscous friction x ``factor`` (a worn or seized bearing;
  the wheel step keeps friction from reversing the wheel).
* ``coil_open``: the coil's dipole limit becomes 0 (its dipole decays with the coil's time
  constant and stays 0).
* ``gyro_bias_jump``: the gyro's bias state jumps by the drawn vector at onset (once).
* ``star_tracker_loss`` (one head, or every head if ``unit`` is ``all``) and
  ``sensor_dropout``: the sensor is disabled over the window: every sample inside it is
  invalid (the noise streams still advance, so the noise after the window is unchanged).

Timing: a fault takes effect at the first control-step boundary at or after its onset and a
window ends at the first boundary at or after onset + duration (the control period is the
resolution): a dropout from boundary t_on to t_off loses the samples taken in (t_on, t_off]
(a sample at a boundary belongs to the period it ends). Faults that do not apply to a task
are drawn but have no effect (the detumble task locks the wheels and has no star tracker;
pointing has no coils).

Determinism: every entry makes the same draws whatever its probability (a uniform for the
occurrence, then onset, duration, unit and parameters), from the lane's reset generator after
the initial state is drawn; so lane k of a vector env equals a single env seeded s + k, the
initial state does not depend on the fault configuration, and changing a probability (a
curriculum) changes no other draw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FAULT_KINDS",
    "SENSORS",
    "FaultSpec",
    "FaultConfig",
    "FaultState",
    "fault_state",
    "sample_lane",
    "effective_lane",
]

#: Sensors a dropout may name (the index is the column of FaultState.dropout_*).
SENSORS = ("gyro", "magnetometer", "star_tracker", "fine_sun")
#: kind -> (component it acts on, {parameter: (lo, hi)}) of its drawn ranges.
FAULT_KINDS: dict[str, tuple[str, dict[str, tuple[float, float]]]] = {
    "wheel_stuck": ("wheel", {}),
    "wheel_torque_limit": ("wheel", {"fraction": (0.0, 1.0)}),
    "wheel_friction": ("wheel", {"factor": (1.0, 1e4)}),
    "coil_open": ("coil", {}),
    "gyro_bias_jump": ("gyro", {"magnitude_deg_s": (0.0, 30.0)}),
    "star_tracker_loss": ("head", {}),
    "sensor_dropout": ("sensor", {}),
}
#: Most dropout windows per sensor and lane (entries beyond it are refused by the schema).
MAX_WINDOWS = 4
_ENTRY_KEYS = {"probability", "onset_s", "duration_s", "unit", "sensor"}


def _range(where: str, v: Any, lo: float, hi: float, allow_inf: bool = False
           ) -> tuple[float, float]:
    """A number or [lo, hi] inside [lo, hi] of the rule."""
    vals = v if isinstance(v, (list, tuple)) else [v, v]
    if len(vals) != 2 or any(isinstance(x, bool) or not isinstance(x, (int, float))
                             for x in vals):
        raise ValueError(f"{where}: expected a number or a range [lo, hi], got {v!r}")
    a, b = float(vals[0]), float(vals[1])
    for x in (a, b):
        if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
            raise ValueError(f"{where}: must be finite, got {v!r}")
        if not lo <= x <= hi:
            raise ValueError(f"{where}: = {v!r} outside the allowed range [{lo:g}, {hi:g}]")
    if a > b:
        raise ValueError(f"{where}: range [{a:g}, {b:g}] must have lo <= hi")
    return a, b


@dataclass(frozen=True)
class FaultSpec:
    """One entry of the schema (module docstring), validated."""

    kind: str
    probability: float
    onset_s: tuple[float, float]
    duration_s: tuple[float, float] = (math.inf, math.inf)
    unit: int | str | None = None  # index, "all" (star-tracker heads), None: drawn
    sensor: str | None = None
    params: tuple[tuple[str, tuple[float, float]], ...] = ()

    @classmethod
    def from_dict(cls, kind: str, data: Any, where: str) -> FaultSpec:
        if kind not in FAULT_KINDS:
            raise ValueError(f"{where}: unknown fault kind {kind!r}; allowed: "
                             f"{sorted(FAULT_KINDS)}")
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a mapping of fault keys, got {data!r}")
        target, rules = FAULT_KINDS[kind]
        allowed = {"probability", "onset_s", "duration_s"} | set(rules)
        if target in ("wheel", "coil", "head"):
            allowed.add("unit")
        if target == "sensor":
            allowed.add("sensor")
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")
        for req in ["probability", "onset_s"] + sorted(rules) + (
                ["sensor"] if target == "sensor" else []):
            if req not in data:
                raise ValueError(f"{where}.{req}: required key is missing")
        p = data["probability"]
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 <= p <= 1.0:
            raise ValueError(f"{where}.probability: = {p!r} outside the allowed range [0, 1]")
        onset = _range(f"{where}.onset_s", data["onset_s"], 0.0, 1e7)
        duration = _range(f"{where}.duration_s", data.get("duration_s", math.inf), 0.0, math.inf,
                          allow_inf=True)
        unit = data.get("unit")
        if unit is not None:
            ok = (isinstance(unit, int) and not isinstance(unit, bool) and 0 <= unit < 64) or (
                target == "head" and unit == "all")
            if not ok:
                extra = " or 'all'" if target == "head" else ""
                raise ValueError(f"{where}.unit: = {unit!r}: expected an index >= 0{extra}")
        sensor = data.get("sensor")
        if target == "sensor" and sensor not in SENSORS:
            raise ValueError(f"{where}.sensor: = {sensor!r} is not one of {list(SENSORS)}")
        params = tuple((name, _range(f"{where}.{name}", data[name], lo, hi))
                       for name, (lo, hi) in sorted(rules.items()))
        return cls(kind, float(p), onset, duration, unit, sensor, params)


@dataclass(frozen=True)
class FaultConfig:
    """The validated ``faults:`` section: entries in file order."""

    entries: tuple[FaultSpec, ...]

    @classmethod
    def from_dict(cls, data: Any, where: str = "faults") -> FaultConfig:
        """ValueError reading ``<key.path>: <reason>`` (the config layer adds the file)."""
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a mapping of fault kinds, got {data!r}")
        entries = []
        for kind, raw in data.items():
            items = raw if isinstance(raw, list) else [raw]
            if not items:
                raise ValueError(f"{where}.{kind}: expected an entry or a non-empty list")
            for i, e in enumerate(items):
                w = f"{where}.{kind}[{i}]" if isinstance(raw, list) else f"{where}.{kind}"
                entries.append(FaultSpec.from_dict(kind, e, w))
        per_sensor = {}
        for e in entries:
            s = "star_tracker" if e.kind == "star_tracker_loss" else e.sensor
            if s is not None:
                per_sensor[s] = per_sensor.get(s, 0) + 1
        for s, count in per_sensor.items():
            if count > MAX_WINDOWS:
                raise ValueError(f"{where}: {count} dropout windows of the {s}; at most "
                                 f"{MAX_WINDOWS} per sensor")
        return cls(tuple(entries))

    def with_probability(self, kind: str, probability: float) -> FaultConfig:
        """A copy with every entry of ``kind`` at ``probability`` (a curriculum step);
        ValueError naming the kind if it is not configured or the value is outside [0, 1]."""
        if isinstance(probability, bool) or not isinstance(probability, (int, float)) or not (
                0.0 <= probability <= 1.0):
            raise ValueError(f"faults.{kind}.probability: = {probability!r} outside the "
                             "allowed range [0, 1]")
        if not any(e.kind == kind for e in self.entries):
            raise ValueError(f"faults.{kind}: not in this env's faults section (configured: "
                             f"{sorted({e.kind for e in self.entries})})")
        return FaultConfig(tuple(replace(e, probability=float(probability))
                                 if e.kind == kind else e for e in self.entries))


class FaultState(NamedTuple):
    """Per-lane fault record, batch axis first (inf: never). Times are episode times [s]."""

    wheel_stuck_s: NDArray[np.float64]  # (N, W) onset
    wheel_torque_s: NDArray[np.float64]  # (N, W) onset of the reduced limit
    wheel_torque_fraction: NDArray[np.float64]  # (N, W)
    wheel_friction_s: NDArray[np.float64]  # (N, W) onset
    wheel_friction_factor: NDArray[np.float64]  # (N, W)
    coil_open_s: NDArray[np.float64]  # (N, K) onset
    gyro_jump_s: NDArray[np.float64]  # (N,) onset (inf: never)
    gyro_jump_rad_s: NDArray[np.float64]  # (N, 3)
    gyro_jump_done: NDArray[np.float64]  # (N,) 1 once the jump is applied
    dropout_start_s: NDArray[np.float64]  # (N, S, MAX_WINDOWS); sensors SENSORS; star tracker
    dropout_end_s: NDArray[np.float64]  # (N, S, MAX_WINDOWS)  heads: see head_mask
    head_mask: NDArray[np.float64]  # (N, MAX_WINDOWS, H) which heads a star-tracker window hits
    next_s: NDArray[np.float64]  # (N,) time of the lane's next fault event
    n_active: NDArray[np.float64]  # (N,) faults in effect since the lane's last event


def fault_state(n: int, n_wheels: int, n_coils: int, n_heads: int) -> FaultState:
    """A record of n lanes with no fault."""
    inf = np.inf
    s = len(SENSORS)
    return FaultState(np.full((n, n_wheels), inf), np.full((n, n_wheels), inf),
                      np.ones((n, n_wheels)), np.full((n, n_wheels), inf),
                      np.ones((n, n_wheels)), np.full((n, n_coils), inf), np.full(n, inf),
                      np.zeros((n, 3)), np.zeros(n), np.full((n, s, MAX_WINDOWS), inf),
                      np.full((n, s, MAX_WINDOWS), inf), np.zeros((n, MAX_WINDOWS, n_heads)),
                      np.full(n, inf), np.zeros(n))


def _clear_lane(st: FaultState, k: int) -> None:
    for name, value in (("wheel_stuck_s", np.inf), ("wheel_torque_s", np.inf),
                        ("wheel_torque_fraction", 1.0), ("wheel_friction_s", np.inf),
                        ("wheel_friction_factor", 1.0), ("coil_open_s", np.inf),
                        ("gyro_jump_s", np.inf), ("gyro_jump_rad_s", 0.0),
                        ("gyro_jump_done", 0.0),
                        ("dropout_start_s", np.inf), ("dropout_end_s", np.inf),
                        ("head_mask", 0.0), ("next_s", np.inf), ("n_active", 0.0)):
        getattr(st, name)[k] = value


def _unit(gen_u: float, fixed: Any, count: int) -> int:
    """The unit index: fixed (clipped to the count: a spacecraft with fewer units ignores
    the entry, returns -1) or drawn from the uniform gen_u."""
    if fixed is None:
        return min(int(gen_u * count), count - 1) if count else -1
    return int(fixed) if int(fixed) < count else -1


def sample_lane(cfg: FaultConfig, gen: np.random.Generator, st: FaultState, k: int) -> None:
    """Draw lane k's faults for a new episode into ``st`` (module docstring, Determinism)."""
    _clear_lane(st, k)
    n_w, n_c = st.wheel_stuck_s.shape[1], st.coil_open_s.shape[1]
    n_h = st.head_mask.shape[2]
    windows = np.zeros(len(SENSORS), dtype=np.int64)
    for e in cfg.entries:
        u = gen.random(3)  # occurrence, onset, duration
        direction = gen.normal(size=3)  # bias-jump direction (drawn for every entry)
        unit_u = gen.random()
        params = {name: gen.uniform(lo, hi) for name, (lo, hi) in e.params}
        if u[0] >= e.probability:
            continue
        onset = e.onset_s[0] + u[1] * (e.onset_s[1] - e.onset_s[0])
        dur = e.duration_s[0] if math.isinf(e.duration_s[1]) else (
            e.duration_s[0] + u[2] * (e.duration_s[1] - e.duration_s[0]))
        target = FAULT_KINDS[e.kind][0]
        if target == "wheel":
            j = _unit(unit_u, e.unit, n_w)
            if j < 0:
                continue
            if e.kind == "wheel_stuck":
                st.wheel_stuck_s[k, j] = min(st.wheel_stuck_s[k, j], onset)
            elif e.kind == "wheel_torque_limit":
                st.wheel_torque_s[k, j] = min(st.wheel_torque_s[k, j], onset)
                st.wheel_torque_fraction[k, j] = min(st.wheel_torque_fraction[k, j],
                                                     params["fraction"])
            else:
                st.wheel_friction_s[k, j] = min(st.wheel_friction_s[k, j], onset)
                st.wheel_friction_factor[k, j] = max(st.wheel_friction_factor[k, j],
                                                     params["factor"])
        elif target == "coil":
            j = _unit(unit_u, e.unit, n_c)
            if j >= 0:
                st.coil_open_s[k, j] = min(st.coil_open_s[k, j], onset)
        elif target == "gyro":
            if math.isfinite(st.gyro_jump_s[k]):  # two jumps: the sum at the first onset
                onset = min(onset, st.gyro_jump_s[k])
            st.gyro_jump_s[k] = onset
            norm = float(np.linalg.norm(direction)) or 1.0
            st.gyro_jump_rad_s[k] += direction / norm * math.radians(params["magnitude_deg_s"])
        else:
            s = SENSORS.index("star_tracker" if target == "head" else e.sensor)
            w = windows[s]
            windows[s] += 1
            st.dropout_start_s[k, s, w] = onset
            st.dropout_end_s[k, s, w] = onset + dur
            if s == SENSORS.index("star_tracker"):
                if target == "head" and e.unit != "all":
                    h = _unit(unit_u, e.unit, n_h)
                    if h >= 0:
                        st.head_mask[k, w, h] = 1.0
                else:
                    st.head_mask[k, w, :] = 1.0
    st.next_s[k] = _next_event(st, k, -np.inf)


def _next_event(st: FaultState, k: int, t: float) -> float:
    """The earliest fault event of lane k after time t (inf: none)."""
    times = np.concatenate([st.wheel_stuck_s[k], st.wheel_torque_s[k], st.wheel_friction_s[k],
                            st.coil_open_s[k], st.gyro_jump_s[k:k + 1],
                            st.dropout_start_s[k].ravel(), st.dropout_end_s[k].ravel()])
    later = times[times > t]
    return float(later.min()) if later.size else math.inf


def active_count(st: FaultState, k: int, t: float) -> int:
    """How many of lane k's drawn faults are in effect at time t (windows: inside)."""
    n = sum(int(np.count_nonzero(a[k] <= t)) for a in (
        st.wheel_stuck_s, st.wheel_torque_s, st.wheel_friction_s, st.coil_open_s))
    n += int(st.gyro_jump_s[k] <= t)
    return n + int(np.count_nonzero((st.dropout_start_s[k] <= t) & (t < st.dropout_end_s[k])))


def effective_lane(st: FaultState, k: int, t: float, nominal: dict[str, np.ndarray]
                   ) -> dict[str, np.ndarray]:
    """Lane k's parameters at episode time t [s] from its nominal values: ``nominal`` holds
    (each for this lane) ``max_torque_nm``, ``coulomb_nm``, ``viscous_nms`` (W,),
    ``max_dipole_am2`` (K,) and the enabled flags ``gyro``, ``magnetometer``, ``fine_sun`` (bool)
    and ``star_tracker`` (H,); returns the same keys (new arrays)."""
    out = {key: np.array(v, copy=True) for key, v in nominal.items()}
    if "max_torque_nm" in out:
        torque = out["max_torque_nm"]
        reduced = st.wheel_torque_s[k] <= t
        torque[reduced] *= st.wheel_torque_fraction[k][reduced]
        torque[st.wheel_stuck_s[k] <= t] = 0.0
        rough = st.wheel_friction_s[k] <= t
        out["coulomb_nm"][rough] *= st.wheel_friction_factor[k][rough]
        out["viscous_nms"][rough] *= st.wheel_friction_factor[k][rough]
    if "max_dipole_am2" in out:
        out["max_dipole_am2"][st.coil_open_s[k] <= t] = 0.0
    inside = (st.dropout_start_s[k] <= t) & (t < st.dropout_end_s[k])  # (S, MAX_WINDOWS)
    for s, name in enumerate(SENSORS):
        if name not in out:
            continue
        if name == "star_tracker":
            hit = (st.head_mask[k][inside[s]] > 0).any(axis=0) if inside[s].any() else None
            if hit is not None:
                out[name] = out[name] & ~hit
        elif inside[s].any():
            out[name] = np.asarray(False) & out[name]
    return out
