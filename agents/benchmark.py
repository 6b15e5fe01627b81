"""Benchmark agents (baselines and trained runs) on the same K seeded initial conditions.

    python -m agents.benchmark --env detumble --agents bdot runs/ppo_detumble \\
        --episodes 100 --seed 0 --out runs/benchmark/detumble
    python -m agents.benchmark --env pointing --agents pd --episodes 100

(``--env``: an env id of :mod:`cubesat_env.tasks` or its task's name.)

Every agent runs one episode per lane of a fresh native vector env reset with seed S, so lane k
(episode k) starts from the initial condition of a single env reset with seed S + k, identical
for all agents. Metrics come from the true state (the vector env's info arrays and the core's
state, read-only), never from the observation the agent sees. Definitions
(docs/agents_benchmark.md):

detumble
  success_rate             episodes ending in success (true rate < success_rate_deg_s held for
                           success_dwell_s), fraction
  detumble_s / _orbits     settle time of the true rate (agents.metrics; median and p95)
  dipole_effort            mean over control steps and coils of clip(action)^2, in [0, 1]
  mtq_energy_j             magnetorquer electrical energy over the episode [J]
pointing
  success_rate             episodes whose true error stayed below success_error_deg for
                           success_dwell_s at least once, fraction
  settle_s                 settle time of the true error: start of its first dwell [s]
  steady_state_err_deg     median true error over the settling dwell [deg] (settled episodes)
  final_err_deg            median true error over the episode's last dwell [deg]
  overshoot_deg            largest true error from its first entry into the threshold to the
                           end of the settling dwell [deg] (settled episodes)
  peak_wheel_momentum_nms  max over time of |sum_j J_j wheel_rate_j axis_j| [N m s]
  torque_effort            mean over control steps and wheels of clip(action)^2, in [0, 1]
  torque_impulse_nms       integral of |commanded wheel torque in body axes| dt [N m s]
  wheel_energy_j           electrical energy over the episode [J] (the mission: wheels + coils)

The time, steady-state, overshoot and energy definitions live in agents.metrics, the same for
every task. With --front, the classical family (B-dot over its gains, the PD over its
bandwidths, from configs/baselines/tuned.yaml) also runs on the same seeds and the table adds
its time-versus-energy Pareto front and where each agent sits (OUT/front.png).

Writes OUT/benchmark.csv, OUT/benchmark.md (one row per agent), OUT/episodes.csv (one row per
agent and episode), OUT/distributions.png and OUT/examples.png; with --rerun, a rerun recording
of single-env rollouts of the first --examples seeds.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import os
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cubesat_env.constants import MU_EARTH_M3_S2, WGS84_A_M
from cubesat_env.envs.spec import TaskConfig
from cubesat_env.tasks import ENV_IDS, TASKS, env_id_arg

from . import baselines, metrics

#: env id -> (task, vector env class, single env class)
#: (the registry's front ends, cubesat_env.tasks)
ENVS: dict[str, tuple[str, type, type]] = {
    t.env_id: (t.name, t.front_end(vector=True), t.front_end()) for t in TASKS.values()}

#: baseline name -> (class name in agents.baselines, tasks it acts on), from the tasks'
#: declared baselines ("<family>_tuned": parameters from configs/baselines/tuned.yaml)
BASELINES: dict[str, tuple[str, tuple[str, ...]]] = {}
for _t in TASKS.values():
    for _name, _path in _t.baselines.items():
        _cls = _path.rpartition(":")[2]
        BASELINES[_name] = (_cls, BASELINES.get(_name, (_cls, ()))[1] + (_t.name,))
del _t, _name, _path, _cls

#: the default agent of each task (its first declared baseline)
DEFAULT_AGENT = {t.name: t.default_baseline for t in TASKS.values()}


def reference_baseline(task: str, tuned: str | Path | None = None) -> str:
    """The classical agent an RL agent is compared with: the task's baseline tuned on the
    tuning seeds ("<family>_tuned") where the tuned YAML holds that family, else the
    default-parameter baseline."""
    from .tune import load_tuned
    name = DEFAULT_AGENT[task]
    try:
        data = load_tuned(tuned)
    except (OSError, ValueError):
        return name
    return f"{name}_tuned" if "params" in (data.get(name) or {}) else name

#: summary columns per task: (key, header in the Markdown table, format)
COLUMNS: dict[str, list[tuple[str, str, str]]] = {
    "detumble": [
        ("success_rate", "success", "{:.0%}"),
        ("detumble_orbits_median", "t median [orbits]", "{:.3f}"),
        ("detumble_orbits_p95", "t p95 [orbits]", "{:.3f}"),
        ("detumble_s_median", "t median [s]", "{:.0f}"),
        ("detumble_s_p95", "t p95 [s]", "{:.0f}"),
        ("dipole_effort_mean", "dipole effort", "{:.3f}"),
        ("mtq_energy_j_median", "energy median [J]", "{:.1f}"),
        ("mtq_energy_j_p95", "energy p95 [J]", "{:.1f}"),
    ],
    "pointing": [
        ("success_rate", "settled", "{:.0%}"),
        ("settle_s_median", "settle median [s]", "{:.0f}"),
        ("settle_s_p95", "settle p95 [s]", "{:.0f}"),
        ("steady_state_err_deg_median", "ss err median [deg]", "{:.3g}"),
        ("steady_state_err_deg_p95", "ss err p95 [deg]", "{:.3g}"),
        ("final_err_deg_median", "final err median [deg]", "{:.3g}"),
        ("overshoot_deg_median", "overshoot median [deg]", "{:.3g}"),
        ("overshoot_deg_p95", "overshoot p95 [deg]", "{:.3g}"),
        ("peak_wheel_momentum_nms_p95", "peak H_w p95 [N m s]", "{:.2e}"),
        ("torque_effort_mean", "torque effort", "{:.2e}"),
        ("torque_impulse_nms_median", "torque impulse median [N m s]", "{:.2e}"),
        ("wheel_energy_j_median", "energy median [J]", "{:.3g}"),
    ],
}

#: per-episode metrics summarised with median / p95 (and mean / max where listed)
COLUMNS["mission"] = COLUMNS["pointing"]  # the mission ends at the pointing success
# the ground target's own metrics (visibility, acquisition): agents.ground_benchmark
COLUMNS["ground_target"] = COLUMNS["pointing"]

EPISODE_KEYS = {
    "detumble": ["detumble_s", "detumble_orbits", "dipole_effort", "mtq_energy_j"],
    "pointing": ["settle_s", "steady_state_err_deg", "final_err_deg", "overshoot_deg",
                 "peak_wheel_momentum_nms",
                 "torque_effort", "torque_impulse_nms", "wheel_energy_j"],
}
EPISODE_KEYS["mission"] = EPISODE_KEYS["pointing"]
EPISODE_KEYS["ground_target"] = EPISODE_KEYS["pointing"]


def orbit_period_s(spec: TaskConfig) -> float:
    """Circular-orbit period at the configured altitude [s] (the unit of detumble orbits)."""
    a = WGS84_A_M + spec.orbit.alt_km * 1e3
    return float(2 * np.pi / np.sqrt(MU_EARTH_M3_S2 / a**3))


# ------------------------------------------------------------------------------- agents
def task_of(env_id: str) -> str:
    if env_id not in ENVS:
        raise ValueError(f"unknown env {env_id!r}; valid: {sorted(ENVS)}")
    return ENVS[env_id][0]


def baseline_names(env_id: str) -> list[str]:
    """The baseline agent names that act on env_id (and exist in agents.baselines)."""
    task = task_of(env_id)
    return [n for n, (cls, tasks) in BASELINES.items()
            if task in tasks and hasattr(baselines, cls)]


def make_agent(name_or_path: Any, env_id: str, spec: TaskConfig,
               tuned: str | Path | None = None) -> tuple[str, Any]:
    """(display name, agent with SB3 predict) for a baseline name, a trained-run path or an
    object with ``predict`` (its ``name`` attribute, else its class name, is the label).
    "<family>_tuned" baselines take their parameters from the tuned YAML ``tuned`` (default
    configs/baselines/tuned.yaml, written by ``python -m agents.tune``).

    Trained runs load through ``agents.rl.load_agent`` (imported only here); their ``env_id``
    must equal env_id."""
    if hasattr(name_or_path, "predict"):
        agent = name_or_path
        _check_env_id(agent, env_id, getattr(agent, "name", type(agent).__name__))
        return str(getattr(agent, "name", type(agent).__name__)), agent
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise ValueError(f"agent must be a name, a path or an object with predict(), got "
                         f"{name_or_path!r}")
    name = str(name_or_path)
    valid = baseline_names(env_id)
    if name in BASELINES and name in valid:
        kwargs: dict[str, Any] = {}
        if name.endswith("_tuned"):
            from .tune import tuned_params

            kwargs = tuned_params(name[:-len("_tuned")], tuned)
        return name, getattr(baselines, BASELINES[name][0])(spec, **kwargs)
    if name in BASELINES and hasattr(baselines, BASELINES[name][0]):
        raise ValueError(f"agent {name!r} does not act on {env_id}; valid choices: "
                         f"{valid} or a path to a trained run")
    if not os.path.exists(name):
        raise ValueError(f"unknown agent {name!r} for {env_id}: not a baseline and no such "
                         f"path; valid choices: {valid} or a path to a trained run "
                         "(its folder or model file)")
    from .rl import load_agent  # the RL stack (torch) only when a run is benchmarked

    agent = load_agent(name)
    label = str(getattr(agent, "name", Path(name).stem))
    _check_env_id(agent, env_id, label)
    return label, agent


def agent_env_kwargs(agent: Any, env_kwargs: dict | None) -> dict:
    """The env kwargs an agent is evaluated with: the benchmark's, plus what a trained run's
    policy needs to observe what it was trained on (its ``env_kwargs``' observation source
    and its ``overrides.task.obs_*`` switches, e.g. ``obs_last_action``) where the benchmark
    does not set them. Everything else of the run's env (spacecraft, orbit, reward weights)
    is not taken: every agent flies the benchmark's spacecraft on the same seeds, and the
    metrics are of the true state, not the reward."""
    out = copy.deepcopy(env_kwargs or {})
    own = getattr(agent, "env_kwargs", None)
    if not isinstance(own, dict):
        return out
    if "observation_source" in own and "observation_source" not in out:
        out["observation_source"] = own["observation_source"]
    task = ((own.get("overrides") or {}).get("task") or {})
    switches = {k: v for k, v in task.items() if k.startswith("obs_")}
    if switches:
        mine = out.setdefault("overrides", {}).setdefault("task", {})
        for k, v in switches.items():
            mine.setdefault(k, v)
    return out


def _check_env_id(agent: Any, env_id: str, label: str) -> None:
    agent_env = getattr(agent, "env_id", None)
    if agent_env is not None and agent_env != env_id:
        raise ValueError(f"agent {label!r} was trained on {agent_env}, not {env_id}")


def _check_episodes(episodes: Any) -> None:
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")


def _unique(labels: list[str]) -> list[str]:
    out: list[str] = []
    for lab in labels:
        cand, i = lab, 2
        while cand in out:
            cand, i = f"{lab}-{i}", i + 1
        out.append(cand)
    return out


# ------------------------------------------------------------------------------- the loop
def run_episodes(env_id: str, agent: Any, episodes: int, seed: int = 0,
                 env_kwargs: dict | None = None, progress: bool = False,
                 desc: str | None = None, venv: Any = None) -> dict[str, Any]:
    """Run one episode per lane of a native vector env reset with ``seed`` (lane k: seed + k).

    agent: an object with SB3 ``predict`` or a baseline name ("bdot", "pd"); env_kwargs: the
    env's keyword arguments; venv: an already built vector env of ``episodes`` lanes (else
    one is built). Returns per-episode metric arrays (shape (episodes,), NaN where undefined;
    see the module docstring) and the histories ``t_s`` (T+1, N) [s], ``rate_deg_s``
    (T+1, N) and, pointing, ``att_err_deg`` (T+1, N): row 0 is the reset, row i the end of
    control step i; ``steps`` (N,) is the number of steps of each episode (rows beyond are
    the next, autoreset, episode and not part of any metric).
    """
    task, vec_cls = task_of(env_id), ENVS[env_id][1]
    _check_episodes(episodes)
    if venv is None:
        venv = vec_cls(num_envs=int(episodes), **(env_kwargs or {}))
    elif venv.num_envs != episodes:
        raise ValueError(f"venv has {venv.num_envs} lanes, need {episodes}")
    core, spec = venv.core, venv.core.spec
    if isinstance(agent, str):
        agent = make_agent(agent, env_id, spec)[1]
    n, period = int(episodes), spec.control_period_s
    pointing = task in ("pointing", "mission", "ground_target")
    if pointing:
        w = spec.spacecraft.wheels
        axes = np.asarray(w.axes_b, dtype=np.float64)  # (W, 3)
        j_w = np.broadcast_to(np.asarray(w.inertia_kgm2, float), (axes.shape[0],))
        u_max = np.broadcast_to(np.asarray(w.max_torque_nm, float), (axes.shape[0],))

        def momentum() -> np.ndarray:  # |H_wheels| in body axes [N m s], (N,)
            return np.linalg.norm((core.state.wheel_rate * j_w) @ axes, axis=1)

    obs, info = venv.reset(seed=int(seed))
    t_h, rate_h = [info["t_s"]], [info["rate_deg_s"]]
    err_h = [info["att_err_deg"]] if pointing else []
    mom_h = [momentum()] if pointing else []
    succ_h, power_h, effort_h, torque_h, reward_h = [], [], [], [], []
    done = np.zeros(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    failed = np.zeros(n, dtype=bool)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=int(math.ceil(spec.max_episode_s / period)), desc=desc or "episodes",
                   unit="step", leave=False, file=sys.stderr)
    t0 = time.perf_counter()
    state, start, ended_prev = None, np.ones(n, dtype=bool), np.zeros(n, dtype=bool)
    while not done.all():
        action, state = agent.predict(obs, state=state, episode_start=start,
                                      deterministic=True)
        action = np.asarray(action, dtype=np.float64).reshape(n, core.act_dim)
        obs, reward, term, trunc, info = venv.step(action)
        # obs of a lane that ended at the previous step is its next episode's first one
        start, ended_prev = ended_prev, term | trunc
        a = np.clip(action, -1.0, 1.0)
        t_h.append(info["t_s"])
        rate_h.append(info["rate_deg_s"])
        succ_h.append(info["success"])
        power_h.append(np.array(info["power_w"]) if "power_w" in info else core.power_w.copy())
        effort_h.append(np.mean(a * a, axis=1))
        reward_h.append(reward)
        if pointing:
            err_h.append(info["att_err_deg"])
            mom_h.append(momentum())
            nw = axes.shape[0]  # the mission's action also carries the coils after the wheels
            torque_h.append(np.linalg.norm((a[:, :nw] * u_max) @ axes, axis=1))
        alive = ~done
        steps[alive] += 1
        ended = (term | trunc) & alive
        # failure: terminated without success (pointing and the ground target terminate only
        # on failure; detumble and the mission also terminate on success)
        ends_on_failure_only = task in ("pointing", "ground_target")
        failed[ended] = term[ended] & (ends_on_failure_only | ~info["success"][ended])
        done |= ended
        if bar is not None:
            bar.update(1)
            bar.set_postfix(done=f"{int(done.sum())}/{n}", refresh=False)
    wall = time.perf_counter() - t0
    if bar is not None:
        bar.close()

    t = np.array(t_h)  # (T+1, N)
    n_steps = t.shape[0] - 1
    rows = np.arange(n_steps + 1)[:, None]
    live = (rows >= 1) & (rows <= steps)  # the episode's step rows
    lane = np.arange(n)
    t_end = t[steps, lane]
    success = np.array(succ_h)[steps - 1, lane]
    dwell = spec.params["success_dwell_s"]
    power = np.array(power_h)  # (T, N): row i-1 = control period i

    def per_step_sum(hist: list[np.ndarray]) -> np.ndarray:
        h = np.vstack([np.zeros((1, n)), np.array(hist)])
        return np.where(live, h, 0.0).sum(axis=0)

    def episode(k: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = steps[k] + 1
        return t[:m, k], x[:m, k]

    rate = np.array(rate_h)
    res: dict[str, Any] = {
        "task": task, "env_id": env_id, "episodes": n, "seed": int(seed),
        "seeds": int(seed) + lane, "orbit_period_s": orbit_period_s(spec),
        "control_period_s": period, "success_dwell_s": dwell, "wall_s": wall,
        "env_steps_per_s": n_steps * n / wall if wall > 0 else np.nan,
        "steps": steps, "t_end_s": t_end, "success": success, "failed": failed,
        "return": per_step_sum(reward_h),
        "t_s": t, "rate_deg_s": rate,
    }
    effort = per_step_sum(effort_h) / steps
    energy = np.array([metrics.energy_j(power[:steps[k], k], period) for k in lane])
    if not pointing:
        thr = spec.params["success_rate_deg_s"]
        t_det = np.array([metrics.settle_time_s(*episode(k, rate), thr, dwell) for k in lane])
        res.update(detumble_s=t_det, detumble_orbits=t_det / res["orbit_period_s"],
                   dipole_effort=effort, mtq_energy_j=energy, threshold=thr)
        return res
    err = np.array(err_h)  # (T+1, N), row 0 = reset
    thr = spec.params["success_error_deg"]
    per = {name: np.array([fn(*episode(k, err)) for k in lane]) for name, fn in (
        ("settle_s", lambda a, b: metrics.settle_time_s(a, b, thr, dwell)),
        ("steady_state_err_deg", lambda a, b: metrics.steady_state(a, b, thr, dwell)),
        ("final_err_deg", lambda a, b: metrics.final_value(a, b, dwell)),
        ("overshoot_deg", lambda a, b: metrics.overshoot(a, b, thr, dwell)))}
    mom = np.array(mom_h)
    res.update(**per,
               peak_wheel_momentum_nms=np.max(np.where(rows <= steps, mom, 0.0), axis=0),
               torque_effort=effort, torque_impulse_nms=per_step_sum(torque_h) * period,
               wheel_energy_j=energy, att_err_deg=err, threshold=thr)
    return res


def _stat(x: np.ndarray, how: str) -> float:
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan")
    return float({"median": np.median, "mean": np.mean, "max": np.max,
                  "p95": lambda v: np.percentile(v, 95)}[how](x))


def summarize(res: dict[str, Any]) -> dict[str, Any]:
    """One summary row: success / failure rates, and median, p95, mean and max of every
    per-episode metric over the episodes where it is defined (detumble and settle times:
    the successful episodes; overshoot: the episodes that entered the threshold)."""
    row: dict[str, Any] = {"episodes": res["episodes"], "seed": res["seed"],
                           "success_rate": float(np.mean(res["success"])),
                           "failed_rate": float(np.mean(res["failed"])),
                           "return_mean": float(np.mean(res["return"]))}
    for key in EPISODE_KEYS[res["task"]]:
        for how in ("median", "p95", "mean", "max"):
            row[f"{key}_{how}"] = _stat(res[key], how)
    return row


# ------------------------------------------------------------------------------- Pareto fronts
#: task -> (family in the tuned YAML, time metric, energy / effort metric, time unit, its unit).
#: The PD's effort is its torque impulse: the wheels' energy over a 600 s pointing episode is
#: almost all idle power (about 180 J whatever the gains).
FRONTS = {"detumble": ("bdot", "detumble_orbits", "mtq_energy_j", "orbits", "J"),
          "pointing": ("pd", "settle_s", "torque_impulse_nms", "s", "N m s")}


def family_members(task: str, tuned: str | Path | None = None) -> list[tuple[str, dict]]:
    """(label, parameters) of the classical family whose front the benchmark draws: B-dot
    over the tuned YAML's swept gains in every swept saturation form (the tuned one always;
    the front is the non-dominated set over all of them: "clip" is faster than "scale" at
    high gains), plus the sign form when swept; the PD over the swept bandwidths at the tuned
    damping and slew-rate limit."""
    from .tune import load_tuned, tuned_params

    family = FRONTS[task][0]
    best = tuned_params(family, tuned)
    points = load_tuned(tuned)[family].get("tuning", {}).get("points", [])
    if family == "bdot":
        def weight(p):  # the inertia weight of a point (absent: the plain law)
            return float(p.get("inertia_weight", 0.0))

        def member(g, sat, w):
            params = {"gain_scale": g, "saturation": sat}
            label = f"bdot x{g:g} {sat}" if sat != "sign" else "bdot sign"
            return ((label, params) if w == 0.0 else
                    (f"{label} J^-{w:g}", {**params, "inertia_weight": w}))

        forms = {(p["saturation"], weight(p)) for p in points}
        first = (best["saturation"], weight(best))
        out = []
        for sat, w in [first] + sorted(forms - {first}):
            if sat == "sign":
                continue
            gains = sorted({float(p["gain_scale"]) for p in points
                            if (p["saturation"], weight(p)) == (sat, w)} | {1.0})
            out += [member(g, sat, w) for g in gains]
        out += [member(1.0, sat, w) for sat, w in sorted(forms) if sat == "sign"]
        return out
    wns = sorted({float(p["wn_rad_s"]) for p in points} | {float(best["wn_rad_s"])})
    return [(f"pd wn {w:g}", {**best, "wn_rad_s": w}) for w in wns]


def pareto(env_id: str, rows: dict[str, dict[str, Any]], episodes: int, seed: int,
           env_kwargs: dict | None = None, tuned: str | Path | None = None,
           progress: bool = True) -> dict[str, Any]:
    """The classical family's time-versus-energy Pareto front on the benchmark's seeds, and
    where each benchmarked agent sits on it.

    Returns {"points": [{label, params, success_rate, time, energy}], "front": indices of the
    non-dominated points (agents.metrics.pareto_front of median time, median energy),
    "agents": {agent: {time, energy, dominated, front_time_at_energy, front_energy_at_time}},
    "time_key", "energy_key", "unit"}."""
    task = task_of(env_id)
    if task not in FRONTS:
        raise ValueError(f"no classical family front for {env_id} (valid: detumble, pointing)")
    family, tkey, ekey = FRONTS[task][:3]
    cls = getattr(baselines, BASELINES[family][0])
    vec_cls = ENVS[env_id][1]
    points = []
    for label, params in family_members(task, tuned):
        venv = vec_cls(num_envs=int(episodes), **(env_kwargs or {}))
        row = summarize(run_episodes(env_id, cls(venv.core.spec, **params), episodes, seed,
                                     env_kwargs, progress=progress, desc=label, venv=venv))
        points.append({"label": label, "params": params, "success_rate": row["success_rate"],
                       "time": row[f"{tkey}_median"], "time_p95": row[f"{tkey}_p95"],
                       "energy": row[f"{ekey}_median"]})
    return front_of(points, rows, task)


def load_front_points(path: str | Path, env_id: str, episodes: int, seed: int,
                      env_kwargs: dict | None) -> list[dict[str, Any]]:
    """The family points of an earlier ``--front`` run (its OUT/front.json or OUT), refused
    unless that run had the same env id, episodes, seed and env kwargs."""
    path = Path(path)
    path = path / "front.json" if path.is_dir() else path
    if not path.exists():
        raise ValueError(f"--front-from: no {path} (written by a benchmark run with --front)")
    doc = json.loads(path.read_text())
    want = {"env_id": env_id, "episodes": int(episodes), "seed": int(seed),
            "env_kwargs": env_kwargs or {}}
    diff = [f"{k} {doc.get(k)!r} (this run: {v!r})" for k, v in want.items()
            if doc.get(k) != v]
    if diff:
        raise ValueError(f"--front-from {path}: another benchmark's front: " + "; ".join(diff))
    return doc["points"]


def front_of(points: list[dict[str, Any]], rows: dict[str, dict[str, Any]], task: str,
             success_tol: float = 0.05) -> dict[str, Any]:
    """The Pareto front of family points ({label, success_rate, time, energy, ...}) and the
    agents' places (summary rows). Only points whose success rate is within success_tol of
    the family's best may be on the front (the tuning's eligibility rule: a law that detumbles
    fast in the few episodes it detumbles at all does not define the front)."""
    _, tkey, ekey, unit, eunit = FRONTS[task]
    tm = np.array([p["time"] for p in points], dtype=float)
    en = np.array([p["energy"] for p in points], dtype=float)
    sr = np.array([p["success_rate"] for p in points], dtype=float)
    ok = np.flatnonzero(sr >= sr.max() - success_tol - 1e-12)
    front = ok[metrics.pareto_front(tm[ok], en[ok])]
    ft, fe = tm[front], en[front]
    placed = {}
    for name, row in rows.items():
        t_a, e_a = row[f"{tkey}_median"], row[f"{ekey}_median"]
        placed[name] = {"time": t_a, "energy": e_a, "success_rate": row["success_rate"],
                        "dominated": metrics.dominated_by(t_a, e_a, ft, fe),
                        "front_time_at_energy": metrics.front_value_at(e_a, fe, ft),
                        "front_energy_at_time": metrics.front_value_at(t_a, ft, fe)}
    return {"points": points, "front": front, "agents": placed, "time_key": tkey,
            "energy_key": ekey, "unit": unit, "energy_unit": eunit,
            "success_tol": success_tol}


def format_front(fr: dict[str, Any]) -> str:
    """Markdown: the family's points (front marked) and the agents' places."""
    u, eu, ek = fr["unit"], fr["energy_unit"], fr["energy_key"]
    lines = [f"| family point | success | median time [{u}] | p95 time [{u}] | median {ek} [{eu}]"
             " | on the front |", "|---|---|---|---|---|---|"]
    on = set(int(i) for i in fr["front"])
    for i, p in enumerate(fr["points"]):
        lines.append(f"| {p['label']} | {p['success_rate']:.0%} | {p['time']:.3g} | "
                     f"{p['time_p95']:.3g} | {p['energy']:.3g} | {'yes' if i in on else ''} |")
    lines += ["", f"| agent | success | median time [{u}] | median {ek} [{eu}] | dominated by "
              f"the front | front's time at its {ek} [{u}] | front's {ek} at its time [{eu}] |",
              "|---|---|---|---|---|---|---|"]

    def g(v):
        return "-" if not np.isfinite(v) else f"{v:.3g}"

    for name, a in fr["agents"].items():
        lines.append(f"| {name} | {a['success_rate']:.0%} | {g(a['time'])} | {g(a['energy'])} | "
                     f"{'yes' if a['dominated'] else 'no'} | {g(a['front_time_at_energy'])} | "
                     f"{g(a['front_energy_at_time'])} |")
    return "\n".join(lines)


# ------------------------------------------------------------------------------- output
def format_table(rows: dict[str, dict[str, Any]], task: str) -> str:
    """Markdown table, agents as rows."""
    cols = COLUMNS[task]
    head = "| agent | " + " | ".join(h for _, h, _ in cols) + " |"
    sep = "|---|" + "---|" * len(cols)
    lines = [head, sep]
    for name, row in rows.items():
        cells = ["-" if not np.isfinite(row[k]) else fmt.format(row[k]) for k, _, fmt in cols]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_outputs(out_dir: Path, env_id: str, rows: dict[str, dict], results: dict[str, dict],
                  examples: int, env_kwargs: dict | None,
                  front: dict[str, Any] | None = None) -> dict[str, Path]:
    """benchmark.csv, benchmark.md, episodes.csv and the PNGs in out_dir (front.png with a
    :func:`pareto` result); returns the paths."""
    from . import plots

    out_dir.mkdir(parents=True, exist_ok=True)
    task = task_of(env_id)
    paths = {"csv": out_dir / "benchmark.csv", "md": out_dir / "benchmark.md",
             "episodes_csv": out_dir / "episodes.csv"}
    keys = list(next(iter(rows.values())))
    with open(paths["csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["agent", *keys])
        for name, row in rows.items():
            w.writerow([name, *(repr(row[k]) if isinstance(row[k], float) else row[k]
                                for k in keys)])
    ep_keys = ["seed", "steps", "t_end_s", "success", "failed", "return", *EPISODE_KEYS[task]]
    with open(paths["episodes_csv"], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["agent", "episode", *ep_keys])
        for name, res in results.items():
            per = {**{k: res[k] for k in ep_keys if k != "seed"}, "seed": res["seeds"]}
            for k in range(res["episodes"]):
                w.writerow([name, k, *(_cell(per[key][k]) for key in ep_keys)])
    first = next(iter(results.values()))
    md = [f"# Benchmark: {env_id}", "",
          f"{first['episodes']} episodes, seeds {first['seed']}.."
          f"{first['seed'] + first['episodes'] - 1}, env kwargs {json.dumps(env_kwargs or {})};"
          " metric definitions in docs/agents_benchmark.md.",
          "", format_table(rows, task), ""]
    if front is not None:
        md += [f"## Time-versus-energy Pareto front of the classical family (median "
               f"{front['time_key']} vs median {front['energy_key']}, same seeds)", "",
               format_front(front), ""]
        paths["front"] = plots.plot_front(front, out_dir / "front.png",
                                          title=f"{env_id}: {first['episodes']} seeded episodes")
        paths["front_json"] = out_dir / "front.json"
        paths["front_json"].write_text(json.dumps(
            {"env_id": env_id, "episodes": first["episodes"], "seed": first["seed"],
             "env_kwargs": env_kwargs or {}, "points": front["points"]}, indent=1) + "\n")
    paths["md"].write_text("\n".join(md))
    plot_task = "pointing" if task == "mission" else task  # the mission ends in pointing
    paths["distributions"] = plots.plot_distributions(results, plot_task,
                                                      out_dir / "distributions.png")
    if examples > 0:
        paths["examples"] = plots.plot_time_histories(
            {name: example_histories(res, examples) for name, res in results.items()}, plot_task,
            out_dir / "examples.png", threshold=first["threshold"],
            orbit_period_s=first["orbit_period_s"])
    return paths


def _cell(v: Any) -> Any:
    if isinstance(v, (np.bool_, bool)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        return repr(float(v))
    return int(v) if isinstance(v, np.integer) else v


def example_histories(res: dict[str, Any], examples: int) -> list[dict[str, np.ndarray]]:
    """The first ``examples`` episodes' histories, each a dict of 1-D arrays keyed like the
    single env's info (t_s, rate_deg_s, att_err_deg) plus "seed"."""
    out = []
    for k in range(min(examples, res["episodes"])):
        m = res["steps"][k] + 1
        h = {"seed": int(res["seeds"][k]), "t_s": res["t_s"][:m, k],
             "rate_deg_s": res["rate_deg_s"][:m, k]}
        if "att_err_deg" in res:
            h["att_err_deg"] = res["att_err_deg"][:m, k]
        out.append(h)
    return out


