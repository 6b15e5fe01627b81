"""cubesat-env: CubeSat attitude-control environments on a batched, compiled simulator.

Importing the package registers ``CubeSat/Detumble-v0``, ``CubeSat/Pointing-v0`` and
``CubeSat/Mission-v0`` with
Gymnasium (single and native vector entry points); the simulator is imported on first use.
Compiled kernels are cached in ``.numba_cache/main`` of a source checkout, in a per-user folder
for an installed package (:mod:`cubesat_env._layout`); ``python -m cubesat_env.compile``
(``cubesat-compile``) compiles them all ahead.
"""

from . import _layout

_layout.configure_numba_cache()  # numba's cache folder; before any submodule imports numba

import gymnasium as _gym  # noqa: E402

__version__ = "0.1.0"

for _name, _cls in (("Detumble", "Detumble"), ("Pointing", "Pointing"), ("Mission", "Mission")):
    _id = f"CubeSat/{_name}-v0"
    if _id not in _gym.registry:
        _gym.register(
            id=_id,
            entry_point=f"cubesat_env.envs.{_cls.lower()}:{_cls}Env",
            vector_entry_point=f"cubesat_env.envs.{_cls.lower()}:{_cls}VectorEnv",
            disable_env_checker=False,
        )
