"""The record a task module declares: :class:`TaskDef` and its parts.

Plain frozen dataclasses, no numpy and no numba: ``import cubesat_env`` reads them to register
the Gymnasium ids before any kernel loads. Everything a task is, outside its compiled stage
functions, is declared here once: the ids and horizon, the config keys with their defaults
and ranges, the hardware it needs, the observation layout, the reward terms and their weights,
the end-of-episode rules, the info keys, the classical baselines and the front-end classes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import import_module
from typing import Any

#: sizes an observation field may take besides a fixed count: one column per wheel or coil
PER_WHEEL, PER_COIL = "wheels", "coils"
#: the initial-state samplers a task may declare (TaskDef.start)
START_STATES = ("tumbling", "near_target")


@dataclass(frozen=True)
class ObsField:
    """One named block of the observation vector.

    ``size``: a column count, or PER_WHEEL / PER_COIL (one column per wheel / coil of the
    spacecraft); ``scale``: what the quantity is divided by (a number with its unit, or the
    task key that holds it); ``unit``: the unit of the quantity before scaling."""

    name: str
    size: int | str
    scale: str
    unit: str
    doc: str


@dataclass(frozen=True)
class RewardTerm:
    """A term of the per-step reward: ``weight x value``; the weight is the task key
    ``reward.<name>`` (default ``weight``, range [0, max_weight])."""

    name: str
    weight: float
    doc: str
    max_weight: float = 100.0


@dataclass(frozen=True)
class Rule:
    """An end-of-episode rule: ``kind`` is "success", "failure" or "truncation"; ``keys`` the
    task keys (with their units in the names) it reads."""

    name: str
    kind: str
    keys: tuple[str, ...]
    doc: str


@dataclass(frozen=True)
class TaskDef:
    """One task, declared in one place (a module of :mod:`cubesat_env.tasks`).

    ``numbers``: task key -> (default, lo, hi) of every numeric task key (the defaults the
    task file ``configs/tasks/<config>.yaml`` may override); ``actuators``: the spacecraft
    sections it needs; ``sensors``: the sensors it needs unless ``observation_source`` is
    "truth"; ``targets``: whether it takes the ``targets`` key (a target drawn per episode);
    ``baselines``: name -> "module:Class" of its classical agents (imported lazily: the first
    is the default); ``env_class`` / ``vector_env_class``: "module:Class" of its Gymnasium
    front ends; ``max_episode_steps``: the registered horizon, ceil(max_episode_s /
    control_period_s) of the default task file (tests/test_specs.py checks it); ``start``: the
    initial-state sampler (``BatchCore._init_lane``): "tumbling" (any attitude, a rate of
    U(initial_rate_min_deg_s, initial_rate_max_deg_s) about a random axis) or "near_target"
    (within initial_error_max_deg of the drawn target, rate up to initial_rate_max_deg_s);
    ``end_on_success``: reaching success terminates the episode (else it only sets
    ``info["success"]``)."""

    name: str
    env_id: str
    summary: str
    max_episode_steps: int
    render_fps: int
    config: str
    numbers: dict[str, tuple[float, float, float]]
    actuators: tuple[str, ...]
    sensors: tuple[str, ...]
    targets: bool
    obs: tuple[ObsField, ...]
    reward: tuple[RewardTerm, ...]
    rules: tuple[Rule, ...]
    info: tuple[str, ...]
    baselines: dict[str, str]
    env_class: str
    vector_env_class: str
    start: str = "tumbling"
    end_on_success: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.baselines:
            raise ValueError(f"task {self.name!r}: declare at least one baseline")
        names = [t.name for t in self.reward]
        if len(set(names)) != len(names):
            raise ValueError(f"task {self.name!r}: reward term names repeat: {names}")
        if self.start not in START_STATES:
            raise ValueError(f"task {self.name!r}: start {self.start!r} not in {START_STATES}")
        if self.start == "near_target" and not self.targets:
            raise ValueError(f"task {self.name!r}: a near_target start needs targets")
        for r in self.rules:
            if r.kind not in ("success", "failure", "truncation"):
                raise ValueError(f"task {self.name!r}: rule {r.name!r}: kind {r.kind!r}")

    # -------------------------------------------------------------------- derived
    @property
    def short_id(self) -> str:
        """The id without the namespace ("Detumble-v0"): frame titles."""
        return self.env_id.split("/", 1)[-1]

    @property
    def default_baseline(self) -> str:
        """The name of the task's classical baseline (the first declared)."""
        return next(iter(self.baselines))

    @property
    def reward_weights(self) -> dict[str, float]:
        """Default weight of each reward term."""
        return {t.name: t.weight for t in self.reward}

    def obs_layout(self, n_wheels: int = 0, n_coils: int = 0) -> dict[str, slice]:
        """name -> slice of each observation field for a spacecraft with these counts."""
        out, i = {}, 0
        for f in self.obs:
            size = {PER_WHEEL: n_wheels, PER_COIL: n_coils}.get(f.size, f.size)
            if not isinstance(size, int):
                raise ValueError(f"task {self.name!r}: obs field {f.name!r}: size {f.size!r}")
            out[f.name] = slice(i, i + size)
            i += size
        return out

    def obs_dim(self, n_wheels: int = 0, n_coils: int = 0) -> int:
        """Length of the observation vector."""
        return sum(s.stop - s.start for s in self.obs_layout(n_wheels, n_coils).values())

    def baseline_class(self, name: str | None = None) -> type:
        """The class of baseline ``name`` (default: the task's own), imported now (the agents
        package: installed with the wheel, not imported by ``import cubesat_env``)."""
        name = self.default_baseline if name is None else name
        if name not in self.baselines:
            raise ValueError(f"task {self.name!r}: unknown baseline {name!r}; known: "
                             f"{sorted(self.baselines)}")
        return load(self.baselines[name])

    def front_end(self, vector: bool = False) -> type:
        """The Gymnasium env class (``vector``: the native vector env), imported now."""
        return load(self.vector_env_class if vector else self.env_class)


def load(path: str) -> Any:
    """The object at "module:attribute"."""
    module, _, attr = path.partition(":")
    return getattr(import_module(module), attr)