def record_rerun(env_id: str, agents: dict[str, Any], seeds: Sequence[int], path: str,
                 spawn: bool, env_kwargs: dict | None) -> str:
    """Single-env rollouts (agents.rollout.collect_episode) of every agent on every seed,
    recorded with cubesat_env.viz.record; returns the path."""
    try:
        from cubesat_env.viz import record

        from .rollout import collect_episode
    except ImportError as e:
        raise RuntimeError(f"--rerun needs agents.rollout.collect_episode and "
                           f"cubesat_env.viz.record (the rerun extra: pip install -e '.[viz]'): "
                           f"{e}") from e
    single_cls = ENVS[env_id][2]
    rollouts, names = [], []
    for name, agent in agents.items():
        for s in seeds:
            env = single_cls(**agent_env_kwargs(agent, env_kwargs))
            rollouts.append(collect_episode(env, agent, int(s), agent_name=name))
            names.append(re.sub(r"[^A-Za-z0-9_-]", "_", f"{name}_seed{int(s)}"))
    record(rollouts, path=path, spawn=spawn, names=names)
    return path


def benchmark(env_id: str, agents: Sequence[Any] | None = None, episodes: int = 100,
              seed: int = 0, env_kwargs: dict | None = None, out_dir: str | Path | None = None,
              examples: int = 1, rerun: str | None = None, spawn: bool = False,
              progress: bool = True, tuned: str | Path | None = None,
              front: bool = False, front_from: str | Path | None = None) -> dict[str, Any]:
    """Evaluate every agent on the same ``episodes`` seeded initial conditions.

    agents: baseline names, trained-run paths or objects with SB3 ``predict`` (default: the
    task's classical controller); tuned: the tuned YAML of the "*_tuned" baselines and the
    front (default configs/baselines/tuned.yaml); front: also run the classical family over
    its swept parameters on the same seeds (:func:`pareto`); front_from: instead, the family
    points of an earlier front run on the same seeds (its OUT or OUT/front.json). Returns
    {"rows": {agent: summary row}, "results": {agent: per-episode arrays of
    :func:`run_episodes`}, "table": Markdown table, "front": :func:`pareto`'s result or None,
    "paths": written files (when out_dir is given)}.
    """
    task = task_of(env_id)
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise ValueError(f"env_kwargs must be a dict, got {env_kwargs!r}")
    if not isinstance(examples, (int, np.integer)) or examples < 0:
        raise ValueError(f"examples must be an integer >= 0, got {examples!r}")
    _check_episodes(episodes)
    vec_cls = ENVS[env_id][1]
    agents = list(agents) if agents else [DEFAULT_AGENT[task]]
    venv = vec_cls(num_envs=int(episodes), **(env_kwargs or {}))
    made = [make_agent(a, env_id, venv.core.spec, tuned) for a in agents]
    labels = _unique([lab for lab, _ in made])
    built = dict(zip(labels, (ag for _, ag in made)))
    results, rows = {}, {}
    for i, (name, agent) in enumerate(built.items()):
        kw = agent_env_kwargs(agent, env_kwargs)  # a run's observation switches
        v = (venv if i == 0 and kw == (env_kwargs or {})
             else vec_cls(num_envs=int(episodes), **kw))
        results[name] = run_episodes(env_id, agent, episodes, seed, kw, progress=progress,
                                     desc=name, venv=v)
        rows[name] = summarize(results[name])
    if front_from is not None:
        fr = front_of(load_front_points(front_from, env_id, episodes, seed, env_kwargs), rows,
                      task)
    else:
        fr = pareto(env_id, rows, episodes, seed, env_kwargs, tuned, progress) if front else None
    out: dict[str, Any] = {"rows": rows, "results": results, "table": format_table(rows, task),
                           "front": fr, "paths": {}}
    if out_dir is not None:
        out["paths"] = write_outputs(Path(out_dir), env_id, rows, results, examples, env_kwargs,
                                     fr)
    if rerun:
        out["paths"]["rerun"] = Path(record_rerun(
            env_id, built, [seed + k for k in range(max(1, min(examples, episodes)))], rerun,
            spawn, env_kwargs))
    return out


