#!/usr/bin/env python
"""A probe of the detumble B-dot front: rate-form B-dot weighted by the field magnitude.

The B-dot of the tuned family (agents.baselines.BDotAgent) is m = k (omega x B) / |B|^2: the
same torque wherever the field is, so it spends more coil energy per unit of torque where the
field is weak. This script flies m = k (omega x B) / |B|^2 (|B| / B_ref)^p with the family's
scaled saturation (p = 0 is BDotAgent; p = 2 is m = k (omega x B) / B_ref^2) on seeded
Detumble-v0 episodes and prints each law's median detumble time and coil energy, with the
front's energy at that time and time at that energy (linear between the front's points) from
an earlier ``agents.benchmark --front`` run on the same seeds.

    python bench/bench_bdot_field.py --front-from runs/benchmark/front_1000 \\
        --laws 0:4 2:2 2:3 2:4 2:6 1:3 1:4
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agents.baselines import BDotAgent  # noqa: E402
from cubesat_env import tasks  # noqa: E402
from cubesat_env.envs.kernels import MAG_SCALE_T  # noqa: E402

ENV_ID = tasks.ENV_ID["detumble"]


class FieldWeightedBDot(BDotAgent):
    """BDotAgent's law times (|B| / b_ref_t)^p, then the scaled saturation (direction kept)."""

    def __init__(self, spec, gain_scale: float, p: float, b_ref_t: float = 35e-6):
        super().__init__(spec, gain_scale, "scale")
        self.p, self.b_ref_t = float(p), float(b_ref_t)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=np.float64)
        omega, mag = obs[..., 3:6] * self.rate_scale, obs[..., :3] * MAG_SCALE_T
        b2 = np.sum(mag * mag, axis=-1, keepdims=True)
        m = self.gain * np.cross(omega, mag) / b2 * (np.sqrt(b2) / self.b_ref_t) ** self.p
        f = np.maximum(1.0, np.max(np.abs(m) / self.limit, axis=-1, keepdims=True))
        return (m / f / self.limit).astype(np.float32), state


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--laws", nargs="+", default=["0:4", "2:2", "2:3", "2:4"], metavar="P:GAIN",
                    help="field exponent p and gain (x the optimal gain), e.g. 2:3")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--front-from", default=None, metavar="DIR",
                    help="an agents.benchmark --front output (its folder or front.json) on the "
                         "same seeds")
    args = ap.parse_args(argv)

    from agents.benchmark import front_of, load_front_points, run_episodes
    from agents.metrics import front_value_at
    from cubesat_env.envs import DetumbleVectorEnv

    ft = fe = None
    if args.front_from:  # the benchmark's own front (its eligibility rule and checks)
        fr = front_of(load_front_points(args.front_from, ENV_ID, args.episodes, args.seed, {}),
                      {}, "detumble")
        ft = np.array([fr["points"][i]["time"] for i in fr["front"]], dtype=float)
        fe = np.array([fr["points"][i]["energy"] for i in fr["front"]], dtype=float)
    venv = DetumbleVectorEnv(num_envs=args.episodes)
    print("| p, gain x optimal | success | median / p95 [orbits] | energy median [J] | front's "
          "energy at its time [J] | front's time at its energy [orbits] |\n"
          "|---|---|---|---|---|---|")
    for law in args.laws:
        p, _, g = law.partition(":")
        agent = FieldWeightedBDot(venv.core.spec, float(g), float(p))
        r = run_episodes(ENV_ID, agent, args.episodes, args.seed, venv=venv)
        t_med = float(np.nanmedian(r["detumble_orbits"]))
        t_95 = float(np.nanpercentile(r["detumble_orbits"], 95))
        e_med = float(np.nanmedian(r["mtq_energy_j"]))
        fe_at = front_value_at(t_med, ft, fe) if ft is not None else float("nan")
        ft_at = front_value_at(e_med, fe, ft) if ft is not None else float("nan")
        print(f"| {float(p):g}, x{float(g):g} | {np.mean(r['success']):.0%} | {t_med:.3f} / "
              f"{t_95:.3f} | {e_med:.0f} | {fe_at:.0f} | {ft_at:.3f} |", flush=True)


if __name__ == "__main__":
    main()
