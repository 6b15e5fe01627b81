"""Ray Tune sweeps of train.py's hyperparameters and seeds. Needs the ``ray`` extra.

    cubesat-sweep configs/sweeps/detumble_ppo.yaml                    # the file's budget
    cubesat-sweep configs/sweeps/detumble_ppo.yaml --num-samples 4 --seeds 0 1 --name s1
    cubesat-sweep --resume sweeps/detumble_ppo_s1                     # after an interruption
    cubesat-sweep configs/sweeps/detumble_ppo.yaml --address auto     # on a running cluster
    python -m agents.sweep --help                                     # the same program

Each trial is one train.py run (agents.train.main) with the trial's --seed and --hyperparams
(the file's fixed ``hyperparams`` and the trial's sample of ``space``), writing the usual run
folder under <sweep>/runs/. Every periodic evaluation of the run (train.py's metrics.csv row)
is reported to Tune; ASHA stops the weaker trials early on the sweep's ``metric`` (e.g.
agent_detumble_orbits_median) with env steps as its time axis. train.py checkpoints at every
evaluation, and the Tune checkpoint of a trial points at its run folder: a resumed sweep
(Tuner.restore) continues unfinished trials with train.py --resume.

Sweep folder <out>/<task>_<algo>_<name>/: sweep.yaml (the resolved sweep), tune/ (Tune's
experiment state), runs/<task>_<algo>_<trial id>/ (train.py run folders), summary.md and
summary.csv (every trial: seed, sampled values, best and last metric, env steps reached,
stopped early or not, run folder), best_trials.png (the metric over env steps of the best
trials and the baseline). Ray starts embedded on this machine (--num-cpus, default all)
unless --address names a cluster.

Sweep file (configs/sweeps/<task>_<algo>.yaml) keys: env, algo, metric, mode (min|max),
nan_value (reported when the metric is undefined, e.g. no successful episode), num_samples,
seeds (a list: a grid), hyperparams (fixed, train.py keys, dotted for nested), space
({key: {uniform|loguniform|randint|choice|grid: [...]}}), scheduler ({name: asha|fifo,
grace_period_steps, reduction_factor}), cpus_per_trial, max_concurrent_trials.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

# cubesat_env first: it sets OMP_WAIT_POLICY=PASSIVE before torch or numba load OpenMP
import cubesat_env  # noqa: F401
from agents._cli import run_cli
from agents.algos import ALGOS
from agents.rl import ConfigError, read_yaml_file, resolve_hyperparams
from agents.train import EVAL_KEYS, TASK_SHORT
from cubesat_env._layout import config_dir
from cubesat_env.tasks import ENV_IDS

#: the shipped sweep files (the checkout's configs/sweeps, or the installed package data)
SWEEPS_DIR = config_dir() / "sweeps"
SAMPLERS = ("uniform", "loguniform", "randint", "choice", "grid")
_KEYS = {"env", "algo", "metric", "mode", "nan_value", "num_samples", "seeds", "hyperparams",
         "space", "scheduler", "cpus_per_trial", "max_concurrent_trials"}
_SCHED_KEYS = {"name", "grace_period_steps", "reduction_factor"}


# --------------------------------------------------------------------------------------------
# the sweep file


def _err(source: str, key: str, msg: str) -> ConfigError:
    return ConfigError(f"{source}: {key}: {msg}")


def _check_sampler(source: str, key: str, spec: Any) -> None:
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in SAMPLERS:
        raise _err(source, f"space.{key}", f"expected one of {{{', '.join(SAMPLERS)}: ...}}, "
                   f"got {spec!r}")
    kind, arg = next(iter(spec.items()))
    if not isinstance(arg, list) or not arg:
        raise _err(source, f"space.{key}.{kind}", f"expected a non-empty list, got {arg!r}")
    if kind in ("uniform", "loguniform", "randint"):
        if len(arg) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                    for v in arg) or not arg[0] < arg[1]:
            raise _err(source, f"space.{key}.{kind}", f"expected [low, high] with low < high, "
                       f"got {arg!r}")
        if kind == "loguniform" and arg[0] <= 0:
            raise _err(source, f"space.{key}.{kind}", f"low must be > 0, got {arg[0]!r}")
        if kind == "randint" and not all(isinstance(v, int) for v in arg):
            raise _err(source, f"space.{key}.{kind}", f"expected integers, got {arg!r}")


def _example(spec: dict) -> Any:
    """A value the sampler can produce (to validate the key and the value's type)."""
    kind, arg = next(iter(spec.items()))
    return arg[0] if kind in ("choice", "grid", "uniform", "loguniform", "randint") else None


def _nest(flat: dict) -> dict:
    out: dict = {}
    for k, v in flat.items():
        d = out
        *head, last = k.split(".")
        for h in head:
            d = d.setdefault(h, {})
        d[last] = v
    return out


def load_sweep(path: str | Path, overrides: dict | None = None) -> dict:
    """Read and check a sweep file (ConfigError naming file and key); overrides (CLI) replace
    top-level keys (num_samples, seeds, ...) and hyperparams keys (``hyperparams.<k>``)."""
    path = Path(path)
    source = str(path)
    spec = read_yaml_file(path, source, "sweep file", loads=yaml.safe_load)
    if not isinstance(spec, dict):
        raise ConfigError(f"{source}: expected a mapping")
    spec = copy.deepcopy(spec)
    for k, v in (overrides or {}).items():
        if k.startswith("hyperparams."):
            spec.setdefault("hyperparams", {})[k.split(".", 1)[1]] = v
        else:
            spec[k] = v
    unknown = sorted(set(spec) - _KEYS)
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {unknown}; known: {sorted(_KEYS)}")
    spec.setdefault("env", ENV_IDS[0])
    spec.setdefault("algo", "ppo")
    if spec["env"] not in TASK_SHORT:
        raise _err(source, "env", f"{spec['env']!r} is not one of {sorted(TASK_SHORT)}")
    if spec["algo"] not in ALGOS:
        raise _err(source, "algo", f"{spec['algo']!r} is not one of {list(ALGOS)}")
    task = TASK_SHORT[spec["env"]]
    allowed = [f"agent_{k}" for k in EVAL_KEYS[task]]
    spec.setdefault("metric", allowed[1] if task == "detumble" else allowed[0])
    if spec["metric"] not in allowed:
        raise _err(source, "metric", f"{spec['metric']!r} is not one of {allowed}")
    spec.setdefault("mode", "max" if spec["metric"] == "agent_success_rate" else "min")
    if spec["mode"] not in ("min", "max"):
        raise _err(source, "mode", f"{spec['mode']!r} is not 'min' or 'max'")
    nan = spec.setdefault("nan_value", None)
    if nan is not None and (isinstance(nan, bool) or not isinstance(nan, (int, float))):
        raise _err(source, "nan_value", f"expected a number, got {nan!r}")
    for k, lo in (("num_samples", 1), ("cpus_per_trial", 1)):
        v = spec.setdefault(k, 1)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise _err(source, k, f"expected an integer >= {lo}, got {v!r}")
    mc = spec.setdefault("max_concurrent_trials", None)
    if mc is not None and (isinstance(mc, bool) or not isinstance(mc, int) or mc < 1):
        raise _err(source, "max_concurrent_trials", f"expected an integer >= 1, got {mc!r}")
    seeds = spec.setdefault("seeds", [0])
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = spec["seeds"] = [seeds]
    if not isinstance(seeds, list) or not seeds or not all(
            isinstance(s, int) and not isinstance(s, bool) for s in seeds):
        raise _err(source, "seeds", f"expected a non-empty list of integers, got {seeds!r}")
    fixed = spec.setdefault("hyperparams", {}) or {}
    space = spec.setdefault("space", {}) or {}
    if not isinstance(fixed, dict):
        raise _err(source, "hyperparams", "expected a mapping of train.py hyperparameters")
    if not isinstance(space, dict):
        raise _err(source, "space", "expected a mapping of key: {sampler: [...]}")
    spec["hyperparams"], spec["space"] = fixed, space
    for k, v in space.items():
        _check_sampler(source, k, v)
        if k in fixed:
            raise _err(source, f"space.{k}", "also fixed in hyperparams")
    # every key and a sample value through train.py's own checks (agents.rl)
    trial = {**fixed, **{k: _example(v) for k, v in space.items()}}
    try:
        hp, _ = resolve_hyperparams(spec["algo"], spec["env"], _nest(trial))
    except ConfigError as e:
        raise ConfigError(f"{source}: hyperparams/space: {e}") from None
    spec["_n_timesteps"] = int(hp["n_timesteps"])
    spec["_eval_freq_steps"] = int(hp.get("eval_freq_steps", 0))
    sch = spec.setdefault("scheduler", {"name": "asha"}) or {"name": "fifo"}
    if not isinstance(sch, dict) or set(sch) - _SCHED_KEYS:
        raise _err(source, "scheduler", f"expected a mapping with keys {sorted(_SCHED_KEYS)}, "
                   f"got {sch!r}")
    sch.setdefault("name", "asha")
    if sch["name"] not in ("asha", "fifo"):
        raise _err(source, "scheduler.name", f"{sch['name']!r} is not 'asha' or 'fifo'")
    if sch["name"] == "asha":
        g = sch.setdefault("grace_period_steps", spec["_eval_freq_steps"] or spec["_n_timesteps"])
        r = sch.setdefault("reduction_factor", 2)
        if isinstance(g, bool) or not isinstance(g, int) or g < 1:
            raise _err(source, "scheduler.grace_period_steps", f"expected an integer >= 1, "
                       f"got {g!r}")
        if isinstance(r, bool) or not isinstance(r, (int, float)) or r <= 1:
            raise _err(source, "scheduler.reduction_factor", f"expected a number > 1, got {r!r}")
    if spec["_eval_freq_steps"] <= 0:
        raise _err(source, "hyperparams.eval_freq_steps", "a sweep needs periodic evaluation "
                   "(> 0): it is what Tune sees")
    spec["_source"] = source
    return spec


def param_space(spec: dict) -> dict:
    """Tune's param_space: {"seed": grid over seeds, "space": {key: sampler}}."""
    from ray import tune
    make = {"uniform": lambda a: tune.uniform(*a), "loguniform": lambda a: tune.loguniform(*a),
            "randint": lambda a: tune.randint(*a), "choice": tune.choice,
            "grid": tune.grid_search}
    space = {k: make[next(iter(v))](next(iter(v.values()))) for k, v in spec["space"].items()}
    return {"seed": tune.grid_search(list(spec["seeds"])), "space": space}


# --------------------------------------------------------------------------------------------
# one trial


def _yaml_value(v: Any) -> str:
    """A value as train.py's --hyperparams reads it (YAML, flow style)."""
    if hasattr(v, "item"):  # numpy scalars from Tune's samplers
        v = v.item()
    return yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()


class _Reporter:
    """Reports every new evaluation row of a run's metrics.csv to Tune, with a Tune checkpoint
    naming the run folder (train.py has checkpointed at that step)."""

    def __init__(self, run_dir: Path, metric: str, nan_value: float | None):
        self.run_dir, self.metric, self.nan_value = run_dir, metric, nan_value
        self.path = run_dir / "metrics.csv"
        self.seen = self._rows_now()
        self.size = self.path.stat().st_size if self.path.exists() else -1

    def _rows_now(self) -> int:
        if not self.path.exists():
            return 0
        with open(self.path, newline="") as f:
            return sum(1 for _ in csv.DictReader(f))

    def poll(self) -> None:
        if not self.path.exists() or self.path.stat().st_size == self.size:
            return
        self.size = self.path.stat().st_size
        with open(self.path, newline="") as f:
            rows = list(csv.DictReader(f))
        new, self.seen = rows[self.seen:], len(rows)
        for row in new:
            if row.get(self.metric, "") != "":
                self.report(row)

    def report(self, row: dict) -> None:
        from ray import tune
        out: dict[str, Any] = {}
        for k, v in row.items():
            try:
                out[k] = float(v)
            except (TypeError, ValueError):
                continue
        out["timesteps"] = int(out["timesteps"])
        value = out.get(self.metric, math.nan)
        if not math.isfinite(value) and self.nan_value is not None:
            value = float(self.nan_value)
        out["objective"] = value
        with tempfile.TemporaryDirectory() as d:
            Path(d, "trial.json").write_text(json.dumps(
                {"run_dir": str(self.run_dir), "timesteps": out["timesteps"]}) + "\n")
            tune.report(out, checkpoint=tune.Checkpoint.from_directory(d))

    def sb3_callback(self):
        from stable_baselines3.common.callbacks import BaseCallback
        reporter = self

        class _TuneReport(BaseCallback):
            def _on_step(self) -> bool:
                reporter.poll()
                return True
        return _TuneReport()


def run_trial(config: dict, spec: dict) -> None:
    """Tune function trainable: one train.py run (or its continuation)."""
    from ray import tune

    from agents.train import _latest_checkpoint, main
    task, algo = TASK_SHORT[spec["env"]], spec["algo"]
    trial_id = tune.get_context().get_trial_id()
    run_dir = Path(spec["_runs_dir"]) / f"{task}_{algo}_{trial_id}"
    ckpt = tune.get_checkpoint()
    if ckpt is not None:
        with ckpt.as_directory() as d:
            run_dir = Path(json.loads(Path(d, "trial.json").read_text())["run_dir"])
    if run_dir.exists() and _latest_checkpoint(run_dir) is not None:
        argv = ["--resume", str(run_dir), "--no-progress"]
    else:
        if run_dir.exists():  # started but never checkpointed: start again
            shutil.rmtree(run_dir)
        hyper = {**spec["hyperparams"], **config["space"]}
        argv = ["--env", spec["env"], "--algo", algo, "--seed", str(int(config["seed"])),
                "--out", str(run_dir.parent), "--name", trial_id, "--no-progress",
                "--checkpoint-freq", str(spec["_eval_freq_steps"]),
                "--hyperparams", *[f"{k}={_yaml_value(v)}" for k, v in hyper.items()]]
    reporter = _Reporter(run_dir, spec["metric"], spec["nan_value"])
    main(argv, extra_callbacks=[reporter.sb3_callback()])
    reporter.poll()  # the final evaluation, written after training


# --------------------------------------------------------------------------------------------
# summary


def summarize(results, spec: dict, sweep_dir: Path, wall_s: float | None = None,
              top: int = 5) -> list[dict]:
    """summary.csv, summary.md and best_trials.png in sweep_dir from a Tune ResultGrid;
    returns the rows, best first."""
    metric, mode, total = spec["metric"], spec["mode"], spec["_n_timesteps"]
    rows, curves = [], {}
    for r in results:
        df = r.metrics_dataframe
        cfg = r.config or {}
        row: dict[str, Any] = {"trial": Path(r.path).name.split("_")[-1] if r.path else "",
                               "seed": cfg.get("seed", "")}
        for k, v in (cfg.get("space") or {}).items():
            row[k] = v.item() if hasattr(v, "item") else v
        if df is not None and len(df) and "objective" in df:
            tid = str(df["trial_id"].iloc[-1]) if "trial_id" in df else row["trial"]
            row["trial"] = tid
            best = df["objective"].min() if mode == "min" else df["objective"].max()
            row.update({f"best_{metric}": float(best), f"last_{metric}": float(
                df["objective"].iloc[-1]), "env_steps": int(df["timesteps"].max()),
                "evaluations": len(df),
                "baseline": float(df[f"baseline_{metric[6:]}"].iloc[-1])
                if f"baseline_{metric[6:]}" in df else "",
                "status": "error" if r.error else ("complete" if df["timesteps"].max() >= total
                                                   else "stopped early")})
            curves[tid] = df
        else:
            row.update({f"best_{metric}": "", "status": "error" if r.error else "no result"})
        row["run_dir"] = str(Path(spec["_runs_dir"]) / f"{TASK_SHORT[spec['env']]}_"
                             f"{spec['algo']}_{row['trial']}")
        rows.append(row)
    key = f"best_{metric}"
    sign = 1 if mode == "min" else -1
    rows.sort(key=lambda r: (r.get(key, "") == "", sign * r[key] if r.get(key, "") != ""
                             else 0))
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    with open(sweep_dir / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, restval="")
        w.writeheader()
        w.writerows(rows)

    def fmt(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    n_done = sum(r.get("status") == "complete" for r in rows)
    steps = sum(int(r.get("env_steps") or 0) for r in rows)
    lines = [f"# Sweep {sweep_dir.name}", "",
             f"{spec['env']} {spec['algo']}, metric `{metric}` ({mode}), {len(rows)} trials "
             f"({n_done} complete, {sum(r.get('status') == 'stopped early' for r in rows)} "
             f"stopped early by {spec['scheduler']['name']}), {steps} env steps in all; "
             f"sweep file {spec['_source']}."]
    if wall_s:
        lines.append(f"Wall time of this run of the sweep: {wall_s:.0f} s: "
                     f"{len(rows) / wall_s * 3600:.1f} trials/h, "
                     f"{steps / total / wall_s * 3600:.2f} full-budget trial equivalents/h "
                     f"({steps / wall_s:.0f} env steps/s).")
    show = [c for c in cols if c != "run_dir"]
    lines += ["", "| " + " | ".join(show) + " |", "|" + "---|" * len(show)]
    lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in show) + " |" for r in rows]
    lines += ["", "Run folders: " + ", ".join(f"`{r['run_dir']}`" for r in rows[:top])
              + (" ..." if len(rows) > top else "")]
    (sweep_dir / "summary.md").write_text("\n".join(lines) + "\n")
    _plot(rows[:top], curves, spec, sweep_dir / "best_trials.png")
    return rows


