#!/usr/bin/env python
"""Peak resident memory of the native vector envs at N = 1 and N = 8192 lanes.

Each figure comes from a fresh subprocess (``resource.getrusage(RUSAGE_SELF).ru_maxrss``, the
peak RSS of that process): the bare interpreter; the interpreter after ``import numpy, numba,
gymnasium, cubesat_env``; and, per env id and N, after building the vector env, resetting it and
stepping it 20 control periods (the compiled kernels load from the numba cache; warm-up
subprocesses at 2 and 64 lanes fill the cache for the serial and the threaded kernels first, so
compilation memory is not counted). The increments over
the bare interpreter and over the imports are reported too.

    python bench/bench_memory.py [--lanes 1 8192] [--ids TASK ...] [--json PATH]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import add_json_option, emit, progress_printer  # noqa: E402  (bench/ helper)

IDS = ("detumble", "pointing")  # task names (cubesat_env.tasks), resolved in the child
HERE = os.path.dirname(os.path.abspath(__file__))

_PEAK = ("import resource, sys; r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss; "
         "print('PEAK_KIB', r if sys.platform != 'darwin' else r // 1024)")
_IMPORTS = "import numpy, numba, gymnasium, cubesat_env; import cubesat_env.envs\n"
_ENV = """
import numpy as np
from cubesat_env.tasks import TASKS
cls = TASKS[{task!r}].front_end(vector=True)
venv = cls(num_envs={n})
venv.reset(seed=0)
a = np.zeros((venv.num_envs, venv.single_action_space.shape[0]), np.float32)
for _ in range(20):
    venv.step(a)
"""


def peak_kib(code: str) -> int:
    """Peak RSS [KiB] of a fresh interpreter running code.

    Linux keeps ru_maxrss across execve, so a child reports at least its parent's resident size
    at the fork: this process therefore imports nothing heavy (no numpy, no cubesat_env)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [os.path.dirname(HERE),
                                                      env.get("PYTHONPATH")]))
    out = subprocess.run([sys.executable, "-c", code + "\n" + _PEAK], capture_output=True,
                         text=True, env=env)
    if out.returncode != 0:
        raise RuntimeError(f"memory subprocess failed:\n{out.stderr[-2000:]}")
    line = [s for s in out.stdout.splitlines() if s.startswith("PEAK_KIB")][-1]
    return int(line.split()[1])


def run(lanes=(1, 8192), ids=IDS, progress: bool = True) -> dict:
    """Peak RSS [MiB] per case, with increments over the bare interpreter and the imports."""
    say = progress_printer(progress)
    say("[memory] warm-up (fills the numba cache) ...")
    for task in ids:  # the serial and the threaded (N >= PARALLEL_MIN_LANES) kernels
        peak_kib(_IMPORTS + _ENV.format(task=task, n=2))
        peak_kib(_IMPORTS + "from cubesat_env.envs.core import PARALLEL_MIN_LANES as N\n"
                 + _ENV.format(task=task, n="N"))
    bare = peak_kib("pass") / 1024
    imports = peak_kib(_IMPORTS) / 1024
    res = {"bare_mib": bare, "imports_mib": imports, "cases": {}}
    for task in ids:
        for n in lanes:
            say(f"[memory] {task} N = {n} ...")
            p = peak_kib(_IMPORTS + _ENV.format(task=task, n=int(n))) / 1024
            res["cases"][f"{task} N={n}"] = {"task": task, "n": int(n), "peak_mib": p,
                                               "over_bare_mib": p - bare,
                                               "over_imports_mib": p - imports}
    return res


def report(res: dict) -> str:
    out = [f"peak RSS: bare interpreter {res['bare_mib']:.1f} MiB; after imports "
           f"{res['imports_mib']:.1f} MiB (+{res['imports_mib'] - res['bare_mib']:.1f})",
           f"  {'case':<28} {'peak [MiB]':>10} {'over bare':>10} {'over imports':>13} "
           f"{'per lane [KiB]':>15}"]
    base = {}
    for name, c in res["cases"].items():
        base.setdefault(c["task"], c)
        b = base[c["task"]]
        per_lane = ((c["peak_mib"] - b["peak_mib"]) * 1024 / (c["n"] - b["n"])
                    if c["n"] > b["n"] else float("nan"))
        out.append(f"  {name:<28} {c['peak_mib']:>10.1f} {c['over_bare_mib']:>10.1f} "
                   f"{c['over_imports_mib']:>13.1f} {per_lane:>15.2f}")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--lanes", type=int, nargs="+", default=[1, 8192], help="lane counts")
    ap.add_argument("--ids", nargs="+", default=list(IDS), choices=IDS,
                    help="task names (cubesat_env.tasks)")
    add_json_option(ap)
    args = ap.parse_args(argv)
    if any(n < 1 for n in args.lanes):
        ap.error("--lanes must be >= 1")
    res = run(sorted(args.lanes), args.ids)
    return emit(res, report, args.json)


if __name__ == "__main__":
    sys.exit(main())
