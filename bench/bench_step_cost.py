#!/usr/bin/env python
"""The compiled task step of this checkout against another checkout of the project, side by side.

Each tree's step (``BatchCore.step``, serial, one core, zero action, the task's default
configuration) is timed in its own process, the two trees alternating, ``--repeats`` rounds;
each timing is the CPU time of the process (``time.process_time``: what the step used, however
busy the machine) and its wall time, per lane and control period. The report gives both trees'
medians and the median of the per-round ratios, so a shared machine's load, which changes
from round to round, cancels out in each ratio.

    python bench/bench_step_cost.py --baseline /path/to/other/checkout [--repeats 5]
                                    [--front core|single|vector]

``--front single`` times the Gymnasium env instead (``gym.make(env id)``, one lane, Python
front end included: what a plain Gymnasium user sees), ``--front vector`` the native vector env
(``gym.make_vec(env id, num_envs=--lanes, vectorization_mode="vector_entry_point")``); the env
id comes from this tree's task registry, the kernel runs on one thread in every mode.

The other checkout must have the same ``BatchCore`` / ``resolve`` API (``cubesat_env.envs``)
and its kernels compiled (``python -m cubesat_env.compile`` there), or its first round
compiles them (excluded from the timing: each process steps once before it times).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import add_json_option, emit, progress_printer  # noqa: E402  (bench/ helper)

HERE = Path(__file__).resolve().parents[1]

_CHILD = """
import json, sys, time
import numpy as np
import cubesat_env
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.spec import resolve
task, n, reps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
c = BatchCore(resolve(task), n, parallel=False)
c.reset_lanes(np.arange(n), list(range(n)))
a = np.zeros((n, c.act_dim))
c.step(a)
cpu, wall = [], []
for _ in range(5):
    t0, w0 = time.process_time(), time.perf_counter()
    for _ in range(reps):
        c.step(a)
    cpu.append((time.process_time() - t0) / reps / n * 1e6)
    wall.append((time.perf_counter() - w0) / reps / n * 1e6)
print(json.dumps({"pkg": cubesat_env.__file__, "cpu_us": min(cpu), "wall_us": min(wall)}))
"""

#: the same timing through a Gymnasium front end: argv = front, env id, lanes, reps
_CHILD_FRONT = """
import json, sys, time
import numpy as np
import gymnasium as gym
import cubesat_env
front, env_id, n, reps = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
if front == "single":
    env, n = gym.make(env_id), 1
else:
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
env.reset(seed=0)
a = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
def step():
    out = env.step(a)
    if front == "single" and (out[2] or out[3]):
        env.reset()
step()
cpu, wall = [], []
for _ in range(5):
    t0, w0 = time.process_time(), time.perf_counter()
    for _ in range(reps):
        step()
    cpu.append((time.process_time() - t0) / reps / n * 1e6)
    wall.append((time.perf_counter() - w0) / reps / n * 1e6)
