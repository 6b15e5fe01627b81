#!/usr/bin/env python
"""The native vector env's step with its full info (the single env's keys, batched with
masks) against the 5-key info it returned before, side by side in one process, and the cost
of building each info alone (the robust figure on a loaded machine: the step rates of both
runs carry the machine's noise).

    python bench/bench_vector_info.py [--lanes N ...] [--seconds S] [--ids ID ...]
"""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

import numpy as np

from cubesat_env.envs import kernels as K
from cubesat_env.tasks import TASKS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import seconds_per_call  # noqa: E402  (bench/ helper)
from bench_throughput import calls_per_s  # noqa: E402

IDS = {TASKS[t].env_id: TASKS[t].front_end(vector=True)
       for t in ("detumble", "pointing", "mission")}


def five_key_infos(self) -> dict:
    """The vector env's info before (t_s, rate_deg_s, success, power_w, att_err_deg)."""
    inf = self.core.inf
    ones = np.ones(self.num_envs, dtype=np.bool_)
    info = {"t_s": inf[:, K.I_T].copy(), "_t_s": ones,
            "rate_deg_s": inf[:, K.I_RATE].copy(), "_rate_deg_s": ones,
            "success": inf[:, K.I_SUCCESS] > 0.5, "_success": ones,
            "power_w": inf[:, K.I_POWER].copy(), "_power_w": ones}
    if self.core.is_pointing:
        info["att_err_deg"], info["_att_err_deg"] = inf[:, K.I_ATT_ERR].copy(), ones
    return info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--lanes", type=int, nargs="+", default=[1024])
    ap.add_argument("--seconds", type=float, default=1.0, help="timing budget per figure [s]")
    ap.add_argument("--ids", nargs="+", default=[TASKS["pointing"].env_id], choices=list(IDS),
                    metavar="ID")
    args = ap.parse_args(argv)
    for env_id in args.ids:
        for n in args.lanes:
            print(f"[info] {env_id} N = {n} ...", file=sys.stderr, flush=True)
            env = IDS[env_id](num_envs=n)
            env.reset(seed=0)
            step = partial(env.step, np.zeros((n, env.single_action_space.shape[0]), np.float32))
            full = n * calls_per_s(step, args.seconds)
            env._infos = five_key_infos.__get__(env)
            five = n * calls_per_s(step, args.seconds)
            del env._infos
            full2 = n * calls_per_s(step, args.seconds)
            full = max(full, full2)  # before and after the 5-key run: the least disturbed
            t_full = seconds_per_call(env._infos, args.seconds)
            t_five = seconds_per_call(five_key_infos.__get__(env), args.seconds)
            t_step = n / full
            print(f"{env_id} N = {n}: {full:,.0f} env-steps/s with the full info "
                  f"({len([k for k in env._infos() if not k.startswith('_')])} keys), "
                  f"{five:,.0f} with the 5-key info: ratio {full / five:.3f}; building the "
                  f"info alone: {t_full * 1e6:.0f} us (full) vs {t_five * 1e6:.0f} us (5 keys), "
                  f"{(t_full - t_five) / t_step:.1%} of this run's step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