def _parse_env_kwargs(text: str | None) -> dict:
    if not text:
        return {}
    try:
        kw = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"--env-kwargs is not valid JSON ({e}): {text!r}") from None
    if not isinstance(kw, dict):
        raise ValueError(f"--env-kwargs must be a JSON object, got {text!r}")
    return kw


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,  # prog: benchmark.py or cubesat-benchmark
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default=ENV_IDS[0], type=env_id_arg, choices=sorted(ENVS),
                    help="env id or task name (default %(default)s)")
    ap.add_argument("--agents", nargs="+", default=None, metavar="AGENT",
                    help="baseline names (" + "; ".join(
                        f"{', '.join(t.baselines)}: {t.name}" for t in TASKS.values())
                    + ") and/or paths to trained runs (default: the env's classical "
                      "controller)")
    ap.add_argument("--episodes", type=int, default=100, help="K seeded episodes (default 100)")
    ap.add_argument("--seed", type=int, default=0, help="episode k uses seed S + k (default 0)")
    ap.add_argument("--env-kwargs", default=None, metavar="JSON",
                    help='env keyword arguments, e.g. \'{"observation_source": "truth", '
                         '"overrides": {"task": {"max_episode_s": 300}}}\'')
    ap.add_argument("--out", default=None, metavar="DIR",
                    help="output folder (default runs/benchmark/<task>)")
    ap.add_argument("--examples", type=int, default=1,
                    help="example episodes (the first seeds) in examples.png and --rerun")
    ap.add_argument("--rerun", default=None, metavar="OUT.rrd",
                    help="record single-env rollouts of the example seeds to a rerun file")
    ap.add_argument("--spawn", action="store_true", help="with --rerun: open a live viewer")
    ap.add_argument("--tuned", default=None, metavar="YAML",
                    help="tuned baselines for bdot_tuned / pd_tuned and --front (default "
                         "configs/baselines/tuned.yaml, written by python -m agents.tune)")
    ap.add_argument("--front", action="store_true",
                    help="also run the classical family over its tuned sweep on the same seeds "
                         "and report its time-versus-energy Pareto front (front.png)")
    ap.add_argument("--front-from", default=None, metavar="DIR",
                    help="place the agents on the front of an earlier --front run on the same "
                         "seeds (its output folder or front.json) instead of rerunning the "
                         "family")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    task = task_of(args.env)
    out_dir = args.out or os.path.join("runs", "benchmark", task)
    try:
        env_kwargs = _parse_env_kwargs(args.env_kwargs)
        res = benchmark(args.env, args.agents, args.episodes, args.seed, env_kwargs, out_dir,
                        args.examples, args.rerun, args.spawn, progress=not args.no_progress,
                        tuned=args.tuned, front=args.front, front_from=args.front_from)
    except (ValueError, RuntimeError, OSError) as e:
        sys.exit(f"error: {e}")
    first = next(iter(res["results"].values()))
    print(f"{args.env}: {args.episodes} seeded episodes (seeds {args.seed}.."
          f"{args.seed + args.episodes - 1}), env kwargs {json.dumps(env_kwargs)}")
    print(res["table"])
    if res["front"] is not None:
        print()
        print(format_front(res["front"]))
    if task == "detumble":
        print(f"(1 orbit = {first['orbit_period_s']:.0f} s; times = end of the episode minus "
              f"the {first['success_dwell_s']:.0f} s dwell, successful episodes)")
    for what, p in res["paths"].items():
        print(f"{what}: {p}")


if __name__ == "__main__":
    main()
