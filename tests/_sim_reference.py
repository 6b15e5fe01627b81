"""The simulator step as it was hand-written before it ran on the step pipeline: the
reference that tests/test_pipeline.py compares the generated ``simulator.sim_step`` with, bit
for bit (same per-lane functions, the old order of calls)."""

import numpy as np
from numba import njit

from cubesat_env._stack import stack_empty, stack_zeros
from cubesat_env.atmosphere import density_k
from cubesat_env.constants import DAY_S
from cubesat_env.coupled import HELD_ROWS, held_dipole_k, held_fill_k, hermite_k
from cubesat_env.eclipse import shadow_fraction_k
from cubesat_env.magnetic import _mag_field_i_work_k
from cubesat_env.radiation import solar_pressure_k
from cubesat_env.simulator import (
    _attitude_lane,
    _commit_attitude,
    _sun_cache,
    commit_orbit,
    environment_body,
    orbit_lane,
)


@njit(cache=True)
def sim_step_reference(state, params, models, torque_ctrl_b, wheel_torque, force_thrust_b,
                       mdot_kg_s, dt_s, method, out, ok):
    """simulator.sim_step as it was hand-written before it ran on the step pipeline (commit
    44b9e7f), on the same per-lane functions: the reference of its bit-identity.

    torque_ctrl_b (N, 3) [N m] external control torque (magnetorquers, thrusters), body-fixed
    and held over the step; wheel_torque (N, W) [N m] wheel motor torques; force_thrust_b
    (N, 3) [N] thrust in body axes; mdot_kg_s (N,) propellant flow; method a ``dynamics``
    integration code. ok (N,) receives False where a spacecraft's new state would be
    non-finite: that spacecraft's attitude and orbit are left as they were (the front end
    raises).
    """
    nw = state.wheel_rate.shape[1]
    work = stack_empty((10, 3))
    x, y = np.empty(7 + nw), np.empty(7 + nw)
    att_work = np.empty((5, 7 + nw))
    held = stack_empty((3, HELD_ROWS, 3))
    b_end, b_mid = stack_empty(3), stack_empty(3)
    r_mid, v_mid = stack_empty(3), stack_empty(3)
    zero3 = stack_zeros(3)
    r_new, v_new, m_new = stack_empty((1, 3)), stack_empty((1, 3)), stack_empty(1)
    mu = models.mu_m3_s2
    for n in range(state.t_s.shape[0]):
        ok[n] = orbit_lane(n, state, params, models, out, force_thrust_b[n], mdot_kg_s[n],
                           dt_s, r_new, v_new, m_new)
        if not ok[n]:
            continue
        # the attitude-independent environment at the end of the step (stored at the commit)
        jd1 = state.epoch_jd_utc[n] + (state.t_s[n] + dt_s) / DAY_S
        _sun_cache(n, jd1, state, models)
        sun_i = state.sun_i[n]
        _mag_field_i_work_k(r_new[0], jd1, models.magnetic, models.mag_g_t, models.mag_h_t,
                            models.mag_epochs_yr, models.mag_nmax, work[:6], b_end)
        nu1 = shadow_fraction_k(r_new[0], sun_i, models.shadow)
        rho1 = density_k(r_new[0], jd1, models.atmosphere)
        p1 = solar_pressure_k(r_new[0], sun_i, nu1)
        # the attitude torques' inputs at the RK4 stage times: the orbit by Hermite
        # interpolation of the step's ends, field, density and pressure linear between them
        rho0, p0 = out.rho_kg_m3[n], out.pressure_n_m2[n]
        hermite_k(state.r_i[n], state.v_i[n], r_new[0], v_new[0], dt_s, 0.5, r_mid, v_mid)
        for j in range(3):
            b_mid[j] = 0.5 * (out.mag_i[n, j] + b_end[j])
        tau = torque_ctrl_b[n]
        held_fill_k(held[0], state.r_i[n], state.v_i[n], sun_i, out.mag_i[n], rho0, p0, mu, tau)
        held_fill_k(held[1], r_mid, v_mid, sun_i, b_mid, 0.5 * (rho0 + rho1), 0.5 * (p0 + p1),
                    mu, tau)
        held_fill_k(held[2], r_new[0], v_new[0], sun_i, b_end, rho1, p1, mu, tau)
        for k in range(3):
            held_dipole_k(held[k], models.disturbances, zero3, params.m_res_b[n])
        ok[n] = _attitude_lane(n, state, params, models, held, wheel_torque[n], dt_s, method,
                               x, y, att_work)
        if ok[n]:
            _commit_attitude(n, state, y)
            commit_orbit(n, state, dt_s, r_new, v_new, m_new)
            for j in range(3):
                out.mag_i[n, j] = b_end[j]
            out.nu[n], out.rho_kg_m3[n], out.pressure_n_m2[n] = nu1, rho1, p1
            environment_body(n, state, params, models, out, work)
