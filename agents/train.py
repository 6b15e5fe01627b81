"""Train a stable-baselines3 agent (PPO, SAC or sb3-contrib's TQC) on a CubeSat task.

    python train.py --env detumble --algo ppo
    python train.py --env pointing --algo sac --total-steps 200000 --n-envs 16
    python train.py --env detumble --algo ppo --hyperparams n_steps=256 \\
        policy_kwargs.net_arch=[32,32] learning_rate=lin_3e-4 --env-kwargs spacecraft=6U
    python train.py --resume runs/detumble_ppo_20250101-120000
    python train.py --env pointing --algo ppo --residual pd_tuned --residual-scale 0.25
    python train.py --env pointing --algo ppo --hyperparams frame_stack=4

Residual agents (--residual BASE): the action is clip(BASE(obs) + scale * policy(obs), -1, 1),
BASE a classical baseline of the task (agents.residual); the run folder is
<task>_residual_<algo>_<stamp> and the agent is labelled residual_<algo>. frame_stack (a
hyperparameter, rl-zoo3's key): the policy sees the last N normalised observations.

--env: an env id of the task registry (cubesat_env.tasks; ``--help`` lists them) or its task's
name (detumble, pointing, mission).

Hyperparameters: configs/hyperparams/<algo>.yaml, rl-baselines3-zoo files (the env id's entry,
else "default"; train.py's own settings from the file's "train.py" entry), then --hyperparams
key=value (YAML values, any number spelling: 1e-3, 3e4, 1_000; dotted keys for nested ones),
then --n-envs / --total-steps. Training runs on the SB3 adapter over the batched core
(cubesat_env.envs.sb3.CubeSatSB3VecEnv), with VecNormalize when configured. PPO trains in
whole rollouts (n_steps x n_envs), SAC in steps of all lanes: the run ends at the first whole
rollout at or past n_timesteps (the count printed at the start and shown by the progress bar).

Every log_freq_steps (whole rollouts) a row of rolling training statistics goes to metrics.csv
and the console: raw reward per lane-step, reward terms, the mean rate (detumble) or attitude
error (pointing, mission), the fraction of lane-steps inside the success region, episodes
ended and their success fraction.

Every --eval-freq steps the policy (deterministic) and the task's classical baseline (B-dot for
detumble, quaternion PD for pointing; the tuned one, bdot_tuned / pd_tuned, where
configs/baselines/tuned.yaml holds it: agents.benchmark.reference_baseline) are evaluated on
the same K seeded episodes (episode k: seed eval_seed + k, one lane each of the native vector
env) and logged to metrics.csv.

Run folder runs/<task>_<algo>_<timestamp or --name>/: model.zip (+ vecnormalize.pkl),
config.yaml (resolved hyperparameters, env kwargs, env spec sources), args.json, metrics.csv,
checkpoints/ (ckpt_<steps>.zip + ckpt_<steps>_vecnormalize.pkl). Ctrl-C saves a checkpoint and
the model; --resume RUN_DIR continues from the latest checkpoint with the run's config and
appends to metrics.csv; the run's env, algo, seed, lanes, env kwargs and algorithm
hyperparameters are kept (conflicting flags are refused), a finished run is left as it is
unless --total-steps asks for more.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import math
import re
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml

# cubesat_env first: it sets OMP_WAIT_POLICY=PASSIVE before torch or numba load OpenMP
import cubesat_env  # noqa: F401
from agents._cli import run_cli
from agents.rl import (
    ALGOS,
    OFF_POLICY,
    PROJECT_SCHEMA,
    ConfigError,
    algo_class,
    check_entry,
    merge,
    parse_overrides,
    resolve_hyperparams,
    run_env_kwargs,
    sb3_kwargs,
)
from cubesat_env.tasks import ENV_IDS, TASK_OF, env_id_arg  # noqa: E402

#: env id -> task name (the registry's, cubesat_env.tasks)
TASK_SHORT = TASK_OF
#: evaluation figures logged per agent (from agents.evaluate.evaluate)
EVAL_KEYS = {"detumble": ("success_rate", "detumble_orbits_median", "detumble_orbits_p95"),
             "pointing": ("success_rate", "settle_s_median", "settle_s_p95",
                          "steady_state_err_deg_median", "steady_state_err_deg_p95")}
EVAL_KEYS["mission"] = ("success_rate", "settle_s_median", "settle_s_p95")
_CKPT = re.compile(r"^(?:ckpt|interrupted)_(\d+)\.zip$")


def _env_kwargs_arg(text: str | None) -> dict:
    """--env-kwargs: a JSON object or key=value pairs (YAML values, dotted keys nest)."""
    if not text:
        return {}
    text = text.strip()
    if text.startswith("{"):
        try:
            out = json.loads(text)
        except json.JSONDecodeError as e:
            raise ConfigError(f"<--env-kwargs>: not valid JSON: {e}") from None
        if not isinstance(out, dict):
            raise ConfigError("<--env-kwargs>: expected a JSON object")
        return out
    return parse_overrides(text.split(), "<--env-kwargs>")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__,  # prog: train.py or cubesat-train
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default=ENV_IDS[0], type=env_id_arg, choices=sorted(TASK_SHORT),
                    help="env id or task name: " + ", ".join(sorted(TASK_SHORT))
                    + " (default %(default)s)")
    ap.add_argument("--algo", default="ppo", choices=list(ALGOS),
                    help="ppo, sac (stable-baselines3) or tqc (sb3-contrib)")
    ap.add_argument("--residual", default=None, metavar="BASELINE",
                    help="train a residual agent on this baseline of the task (e.g. pd_tuned): "
                    "action = clip(BASELINE(obs) + scale * policy(obs), -1, 1)")
    ap.add_argument("--residual-scale", type=float, default=0.25, metavar="S",
                    help="the residual's scale, a fraction of the actuator limits in (0, 2] "
                    "(default %(default)s)")
    ap.add_argument("--residual-params", nargs="+", default=None, metavar="KEY=VALUE",
                    help="override the residual base's parameters, e.g. gain_scale=2.5 "
                    "(--residual bdot_tuned on another point of the B-dot front)")
    ap.add_argument("--seed", type=int, default=0, help="training seed: lane k starts from "
                    "seed + k; also seeds the SB3 model (default %(default)s)")
    ap.add_argument("--n-envs", type=int, default=None, help="lanes of the batched core "
                    "(overrides n_envs)")
    ap.add_argument("--total-steps", type=int, default=None,
                    help="env steps to train (overrides n_timesteps); with --resume: the new "
                    "total")
    ap.add_argument("--env-kwargs", default=None, metavar="JSON|k=v ...",
                    help='env kwargs: a JSON object or space-separated key=value pairs, e.g. '
                    '\'{"spacecraft": "6U"}\' or "spacecraft=6U '
                    'overrides.task.max_episode_s=8000" (merged over the file\'s env_kwargs)')
    ap.add_argument("--hyperparams", nargs="*", default=[], metavar="KEY=VALUE",
                    help="hyperparameter overrides (YAML values, any number spelling; dotted "
                    "keys nest), e.g. learning_rate=1e-3 policy_kwargs.net_arch=[32,32]")
    ap.add_argument("--hyperparams-file", default=None,
                    help="hyperparameter YAML (default configs/hyperparams/<algo>.yaml)")
    ap.add_argument("--out", default="runs", help="parent folder of run folders")
    ap.add_argument("--name", default=None, help="run folder suffix (default: a timestamp)")
    ap.add_argument("--eval-freq", type=int, default=None, metavar="STEPS",
                    help="evaluate every STEPS env steps (overrides eval_freq_steps; 0: only "
                    "at the end)")
    ap.add_argument("--eval-episodes", type=int, default=None, metavar="K",
                    help="seeded evaluation episodes (overrides eval_episodes)")
    ap.add_argument("--checkpoint-freq", type=int, default=None, metavar="STEPS",
                    help="checkpoint every STEPS env steps (overrides checkpoint_freq_steps)")
    ap.add_argument("--tensorboard", default=None, metavar="DIR", help="tensorboard log dir")
    ap.add_argument("--resume", default=None, metavar="RUN_DIR",
                    help="continue RUN_DIR from its latest checkpoint with its config")
    ap.add_argument("--curriculum", default=None, metavar="YAML",
                    help="curriculum schedule: initial-condition ranges and fault probabilities "
                    "by training step, applied to the training env as it runs "
                    "(agents/curriculum.py, docs/training.md)")
    ap.add_argument("--device", default="cpu", help="torch device (default %(default)s)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


# ---------------------------------------------------------------------------------------------


def _make_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict, normalize: dict,
              gamma: float, vecnormalize_path: Path | None = None, frame_stack: int = 1,
              residual: dict | None = None):
    """The training VecEnv: the SB3 adapter (under ResidualVecEnv for a residual run),
    VecMonitor, RolloutStats, VecNormalize when configured, then VecFrameStack when
    frame_stack > 1 (rl-zoo3's order: the stack holds normalised observations)."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor, VecNormalize

    from agents.train_stats import RolloutStats
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv
    venv = CubeSatSB3VecEnv(env_id, num_envs=n_envs, seed=seed, **env_kwargs)
    if residual is not None:
        from agents.residual import ResidualVecEnv
        venv = ResidualVecEnv(venv, residual)
    venv = RolloutStats(VecMonitor(venv))
    # VecNormalize's kwargs (rl-zoo3's form); {obs, reward} in run folders written before
    kw = dict(normalize or {})
    for old, new in (("obs", "norm_obs"), ("reward", "norm_reward")):
        if old in kw:
            kw[new] = kw.pop(old)
    if vecnormalize_path is not None:
        venv = VecNormalize.load(str(vecnormalize_path), venv)
        venv.training = True
    elif kw and (kw.get("norm_obs", True) or kw.get("norm_reward", True)):
        venv = VecNormalize(venv, **{"norm_obs": True, "norm_reward": True, **kw,
                                     "gamma": gamma})
    if frame_stack > 1:
        venv = VecFrameStack(venv, int(frame_stack))
    return venv


def _stats(venv):
    """The RolloutStats wrapper inside venv."""
    from agents.train_stats import RolloutStats
    while not isinstance(venv, RolloutStats):
        venv = venv.venv
    return venv


def _saved_steps(model_path: Path) -> int:
    """num_timesteps stored in an SB3 .zip (its "data" JSON), without loading the model."""
    with zipfile.ZipFile(model_path) as z:
        return int(json.loads(z.read("data"))["num_timesteps"])


def planned_end(model, start: int, target: int) -> tuple[int, int]:
    """(the step count learn(target - start) really ends at, its granularity): PPO collects
    whole rollouts of n_steps x n_envs, SAC steps all lanes train_freq times per collection
    (an episode-based train_freq: at least one step of all lanes)."""
    if hasattr(model, "n_steps"):
        chunk = int(model.n_steps) * int(model.n_envs)
    else:
        tf = model.train_freq
        per = int(tf.frequency) if str(getattr(tf.unit, "value", tf.unit)) == "step" else 1
        chunk = int(model.n_envs) * per
    if target <= start:
        return start, chunk
    return start + -(-(target - start) // chunk) * chunk, chunk


def _spec_summary(env_id: str, env_kwargs: dict) -> dict:
    from cubesat_env.envs.sb3 import TASKS
    from cubesat_env.envs.spec import resolve
    spec = resolve(TASKS[env_id], **env_kwargs)
    return {"task": spec.task, "observation_source": spec.observation_source,
            "control_period_s": spec.control_period_s, "max_episode_s": spec.max_episode_s,
            "sources": {k: str(v) for k, v in spec.sources.items()}}


def _latest_checkpoint(run_dir: Path) -> Path | None:
    ck = [(int(m.group(1)), p) for p in (run_dir / "checkpoints").glob("*.zip")
          if (m := _CKPT.match(p.name))]
    return max(ck)[1] if ck else None


def _evaluate(env_id: str, agent, episodes: int, seed: int, env_kwargs: dict) -> dict:
    from agents.evaluate import evaluate
    return evaluate(env_id, episodes, seed, agent=agent, **env_kwargs)


class _Runner:
    """Holds the run state; the SB3 callback calls back into it."""

    def __init__(self, run_dir: Path, cfg: dict, model, venv, wall_offset_s: float,
                 verbose: bool = True):
        self.run_dir, self.cfg, self.model, self.venv = run_dir, cfg, model, venv
        hp = cfg["hyperparams"]
        self.env_id, self.task = cfg["env_id"], TASK_SHORT[cfg["env_id"]]
        self.eval_freq = int(hp.get("eval_freq_steps", 0))
        self.eval_episodes = int(hp.get("eval_episodes", 32))
        self.eval_seed = int(hp.get("eval_seed", 1000))
        self.ckpt_freq = int(hp.get("checkpoint_freq_steps", 0))
        self.log_freq = int(hp.get("log_freq_steps", 100000))
        self.end = math.inf  # the planned last step (set before learning)
        self.stats = _stats(venv)
        self.env_kwargs = run_env_kwargs(cfg)
        self.t0 = time.perf_counter()
        self.wall_offset_s = wall_offset_s
        self.next_eval = self._next(self.eval_freq)
        self.next_ckpt = self._next(self.ckpt_freq)
        self.baseline: dict | None = None
        #: the classical agent of the evaluations: the tuned baseline where one is tuned
        from agents.benchmark import reference_baseline
        self.baseline_name = reference_baseline(self.task)
        self.last_logged = -1
        self.verbose = verbose
        self.metrics_path = run_dir / "metrics.csv"
        self.columns = (["timesteps", "wall_s", "train_ep_reward_mean", "train_ep_len_s_mean"]
                        + self.stats.columns(self.task)
                        + [f"{who}_{k}" for who in ("agent", "baseline")
                           for k in EVAL_KEYS[self.task]])
        if self.metrics_path.exists():  # a resumed run: keep the file's columns
            with open(self.metrics_path, newline="") as f:
                header = next(csv.reader(f), None)
            if header and header != self.columns:
                self._rewrite_with(header)

    def _next(self, freq: int) -> float:
        n = self.model.num_timesteps
        return (n // freq + 1) * freq if freq > 0 else math.inf

    def _rewrite_with(self, header: list[str]) -> None:
        """Rewrite metrics.csv with this version's columns (rows of an older run keep their
        values; new columns empty)."""
        with open(self.metrics_path, newline="") as f:
            rows = list(csv.DictReader(f))
        cols = self.columns + [c for c in header if c not in self.columns]
        with open(self.metrics_path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=cols, restval="")
            w.writeheader()
            w.writerows(rows)
        self.columns = cols

    def wall_s(self) -> float:
        return self.wall_offset_s + time.perf_counter() - self.t0

    def agent(self):
        from agents.rl import RLAgent
        vn = self.venv if hasattr(self.venv, "obs_rms") and self.venv.norm_obs else None
        return RLAgent(self.model, self.env_id, self.cfg["algo"], self.run_dir.name,
                       None if vn is None else vn.obs_rms,
                       10.0 if vn is None else vn.clip_obs, 1e-8 if vn is None else vn.epsilon,
                       self.env_kwargs, int(self.cfg["hyperparams"].get("frame_stack", 1)),
                       self.cfg.get("residual"))

    def log(self, evaluate: bool) -> dict:
        eps = list(self.model.ep_info_buffer or [])
        period = self.cfg["env_spec"]["control_period_s"]
        row: dict[str, Any] = {
            "timesteps": self.model.num_timesteps, "wall_s": round(self.wall_s(), 2),
            "train_ep_reward_mean": float(np.mean([e["r"] for e in eps])) if eps else "",
            "train_ep_len_s_mean": float(np.mean([e["l"] for e in eps])) * period if eps
            else ""}
        window = self.stats.lane_steps
        row.update(self.stats.pop())
        if not evaluate and self.verbose and window:
            key = next(k for k in row if k in ("train_rate_deg_s", "train_att_err_deg"))
            unit = "deg/s" if key == "train_rate_deg_s" else "deg"
            eps_txt = (f", {row['train_episodes']} episodes ended "
                       f"({100 * row['train_ep_success_frac']:.0f} % success)"
                       if row["train_episodes"] else ", no episode ended")
            print(f"[train @ {row['timesteps']} steps, {row['wall_s']:.0f} s] over "
                  f"{window} lane-steps: reward/step {row['train_reward_per_step']:.4g}, "
                  f"{key[6:].replace('_deg_s', '').replace('_deg', '')} "
                  f"{row[key]:.3g} {unit}, in the success region "
                  f"{100 * row['train_in_success_frac']:.1f} %{eps_txt}", flush=True)
        if evaluate:
            if self.baseline is None:
                self.baseline = _evaluate(self.env_id, self.baseline_name, self.eval_episodes,
                                          self.eval_seed, self.env_kwargs)
            res = _evaluate(self.env_id, self.agent(), self.eval_episodes, self.eval_seed,
                            self.env_kwargs)
            for k in EVAL_KEYS[self.task]:
                row[f"agent_{k}"] = res[k]
                row[f"baseline_{k}"] = self.baseline[k]
            if self.verbose:
                figs = ", ".join(f"{k} {res[k]:.4g} ({self.baseline_name} {self.baseline[k]:.4g})"
                                 for k in EVAL_KEYS[self.task])
                print(f"[eval @ {row['timesteps']} steps, {row['wall_s']:.0f} s] {figs}",
                      flush=True)
        self.last_logged = row["timesteps"]
        new = not self.metrics_path.exists()
        with open(self.metrics_path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.columns, restval="")
            if new:
                w.writeheader()
            w.writerow(row)
        return row

    def checkpoint(self, prefix: str = "ckpt") -> Path:
        ck = self.run_dir / "checkpoints"
        ck.mkdir(exist_ok=True)
        path = ck / f"{prefix}_{self.model.num_timesteps}.zip"
        self.model.save(str(path))
        if hasattr(self.venv, "obs_rms"):
            self.venv.save(str(path.with_name(path.stem + "_vecnormalize.pkl")))
        if self.cfg["algo"] in OFF_POLICY and hasattr(self.model, "save_replay_buffer"):
            self.model.save_replay_buffer(str(ck / "replay_buffer.pkl"))
        (ck / "latest.txt").write_text(path.name + "\n")
        return path

    def save_final(self) -> None:
        self.model.save(str(self.run_dir / "model.zip"))
        if hasattr(self.venv, "obs_rms"):
            self.venv.save(str(self.run_dir / "vecnormalize.pkl"))

    def on_rollout_end(self) -> None:
        """A training-statistics row every log_freq_steps (whole rollouts); the last one is
        the final row (with the evaluation) instead."""
        n = self.model.num_timesteps
        if (n != self.last_logged and n < self.end and self.stats.lane_steps > 0
                and self.stats.lane_steps >= self.log_freq):
            self.log(evaluate=False)

    def on_step(self) -> None:
        n = self.model.num_timesteps
        if n >= self.next_eval:
            self.log(evaluate=True)
            self.next_eval = self._next(self.eval_freq)
        if n >= self.next_ckpt:
            self.checkpoint()
            if self.last_logged != n:  # training figures only
                self.log(evaluate=False)
            self.next_ckpt = self._next(self.ckpt_freq)


def _callback(runner: _Runner):
    from stable_baselines3.common.callbacks import BaseCallback

    class _CB(BaseCallback):
        def _on_step(self) -> bool:
            runner.on_step()
            return True

        def _on_rollout_end(self) -> None:
            runner.on_rollout_end()
    return _CB()


def _progress(start: int, end: int):
    """A progress bar (SB3's tqdm + rich) from start to the planned last step."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _Bar(BaseCallback):
        def _on_training_start(self) -> None:
            from tqdm.rich import tqdm
            self.pbar = tqdm(total=end - start, unit="step")

        def _on_step(self) -> bool:
            self.pbar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.pbar.refresh()
            self.pbar.close()
    return _Bar()


def _given(argv: list[str] | None) -> dict:
    """The flags given on the command line (defaults left out)."""
    ap = build_parser()
    for a in ap._actions:
        if a.dest != "help":
            a.default = argparse.SUPPRESS
    return vars(ap.parse_args(argv))


def _resume_conflicts(given: dict, cfg: dict) -> tuple[list[str], dict]:
    """Flags of a --resume that disagree with the run's config.yaml, and the --hyperparams
    that may change (train.py settings and n_timesteps)."""
    hp, out, free = cfg["hyperparams"], [], {}
    same = {"env": cfg["env_id"], "algo": cfg["algo"], "seed": cfg["seed"],
            "n_envs": hp["n_envs"],
            "residual": (cfg.get("residual") or {}).get("base")}
    for dest, have in same.items():
        if dest in given and given[dest] != have:
            out.append(f"--{dest.replace('_', '-')} {given[dest]} (the run's: {have})")
    if "env_kwargs" in given:
        ek, have = _env_kwargs_arg(given["env_kwargs"]), cfg.get("env_kwargs") or {}
        if merge({"env_kwargs": have}, {"env_kwargs": ek})["env_kwargs"] != have:
            out.append(f"--env-kwargs {given['env_kwargs']} (the run's: {have})")
    if given.get("hyperparams"):
        ov = check_entry(cfg["algo"], parse_overrides(given["hyperparams"]),
                         "<--hyperparams>", cfg["env_id"])
        free = {k: v for k, v in ov.items() if k in PROJECT_SCHEMA or k == "n_timesteps"}
        fixed = {k: v for k, v in ov.items() if k not in free}
        changed = sorted(k for k, v in fixed.items() if merge(hp, {k: v}).get(k) != hp.get(k))
        if changed:
            out.append("--hyperparams " + ", ".join(
                f"{k}={fixed[k]!r} (the run's: {hp.get(k)!r})" for k in changed))
    for dest in ("hyperparams_file", "out", "name", "residual_params"):
        if dest in given:
            out.append(f"--{dest.replace('_', '-')} (the run folder and its config.yaml "
                       "say these)")
    return out, free


def _threads(hp: dict) -> None:
    import torch
    torch.set_num_threads(int(hp.get("torch_threads", 1)))


def main(argv: list[str] | None = None, extra_callbacks: list | None = None) -> Path:
    """Train (or resume); returns the run folder. extra_callbacks: SB3 callbacks added to the
    run (for tests/programmatic use). Raises KeyboardInterrupt after saving if interrupted."""
    args = build_parser().parse_args(argv)
    schedule = None
    if args.curriculum is not None:  # checked before anything is built
        from agents.curriculum import Schedule
        schedule = Schedule.load(args.curriculum)

    if args.resume:
        run_dir = Path(args.resume)
        cfg_path = run_dir / "config.yaml"
        if not cfg_path.exists():
            raise SystemExit(f"--resume: {run_dir} has no config.yaml")
        cfg = yaml.safe_load(cfg_path.read_text())
        hp = cfg["hyperparams"]
        conflicts, free = _resume_conflicts(_given(argv), cfg)
        if conflicts:
            raise ConfigError(
                f"--resume {run_dir}: " + "; ".join(conflicts) + ". A resumed run keeps its "
                "env, algo, seed, lanes, env kwargs and algorithm hyperparameters (only "
                "--total-steps, --eval-freq, --eval-episodes, --checkpoint-freq, --tensorboard, "
                "--device, --no-progress and train.py settings in --hyperparams may change); "
                "start a new run for different ones")
        ckpt = _latest_checkpoint(run_dir)
        model_path = ckpt or (run_dir / "model.zip")
        if not model_path.exists():
            raise SystemExit(f"--resume: {run_dir} has no checkpoint and no model.zip")
        hp.update(free)
        if args.total_steps is not None:
            hp["n_timesteps"] = int(args.total_steps)
        done = _saved_steps(model_path)
        if done >= int(hp["n_timesteps"]):
            print(f"{run_dir} is finished: {done} env steps trained, n_timesteps "
                  f"{hp['n_timesteps']}; nothing to do (--total-steps N with N > {done} "
                  "trains it further)", flush=True)
            return run_dir
        for flag, key in ((args.eval_freq, "eval_freq_steps"),
                          (args.eval_episodes, "eval_episodes"),
                          (args.checkpoint_freq, "checkpoint_freq_steps")):
            if flag is not None:
                hp[key] = int(flag)
        cfg["hyperparams"] = hp
        cfg.setdefault("resumed_from", []).append(str(model_path.name))
        _threads(hp)
        vn_path = model_path.with_name(model_path.stem + "_vecnormalize.pkl")
        if model_path.name == "model.zip":
            vn_path = run_dir / "vecnormalize.pkl"
        # fresh initial conditions for the continued run (the lanes' generators are not saved)
        seed = int(cfg["seed"]) + 7919 * len(cfg["resumed_from"])
        venv = _make_env(cfg["env_id"], int(hp["n_envs"]), seed, run_env_kwargs(cfg),
                         hp.get("normalize", {}), hp.get("gamma", 0.99),
                         vn_path if vn_path.exists() else None,
                         int(hp.get("frame_stack", 1)), cfg.get("residual"))
        model = algo_class(cfg["algo"]).load(str(model_path), env=venv, device=args.device,
                                        tensorboard_log=args.tensorboard)
        if cfg["algo"] in OFF_POLICY and (run_dir / "checkpoints" /
                                          "replay_buffer.pkl").exists():
            model.load_replay_buffer(str(run_dir / "checkpoints" / "replay_buffer.pkl"))
        rows = list(csv.DictReader(open(run_dir / "metrics.csv"))) if (
            run_dir / "metrics.csv").exists() else []
        wall_offset = float(rows[-1]["wall_s"]) if rows else 0.0
        print(f"resuming {run_dir} from {model_path.name} at {model.num_timesteps} steps",
              flush=True)
    else:
        overrides = parse_overrides(args.hyperparams)
        if args.n_envs is not None:
            overrides["n_envs"] = args.n_envs
        if args.total_steps is not None:
            overrides["n_timesteps"] = args.total_steps
        for flag, key in ((args.eval_freq, "eval_freq_steps"),
                          (args.eval_episodes, "eval_episodes"),
                          (args.checkpoint_freq, "checkpoint_freq_steps")):
            if flag is not None:
                overrides[key] = flag
        env_kw = _env_kwargs_arg(args.env_kwargs)
        if env_kw:
            overrides["env_kwargs"] = env_kw
        hp, sources = resolve_hyperparams(args.algo, args.env, overrides, args.hyperparams_file)
        env_kwargs = hp.get("env_kwargs", {})
        cfg = {"env_id": args.env, "algo": args.algo, "seed": args.seed, "hyperparams": hp,
               "env_kwargs": env_kwargs, "hyperparams_sources": sources,
               "env_spec": _spec_summary(args.env, env_kwargs)}
        kind = args.algo
        if args.residual is not None:
            from agents.residual import resolve_base
            cfg["residual"] = resolve_base(
                args.residual, args.env, args.residual_scale,
                params=parse_overrides(args.residual_params, "--residual-params")
                if args.residual_params else None)
            kind = f"residual_{args.algo}"
        stamp = args.name or _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        run_dir = Path(args.out) / f"{TASK_SHORT[args.env]}_{kind}_{stamp}"
        if run_dir.exists() and any(run_dir.iterdir()):
            raise SystemExit(f"{run_dir} exists and is not empty (use --resume or --name)")
        (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
        _threads(hp)
        venv = _make_env(args.env, int(hp["n_envs"]), args.seed, run_env_kwargs(cfg),
                         hp.get("normalize", {}), hp.get("gamma", 0.99), None,
                         int(hp.get("frame_stack", 1)), cfg.get("residual"))
        if schedule is not None:  # every point valid for this env, before the model is built
            from agents.curriculum import check_schedule
            check_schedule(schedule, venv)
        model = algo_class(args.algo)(env=venv, seed=args.seed, device=args.device, verbose=0,
                                      tensorboard_log=args.tensorboard,
                                      **sb3_kwargs(args.algo, hp))
        wall_offset = 0.0
        (run_dir / "args.json").write_text(json.dumps(vars(args), indent=2) + "\n")
    if schedule is not None:  # saved with the run: a resumed run keeps it (or a new flag's)
        cfg["curriculum"] = schedule.to_dict()
    elif cfg.get("curriculum"):
        from agents.curriculum import Schedule
        schedule = Schedule.load(cfg["curriculum"])
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    if args.resume:
        (run_dir / "args.json").write_text(json.dumps(
            {**json.loads((run_dir / "args.json").read_text()), "resume_args": vars(args)},
            indent=2) + "\n")

    runner = _Runner(run_dir, cfg, model, venv, wall_offset)
    total = int(cfg["hyperparams"]["n_timesteps"])
    start = model.num_timesteps
    remaining = total - start
    runner.end, chunk = planned_end(model, start, total)
    unit = "rollouts" if cfg["algo"] == "ppo" else "collections"
    print(f"{cfg['env_id']} {cfg['algo']}: {start} -> {runner.end} env steps "
          f"(n_timesteps {total}, in whole {unit} of {chunk}) on "
          f"{cfg['hyperparams']['n_envs']} lanes; run folder {run_dir}", flush=True)
    from stable_baselines3.common.callbacks import CallbackList
    if schedule is not None:
        from agents.curriculum import curriculum_callback
        extra_callbacks = [curriculum_callback(schedule), *(extra_callbacks or [])]
    cbs = CallbackList([_callback(runner), *(extra_callbacks or []),
                        *([] if args.no_progress else [_progress(start, runner.end)])])
    interrupted = False
    try:
        if remaining > 0:
            model.learn(remaining, callback=cbs, reset_num_timesteps=False,
                        tb_log_name=f"{TASK_SHORT[cfg['env_id']]}_{cfg['algo']}")
    except KeyboardInterrupt:
        interrupted = True
    ckpt = runner.checkpoint("interrupted" if interrupted else "ckpt")
    runner.save_final()
    if runner.last_logged != model.num_timesteps:
        runner.log(evaluate=not interrupted)
    wall = runner.wall_s()
    print(("interrupted" if interrupted else "finished") +
          f" at {model.num_timesteps} env steps after {wall:.0f} s of training wall time\n"
          f"  run folder   {run_dir}\n  model        {run_dir / 'model.zip'}\n"
          + (f"  vecnormalize {run_dir / 'vecnormalize.pkl'}\n"
             if hasattr(venv, "obs_rms") else "")
          + f"  checkpoint   {ckpt}\n  metrics      {run_dir / 'metrics.csv'}\n"
          f"  config       {run_dir / 'config.yaml'}\n"
          + (f"  tensorboard  {args.tensorboard}\n" if args.tensorboard else "")
          + (f"resume with: python train.py --resume {run_dir}\n" if interrupted else "")
          + f"load with:   agents.rl.load_agent('{run_dir}')", flush=True)
    if interrupted:
        raise KeyboardInterrupt
    return run_dir


def cli(argv: list[str] | None = None) -> int:
    """Console entry point (:func:`agents._cli.run_cli`): 130 after Ctrl-C (a checkpoint
    saved), 1 with the message on a configuration error."""
    return run_cli(main, argv)


if __name__ == "__main__":
    sys.exit(cli())
