"""bench/bench_training.py: the time-to-solve loop evaluates the run's last rollout and counts
CPU time (a tiny PPO run; the figures themselves are the benchmark's, not a test's)."""

from __future__ import annotations

import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "bench"))
import bench_training as bt  # noqa: E402

TINY = {"n_envs": 4, "n_steps": 32, "batch_size": 64, "n_epochs": 1}


def test_last_rollout_is_evaluated_and_cpu_counted():
    # 256 steps in rollouts of 128, evaluations every 1e9 steps: before the fix the run ended
    # with no evaluation at all (a run solved at its last rollout, as the v1 default at 3.01M
    # steps, was reported unsolved)
    r = bt.train_to_solve(TINY, seed=0, target=0.01, eval_every=10**9, eval_seed=0,
                          eval_episodes=2, max_steps=256, label="tiny")
    assert [e["steps"] for e in r["evals"]] == [256]
    assert r["steps"] == 256 and not r["solved"] and math.isnan(r["cpu_to_solve_s"])
    # the process's CPU seconds outside the evaluation: positive, and at most what all cores
    # could give in the training wall time (plus the clock's resolution)
    assert 0.0 < r["cpu_s"] <= r["wall_s"] * os.cpu_count() + 0.05
    assert 0.0 < r["env_share"] < 1.0 and 0.0 < r["train_share"] < 1.0


def test_summary_reports_cpu_and_the_ratio():
    rows = [{"config": c, "solved": True, "steps_to_solve": s, "wall_to_solve_s": w,
             "cpu_to_solve_s": w / 4, "steps_per_s": s / w, "env_share": 0.3,
             "train_share": 0.5} for c, s, w in (("v1", 3e6, 600.0), ("v1", 2e6, 400.0),
                                                 ("new", 1e6, 200.0), ("new", 1e6, 100.0))]
    out = bt.summary(rows, ["v1", "new"])
    assert "CPU to solve [s]" in out.splitlines()[0]
    assert "| v1 | 2/2 | 2.5e+06 (2e+06-3e+06) | 500 (400-600) | 125 (100-150) |" in out
    assert "wall-time-to-solve ratio v1 / new (medians): 3.33" in out
