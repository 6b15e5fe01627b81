"""cubesat-env: CubeSat attitude-control environments on a batched, compiled simulator.

Importing the package registers every task of :mod:`cubesat_env.tasks` (the registry: one
module per task, each declaring its env id) with Gymnasium (single and native vector entry
points); the simulator is imported on first use.
Compiled kernels are cached in ``.numba_cache/src-<hash of the sources>`` of a source checkout,
in a per-user folder for an installed package (:mod:`cubesat_env._layout`);
``python -m cubesat_env.compile`` (``cubesat-compile``) compiles them all ahead.

It also sets ``OMP_WAIT_POLICY=PASSIVE`` unless the variable is already set: numba's OpenMP
workers otherwise spin after every parallel step, and on busy cores the spinning takes the
time the step needs (threaded step 0.2-0.5x of one thread with two busy cores). libgomp reads
the variable when numba's OpenMP layer loads, at the first parallel call, so this import must
come before any numba ``parallel=True`` function runs (docs/simulator_benchmarks.md, "Threads").
"""

import os as _os

from . import _layout

_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
_layout.configure_numba_cache()  # numba's cache folder; before any submodule imports numba

__version__ = "0.1.0"

#: The registered horizon of each id (declared by its task module, cubesat_env/tasks/:
#: ceil(max_episode_s / control_period_s) of the default task file; tests/test_specs.py checks
#: they agree). gym.make wraps a TimeLimit of this many steps, make_vec passes it to the native
#: vector env; kwargs that change the task's horizon: see docs/gymnasium.md, "Episode length".
from .tasks import MAX_EPISODE_STEPS as MAX_EPISODE_STEPS  # noqa: E402
from .tasks import register_gym  # noqa: E402

register_gym()
