"""Tune the classical baselines on tuning seeds disjoint from the evaluation seeds.

    python -m agents.tune                        # both families, small grids, seeds 0..31
    python -m agents.tune --family bdot --full   # the full B-dot grid
    python -m agents.tune --family pd --episodes 16 --out /tmp/tuned.yaml

B-dot (the detumble task): the gain (a multiple of the optimal gain of Avanzini & Giulietti
2012) and the saturation form ("scale", "clip", "sign": agents.baselines.BDotAgent), for the
minimum median detumble time; with --inertia-weights (or --full) also the rate's inverse-inertia
weight p (BDotAgent's inertia_weight). Quaternion PD (the pointing task, the env's default MEKF
"estimate" observation source unless --env-kwargs says otherwise): the bandwidth wn [rad/s],
the damping zeta and the slew-rate limit [deg/s], one coordinate at a time (wn, then zeta at
the best wn, then the rate limit), for the minimum median settle time. The mission's mode
manager (--family mode or all; not in the default "both": a mission episode is ~16,000 control
steps): the detumble mode's B-dot gain and saturation form, for the minimum median time to the
settled pointing (the agent mode_tuned).

A point is eligible when its success rate is within --success-tol of the best success rate of
the sweep; the winner is the eligible point of least median time (ties: less median energy).
Every point runs the same seeded episodes (agents.benchmark.run_episodes, one lane per seed).
Seeds overlapping the evaluation seeds (--eval-seed, --eval-episodes; default 1000..1099, the
README's) are refused. Writes the tuned parameters and the whole sweep to a YAML
(configs/baselines/tuned.yaml by default) that agents.benchmark reads for the agents
"bdot_tuned" and "pd_tuned" and for the families' time-versus-energy Pareto fronts.
"""

from __future__ import annotations

import argparse
import datetime
import json
import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cubesat_env.tasks import ENV_ID

from . import baselines
from .benchmark import ENVS, run_episodes

TUNED_PATH = Path(__file__).resolve().parent.parent / "configs" / "baselines" / "tuned.yaml"

#: (default small grid, full grid) per swept parameter
BDOT_GAINS = ((1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 7.0, 10.0, 15.0, 25.0, 50.0),
              (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0, 10.0, 13.0, 16.0, 20.0, 25.0, 35.0, 50.0,
               100.0))
BDOT_SATS = (("scale", "clip", "sign"), ("scale", "clip", "sign"))
#: B-dot's inertia weight p (BDotAgent: the rate weighted by (J_max J^-1)^p): the default
#: grid is the plain law only (the tuned baseline of the issue: gain and saturation form)
BDOT_WEIGHTS = ((0.0,), (0.0, 0.5, 1.0))
PD_WN = ((0.04, 0.06, 0.08, 0.11, 0.15, 0.2, 0.3),
         (0.03, 0.04, 0.05, 0.06, 0.08, 0.10, 0.12, 0.15, 0.2, 0.25, 0.3, 0.4))
PD_ZETA = ((0.7, 0.9, 1.2), (0.5, 0.7, 0.8, 0.9, 1.0, 1.2, 1.5))
PD_RATE = ((0.5, 0.8, 1.0, 1.3), (0.3, 0.5, 0.65, 0.8, 0.9, 1.0, 1.15, 1.3, 1.6))

#: the mission mode manager's detumble-mode B-dot: gain scale x saturation form
MODE_GAINS = ((1.0, 2.0, 3.0, 4.0, 5.0, 7.0), (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 7.0, 10.0))
MODE_SATS = (baselines.MODE_BDOT_SATURATIONS, baselines.MODE_BDOT_SATURATIONS)

DETUMBLE, POINTING, MISSION = ENV_ID["detumble"], ENV_ID["pointing"], ENV_ID["mission"]


def check_disjoint(seed: int, episodes: int, eval_seed: int, eval_episodes: int) -> None:
    """Raise ValueError when the tuning seeds seed..seed+episodes-1 meet the evaluation seeds."""
    lo, hi = int(seed), int(seed) + int(episodes) - 1
    elo, ehi = int(eval_seed), int(eval_seed) + int(eval_episodes) - 1
    if lo <= ehi and elo <= hi:
        raise ValueError(f"tuning seeds {lo}..{hi} overlap the evaluation seeds {elo}..{ehi}; "
                         "tune on other seeds (e.g. --seed 0 or --seed 2000)")


