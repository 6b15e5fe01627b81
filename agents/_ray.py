"""Starting Ray for agents.sweep and agents.rllib: embedded on this machine, or joining a
cluster. Needs the ``ray`` extra.

On a cluster the checkout travels as the job's ``working_dir``, a new path in every job: its
workers use the per-user kernel cache keyed on the source (``CUBESAT_ENV_NUMBA_CACHE=user``,
:mod:`cubesat_env._layout`), which every job with the same source shares, and
:func:`start_ray` compiles (or loads) the task's kernels once per node before the trials
start (docs/ray.md, "Where Ray runs")."""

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


def runtime_env(address: str | None = None, numba_threads: int = 1) -> dict[str, Any]:
    """The job's runtime_env: the worker variables; embedded (address None) this checkout on
    PYTHONPATH (its own kernel cache), on a cluster the checkout as working_dir and the
    per-user, source-keyed kernel cache (``CUBESAT_ENV_NUMBA_CACHE=user``)."""
    env_vars = {**WORKER_ENV, "NUMBA_NUM_THREADS": str(int(numba_threads))}
    env: dict[str, Any] = {"env_vars": env_vars}
    if address:
        env.update(working_dir=str(REPO), excludes=EXCLUDES)
        env_vars["CUBESAT_ENV_NUMBA_CACHE"] = "user"
    else:
        env_vars["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    return env


def init_ray(address: str | None = None, num_cpus: int | None = None,
             numba_threads: int = 1) -> None:
    """Embedded local Ray (address None; num_cpus default: all) with this checkout on the
    workers' PYTHONPATH, or ``ray.init(address)`` with the checkout shipped as the
    runtime_env working_dir (the cluster's nodes need the package's dependencies installed):
    :func:`runtime_env`. Does nothing when Ray is already initialised."""
    import ray
    if ray.is_initialized():
        return
    ray.init(address=address, num_cpus=None if address else num_cpus,
             runtime_env=runtime_env(address, numba_threads), include_dashboard=False)


def start_ray(env_id: str, env_kwargs: dict | None = None, address: str | None = None,
              num_cpus: int | None = None) -> float:
    """Ray with the task's kernels compiled before any trial or runner starts; returns the
    seconds that took. Embedded: :func:`warm_kernels` here (this checkout's cache, which the
    workers share), then :func:`init_ray`. On a cluster: :func:`init_ray`, then
    :func:`warm_kernels` as one task per alive node under the job's runtime_env, so each node
    fills its per-user cache once (cold on a node's first job with this source, seconds
    after) and the trials never compile at the same time."""
    import time
    t0 = time.perf_counter()
    if not address:
        warm_kernels(env_id, env_kwargs)
        init_ray(None, num_cpus)
        return time.perf_counter() - t0
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy
    init_ray(address, num_cpus)
    task = ray.remote(num_cpus=1)(warm_kernels)
    nodes = [n["NodeID"] for n in ray.nodes() if n.get("Alive")]
    print(f"compiling (or loading) the {env_id} kernels on {len(nodes)} node(s) ...",
          flush=True)
    ray.get([task.options(scheduling_strategy=NodeAffinitySchedulingStrategy(node, soft=False))
             .remote(env_id, env_kwargs) for node in nodes])
    wall = time.perf_counter() - t0
    print(f"kernels ready on {len(nodes)} node(s) in {wall:.1f} s", flush=True)
    return wall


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
