"""Collect whole episodes of one env into arrays (for plots, benchmarks and rerun recordings).

    python -m agents.rollout --env detumble --seeds 0 1 --rerun detumble.rrd
    python -m agents.rollout --env pointing --seeds 0 --spawn

A rollout is a dict of arrays stacked over the T + 1 time points of an episode (the reset, then
every step), so that row t holds the state *after* action t:

* ``obs`` (T+1, O) float64: the observation returned by reset / step (normalised, -);
* ``action`` (T+1, A) float64: the action given to step t, in [-1, 1] of the actuator limits;
  NaN at t = 0;
* ``reward`` (T+1,) float64: the reward of step t; 0 at t = 0;
* every numeric ``info`` key, (T+1, ...) as found; nested dicts are flattened to "outer/inner"
  (``reward_terms/state``); booleans stay bool arrays; a key missing at some time is NaN there;
* ``meta``: a dict of strings and episode facts (below).

The info keys of the current envs (``cubesat_env.envs.core.BatchCore.info``), all true values:
``t_s`` (T+1,) time since the episode start [s]; ``q_bi`` (T+1, 4) attitude, scalar first, maps
ECI to body; ``omega_bi_b`` (T+1, 3) body rate [rad/s]; ``rate_deg_s`` (T+1,) its norm [deg/s];
``wheel_rate_rad_s`` (T+1, W) [rad/s]; ``r_i`` (T+1, 3) ECI position [m]; ``mag_b_t`` (T+1, 3)
geomagnetic field in body axes [T]; ``sun_hat_b`` (T+1, 3) unit vector to the Sun in body
axes [-]; ``sun_fraction`` (T+1,) visible fraction of the Sun [-]; ``reward_terms/state``,
``/effort``, ``/terminal`` (T+1,) [-]; ``success`` (T+1,) bool; ``power_w`` (T+1,) actuator
electrical power [W]. Pointing adds ``att_err_deg`` (T+1,) true error [deg]; ``q_ri`` (T+1, 4)
target attitude; ``wheel_torque_saturated``, ``wheel_speed_saturated`` (T+1, W) bool;
``star_tracker_valid`` (T+1,) bool, ``star_tracker_fixes`` (T+1,); with the "estimate" source
``est_att_err_deg`` (T+1,) [deg], ``est_att_3sigma_deg`` (T+1, 3) [deg], ``est_bias_rad_s``
(T+1, 3) [rad/s]. Detumble adds ``dipole_b_am2`` (T+1, 3) commanded dipole [A m^2],
``magnetometer_valid`` (T+1,) bool (and ``est_rate_err_deg_s`` with an estimator). Keys the env
adds later are stacked the same way.

``meta``: env_id, task, seed, observation_source, control_period_s, orbit (dict of the orbit
spec), spacecraft (name), spacecraft_size_m (3,) box edges [m] where known, agent (class name),
steps (T), episode_return, terminated, truncated, success (at the last step), stopped_early
(max_steps reached before the episode ended), and every string info value (``target``; a list
if it changed during the episode).
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import cubesat_env  # noqa: F401  (registers the env ids)
from cubesat_env.tasks import ENV_IDS, TASKS, env_id_arg

#: each task's own (untuned) baseline: name -> class, from the task registry
BASELINES = {t.default_baseline: t.baseline_class() for t in TASKS.values()}
#: task name -> its baseline's name
TASK_BASELINE = {t.name: t.default_baseline for t in TASKS.values()}


def flatten_info(info: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """One level of keys: nested dicts become "outer/inner"; values are left as they are."""
    flat: dict[str, Any] = {}
    for key, value in info.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten_info(value, prefix=f"{name}/"))
        else:
            flat[name] = value
    return flat


def _is_text(value: Any) -> bool:
    return isinstance(value, (str, bytes)) or (
        isinstance(value, np.ndarray) and value.dtype.kind in "USO")


def _stack(values: list[Any]) -> np.ndarray:
    """Stack per-step values of one key; a time point without the key becomes NaN (or False)."""
    present = [np.asarray(v) for v in values if v is not None]
    ref = present[0]
    if ref.dtype == np.bool_:
        fill = np.zeros(ref.shape, dtype=np.bool_)
        return np.stack([np.asarray(v, dtype=np.bool_) if v is not None else fill
                         for v in values])
    if len(present) < len(values):  # a missing entry needs a float array to hold NaN
        fill = np.full(ref.shape, np.nan)
        return np.stack([np.asarray(v, dtype=np.float64) if v is not None else fill
                         for v in values])
    return np.stack(present)


def _spec_of(env: gym.Env):
    spec = getattr(env.unwrapped, "task_spec", None)
    if spec is None:
        raise ValueError(f"{env!r} is not a cubesat_env environment (no unwrapped.task_spec)")
    return spec


def _box_size_m(spacecraft) -> np.ndarray | None:
    """Box edges (3,) [m] from the six facets of cubesat_env.disturbances.box_facets, if so."""
    cop = np.asarray(spacecraft.facets.cop_b)
    normal = np.asarray(spacecraft.facets.normal_b)
    if cop.shape != (6, 3) or not np.allclose(normal, np.kron(np.eye(3), [[1], [-1]])):
        return None
    return np.array([cop[2 * a, a] - cop[2 * a + 1, a] for a in range(3)])


def collect_episode(env: gym.Env, agent, seed: int | None, options: dict | None = None,
                    max_steps: int | None = None, agent_name: str | None = None
                    ) -> dict[str, Any]:
    """Run one episode of a single env with ``agent.predict`` (SB3 signature); see the module
    docstring for the keys. max_steps stops the episode early (meta["stopped_early"]).

    env: ``gym.make("CubeSat/...")`` or its ``.unwrapped``. Returns arrays over T + 1 times.
    """
    if not hasattr(agent, "predict"):
        raise ValueError(f"agent {agent!r} has no predict(obs, state, episode_start, "
                         "deterministic) method")
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"max_steps must be >= 1 or None, got {max_steps}")
    spec = _spec_of(env)
    act_shape = env.action_space.shape
    obs, info = env.reset(seed=seed, options=options)
    obs_list = [np.asarray(obs, dtype=np.float64)]
    act_list = [np.full(act_shape, np.nan)]
    rew_list = [0.0]
    infos = [flatten_info(info)]
    state, episode_start = None, np.array([True])
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated) and (max_steps is None or steps < max_steps):
        action, state = agent.predict(obs, state=state, episode_start=episode_start,
                                      deterministic=True)
        action = np.asarray(action, dtype=np.float64).reshape(act_shape)
        episode_start = np.array([False])
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        obs_list.append(np.asarray(obs, dtype=np.float64))
        act_list.append(action)
        rew_list.append(float(reward))
        infos.append(flatten_info(info))

    rollout: dict[str, Any] = {"obs": np.stack(obs_list), "action": np.stack(act_list),
                               "reward": np.asarray(rew_list)}
    keys = list(dict.fromkeys(k for d in infos for k in d))
    text: dict[str, Any] = {}
    for key in keys:
        values = [d.get(key) for d in infos]
        if any(_is_text(v) for v in values if v is not None):
            distinct = list(dict.fromkeys(str(v) for v in values if v is not None))
            text[key] = distinct[0] if len(distinct) == 1 else [str(v) for v in values]
            continue
        try:
            rollout[key] = _stack(values)
        except (TypeError, ValueError):  # ragged or non-numeric: keep out of the arrays
            text[key] = values
    env_spec = getattr(env, "spec", None) or getattr(env.unwrapped, "spec", None)
    size = _box_size_m(spec.spacecraft)
    rollout["meta"] = {
        "env_id": env_spec.id if env_spec is not None else None,
        "task": spec.task,
        "seed": seed,
        "observation_source": spec.observation_source,
        "control_period_s": float(spec.control_period_s),
        "orbit": dataclasses.asdict(spec.orbit),
        "spacecraft": spec.spacecraft.name,
        **({"spacecraft_size_m": size} if size is not None else {}),
        "agent": agent_name or type(agent).__name__,
        "steps": steps,
        "episode_return": float(np.sum(rew_list)),
        "terminated": bool(terminated),
        "truncated": bool(truncated),
        "success": bool(infos[-1].get("success", False)),
        "stopped_early": not (terminated or truncated),
        **text,
    }
    return rollout


def make_agent(agent: Any, spec) -> Any:
    """An agent object: given one (has predict), a baseline name ("bdot", "pd"), a class or
    factory called with the env's task spec, or None for the task's classical baseline."""
    if agent is None:
        agent = TASK_BASELINE[spec.task]
    if isinstance(agent, str):
        if agent not in BASELINES:
            raise ValueError(f"unknown baseline {agent!r}; known: {sorted(BASELINES)}")
        if TASK_BASELINE[spec.task] != agent:
            raise ValueError(f"baseline {agent!r} does not act on the {spec.task} task")
        agent = BASELINES[agent]
    if isinstance(agent, type) or (callable(agent) and not hasattr(agent, "predict")):
        agent = agent(spec)
    return agent


def collect_episodes(env_id: str, agent: Any, seeds: Iterable[int | None],
                     env_kwargs: dict | None = None, options: dict | None = None,
                     max_steps: int | None = None, progress: bool = False
                     ) -> list[dict[str, Any]]:
    """One rollout per seed on one ``gym.make(env_id, **env_kwargs)``; agent as for
    :func:`make_agent`."""
    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        agent = make_agent(agent, _spec_of(env))
        seeds = list(seeds)
        it: Iterable = seeds
        if progress:
            from tqdm.auto import tqdm

            it = tqdm(seeds, desc=f"{env_id} episodes", unit="episode")
        return [collect_episode(env, agent, s, options=options, max_steps=max_steps)
                for s in it]
    finally:
        env.close()


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] + "\n\n" +
                                 __doc__.split("\n\n")[1],
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--env", default=ENV_IDS[0], type=env_id_arg, choices=ENV_IDS,
                    help="env id or task name (default %(default)s)")
    ap.add_argument("--agent", default=None, choices=sorted(BASELINES),
                    help="classical baseline (default: the env's own)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="one episode per seed")
    ap.add_argument("--max-steps", type=int, default=None, help="stop episodes after N steps")
    ap.add_argument("--observation-source", default=None, choices=["estimate", "sensors", "truth"])
    ap.add_argument("--spacecraft", default="3U", help='"1U", "3U", "6U" or a YAML path')
    ap.add_argument("--rerun", metavar="PATH", default=None, help="write a rerun .rrd recording")
    ap.add_argument("--spawn", action="store_true", help="stream to a new rerun viewer")
    args = ap.parse_args(argv)
    if args.max_steps is not None and args.max_steps < 1:
        ap.error("--max-steps must be >= 1")
    if args.rerun is not None and not args.rerun.endswith(".rrd"):
        ap.error("--rerun PATH must end in .rrd")
    env_kwargs = {"spacecraft": args.spacecraft, "observation_source": args.observation_source}
    rollouts = collect_episodes(args.env, args.agent, args.seeds, env_kwargs=env_kwargs,
                                max_steps=args.max_steps, progress=True)
    for r in rollouts:
        m = r["meta"]
        final = (f"final error {r['att_err_deg'][-1]:.3f} deg" if "att_err_deg" in r else
                 f"final rate {r['rate_deg_s'][-1]:.3f} deg/s")
        print(f"seed {m['seed']}: {m['steps']} steps, {r['t_s'][-1]:.0f} s, success "
              f"{m['success']}, return {m['episode_return']:.2f}, {final}")
    if args.rerun or args.spawn:
        from cubesat_env.viz.rerun_log import record

        path = record(rollouts, path=args.rerun, spawn=args.spawn)
        if path:
            print(f"rerun recording: {path}  (open it with: rerun {path})")


if __name__ == "__main__":
    main()
