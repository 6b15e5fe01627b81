#!/usr/bin/env python
"""What each part of an environment step costs, per spacecraft, measured side by side.

Each part is the same compiled kernel the task step calls, timed in its own compiled loop over
N lanes (one core, no Python in the loop), next to the whole compiled step
(``BatchCore.step``, serial) on the same lanes:

* attitude: one RK4 substep of the rigid body + wheels with every external torque evaluated in
  each stage, and the stage inputs of the substep (x substeps per control period);
* actuators: the magnetorquer (detumble) or reaction-wheel (pointing) model per substep;
* orbit: one RK4 step of the period (J2 + held drag/SRP force);
* environment: IGRF field, Sun/Moon (cached), shadow, density, disturbance torques/force;
* sensors: gyro + magnetometer (detumble); gyro + star-tracker heads + magnetometer + fine sun
  sensor (pointing);
* MEKF: propagation + every measurement update (the "estimate" source);
* rest: the remainder (task logic, observation, reward, info rows, call overhead).

    python bench/bench_step_parts.py [--lanes 256] [--reps 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import literally, njit, types

from cubesat_env import simulator as S
from cubesat_env._packed import pack, unpack
from cubesat_env._stack import stack_empty, stack_zeros
from cubesat_env.actuators.magnetorquers import MTQ_CMD_NORMALIZED, magnetorquer_k
from cubesat_env.actuators.wheels import reaction_wheel_k
from cubesat_env.coupled import HELD_ROWS
from cubesat_env.envs import kernels as K
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.kernels import MAX_ATT_STATE, MAX_COILS, MAX_WHEELS
from cubesat_env.envs.spec import resolve
from cubesat_env.estimation.mekf import (
    mekf_propagate_k,
    mekf_update_star_tracker_k,
    mekf_update_vector_k,
)

# Each part runs in its own compiled loop over the lanes under the step's own conditions: the
# arrays packed into one table and rebuilt without an owner (cubesat_env._packed), scratch on the
# stack, no numba runtime (so no reference counts), the per-lane helpers inlined.


@njit(cache=True, _nrt=False)
def _attitude(table, layout, dt, reps):
    state, params, models, out, wheel_u, r_end, v_end = unpack(table, literally(layout))
    nw = state.wheel_rate.shape[1]
    x, y = stack_empty(MAX_ATT_STATE)[:7 + nw], stack_empty(MAX_ATT_STATE)[:7 + nw]
    work = stack_empty((5, MAX_ATT_STATE))
    held = stack_empty((3, HELD_ROWS, 3))
    dip = stack_zeros(3)
    r_s, v_s = stack_empty(3), stack_empty(3)
    for _ in range(reps):
        for n in range(state.q_bi.shape[0]):
            # one substep as in the task step: its stage inputs, then the coupled RK4 step
            K._held_substep(n, 1, 4, 4.0 * dt, state, params, models, out, r_end[n], v_end[n],
                            dip, held, r_s, v_s)
            S._attitude_lane(n, state, params, models, held, wheel_u[n], dt, 0, x, y, work)


@njit(cache=True, _nrt=False)
def _magnetorquers(table, layout, dt, reps):
    out, mtq, m_coil, dipole_b, torque_b, current_a = unpack(table, literally(layout))
    cmd = stack_empty(MAX_COILS)[:m_coil.shape[1]]
    cmd[:] = 0.5
    for _ in range(reps):
        for n in range(out.mag_b.shape[0]):
            magnetorquer_k(cmd, MTQ_CMD_NORMALIZED, mtq.axes_b[n], mtq.dipole_per_amp_am2_a[n],
                           mtq.resistance_ohm[n], mtq.max_current_a[n], mtq.max_dipole_am2[n],
                           mtq.tau_s[n], dt, out.mag_b[n], m_coil[n], dipole_b[n], torque_b[n],
                           current_a[n])


@njit(cache=True, _nrt=False)
def _wheels(table, layout, dt, reps):
    state, rw, u_net, u_mot, tsat, ssat = unpack(table, literally(layout))
    u = stack_empty(MAX_WHEELS)[:state.wheel_rate.shape[1]]
    u[:] = 1e-4
    for _ in range(reps):
        for n in range(state.q_bi.shape[0]):
            reaction_wheel_k(u, state.wheel_rate[n], rw.max_torque_nm[n], rw.max_speed_rad_s[n],
                             rw.knee_speed_rad_s[n], rw.coulomb_nm[n], rw.viscous_nms[n],
                             rw.omega_eps_rad_s[n], rw.efficiency[n], rw.winding_loss_w_nm2[n],
                             rw.idle_power_w[n], rw.accel_gain_rad_s2_nm[n],
                             rw.guard_band_rad_s2[n], dt, u_net[n], u_mot[n], tsat[n], ssat[n])


@njit(cache=True, _nrt=False)
def _orbit(table, layout, period, reps):
    state, params, models, out = unpack(table, literally(layout))
    r_new, v_new, m_new = stack_empty((1, 3)), stack_empty((1, 3)), stack_empty(1)
    z3 = stack_zeros(3)
    for _ in range(reps):
        for n in range(state.q_bi.shape[0]):
            S.orbit_lane(n, state, params, models, out, z3, 0.0, period, r_new, v_new, m_new)


@njit(cache=True, _nrt=False)
def _environment(table, layout, reps):
    state, params, models, out, ok = unpack(table, literally(layout))
    n = state.q_bi.shape[0]
    for _ in range(reps):
        for lo in range(0, n, K.CHUNK_LANES):
            K.environment_stage(lo, min(n, lo + K.CHUNK_LANES), state, params, models, out, ok)


@njit(cache=True, _nrt=False)
def _detumble_sensors(table, layout, period, reps):
    a, tick = unpack(table, literally(layout))
    z3 = stack_zeros(3)
    for _ in range(reps):
        tick[0] += 1.0  # a sample is due at every control period, as in the step
        for n in range(a.state.q_bi.shape[0]):
            t = a.state.t_s[n] + tick[0] * period
            K._gyro_lane(n, a, t)
            K._magnetometer_lane(n, a, z3, t)


@njit(cache=True, _nrt=False)
def _pointing_sensors(table, layout, period, reps):
    a, tick = unpack(table, literally(layout))
    z3 = stack_zeros(3)
    for _ in range(reps):
        tick[0] += 1.0  # a sample is due at every control period, as in the step
        for n in range(a.state.q_bi.shape[0]):
            t = a.state.t_s[n] + tick[0] * period
            K._gyro_lane(n, a, t)
            K._star_trackers_lane(n, a, t)
            K._vector_sensors_lane(n, a, t, z3)


@njit(cache=True, _nrt=False)
def _mekf(table, layout, n_heads, period, reps):
    (state, out, q_hat, beta_hat, p_hat, gyro_out, gyro_p, est_work, mtm_out, mtm_std, st_out,
     st_cov) = unpack(table, literally(layout))
    for _ in range(reps):
        for n in range(state.q_bi.shape[0]):
            w = est_work[n]
            mekf_propagate_k(q_hat[n], beta_hat[n], p_hat[n], gyro_out[n], period,
                             gyro_p.sigma_v_rad_per_sqrt_s[n], gyro_p.sigma_u_rad_per_s_sqrt_s[n],
                             w)
            for h in range(n_heads):
                mekf_update_star_tracker_k(q_hat[n], beta_hat[n], p_hat[n],
                                           st_out[n * n_heads + h], st_cov[n * n_heads + h],
                                           np.inf, w)
            mekf_update_vector_k(q_hat[n], beta_hat[n], p_hat[n], mtm_out[n], out.mag_i[n],
                                 mtm_std[n], np.inf, w)


def _per_lane_us(f, arrays: tuple, scalars: tuple, n: int, reps: int) -> float:
    """Best of 5 timings of f(table, layout, *scalars, reps) [us per lane]."""
    table, layout = pack(arrays)
    sig = (f.typeof_pyval(table), types.literal(layout),
           *(f.typeof_pyval(x) for x in scalars), types.int64)
    f.compile(sig)
    entry = f.overloads[sig].entry_point
    entry(table, layout, *scalars, 1)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        entry(table, layout, *scalars, reps)
        best = min(best, time.perf_counter() - t0)
    return best / reps / n * 1e6


def parts(task: str, n: int, reps: int) -> list[tuple[str, float]]:
    c = BatchCore(resolve(task), n, parallel=False)
    c.reset_lanes(np.arange(n), list(range(n)))
    a = np.zeros((n, c.act_dim))
    c.step(a)
    spec = c.spec
    dt, period, n_sub = spec.physics_dt_s, spec.control_period_s, spec.n_substeps
    whole = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(reps):
            c.step(a)
        whole = min(whole, (time.perf_counter() - t0) / reps / n * 1e6)
    wheel_u = np.zeros((n, c.n_wheels))
    r_end = c.state.r_i + c.state.v_i * period
    v_end = c.state.v_i.copy()
    rows = [("attitude RK4 substeps (torques in every stage)", n_sub * _per_lane_us(
        _attitude, (c.state, c.params, c.models, c.out, wheel_u, r_end, v_end), (dt,), n,
        reps))]
    if c.is_pointing:
        rows.append(("reaction wheels (per substep)", n_sub * _per_lane_us(
            _wheels, (c.state, c.rw, c.wheel_u_net, c.wheel_u_motor, c.tsat, c.ssat), (dt,), n,
            reps)))
    else:
        rows.append(("magnetorquers (per substep)", n_sub * _per_lane_us(
            _magnetorquers, (c.out, c.mtq, c.m_coil, c.dipole_b, c.torque_b, c.current_a),
            (dt,), n, reps)))
    rows.append(("orbit RK4 step", _per_lane_us(_orbit, (c.state, c.params, c.models, c.out),
                                                (period,), n, reps)))
    rows.append(("environment", _per_lane_us(
        _environment, (c.state, c.params, c.models, c.out, np.ones(n, dtype=np.bool_)), (), n,
        reps)))
    if c.is_pointing:
        rows.append(("sensors", _per_lane_us(_pointing_sensors, (c._record, np.zeros(1)),
                                             (period,), n, reps)))
        mtm_out, mtm_std, n_heads = c.mtm_out, c.mtm_p.noise_std_t, c.n_heads
        st_out, st_cov = c.st_out, c.st_cov
    else:
        rows.append(("sensors", _per_lane_us(_detumble_sensors, (c._record, np.zeros(1)),
                                             (period,), n, reps)))
        mtm_out, mtm_std, n_heads = c.mtm_out, c.mtm_p.noise_std_t, 0
        st_out, st_cov = np.zeros((n, 4)), np.zeros((n, 3, 3))
    if spec.observation_source == "estimate":
        q_hat, beta_hat, p_hat = c.q_hat.copy(), c.beta_hat.copy(), c.p_hat.copy()
        rows.append(("MEKF", _per_lane_us(_mekf, (
            c.state, c.out, q_hat, beta_hat, p_hat, c.gyro_out, c.gyro_p, c.est_work, mtm_out,
            mtm_std, st_out, st_cov), (n_heads, period), n, reps)))
    rows.append(("rest (task logic, obs, reward, info rows, calls)",
                 whole - sum(t for _, t in rows)))
    rows.append(("whole compiled step", whole))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--lanes", type=int, default=256, help="lanes per timing (one core)")
    ap.add_argument("--reps", type=int, default=200, help="steps per timing")
    args = ap.parse_args()
    for task in ("detumble", "pointing"):
        rows = parts(task, args.lanes, args.reps)
        whole = rows[-1][1]
        print(f"{task}: cost per spacecraft per control period (one core, N = {args.lanes})")
        for name, us in rows:
            print(f"  {name:<50s} {us:7.2f} us  {100 * us / whole:5.1f} %")


if __name__ == "__main__":
    main()
