"""Fingerprints of seeded simulator and Monte Carlo runs (the simulator side of
``tests/fingerprints.py``): a refactor of ``simulator.sim_step`` or
``estimation/montecarlo.py`` that must not change their results keeps these bit-identical.

``python -m tests.sim_fingerprints --record`` writes ``tests/data/sim_fingerprints.json``;
``python -m tests.sim_fingerprints`` compares the current code with it and names what differs
(exact only on the CPU and numba build that recorded it).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data" / "sim_fingerprints.json"
SEED = 2024


def _sha(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes())
    return h.hexdigest()


def sim_case(n: int, method: int, disturbances="all", steps: int = 200, propagate: int = 50,
             dt_s: float = 2.0):
    """(state, out, ok, inputs) after ``steps`` of sim_step and ``propagate`` steps of
    sim_propagate for n randomised spacecraft with control torque, wheel torques, thrust and
    propellant flow (every input of sim_step in use); inputs = (params, models, torque_ctrl_b,
    wheel_torque, force_thrust_b, mdot_kg_s, dt_s, method): ``sim_step(state, *inputs, out,
    ok)`` steps on."""
    from cubesat_env import orbit
    from cubesat_env import simulator as S
    from cubesat_env.constants import WGS84_A_M
    from cubesat_env.disturbances import box_facets
    from cubesat_env.rotations import quat_normalize
    from cubesat_env.timescale import julian_date

    rng = np.random.default_rng(SEED + n + 10 * method)
    jd0 = float(julian_date(2025, 6, 1, 3, 0, 0.0))
    r = np.empty((n, 3))
    v = np.empty((n, 3))
    for k in range(n):
        r[k], v[k] = orbit.elements_to_state(WGS84_A_M + rng.uniform(350e3, 600e3),
                                             rng.uniform(0, 0.01), rng.uniform(0, 1.7),
                                             rng.uniform(0, 6), rng.uniform(0, 6),
                                             rng.uniform(0, 6))
    q = quat_normalize(rng.normal(size=(n, 4)))
    w = rng.normal(0, 0.05, (n, 3))
    state = S.make_state(jd0, r, v, 4.0, q, w, rng.normal(0, 50, (n, 3)))
    params = S.make_params(n, np.diag([0.035, 0.04, 0.012]), np.eye(3), np.full(3, 2e-5), 3.5,
                           box_facets("3U"), m_res_b=(1e-3, -2e-3, 5e-4))
    models = S.env_models(disturbances=disturbances, sun_update_s=30.0)
    out = S.make_env_outputs(n)
    S.sim_reset_env(state, params, models, out)
    ok = np.ones(n, dtype=np.bool_)
    tau = rng.normal(0, 1e-6, (n, 3))
    wt = rng.normal(0, 1e-5, (n, 3))
    thrust = rng.normal(0, 1e-3, (n, 3))
    mdot = np.full(n, 1e-7)
    inputs = (params, models, tau, wt, thrust, mdot, dt_s, method)
    for _ in range(steps):
        S.sim_step(state, *inputs, out, ok)
    if propagate:
        S.sim_propagate(state, *inputs, propagate, out, ok)
    return state, out, ok, inputs


def run() -> dict:
    from cubesat_env import dynamics
    from cubesat_env.estimation import montecarlo as mc

    res: dict = {}
    for n, method, dist in ((1, dynamics.RK4, "all"), (40, dynamics.RK4, "all"),
                            (3, dynamics.RK4_EXACT_QUAT, "all"), (2, dynamics.RK4, "none")):
        state, out, ok, _ = sim_case(n, method, dist)
        res[f"sim_n{n}_m{method}_{dist}"] = _sha(*state, *out, ok)
    scn = mc.acceptance_scenario(n_runs=6, duration_s=300.0, dt_s=1.0, seed=3)
    r = mc.run_monte_carlo(scn, [mc.FilterSpec("mekf", mc.USE_STAR_TRACKER | mc.USE_MAG),
                                 mc.FilterSpec("usque", mc.USE_SUN | mc.USE_HORIZON)])
    res["montecarlo"] = _sha(*r[:-1], *scn.state)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Record or compare the fingerprints of seeded "
                                 "simulator and Monte Carlo runs.")
    ap.add_argument("--record", action="store_true", help=f"write {DATA.name}")
    args = ap.parse_args(argv)
    res = run()
    if args.record:
        DATA.write_text(json.dumps(res, indent=1) + "\n")
        print(f"wrote {DATA}")
        return 0
    ref = json.loads(DATA.read_text())
    bad = [k for k in ref if ref[k] != res.get(k)]
    for k in ref:
        print(f"{k}: {'identical' if k not in bad else 'DIFFERS'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
