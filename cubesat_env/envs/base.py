"""Gymnasium front ends over :class:`BatchCore`: the single env and the native vector env.

Both are thin: they validate actions, call ``BatchCore.step`` once per control period and
translate its arrays. All physics lives in the compiled kernels; frames are drawn by
:mod:`cubesat_env.viz.frame` (``render_mode="rgb_array"``, ``"human"``).

The horizon (docs/gymnasium.md, "Episode length"): ``max_episode_steps`` control periods.
Its default is the task's ``ceil(max_episode_s / control_period_s)``, registered with every
id. A ``max_episode_steps`` given to the class (``gym.make_vec`` passes one) replaces the
task's seconds unless it is the registered default and the kwargs changed the task's horizon
(``make_vec`` injects the registered value: the kwargs' horizon wins). Under ``gym.make`` the
single env leaves the limit to gymnasium's ``TimeLimit`` when the kwargs keep the registered
horizon (so ``gym.make(id, max_episode_steps=n)`` can also lengthen episodes), and keeps its
own limit otherwise (warning that the ``TimeLimit`` needs the same ``max_episode_steps``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from ..tasks import ENV_ID, TASKS
from . import kernels as K
from .core import OBS_BOUND, BatchCore, OwnsArrays
from .curriculum import CurriculumControl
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


#: gymnasium id of each task (the frames' titles and the registry look-ups)
TASK_IDS = ENV_ID
_WARNED: set[tuple[str, int]] = set()


def task_horizon_steps(task_spec) -> int:
    """Control periods until the task's ``max_episode_s`` truncates an episode (the kernels
    truncate once t >= max_episode_s - 1e-9 s)."""
    return int(math.ceil((task_spec.max_episode_s - 1e-9) / task_spec.control_period_s))


def registered_horizon(task: str) -> int:
    """max_episode_steps registered for the task's id (its TaskDef, cubesat_env.tasks)."""
    return TASKS[task].max_episode_steps


def step_limit(task_spec, max_episode_steps: int | None) -> int | None:
    """The front end's own step limit (None: the task's seconds limit in the kernels decides).

    An explicit count wins, except the registered default when the kwargs changed the task's
    horizon (``make_vec`` passes the registered value when the user gave none)."""
    if max_episode_steps is None:
        return None
    if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps,
                                                             (int, np.integer)):
        raise TypeError(f"max_episode_steps must be a positive int, got {max_episode_steps!r}")
    if max_episode_steps < 1:
        raise ValueError(f"max_episode_steps must be a positive int, got {max_episode_steps}")
    own = task_horizon_steps(task_spec)
    if max_episode_steps == registered_horizon(task_spec.task) and own != max_episode_steps:
        return None
    return int(max_episode_steps)


def render_fps(task_spec) -> int | float:
    """Frames per simulated second: one frame per control period (real time)."""
    fps = 1.0 / task_spec.control_period_s
    return int(round(fps)) if abs(fps - round(fps)) < 1e-9 else fps


def _check_render_mode(mode: str | None, modes: list[str]) -> str | None:
    if mode is not None and mode not in modes:
        raise ValueError(f"render_mode must be None or one of {modes}, got {mode!r}")
    return mode


