#!/usr/bin/env python
"""Training speed as time-to-solve: PPO configurations side by side on Detumble-v0.

Each run trains PPO (train.py's model and env construction: the SB3 adapter, RolloutStats,
VecMonitor, VecNormalize) and, every ``--eval-every`` env steps at a rollout's end (and at the
last rollout), pauses its clock and evaluates the deterministic policy on ``--eval-episodes``
seeded episodes starting at
``--eval-seed`` (default 0-31: the tuning seeds, disjoint from the benchmark's 1000-1099). The
run is solved at the first evaluation whose median detumble time (failed episodes counted as
infinitely slow) is at or below ``--target-orbits`` (default: the tuned B-dot's median on the
tuning seeds, from configs/baselines/tuned.yaml). Reported per run: env steps, training wall
time and the process's CPU time (all threads) to solve (evaluations excluded), end-to-end
env-steps/s, and the shares of the wall time spent in the env (``CubeSatSB3VecEnv.step_wait``)
and in PPO's gradient updates (``model.train``); the rest is SB3's rollout loop (policy
forward, VecNormalize, buffer).

Configurations run interleaved (seed 0 of each, then seed 1 of each, ...) in one process, so
they share the machine's load; the ratio of the wall-time medians is the figure.
Configurations: ``v1`` is the Detumble default before this benchmark (explicit settings);
``file`` is configs/hyperparams/ppo.yaml's entry as shipped (the same as v1 until the default
changes); ``--config NAME:k=v,k=v`` adds one
(train.py --hyperparams keys over the file's entry).

    python bench/bench_training.py                       # v1 against file, seeds 0 1 2
    python bench/bench_training.py --seeds 0 --config big:n_envs=256,n_steps=64 --json out.json
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # as train.py (before OpenMP loads)

import argparse  # noqa: E402
import copy  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cubesat_env import tasks  # noqa: E402

ENV_ID = tasks.ENV_ID["detumble"]
#: the Detumble entry of configs/hyperparams/ppo.yaml before this benchmark (commit 8fa5345)
V1 = {"n_envs": 128, "n_timesteps": 3000000, "n_steps": 256, "batch_size": 4096, "n_epochs": 5,
      "learning_rate": 3.0e-4, "gamma": 0.995, "gae_lambda": 0.98, "clip_range": 0.2,
      "ent_coef": 0.0, "vf_coef": 0.5, "max_grad_norm": 0.5,
      "policy_kwargs": "dict(net_arch=[64, 64], activation_fn=nn.ReLU, log_std_init=0.0)",
      "normalize": "dict(norm_obs=True, norm_reward=True)", "torch_threads": 1}


def tuned_median_orbits() -> float:
    """The tuned B-dot's median detumble time on the tuning seeds [orbits] (tuned.yaml)."""
    import yaml
    doc = yaml.safe_load((ROOT / "configs/baselines/tuned.yaml").read_text())["bdot"]
    p = doc["params"]
    for pt in doc["tuning"]["points"]:
        if pt["gain_scale"] == p["gain_scale"] and pt["saturation"] == p["saturation"]:
            return float(pt["detumble_orbits_median"])
    raise ValueError("configs/baselines/tuned.yaml: bdot.params is not among tuning.points")


def parse_config(text: str) -> tuple[str, dict]:
    """'NAME:k=v,k=v' -> (NAME, overrides) with train.py's --hyperparams parsing."""
    from agents.rl import parse_overrides
    name, _, rest = text.partition(":")
    if not name:
        raise SystemExit(f"--config {text!r}: NAME:key=value,... expected")
    pairs = [p for p in rest.split(",") if p] if rest else []
    return name, parse_overrides(pairs, f"--config {name}")


def median_inf(x) -> float:
    """Median with NaN (a failed episode) counted as +inf."""
    import numpy as np
    x = np.where(np.isnan(x), np.inf, np.asarray(x, dtype=float))
    return float(np.median(x))


