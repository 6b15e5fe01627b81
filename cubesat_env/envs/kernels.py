"""Compiled stage functions of the tasks and the layouts they share with
:mod:`cubesat_env.envs.core`; :mod:`cubesat_env.envs.pipeline` composes them into one step
(the stage order, the drivers and each task's declaration of its stages live there).

Layouts:
* ``task`` (N, TASK_SIZE) per-lane task state: the success timer, the previous measured field
  (detumble), the dead-reckoned attitude (pointing), the target quaternion and kind;
* ``tp`` (P,) task parameters, indices ``TP_*``;
* ``terms`` (N, 3) reward terms: [rate or pointing error term, effort term, terminal term];
* ``inf`` (N, info_size) info rows, columns ``I_*``.

Stage functions take the task's arrays record ``a`` (:mod:`.records`) and a chunk of lanes
lo..hi-1 (or one lane n): the common ones (orbit, the commit and space environment, the held
substep inputs, the coils' substep) and, per task, its commands, actuators, sensors, estimator
and task stage (target, observation, reward, episode end, info). Within a control period the
orbit takes one RK4 step of the period first (force rotated to ECI with the attitude at the
start of the period, as in ``simulator.sim_step``), then the actuators and the attitude
advance in ``physics_dt_s`` substeps. Each substep is one coupled RK4 step
(``cubesat_env.coupled``): gravity-gradient, drag, SRP, residual-dipole and coil torques are
evaluated in every stage from that stage's attitude, with the orbit at the stage time (Hermite
interpolation of the period's RK4 step) and the field, Sun, density and pressure of the
period's start held over the period (docs/environment.md gives the error of that hold). The
environment is evaluated once at the end of the period (what the sensors measure).

Everything here but the first-samples kernels is inlined into the pipeline's chunk function
(``inline="always"``: a call that passes NamedTuples of arrays copies every field of every
array), which compiles without numba's runtime (``_nrt=False``) and keeps its scratch on the
stack (:mod:`cubesat_env._stack`). All of this was measured with ``perf``
(docs/simulator_benchmarks.md, "Where the time goes").
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._stack import stack_empty, stack_zeros
from ..actuators.magnetorquers import MTQ_CMD_NORMALIZED, magnetorquer_k
from ..actuators.wheels import reaction_wheel_k
from ..constants import DAY_S, MU_EARTH_M3_S2
from ..control.targets import (
    SUN_AXIS_B,
    SUN_SECONDARY_B,
    TARGET_GROUND,
    ground_target_i_k,
    pointing_target_i_k,
)
from ..coupled import HELD_ROWS, held_dipole_k, held_fill_k, hermite_k
from ..estimation.mekf import (
    mekf_propagate_k,
    mekf_update_star_tracker_k,
    mekf_update_vector_k,
)
from ..magnetic import (
    GEO_ROWS,
    IGRF_LANES,
    MAG_IGRF,
    field_geometry_k,
    field_to_eci_k,
    igrf_synth_lanes_k,
)
from ..rotations import (
    quat_angle_k,
    quat_error_k,
    quat_propagate_exact_k,
    quat_rotate_k,
)
from ..sensors.gyro import gyro_sample_k
from ..sensors.magnetometer import magnetometer_sample_k
from ..sensors.star_tracker import star_tracker_sample_k
from ..sensors.sun import fine_sun_sample_k
from ..simulator import (  # noqa: F401  (CHUNK_LANES, MAX_*: kernels' names too)
    CHUNK_LANES,
    MAX_ATT_STATE,
    MAX_COILS,
    MAX_WHEELS,
    _environment_one,
    commit_orbit,
    environment_after_field,
    orbit_lane,
)
from .records import STREAM_FINE_SUN, STREAM_GYRO, STREAM_MAGNETOMETER, star_tracker_stream

# task-state columns
T_TIMER = 0  # time spent inside the success region [s]
T_PREV_MAG = 1  # 1..3 previous measured field [T] (detumble)
T_Q_OBS = 4  # 4..7 dead-reckoned measured attitude (pointing)
T_Q_REF = 8  # 8..11 target attitude q_ri
T_KIND = 12  # target kind (a code of control.targets.TARGETS)
T_W_REF = 13  # 13..15 target rate omega_ri, ECI axes [rad/s]
T_DONE_OK = 16  # 1 once success was reached this episode
T_SAT_TIMER = 17  # time a wheel has been speed-saturated without a break [s] (pointing)
# ground target (control.targets.TARGET_GROUND): the site and the tracking geometry of the
# last target update
T_SITE_E = 18  # 18..20 site position, ECEF [m]
T_SITE_UP = 21  # 21..23 site's unit geodetic up, ECEF
T_AXIS_B = 24  # 24..26 instrument axis (body, unit)
T_SECONDARY_B = 27  # 27..29 secondary body axis (unit, not parallel to the instrument axis)
T_A_REF = 30  # 30..32 target acceleration alpha_ri, ECI axes [rad/s^2]
T_GEO = 33  # 33..35 elevation seen from the site [rad], range [m], time to closest approach [s]
# the action-change reward term (pointing family): the previous step's clipped action (wheels,
# then coils; zero after a reset), this step's mean squared change of it, and the weighted term
T_PREV_ACTION = 36  # 36..36 + MAX_WHEELS + MAX_COILS - 1
T_ACTION_CHANGE = T_PREV_ACTION + MAX_WHEELS + MAX_COILS  # mean((a_t - a_{t-1})^2) [-]
T_ACTION_CHANGE_TERM = T_ACTION_CHANGE + 1  # the weighted reward term of the last step
TASK_SIZE = T_ACTION_CHANGE_TERM + 1

# task parameters
TP_DT = 0  # physics step [s]
TP_NSUB = 1  # substeps per action
TP_PERIOD = 2  # control period [s]
TP_MAX_T = 3  # episode time limit [s]
TP_SUCCESS = 4  # success threshold: rate [rad/s] (detumble) / error [rad] (pointing)
TP_DWELL = 5  # dwell inside the success region [s]
TP_FAIL_RATE = 6  # failure: |omega| above [rad/s]
TP_EFFORT = 7  # weight of the effort reward term (task key reward.effort)
TP_RATE_SCALE = 8  # observation scale of rates [rad/s]
TP_SOURCE = 9  # observation source: SRC_SENSORS, SRC_TRUTH or SRC_ESTIMATE
TP_SAT_FAIL = 10  # failure: a wheel speed-saturated for this long [s] (pointing)
TP_END_ON_SUCCESS = 11  # 1: success ends the episode (mission); 0: it only sets the flag
TP_W_STATE = 12  # weight of the state reward term (task key reward.state)
TP_W_TERMINAL = 13  # weight of the terminal reward term (task key reward.terminal)
TP_MIN_ELEV = 14  # ground target: visible at elevations >= this [rad]
TP_HIDDEN_W = 15  # ground target: factor of the state term while the site is not visible
TP_W_ACTION_CHANGE = 16  # weight of the action-change reward term (task key reward.action_change)
TP_SIZE = 17
SRC_SENSORS, SRC_TRUTH, SRC_ESTIMATE = 0.0, 1.0, 2.0

# per-lane info rows (N, info_size(task, W)): what ``info`` carries, written by the kernels
I_T = 0  # time since reset [s]
I_Q = 1  # 1..4 true q_bi
I_W = 5  # 5..7 true omega_bi_b [rad/s]
I_RATE = 8  # |omega_bi_b| [deg/s]
I_R = 9  # 9..11 r_i [m]
I_MAG_B = 12  # 12..14 true field in body axes [T]
I_SUN_FRACTION = 15  # illuminated fraction of the Sun disc
I_TERMS = 16  # 16..18 reward terms [state, effort, terminal]
I_SUCCESS = 19  # 1 once success was reached this episode
I_POWER = 20  # actuator electrical power [W]
I_SUN_B = 21  # 21..23 unit Sun vector (from the spacecraft) in body axes
I_TASK = 24  # task-specific columns from here
# detumble
I_DIPOLE = 24  # 24..26 period-mean dipole [A m^2]
I_MTM_VALID = 27  # magnetometer reading valid
I_EST_RATE_ERR = 28  # |omega_hat - omega| [deg/s] (estimate source; else NaN)
I_D_WHEEL = 29  # wheel rates (W) [rad/s]
# pointing
I_ATT_ERR = 24  # true attitude error to the target [deg]
I_Q_RI = 25  # 25..28 target attitude q_ri
I_ST_VALID = 29  # number of star-tracker heads with a fix
I_EST_ERR = 30  # estimate error angle [deg] (estimate source; else NaN)
I_EST_3SIG = 31  # 31..33 MEKF 3-sigma attitude bounds per body axis [deg]
I_EST_BIAS = 34  # 34..36 estimated gyro bias [rad/s]
I_P_WHEEL = 37  # wheel rates (W) [rad/s], then torque-saturated (W), speed-saturated (W)
# mission: then the period-mean dipole (3) [A m^2]
# ground target: then [elevation [deg], visible, range [m], time to closest approach [s]]
GROUND_INFO = 4


def info_size(task: str, n_wheels: int) -> int:
    """Columns of the info rows of a task with n_wheels wheels."""
    if task == "detumble":
        return I_D_WHEEL + n_wheels
    extra = {"mission": 3, "ground_target": GROUND_INFO}.get(task, 0)
    return I_P_WHEEL + 3 * n_wheels + extra


#: variants of the pointing family's shared stages (compile-time constants of each task's own
#: stage functions, never read from the arrays)
POINTING, MISSION, GROUND = 0, 1, 2

MAG_SCALE_T = 5.0e-5  # observation scale of the field (LEO field magnitude)
#: ground-target observation scales: alpha_ri by rate scale / ALPHA_TIME_S, the time to
#: closest approach by T_CLOSEST_SCALE_S
ALPHA_TIME_S = 100.0
T_CLOSEST_SCALE_S = 600.0
GROUND_OBS = 6  # ground target's observation columns after the pointing ones
# lanes per chunk and the stack scratch sizes of a step: the simulator's (it runs the same
# step template), checked when a task is resolved
if CHUNK_LANES > IGRF_LANES:
    raise ImportError("CHUNK_LANES must not exceed magnetic.IGRF_LANES")


@njit(cache=True, inline="always")
def _norm3(v):
    return np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


@njit(cache=True, inline="always")
def _common_info_lane(n, state, out, terms, task, power_w, inf):
    """The task-independent columns of lane n's info row."""
    row = inf[n]
    row[I_T] = state.t_s[n]
    for j in range(4):
        row[I_Q + j] = state.q_bi[n, j]
    for j in range(3):
        row[I_W + j] = state.omega_bi_b[n, j]
        row[I_R + j] = state.r_i[n, j]
        row[I_MAG_B + j] = out.mag_b[n, j]
        row[I_TERMS + j] = terms[n, j]
        row[I_SUN_B + j] = out.sun_hat_b[n, j]
    row[I_RATE] = np.degrees(_norm3(state.omega_bi_b[n]))
    row[I_SUN_FRACTION] = out.nu[n]
    row[I_SUCCESS] = task[n, T_DONE_OK]
    row[I_POWER] = power_w[n]


