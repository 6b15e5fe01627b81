"""RLlib (new API stack) env creator for the CubeSat tasks. Needs the ``ray`` extra.

    from cubesat_env.envs.rllib import register
    register()                                   # tune.register_env("cubesat", env_creator)
    config = (PPOConfig().environment("cubesat", env_config={"env_id": env_id})
              .env_runners(num_env_runners=2, num_envs_per_env_runner=64,
                           gym_env_vectorize_mode="vector_entry_point"))

RLlib's ``SingleAgentEnvRunner`` calls a registered creator with the ``env_config``
(an ``EnvContext``) for one env and with ``num_envs`` added for a vector env. This creator
returns the task's single env (``gym.make``) or, with ``num_envs``, the native vector env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``: every lane of the runner in one
compiled step). With RLlib's ``gym_env_vectorize_mode="vector_entry_point"`` the runner steps
the native vector env; with the default ``"sync"`` RLlib vectorises single envs itself (one
compiled call per lane and step: slower, the same episodes). The native vector env autoresets
at the next step (Gymnasium's ``NEXT_STEP`` mode), which is the mode RLlib's runners expect.

env_config keys: ``env_id`` (an id of :mod:`cubesat_env.tasks`; default the first registered)
and the env kwargs (``spacecraft``, ``orbit``, ``task_config``, ``overrides``,
``observation_source``); anything else raises ``ConfigError`` naming the key. Seeding is
RLlib's (``config.debugging(seed=...)``: each runner resets its lanes from its own seed).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from ..config import ConfigError
from ..tasks import ENV_IDS as REGISTERED_IDS

#: the env ids this creator builds
ENV_IDS = REGISTERED_IDS
#: env kwargs accepted in env_config (besides env_id and RLlib's num_envs)
ENV_KWARGS = ("spacecraft", "orbit", "task_config", "overrides", "observation_source")
#: the default name for :func:`register`
ENV_NAME = "cubesat"


def split_env_config(env_config: Mapping[str, Any] | None) -> tuple[str, int | None, dict]:
    """(env_id, num_envs or None, env kwargs) from an RLlib env_config; ConfigError for an
    unknown env id or key."""
    cfg = dict(env_config or {})
    env_id = cfg.pop("env_id", ENV_IDS[0])
    if env_id not in ENV_IDS:
        raise ConfigError(f"<rllib env_config>: env_id: {env_id!r} is not one of {list(ENV_IDS)}")
    num_envs = cfg.pop("num_envs", None)
    if num_envs is not None and (isinstance(num_envs, bool) or not isinstance(num_envs, int)
                                 or num_envs < 1):
        raise ConfigError(f"<rllib env_config>: num_envs: {num_envs!r} is not an int >= 1")
    unknown = sorted(set(cfg) - set(ENV_KWARGS))
    if unknown:
        raise ConfigError(f"<rllib env_config>: unknown key(s) {unknown}; known: "
                          f"{['env_id', 'num_envs', *ENV_KWARGS]}")
    return env_id, num_envs, cfg


def env_creator(env_config: Mapping[str, Any] | None = None):
    """The single env, or the native vector env when env_config has ``num_envs``."""
    import cubesat_env  # noqa: F401  (registers the env ids in this process)
    env_id, num_envs, kwargs = split_env_config(env_config)
    if num_envs is None:
        return gym.make(env_id, **kwargs)
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        **kwargs)


def register(name: str = ENV_NAME) -> str:
    """``ray.tune.register_env(name, env_creator)``; returns the name."""
    from ray.tune.registry import register_env
    register_env(name, env_creator)
    return name