def _plot(rows: list[dict], curves: dict, spec: dict, path: Path) -> None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - matplotlib is in the ray and viz extras
        return
    metric = spec["metric"]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    base = None
    for r in rows:
        df = curves.get(r["trial"])
        if df is None:
            continue
        label = f"{r['trial']} seed {r['seed']}" + "".join(
            f", {k}={fmt_short(r[k])}" for k in spec["space"] if k in r)
        ax.plot(df["timesteps"], df["objective"], marker="o", label=label)
        bcol = f"baseline_{metric[6:]}"
        if bcol in df and base is None:
            base = float(df[bcol].iloc[-1])
    if base is not None:
        ax.axhline(base, color="k", ls="--", lw=1, label="baseline (classical controller)")
    ax.set_xlabel("env steps")
    ax.set_ylabel(metric.replace("agent_", "") + (
        f" ({spec['nan_value']:g} where undefined)" if spec.get("nan_value") is not None else ""))
    ax.set_title(f"{spec['env']} {spec['algo']}: best {len(rows)} trials")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fmt_short(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


# --------------------------------------------------------------------------------------------
# the command


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="cubesat-sweep", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", nargs="?", default=None,
                    help="sweep file (e.g. configs/sweeps/detumble_ppo.yaml) or a task_algo "
                    "name in configs/sweeps/")
    ap.add_argument("--resume", default=None, metavar="SWEEP_DIR",
                    help="continue an interrupted sweep (Tune restore) in SWEEP_DIR")
    ap.add_argument("--name", default=None, help="sweep folder suffix (default a timestamp)")
    ap.add_argument("--out", default="sweeps", help="parent of the sweep folder")
    ap.add_argument("--num-samples", type=int, default=None, help="samples of the space "
                    "(each run with every seed)")
    ap.add_argument("--seeds", type=int, nargs="+", default=None, help="train.py seeds (grid)")
    ap.add_argument("--total-steps", type=int, default=None, help="n_timesteps of each trial")
    ap.add_argument("--eval-freq", type=int, default=None, metavar="STEPS",
                    help="eval_freq_steps of each trial (the reporting period)")
    ap.add_argument("--eval-episodes", type=int, default=None, metavar="K")
    ap.add_argument("--grace-period", type=int, default=None, metavar="STEPS",
                    help="ASHA: env steps before a trial can be stopped")
    ap.add_argument("--no-asha", action="store_true", help="run every trial to the end")
    ap.add_argument("--max-concurrent", type=int, default=None, help="trials at once")
    ap.add_argument("--cpus-per-trial", type=int, default=None)
    ap.add_argument("--address", default=None, help="join this Ray cluster (e.g. auto or "
                    "ray://host:10001; default: embedded local Ray)")
    ap.add_argument("--num-cpus", type=int, default=None, help="CPUs of the embedded Ray "
                    "(default: all of this machine)")
    return ap


