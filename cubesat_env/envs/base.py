"""Gymnasium front ends over :class:`BatchCore`: the single env and the native vector env.

Both are thin: they validate actions, call ``BatchCore.step`` once per control period and
translate its arrays. All physics lives in the compiled kernels.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from . import kernels as K
from .core import BatchCore
from .spec import resolve

#: Observation bound: every observation is normalised (O(1)); the bound only excludes the
#: impossible (gyros saturate at a few hundred deg/s, i.e. obs of a few hundred at most).
OBS_BOUND = 1.0e4


def check_action(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """float64 C array of the given shape; ValueError for a wrong shape or non-numbers.

    Finiteness is checked by the step kernel before anything moves (``BatchCore.step`` raises
    ValueError for NaN or inf): a compiled scan costs nanoseconds, numpy's ~1 us."""
    if type(action) is np.ndarray and action.shape == shape and action.dtype.kind == "f":
        return np.ascontiguousarray(action, dtype=np.float64)
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be numbers of shape {shape}, got {action!r}") from None
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {a.shape}")
    return np.ascontiguousarray(a)


class CubeSatEnv(gym.Env):
    """Base of the single environments (see the task modules for the documentation)."""

    metadata = {"render_modes": []}
    task = ""

    def __init__(self, spacecraft: Any = "3U", orbit: Any = "leo_500", task_config: Any = None,
                 overrides: dict | None = None, observation_source: str | None = None):
        self.task_spec = resolve(self.task, spacecraft, orbit, task_config, overrides,
                            observation_source)
        self.core = BatchCore(self.task_spec, 1)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.core.obs_dim,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (self.core.act_dim,), np.float32)
        self._action_shape = (1, self.core.act_dim)
        self._single_shape = (self.core.act_dim,)
        self._action_buf = np.zeros(self._action_shape)
        self._needs_reset = True

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        # the core validates the options first: a refused reset changes nothing, gym's
        # np_random included
        self.core.reset_lanes(np.array([0]), [seed], options)
        super().reset(seed=seed)
        self._needs_reset = False
        return self.core.obs[0].copy(), self.core.info(0)

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode ends)")
        core = self.core
        if type(action) is np.ndarray and action.shape == self._single_shape and \
                action.dtype.kind == "f":
            a = self._action_buf  # one float64 row, filled in place: no allocation per step
            a[0] = action
        else:
            a = check_action(action, self._single_shape).reshape(self._action_shape)
        core.step(a)
        terminated, truncated = bool(core.terminated[0]), bool(core.truncated[0])
        self._needs_reset = terminated or truncated
        return core.obs[0].copy(), float(core.reward[0]), terminated, truncated, core.info(0)


class CubeSatVectorEnv(gym.vector.VectorEnv):
    """Native vector env: all lanes in one compiled call; next-step autoreset (as Gymnasium's
    CartPoleVectorEnv): the step after a lane's episode ends resets that lane, returns its
    first observation with reward 0 and ignores its action."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}
    task = ""

    def __init__(self, num_envs: int = 1, spacecraft: Any = "3U", orbit: Any = "leo_500",
                 task_config: Any = None, overrides: dict | None = None,
                 observation_source: str | None = None):
        self.task_spec = resolve(self.task, spacecraft, orbit, task_config, overrides,
                            observation_source)
        self.core = BatchCore(self.task_spec, num_envs)
        self.num_envs = num_envs
        self.single_observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.core.obs_dim,),
                                                   np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.core.act_dim,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._started = False

    def _infos(self) -> dict[str, Any]:
        inf = self.core.inf
        ones = np.ones(self.num_envs, dtype=np.bool_)
        info = {"t_s": inf[:, K.I_T].copy(), "_t_s": ones,
                "rate_deg_s": inf[:, K.I_RATE].copy(), "_rate_deg_s": ones,
                "success": inf[:, K.I_SUCCESS] > 0.5, "_success": ones,
                "power_w": inf[:, K.I_POWER].copy(), "_power_w": ones}
        if self.core.is_pointing:
            info["att_err_deg"], info["_att_err_deg"] = inf[:, K.I_ATT_ERR].copy(), ones
        return info

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + k for k in range(self.num_envs)]
        elif seed is None:
            seeds = [None] * self.num_envs
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset: {len(seeds)} seeds for {self.num_envs} envs")
        self.core.reset_lanes(np.arange(self.num_envs), seeds, options)
        self._autoreset[:] = False
        self._started = True
        return self.core.obs.copy(), self._infos()

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = check_action(actions, (self.num_envs, self.core.act_dim))
        c = self.core
        resetting = np.flatnonzero(self._autoreset)
        c.step(a)
        rewards = c.reward.copy()
        terminated, truncated = c.terminated.copy(), c.truncated.copy()
        if resetting.size:
            c.reset_lanes(resetting, [None] * resetting.size)
            rewards[resetting] = 0.0
            terminated[resetting] = False
            truncated[resetting] = False
        self._autoreset = terminated | truncated
        return c.obs.copy(), rewards, terminated, truncated, self._infos()
