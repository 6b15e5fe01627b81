"""How the classical controllers degrade under each fault: B-dot (Detumble-v0), the quaternion
PD (Pointing-v0) and the mode manager (Mission-v0), each on the same seeded episodes without a
fault and with one fault of each kind that applies to the task (probability 1, onset drawn
early in the episode; per-sample dropouts from t = 0), through the benchmark's
:func:`agents.benchmark.run_episodes` with a ``faults:`` override; the last column is the
estimator's error (info's ``est_att_err_deg`` / ``est_rate_err_deg_s``: median over each
episode's steps, then over the episodes).

    python -m agents.fault_benchmark [--tasks detumble pointing mission] [--episodes 8]
                                     [--seed 0] [--no-progress] [--cases CASE ...]

Prints one Markdown table per task (docs/agents_benchmark.md, "Under faults").
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from cubesat_env.tasks import ENV_ID, by_env_id

from .benchmark import make_agent, run_episodes, summarize


def task_front_end(env_id: str) -> type:
    """The native vector env class of ``env_id``."""
    return by_env_id(env_id).front_end(vector=True)

AGENTS = {"detumble": "bdot", "pointing": "pd", "mission": "mode"}

#: task -> {case: faults section}; onsets early enough to act on every episode
CASES: dict[str, dict[str, dict[str, Any] | None]] = {
    "detumble": {
        "none": None,
        "coil_open (one coil)": {"coil_open": {"probability": 1.0, "onset_s": [0, 600]}},
        "gyro_bias_jump 0.5 deg/s": {"gyro_bias_jump": {"probability": 1.0,
                                                        "onset_s": [0, 600],
                                                        "magnitude_deg_s": 0.5}},
        "magnetometer dropout 600 s": {"sensor_dropout": {
            "probability": 1.0, "onset_s": [0, 600], "duration_s": 600,
            "sensor": "magnetometer"}},
        "gyro dropout 600 s": {"sensor_dropout": {"probability": 1.0, "onset_s": [0, 600],
                                                  "duration_s": 600, "sensor": "gyro"}},
        "magnetometer samples lost 50 %": {"sample_dropout": {
            "probability": 1.0, "onset_s": 0, "sensor": "magnetometer",
            "sample_probability": 0.5}},
        "gyro samples lost 50 %": {"sample_dropout": {
            "probability": 1.0, "onset_s": 0, "sensor": "gyro", "sample_probability": 0.5}},
    },
    "pointing": {
        "none": None,
        "wheel_stuck (one wheel)": {"wheel_stuck": {"probability": 1.0, "onset_s": [0, 60]}},
        "wheel_torque_limit x0.2": {"wheel_torque_limit": {"probability": 1.0,
                                                           "onset_s": [0, 60],
                                                           "fraction": 0.2}},
        "wheel_friction x100": {"wheel_friction": {"probability": 1.0, "onset_s": [0, 60],
                                                   "factor": 100.0}},
        "gyro_bias_jump 0.5 deg/s": {"gyro_bias_jump": {"probability": 1.0,
                                                        "onset_s": [0, 60],
                                                        "magnitude_deg_s": 0.5}},
        "star_tracker_loss (all heads) 300 s": {"star_tracker_loss": {
            "probability": 1.0, "onset_s": [0, 60], "duration_s": 300, "unit": "all"}},
        "star-tracker samples lost 50 % (each head)": {"sample_dropout": {
            "probability": 1.0, "onset_s": 0, "sensor": "star_tracker",
            "sample_probability": 0.5}},
        "star-tracker samples lost 90 % (each head)": {"sample_dropout": {
            "probability": 1.0, "onset_s": 0, "sensor": "star_tracker",
            "sample_probability": 0.9}},
        "gyro samples lost 50 %": {"sample_dropout": {
            "probability": 1.0, "onset_s": 0, "sensor": "gyro", "sample_probability": 0.5}},
    },
    "mission": {
        "none": None,
        "coil_open (one coil)": {"coil_open": {"probability": 1.0, "onset_s": [0, 600]}},
        "wheel_stuck (one wheel)": {"wheel_stuck": {"probability": 1.0, "onset_s": [0, 600]}},
        "gyro_bias_jump 0.5 deg/s": {"gyro_bias_jump": {"probability": 1.0,
                                                        "onset_s": [0, 600],
                                                        "magnitude_deg_s": 0.5}},
        "star_tracker_loss (all heads) 600 s": {"star_tracker_loss": {
            "probability": 1.0, "onset_s": [0, 600], "duration_s": 600, "unit": "all"}},
    },
}

#: task -> (info key, header) of the estimator's error column (observation_source "estimate")
ESTIMATOR = {"detumble": ("est_rate_err_deg_s", "MEKF rate error median [deg/s]"),
             "pointing": ("est_att_err_deg", "MEKF error median [deg]"),
             "mission": ("est_att_err_deg", "MEKF error median [deg]")}

#: task -> (metric, header) columns after success / failure
COLUMNS = {
    "detumble": [("detumble_orbits_median", "detumble median [orbits]"),
                 ("detumble_orbits_p95", "p95 [orbits]"),
                 ("mtq_energy_j_median", "coil energy median [J]")],
    "pointing": [("settle_s_median", "settle median [s]"), ("settle_s_p95", "p95 [s]"),
                 ("steady_state_err_deg_median", "steady error median [deg]")],
    "mission": [("settle_s_median", "settle median [s]"), ("settle_s_p95", "p95 [s]"),
                ("steady_state_err_deg_median", "steady error median [deg]")],
}


def _fmt(v: Any) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return f"{v:.3g}"


class _Recording:
    """A vector env that keeps one info key's values of every step (T, N): the estimator's
    error, which the benchmark's metrics do not carry."""

    def __init__(self, venv: Any, key: str):
        self._venv, self.key, self.history = venv, key, []

    def __getattr__(self, name: str) -> Any:
        return getattr(self._venv, name)

    def step(self, action: np.ndarray) -> tuple:
        out = self._venv.step(action)
        v = out[4].get(self.key)  # absent unless the source is "estimate"
        self.history.append(np.full(self._venv.num_envs, np.nan) if v is None
                            else np.array(v, dtype=np.float64))
        return out


