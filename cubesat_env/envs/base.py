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
from .core import OBS_BOUND, BatchCore, OwnsArrays
from .spec import resolve

__all__ = ["OBS_BOUND", "CubeSatEnv", "CubeSatVectorEnv", "check_action"]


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


class CubeSatEnv(OwnsArrays, gym.Env):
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

    def get_state(self) -> dict[str, Any]:
        """Snapshot of the env (plain numpy arrays and dicts, picklable): the spacecraft, its
        sensors, noise streams and estimator, the task's timers and targets, the random
        generator of the next reset and whether the episode is over.
        :meth:`set_state` on this or another env of the same task and configuration continues
        bit-identically; it is interchangeable with a lane of the vector env
        (:meth:`CubeSatVectorEnv.get_state`). RuntimeError before the first reset."""
        if self.core.np_random[0] is None:
            raise RuntimeError("get_state: call reset() first")
        snap = self.core.get_lane_state(0)
        snap["episode_over"] = bool(self._needs_reset)
        return snap

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a snapshot of :meth:`get_state` (ValueError naming the key if it does not
        fit this env; nothing changes then). The next :meth:`step` continues from it (or, if
        its episode was over, the next :meth:`reset`)."""
        over = _episode_over(state)
        self.core.set_lane_state(0, state)
        self._needs_reset = over


class CubeSatVectorEnv(OwnsArrays, gym.vector.VectorEnv):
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
        infos = self._infos()
        if c.n_failed:
            self._failure_infos(infos)
        return c.obs.copy(), rewards, terminated, truncated, infos

    def _failure_infos(self, info: dict[str, Any]) -> None:
        """Lanes whose physics went non-finite this step (terminated as a failure; the next
        step resets them): ``numerical_failure`` (bool per lane) and its message
        ``numerical_failure_msg``, masked to those lanes (Gymnasium's ``_key`` masks)."""
        failed = ~self.core.ok
        if not failed.any():  # only lanes reset in this step had failed (stale flags)
            return
        msg = np.full(self.num_envs, "", dtype=object)
        for k in np.flatnonzero(failed):
            msg[k] = self.core.failure_message(int(k))
        info["numerical_failure"], info["_numerical_failure"] = failed.copy(), failed.copy()
        info["numerical_failure_msg"], info["_numerical_failure_msg"] = msg, failed.copy()

    def get_state(self, index: int | None = None) -> dict[str, Any] | list[dict[str, Any]]:
        """Snapshot of lane ``index`` (a dict of plain numpy arrays, picklable), or the list of
        every lane's (``index=None``). Interchangeable with the single env's
        :meth:`CubeSatEnv.get_state`: a lane snapshot restores into any lane of a vector env
        or a single env of the same task and configuration and continues bit-identically
        (an episode that was over is reset on that lane's next step, continuing its
        generator). RuntimeError before the first reset."""
        if not self._started:
            raise RuntimeError("get_state: call reset() first")
        if index is None:
            return [self.get_state(k) for k in range(self.num_envs)]
        snap = self.core.get_lane_state(index)
        snap["episode_over"] = bool(self._autoreset[index])
        return snap

    def set_state(self, state: dict[str, Any] | list[dict[str, Any]],
                  index: int | None = None) -> None:
        """Restore lane ``index`` from one snapshot, or every lane from a list of num_envs
        snapshots (``index=None``); ValueError naming the key if one does not fit (nothing
        changes then). Before the first reset only a full list is accepted."""
        if index is None:
            if not isinstance(state, (list, tuple)) or len(state) != self.num_envs:
                raise ValueError(f"set_state: index=None needs a list of {self.num_envs} lane "
                                 "snapshots")
            backup = self.get_state() if self._started else None
            try:
                for k, snap in enumerate(state):
                    self._set_lane(k, snap)
            except ValueError:  # a lane did not fit: the lanes before it are restored
                for k, snap in enumerate(backup or ()):
                    self._set_lane(k, snap)
                raise
            self._started = True
            return
        if not self._started:
            raise RuntimeError("set_state: call reset() first (or pass every lane's snapshot)")
        self._set_lane(index, state)

    def _set_lane(self, k: int, snap: dict[str, Any]) -> None:
        over = _episode_over(snap)
        self.core.set_lane_state(k, snap)
        self._autoreset[k] = over


def _episode_over(snap: Any) -> bool:
    """The snapshot's ``episode_over`` flag (ValueError if missing)."""
    if not isinstance(snap, dict) or not isinstance(snap.get("episode_over"), (bool, np.bool_)):
        raise ValueError("set_state: not an env snapshot (no bool 'episode_over'); use "
                         "get_state()")
    return bool(snap["episode_over"])
