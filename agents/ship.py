"""Ship a trained run as a pretrained agent under models/<task>_<algo>/.

    python -m agents.ship runs/detumble_ppo_default_s0 --out models/detumble_ppo
    python -m agents.ship runs/pointing_ppo_s1 --out models/pointing_ppo --episodes 100

Copies the run's ``model.zip``, ``vecnormalize.pkl`` (when the run normalised observations)
and ``config.yaml`` (resolved hyperparameters, env kwargs, env spec sources), and writes
``metrics.json``: the benchmark summary of the agent on ``--episodes`` seeded episodes from
``--seed`` (default 100 from 1000, the evaluation seeds; agents.benchmark's loop and metric
definitions) with the run's training figures (env steps, training wall time, from its
metrics.csv). Checkpoints, logs and the replay buffer are left behind, so the folder stays a
few hundred kB. The result loads with ``agents.rl.load_agent("models/<name>")`` and
benchmarks with ``python -m agents.benchmark --agents models/<name>``.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

FILES = ("model.zip", "vecnormalize.pkl", "config.yaml")


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True, cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def training_figures(run_dir: Path) -> dict[str, Any]:
    """Env steps and training wall time [s] of the run's last metrics.csv row ({} if none)."""
    path = run_dir / "metrics.csv"
    if not path.exists():
        return {}
    rows = list(csv.DictReader(open(path, newline="")))
    if not rows:
        return {}
    return {"env_steps": int(float(rows[-1]["timesteps"])),
            "train_wall_s": float(rows[-1]["wall_s"])}


def ship(run_dir: str | Path, out: str | Path, episodes: int = 100, seed: int = 1000,
         progress: bool = True, note: str | None = None,
         env_kwargs: dict | None = None) -> Path:
    """Copy run_dir's model, normalisation statistics and config to out and write
    metrics.json (benchmark on seeds seed..seed+episodes-1 of the task with env_kwargs,
    default the task as registered); returns out."""
    from .benchmark import benchmark, task_of
    from .rl import load_agent

    run_dir, out = Path(run_dir), Path(out)
    for name in ("model.zip", "config.yaml"):
        if not (run_dir / name).exists():
            raise FileNotFoundError(f"{run_dir} has no {name} (not a finished train.py run)")
    out.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        if (run_dir / name).exists():
            shutil.copy2(run_dir / name, out / name)
    agent = load_agent(out)  # what users will load: the copy
    res = benchmark(agent.env_id, [agent], episodes, seed, env_kwargs, progress=progress)
    row = next(iter(res["rows"].values()))
    first = next(iter(res["results"].values()))
    doc = {"env_id": agent.env_id, "algo": agent.algo, "task": task_of(agent.env_id),
           "source_run": run_dir.name, "shipped": _dt.datetime.now(_dt.timezone.utc)
           .strftime("%Y-%m-%d %H:%M UTC"), "commit": _commit(),
           "training": training_figures(run_dir),
           "benchmark": {"episodes": episodes, "seeds": [seed, seed + episodes - 1],
                         "command": f"python -m agents.benchmark --env {agent.env_id} "
                                    f"--agents {out.as_posix()} --episodes {episodes} "
                                    f"--seed {seed}" + (f" --env-kwargs "
                                    f"'{json.dumps(env_kwargs)}'" if env_kwargs else ""),
                         "orbit_period_s": float(first["orbit_period_s"]),
                         "summary": {k: (None if isinstance(v, float) and v != v else v)
                                     for k, v in row.items()}}}
    if note:
        doc["note"] = note
    (out / "metrics.json").write_text(json.dumps(doc, indent=1) + "\n")
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", help="a finished train.py run folder")
    ap.add_argument("--out", required=True, help="target folder, e.g. models/detumble_ppo")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--note", default=None, help="a line of provenance kept in metrics.json")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    out = ship(args.run, args.out, args.episodes, args.seed, not args.no_progress, args.note)
    print((out / "metrics.json").read_text())


if __name__ == "__main__":
    main()
