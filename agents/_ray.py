"""Starting Ray for agents.sweep and agents.rllib: embedded on this machine, or joining a
cluster. Needs the ``ray`` extra."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
#: set in every Ray worker: numba's OpenMP threads wait passively (they starve torch
#: otherwise) and one numba thread per worker (each worker holds one CPU)
WORKER_ENV = {"OMP_WAIT_POLICY": "PASSIVE", "NUMBA_NUM_THREADS": "1"}
#: not uploaded to a cluster with the checkout
EXCLUDES = ["runs/", "sweeps/", ".venv/", ".venv-bsk/", ".git/", "*.nbi", "*.nbc",
            "__pycache__/", "*.rrd", ".numba_cache/"]


def init_ray(address: str | None = None, num_cpus: int | None = None,
             numba_threads: int = 1) -> None:
    """Embedded local Ray (address None; num_cpus default: all) with this checkout on the
    workers' PYTHONPATH, or ``ray.init(address)`` with the checkout shipped as the
    runtime_env working_dir (the cluster's nodes need the package's dependencies installed).
    Does nothing when Ray is already initialised."""
    import ray
    if ray.is_initialized():
        return
    env_vars = {**WORKER_ENV, "NUMBA_NUM_THREADS": str(int(numba_threads))}
    runtime_env: dict[str, Any] = {"env_vars": env_vars}
    if address:
        runtime_env.update(working_dir=str(REPO), excludes=EXCLUDES)
    else:
        env_vars["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    ray.init(address=address, num_cpus=None if address else num_cpus,
             runtime_env=runtime_env, include_dashboard=False)


def warm_kernels(env_id: str, env_kwargs: dict | None = None) -> None:
    """Compile (or load from numba's cache) the task's kernels in this process before Ray's
    workers start: concurrent processes compiling the same kernels can clash in the on-disk
    cache (tests/conftest.py), loading it concurrently is safe."""
    import gymnasium as gym
    import numpy as np

    import cubesat_env  # noqa: F401
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                        **(env_kwargs or {}))
    venv.reset(seed=0)
    venv.step(np.zeros(venv.action_space.shape, dtype=np.float32))
    venv.close()