def _summary(res: dict[str, Any], time_key: str, energy_key: str) -> dict[str, float]:
    def med(x):
        x = np.asarray(x, float)
        x = x[np.isfinite(x)]
        return float(np.median(x)) if x.size else float("nan")

    def p95(x):
        x = np.asarray(x, float)
        x = x[np.isfinite(x)]
        return float(np.percentile(x, 95)) if x.size else float("nan")

    return {"success_rate": float(np.mean(res["success"])),
            f"{time_key}_median": med(res[time_key]), f"{time_key}_p95": p95(res[time_key]),
            f"{energy_key}_median": med(res[energy_key]), "energy_j_median": med(
                res["mtq_energy_j" if "mtq_energy_j" in res else "wheel_energy_j"])}


def evaluate_point(family: str, params: dict[str, Any], seed: int, episodes: int,
                   env_kwargs: dict | None = None, progress: bool = False) -> dict[str, Any]:
    """Run one parameter set of a family ("bdot" or "pd") on the seeded episodes; returns the
    parameters and the summary (success rate, median / p95 time, median energy)."""
    env_id, cls, tkey, ekey = FAMILIES[family]
    vec_cls = ENVS[env_id][1]
    venv = vec_cls(num_envs=int(episodes), **(env_kwargs or {}))
    agent = cls(venv.core.spec, **params)
    res = run_episodes(env_id, agent, episodes, seed, env_kwargs, progress=progress,
                       desc=f"{family} {params}", venv=venv)
    out = {**params, **_summary(res, tkey, ekey)}
    if progress:
        print(f"{family} {params}: success {out['success_rate']:.0%}, median {tkey} "
              f"{out[f'{tkey}_median']:.4g}, median {ekey} {out[f'{ekey}_median']:.4g}",
              file=sys.stderr, flush=True)
    return out


#: family -> (env id, agent class, time metric, energy / effort metric)
FAMILIES = {
    "bdot": (DETUMBLE, baselines.BDotAgent, "detumble_orbits", "mtq_energy_j"),
    # the wheels' energy over a 600 s pointing episode is almost all idle power (~180 J for any
    # gain), so the PD's effort is its commanded torque impulse [N m s]
    "pd": (POINTING, baselines.QuaternionPDAgent, "settle_s", "torque_impulse_nms"),
    # the mission: time to the settled pointing; its energy is the wheels' and coils'
    "mode": (MISSION, baselines.ModeManagerAgent, "settle_s", "wheel_energy_j"),
}


def best_point(points: Sequence[dict[str, Any]], family: str,
               success_tol: float = 0.05) -> dict[str, Any]:
    """The eligible point (success rate >= best - success_tol) of least median time, ties
    broken by less median energy."""
    _, _, tkey, ekey = FAMILIES[family]
    top = max(p["success_rate"] for p in points)
    ok = [p for p in points if p["success_rate"] >= top - success_tol - 1e-12
          and np.isfinite(p[f"{tkey}_median"])]
    if not ok:
        raise ValueError(f"no {family} point settled any episode; widen the grid")
    return min(ok, key=lambda p: (p[f"{tkey}_median"], p[f"{ekey}_median"]))


def _params(p: dict[str, Any], keys: Iterable[str]) -> dict[str, Any]:
    return {k: p[k] for k in keys}


def _weighted(params: dict[str, Any], w: float) -> dict[str, Any]:
    """B-dot parameters with inertia_weight w, the key left out at w = 0 (the plain law)."""
    return {**params, "inertia_weight": float(w)} if w else params


def tune_bdot(gains: Sequence[float] = BDOT_GAINS[0], saturations: Sequence[str] = BDOT_SATS[0],
              seed: int = 0, episodes: int = 32, env_kwargs: dict | None = None,
              success_tol: float = 0.05, progress: bool = True,
              inertia_weights: Sequence[float] = BDOT_WEIGHTS[0]) -> dict[str, Any]:
    """Sweep B-dot's gain_scale x saturation x inertia_weight ("sign" ignores the gain: run
    once per weight). Returns {"params", "points", ...}: the tuned parameters and every
    point's summary."""
    grid = [_weighted({"gain_scale": float(g), "saturation": s}, w) for w in inertia_weights
            for s in saturations if s != "sign" for g in gains]
    if "sign" in saturations:
        grid += [_weighted({"gain_scale": 1.0, "saturation": "sign"}, w) for w in inertia_weights]
    points = [evaluate_point("bdot", g, seed, episodes, env_kwargs, progress) for g in grid]
    best = best_point(points, "bdot", success_tol)
    keys = ("gain_scale", "saturation") + (("inertia_weight",) if "inertia_weight" in best
                                            else ())
    return {"params": _params(best, keys), "points": points}