@njit(cache=True, inline="always")
def _gyro_lane(n, a, t):
    """Sample lane n's gyro (its "gyro" noise stream) at time t into a.gyro_out[n]; returns
    valid (a: the task's arrays record)."""
    return gyro_sample_k(a.gyro_p, a.gyro_s, n, a.state.omega_bi_b[n], a.rng[n, STREAM_GYRO], t,
                         a.gyro_out[n])


@njit(cache=True, inline="always")
def _magnetometer_lane(n, a, dipole_b, t):
    """Sample lane n's magnetometer ("magnetometer" stream; dipole_b (3,) the coils' dipole it
    couples to) at time t into a.mtm_out[n] and a.mtm_valid[n]."""
    a.mtm_valid[n] = magnetometer_sample_k(a.mtm_p, a.mtm_s, n, a.out.mag_b[n], dipole_b,
                                           a.rng[n, STREAM_MAGNETOMETER], t, a.mtm_out[n])


@njit(cache=True, inline="always")
def _star_trackers_lane(n, a, t):
    """Sample every star-tracker head of lane n (row n H + h of the head arrays, stream
    :func:`~.records.star_tracker_stream` (h)) at time t; returns the first head with a fix
    (-1: none)."""
    state = a.state
    n_heads = a.st_out.shape[0] // state.q_bi.shape[0]
    first = -1
    for h in range(n_heads):
        r = n * n_heads + h
        a.st_valid[r] = star_tracker_sample_k(
            a.st_p, a.st_s, r, state.q_bi[n], state.omega_bi_b[n], state.r_i[n],
            state.sun_i[n], state.moon_i[n], a.rng[n, star_tracker_stream(h)], t, a.st_out[r])
        if a.st_valid[r] and first < 0:
            first = h
    return first


@njit(cache=True, inline="always")
def _detumble_obs_lane(n, state, out, mtm_out, gyro_out, beta_hat, task, tp, obs):
    """Observation of lane n: [B_meas/5e-5 T, omega/scale, dB/dt/(5e-5 T scale)] (omega: the
    gyro, the gyro less the MEKF's bias estimate, or the truth, by the source)."""
    period = tp[TP_PERIOD]
    scale = tp[TP_RATE_SCALE]
    for j in range(3):
        if tp[TP_SOURCE] == SRC_TRUTH:
            b, w = out.mag_b[n, j], state.omega_bi_b[n, j]
        elif tp[TP_SOURCE] == SRC_ESTIMATE:
            b, w = mtm_out[n, j], gyro_out[n, j] - beta_hat[n, j]
        else:
            b, w = mtm_out[n, j], gyro_out[n, j]
        obs[n, j] = b / MAG_SCALE_T
        obs[n, 3 + j] = w / scale
        obs[n, 6 + j] = (b - task[n, T_PREV_MAG + j]) / period / (MAG_SCALE_T * scale)
        task[n, T_PREV_MAG + j] = b