def capped_eval_env(target: float, episodes: int, env_kwargs: dict):
    """The evaluation vector env: its episodes end (truncated, counted as failed) once past
    the target time plus the dwell, so the criterion "median <= target" is unchanged and an
    early policy that never detumbles does not cost 17,000 steps per evaluation."""
    from agents.benchmark import orbit_period_s
    from cubesat_env.envs import DetumbleVectorEnv

    spec = DetumbleVectorEnv(num_envs=1, **copy.deepcopy(env_kwargs)).core.spec
    cap_s = math.ceil(target * orbit_period_s(spec) + spec.params["success_dwell_s"]) + 10.0
    ekw = copy.deepcopy(env_kwargs)
    ekw.setdefault("overrides", {}).setdefault("task", {})["max_episode_s"] = cap_s
    return DetumbleVectorEnv(num_envs=episodes, **ekw)


def checkpoints_to_solve(run_dir: str, target: float, eval_seed: int,
                         eval_episodes: int) -> dict:
    """A finished train.py run (eval_freq 0): its checkpoints in step order, evaluated with the
    same criterion until one solves; the training wall time at that step from metrics.csv
    (linear between its rows; the first row's wall includes the process's start-up and any
    kernel compile, so the wall is counted from the first row, plus that row's steps at the
    rate of the next interval)."""
    import csv
    import re

    import numpy as np

    from agents.benchmark import run_episodes
    from agents.rl import load_agent

    run = Path(run_dir)
    rows = list(csv.DictReader(open(run / "metrics.csv", newline="")))
    steps = np.array([float(r["timesteps"]) for r in rows])
    wall = np.array([float(r["wall_s"]) for r in rows])
    rate = (steps[1] - steps[0]) / (wall[1] - wall[0])
    wall = wall - wall[0] + steps[0] / rate  # start-up and compile out
    ck = sorted((int(m.group(1)), p) for p in (run / "checkpoints").glob("ckpt_*.zip")
                if (m := re.match(r"ckpt_(\d+)\.zip$", p.name)))
    evals, solved = [], None
    env = capped_eval_env(target, eval_episodes, {})
    for n, path in ck:
        res = run_episodes(ENV_ID, load_agent(path), eval_episodes, eval_seed, venv=env)
        med = median_inf(res["detumble_orbits"])
        w = float(np.interp(n, steps, wall))
        evals.append({"steps": n, "wall_s": w, "median_orbits": med,
                      "success_rate": float(np.mean(res["success"]))})
        print(f"  [{run.name}] {n:>9} steps {w:7.1f} s: median {med:.3f} orbits", flush=True)
        if med <= target:
            solved = evals[-1]
            break
    return {"run": run.name, "solved": solved is not None,
            "steps_to_solve": solved["steps"] if solved else math.nan,
            "wall_to_solve_s": solved["wall_s"] if solved else math.nan,
            "steps_per_s": float((steps[-1] - steps[0]) / (wall[-1] - wall[0])),
            "evals": evals}


