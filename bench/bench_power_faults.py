#!/usr/bin/env python
"""Cost of the power and fault stages (Python, around the compiled step): env steps/s of the
default env, with the power stage on, and with faults configured (a permanent coil fault and a
gyro jump drawn late, so the per-step check runs and no parameter is rewritten), side by side
in one process, for the single env and a vector env.

    python bench/bench_power_faults.py [--lanes N ...] [--seconds S] [--ids ID ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from cubesat_env.tasks import TASKS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_throughput import calls_per_s  # noqa: E402  (bench/ helper)

IDS = {TASKS[t].env_id: TASKS[t].front_end(vector=True)
       for t in ("detumble", "pointing", "mission")}
FAULTS = {"gyro_bias_jump": {"probability": 1.0, "onset_s": 1e6, "magnitude_deg_s": 0.1},
          "sensor_dropout": {"probability": 1.0, "onset_s": 1e6, "duration_s": 10,
                             "sensor": "gyro"}}
VARIANTS = {"default": {},
            "power on": {"task": {"power": {"enabled": True}}},
            "faults": {"spacecraft": {"faults": FAULTS}},
            "power + faults": {"task": {"power": {"enabled": True}},
                               "spacecraft": {"faults": FAULTS}}}


def rate(cls, lanes: int, overrides: dict, seconds: float) -> float:
    """Lane-steps per second of one variant."""
    env = cls(num_envs=lanes, overrides={**overrides, "task": {
        **overrides.get("task", {}), "max_episode_s": 1e6}})
    env.reset(seed=0)
    act = np.zeros((lanes, env.single_action_space.shape[0]))
    return lanes * calls_per_s(lambda: env.step(act), seconds)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lanes", type=int, nargs="+", default=[1, 16])
    ap.add_argument("--seconds", type=float, default=3.0, help="timing window per variant")
    ap.add_argument("--ids", nargs="+", default=list(IDS), choices=list(IDS))
    args = ap.parse_args(argv)
    print("| env | lanes | " + " | ".join(VARIANTS) + " | ratios to default |")
    print("|---" * (3 + len(VARIANTS)) + "|")
    for env_id in args.ids:
        for n in args.lanes:
            r = {k: rate(IDS[env_id], n, v, args.seconds) for k, v in VARIANTS.items()}
            ratios = " / ".join(f"{r[k] / r['default']:.2f}" for k in list(VARIANTS)[1:])
            print(f"| {env_id} | {n} | " + " | ".join(f"{x:,.0f}" for x in r.values())
                  + f" | {ratios} |", flush=True)


if __name__ == "__main__":
    main()