def tune_mode(gains: Sequence[float] = MODE_GAINS[0], saturations: Sequence[str] = MODE_SATS[0],
              seed: int = 0, episodes: int = 32, env_kwargs: dict | None = None,
              success_tol: float = 0.05, progress: bool = True) -> dict[str, Any]:
    """Sweep the mission mode manager's detumble-mode B-dot (bdot_gain_scale x
    bdot_saturation; the pointing and sun-acquisition laws keep their defaults) for the
    minimum median time to the settled pointing. Returns {"params", "points"}."""
    grid = [{"bdot_gain_scale": float(g), "bdot_saturation": s} for s in saturations
            for g in gains]
    points = [evaluate_point("mode", g, seed, episodes, env_kwargs, progress) for g in grid]
    best = best_point(points, "mode", success_tol)
    return {"params": _params(best, ("bdot_gain_scale", "bdot_saturation")), "points": points}


def tune_pd(wn: Sequence[float] = PD_WN[0], zeta: Sequence[float] = PD_ZETA[0],
            max_rate: Sequence[float] = PD_RATE[0], seed: int = 0, episodes: int = 32,
            env_kwargs: dict | None = None, success_tol: float = 0.05,
            progress: bool = True) -> dict[str, Any]:
    """Coordinate search of the PD: wn (at the default zeta and rate limit), then zeta at the
    best wn, then the rate limit at both. Returns {"params", "points"} like :func:`tune_bdot`."""
    keys = ("wn_rad_s", "zeta", "max_rate_deg_s")
    cur = {"wn_rad_s": 0.08, "zeta": 0.9, "max_rate_deg_s": 0.8}  # the PD's defaults
    seen: dict[tuple, dict[str, Any]] = {}
    for key, values in zip(keys, (wn, zeta, max_rate)):
        for v in values:
            p = {**cur, key: float(v)}
            tag = tuple(p[k] for k in keys)
            if tag not in seen:
                seen[tag] = evaluate_point("pd", p, seed, episodes, env_kwargs, progress)
        line = [q for q in seen.values() if all(q[k] == cur[k] for k in keys if k != key)]
        cur = _params(best_point(line, "pd", success_tol), keys)
    best = best_point(list(seen.values()), "pd", success_tol)
    return {"params": _params(best, keys), "points": list(seen.values())}


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, cwd=Path(__file__).parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_tuned(path: str | Path, results: dict[str, dict[str, Any]], meta: dict[str, Any]
                ) -> Path:
    """Write {family: tune result} and the run's settings to a YAML (merged into an existing
    file, so tuning one family keeps the other's entry)."""
    import yaml

    path = Path(path)
    data = load_tuned(path) if path.exists() else {}
    for fam, r in results.items():
        data[fam] = {"params": r["params"], "tuning": {**meta, "points": r["points"]}}
    path.parent.mkdir(parents=True, exist_ok=True)
    head = ("# Tuned classical baselines, written by `python -m agents.tune` "
            "(docs/agents_benchmark.md).\n"
            "# params: the agents bdot_tuned / pd_tuned / mode_tuned of agents.benchmark;\n"
            "# tuning.points: the sweep on the tuning seeds (median/p95 time, median energy "
            "[J]).\n")
    path.write_text(head + yaml.safe_dump(json.loads(json.dumps(data)), sort_keys=False))
    return path


def load_tuned(path: str | Path | None = None) -> dict[str, Any]:
    """The tuned YAML ({family: {"params", "tuning"}}); raises ValueError naming the file."""
    import yaml

    path = Path(path) if path is not None else TUNED_PATH
    if not path.exists():
        raise ValueError(f"no tuned baselines at {path}: run `python -m agents.tune` first")
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of families, got {type(data).__name__}")
    return data


def tuned_params(family: str, path: str | Path | None = None) -> dict[str, Any]:
    """The tuned parameters of a family ("bdot" or "pd") from the tuned YAML."""
    data = load_tuned(path)
    if family not in data or "params" not in data[family]:
        raise ValueError(f"{path or TUNED_PATH}: no '{family}.params'; run "
                         f"`python -m agents.tune --family {family}`")
    return dict(data[family]["params"])


