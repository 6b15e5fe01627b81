"""Physics demo: a batch of tumbling 3U CubeSats with three reaction wheels, one orbit in LEO.

Propagates attitude (rigid body + wheels, RK4) and orbit (two-body + J2, RK4) together for one
orbital period, then prints how well the invariants held and how fast the compiled core ran.
(`make demo` follows it with B-dot on the detumble task: ``python -m agents.evaluate``.)

    python -m cubesat_env.demo [--n-spacecraft N] [--dt-s DT] [--alt-km H] [--rerun PATH] [--spawn]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from . import dynamics, orbit
from .constants import R_EARTH_EQ_M
from .frames import dcm_hill_i
from .rotations import euler321_to_quat, quat_to_dcm


def build(n: int, alt_km: float, seed: int = 0) -> dict[str, np.ndarray]:
    """N 3U CubeSats, random initial tumble and wheel speeds, in a 51.6 deg circular orbit."""
    rng = np.random.default_rng(seed)
    bus = np.array([[0.0485, 0.0011, -0.0007], [0.0011, 0.0479, 0.0009],
                    [-0.0007, 0.0009, 0.0102]])  # 3U, 4 kg, with small products of inertia
    axes = np.eye(3)
    wheel_pos_b = 0.02 * np.eye(3)
    inertia, js = dynamics.total_inertia(bus, axes, [0.13] * 3, [0.0215] * 3, [0.018] * 3,
                                         wheel_pos_b)
    r0, v0 = orbit.elements_to_state(R_EARTH_EQ_M + alt_km * 1e3, 0.001, np.radians(51.6),
                                     0.3, 0.0, 0.0)
    return dict(
        q_bi=euler321_to_quat(*rng.uniform(-np.pi, np.pi, (3, n))),
        omega_bi_b=rng.normal(0.0, np.radians(5.0), (n, 3)),
        wheel_rate=rng.uniform(-300.0, 300.0, (n, 3)),
        inertia_b=np.tile(inertia, (n, 1, 1)), inertia_rate_b=np.zeros((n, 3, 3)),
        wheel_axis_b=np.tile(axes, (n, 1, 1)), wheel_inertia=np.tile(js, (n, 1)),
        torque_b=np.zeros((n, 3)), wheel_torque=np.zeros((n, 3)),
        r_i=np.tile(r0, (n, 1)), v_i=np.tile(v0, (n, 1)),
        mass_kg=np.full(n, 4.0), dry_mass_kg=np.full(n, 4.0),
    )


def invariants(s: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Inertial angular momentum (N, 3) and rotational kinetic energy (N,)."""
    n = s["q_bi"].shape[0]
    h_i, t = np.empty((n, 3)), np.empty(n)
    h_b = np.empty(3)
    for k in range(n):
        args = (s["inertia_b"][k], s["wheel_axis_b"][k], s["wheel_inertia"][k])
        dynamics.angular_momentum_b_k(s["omega_bi_b"][k], s["wheel_rate"][k], *args, h_b)
        h_i[k] = quat_to_dcm(s["q_bi"][k]).T @ h_b
        t[k] = dynamics.kinetic_energy_k(s["omega_bi_b"][k], s["wheel_rate"][k], *args)
    return h_i, t


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--n-spacecraft", type=int, default=64, help="batch size N (default 64)")
    ap.add_argument("--dt-s", type=float, default=0.1, help="step [s] (default 0.1)")
    ap.add_argument("--alt-km", type=float, default=500.0, help="orbit altitude [km]")
    ap.add_argument("--rerun", metavar="PATH", default=None,
                    help="then record a B-dot detumble and a PD pointing episode (seed 0) to a "
                    "rerun .rrd file (needs the viz extra; open it with `rerun PATH`)")
    ap.add_argument("--spawn", action="store_true",
                    help="then stream those episodes to a new rerun viewer")
    args = ap.parse_args(argv)
    if args.rerun is not None and not args.rerun.endswith(".rrd"):
        ap.error("--rerun PATH must end in .rrd")
    if args.n_spacecraft < 1 or not 0.0 < args.dt_s <= 10.0 or args.alt_km < 150.0:
        ap.error("need --n-spacecraft >= 1, 0 < --dt-s <= 10, --alt-km >= 150")

    n = args.n_spacecraft
    s = build(n, args.alt_km)
    period_s = float(orbit.orbital_period(np.linalg.norm(s["r_i"][0]) / (1 - 0.001)))
    n_steps = int(round(period_s / args.dt_s))
    h0, t0 = invariants(s)
    el0 = orbit.state_to_elements(s["r_i"][0], s["v_i"][0])
    print(f"cubesat-env physics demo: {n} x 3U CubeSat, 3 wheels, {args.alt_km:.0f} km, "
          f"51.6 deg, one orbit = {period_s:.0f} s in {n_steps} steps of {args.dt_s} s")

    ok = np.ones(n, dtype=np.bool_)
    zeros3 = np.zeros((n, 3))
    t_start = time.perf_counter()
    chunk = max(1, n_steps // 10)
    done = 0
    while done < n_steps:
        k = min(chunk, n_steps - done)
        dynamics.attitude_propagate(s["q_bi"], s["omega_bi_b"], s["wheel_rate"], s["inertia_b"],
                                    s["inertia_rate_b"], s["wheel_axis_b"], s["wheel_inertia"],
                                    s["torque_b"], s["wheel_torque"], args.dt_s, dynamics.RK4,
                                    k, ok)
        orbit.orbit_rk4_propagate(s["r_i"], s["v_i"], s["mass_kg"], s["dry_mass_kg"], zeros3,
                                  zeros3, np.zeros(n), args.dt_s, k,
                                  1,  # gravity.GRAVITY_MODELS["j2"]
                                  orbit.MU_EARTH_M3_S2, s["r_i"], s["v_i"], s["mass_kg"])
        if not ok.all():
            raise FloatingPointError(f"non-finite state in spacecraft {np.flatnonzero(~ok)}")
        done += k
        if sys.stdout.isatty():
            print(f"\r  propagated {100 * done / n_steps:5.1f} %", end="", flush=True)
    wall = time.perf_counter() - t_start
    if sys.stdout.isatty():
        print()

    h1, t1 = invariants(s)
    dh = np.linalg.norm(h1 - h0, axis=1) / np.linalg.norm(h0, axis=1)
    de = np.abs(t1 - t0) / t0
    qn = np.abs(np.linalg.norm(s["q_bi"], axis=1) - 1.0)
    el1 = orbit.state_to_elements(s["r_i"][0], s["v_i"][0])
    raan_drift = np.degrees(el1.raan_rad - el0.raan_rad)
    raan_rate = orbit.j2_secular_rates(el0.a_m, el0.ecc, el0.inc_rad)[0]
    body_z_hill = dcm_hill_i(s["r_i"][0], s["v_i"][0]) @ quat_to_dcm(s["q_bi"][0]).T[:, 2]
    print(f"  max |dH_i|/|H_i|          {dh.max():.1e}   (angular momentum, torque-free)")
    print(f"  max |dT|/T                {de.max():.1e}   (rotational kinetic energy)")
    print(f"  max ||q| - 1|             {qn.max():.1e}")
    print(f"  RAAN drift over one orbit {raan_drift:+.4f} deg "
          f"(J2 secular rate predicts {np.degrees(raan_rate) * period_s:+.4f} deg)")
    print(f"  spacecraft 0 body z-axis in the Hill frame: {np.round(body_z_hill, 3)}")
    print(f"  speed: {n * n_steps / wall:,.0f} spacecraft-steps/s "
          f"(attitude + orbit, N = {n}, {wall:.2f} s wall)")
    if args.rerun or args.spawn:
        record_episodes(args.rerun, args.spawn)


def record_episodes(path: str | None, spawn: bool = False) -> str | None:
    """One B-dot episode of the detumble task and one PD episode of the pointing task
    (seed 0, run to their end) sent to rerun (cubesat_env.viz.rerun_log.record)."""
    try:
        from agents.rollout import collect_episodes  # installed with cubesat-env
    except ImportError as e:
        raise ImportError("--rerun needs the agents package (installed with cubesat-env, or "
                          "the repository root on the path)") from e
    from ..tasks import ENV_ID
    from .viz.rerun_log import record

    rollouts = (collect_episodes(ENV_ID["detumble"], "bdot", [0])
                + collect_episodes(ENV_ID["pointing"], "pd", [0]))
    out = record(rollouts, path=path, spawn=spawn)
    for r in rollouts:
        m = r["meta"]
        print(f"  rerun: {m['env_id']} {m['agent']}, {r['t_s'][-1]:.0f} s, success {m['success']}")
    if out:
        print(f"  rerun recording written to {out} (open it with: rerun {out})")
    return out


if __name__ == "__main__":
    main()