@njit(cache=True, inline="always")
def _detumble_info_lane(n, state, out, gyro_out, dipole_b, mtm_valid, beta_hat, terms, task,
                        tp, power_w, inf):
    _common_info_lane(n, state, out, terms, task, power_w, inf)
    row = inf[n]
    for j in range(3):
        row[I_DIPOLE + j] = dipole_b[n, j]
    row[I_MTM_VALID] = 1.0 if mtm_valid[n] else 0.0
    if tp[TP_SOURCE] == SRC_ESTIMATE:
        e = stack_empty(3)
        for j in range(3):
            e[j] = gyro_out[n, j] - beta_hat[n, j] - state.omega_bi_b[n, j]
        row[I_EST_RATE_ERR] = np.degrees(_norm3(e))
    else:
        row[I_EST_RATE_ERR] = np.nan
    for j in range(state.wheel_rate.shape[1]):
        row[I_D_WHEEL + j] = state.wheel_rate[n, j]


@njit(cache=True, inline="always")
def _start_mekf_lane(n, q0, gyro_p, q_hat, beta_hat, p_hat):
    """MEKF start of lane n at q0 with P0 = (1 deg)^2 per attitude axis and the gyro's
    turn-on bias spread, beta_hat = the configured mean bias."""
    att_var = np.radians(1.0) ** 2
    q_hat[n] = q0
    p_hat[n] = 0.0
    for j in range(3):
        beta_hat[n, j] = gyro_p.bias_rad_s[n, j]
        p_hat[n, j, j] = att_var
        p_hat[n, 3 + j, 3 + j] = max(gyro_p.bias_std_rad_s[n, j], 1e-6) ** 2


@njit(cache=True)
def detumble_first_samples(lanes, a):
    """First sensor readings, estimator start and observation of freshly reset lanes (no
    previous field yet: the field finite difference starts at zero); a: DetumbleArrays. The
    MEKF starts at a.q_start (N, 4): the attitude handed over at separation (the deployer's,
    1 deg off)."""
    (state, out, gyro_p, gyro_out, mtm_out, mtm_valid, q_hat, beta_hat, p_hat, dipole_b, terms,
     power_w, task, tp, obs, inf) = (a.state, a.out, a.gyro_p, a.gyro_out, a.mtm_out,
                                     a.mtm_valid, a.q_hat, a.beta_hat, a.p_hat, a.dipole_b,
                                     a.terms, a.power_w, a.task, a.tp, a.obs, a.inf)
    zero = stack_zeros(3)
    for k in range(lanes.shape[0]):
        n = lanes[k]
        t = state.t_s[n]
        a.gyro_valid[n] = _gyro_lane(n, a, t)
        _magnetometer_lane(n, a, zero, t)
        _start_mekf_lane(n, a.q_start[n], gyro_p, q_hat, beta_hat, p_hat)
        for j in range(3):
            b = out.mag_b[n, j] if tp[TP_SOURCE] == SRC_TRUTH else mtm_out[n, j]
            task[n, T_PREV_MAG + j] = b
            dipole_b[n, j] = 0.0
            terms[n, j] = 0.0
        power_w[n] = 0.0
        _detumble_obs_lane(n, state, out, mtm_out, gyro_out, beta_hat, task, tp, obs)
        _detumble_info_lane(n, state, out, gyro_out, dipole_b, mtm_valid, beta_hat, terms, task,
                            tp, power_w, inf)


@njit(cache=True, inline="always")
def _orbit_stage(lo, hi, state, params, models, out, period, ok, r_new, v_new, m_new):
    """Stage 1 of lanes lo..hi-1: the orbit over the period into r_new, v_new (hi - lo, 3),
    m_new (hi - lo,), the force held from its start (rotated by the attitude at the start);
    committed by :func:`_commit_stage` after the attitude substeps. ok[n]: finite."""
    zero3 = stack_zeros(3)
    for n in range(lo, hi):
        i = n - lo
        ok[n] = orbit_lane(n, state, params, models, out, zero3, 0.0, period, r_new[i:i + 1],
                           v_new[i:i + 1], m_new[i:i + 1])


@njit(cache=True, inline="always")
def _commit_stage(lo, hi, state, params, models, out, period, ok, r_new, v_new, m_new):
    """Stage 3: commit the orbit of the good lanes, advance their clock, evaluate their
    environment."""
    for n in range(lo, hi):
        i = n - lo
        if ok[n]:
            commit_orbit(n, state, period, r_new[i:i + 1], v_new[i:i + 1], m_new[i:i + 1])
    environment_stage(lo, hi, state, params, models, out, ok)


@njit(cache=True, inline="always")
def environment_stage(lo, hi, state, params, models, out, ok):
    """The environment of the good lanes lo..hi-1 (at most CHUNK_LANES) at their current
    state; the IGRF synthesis runs over the lanes at once
    (:func:`cubesat_env.magnetic.igrf_synth_lanes_k`: per lane the same arithmetic)."""
    env_work = stack_empty((10, 3))
    geo = stack_empty((GEO_ROWS, CHUNK_LANES))
    b_sph = stack_empty((CHUNK_LANES, 3))
    v_pot = stack_empty(CHUNK_LANES)
    jd = stack_empty(CHUNK_LANES)
    if models.magnetic != MAG_IGRF or hi - lo == 1:  # one lane: the scalar synthesis
        for n in range(lo, hi):
            if ok[n]:
                _environment_one(n, state, params, models, out, env_work)
        return
    for n in range(lo, hi):  # a lane that is not ok keeps its last (finite) state: unused
        jd[n - lo] = state.epoch_jd_utc[n] + state.t_s[n] / DAY_S
        field_geometry_k(state.r_i[n], jd[n - lo], geo, n - lo)
    igrf_synth_lanes_k(hi - lo, geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], models.mag_g_t,
                       models.mag_h_t, models.mag_epochs_yr, models.mag_nmax, b_sph, v_pot)
    for n in range(lo, hi):
        if ok[n]:
            field_to_eci_k(geo, n - lo, b_sph[n - lo], out.mag_i[n])
            environment_after_field(n, jd[n - lo], state, params, models, out, env_work)


