#!/usr/bin/env python
"""Threaded vs one-thread vector step, on a quiet machine and with a competing process.

numba's OpenMP workers (libgomp) spin-wait after each parallel step unless told otherwise; on
a machine whose cores are busy the spinning steals the time the step needs. ``cubesat_env``
therefore sets ``OMP_WAIT_POLICY=PASSIVE`` on import unless the user chose a policy. This
script measures, for each threading configuration in a fresh subprocess (the policy is read
when the OpenMP runtime loads): ``BatchCore.step`` control periods/s of N lanes with the
parallel kernel (``numba.get_num_threads()`` threads) against the serial kernel, both in the
same process, blocks interleaved; first as the machine is, then while a competing process
(``while True: pass``) keeps one core busy. The ratio threaded / one thread is the figure.

Configurations: ``package`` (what a user gets: cubesat_env's default), ``gomp-default``
(libgomp's own default, i.e. before cubesat_env set one: spin ~300k rounds, then sleep),
``active`` (``OMP_WAIT_POLICY=ACTIVE``: spin forever), ``workqueue`` (numba's workqueue
threading layer instead of OpenMP).

    python bench/bench_threads.py [--quick] [--seconds S] [--lanes N] [--configs ...]
                                  [--ids ...] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import add_json_option, emit, progress_printer  # noqa: E402  (bench/ helper)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
IDS = ("detumble", "pointing")  # task names (cubesat_env.tasks): this process imports nothing
CONFIGS = {
    "package": {},
    "gomp-default": {"OMP_WAIT_POLICY": None},
    "active": {"OMP_WAIT_POLICY": "ACTIVE"},
    "workqueue": {"NUMBA_THREADING_LAYER": "workqueue"},
}


def _hog() -> subprocess.Popen:
    """A process that keeps one core busy until killed."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def _child(config: str, lanes: int, seconds: float, ids=IDS) -> dict:
    """Measure in this process (started by main with the configuration's environment)."""
    if CONFIGS[config].get("OMP_WAIT_POLICY", "") is None:
        import cubesat_env  # noqa: F401  (sets its default ...)
        os.environ.pop("OMP_WAIT_POLICY", None)  # ... which this configuration undoes
    import gymnasium as gym
    import numba
    import numpy as np

    import cubesat_env  # noqa: F401,F811
    from cubesat_env.envs.core import BatchCore
    from cubesat_env.tasks import TASKS

    res = {"config": config, "lanes": lanes, "threads": numba.get_num_threads(),
           "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"), "ids": {}}
    cores = {}
    for task in ids:
        env_id = TASKS[task].env_id
        spec = gym.make(env_id).unwrapped.task_spec
        pair = []
        for parallel in (False, True):
            core = BatchCore(spec, lanes, parallel=parallel)
            core.reset_lanes(np.arange(lanes), list(range(lanes)))
            act = np.zeros((lanes, core.act_dim))

            def step(core=core, act=act):
                core.step(act)
                done = np.flatnonzero(core.terminated | core.truncated)
                if done.size:
                    core.reset_lanes(done, [None] * done.size)

            step()  # compile / load the cache, start the thread pool
            pair.append(step)
        cores[env_id] = pair
    res["threading_layer"] = numba.threading_layer()

    def rate(fn, budget):
        n, t0 = 0, time.perf_counter()
        while n < 2 or time.perf_counter() - t0 < budget:
            fn()
            n += 1
        return n / (time.perf_counter() - t0)

    for load in ("as is", "one core busy"):
        hog = _hog() if load != "as is" else None
        try:
            if hog is not None:
                time.sleep(0.2)
            for env_id, (serial, threaded) in cores.items():
                best = [0.0, 0.0]
                for _ in range(3):  # interleaved blocks, best of 3 each
                    best[0] = max(best[0], rate(serial, seconds / 6))
                    best[1] = max(best[1], rate(threaded, seconds / 6))
                d = res["ids"].setdefault(env_id, {})
                d[load] = {"serial_steps_s": best[0] * lanes, "threaded_steps_s": best[1] * lanes,
                           "ratio": best[1] / best[0], "load_1min": os.getloadavg()[0]}
        finally:
            if hog is not None:
                hog.kill()
                hog.wait()
    return res


def run(configs=tuple(CONFIGS), lanes: int = 1024, seconds: float = 3.0,
        progress: bool = True, ids=IDS) -> dict:
    """Figures of every configuration, each measured in a fresh subprocess."""
    out = {"lanes": lanes, "seconds_per_figure": seconds, "cores": os.cpu_count(),
           "load_1_5_15_start": [round(x, 2) for x in os.getloadavg()], "configs": {}}
    say = progress_printer(progress)
    for name in configs:
        say(f"[threads] {name} ...")
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            filter(None, [ROOT, os.environ.get("PYTHONPATH")])))
        env.pop("OMP_WAIT_POLICY", None)  # each configuration sets its own
        env.pop("NUMBA_THREADING_LAYER", None)
        for k, v in CONFIGS[name].items():
            if v is not None:
                env[k] = v
        proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", name,
                               "--lanes", str(lanes), "--seconds", str(seconds),
                               "--ids", *ids],
                              env=env, stdout=subprocess.PIPE, text=True, cwd=ROOT)
        if proc.returncode:
            raise RuntimeError(f"bench_threads child {name!r} failed ({proc.returncode})")
        out["configs"][name] = json.loads(proc.stdout.strip().splitlines()[-1])
    out["load_1_5_15_end"] = [round(x, 2) for x in os.getloadavg()]
    return out


def report(res: dict) -> str:
    lines = [f"Threaded / one-thread BatchCore.step, N = {res['lanes']} lanes, {res['cores']} "
             f"cores; load average at start {res['load_1_5_15_start']}, end "
             f"{res['load_1_5_15_end']} (other processes included)",
             f"  {'configuration':<14} {'layer':<9} {'wait policy':<11} {'task':<20} "
             f"{'as is':>7} {'1-min load':>10} {'one core busy':>14} {'1-min load':>10}"]
    for name, c in res["configs"].items():
        for env_id, d in c["ids"].items():
            a, b = d["as is"], d["one core busy"]
            lines.append(f"  {name:<14} {c['threading_layer']:<9} "
                         f"{str(c['omp_wait_policy']):<11} {env_id:<20} {a['ratio']:>6.2f}x "
                         f"{a['load_1min']:>10.1f} {b['ratio']:>13.2f}x {b['load_1min']:>10.1f}")
    lines.append("  ratio = threaded env-steps/s over serial env-steps/s, same process, "
                 "interleaved blocks, best of 3")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="1 s per figure instead of 3 s")
    ap.add_argument("--seconds", type=float, help="timing budget per figure [s]")
    ap.add_argument("--lanes", type=int, default=1024, help="lanes N (default 1024)")
    ap.add_argument("--configs", nargs="+", choices=sorted(CONFIGS), help="subset to run")
    ap.add_argument("--ids", nargs="+", choices=IDS, default=list(IDS), help="tasks to run")
    add_json_option(ap)
    ap.add_argument("--child", choices=sorted(CONFIGS), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    sec = args.seconds if args.seconds is not None else (1.0 if args.quick else 3.0)
    if not sec > 0:
        ap.error("--seconds must be > 0")
    if args.lanes < 1:
        ap.error("--lanes must be >= 1")
    if args.child:
        print(json.dumps(_child(args.child, args.lanes, sec, tuple(args.ids))))
        return 0
    res = run(args.configs or tuple(CONFIGS), args.lanes, sec, ids=tuple(args.ids))
    return emit(res, report, args.json)


if __name__ == "__main__":
    sys.exit(main())
