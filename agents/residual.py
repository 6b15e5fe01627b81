"""Residual RL on a classical controller: a separate agent kind whose action is

    a = clip(a_base(obs) + scale * a_policy(obs), -1, 1)

(fractions of the actuator limits), a_base the classical baseline's command on the raw
observation (the baseline class of agents.baselines, e.g. the tuned quaternion PD, acting on
the task's declared observation layout: not a re-implementation), a_policy in [-1, 1] the
learned correction. The policy is trained on the env wrapped by :class:`ResidualVecEnv`, so
it sees the same observations and the base's command is part of its environment. A run's
config.yaml records the base (name, class and the parameters it was built with, so a later
re-tune does not change a trained agent) and the scale; ``agents.rl.load_agent`` rebuilds the
same agent, labelled ``residual_<algo>`` with the base's name.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

from cubesat_env.config import ConfigError


def resolve_base(base: str, env_id: str, scale: float, tuned: str | None = None,
                 params: dict | None = None) -> dict:
    """The ``residual`` entry of a run's config.yaml for the baseline name ``base`` (e.g.
    "pd_tuned": parameters from configs/baselines/tuned.yaml, frozen here; "bdot_tuned" on
    Detumble) and the residual scale (0 < scale <= 2); ``params`` overrides the base's
    constructor arguments (e.g. {"gain_scale": 2.5}: a residual on another point of the B-dot
    front), checked against the base class; ConfigError naming --residual /
    --residual-scale / --residual-params otherwise."""
    from .benchmark import BASELINES, baseline_names
    valid = baseline_names(env_id)
    if base not in valid:
        raise ConfigError(f"--residual: {base!r} is not a baseline of {env_id}; valid: {valid}")
    if isinstance(scale, bool) or not (isinstance(scale, (int, float)) and 0 < scale <= 2):
        raise ConfigError(f"--residual-scale: must be in (0, 2] (a fraction of the actuator "
                          f"limits), got {scale!r}")
    frozen: dict[str, Any] = {}
    if base.endswith("_tuned"):
        from .tune import tuned_params
        frozen = tuned_params(base[:-len("_tuned")], tuned)
    if params:
        import inspect

        from . import baselines
        cls = getattr(baselines, BASELINES[base][0])
        known = [n for n in inspect.signature(cls).parameters if n != "spec"]
        for key, value in params.items():
            if key not in known:
                raise ConfigError(f"--residual-params: {key!r} is not a parameter of {base} "
                                  f"({BASELINES[base][0]}); valid: {known}")
            if isinstance(value, bool) or not isinstance(value, (int, float, str)):
                raise ConfigError(f"--residual-params: {key}: a number or a name expected, "
                                  f"got {value!r}")
        frozen.update(params)
    return {"base": base, "class": BASELINES[base][0], "params": frozen,
            "scale": float(scale)}


def build_base(residual: dict, spec) -> Any:
    """The base controller of a ``residual`` entry (resolve_base) for the task spec."""
    from . import baselines
    return getattr(baselines, residual["class"])(spec, **dict(residual.get("params") or {}))


def combine(base_action: np.ndarray, policy_action: np.ndarray, scale: float) -> np.ndarray:
    """clip(base + scale * clip(policy, -1, 1), -1, 1), float32, shapes (..., act_dim)."""
    a = np.asarray(base_action, np.float64) + scale * np.clip(
        np.asarray(policy_action, np.float64), -1.0, 1.0)
    return np.clip(a, -1.0, 1.0).astype(np.float32)


class ResidualVecEnv(VecEnvWrapper):
    """A VecEnv (raw observations, e.g. the SB3 adapter) whose action is the policy's
    correction: step(a) sends combine(base(obs), a, scale) to the wrapped env, obs being the
    last observation it returned (after an autoreset: the next episode's first). The base's
    predict gets ``episode_start`` (True on every lane after reset, then the lanes whose
    episode ended at the previous step), so a stateful base (the mission's mode manager, which
    keeps its mode per lane) restarts with each lane's episode."""

    def __init__(self, venv, residual: dict):
        super().__init__(venv)
        self.residual = dict(residual)
        self.scale = float(residual["scale"])
        self.base = build_base(residual, venv.unwrapped.core.spec)
        self._obs: np.ndarray | None = None
        self._starts = np.ones(self.num_envs, dtype=bool)

    def reset(self):
        self._obs = self.venv.reset()
        self._starts = np.ones(self.num_envs, dtype=bool)
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("ResidualVecEnv: step before reset")
        base, _ = self.base.predict(self._obs, episode_start=self._starts)
        self.venv.step_async(combine(base, actions, self.scale))

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        self._obs = obs
        self._starts = np.asarray(done, dtype=bool).copy()
        return obs, reward, done, infos