class CubeSatEnv(OwnsArrays, CurriculumControl, gym.Env):
    """Base of the single environments (see the task modules for the documentation).

    ``render_mode="rgb_array"``: ``render()`` returns the frame of
    :mod:`cubesat_env.viz.frame` ((384, 576, 3) uint8); ``"human"``: the same frame in a
    matplotlib window, drawn at every reset and step and paced to ``render_fps`` (one frame per
    control period: real time; set ``env.unwrapped.metadata["render_fps"]`` higher to speed
    it up); without a display, construction warns that no frames will be shown and the env
    runs on (so gymnasium's check_env passes headless). ``max_episode_steps``: see the module
    docstring."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 1}
    task = ""
    _spec = None

    def __init__(self, spacecraft: Any = "3U", orbit: Any = "leo_500", task_config: Any = None,
                 overrides: dict | None = None, observation_source: str | None = None,
                 render_mode: str | None = None, max_episode_steps: int | None = None):
        self.task_spec = resolve(self.task, spacecraft, orbit, task_config, overrides,
                            observation_source)
        self.render_mode = _check_render_mode(render_mode, self.metadata["render_modes"])
        self.metadata = {**type(self).metadata, "render_fps": render_fps(self.task_spec)}
        self._step_limit = step_limit(self.task_spec, max_episode_steps)
        self.core = BatchCore(self.task_spec, 1)
        if self._step_limit is not None:
            self.core.tp[K.TP_MAX_T] = np.inf
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.core.obs_dim,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (self.core.act_dim,), np.float32)
        self._action_shape = (1, self.core.act_dim)
        self._single_shape = (self.core.act_dim,)
        self._action_buf = np.zeros(self._action_shape)
        self._needs_reset = True
        self._renderer = self._window = None
        if self.render_mode == "human":
            from ..viz.window import FrameWindow

            try:
                self._window = FrameWindow(TASK_IDS[self.task])
            except RuntimeError as e:  # headless: warn once here, then show nothing
                gym.logger.warn(f"{e}; this env shows no frames")

    @property
    def max_episode_steps(self) -> int | None:
        """The env's own horizon in control periods; None when gymnasium's TimeLimit (gym.make
        with the registered horizon) is the only limit."""
        if self._step_limit is not None:
            return self._step_limit
        if not np.isfinite(self.core.tp[K.TP_MAX_T]):
            return None
        return task_horizon_steps(self.task_spec)

    @property
    def spec(self):
        return self._spec

    @spec.setter
    def spec(self, value) -> None:
        """gym.make assigns the spec right after construction, then wraps the TimeLimit."""
        self._spec = value
        if value is None or value.id != TASK_IDS.get(self.task) or self._step_limit is not None:
            return
        own, registered = task_horizon_steps(self.task_spec), registered_horizon(self.task)
        if own == registered:  # the TimeLimit (registered or gym.make's max_episode_steps)
            self.core.tp[K.TP_MAX_T] = np.inf
        elif (value.id, own) not in _WARNED:
            _WARNED.add((value.id, own))
            gym.logger.warn(
                f"{value.id}: the kwargs set a horizon of {own} steps (task max_episode_s = "
                f"{self.task_spec.max_episode_s:g} s / control_period_s = "
                f"{self.task_spec.control_period_s:g} s); gym.make's TimeLimit counts "
                f"{registered} (the registered max_episode_steps) unless you passed "
                f"max_episode_steps={own} to gym.make, which makes them agree")

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        # the core validates the options first: a refused reset changes nothing, gym's
        # np_random included
        self.core.reset_lanes(np.array([0]), [seed], options)
        super().reset(seed=seed)
        self._needs_reset = False
        if self._window is not None:
            self._window.show(self._frame(0), self.metadata["render_fps"])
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
        if self._step_limit is not None and not terminated:
            truncated = bool(core.episode_steps[0] >= self._step_limit)
        self._needs_reset = terminated or truncated
        if self._window is not None:
            self._window.show(self._frame(0), self.metadata["render_fps"])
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

    def _frame(self, k: int) -> np.ndarray:
        if self._renderer is None:
            self._renderer = make_renderer(self.task_spec)
        return render_lane(self._renderer, self.core, k)

    def render(self):
        """The current frame: (384, 576, 3) uint8 with ``render_mode="rgb_array"``; None
        (drawn in the window at every step) with ``"human"``; None and a warning without."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with "
                            f'render_mode="rgb_array" (e.g. gym.make("{TASK_IDS[self.task]}", '
                            'render_mode="rgb_array"))')
            return None
        if self.core.np_random[0] is None:
            raise RuntimeError("call reset() before render()")
        if self.render_mode == "human":
            if self._window is not None:
                self._window.show(self._frame(0), self.metadata["render_fps"])
            return None
        return self._frame(0)

    def close(self):
        if self._window is not None:
            self._window.close()
            self._window = None
        super().close()