@njit(cache=True, inline="always")
def _coils_substep(n, cmd, state, out, mtq, m_coil, dipole_b, torque_b, current_a, dt, mag_b,
                   dipole_sum):
    """Lane n's coils over one substep: dipole_b[n] their substep-mean dipole (the exact mean
    of the first-order coil response; the attitude step crosses it with the field in each RK4
    stage's body frame), added to dipole_sum (3,); torque_b[n] the coil torque at the
    substep's start attitude (the ECI field held over the period, rotated into mag_b (3,)
    scratch). Returns the electrical energy [J]."""
    quat_rotate_k(state.q_bi[n], out.mag_i[n], mag_b)
    energy = dt * magnetorquer_k(cmd, MTQ_CMD_NORMALIZED, mtq.axes_b[n],
                                 mtq.dipole_per_amp_am2_a[n], mtq.resistance_ohm[n],
                                 mtq.max_current_a[n], mtq.max_dipole_am2[n], mtq.tau_s[n], dt,
                                 mag_b, m_coil[n], dipole_b[n], torque_b[n], current_a[n])
    for j in range(3):
        dipole_sum[j] += dipole_b[n, j]
    return energy


@njit(cache=True, inline="always")
def _held_substep(n, k, n_sub, period, state, params, models, out, r1, v1, dipole, held, r_s,
                  v_s):
    """The stage inputs held (3, HELD_ROWS, 3) of substep k of n_sub of lane n's control
    period (``coupled``): the orbit at the stage times by Hermite interpolation between the
    period's start (the state) and its end r1, v1 (3,) (the orbit stage's result, not yet
    committed); the field, density, pressure and Sun of the period's start held over it; the
    coils' substep-mean dipole (3,) plus the residual dipole. Row 0 is the previous substep's
    row 2 for k > 0."""
    mu = models.mu_m3_s2
    r0, v0 = state.r_i[n], state.v_i[n]
    zero3 = stack_zeros(3)
    first = 0 if k == 0 else 1
    if k > 0:
        for row in range(HELD_ROWS):
            for j in range(3):
                held[0, row, j] = held[2, row, j]
    for st in range(first, 3):
        hermite_k(r0, v0, r1, v1, period, (k + 0.5 * st) / n_sub, r_s, v_s)
        held_fill_k(held[st], r_s, v_s, state.sun_i[n], out.mag_i[n], out.rho_kg_m3[n],
                    out.pressure_n_m2[n], mu, zero3)
    for st in range(3):
        held_dipole_k(held[st], models.disturbances, dipole, params.m_res_b[n],
                      params.eddy_k_m4_ohm[n])


@njit(cache=True, inline="always")
def step_constants(a):
    """(substeps, substep [s], control period [s], coils, attitude integration code) of a
    task's step: from its task parameters; RK4 (``dynamics.RK4``)."""
    tp = a.tp
    return int(tp[TP_NSUB]), tp[TP_DT], tp[TP_PERIOD], a.m_coil.shape[1], 0


@njit(cache=True, inline="always")
def orbit_stage(lo, hi, a, period, r_new, v_new, m_new):
    """Stage "orbit" of a task, evaluated: :func:`_orbit_stage` (no thrust)."""
    _orbit_stage(lo, hi, a.state, a.params, a.models, a.out, period, a.ok, r_new, v_new, m_new)


@njit(cache=True, inline="always")
def held_inputs(n, a, k, n_sub, period, r1, v1, dipole, held, r_s, v_s):
    """The stage inputs of a task's attitude substep k: :func:`_held_substep` (the space
    environment of the period's start held)."""
    _held_substep(n, k, n_sub, period, a.state, a.params, a.models, a.out, r1, v1, dipole,
                  held, r_s, v_s)


@njit(cache=True, inline="always")
def commit_stage(lo, hi, a, period, r_new, v_new, m_new):
    """Stages "orbit" committed and "space environment" of a task: :func:`_commit_stage`."""
    _commit_stage(lo, hi, a.state, a.params, a.models, a.out, period, a.ok, r_new, v_new,
                  m_new)


# ------------------------------------------------------------------------------------------
# detumble stages (composed by cubesat_env.envs.pipeline: DETUMBLE)
# ------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def detumble_commands(n, a, action, cmd, u_cmd):
    """Stage "actuators", commands of lane n: the normalised coil dipoles action[n] (K,)
    clipped into cmd (K,); returns the effort (mean squared command)."""
    k = cmd.shape[0]
    e = 0.0
    for j in range(k):
        cmd[j] = min(1.0, max(-1.0, action[n, j]))
        e += cmd[j] * cmd[j] / k
    return e


@njit(cache=True, inline="always")
def coils_substep(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy):
    """Stage "actuators", one substep of lane n: the coils (:func:`_coils_substep`); returns
    energy plus their electrical energy [J]."""
    return energy + _coils_substep(n, cmd, a.state, a.out, a.mtq, a.m_coil, a.dipole_b,
                                   a.torque_b, a.current_a, dt, mag_b, dipole_sum)


@njit(cache=True, inline="always")
def coils_attitude_inputs(n, a, no_coils, no_torque):
    """(coil dipole (3,), wheel motor torques (W,)) that lane n's attitude substep sees: the
    coils' substep-mean dipole, no wheel torque."""
    return a.dipole_b[n], no_torque


@njit(cache=True, inline="always")
def mean_dipole_end(n, a, dipole_sum, n_sub):
    """After lane n's substeps: a.dipole_b[n] = the period-mean dipole (what the magnetometer
    sees)."""
    for j in range(3):
        a.dipole_b[n, j] = dipole_sum[j] / n_sub


@njit(cache=True, inline="always")
def detumble_sensors_stage(lo, hi, a):
    """Stage "sensors": gyro and magnetometer (coupled to the coils' period-mean dipole) of
    lanes lo..hi-1."""
    for n in range(lo, hi):
        t = a.state.t_s[n]
        a.gyro_valid[n] = _gyro_lane(n, a, t)
        _magnetometer_lane(n, a, a.dipole_b[n], t)


@njit(cache=True, inline="always")
def detumble_estimator_stage(lo, hi, a):
    """Stage "estimator": the MEKF at the control rate (estimate source), propagated with the
    gyro, updated with the magnetometer against the onboard field model (the simulator's); the
    coils' own field is in the reading as measurement error, as in flight without duty
    cycling."""
    if a.tp[TP_SOURCE] != SRC_ESTIMATE:
        return
    period = a.tp[TP_PERIOD]
    q_hat, beta_hat, p_hat, gyro_p = a.q_hat, a.beta_hat, a.p_hat, a.gyro_p
    for n in range(lo, hi):
        w = a.est_work[n]
        mekf_propagate_k(q_hat[n], beta_hat[n], p_hat[n], a.gyro_out[n], period,
                         gyro_p.sigma_v_rad_per_sqrt_s[n], gyro_p.sigma_u_rad_per_s_sqrt_s[n], w)
        if a.mtm_valid[n]:
            mekf_update_vector_k(q_hat[n], beta_hat[n], p_hat[n], a.mtm_out[n], a.out.mag_i[n],
                                 a.mtm_p.noise_std_t[n], np.inf, w)