def estimator_error(history: list[np.ndarray], steps: np.ndarray) -> float:
    """Median over episodes of each episode's median estimator error over its own steps
    (history (T, N), steps (N,) the steps of each lane's episode)."""
    h = np.array(history)
    per = [np.median(h[:s, k]) for k, s in enumerate(steps) if s > 0]
    return float(np.median(per)) if per else float("nan")


def run(task: str, episodes: int, seed: int, progress: bool,
        cases: list[str] | None = None) -> str:
    """The Markdown table of one task's cases (``cases``: the case names to run, default all)."""
    unknown = sorted(set(cases or ()) - set(CASES[task]))
    if unknown:
        raise ValueError(f"--cases: {unknown} are not cases of {task} (its cases: "
                         f"{list(CASES[task])})")
    cols = COLUMNS[task]
    lines = [f"{ENV_ID[task]}, {AGENTS[task]}, {episodes} episodes (seeds {seed}.."
             f"{seed + episodes - 1}):", "",
             "| fault | success | failed | " + " | ".join(h for _, h in cols) + " | "
             + ESTIMATOR[task][1] + " |",
             "|---" * (4 + len(cols)) + "|"]
    for case, faults in CASES[task].items():
        if cases and case not in cases:
            continue
        kw = {} if faults is None else {"overrides": {"spacecraft": {"faults": faults}}}
        env_id = ENV_ID[task]
        venv = _Recording(task_front_end(env_id)(num_envs=episodes, **kw), ESTIMATOR[task][0])
        agent = make_agent(AGENTS[task], env_id, venv.core.spec)[1]
        res = run_episodes(env_id, agent, episodes, seed, kw, progress=progress, desc=case,
                           venv=venv)
        row = summarize(res)
        est = estimator_error(venv.history, res["steps"])
        lines.append(f"| {case} | {row['success_rate']:.0%} | {row['failed_rate']:.0%} | "
                     + " | ".join(_fmt(row.get(k)) for k, _ in cols) + f" | {_fmt(est)} |")
        print(lines[-1], flush=True)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--episodes", type=int, default=8, help="seeded episodes per case")
    ap.add_argument("--seed", type=int, default=0, help="episode k uses seed S + k")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--show-cases", action="store_true", help="print the fault sections")
    ap.add_argument("--cases", nargs="+", default=None, metavar="CASE",
                    help="run only these cases (their names as in --show-cases, e.g. 'none')")
    args = ap.parse_args(argv)
    if args.show_cases:
        print(json.dumps({t: CASES[t] for t in args.tasks}, indent=1))
    for task in args.tasks:
        print(run(task, args.episodes, args.seed, not args.no_progress, args.cases), flush=True)
        print()


if __name__ == "__main__":
    main()