def make_renderer(task_spec):
    """A FrameRenderer for the task's spacecraft, titled "<Task>-v0 · <spacecraft>"."""
    from ..viz.frame import FrameRenderer, box_size_m

    sc = task_spec.spacecraft
    return FrameRenderer(box_size_m(sc.facets),
                         f"{TASKS[task_spec.task].short_id} · {sc.name}")


def render_lane(renderer, core: BatchCore, k: int) -> np.ndarray:
    """The frame of lane k of a BatchCore (its info row and its ECI velocity)."""
    from ..viz.frame import scene_from_info

    return renderer.render(scene_from_info(core.info(k), core.state.v_i[k]))


class CubeSatVectorEnv(OwnsArrays, CurriculumControl, gym.vector.VectorEnv):
    """Native vector env: all lanes in one compiled call; next-step autoreset (as Gymnasium's
    CartPoleVectorEnv): the step after a lane's episode ends resets that lane, returns its
    first observation with reward 0 and ignores its action."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"],
                "render_fps": 1}
    task = ""
    _spec = None

    def __init__(self, num_envs: int = 1, spacecraft: Any = "3U", orbit: Any = "leo_500",
                 task_config: Any = None, overrides: dict | None = None,
                 observation_source: str | None = None, render_mode: str | None = None,
                 max_episode_steps: int | None = None, render_lanes: int | None = None):
        self.task_spec = resolve(self.task, spacecraft, orbit, task_config, overrides,
                            observation_source)
        self.render_mode = _check_render_mode(render_mode, self.metadata["render_modes"])
        self.metadata = {**type(self).metadata, "render_fps": render_fps(self.task_spec)}
        if render_lanes is None:
            render_lanes = num_envs
        if not 1 <= render_lanes <= num_envs:
            raise ValueError(f"render_lanes must be in [1, num_envs = {num_envs}], got "
                             f"{render_lanes}")
        self.render_lanes = int(render_lanes)
        self._step_limit = step_limit(self.task_spec, max_episode_steps)
        self.core = BatchCore(self.task_spec, num_envs)
        if self._step_limit is not None:
            self.core.tp[K.TP_MAX_T] = np.inf
        self.max_episode_steps = (self._step_limit if self._step_limit is not None
                                  else task_horizon_steps(self.task_spec))
        self._renderer = None
        self.num_envs = num_envs
        self.single_observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.core.obs_dim,),
                                                   np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.core.act_dim,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._started = False

    @property
    def spec(self):
        return self._spec

    @spec.setter
    def spec(self, value) -> None:
        """make_vec assigns the registered spec: report the horizon this env really has."""
        if value is not None and value.max_episode_steps != self.max_episode_steps:
            kwargs = {**value.kwargs, "max_episode_steps": self.max_episode_steps}
            value = dataclasses.replace(value, max_episode_steps=self.max_episode_steps,
                                        kwargs=kwargs)
        self._spec = value

    def _infos(self) -> dict[str, Any]:
        """The single env's info keys, batched with their ``_key`` masks (all True)."""
        return self.core.info_batch()

    def render(self) -> tuple[np.ndarray, ...] | None:
        """Frames of the first ``render_lanes`` lanes: a tuple of (384, 576, 3) uint8. The
        default, every lane, is gymnasium's vector convention (gymnasium.wrappers.vector's
        RecordVideo tiles them and needs one per lane); a frame costs milliseconds, so with
        many lanes pass ``render_lanes=k`` for lanes 0..k-1 and record them yourself."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with "
                            'render_mode="rgb_array"')
            return None
        if not self._started:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            self._renderer = make_renderer(self.task_spec)
        return tuple(render_lane(self._renderer, self.core, k) for k in range(self.render_lanes))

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
        if self._step_limit is not None:
            truncated = (c.episode_steps >= self._step_limit) & ~terminated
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
