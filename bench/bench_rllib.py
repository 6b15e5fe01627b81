"""RLlib PPO vs train.py's SB3 PPO on Detumble-v0: env steps per second of wall and per CPU
second, side by side in one run (same hyperparameters: configs/hyperparams/ppo.yaml, 128
lanes, rollouts of 128 x 256 steps, 5 epochs of minibatch 4096). Needs the ``train`` and
``ray`` extras.

    python bench/bench_rllib.py --iterations 3

Both sample and learn in this one process (RLlib with ``num_env_runners=0``: the driver's own
env runner steps the native vector env; SB3 on the SB3 adapter), so CPU time per env step
compares the two stacks' costs without the scheduler's share of a busy machine. An RLlib run
with remote env runners spreads the same work over processes (``agents.rllib``).
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cubesat_env.tasks import TASKS  # noqa: E402

ENV = TASKS["detumble"].env_id


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def bench_sb3(hp: dict, steps: int) -> tuple[float, float]:
    from stable_baselines3 import PPO

    from agents.rl import sb3_kwargs
    from agents.train import _make_env
    venv = _make_env(ENV, int(hp["n_envs"]), 0, {}, hp.get("normalize", {}), hp["gamma"])
    model = PPO(env=venv, seed=0, device="cpu", verbose=0, **sb3_kwargs("ppo", hp))
    model.learn(int(hp["n_envs"]) * int(hp["n_steps"]))  # warm-up: one rollout + update
    return _timed(lambda: model.learn(steps, reset_num_timesteps=False))


def bench_rllib(hp: dict, iterations: int, vectorize: str) -> tuple[float, float, int]:
    from agents._ray import init_ray
    from agents.rllib import ppo_config
    init_ray(num_cpus=1)
    cfg = ppo_config(ENV, hp, env_runners=0, envs_per_runner=int(hp["n_envs"]),
                     vectorize=vectorize)
    algo = cfg.build_algo()
    algo.train()  # warm-up
    out = {}

    def run():
        for _ in range(iterations):
            out["res"] = algo.train()
    w, c = _timed(run)
    steps = int(out["res"]["env_runners"]["num_env_steps_sampled_lifetime"])
    algo.stop()
    return w, c, steps


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--iterations", type=int, default=3, help="PPO iterations of 32768 steps")
    ap.add_argument("--obs-filter", action="store_true",
                    help="RLlib's MeanStdFilter on (normalize's norm_obs); default off")
    args = ap.parse_args(argv)
    import torch

    from agents.rl import resolve_hyperparams
    torch.set_num_threads(1)
    hp, _ = resolve_hyperparams("ppo", ENV)
    batch = int(hp["n_envs"]) * int(hp["n_steps"])
    rl_hp = dict(hp, normalize={"norm_obs": args.obs_filter, "norm_reward": False})
    rows = []
    w, c = bench_sb3(hp, args.iterations * batch)
    rows.append(("train.py (SB3 PPO, VecNormalize)", args.iterations * batch, w, c))
    w, c, total = bench_rllib(rl_hp, args.iterations, "vector_entry_point")
    rows.append((f"RLlib PPO, native vector env{' + MeanStdFilter' if args.obs_filter else ''}",
                 total - batch, w, c))
    print(f"{ENV}, {hp['n_envs']} lanes, {args.iterations} iterations of {batch} env steps, "
          f"one process, torch 1 thread; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} CPUs")
    print(f"{'':52s} {'steps':>8s} {'wall s':>8s} {'cpu s':>8s} {'steps/s':>9s} "
          f"{'steps/cpu-s':>12s} {'cpu ratio':>9s}")
    ref = rows[0][3] / rows[0][1]
    for name, n, w, c in rows:
        print(f"{name:52s} {n:8d} {w:8.1f} {c:8.1f} {n / w:9.0f} {n / c:12.0f} "
              f"{(c / n) / ref:9.2f}")


if __name__ == "__main__":
    main()