def train_to_solve(overrides: dict, seed: int, target: float, eval_every: int,
                   eval_seed: int, eval_episodes: int, max_steps: int,
                   label: str) -> dict:
    """One training run until solved or max_steps; returns its figures (see module doc)."""
    import numpy as np
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from agents.benchmark import run_episodes
    from agents.rl import RLAgent, resolve_hyperparams, sb3_kwargs
    from agents.train import _make_env
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    hp, _ = resolve_hyperparams("ppo", ENV_ID, dict(overrides))
    torch.set_num_threads(int(hp.get("torch_threads", 1)))
    venv = _make_env(ENV_ID, int(hp["n_envs"]), seed, dict(hp.get("env_kwargs", {})),
                     hp.get("normalize", {}), hp.get("gamma", 0.99))
    model = PPO(env=venv, seed=seed, device="cpu", verbose=0, **sb3_kwargs("ppo", hp))
    inner = venv
    while not isinstance(inner, CubeSatSB3VecEnv):
        inner = inner.venv
    clock = {"env": 0.0, "train": 0.0}

    def timed(fn, key):
        def wrapper(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                clock[key] += time.perf_counter() - t
        return wrapper

    inner.step_wait = timed(inner.step_wait, "env")
    model.train = timed(model.train, "train")
    eval_env = capped_eval_env(target, eval_episodes, hp.get("env_kwargs", {}))
    evals: list[dict] = []

    class Solve(BaseCallback):
        def _on_training_start(self) -> None:
            self.t0, self.c0 = time.perf_counter(), time.process_time()
            self.paused = self.cpu_paused = 0.0
            self.next_eval = eval_every
            self.solved = False

        def wall(self) -> float:
            return time.perf_counter() - self.t0 - self.paused

        def cpu(self) -> float:
            """The process's CPU seconds (all threads: torch's and the env's) outside the
            evaluations."""
            return time.process_time() - self.c0 - self.cpu_paused

        def _on_step(self) -> bool:
            return not self.solved

        def _on_rollout_end(self) -> None:
            n = self.model.num_timesteps
            if n < self.next_eval and n < max_steps:  # and always at the last rollout
                return
            self.next_eval = (n // eval_every + 1) * eval_every
            t, c = time.perf_counter(), time.process_time()
            wall, cpu = t - self.t0 - self.paused, c - self.c0 - self.cpu_paused
            vn = self.model.get_env()
            agent = RLAgent(self.model, ENV_ID, "ppo", label, vn.obs_rms if vn.norm_obs
                            else None, vn.clip_obs, vn.epsilon, {})
            res = run_episodes(ENV_ID, agent, eval_episodes, eval_seed, venv=eval_env)
            med = median_inf(res["detumble_orbits"])
            evals.append({"steps": n, "wall_s": wall, "cpu_s": cpu, "median_orbits": med,
                          "success_rate": float(np.mean(res["success"])),
                          "env_s": clock["env"], "train_s": clock["train"]})
            self.solved = med <= target
            self.paused += time.perf_counter() - t
            self.cpu_paused += time.process_time() - c
            print(f"  [{label} seed {seed}] {n:>9} steps {wall:7.1f} s ({cpu:.0f} s CPU): median "
                  f"{med:.3f} orbits (target {target:.3f}), success "
                  f"{evals[-1]['success_rate']:.0%}", flush=True)

    cb = Solve()
    model.learn(max_steps, callback=cb)
    last = evals[-1] if evals else {"steps": model.num_timesteps, "wall_s": cb.wall(),
                                    "cpu_s": cb.cpu(), "env_s": clock["env"],
                                    "train_s": clock["train"]}
    return {"config": label, "seed": seed, "solved": bool(cb.solved),
            "steps_to_solve": last["steps"] if cb.solved else math.nan,
            "wall_to_solve_s": last["wall_s"] if cb.solved else math.nan,
            "cpu_to_solve_s": last["cpu_s"] if cb.solved else math.nan,
            "steps": last["steps"], "wall_s": last["wall_s"], "cpu_s": last["cpu_s"],
            "steps_per_s": last["steps"] / last["wall_s"],
            "env_share": last["env_s"] / last["wall_s"],
            "train_share": last["train_s"] / last["wall_s"],
            "evals": evals, "hyperparams": {k: v for k, v in hp.items() if k != "env_kwargs"}}


def loadavg() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:
        return math.nan


def summary(rows: list[dict], names: list[str]) -> str:
    """Markdown table: per configuration, medians (min-max) over seeds."""
    def fmt(xs, f):
        xs = [x for x in xs if not math.isnan(x)]
        if not xs:
            return "-"
        return f"{f.format(statistics.median(xs))} ({f.format(min(xs))}-{f.format(max(xs))})"

    names = list(dict.fromkeys(names))  # a name repeated in --configs: one row
    out = ["| config | solved | steps to solve | wall to solve [s] | CPU to solve [s] "
           "| env-steps/s | env share | update share |", "|---|---|---|---|---|---|---|---|"]
    walls = {}
    for name in names:
        r = [x for x in rows if x["config"] == name]
        walls[name] = [x["wall_to_solve_s"] for x in r]
        out.append(f"| {name} | {sum(x['solved'] for x in r)}/{len(r)} | "
                   f"{fmt([x['steps_to_solve'] for x in r], '{:.3g}')} | "
                   f"{fmt(walls[name], '{:.0f}')} | "
                   f"{fmt([x.get('cpu_to_solve_s', math.nan) for x in r], '{:.0f}')} | "
                   f"{fmt([x['steps_per_s'] for x in r], '{:.0f}')} | "
                   f"{fmt([x['env_share'] for x in r], '{:.1%}')} | "
                   f"{fmt([x['train_share'] for x in r], '{:.1%}')} |")
    base = "v1" if "v1" in names else names[0]
    for name in [n for n in names if n != base]:
        a = [w for w in walls[base] if not math.isnan(w)]
        b = [w for w in walls[name] if not math.isnan(w)]
        if a and b:
            out.append(f"\nwall-time-to-solve ratio {base} / {name} (medians): "
                       f"{statistics.median(a) / statistics.median(b):.2f}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--configs", nargs="+", default=["v1", "file"], metavar="NAME",
                    help="v1, file, or names given with --config (default: v1 file)")
    ap.add_argument("--config", action="append", default=[], metavar="NAME:k=v,...",
                    help="an extra configuration: --hyperparams keys over the file's entry")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--target-orbits", type=float, default=None,
                    help="solved at median detumble time <= this (default: tuned B-dot's "
                         "median on the tuning seeds)")
    ap.add_argument("--eval-every", type=int, default=65536, metavar="STEPS")
    ap.add_argument("--eval-seed", type=int, default=0)
    ap.add_argument("--eval-episodes", type=int, default=32)
    ap.add_argument("--max-steps", type=float, default=4e6)
    ap.add_argument("--json", default=None, metavar="PATH", help="write every figure here")
    ap.add_argument("--checkpoints", nargs="+", default=None, metavar="RUN_DIR",
                    help="instead of training: evaluate finished train.py runs' checkpoints "
                         "with the same criterion (steps and wall time to solve)")
    args = ap.parse_args(argv)
    if args.checkpoints:
        target = (args.target_orbits if args.target_orbits is not None
                  else tuned_median_orbits())
        out = [checkpoints_to_solve(r, target, args.eval_seed, args.eval_episodes)
               for r in args.checkpoints]
        for r in out:
            print(f"{r['run']}: " + (f"solved at {r['steps_to_solve']} steps, "
                                     f"{r['wall_to_solve_s']:.0f} s" if r["solved"] else
                                     "not solved by its last checkpoint")
                  + f"; {r['steps_per_s']:.0f} env-steps/s (load {loadavg():.1f})")
        if args.json:
            Path(args.json).write_text(json.dumps({"target_orbits": target, "runs": out},
                                                  indent=1, default=float) + "\n")
        return
    extra = dict(parse_config(c) for c in args.config)
    known = {"v1": V1, "file": {}, **extra}
    for n in args.configs:
        if n not in known:
            raise SystemExit(f"--configs: unknown {n!r}; known: {sorted(known)}")
    target = args.target_orbits if args.target_orbits is not None else tuned_median_orbits()
    print(f"{ENV_ID}: time to a median detumble time <= {target:.4f} orbits on seeds "
          f"{args.eval_seed}-{args.eval_seed + args.eval_episodes - 1}; configs "
          f"{args.configs}, seeds {args.seeds}; load average {loadavg():.1f} on "
          f"{os.cpu_count()} cores", flush=True)
    rows = []
    for seed in args.seeds:
        for name in args.configs:
            la = loadavg()
            r = train_to_solve(known[name], seed, target, args.eval_every, args.eval_seed,
                               args.eval_episodes, int(args.max_steps), name)
            r["load_start"], r["load_end"] = la, loadavg()
            rows.append(r)
            if args.json:  # after every run: an interrupted benchmark keeps what it measured
                Path(args.json).write_text(json.dumps({"target_orbits": target, "runs": rows},
                                                      indent=1, default=float) + "\n")
            print(f"{name} seed {seed}: " + (
                f"solved at {r['steps_to_solve']} steps, {r['wall_to_solve_s']:.0f} s "
                f"({r['cpu_to_solve_s']:.0f} s CPU)" if r["solved"] else
                f"not solved in {r['steps']} steps, {r['wall_s']:.0f} s ({r['cpu_s']:.0f} s CPU)")
                + f"; {r['steps_per_s']:.0f} env-steps/s, env {r['env_share']:.1%}, updates "
                f"{r['train_share']:.1%}; load {la:.1f} -> {r['load_end']:.1f}", flush=True)
    print(summary(rows, args.configs))


if __name__ == "__main__":
    main()