@njit(cache=True, inline="always")
def detumble_task_stage(lo, hi, a, effort):
    """Stage "task": observation, reward, episode end and info of lanes lo..hi-1 (effort
    (hi - lo,) from :func:`detumble_commands`); returns the number of non-finite lanes."""
    (state, out, dipole_b, power_w, gyro_out, mtm_out, mtm_valid, beta_hat, task, tp, obs,
     reward, terminated, truncated, terms, ok, stats,
     inf) = (a.state, a.out, a.dipole_b, a.power_w, a.gyro_out, a.mtm_out, a.mtm_valid,
             a.beta_hat, a.task, a.tp, a.obs, a.reward, a.terminated, a.truncated, a.terms,
             a.ok, a.stats, a.inf)
    period = tp[TP_PERIOD]
    bad = 0
    for n in range(lo, hi):
        i = n - lo
        good = ok[n]
        bad += 0 if good else 1
        _detumble_obs_lane(n, state, out, mtm_out, gyro_out, beta_hat, task, tp, obs)
        w = _norm3(state.omega_bi_b[n])
        terms[n, 0] = -tp[TP_W_STATE] * w / tp[TP_RATE_SCALE] * period / 100.0
        terms[n, 1] = -tp[TP_EFFORT] * effort[i] * period / 100.0
        terms[n, 2] = 0.0
        if w < tp[TP_SUCCESS]:
            task[n, T_TIMER] += period
        else:
            task[n, T_TIMER] = 0.0
        terminated[n] = False
        if not good:  # non-finite physics: a failure; the state term is undefined
            terminated[n] = True
            terms[n, 0] = 0.0
            terms[n, 2] = -tp[TP_W_TERMINAL]
        elif task[n, T_TIMER] >= tp[TP_DWELL] - 1e-9:
            terminated[n] = True
            task[n, T_DONE_OK] = 1.0
            terms[n, 2] = tp[TP_W_TERMINAL]
        elif w > tp[TP_FAIL_RATE]:
            terminated[n] = True
            terms[n, 2] = -tp[TP_W_TERMINAL]
        truncated[n] = (not terminated[n]) and state.t_s[n] >= tp[TP_MAX_T] - 1e-9
        reward[n] = terms[n, 0] + terms[n, 1] + terms[n, 2]
        stats[n, 0] += reward[n]
        stats[n, 1] += 1.0
        _detumble_info_lane(n, state, out, gyro_out, dipole_b, mtm_valid, beta_hat, terms, task,
                            tp, power_w, inf)
    return bad


@njit(cache=True, inline="always")
def _finite(action):
    for v in action.flat:
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True, inline="always")
def _count_bad(bad_per_chunk):
    bad = 0
    for b in bad_per_chunk:
        bad += b
    return bad


@njit(cache=True, inline="always")
def _update_target_lane(n, state, task):
    """Lane n's target (kind task[n, T_KIND], a ``control.targets`` code) at its current
    orbit: q_ri into task[n, T_Q_REF:], its rate in ECI axes into task[n, T_W_REF:]
    (:func:`cubesat_env.control.targets.pointing_target_i_k`; inertial targets keep their
    q_ri; sun: body SUN_AXIS_B on the Sun, SUN_SECONDARY_B towards the orbit normal; ground:
    :func:`cubesat_env.control.targets.ground_target_i_k`, with its acceleration and
    geometry into task[n, T_A_REF:] and task[n, T_GEO:])."""
    if int(task[n, T_KIND]) == TARGET_GROUND:
        ground_target_i_k(task[n, T_SITE_E:T_SITE_E + 3], task[n, T_SITE_UP:T_SITE_UP + 3],
                          state.epoch_jd_utc[n] + state.t_s[n] / DAY_S, state.r_i[n],
                          state.v_i[n], MU_EARTH_M3_S2, task[n, T_AXIS_B:T_AXIS_B + 3],
                          task[n, T_SECONDARY_B:T_SECONDARY_B + 3],
                          task[n, T_Q_REF:T_Q_REF + 4], task[n, T_W_REF:T_W_REF + 3],
                          task[n, T_A_REF:T_A_REF + 3], task[n, T_GEO:T_GEO + 3])
        return
    s_rel = stack_empty(3)
    for j in range(3):
        s_rel[j] = state.sun_i[n, j] - state.r_i[n, j]
    q_ri = task[n, T_Q_REF:T_Q_REF + 4]
    pointing_target_i_k(int(task[n, T_KIND]), q_ri, state.r_i[n], state.v_i[n], s_rel,
                        SUN_AXIS_B, SUN_SECONDARY_B, q_ri, task[n, T_W_REF:T_W_REF + 3])


@njit(cache=True)
def update_targets(lanes, state, task):
    """Refresh the moving targets (nadir: LVLH; sun: +z to the Sun; ground: the line of sight
    to the site) of the given lanes."""
    for k in range(lanes.shape[0]):
        _update_target_lane(lanes[k], state, task)


@njit(cache=True, inline="always")
def _observed_q(n, state, task, src, q_hat):
    """Lane n's observed attitude q_bi (4,), by observation source: the truth, the MEKF
    estimate, or the attitude determination held in the task state (T_Q_OBS)."""
    if src == SRC_TRUTH:
        return state.q_bi[n]
    if src == SRC_ESTIMATE:
        return q_hat[n]
    return task[n, T_Q_OBS:T_Q_OBS + 4]


@njit(cache=True, inline="always")
def _pointing_obs_lane(n, state, gyro_out, wheel_max, task, tp, q_hat, beta_hat, obs, err_rad):
    """Observation of lane n: [q_err (4, q0 >= 0), (omega - omega_ref)/scale (3),
    omega_ref/scale (3), wheel/max (W)], rates in body axes."""
    scale = tp[TP_RATE_SCALE]
    q_err = stack_empty(4)
    w_ref_b = stack_empty(3)
    w_obs = stack_empty(3)
    q_ref = task[n, T_Q_REF:T_Q_REF + 4]
    src = tp[TP_SOURCE]
    q_obs = _observed_q(n, state, task, src, q_hat)
    for j in range(3):
        if src == SRC_TRUTH:
            w_obs[j] = state.omega_bi_b[n, j]
        elif src == SRC_ESTIMATE:
            w_obs[j] = gyro_out[n, j] - beta_hat[n, j]
        else:
            w_obs[j] = gyro_out[n, j]
    quat_error_k(q_obs, q_ref, q_err)
    quat_rotate_k(q_obs, task[n, T_W_REF:T_W_REF + 3], w_ref_b)
    for j in range(4):
        obs[n, j] = q_err[j]
    for j in range(3):
        obs[n, 4 + j] = (w_obs[j] - w_ref_b[j]) / scale
        obs[n, 7 + j] = w_ref_b[j] / scale
    for j in range(state.wheel_rate.shape[1]):
        obs[n, 10 + j] = state.wheel_rate[n, j] / wheel_max[n, j]
    quat_error_k(state.q_bi[n], q_ref, q_err)
    err_rad[n] = quat_angle_k(q_err)  # true error, for reward and info


