"""Curriculum schedules for training: values of curriculum keys as functions of the training
step, and the SB3 callback that applies them to the training env.

A schedule (YAML file, or the same as a dict) lists points in increasing ``step``; every key
is interpolated between the points that give it (``interpolate: linear``, the default) or held
from the last point at or before the step (``interpolate: step``); before the first point
that gives a key, its first value holds, and after the last, its last:

    interpolate: linear
    points:
      - {step: 0, initial_error_max_deg: 10, initial_rate_max_deg_s: 0.1}
      - {step: 200000, initial_error_max_deg: 90, initial_rate_max_deg_s: 0.5}
      - {step: 200000, faults: {wheel_stuck: 0.0}}
      - {step: 400000, faults: {wheel_stuck: 0.2}}

The keys are the env's curriculum keys (:mod:`cubesat_env.envs.curriculum`); every point is
validated against the env when training starts (a ConfigError naming the point and key).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cubesat_env.config import ConfigError
from cubesat_env.envs.curriculum import apply, flatten

__all__ = ["Schedule", "check_schedule", "curriculum_callback", "find_curriculum_target"]


@dataclass(frozen=True)
class Schedule:
    """points: ((step, {key: value}), ...) in increasing step; interpolate: linear | step."""

    points: tuple[tuple[int, dict[str, float]], ...]
    interpolate: str = "linear"
    source: str = "<schedule>"

    @classmethod
    def load(cls, spec: Any) -> Schedule:
        """From a YAML path or a dict (``points`` and optional ``interpolate``; a bare list
        is the points); ConfigError naming the source, point and key."""
        source = "<schedule>"
        if isinstance(spec, (str, Path)):
            source = str(spec)
            try:
                spec = yaml.safe_load(Path(spec).read_text())
            except OSError as e:
                raise ConfigError(f"{source}: cannot read the curriculum schedule: {e}") from None
            except yaml.YAMLError as e:
                raise ConfigError(f"{source}: not valid YAML: {e}") from None
        if isinstance(spec, list):
            spec = {"points": spec}
        if not isinstance(spec, dict):
            raise ConfigError(f"{source}: expected a mapping with points, got {spec!r}")
        unknown = sorted(set(spec) - {"points", "interpolate"})
        if unknown:
            raise ConfigError(f"{source}: unknown key(s) {unknown}; allowed: ['interpolate', "
                              "'points']")
        mode = spec.get("interpolate", "linear")
        if mode not in ("linear", "step"):
            raise ConfigError(f"{source}: interpolate: = {mode!r} is not one of ['linear', "
                              "'step']")
        raw = spec.get("points")
        if not isinstance(raw, list) or not raw:
            raise ConfigError(f"{source}: points: expected a non-empty list of mappings")
        points = []
        last = -1
        for i, p in enumerate(raw):
            where = f"{source}: points[{i}]"
            if not isinstance(p, dict) or "step" not in p:
                raise ConfigError(f"{where}: expected a mapping with a step, got {p!r}")
            step = p["step"]
            if isinstance(step, bool) or not isinstance(step, (int, float)) or step < 0 or (
                    step != int(step)):
                raise ConfigError(f"{where}.step: = {step!r}: expected an integer >= 0")
            if step < last:
                raise ConfigError(f"{where}.step: = {step} is before the previous point's "
                                  f"{last}: steps must not decrease")
            last = int(step)
            values = flatten({k: v for k, v in p.items() if k != "step"})
            for k, v in values.items():
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                    raise ConfigError(f"{where}.{k}: = {v!r}: expected a finite number")
            if not values:
                raise ConfigError(f"{where}: no curriculum keys besides step")
            points.append((int(step), {k: float(v) for k, v in values.items()}))
        return cls(tuple(points), mode, source)

    def to_dict(self) -> dict[str, Any]:
        """The schedule as :meth:`load` reads it (for a run's config.yaml)."""
        return {"interpolate": self.interpolate,
                "points": [{"step": s, **v} for s, v in self.points]}

    @property
    def keys(self) -> list[str]:
        return sorted({k for _, v in self.points for k in v})

    def value_at(self, step: int) -> dict[str, float]:
        """Every key's value at training step ``step``."""
        out = {}
        for key in self.keys:
            xs = [s for s, v in self.points if key in v]
            ys = [v[key] for s, v in self.points if key in v]
            if self.interpolate == "step" or len(xs) == 1:
                idx = int(np.searchsorted(xs, step, side="right")) - 1
                out[key] = ys[max(idx, 0)]
            else:
                out[key] = float(np.interp(step, xs, ys))
        return out


def find_curriculum_target(venv: Any) -> list[Any]:
    """The objects whose ``set_curriculum`` a schedule drives: the native adapter under SB3
    VecEnv wrappers (VecNormalize, VecMonitor, ...), or every sub-env of a DummyVecEnv."""
    v = venv
    while "venv" in vars(v):  # down the wrappers (their attribute forwarding is not used)
        v = vars(v)["venv"]
    if "core" in vars(v) and callable(getattr(v, "set_curriculum", None)):
        return [v]
    if isinstance(vars(v).get("envs"), list):  # DummyVecEnv of gymnasium envs
        envs = [e.unwrapped for e in v.envs]
        if all(callable(getattr(e, "set_curriculum", None)) for e in envs):
            return envs
    raise ConfigError(f"curriculum: {type(venv).__name__} has no set_curriculum (use "
                      "cubesat_env's envs)")


def check_schedule(schedule: Schedule, venv: Any) -> None:
    """ConfigError naming the point and key if a point of the schedule is invalid for the
    env (nothing is changed)."""
    core = getattr(find_curriculum_target(venv)[0], "core", None)
    if core is None:
        return
    for i, (step, _) in enumerate(schedule.points):
        apply(core.spec, schedule.value_at(step), f"{schedule.source}: points[{i}] (step {step})")


def curriculum_callback(schedule: Schedule | Any, every_steps: int = 1000, verbose: int = 0):
    """An SB3 callback applying a :class:`Schedule` (or a path / dict of one) to the training
    env: checked against the env when training starts (every point), then applied whenever
    a value changes (looked at every ``every_steps`` env steps and at every rollout start).
    The values take effect at each lane's next reset; its ``history`` records (step, values)
    of every application. (SB3 is imported here, not with the module, so a schedule is
    checked before torch loads.)"""
    from stable_baselines3.common.callbacks import BaseCallback

    class CurriculumCallback(BaseCallback):
        def __init__(self):
            super().__init__(verbose)
            self.schedule = schedule if isinstance(schedule, Schedule) else Schedule.load(
                schedule)
            self.every_steps = max(int(every_steps), 1)
            self.history: list[tuple[int, dict[str, float]]] = []
            self._applied: dict[str, float] | None = None
            self._next = 0

        def _on_training_start(self) -> None:
            self._targets = find_curriculum_target(self.training_env)
            check_schedule(self.schedule, self.training_env)
            self._apply()

        def _apply(self) -> None:
            values = self.schedule.value_at(self.num_timesteps)
            if values != self._applied:
                for t in self._targets:
                    t.set_curriculum(values)
                self._applied = values
                self.history.append((self.num_timesteps, values))
                if self.verbose:
                    print(f"curriculum at step {self.num_timesteps}: {values}", flush=True)
            self._next = self.num_timesteps + self.every_steps

        def _on_rollout_start(self) -> None:
            self._apply()

        def _on_step(self) -> bool:
            if self.num_timesteps >= self._next:
                self._apply()
            return True

    return CurriculumCallback()