print(json.dumps({"pkg": cubesat_env.__file__, "cpu_us": min(cpu), "wall_us": min(wall)}))
"""


def time_tree(tree: Path, task: str, lanes: int, reps: int, front: str = "core") -> dict:
    """One timing of tree's step in a fresh process (that tree on PYTHONPATH, one thread);
    front: "core" (BatchCore.step), "single" or "vector" (the Gymnasium front ends)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    env.update(PYTHONPATH=str(tree), NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")
    if front == "core":
        cmd = [sys.executable, "-c", _CHILD, task, str(lanes), str(reps)]
    else:
        from cubesat_env.tasks import ENV_ID
        cmd = [sys.executable, "-c", _CHILD_FRONT, front, ENV_ID[task], str(lanes), str(reps)]
    r = subprocess.run(cmd, cwd=tree,
                       capture_output=True, text=True, env=env, timeout=3600)
    if r.returncode != 0:
        raise SystemExit(f"{tree}: the timing failed:\n{r.stderr[-2000:]}")
    res = json.loads(r.stdout.strip().splitlines()[-1])
    if Path(res["pkg"]).resolve().parents[1] != tree.resolve():
        raise SystemExit(f"{tree}: imported cubesat_env from {res['pkg']}")
    return res


def measure(baseline: Path, tasks: list[str], lanes: int, reps: int, repeats: int,
            progress, front: str = "core") -> dict:
    out: dict = {"baseline": str(baseline), "this": str(HERE), "lanes": lanes, "reps": reps,
                 "repeats": repeats, "front": front, "load_before": os.getloadavg()[0], "tasks": {}}
    for task in tasks:
        rows = []
        for k in range(repeats):
            progress(f"{task}: round {k + 1}/{repeats}")
            base = time_tree(baseline, task, lanes, reps, front)
            this = time_tree(HERE, task, lanes, reps, front)
            rows.append({"base": base, "this": this, "load": os.getloadavg()[0]})
        med = statistics.median
        out["tasks"][task] = {
            "base_cpu_us": med(r["base"]["cpu_us"] for r in rows),
            "this_cpu_us": med(r["this"]["cpu_us"] for r in rows),
            "base_wall_us": med(r["base"]["wall_us"] for r in rows),
            "this_wall_us": med(r["this"]["wall_us"] for r in rows),
            "cpu_ratio": med(r["this"]["cpu_us"] / r["base"]["cpu_us"] for r in rows),
            "wall_ratio": med(r["this"]["wall_us"] / r["base"]["wall_us"] for r in rows),
            "cpu_ratios": [r["this"]["cpu_us"] / r["base"]["cpu_us"] for r in rows],
            "loads": [r["load"] for r in rows]}
    out["load_after"] = os.getloadavg()[0]
    return out


def report(res: dict) -> str:
    what = {"core": f"BatchCore.step, serial, {res['lanes']} lanes",
            "single": "gym.make single env, 1 lane, Python front end included",
            "vector": f"native vector env, {res['lanes']} lanes, one kernel thread"}
    lines = [f"step cost per lane and control period ({what[res.get('front', 'core')]}, "
             f"best of 5 x "
             f"{res['reps']} steps per process, median of {res['repeats']} alternating rounds; "
             f"load {res['load_before']:.1f} -> {res['load_after']:.1f})",
             f"  this:     {res['this']}", f"  baseline: {res['baseline']}",
             f"  {'task':<10s} {'base CPU us':>11s} {'this CPU us':>11s} {'CPU ratio':>9s} "
             f"{'base wall':>9s} {'this wall':>9s} {'wall ratio':>10s}  per-round CPU ratios"]
    for task, t in res["tasks"].items():
        rr = " ".join(f"{x:.3f}" for x in t["cpu_ratios"])
        lines.append(f"  {task:<10s} {t['base_cpu_us']:11.2f} {t['this_cpu_us']:11.2f} "
                     f"{t['cpu_ratio']:9.3f} {t['base_wall_us']:9.2f} {t['this_wall_us']:9.2f} "
                     f"{t['wall_ratio']:10.3f}  {rr}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", type=Path, required=True,
                    help="the other checkout (its root: cubesat_env/ inside)")
    ap.add_argument("--tasks", nargs="+", default=["detumble", "pointing"],
                    choices=["detumble", "pointing", "mission"])
    ap.add_argument("--lanes", type=int, default=256, help="lanes per step")
    ap.add_argument("--reps", type=int, default=100, help="steps per timing block")
    ap.add_argument("--repeats", type=int, default=5, help="alternating rounds")
    ap.add_argument("--front", choices=["core", "single", "vector"], default="core",
                    help="what is timed: the compiled core (default), the Gymnasium single env "
                         "(--lanes ignored) or the native vector env")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    add_json_option(ap)
    args = ap.parse_args(argv)
    if not (args.baseline / "cubesat_env" / "__init__.py").is_file():
        raise SystemExit(f"--baseline {args.baseline}: no cubesat_env package there")
    res = measure(args.baseline, args.tasks, args.lanes, args.reps, args.repeats,
                  progress_printer(not args.quiet), args.front)
    return emit(res, report, args.json)


if __name__ == "__main__":
    sys.exit(main())