def _sweep_path(arg: str) -> Path:
    p = Path(arg)
    if p.exists() or p.suffix in (".yaml", ".yml"):
        return p
    return SWEEPS_DIR / f"{arg}.yaml"


def _trainable(spec: dict):
    from ray import tune
    plain = {k: v for k, v in spec.items()}
    return tune.with_resources(tune.with_parameters(run_trial, spec=plain),
                               {"cpu": int(spec["cpus_per_trial"])})


def _tune_config(spec: dict):
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler
    sch = spec["scheduler"]
    scheduler = (ASHAScheduler(time_attr="timesteps", max_t=spec["_n_timesteps"],
                               grace_period=int(sch["grace_period_steps"]),
                               reduction_factor=float(sch["reduction_factor"]))
                 if sch["name"] == "asha" else FIFOScheduler())
    return tune.TuneConfig(metric="objective", mode=spec["mode"], scheduler=scheduler,
                           num_samples=int(spec["num_samples"]),
                           max_concurrent_trials=spec["max_concurrent_trials"],
                           trial_dirname_creator=lambda t: f"trial_{t.trial_id}")


def main(argv: list[str] | None = None) -> Path:
    """Run (or resume) a sweep; returns the sweep folder."""
    args = build_parser().parse_args(argv)
    if (args.sweep is None) == (args.resume is None):
        raise SystemExit("give a sweep file or --resume SWEEP_DIR (one of them)")
    from ray import tune

    from agents._ray import start_ray
    if args.resume:
        sweep_dir = Path(args.resume).resolve()
        if not (sweep_dir / "sweep.yaml").exists():
            raise SystemExit(f"--resume: {sweep_dir} has no sweep.yaml")
        spec = yaml.safe_load((sweep_dir / "sweep.yaml").read_text())
        tune_dir = sweep_dir / "tune"
        if not tune.Tuner.can_restore(str(tune_dir)):
            raise SystemExit(f"--resume: {tune_dir} holds no Tune experiment to restore")
    else:
        ov: dict[str, Any] = {}
        for flag, key in ((args.num_samples, "num_samples"), (args.seeds, "seeds"),
                          (args.max_concurrent, "max_concurrent_trials"),
                          (args.cpus_per_trial, "cpus_per_trial"),
                          (args.total_steps, "hyperparams.n_timesteps"),
                          (args.eval_freq, "hyperparams.eval_freq_steps"),
                          (args.eval_episodes, "hyperparams.eval_episodes")):
            if flag is not None:
                ov[key] = flag
        path = _sweep_path(args.sweep)
        raw = yaml.safe_load(path.read_text()) if path.exists() else {}
        sch = dict((raw or {}).get("scheduler") or {"name": "asha"})
        if args.no_asha:
            sch = {"name": "fifo"}
        elif args.grace_period is not None:
            sch["grace_period_steps"] = args.grace_period
        if args.no_asha or args.grace_period is not None:
            ov["scheduler"] = sch
        spec = load_sweep(path, ov)
        task = TASK_SHORT[spec["env"]]
        name = args.name or time.strftime("%Y%m%d-%H%M%S")
        sweep_dir = (Path(args.out) / f"{task}_{spec['algo']}_{name}").resolve()
        if sweep_dir.exists() and any(sweep_dir.iterdir()):
            raise SystemExit(f"{sweep_dir} exists and is not empty (use --resume or --name)")
        spec["_runs_dir"] = str(sweep_dir / "runs")
        (sweep_dir / "runs").mkdir(parents=True, exist_ok=True)
        (sweep_dir / "sweep.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))

    hp, _ = resolve_hyperparams(spec["algo"], spec["env"], _nest(spec["hyperparams"]))
    start_ray(spec["env"], hp.get("env_kwargs", {}), args.address, args.num_cpus)
    trainable = _trainable(spec)
    if args.resume:
        tuner = tune.Tuner.restore(str(sweep_dir / "tune"), trainable=trainable,
                                   resume_unfinished=True, resume_errored=True)
        print(f"resuming sweep {sweep_dir}", flush=True)
    else:
        tuner = tune.Tuner(
            trainable, param_space=param_space(spec), tune_config=_tune_config(spec),
            run_config=tune.RunConfig(
                name="tune", storage_path=str(sweep_dir),
                checkpoint_config=tune.CheckpointConfig(num_to_keep=1), verbose=1))
        n = spec["num_samples"] * len(spec["seeds"])
        print(f"sweep {sweep_dir}: {n} trials of {spec['env']} {spec['algo']} up to "
              f"{spec['_n_timesteps']} env steps, {spec['metric']} ({spec['mode']}) every "
              f"{spec['_eval_freq_steps']} steps, scheduler {spec['scheduler']['name']}",
              flush=True)
    t0 = time.perf_counter()
    results = tuner.fit()
    wall = time.perf_counter() - t0
    rows = summarize(results, spec, sweep_dir, wall_s=wall)
    print((sweep_dir / "summary.md").read_text(), flush=True)
    if rows:
        print(f"best trial: {rows[0].get('run_dir')}\nsummary: {sweep_dir / 'summary.md'}, "
              f"{sweep_dir / 'summary.csv'}, plot {sweep_dir / 'best_trials.png'}", flush=True)
    return sweep_dir


def cli(argv: list[str] | None = None) -> int:
    """Console entry point (:func:`agents._cli.run_cli`): 1 with the message on a
    configuration error, 130 after Ctrl-C."""
    return run_cli(main, argv)


if __name__ == "__main__":
    sys.exit(cli())
