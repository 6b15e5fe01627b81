"""Evaluate an agent on K seeded episodes of a task (all lanes of one native vector env).

    python -m agents.evaluate --env detumble --agent bdot --episodes 100
    python -m agents.evaluate --env pointing --agent pd --episodes 100

Detumble: success rate, median / 95th-percentile time to |omega| < the success threshold (in
orbits, the dwell excluded). Pointing: settle time (start of the first period in which the true
error stayed below the threshold for the dwell), steady-state error (median of the true error
over that settling dwell), final error (median over the episode's last dwell), success rate.
The loop and the exact definitions are those of agents.benchmark and agents.metrics
(docs/agents_benchmark.md), which also compares several agents.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from cubesat_env.tasks import ENV_IDS, env_id_arg

from .benchmark import DEFAULT_AGENT, ENVS, _stat, make_agent, run_episodes, task_of


def evaluate(env_id: str, episodes: int, seed: int = 0, agent=None, **env_kwargs) -> dict:
    """Run one episode per lane (episode k: seed + k) with the shared benchmark loop
    (:func:`agents.benchmark.run_episodes`); agent: an object with SB3 ``predict`` (default:
    the task's classical controller; a name such as "pd_tuned" is built with
    :func:`agents.benchmark.make_agent`). Returns summary figures: episodes, success_rate,
    env_steps_per_s, orbit_period_s [s], and detumble_orbits_median / _p95 (successful
    episodes) or settle_s_median / _p95 [s] (settled episodes) and
    steady_state_err_deg_median / _p95 [deg] (settled episodes) and final_err_deg_median /
    _p95 [deg] (every episode)."""
    task = task_of(env_id)
    venv = ENVS[env_id][1](num_envs=episodes, **env_kwargs)
    if agent is None or isinstance(agent, str):
        agent = make_agent(agent or DEFAULT_AGENT[task], env_id, venv.core.spec)[1]
    res = run_episodes(env_id, agent, episodes, seed, venv=venv)
    out = {"episodes": episodes, "success_rate": float(np.mean(res["success"])),
           "env_steps_per_s": float(res["env_steps_per_s"]),
           "orbit_period_s": float(res["orbit_period_s"])}

    if task == "detumble":
        t = res["detumble_orbits"]
        out.update(detumble_orbits_median=_stat(t, "median"), detumble_orbits_p95=_stat(t, "p95"))
    else:
        ss = res["steady_state_err_deg"]
        out.update(settle_s_median=_stat(res["settle_s"], "median"),
                   settle_s_p95=_stat(res["settle_s"], "p95"),
                   steady_state_err_deg_median=_stat(ss, "median"),
                   steady_state_err_deg_p95=_stat(ss, "p95"),
                   final_err_deg_median=_stat(res["final_err_deg"], "median"),
                   final_err_deg_p95=_stat(res["final_err_deg"], "p95"))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--env", default=ENV_IDS[0], type=env_id_arg, choices=sorted(ENVS),
                    help="env id or task name (default %(default)s)")
    ap.add_argument("--agent", default=None, choices=sorted(DEFAULT_AGENT.values()),
                    help="baseline (default: the env's classical controller)")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--observation-source", default=None, choices=["estimate", "sensors", "truth"])
    args = ap.parse_args(argv)
    if args.agent is not None and args.agent != DEFAULT_AGENT[ENVS[args.env][0]]:
        sys.exit(f"agent {args.agent!r} does not act on {args.env}")
    agent = args.agent or DEFAULT_AGENT[ENVS[args.env][0]]
    print(f"{args.env}: {agent} agent, {args.episodes} seeded episodes (seed {args.seed}), "
          f"observation source {args.observation_source or 'the task default'}")
    res = evaluate(args.env, args.episodes, args.seed,
                   observation_source=args.observation_source)
    width = max(len(k) for k in res)
    for k, v in res.items():
        print(f"{k:<{width}}  {v:.4g}" if isinstance(v, float) else f"{k:<{width}}  {v}")


if __name__ == "__main__":
    main()
