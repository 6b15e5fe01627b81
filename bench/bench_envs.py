#!/usr/bin/env python
"""Environment throughput, side by side in one process.

* single ``gym.make`` env steps/s for each id, as a ratio to Gymnasium's CartPole-v1;
* native vector env env-steps/s at num_envs = 1024 (and 64), and its per-lane cost as a ratio
  to the same compiled step called directly (``BatchCore.step``, no Gymnasium layer);
* simulated seconds per wall second.

    python bench/bench_envs.py [--seconds 1.0] [--num-envs 1024]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import cubesat_env  # noqa: F401
from cubesat_env.tasks import TASKS

IDS = {TASKS[t].env_id: TASKS[t].front_end(vector=True) for t in ("detumble", "pointing")}


def steps_per_s(step, reset, seconds: float) -> float:
    reset()
    step()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            if step():
                reset()
        n += 100
    return n / (time.perf_counter() - t0)


def single_rate(env_id: str, seconds: float) -> float:
    env = gym.make(env_id)
    a = env.action_space.sample() * 0 if env_id != "CartPole-v1" else 0

    def step():
        _, _, te, tr, _ = env.step(a)
        return te or tr

    return steps_per_s(step, lambda: env.reset(seed=0), seconds)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=1.0, help="timing budget per figure")
    ap.add_argument("--num-envs", type=int, default=1024, help="lanes of the vector env")
    args = ap.parse_args()
    cart = single_rate("CartPole-v1", args.seconds)
    print(f"CartPole-v1 (gym.make): {cart:,.0f} steps/s")
    for env_id, vec_cls in IDS.items():
        r = single_rate(env_id, args.seconds)
        period = gym.make(env_id).unwrapped.task_spec.control_period_s
        print(f"{env_id} single (gym.make): {r:,.0f} steps/s = {r / cart:.2f}x CartPole, "
              f"{r * period:,.0f} simulated s per wall s")
        for n in (64, args.num_envs):
            venv = vec_cls(num_envs=n)
            venv.reset(seed=0)
            a = np.zeros((n, venv.single_action_space.shape[0]))
            r_vec = steps_per_s(lambda venv=venv, a=a: bool(venv.step(a)[0] is None),
                                lambda: None, args.seconds / 2) * n / 100 * 100
            core = venv.core
            r_core = steps_per_s(lambda core=core, a=a: bool(core.step(a)), lambda: None,
                                 args.seconds / 2) * n
            print(f"  vector env N={n}: {r_vec:,.0f} env-steps/s; compiled step alone "
                  f"{r_core:,.0f}/s; per-lane cost ratio env/core {r_core / r_vec:.2f}x")


if __name__ == "__main__":
    main()
