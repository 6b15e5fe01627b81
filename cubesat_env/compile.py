"""Compile ahead: every kernel the environments run, compiled once into numba's disk cache.

    python -m cubesat_env.compile          # or the console script: cubesat-compile
    python -m cubesat_env.compile --tasks pointing --variants serial

For each task (detumble, pointing, mission) and each step variant (serial: the single env and
vector envs below PARALLEL_MIN_LANES lanes; parallel: from there on, lanes spread over the
cores) one batch of lanes is built with the default configuration, reset and stepped once, and
the task's classical baseline (the agents package, where installed) acts once. Kernels already
cached load in about a second each; a cold compile takes minutes on a few cores, after which
every process, tests and training included, finds them in the cache (where: ``--where``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .tasks import TASKS as _REGISTRY

#: every registered task (cubesat_env.tasks)
TASKS = tuple(_REGISTRY)
VARIANTS = ("serial", "parallel")


def compile_task(task: str, variant: str, agents: bool = True) -> tuple[float, bool]:
    """Build, reset and step one batch of ``task`` lanes with the ``variant`` step kernel (and
    let the baseline act once); returns (seconds, whether anything had to be compiled)."""
    import numpy as np

    from ._jit_notice import compile_notice
    from .envs.core import BatchCore

    t0 = time.perf_counter()
    with compile_notice(f"the {task} kernels, {variant} step") as notice:
        spec = _REGISTRY[task].front_end()().task_spec
        core = BatchCore(spec, 2, parallel=variant == "parallel")
        core.reset_lanes(np.arange(2), [0, 1])
        core.step(np.zeros((2, core.act_dim)))
        if agents:
            try:
                baseline = _REGISTRY[task].baseline_class()
            except ImportError:  # agents not installed: the env kernels only
                pass
            else:
                baseline(spec).predict(core.obs.copy())
    return time.perf_counter() - t0, notice.compiled


def compile_all(tasks=TASKS, variants=VARIANTS, agents: bool = True, out=sys.stdout) -> float:
    """:func:`compile_task` for every task and variant, one line each; returns the seconds."""
    from . import _layout

    todo = [(t, v) for t in tasks for v in variants]
    print(f"cubesat_env.compile: {len(todo)} kernel sets, cache: {_layout.cache_location()}",
          file=out, flush=True)
    total = 0.0
    for i, (task, variant) in enumerate(todo, 1):
        dt, compiled = compile_task(task, variant, agents)
        total += dt
        how = "compiled" if compiled else "loaded from the cache"
        print(f"[{i}/{len(todo)}] {task:<8s} {variant:<8s} {dt:7.1f} s  {how}", file=out,
              flush=True)
    print(f"cubesat_env.compile: done in {total:.1f} s", file=out, flush=True)
    if os.environ.get("NUMBA_CACHE_DIR") and set(tasks) == set(TASKS) and \
            set(variants) == set(VARIANTS):  # everything compiled: a fresh copy for the tests
        stamp = Path(os.environ["NUMBA_CACHE_DIR"], _layout.COMPILED_STAMP)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.touch()
    return total


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="cubesat-compile", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", nargs="+", choices=TASKS, default=list(TASKS),
                    help="tasks to compile (default: all)")
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS),
                    help="step kernels to compile (default: both)")
    ap.add_argument("--no-agents", action="store_true",
                    help="skip the classical baselines' kernels (agents package)")
    ap.add_argument("--where", action="store_true",
                    help="print where the kernels are cached and exit")
    args = ap.parse_args(argv)
    from . import _layout

    if args.where:
        print(_layout.cache_location())
        return 0
    compile_all(args.tasks, args.variants, not args.no_agents)
    return 0


if __name__ == "__main__":
    sys.exit(main())