@njit(cache=True, inline="always")
def _pointing_info_lane(n, state, out, rw_max_speed, tsat, ssat, st_valid, q_hat, beta_hat,
                        p_hat, dipole_b, terms, task, tp, err_rad, power_w, inf, variant):
    _common_info_lane(n, state, out, terms, task, power_w, inf)
    row = inf[n]
    row[I_ATT_ERR] = np.degrees(err_rad[n])
    for j in range(4):
        row[I_Q_RI + j] = task[n, T_Q_REF + j]
    n_heads = st_valid.shape[0] // state.q_bi.shape[0]
    n_fix = 0
    for h in range(n_heads):
        n_fix += 1 if st_valid[n * n_heads + h] else 0
    row[I_ST_VALID] = n_fix
    if tp[TP_SOURCE] == SRC_ESTIMATE:
        q_err = stack_empty(4)
        quat_error_k(q_hat[n], state.q_bi[n], q_err)
        row[I_EST_ERR] = np.degrees(quat_angle_k(q_err))
    else:
        row[I_EST_ERR] = np.nan
    for j in range(3):
        row[I_EST_3SIG + j] = np.degrees(3.0 * np.sqrt(p_hat[n, j, j]))
        row[I_EST_BIAS + j] = beta_hat[n, j]
    nw = state.wheel_rate.shape[1]
    for j in range(nw):
        row[I_P_WHEEL + j] = state.wheel_rate[n, j]
        row[I_P_WHEEL + nw + j] = 1.0 if tsat[n, j] else 0.0
        row[I_P_WHEEL + 2 * nw + j] = 1.0 if ssat[n, j] else 0.0
    if variant == GROUND:
        el = task[n, T_GEO]
        row[I_P_WHEEL + 3 * nw] = np.degrees(el)
        row[I_P_WHEEL + 3 * nw + 1] = 1.0 if el >= tp[TP_MIN_ELEV] else 0.0
        row[I_P_WHEEL + 3 * nw + 2] = task[n, T_GEO + 1]
        row[I_P_WHEEL + 3 * nw + 3] = task[n, T_GEO + 2]
    elif variant == MISSION:
        for j in range(3):
            row[I_P_WHEEL + 3 * nw + j] = dipole_b[n, j]


@njit(cache=True, inline="always")
def _mission_obs_lane(n, state, out, mtm_out, task, tp, q_hat, obs, first):
    """Mission observation columns after the pointing ones (10 + W ...): measured field
    / 5e-5 T (3), its finite difference / (5e-5 T x rate scale) (3), unit Sun vector in the
    body axes of the observed attitude (3), illuminated fraction of the Sun (1)."""
    base = obs.shape[1] - 10
    period = tp[TP_PERIOD]
    scale = tp[TP_RATE_SCALE]
    src = tp[TP_SOURCE]
    for j in range(3):
        b = out.mag_b[n, j] if src == SRC_TRUTH else mtm_out[n, j]
        if first:
            task[n, T_PREV_MAG + j] = b
        obs[n, base + j] = b / MAG_SCALE_T
        obs[n, base + 3 + j] = (b - task[n, T_PREV_MAG + j]) / period / (MAG_SCALE_T * scale)
        task[n, T_PREV_MAG + j] = b
    q_obs = _observed_q(n, state, task, src, q_hat)
    s_i = stack_empty(3)
    s_b = stack_empty(3)
    for j in range(3):
        s_i[j] = state.sun_i[n, j] - state.r_i[n, j]
    quat_rotate_k(q_obs, s_i, s_b)
    s_norm = _norm3(s_b)
    for j in range(3):
        obs[n, base + 6 + j] = s_b[j] / s_norm
    obs[n, base + 9] = out.nu[n]


@njit(cache=True, inline="always")
def _ground_obs_lane(n, state, task, tp, q_hat, obs):
    """Ground-target observation columns after the pointing ones (10 + W ...): the target's
    acceleration alpha_ri in body axes of the observed attitude / (rate scale / ALPHA_TIME_S)
    (3), visible (1: elevation >= min), sin(elevation) (1), time to closest approach /
    T_CLOSEST_SCALE_S (1)."""
    base = obs.shape[1] - GROUND_OBS
    src = tp[TP_SOURCE]
    q_obs = _observed_q(n, state, task, src, q_hat)
    a_b = stack_empty(3)
    quat_rotate_k(q_obs, task[n, T_A_REF:T_A_REF + 3], a_b)
    scale = tp[TP_RATE_SCALE] / ALPHA_TIME_S
    for j in range(3):
        obs[n, base + j] = a_b[j] / scale
    el = task[n, T_GEO]
    obs[n, base + 3] = 1.0 if el >= tp[TP_MIN_ELEV] else 0.0
    obs[n, base + 4] = np.sin(el)
    obs[n, base + 5] = task[n, T_GEO + 2] / T_CLOSEST_SCALE_S


@njit(cache=True, inline="always")
def _pointing_first(lanes, a, variant):
    """First sensor readings, estimator start and observation of freshly reset lanes
    (a: the arrays record of a pointing-family task; variant as :func:`_pointing_task`).

    The first attitude is the first tracker fix; with every head blinded at t = 0, the flight
    software is handed a.q_start (N, 4), a ground-supplied attitude 1 deg off the truth. The
    MEKF starts there (:func:`_start_mekf_lane`)."""
    (state, out, gyro_p, gyro_out, st_out, st_valid, q_hat, beta_hat, p_hat, rw, tsat, ssat,
     dipole_b, terms, power_w, task, tp, obs, err_rad,
     inf) = (a.state, a.out, a.gyro_p, a.gyro_out, a.st_out, a.st_valid, a.q_hat, a.beta_hat,
             a.p_hat, a.rw, a.tsat, a.ssat, a.dipole_b, a.terms, a.power_w, a.task, a.tp, a.obs,
             a.err_rad, a.inf)
    n_heads = st_out.shape[0] // state.q_bi.shape[0]
    for k in range(lanes.shape[0]):
        n = lanes[k]
        t = state.t_s[n]
        a.gyro_valid[n] = _gyro_lane(n, a, t)
        h = _star_trackers_lane(n, a, t)
        for j in range(3):
            dipole_b[n, j] = 0.0
        _vector_sensors_lane(n, a, t, dipole_b[n])
        q0 = st_out[n * n_heads + h] if h >= 0 else a.q_start[n]
        task[n, T_Q_OBS:T_Q_OBS + 4] = q0
        _start_mekf_lane(n, q0, gyro_p, q_hat, beta_hat, p_hat)
        for j in range(3):
            terms[n, j] = 0.0
        power_w[n] = 0.0
        for j in range(tsat.shape[1]):
            tsat[n, j] = False
            ssat[n, j] = False
        _pointing_obs_lane(n, state, gyro_out, rw.max_speed_rad_s, task, tp, q_hat, beta_hat,
                           obs, err_rad)
        if variant == GROUND:
            _ground_obs_lane(n, state, task, tp, q_hat, obs)
        elif variant == MISSION:
            _mission_obs_lane(n, state, out, a.mtm_out, task, tp, q_hat, obs, True)
        _pointing_info_lane(n, state, out, rw.max_speed_rad_s, tsat, ssat, st_valid, q_hat,
                            beta_hat, p_hat, dipole_b, terms, task, tp, err_rad, power_w, inf,
                            variant)