def _floats(text: str | None, default: Sequence[float]) -> tuple[float, ...]:
    if text is None:
        return tuple(default)
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"expected comma-separated numbers, got {text!r}") from None


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m agents.tune", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--family", choices=("bdot", "pd", "mode", "both", "all"), default="both",
                    help="bdot, pd, mode (the mission's mode manager: its detumble B-dot), both "
                         "(bdot and pd, the default) or all three")
    ap.add_argument("--seed", type=int, default=0, help="first tuning seed (default 0)")
    ap.add_argument("--episodes", type=int, default=32, help="tuning episodes (default 32)")
    ap.add_argument("--eval-seed", type=int, default=1000,
                    help="first evaluation seed, refused in the tuning set (default 1000)")
    ap.add_argument("--eval-episodes", type=int, default=100, help="evaluation episodes (100)")
    ap.add_argument("--full", action="store_true", help="the full grids instead of the small")
    ap.add_argument("--gains", default=None, help="B-dot gain scales, comma-separated")
    ap.add_argument("--saturations", default=None,
                    help=f"B-dot saturation forms, comma-separated: "
                         f"{baselines.BDOT_SATURATIONS}")
    ap.add_argument("--inertia-weights", default=None,
                    help="B-dot inertia weights p in [0, 2], comma-separated (default 0: the "
                         "plain law; --full: 0,0.5,1)")
    ap.add_argument("--wn", default=None, help="PD bandwidths [rad/s], comma-separated")
    ap.add_argument("--zeta", default=None, help="PD dampings, comma-separated")
    ap.add_argument("--max-rate", default=None, help="PD slew-rate limits [deg/s], comma-sep.")
    ap.add_argument("--success-tol", type=float, default=0.05,
                    help="eligible: success rate >= the sweep's best minus this (default 0.05)")
    ap.add_argument("--env-kwargs", default=None, metavar="JSON",
                    help="env keyword arguments (default: the env's defaults, MEKF source)")
    ap.add_argument("--out", default=str(TUNED_PATH), help=f"YAML to write (default {TUNED_PATH})")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    a = ap.parse_args(argv)
    from .benchmark import _parse_env_kwargs

    g = 1 if a.full else 0
    try:
        check_disjoint(a.seed, a.episodes, a.eval_seed, a.eval_episodes)
        kw = _parse_env_kwargs(a.env_kwargs)
        sats = tuple(a.saturations.split(",")) if a.saturations else BDOT_SATS[g]
        bad = [s for s in sats if s not in baselines.BDOT_SATURATIONS]
        if bad:
            raise ValueError(f"--saturations: {bad} not in {baselines.BDOT_SATURATIONS}")
        results = {}
        common = dict(seed=a.seed, episodes=a.episodes, env_kwargs=kw,
                      success_tol=a.success_tol, progress=not a.no_progress)
        if a.family in ("bdot", "both", "all"):
            weights = _floats(a.inertia_weights, BDOT_WEIGHTS[g])
            lo, hi = baselines.INERTIA_WEIGHT_RANGE
            bad_w = [w for w in weights if not lo <= w <= hi]
            if bad_w:
                raise ValueError(f"--inertia-weights: {bad_w} not in [{lo:g}, {hi:g}]")
            results["bdot"] = tune_bdot(_floats(a.gains, BDOT_GAINS[g]), sats, **common,
                                        inertia_weights=weights)
            print("bdot:", results["bdot"]["params"], flush=True)
        if a.family in ("pd", "both"):
            results["pd"] = tune_pd(_floats(a.wn, PD_WN[g]), _floats(a.zeta, PD_ZETA[g]),
                                    _floats(a.max_rate, PD_RATE[g]), **common)
            print("pd:", results["pd"]["params"], flush=True)
        if a.family in ("mode", "all"):
            mode_sats = MODE_SATS[g]
            if a.saturations:
                mode_sats = tuple(s for s in sats if s in baselines.MODE_BDOT_SATURATIONS)
                if not mode_sats:
                    raise ValueError(f"--saturations: the mode manager's B-dot takes "
                                     f"{baselines.MODE_BDOT_SATURATIONS}, got {list(sats)}")
            results["mode"] = tune_mode(_floats(a.gains, MODE_GAINS[g]), mode_sats, **common)
            print("mode:", results["mode"]["params"], flush=True)
    except ValueError as e:
        sys.exit(f"error: {e}")
    meta = {"seeds": [a.seed, a.seed + a.episodes - 1], "env_kwargs": kw,
            "success_tol": a.success_tol, "commit": _commit(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
    for fam, r in results.items():
        tkey = FAMILIES[fam][2]
        print(f"\n{fam} sweep (seeds {meta['seeds'][0]}..{meta['seeds'][1]}):")
        for p in r["points"]:
            print("  " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                   for k, v in p.items()))
        print(f"  -> {r['params']} ({tkey})")
    print("wrote", write_tuned(a.out, results, meta))


if __name__ == "__main__":
    main()
