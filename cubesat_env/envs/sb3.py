"""Stable-Baselines3 ``VecEnv`` adapter on the batched core (SB3 does not take Gymnasium vector
envs). Needs the ``train`` extra (stable-baselines3).

SB3 semantics: a lane whose episode ends is reset inside ``step_wait``; the returned
observation is the new episode's first one, the final observation is in
``infos[k]["terminal_observation"]`` and ``infos[k]["TimeLimit.truncated"]`` marks truncation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from ..tasks import ENV_IDS, TASK_OF
from .base import OBS_BOUND, check_action
from .core import BatchCore, OwnsArrays
from .curriculum import CurriculumControl
from .spec import resolve

#: env id -> task name (the registry's, cubesat_env.tasks)
TASKS = TASK_OF


class CubeSatSB3VecEnv(OwnsArrays, CurriculumControl, VecEnv):
    """num_envs lanes of one task id in a single compiled step."""

    def __init__(self, env_id: str = ENV_IDS[0], num_envs: int = 1, seed: int | None = None,
                 **env_kwargs: Any):
        if env_id not in TASKS:
            raise ValueError(f"unknown env id {env_id!r}; known: {sorted(TASKS)}")
        self.task_spec = resolve(TASKS[env_id], **env_kwargs)
        self.core = BatchCore(self.task_spec, num_envs)
        obs_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.core.obs_dim,), np.float32)
        act_space = spaces.Box(-1.0, 1.0, (self.core.act_dim,), np.float32)
        self.render_mode = None
        super().__init__(num_envs, obs_space, act_space)
        self.env_id = env_id
        self._seed = seed
        self._actions: np.ndarray | None = None

    def seed(self, seed: int | None = None):
        self._seed = seed
        return [None if seed is None else seed + k for k in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        """Reset every lane with the seed of :meth:`seed` and the options of ``set_options``
        (both for this reset only, as in SB3's DummyVecEnv). The options of all lanes are
        validated first: a ValueError leaves the env as it was, seed and options kept."""
        seeds = ([None] * self.num_envs if self._seed is None
                 else [self._seed + k for k in range(self.num_envs)])
        options = getattr(self, "_options", None) or [{}] * self.num_envs
        self.core.reset_lanes(np.arange(self.num_envs), seeds, [o or None for o in options])
        self._seed = None  # later resets continue each lane's generator
        self._reset_options()
        self._reset_infos = [self.core.info(k) for k in range(self.num_envs)]
        return self.core.obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = check_action(np.asarray(actions, dtype=np.float64).reshape(
            self.num_envs, -1), (self.num_envs, self.core.act_dim))

    def step_wait(self):
        c = self.core
        c.step(self._actions)
        obs = c.obs.copy()
        rewards = c.reward.astype(np.float32)
        dones = c.terminated | c.truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(dones)
        for k in ended:
            info = c.info(int(k))
            info["terminal_observation"] = obs[k].copy()
            info["TimeLimit.truncated"] = bool(c.truncated[k] and not c.terminated[k])
            info["episode"] = {"r": float(c.episode_return[k]), "l": int(c.episode_steps[k]),
                               "t": float(c.state.t_s[k])}
            infos[k] = info
        if ended.size:
            c.reset_lanes(ended, [None] * ended.size)
            obs[ended] = c.obs[ended]
        return obs, rewards, dones, infos

    def get_state(self, index: int | None = None) -> dict[str, Any] | list[dict[str, Any]]:
        """Snapshot of lane ``index`` (or the list of every lane's): the same lane snapshot as
        :meth:`cubesat_env.envs.CubeSatVectorEnv.get_state` (interchangeable with it and with
        the single env's); RuntimeError before the first reset."""
        if any(g is None for g in self.core.np_random):
            raise RuntimeError("get_state: call reset() first")
        if index is None:
            return [self.get_state(k) for k in range(self.num_envs)]
        snap = self.core.get_lane_state(index)
        snap["episode_over"] = False  # SB3 resets an ended lane inside step_wait
        return snap

    def set_state(self, state: dict[str, Any] | list[dict[str, Any]],
                  index: int | None = None) -> None:
        """Restore lane ``index`` (or every lane from a list); a snapshot whose episode was
        over resets that lane now, continuing its generator (as ``step_wait`` would have).
        ValueError naming the key if a snapshot does not fit."""
        if index is None:
            if not isinstance(state, (list, tuple)) or len(state) != self.num_envs:
                raise ValueError(f"set_state: index=None needs a list of {self.num_envs} lane "
                                 "snapshots")
            for k, snap in enumerate(state):
                self.set_state(snap, k)
            return
        over = state.get("episode_over") if isinstance(state, dict) else None
        if not isinstance(over, (bool, np.bool_)):
            raise ValueError("set_state: not an env snapshot (no bool 'episode_over'); use "
                             "get_state()")
        self.core.set_lane_state(index, state)
        if over:
            self.core.reset_lanes(np.array([index]), [None])

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        return [getattr(self, method_name)(*method_args, **method_kwargs)
                for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None] * self.num_envs
