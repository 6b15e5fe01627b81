"""Train RLlib PPO (new API stack) on a CubeSat task: each env runner steps the native vector
env (all its lanes in one compiled call). Needs the ``ray`` extra.

    python -m agents.rllib --env detumble                  # 2 runners x 64 lanes
    python -m agents.rllib --total-steps 200000 --eval-episodes 16 --name smoke
    python -m agents.rllib --vectorize sync --envs-per-runner 8      # RLlib's own vectorisation

The PPO settings come from the same hyperparameter file as train.py (configs/hyperparams/
ppo.yaml, env entry over default, then --hyperparams key=value), mapped to RLlib:
lr <- learning_rate (lin_<x>: linear to 0), train batch <- n_envs x n_steps, minibatch <-
batch_size, num_epochs <- n_epochs, gamma, lambda_ <- gae_lambda, clip_param <- clip_range,
vf_loss_coeff <- vf_coef, entropy_coeff <- ent_coef, grad_clip (global norm) <- max_grad_norm,
no KL penalty and no value clipping (as SB3), an MLP of policy_kwargs.net_arch /
activation_fn with separate policy and value networks and a state-independent log std
(log_std_init), observations mean/std-filtered (RLlib's MeanStdFilter, clip 10) when
normalize's norm_obs. n_envs lanes are split over the env runners. RLlib has no return
normalisation: rewards are used as they are (norm_reward is ignored; PPO standardises the
advantages either way).

Every --eval-freq env steps (and at the end) the deterministic policy (the action
distribution's mean, clipped to [-1, 1], on filtered observations) and the task's classical
baseline are evaluated on the same seeded episodes as train.py (agents.evaluate.evaluate,
episode k: seed eval_seed + k). Run folder runs/<task>_rllib_ppo_<name>/: config.yaml,
metrics.csv (train.py's columns plus env_steps_per_s), checkpoint/ (Algorithm.save_to_path;
reload with Algorithm.from_checkpoint). Ray starts embedded on this machine unless --address.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

# cubesat_env first: it sets OMP_WAIT_POLICY=PASSIVE before torch or numba load OpenMP
import cubesat_env  # noqa: F401
from agents._cli import run_cli
from agents._ray import start_ray
from agents.rl import ConfigError, parse_overrides, resolve_hyperparams
from agents.train import EVAL_KEYS, TASK_SHORT
from cubesat_env.tasks import ENV_IDS, env_id_arg


def ppo_config(env_id: str, hp: dict, *, env_runners: int = 2, envs_per_runner: int | None = None,
               vectorize: str = "vector_entry_point", seed: int = 0,
               env_kwargs: dict | None = None):
    """An RLlib ``PPOConfig`` equivalent to train.py's PPO for resolved hyperparameters hp
    (see the module docstring for the mapping). envs_per_runner default: n_envs / runners."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    from cubesat_env.envs.rllib import register

    n_envs, n_steps = int(hp["n_envs"]), int(hp.get("n_steps", 2048))
    runners = max(int(env_runners), 0)
    per_runner = int(envs_per_runner or max(n_envs // max(runners, 1), 1))
    batch = n_envs * n_steps
    lr = hp.get("learning_rate", 3e-4)
    if isinstance(lr, str):  # "lin_<x>": linear from x to 0 over n_timesteps
        x = float(lr.split("_", 1)[1])
        lr = [[0, x], [int(hp["n_timesteps"]), 0.0]]
    clip = hp.get("clip_range", 0.2)
    if isinstance(clip, str):
        raise ConfigError("<rllib>: clip_range: a schedule is not supported by RLlib's PPO; "
                          "use a constant")
    pk = hp.get("policy_kwargs", {}) or {}
    arch = pk.get("net_arch", [64, 64])
    if isinstance(arch, dict):
        if list(arch.get("pi", [])) != list(arch.get("vf", arch.get("pi", []))):
            raise ConfigError("<rllib>: policy_kwargs.net_arch: separate pi/vf sizes are not "
                              "supported here; give one list")
        arch = arch["pi"]
    act = pk.get("activation_fn", pk.get("activation", "tanh"))  # agents.rl's resolved name
    if act not in ("tanh", "relu", "elu", "silu", "swish", "linear"):
        raise ConfigError(f"<rllib>: policy_kwargs.activation_fn: {act!r} has no RLlib "
                          "equivalent (tanh, relu, elu, silu)")
    norm = hp.get("normalize", {})  # agents.rl resolves it to VecNormalize's kwargs
    norm_obs = (bool(norm.get("norm_obs", norm.get("obs"))) if isinstance(norm, dict)
                else bool(norm))
    clip_obs = float(norm.get("clip_obs", 10.0)) if isinstance(norm, dict) else 10.0

    name = register()
    env_config = {"env_id": env_id, **(env_kwargs or {})}
    def _filter(env=None, spaces=None, device=None):
        from ray.rllib.connectors.env_to_module import MeanStdFilter
        return MeanStdFilter(clip_by_value=clip_obs)

    cfg = (PPOConfig()
           .environment(name, env_config=env_config)
           .env_runners(num_env_runners=runners, num_envs_per_env_runner=per_runner,
                        gym_env_vectorize_mode=vectorize, num_cpus_per_env_runner=1,
                        rollout_fragment_length="auto",
                        # RLlib's 60-s default returns an empty iteration on a busy machine
                        sample_timeout_s=600.0,
                        **({"env_to_module_connector": _filter} if norm_obs else {}))
           .training(lr=lr, gamma=float(hp.get("gamma", 0.99)),
                     lambda_=float(hp.get("gae_lambda", 0.95)), clip_param=float(clip),
                     num_epochs=int(hp.get("n_epochs", 10)),
                     train_batch_size_per_learner=batch,
                     minibatch_size=int(hp.get("batch_size", 64)),
                     vf_loss_coeff=float(hp.get("vf_coef", 0.5)),
                     entropy_coeff=float(hp.get("ent_coef", 0.0)),
                     grad_clip=float(hp.get("max_grad_norm", 0.5)),
                     grad_clip_by="global_norm", use_kl_loss=False, kl_coeff=0.0,
                     vf_clip_param=math.inf)
           .rl_module(model_config=DefaultModelConfig(
               fcnet_hiddens=list(arch), fcnet_activation=act, vf_share_layers=False,
               free_log_std=True, log_std_clip_param=20.0))
           .debugging(seed=int(seed))
           .reporting(metrics_num_episodes_for_smoothing=100))
    return cfg


class RLlibAgent:
    """A trained RLlib PPO policy acting on raw observations with the SB3 ``predict``
    interface (for agents.evaluate / agents.benchmark)."""

    def __init__(self, module, obs_filter=None, name: str = "rllib_ppo"):
        self.module, self.obs_filter, self.name = module, obs_filter, name

    @classmethod
    def from_algorithm(cls, algo, name: str = "rllib_ppo") -> RLlibAgent:
        """The algorithm's current module and (merged) observation filter statistics."""
        import copy

        from ray.rllib.connectors.env_to_module import MeanStdFilter
        module = algo.get_module()
        filt = None
        runner = algo.env_runner_group.local_env_runner if algo.env_runner_group else None
        if runner is not None:
            for c in runner._env_to_module.connectors:
                if isinstance(c, MeanStdFilter):
                    c.get_state()  # initialises the filters if no data went through yet
                    filt = copy.deepcopy(c._filters[None])
        return cls(module, filt, name)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        """obs (obs_dim,) or (N, obs_dim) -> (float32 actions in [-1, 1], state); the mean
        action (deterministic) or a sample."""
        import torch
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        x = obs[None] if single else obs
        if self.obs_filter is not None:
            x = self.obs_filter(x, update=False)
        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.as_tensor(x, dtype=torch.float32)})
        dist_in = out["action_dist_inputs"].numpy()
        d = dist_in.shape[-1] // 2
        a = dist_in[:, :d]
        if not deterministic:
            a = a + np.exp(dist_in[:, d:]) * np.random.default_rng().standard_normal(a.shape)
        a = np.clip(a, -1.0, 1.0).astype(np.float32)
        return (a[0] if single else a), state


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m agents.rllib", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default=ENV_IDS[0], type=env_id_arg, choices=sorted(TASK_SHORT),
                    help="env id or task name (default %(default)s)")
    ap.add_argument("--seed", type=int, default=0, help="RLlib seed (default %(default)s)")
    ap.add_argument("--env-runners", type=int, default=2,
                    help="remote env runners (default %(default)s; 0: sample in the driver)")
    ap.add_argument("--envs-per-runner", type=int, default=None,
                    help="lanes per runner (default n_envs / runners)")
    ap.add_argument("--vectorize", default="vector_entry_point",
                    choices=["vector_entry_point", "sync"],
                    help="vector_entry_point: the native vector env per runner (default); "
                    "sync: RLlib vectorises single envs")
    ap.add_argument("--total-steps", type=int, default=None, help="env steps (n_timesteps)")
    ap.add_argument("--hyperparams", nargs="*", default=[], metavar="KEY=VALUE",
                    help="overrides of configs/hyperparams/ppo.yaml (as train.py)")
    ap.add_argument("--eval-freq", type=int, default=None, metavar="STEPS",
                    help="evaluate every STEPS env steps (default eval_freq_steps; 0: at the "
                    "end only)")
    ap.add_argument("--eval-episodes", type=int, default=None, metavar="K")
    ap.add_argument("--out", default="runs", help="parent of the run folder")
    ap.add_argument("--name", default=None, help="run folder suffix (default a timestamp)")
    ap.add_argument("--address", default=None,
                    help="join this Ray cluster (default: embedded local Ray)")
    ap.add_argument("--num-cpus", type=int, default=None,
                    help="CPUs of the embedded Ray (default: all)")
    return ap


