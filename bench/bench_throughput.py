#!/usr/bin/env python
"""Environment throughput and the kernel floor, side by side in one process.

* single ``gym.make`` env: steps/s for each id, as a ratio to Gymnasium's CartPole-v1 measured
  in the same process, and simulated seconds per wall second;
* native vector env (``DetumbleVectorEnv`` / ``PointingVectorEnv``) and the SB3 adapter
  (``CubeSatSB3VecEnv``): env-steps/s at N = 1, 64, 1024, 8192 lanes (zero actions, episodes
  auto-reset), and simulated spacecraft-seconds per wall second;
* kernel floor: the full compiled control-period step (``BatchCore.step``: orbit, environment,
  actuators, sensors, estimator, reward) against a bare compiled RK4 of the rigid body + wheels
  alone (``dynamics.attitude_propagate``, the same number of 0.1 s substeps, same N): the ratio
  is what everything on top of the attitude physics costs. ``BatchCore`` runs its lanes in
  parallel threads from 64 lanes on; the bare RK4 is single-threaded.

    python bench/bench_throughput.py [--quick] [--seconds S] [--json PATH]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import cubesat_env  # noqa: F401  (registers the ids)
from cubesat_env import dynamics as D
from cubesat_env.envs.core import BatchCore
from cubesat_env.tasks import TASKS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import add_json_option, emit, progress_printer, seconds_per_call, with_resets  # noqa: E402  (bench/ helper)

IDS = {TASKS[t].env_id: TASKS[t].front_end(vector=True) for t in ("detumble", "pointing")}
LANES = (1, 64, 1024, 8192)


def calls_per_s(fn, seconds: float, min_calls: int = 2) -> float:
    """Calls of fn() per wall second, best of 3 blocks (each at least min_calls calls and about
    seconds / 3 long) after one warm-up call: the best block is the least disturbed by other
    processes on a shared machine."""
    fn()
    best = 0.0
    for _ in range(3):
        n, t0 = 0, time.perf_counter()
        while n < min_calls or time.perf_counter() - t0 < seconds / 3:
            fn()
            n += 1
        best = max(best, n / (time.perf_counter() - t0))
    return best


def single_env_rate(env_id: str, seconds: float) -> float:
    """gym.make(env_id) steps/s with a constant zero (CartPole: 0) action, auto-reset."""
    env = gym.make(env_id)
    env.reset(seed=0)
    a = 0 if env_id == "CartPole-v1" else np.zeros(env.action_space.shape, np.float32)

    def block():
        for _ in range(100):
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

    return 100 * calls_per_s(block, seconds, 1)


def vector_rate(env_id: str, n: int, seconds: float) -> float:
    venv = IDS[env_id](num_envs=n)
    venv.reset(seed=0)
    a = np.zeros((n, venv.single_action_space.shape[0]), np.float32)
    return n * calls_per_s(lambda: venv.step(a), seconds)


def sb3_rate(env_id: str, n: int, seconds: float) -> float | None:
    try:
        from cubesat_env.envs.sb3 import CubeSatSB3VecEnv
    except ImportError:  # stable-baselines3 not installed
        return None
    venv = CubeSatSB3VecEnv(env_id, num_envs=n, seed=0)
    venv.reset()
    a = np.zeros((n, venv.action_space.shape[0]), np.float32)
    return n * calls_per_s(lambda: venv.step(a), seconds)


def kernel_floor(env_id: str, n: int, seconds: float) -> tuple[float, float]:
    """(BatchCore.step control periods/s, bare RK4 periods/s) for n lanes."""
    spec = gym.make(env_id).unwrapped.task_spec
    core = BatchCore(spec, n)
    core.reset_lanes(np.arange(n), list(range(n)))
    act = np.zeros((n, core.act_dim))

    def core_step():
        core.step(act)
        done = np.flatnonzero(core.terminated | core.truncated)
        if done.size:
            core.reset_lanes(done, [None] * done.size)

    r_core = calls_per_s(core_step, seconds)
    st, p = core.state, core.params
    q, w, wr = st.q_bi.copy(), st.omega_bi_b.copy(), st.wheel_rate.copy()
    tau, u = np.zeros((n, 3)), np.zeros((n, p.wheel_axis_b.shape[1]))
    ok = np.ones(n, dtype=np.bool_)
    nsub, dt = spec.n_substeps, spec.physics_dt_s
    r_bare = calls_per_s(lambda: D.attitude_propagate(
        q, w, wr, p.inertia_b, p.inertia_rate_b, p.wheel_axis_b, p.wheel_inertia, tau, u, dt,
        D.RK4, nsub, ok), seconds)
    return r_core, r_bare


def lane_reset_s(env_id: str, n: int = 256) -> float:
    """Wall time of one lane's auto-reset [s] (BatchCore.reset_lanes of n lanes, unseeded,
    best of 3, per lane): Python work that a vector env adds once per episode and lane."""
    spec = gym.make(env_id).unwrapped.task_spec
    core = BatchCore(spec, n)
    lanes = np.arange(n)
    core.reset_lanes(lanes, list(range(n)))
    return seconds_per_call(lambda: core.reset_lanes(lanes, [None] * n), 0.3) / n


def run(quick: bool = False, seconds: float | None = None, progress: bool = True) -> dict:
    """All figures as a nested dict (rates in steps per wall second)."""
    sec = seconds if seconds is not None else (0.3 if quick else 1.0)
    say = progress_printer(progress)
    res: dict = {"seconds_per_figure": sec, "cartpole_steps_s": single_env_rate("CartPole-v1", sec),
                 "ids": {}}
    for env_id in IDS:
        period = gym.make(env_id).unwrapped.task_spec.control_period_s
        say(f"[throughput] {env_id} single env ...")
        spec = gym.make(env_id).unwrapped.task_spec
        d = {"control_period_s": period, "single_steps_s": single_env_rate(env_id, sec),
             "vector": {}, "sb3": {}, "floor": {}, "lane_reset_s": lane_reset_s(env_id),
             "episode_steps": spec.max_episode_s / period}
        for n in LANES:
            say(f"[throughput] {env_id} N = {n} ...")
            d["vector"][n] = vector_rate(env_id, n, sec)
            d["sb3"][n] = sb3_rate(env_id, n, sec)
            r_core, r_bare = kernel_floor(env_id, n, sec)
            d["floor"][n] = {"core_steps_s": r_core * n, "bare_rk4_steps_s": r_bare * n,
                             "ratio": r_bare / r_core}
        res["ids"][env_id] = d
    return res


def report(res: dict) -> str:
    cart = res["cartpole_steps_s"]
    out = [f"CartPole-v1 (gym.make, same process): {cart:,.0f} steps/s"]
    for env_id, d in res["ids"].items():
        p = d["control_period_s"]
        s = d["single_steps_s"]
        out.append(f"{env_id} (control period {p:g} s) single env: {s:,.0f} steps/s = "
                   f"{s / cart:.2f}x CartPole, {s * p:,.0f} simulated s per wall s")
        rs, ep = d["lane_reset_s"], d["episode_steps"]
        out.append(f"  {'N':>5} {'vector env-steps/s':>19} {'with resets':>12} "
                   f"{'SB3 env-steps/s':>16} {'sim s/wall s':>13} {'core steps/s':>13} "
                   f"{'bare RK4 steps/s':>17} {'core cost / bare':>16}")
        for n in d["vector"]:
            v, b, f = d["vector"][n], d["sb3"][n], d["floor"][n]
            sb3 = f"{b:>16,.0f}" if b is not None else f"{'n/a':>16}"
            out.append(f"  {n:>5} {v:>19,.0f} {with_resets(v, rs, ep):>12,.0f} {sb3} "
                       f"{v * p:>13,.0f} {f['core_steps_s']:>13,.0f} "
                       f"{f['bare_rk4_steps_s']:>17,.0f} {f['ratio']:>15.1f}x")
        out.append(f"  with resets: each lane's auto-reset ({rs * 1e6:.0f} us of Python) once per "
                   f"episode of {ep:,.0f} steps (the time limit; earlier ends reset more often)")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="0.3 s per figure instead of 1 s")
    ap.add_argument("--seconds", type=float, help="timing budget per figure [s]")
    add_json_option(ap)
    args = ap.parse_args(argv)
    if args.seconds is not None and not args.seconds > 0:
        ap.error("--seconds must be > 0")
    res = run(args.quick, args.seconds)
    return emit(res, report, args.json)


if __name__ == "__main__":
    sys.exit(main())