@njit(cache=True)
def pointing_first_samples(lanes, a):
    """:func:`_pointing_first` of the pointing task."""
    _pointing_first(lanes, a, POINTING)


@njit(cache=True)
def mission_first_samples(lanes, a):
    """:func:`_pointing_first` of the mission."""
    _pointing_first(lanes, a, MISSION)


@njit(cache=True)
def ground_first_samples(lanes, a):
    """:func:`_pointing_first` of the ground target."""
    _pointing_first(lanes, a, GROUND)


@njit(cache=True, inline="always")
def _vector_sensors_lane(n, a, t, dipole_b):
    """Sample lane n's magnetometer (dipole_b (3,) the coils' dipole it couples to) and fine
    sun sensor ("fine_sun" stream) at time t."""
    _magnetometer_lane(n, a, dipole_b, t)
    a.fs_valid[n] = fine_sun_sample_k(a.fs_p, a.fs_s, n, a.out.sun_hat_b[n], a.out.nu[n],
                                      a.rng[n, STREAM_FINE_SUN], t, a.fs_out[n])


# ------------------------------------------------------------------------------------------
# pointing, mission and ground-target stages (composed by cubesat_env.envs.pipeline:
# POINTING, MISSION, GROUND_TARGET)
# ------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def pointing_commands(n, a, action, cmd, u_cmd):
    """Stage "actuators", commands of lane n from action[n] = [wheels (W), coils (K)]
    (normalised, clipped): wheel motor torques into u_cmd (W,) [N m], coil dipoles into cmd
    (K,) (K = 0 without coils); returns the effort (mean squared command). The clipped
    action's mean squared change from the previous step's (task[n, T_PREV_ACTION:], zero
    after a reset) goes into task[n, T_ACTION_CHANGE] (the action-change reward term), this
    action into task[n, T_PREV_ACTION:]."""
    nw = u_cmd.shape[0]
    k_coils = cmd.shape[0]
    task = a.task
    e = 0.0
    d = 0.0
    for j in range(nw):
        u_a = min(1.0, max(-1.0, action[n, j]))
        u_cmd[j] = u_a * a.rw.max_torque_nm[n, j]
        e += u_a * u_a
        c = u_a - task[n, T_PREV_ACTION + j]
        d += c * c
        task[n, T_PREV_ACTION + j] = u_a
    for j in range(k_coils):
        cmd[j] = min(1.0, max(-1.0, action[n, nw + j]))
        e += cmd[j] * cmd[j]
        c = cmd[j] - task[n, T_PREV_ACTION + nw + j]
        d += c * c
        task[n, T_PREV_ACTION + nw + j] = cmd[j]
    task[n, T_ACTION_CHANGE] = d / (nw + k_coils)
    return e / (nw + k_coils)


@njit(cache=True, inline="always")
def wheels_substep(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy):
    """Stage "actuators", one substep of lane n: the reaction wheels (net and motor torques,
    saturation flags); returns energy plus their electrical energy [J]."""
    rw = a.rw
    return energy + dt * reaction_wheel_k(
        u_cmd, a.state.wheel_rate[n], rw.max_torque_nm[n], rw.max_speed_rad_s[n],
        rw.knee_speed_rad_s[n], rw.coulomb_nm[n], rw.viscous_nms[n], rw.omega_eps_rad_s[n],
        rw.efficiency[n], rw.winding_loss_w_nm2[n], rw.idle_power_w[n],
        rw.accel_gain_rad_s2_nm[n], rw.guard_band_rad_s2[n], dt, a.wheel_u_net[n],
        a.wheel_u_motor[n], a.tsat[n], a.ssat[n])


@njit(cache=True, inline="always")
def wheels_attitude_inputs(n, a, no_coils, no_torque):
    """(coil dipole (3,), wheel torques (W,)) of lane n's attitude substep: no coils, the
    wheels' net torques."""
    return no_coils, a.wheel_u_net[n]


@njit(cache=True, inline="always")
def no_actuators_end(n, a, dipole_sum, n_sub):
    """Nothing to do after the substeps."""


@njit(cache=True, inline="always")
def wheels_coils_substep(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy):
    """Stage "actuators", one substep of lane n: the wheels, then the coils."""
    energy = wheels_substep(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy)
    return coils_substep(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy)


@njit(cache=True, inline="always")
def wheels_coils_attitude_inputs(n, a, no_coils, no_torque):
    """(coil dipole, wheel torques) of lane n's attitude substep: the coils' substep-mean
    dipole and the wheels' net torques."""
    return a.dipole_b[n], a.wheel_u_net[n]


@njit(cache=True, inline="always")
def _pointing_sensors(lo, hi, a, coils):
    """Gyro and star-tracker heads of lanes lo..hi-1; the measured attitude of the "sensors"
    source: the first head with a fix, else the last one dead-reckoned with the gyro. Then the
    magnetometer and the fine sun sensor, when the MEKF or the coils' task (coils: a
    compile-time constant of the task's stage) reads them."""
    state, task = a.state, a.task
    period = a.tp[TP_PERIOD]
    n_heads = a.st_out.shape[0] // state.q_bi.shape[0]
    q_tmp = stack_empty(4)
    for n in range(lo, hi):
        t = state.t_s[n]
        a.gyro_valid[n] = _gyro_lane(n, a, t)
        first = _star_trackers_lane(n, a, t)
        if first >= 0:
            for j in range(4):
                task[n, T_Q_OBS + j] = a.st_out[n * n_heads + first, j]
        else:
            quat_propagate_exact_k(task[n, T_Q_OBS:T_Q_OBS + 4], a.gyro_out[n], period, q_tmp)
            qn = np.sqrt(q_tmp[0] ** 2 + q_tmp[1] ** 2 + q_tmp[2] ** 2 + q_tmp[3] ** 2)
            for j in range(4):
                task[n, T_Q_OBS + j] = q_tmp[j] / qn
    if coils or a.tp[TP_SOURCE] == SRC_ESTIMATE:
        for n in range(lo, hi):
            _vector_sensors_lane(n, a, state.t_s[n], a.dipole_b[n])


@njit(cache=True, inline="always")
def pointing_sensors_stage(lo, hi, a):
    """Stage "sensors" without coils (:func:`_pointing_sensors`)."""
    _pointing_sensors(lo, hi, a, False)


@njit(cache=True, inline="always")
def mission_sensors_stage(lo, hi, a):
    """Stage "sensors" with coils: the magnetometer always (the mission's field
    observation)."""
    _pointing_sensors(lo, hi, a, True)