def _row_writer(path: Path, columns: list[str]):
    def write(row: dict) -> None:
        new = not path.exists()
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns, restval="")
            if new:
                w.writeheader()
            w.writerow(row)
    return write


def main(argv: list[str] | None = None) -> Path:
    """Train; returns the run folder."""
    args = build_parser().parse_args(argv)
    overrides = parse_overrides(args.hyperparams)
    if args.total_steps is not None:
        overrides["n_timesteps"] = args.total_steps
    for flag, key in ((args.eval_freq, "eval_freq_steps"), (args.eval_episodes, "eval_episodes")):
        if flag is not None:
            overrides[key] = flag
    hp, sources = resolve_hyperparams("ppo", args.env, overrides)
    env_kwargs = hp.get("env_kwargs", {}) or {}
    task = TASK_SHORT[args.env]
    stamp = args.name or _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(args.out).resolve() / f"{task}_rllib_ppo_{stamp}"
    if run_dir.exists() and any(run_dir.iterdir()):
        raise SystemExit(f"{run_dir} exists and is not empty (use --name)")
    run_dir.mkdir(parents=True, exist_ok=True)

    import torch
    torch.set_num_threads(int(hp.get("torch_threads", 1)))
    cfg = ppo_config(args.env, hp, env_runners=args.env_runners,
                     envs_per_runner=args.envs_per_runner, vectorize=args.vectorize,
                     seed=args.seed, env_kwargs=env_kwargs)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(
        {"env_id": args.env, "algo": "rllib_ppo", "seed": args.seed, "hyperparams": hp,
         "hyperparams_sources": sources, "env_runners": args.env_runners,
         "envs_per_runner": cfg.num_envs_per_env_runner, "vectorize": args.vectorize,
         "rllib": {"train_batch_size_per_learner": cfg.train_batch_size_per_learner,
                   "minibatch_size": cfg.minibatch_size, "num_epochs": cfg.num_epochs,
                   "rollout_fragment_length": cfg.get_rollout_fragment_length()}},
        sort_keys=False))
    start_ray(args.env, env_kwargs, args.address, args.num_cpus)
    algo = cfg.build_algo()

    from agents.evaluate import evaluate
    total = int(hp["n_timesteps"])
    eval_freq = int(hp.get("eval_freq_steps", 0))
    episodes, eval_seed = int(hp.get("eval_episodes", 32)), int(hp.get("eval_seed", 1000))
    columns = (["timesteps", "wall_s", "env_steps_per_s", "train_ep_reward_mean",
                "train_ep_len_s_mean"]
               + [f"{who}_{k}" for who in ("agent", "baseline") for k in EVAL_KEYS[task]])
    write = _row_writer(run_dir / "metrics.csv", columns)
    baseline = None
    next_eval = eval_freq if eval_freq > 0 else math.inf
    steps, t0, train_s = 0, time.perf_counter(), 0.0
    period = None
    print(f"{args.env} RLlib PPO: {total} env steps, {args.env_runners} env runners x "
          f"{cfg.num_envs_per_env_runner} lanes ({args.vectorize}); run folder {run_dir}",
          flush=True)
    try:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="step", unit_scale=True, disable=None)
    except ImportError:  # pragma: no cover
        bar = None
    while steps < total:
        t = time.perf_counter()
        res = algo.train()
        train_s += time.perf_counter() - t
        er = res.get("env_runners", {})
        new = int(er.get("num_env_steps_sampled_lifetime", res.get(
            "num_env_steps_sampled_lifetime", steps)))
        if bar is not None:
            bar.update(new - steps)
        steps = new
        row: dict[str, Any] = {"timesteps": steps,
                               "wall_s": round(time.perf_counter() - t0, 2),
                               "env_steps_per_s": round(steps / train_s, 1),
                               "train_ep_reward_mean": er.get("episode_return_mean", "")}
        if period is None:
            from cubesat_env.envs.spec import resolve
            period = resolve(task, **env_kwargs).control_period_s
        if er.get("episode_len_mean") is not None:
            row["train_ep_len_s_mean"] = float(er["episode_len_mean"]) * period
        if steps >= next_eval or steps >= total:
            agent = RLlibAgent.from_algorithm(algo, run_dir.name)
            if baseline is None:
                baseline = evaluate(args.env, episodes, eval_seed, **env_kwargs)
            ev = evaluate(args.env, episodes, eval_seed, agent=agent, **env_kwargs)
            for k in EVAL_KEYS[task]:
                row[f"agent_{k}"], row[f"baseline_{k}"] = ev[k], baseline[k]
            figs = ", ".join(f"{k} {ev[k]:.4g} (baseline {baseline[k]:.4g})"
                             for k in EVAL_KEYS[task])
            (bar.write if bar is not None else print)(
                f"[eval @ {steps} steps, {row['wall_s']:.0f} s] {figs}")
            while next_eval <= steps:
                next_eval += eval_freq if eval_freq > 0 else math.inf
        write(row)
    if bar is not None:
        bar.close()
    algo.save_to_path(str(run_dir / "checkpoint"))
    algo.stop()
    print(f"finished at {steps} env steps, {steps / train_s:.0f} env steps/s in training "
          f"({train_s:.0f} s), run folder {run_dir}", flush=True)
    return run_dir


def cli(argv: list[str] | None = None) -> int:
    """Console entry point (:func:`agents._cli.run_cli`): 1 with the message on a
    configuration error, 130 after Ctrl-C."""
    return run_cli(main, argv)


if __name__ == "__main__":
    sys.exit(cli())
