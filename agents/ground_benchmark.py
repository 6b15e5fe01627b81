"""Benchmark of a ground-target tracker (default: GroundTrackPD) on CubeSat/GroundTarget-v0.

    python -m agents.ground_benchmark --seeds 1000-1099          # the README's table
    python -m agents.ground_benchmark --seeds 1000-1009 --json out.json

One episode per seed (lane k of a vector env seeded s is the single env seeded s + k). Per
episode: success (the error below ``success_error_deg`` for ``success_dwell_s`` while the
site is visible), time to acquire (the first time the true error is below the threshold,
from reset, and whether that came before the site rose), the true tracking error at every
visible step, the peak wheel momentum |sum_j J_j w_j a_j| [N m s] and its fraction of the
wheels' capacity (the same sum at every wheel's speed limit, the direction of the peak), the
pass's peak elevation and reference rate. The summary pools the visible steps of every
episode (median, p95) and gives the median and p95 over episodes of the others.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

#: lanes per vector env: below PARALLEL_MIN_LANES, so the serial step kernel runs
LANES = 50


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = (int(x) for x in text.split("-", 1))
        return list(range(lo, hi + 1))
    return [int(x) for x in text.split(",")]


def run_episodes(seeds: list[int], agent_factory=None, observation_source: str | None = None,
                 progress: bool = True) -> list[dict[str, Any]]:
    """One episode per seed with the agent (``agent_factory(spec)``, default GroundTrackPD);
    returns one dict of metrics per episode (module docstring)."""
    from cubesat_env.envs import GroundTargetVectorEnv

    from .baselines import GroundTrackPD

    factory = agent_factory or GroundTrackPD
    out: list[dict[str, Any]] = []
    bar = None
    for start in range(0, len(seeds), LANES):
        chunk = seeds[start:start + LANES]
        if any(b - a != 1 for a, b in zip(chunk, chunk[1:])):
            raise ValueError("seeds must be consecutive within each chunk of "
                             f"{LANES} (lane k = seed s + k)")
        n = len(chunk)
        venv = GroundTargetVectorEnv(num_envs=n, observation_source=observation_source)
        spec = venv.task_spec
        agent = factory(spec)
        core = venv.core
        thr = spec.params["success_error_deg"]
        js = np.broadcast_to(np.asarray(spec.spacecraft.wheels.inertia_kgm2, float),
                             (core.n_wheels,))
        axes = np.asarray(spec.spacecraft.wheels.axes_b, float)
        w_max = np.asarray(core.rw.max_speed_rad_s)[0]
        obs, info = venv.reset(seed=chunk[0])
        steps = venv.max_episode_steps
        if progress and bar is None:
            from tqdm import tqdm

            bar = tqdm(total=steps * ((len(seeds) + LANES - 1) // LANES), unit="step",
                       desc="ground-target episodes", disable=None)
        done = np.zeros(n, bool)
        success = np.zeros(n, bool)
        failed = np.zeros(n, bool)
        t_acq = np.full(n, np.nan)
        t_rise = np.full(n, np.nan)
        h_peak = np.zeros(n)
        h_cap = np.zeros(n)
        el_peak = np.full(n, -np.inf)
        rate_peak = np.zeros(n)
        vis_err: list[list[float]] = [[] for _ in range(n)]
        for _ in range(steps):
            action, _ = agent.predict(obs)
            obs, _, term, trunc, info = venv.step(action)
            live = ~done
            t = info["t_s"]
            err = info["att_err_deg"]
            vis = info["target_visible"]
            h_vec = (info["wheel_rate_rad_s"] * js) @ axes
            h = np.linalg.norm(h_vec, axis=1)
            new_peak = live & (h > h_peak)
            h_peak = np.where(new_peak, h, h_peak)
            if np.any(new_peak):  # capacity along the peak's direction: every wheel at limit
                d = h_vec[new_peak] / np.maximum(h[new_peak, None], 1e-300)
                h_cap[new_peak] = np.abs(d @ (axes.T * (js * w_max))).sum(axis=1)
            el_peak = np.where(live, np.maximum(el_peak, info["elevation_deg"]), el_peak)
            w_ref = np.linalg.norm(obs[:, 7:10], axis=1) * spec.params["rate_scale_deg_s"]
            rate_peak = np.where(live & vis, np.maximum(rate_peak, w_ref), rate_peak)
            t_acq = np.where(live & np.isnan(t_acq) & (err < thr), t, t_acq)
            t_rise = np.where(live & np.isnan(t_rise) & vis, t, t_rise)
            for k in np.flatnonzero(live & vis):
                vis_err[k].append(float(err[k]))
            success |= live & info["success"]
            failed |= live & term
            done |= term | trunc
            if bar is not None:
                bar.update(1)
            if done.all():
                break
        venv.close()
        for k in range(n):
            e = np.asarray(vis_err[k])
            out.append({
                "seed": chunk[k], "success": bool(success[k]), "failed": bool(failed[k]),
                "acquire_s": float(t_acq[k]), "rise_s": float(t_rise[k]),
                "acquired_before_rise": bool(t_acq[k] <= t_rise[k]),
                "visible_s": float(e.size * spec.control_period_s),
                "track_err_median_deg": float(np.median(e)) if e.size else float("nan"),
                "track_err_p95_deg": float(np.percentile(e, 95)) if e.size else float("nan"),
                "visible_errors_deg": e.tolist(),
                "wheel_momentum_peak_nms": float(h_peak[k]),
                "wheel_momentum_peak_fraction": float(h_peak[k] / h_cap[k]) if h_cap[k] else 0.0,
                "peak_elevation_deg": float(el_peak[k]),
                "peak_reference_rate_deg_s": float(rate_peak[k]),
            })
    if bar is not None:
        bar.close()
    return out


def summary(episodes: list[dict[str, Any]]) -> dict[str, float]:
    """Success %, acquisition, pooled visible tracking error and momentum of the episodes."""
    pooled = np.concatenate([np.asarray(e["visible_errors_deg"]) for e in episodes])
    acq = np.array([e["acquire_s"] for e in episodes])
    h = np.array([e["wheel_momentum_peak_nms"] for e in episodes])
    f = np.array([e["wheel_momentum_peak_fraction"] for e in episodes])
    return {
        "episodes": len(episodes),
        "success_pct": 100.0 * np.mean([e["success"] for e in episodes]),
        "failed_pct": 100.0 * np.mean([e["failed"] for e in episodes]),
        "acquired_before_rise_pct": 100.0 * np.mean([e["acquired_before_rise"]
                                                     for e in episodes]),
        "acquire_s_median": float(np.nanmedian(acq)),
        "acquire_s_p95": float(np.nanpercentile(acq, 95)),
        "track_err_visible_median_deg": float(np.median(pooled)),
        "track_err_visible_p95_deg": float(np.percentile(pooled, 95)),
        "wheel_momentum_peak_nms_median": float(np.median(h)),
        "wheel_momentum_peak_nms_max": float(np.max(h)),
        "wheel_momentum_peak_fraction_max": float(np.max(f)),
        "peak_elevation_deg_median": float(np.median([e["peak_elevation_deg"]
                                                      for e in episodes])),
        "peak_reference_rate_deg_s_max": float(np.max([e["peak_reference_rate_deg_s"]
                                                       for e in episodes])),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.ground_benchmark",
                                 description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1000-1099",
                    help="LO-HI (inclusive) or a comma list of consecutive seeds")
    ap.add_argument("--observation-source", choices=("estimate", "sensors", "truth"),
                    default=None, help="the task's default (estimate: the MEKF) if omitted")
    ap.add_argument("--json", help="write the per-episode metrics and the summary here")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    episodes = run_episodes(_seeds(a.seeds), observation_source=a.observation_source,
                            progress=not a.no_progress)
    s = summary(episodes)
    width = max(len(k) for k in s)
    for k, v in s.items():
        print(f"{k:<{width}}  {v:.4g}" if isinstance(v, float) else f"{k:<{width}}  {v}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"summary": s, "episodes": episodes}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