@njit(cache=True, inline="always")
def pointing_estimator_stage(lo, hi, a):
    """Stage "estimator": the MEKF at the control rate (estimate source), propagated with the
    latest gyro sample, updated with every head that has a fix, then with the magnetometer and
    the fine sun sensor (onboard references: the field and Sun models of the simulator)."""
    if a.tp[TP_SOURCE] != SRC_ESTIMATE:
        return
    state, q_hat, beta_hat, p_hat, gyro_p = a.state, a.q_hat, a.beta_hat, a.p_hat, a.gyro_p
    period = a.tp[TP_PERIOD]
    n_heads = a.st_out.shape[0] // state.q_bi.shape[0]
    s_i = stack_empty(3)
    sig = stack_empty(3)
    for n in range(lo, hi):
        w = a.est_work[n]
        mekf_propagate_k(q_hat[n], beta_hat[n], p_hat[n], a.gyro_out[n], period,
                         gyro_p.sigma_v_rad_per_sqrt_s[n], gyro_p.sigma_u_rad_per_s_sqrt_s[n], w)
        for h in range(n_heads):
            r = n * n_heads + h
            if a.st_valid[r]:
                mekf_update_star_tracker_k(q_hat[n], beta_hat[n], p_hat[n], a.st_out[r],
                                           a.st_cov[r], np.inf, w)
        if a.mtm_valid[n]:
            mekf_update_vector_k(q_hat[n], beta_hat[n], p_hat[n], a.mtm_out[n], a.out.mag_i[n],
                                 a.mtm_p.noise_std_t[n], np.inf, w)
        if a.fs_valid[n]:
            for j in range(3):
                s_i[j] = state.sun_i[n, j] - state.r_i[n, j]
            s_norm = _norm3(s_i)
            for j in range(3):
                s_i[j] /= s_norm
            sig[:] = max(a.fs_p.noise_std_rad[n, 0], a.fs_p.noise_std_rad[n, 1])
            mekf_update_vector_k(q_hat[n], beta_hat[n], p_hat[n], a.fs_out[n, 2:5], s_i, sig,
                                 np.inf, w)


@njit(cache=True, inline="always")
def _pointing_task(lo, hi, a, effort, variant):
    """Target, observation, reward, episode end and info of lanes lo..hi-1 (variant, a
    compile-time constant of the task's stage: POINTING, MISSION (its field and Sun
    observation, its dipole info) or GROUND (its observation, visibility-gated reward and
    success, its info)); returns the number of non-finite lanes."""
    (state, out, rw, tsat, ssat, power_w, dipole_b, gyro_out, st_valid, q_hat, beta_hat, p_hat,
     task, tp, obs, reward, terminated, truncated, terms, err_rad, ok, stats,
     inf) = (a.state, a.out, a.rw, a.tsat, a.ssat, a.power_w, a.dipole_b, a.gyro_out,
             a.st_valid, a.q_hat, a.beta_hat, a.p_hat, a.task, a.tp, a.obs, a.reward,
             a.terminated, a.truncated, a.terms, a.err_rad, a.ok, a.stats, a.inf)
    period = tp[TP_PERIOD]
    nw = tsat.shape[1]
    bad = 0
    for n in range(lo, hi):
        i = n - lo
        good = ok[n]
        bad += 0 if good else 1
        _update_target_lane(n, state, task)
        _pointing_obs_lane(n, state, gyro_out, rw.max_speed_rad_s, task, tp, q_hat, beta_hat,
                           obs, err_rad)
        if variant == MISSION:
            _mission_obs_lane(n, state, out, a.mtm_out, task, tp, q_hat, obs, False)
        in_view = True  # ground target: reward and success count while the site sees us
        if variant == GROUND:
            _ground_obs_lane(n, state, task, tp, q_hat, obs)
            in_view = task[n, T_GEO] >= tp[TP_MIN_ELEV]
        w = _norm3(state.omega_bi_b[n])
        terms[n, 0] = -tp[TP_W_STATE] * err_rad[n] / np.pi * period / 10.0
        if not in_view:
            terms[n, 0] *= tp[TP_HIDDEN_W]
        terms[n, 1] = -tp[TP_EFFORT] * effort[i] * period / 10.0
        terms[n, 2] = 0.0
        # smooth torque: -w mean((a_t - a_{t-1})^2) period / 10 (weight 0: -0.0, which adds
        # nothing to the reward, bit for bit)
        change = -tp[TP_W_ACTION_CHANGE] * task[n, T_ACTION_CHANGE] * period / 10.0
        task[n, T_ACTION_CHANGE_TERM] = change
        if err_rad[n] < tp[TP_SUCCESS] and in_view:
            task[n, T_TIMER] += period
        else:
            task[n, T_TIMER] = 0.0
        reached = False
        if task[n, T_TIMER] >= tp[TP_DWELL] - 1e-9:
            reached = task[n, T_DONE_OK] < 0.5
            task[n, T_DONE_OK] = 1.0
        saturated = False
        for j in range(nw):  # momentum saturation: within 1 % of the speed limit, or guarded
            saturated = saturated or ssat[n, j] or (abs(state.wheel_rate[n, j])
                                                    >= 0.99 * rw.max_speed_rad_s[n, j])
        if saturated:
            task[n, T_SAT_TIMER] += period
        else:
            task[n, T_SAT_TIMER] = 0.0
        terminated[n] = False
        if w > tp[TP_FAIL_RATE] or not good or task[n, T_SAT_TIMER] >= tp[TP_SAT_FAIL] - 1e-9:
            terminated[n] = True
            terms[n, 2] = -tp[TP_W_TERMINAL]
            if not good:  # non-finite physics: the state term is undefined
                terms[n, 0] = 0.0
        elif reached and tp[TP_END_ON_SUCCESS] > 0.5:
            terminated[n] = True
            terms[n, 2] = tp[TP_W_TERMINAL]
        truncated[n] = (not terminated[n]) and state.t_s[n] >= tp[TP_MAX_T] - 1e-9
        reward[n] = terms[n, 0] + terms[n, 1] + terms[n, 2] + change
        stats[n, 0] += reward[n]
        stats[n, 1] += 1.0
        _pointing_info_lane(n, state, out, rw.max_speed_rad_s, tsat, ssat, st_valid, q_hat,
                            beta_hat, p_hat, dipole_b, terms, task, tp, err_rad, power_w, inf,
                            variant)
    return bad


@njit(cache=True, inline="always")
def pointing_task_stage(lo, hi, a, effort):
    """Stage "task" of the pointing task (:func:`_pointing_task`)."""
    return _pointing_task(lo, hi, a, effort, POINTING)


@njit(cache=True, inline="always")
def mission_task_stage(lo, hi, a, effort):
    """Stage "task" of the mission (:func:`_pointing_task`)."""
    return _pointing_task(lo, hi, a, effort, MISSION)


@njit(cache=True, inline="always")
def ground_task_stage(lo, hi, a, effort):
    """Stage "task" of the ground target (:func:`_pointing_task`)."""
    return _pointing_task(lo, hi, a, effort, GROUND)
