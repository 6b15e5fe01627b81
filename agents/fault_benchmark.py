"""How the classical controllers degrade under each fault: B-dot (Detumble-v0), the quaternion
PD (Pointing-v0) and the mode manager (Mission-v0), each on the same seeded episodes without a
fault and with one fault of each kind that applies to the task (probability 1, onset drawn
early in the episode), through :func:`agents.benchmark.benchmark` with a ``faults:`` override.

    python -m agents.fault_benchmark [--tasks detumble pointing mission] [--episodes 8]
                                     [--seed 0] [--no-progress]

Prints one Markdown table per task (docs/benchmark.md, "Under faults").
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from .benchmark import benchmark

ENV_IDS = {"detumble": "CubeSat/Detumble-v0", "pointing": "CubeSat/Pointing-v0",
           "mission": "CubeSat/Mission-v0"}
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


def run(task: str, episodes: int, seed: int, progress: bool) -> str:
    """The Markdown table of one task's cases."""
    cols = COLUMNS[task]
    lines = [f"{ENV_IDS[task]}, {AGENTS[task]}, {episodes} episodes (seeds {seed}.."
             f"{seed + episodes - 1}):", "",
             "| fault | success | failed | " + " | ".join(h for _, h in cols) + " |",
             "|---" * (3 + len(cols)) + "|"]
    for case, faults in CASES[task].items():
        kw = {} if faults is None else {"overrides": {"spacecraft": {"faults": faults}}}
        res = benchmark(ENV_IDS[task], [AGENTS[task]], episodes, seed, kw, progress=progress)
        row = next(iter(res["rows"].values()))
        lines.append(f"| {case} | {row['success_rate']:.0%} | {row['failed_rate']:.0%} | "
                     + " | ".join(_fmt(row.get(k)) for k, _ in cols) + " |")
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
    args = ap.parse_args(argv)
    if args.show_cases:
        print(json.dumps({t: CASES[t] for t in args.tasks}, indent=1))
    for task in args.tasks:
        print(run(task, args.episodes, args.seed, not args.no_progress), flush=True)
        print()


if __name__ == "__main__":
    main()
