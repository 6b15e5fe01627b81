"""Curriculum: change a running env's initial-condition ranges, domain randomisation and fault
probabilities without recreating it (they take effect at each lane's next reset).

Keys (validated like the task configuration: the task's ranges and cross-key rules, a
ConfigError naming the key):

* initial conditions: ``initial_rate_min_deg_s``, ``initial_rate_max_deg_s`` (detumble,
  mission), ``initial_error_max_deg`` (pointing), ``initial_rate_max_deg_s``,
  ``initial_wheel_fraction`` (pointing, mission);
* domain randomisation: ``randomize_inertia_fraction``, ``randomize_sensor_noise_fraction``;
* faults: ``faults.<kind>`` (or a nested ``faults: {<kind>: p}``), the probability of every
  entry of that kind in the env's ``faults:`` section (:mod:`cubesat_env.faults`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ..config import ConfigError
from ..faults import FaultConfig
from .spec import TASK_NUMBERS, TaskConfig

#: task -> the task numbers a curriculum may change
CURRICULUM_KEYS: dict[str, tuple[str, ...]] = {
    "detumble": ("initial_rate_min_deg_s", "initial_rate_max_deg_s"),
    "pointing": ("initial_error_max_deg", "initial_rate_max_deg_s", "initial_wheel_fraction"),
    "mission": ("initial_rate_min_deg_s", "initial_rate_max_deg_s", "initial_wheel_fraction"),
}
_RANDOMIZE = ("randomize_inertia_fraction", "randomize_sensor_noise_fraction")


def _keys(task: str) -> tuple[str, ...]:
    """The curriculum keys of a task: the listed ones, or (a task not listed, e.g. one added
    to the registry) its initial_* keys; and the domain randomisation it declares."""
    numbers = TASK_NUMBERS[task]
    own = CURRICULUM_KEYS.get(task) or tuple(k for k in numbers if k.startswith("initial_"))
    return own + tuple(k for k in _RANDOMIZE if k in numbers)


def flatten(changes: dict[str, Any]) -> dict[str, Any]:
    """{"faults": {"coil_open": 0.1}} -> {"faults.coil_open": 0.1}; other keys unchanged."""
    out: dict[str, Any] = {}
    for k, v in changes.items():
        if k == "faults" and isinstance(v, dict):
            out.update({f"faults.{kind}": p for kind, p in v.items()})
        else:
            out[k] = v
    return out


def apply(spec: TaskConfig, changes: dict[str, Any], source: str = "<curriculum>") -> TaskConfig:
    """The spec with ``changes`` applied (module docstring); ConfigError naming the key, and
    then nothing is changed."""
    if not isinstance(changes, dict):
        raise ConfigError(f"{source}: expected a mapping of curriculum keys, got {changes!r}")
    changes = flatten(changes)
    task = spec.task
    allowed = _keys(task)
    params = dict(spec.params)
    faults = spec.spacecraft.faults
    for key, v in changes.items():
        if key.startswith("faults."):
            if faults is None:
                raise ConfigError(f"{source}: {key}: this env has no faults section (configure "
                                  "the spacecraft's faults: first)")
            try:
                faults = faults.with_probability(key[len("faults."):], v)
            except ValueError as e:
                raise ConfigError(f"{source}: {e}") from None
            continue
        if key not in allowed:
            raise ConfigError(f"{source}: {key}: not a curriculum key of the {task} task; "
                              f"allowed: {sorted(allowed)} and faults.<kind>")
        _, lo, hi = TASK_NUMBERS[task][key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
            raise ConfigError(f"{source}: {key}: = {v!r} outside the allowed range "
                              f"[{lo:g}, {hi:g}]")
        params[key] = float(v)
    fail = params.get("failure_rate_deg_s", float("inf"))
    if params.get("initial_rate_max_deg_s", 0.0) >= fail:
        raise ConfigError(f"{source}: initial_rate_max_deg_s: = "
                          f"{params['initial_rate_max_deg_s']:g} must be below "
                          f"failure_rate_deg_s = {fail:g}")
    if "initial_rate_min_deg_s" in params and (
            params["initial_rate_min_deg_s"] > params["initial_rate_max_deg_s"]):
        bad = ("initial_rate_min_deg_s" if "initial_rate_min_deg_s" in changes
               else "initial_rate_max_deg_s")
        raise ConfigError(f"{source}: {bad}: initial_rate_min_deg_s = "
                          f"{params['initial_rate_min_deg_s']:g} must be <= "
                          f"initial_rate_max_deg_s = {params['initial_rate_max_deg_s']:g}")
    sc = dataclasses.replace(spec.spacecraft, faults=faults)
    return dataclasses.replace(spec, params=params, spacecraft=sc)


def current(spec: TaskConfig) -> dict[str, Any]:
    """The curriculum keys' current values (fault probabilities per kind)."""
    d: dict[str, Any] = {k: spec.params[k] for k in _keys(spec.task)}
    f: FaultConfig | None = spec.spacecraft.faults
    for e in (f.entries if f is not None else ()):
        d[f"faults.{e.kind}"] = e.probability
    return d


class CurriculumControl:
    """``set_curriculum`` for a front end holding a :class:`~.core.BatchCore` as ``core``
    and its :class:`TaskConfig` as ``task_spec`` (the single env, the native vector env and
    the SB3 adapter)."""

    def set_curriculum(self, changes: dict[str, Any] | None = None, **kw: Any) -> dict[str, Any]:
        """Change the initial-condition ranges, domain randomisation or fault probabilities
        of later episodes without recreating the env: ``changes`` maps curriculum keys
        (``initial_rate_max_deg_s``, ``initial_error_max_deg``, ``faults.<kind>``, ...;
        :mod:`cubesat_env.envs.curriculum`) to values, validated like the task configuration
        (a ConfigError naming the key, and then nothing changes); they take effect at each
        lane's next reset. Returns every curriculum key's value now."""
        out = self.core.set_curriculum({**(changes or {}), **kw})
        self.task_spec = self.core.spec
        return out
