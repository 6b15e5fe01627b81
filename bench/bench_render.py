#!/usr/bin/env python
"""Rendering cost against stepping, side by side in one process, for each id.

* env steps/s of ``gym.make(id)`` (zero actions, auto-reset), and the same env's
  ``render()`` frames/s (``render_mode="rgb_array"``; the frame of cubesat_env.viz.frame);
* an episode of ``--steps`` steps recorded with ``gymnasium.wrappers.RecordVideo``: wall time
  of stepping alone, of stepping + render() each step, and of the whole recording (moviepy's
  h264 encoding included), so the share of each is visible.

    python bench/bench_render.py [--seconds S] [--steps N] [--ids ID ...]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import cubesat_env  # noqa: F401  (registers the ids)
from cubesat_env.tasks import TASKS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_throughput import calls_per_s  # noqa: E402  (bench/ helper)

IDS = tuple(TASKS[t].env_id for t in ("detumble", "pointing", "mission"))


def rates(env_id: str, seconds: float) -> tuple[float, float]:
    """(env steps/s, render() frames/s) of one gym.make env."""
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)

    def steps():
        for _ in range(50):
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()

    return 50 * calls_per_s(steps, seconds, 1), calls_per_s(env.render, seconds)


def episode(env_id: str, steps: int) -> dict[str, float]:
    """Wall times [s] of one episode of `steps` steps: stepping, + render(), RecordVideo."""
    out = {}
    a = None
    for what in ("step", "render", "video"):
        env = gym.make(env_id, render_mode="rgb_array", max_episode_steps=steps)
        with tempfile.TemporaryDirectory() as tmp:
            if what == "video":
                env = gym.wrappers.RecordVideo(env, tmp, episode_trigger=lambda e: True)
            env.reset(seed=0)
            a = np.zeros(env.action_space.shape, np.float32)
            t0 = time.perf_counter()
            done = False
            while not done:
                _, _, te, tr, _ = env.step(a)
                done = te or tr
                if what == "render":
                    env.render()
            env.close()  # RecordVideo writes the file here
            out[what] = time.perf_counter() - t0
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=1.0, help="timing budget per rate [s]")
    ap.add_argument("--steps", type=int, default=200, help="steps of the recorded episode")
    ap.add_argument("--ids", nargs="+", default=list(IDS), choices=IDS, metavar="ID")
    args = ap.parse_args(argv)
    if not args.seconds > 0 or args.steps < 1:
        ap.error("--seconds must be > 0 and --steps >= 1")
    for env_id in args.ids:
        print(f"[render] {env_id} ...", file=sys.stderr, flush=True)
        s, f = rates(env_id, args.seconds)
        e = episode(env_id, args.steps)
        print(f"{env_id}: {s:,.0f} env steps/s, {f:,.0f} frames/s (render {s / f:.1f}x a step); "
              f"episode of {args.steps} steps: stepping {e['step']:.2f} s, + render() "
              f"{e['render']:.2f} s, RecordVideo {e['video']:.2f} s (render "
              f"{(e['render'] - e['step']) / e['video']:.0%}, encoding "
              f"{(e['video'] - e['render']) / e['video']:.0%} of the recording)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
