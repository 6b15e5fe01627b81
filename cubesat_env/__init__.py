"""cubesat-env: CubeSat attitude-control environments on a batched, compiled simulator.

Importing the package registers ``CubeSat/Detumble-v0``, ``CubeSat/Pointing-v0`` and
``CubeSat/Mission-v0`` and ``CubeSat/GroundTarget-v0`` with
Gymnasium (single and native vector entry points); the simulator is imported on first use.
Compiled kernels are cached in ``.numba_cache/main`` of a source checkout, in a per-user folder
for an installed package (:mod:`cubesat_env._layout`); ``python -m cubesat_env.compile``
(``cubesat-compile``) compiles them all ahead.

It also sets ``OMP_WAIT_POLICY=PASSIVE`` unless the variable is already set: numba's OpenMP
workers otherwise spin after every parallel step, and on busy cores the spinning takes the
time the step needs (threaded step 0.2-0.5x of one thread with two busy cores). libgomp reads
the variable when numba's OpenMP layer loads, at the first parallel call, so this import must
come before any numba ``parallel=True`` function runs (docs/benchmarks.md, "Threads").
"""

import os as _os

from . import _layout

_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
_layout.configure_numba_cache()  # numba's cache folder; before any submodule imports numba

import gymnasium as _gym  # noqa: E402

__version__ = "0.1.0"

#: The registered horizon of each id: ceil(max_episode_s / control_period_s) of the default task
#: file (configs/tasks/*.yaml; tests/test_specs.py checks they agree). gym.make wraps a
#: TimeLimit of this many steps, make_vec passes it to the native vector env; kwargs that
#: change the task's horizon: see docs/gymnasium.md, "Episode length".
MAX_EPISODE_STEPS = {
    "CubeSat/Detumble-v0": 17000,  # 17,000 s at 1 s
    "CubeSat/Pointing-v0": 1200,  # 600 s at 0.5 s
    "CubeSat/Mission-v0": 34000,  # 17,000 s at 0.5 s
    "CubeSat/GroundTarget-v0": 1600,  # 800 s at 0.5 s
}

for _name in ("Detumble", "Pointing", "Mission"):
    _id = f"CubeSat/{_name}-v0"
    if _id not in _gym.registry:
        _gym.register(
            id=_id,
            entry_point=f"cubesat_env.envs.{_name.lower()}:{_name}Env",
            vector_entry_point=f"cubesat_env.envs.{_name.lower()}:{_name}VectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS[_id],
            disable_env_checker=False,
        )
if "CubeSat/GroundTarget-v0" not in _gym.registry:
    _gym.register(
        id="CubeSat/GroundTarget-v0",
        entry_point="cubesat_env.envs.ground_target:GroundTargetEnv",
        vector_entry_point="cubesat_env.envs.ground_target:GroundTargetVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS["CubeSat/GroundTarget-v0"],
        disable_env_checker=False,
    )
