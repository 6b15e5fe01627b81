"""The coupled spacecraft simulator: orbit + attitude + space environment, N spacecraft at once.

One compiled step advances the whole batch:

1. the orbit takes one RK4 step with gravity, the disturbance force of the step start (drag +
   SRP, evaluated at the end of the previous step or at :func:`sim_reset_env`, rotated to ECI
   with the attitude at the start of the step) divided by the mass, and the thrust
   (``orbit.orbit_rk4_step``); the force is held over the step;
2. the attitude-independent environment is evaluated at the new orbit state: field, Sun
   (cached), shadow, density, solar pressure;
3. the attitude takes one RK4 step (``coupled.coupled_step_k``) in which *every* external
   torque is evaluated in each stage from that stage's attitude: gravity gradient, drag, SRP,
   residual dipole (``models.disturbances``) and the caller's body-fixed control torque. Their
   inertial inputs at the stage times come from the step's two ends: the position and velocity
   by cubic Hermite interpolation (fourth order), the field, density and pressure linear
   (second order; docs/environment.md, "Torques inside the step", gives the error);
4. the new state is committed and the attitude-dependent environment (field and Sun in body
   axes, disturbance torque and force) evaluated at it, so that sensors read the field, Sun
   and shadow of the state they measure and the next step's force uses the same numbers.

This is the step pipeline's order (``envs/pipeline.py``'s STEP_TEMPLATE, the one the task steps
run) with the simulator's own stages (declaration SIMULATOR: 1 is its orbit stage, 2 its
held-inputs stage, 4 its commit stage), generated into the marked block at the end of this file
(``python -m cubesat_env.envs.pipeline --write``); :func:`sim_step` drives it over chunks of
CHUNK_LANES spacecraft.

The Sun and Moon positions move slowly: each lane caches them and recomputes when its clock has
moved more than ``sun_update_s`` (default 60 s: the Sun moves 0.0007 deg, the Moon 0.008 deg).

State, parameters and model choices are NamedTuples of arrays with the batch axis first, so
every front end (single env, vector env, SB3 adapter) drives the same compiled code.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ._stack import stack_empty, stack_zeros
from .atmosphere import ATMOSPHERE_MODELS, air_velocity_rel_i_k, density_k
from .constants import DAY_S, MU_EARTH_M3_S2
from .coupled import HELD_ROWS, coupled_step_k, held_dipole_k, held_fill_k, hermite_k
from .disturbances import (
    DIST_EDDY_CURRENT,
    Facets,
    disturbance_flags,
    disturbance_torque_force_k,
    eddy_current_torque_k,
    tile_facets,
)
from .eclipse import SHADOW_MODELS, shadow_fraction_k
from .ephemeris import moon_position_i_k, sun_position_i_k
from .gravity import GRAVITY_MODELS
from .magnetic import IGRF14, MAG_MODELS, MagModel, _mag_field_i_work_k
from .orbit import orbit_rk4_step
from .radiation import solar_pressure_k
from .rotations import quat_rotate_k

__all__ = [
    "CHUNK_LANES",
    "MAX_WHEELS",
    "EnvModels",
    "EnvOutputs",
    "SimArrays",
    "SimState",
    "SpacecraftParams",
    "env_models",
    "make_env_outputs",
    "make_params",
    "make_state",
    "sim_propagate",
    "sim_reset_env",
    "sim_reset_env_lanes",
    "sim_step",
]


class EnvModels(NamedTuple):
    """Model choices (integer codes of the modules' *_MODELS dicts) and their data."""

    gravity: int
    magnetic: int
    shadow: int
    atmosphere: int
    disturbances: int  # bitmask of disturbances.DIST_*
    mag_g_t: np.ndarray
    mag_h_t: np.ndarray
    mag_epochs_yr: np.ndarray
    mag_nmax: int
    sun_update_s: float
    mu_m3_s2: float


class SimState(NamedTuple):
    """Dynamic state of N spacecraft (mutated in place by the kernels)."""

    t_s: np.ndarray  # (N,) time since the epoch [s]
    epoch_jd_utc: np.ndarray  # (N,) UTC Julian date at t = 0
    r_i: np.ndarray  # (N, 3) [m]
    v_i: np.ndarray  # (N, 3) [m/s]
    mass_kg: np.ndarray  # (N,)
    q_bi: np.ndarray  # (N, 4)
    omega_bi_b: np.ndarray  # (N, 3) [rad/s]
    wheel_rate: np.ndarray  # (N, W) [rad/s], relative to the body
    sun_i: np.ndarray  # (N, 3) cached geocentric Sun position [m]
    moon_i: np.ndarray  # (N, 3) cached geocentric Moon position [m]
    ephem_jd_utc: np.ndarray  # (N,) date of the cached Sun/Moon (-inf: never computed)


class SpacecraftParams(NamedTuple):
    """Physical parameters of N spacecraft (W wheels, F facets each)."""

    inertia_b: np.ndarray  # (N, 3, 3) total, wheels locked [kg m^2]
    inertia_rate_b: np.ndarray  # (N, 3, 3) [kg m^2/s]
    wheel_axis_b: np.ndarray  # (N, W, 3)
    wheel_inertia: np.ndarray  # (N, W) spin-axis inertia [kg m^2]
    dry_mass_kg: np.ndarray  # (N,)
    m_res_b: np.ndarray  # (N, 3) residual dipole [A m^2]
    area_m2: np.ndarray  # (N, F)
    normal_b: np.ndarray  # (N, F, 3)
    cop_b: np.ndarray  # (N, F, 3)
    cd: np.ndarray  # (N, F)
    rho_s: np.ndarray  # (N, F)
    rho_d: np.ndarray  # (N, F)
    eddy_k_m4_ohm: np.ndarray  # (N,) eddy-current damping coefficient k_e [m^4/Ohm]


class EnvOutputs(NamedTuple):
    """Environment at the current state of each spacecraft (what sensors measure)."""

    mag_i: np.ndarray  # (N, 3) geomagnetic field, ECI [T]
    mag_b: np.ndarray  # (N, 3) the same in body axes [T]
    sun_hat_b: np.ndarray  # (N, 3) unit vector spacecraft -> Sun, body axes
    nu: np.ndarray  # (N,) illuminated fraction of the solar disc [-]
    rho_kg_m3: np.ndarray  # (N,) air density
    pressure_n_m2: np.ndarray  # (N,) solar radiation pressure at the spacecraft (shadowed)
    torque_dist_b: np.ndarray  # (N, 3) disturbance torque [N m]
    force_dist_b: np.ndarray  # (N, 3) disturbance force (drag + SRP) [N]


#: spacecraft per chunk of a step (each chunk runs stage by stage, its per-lane scratch on
#: the stack), and the stack scratch sizes: most wheels and coils a step takes
CHUNK_LANES = 32
MAX_WHEELS = 8
MAX_COILS = 8
MAX_ATT_STATE = 7 + MAX_WHEELS  # attitude state [q, omega, wheel rates]
#: columns of SimArrays.env_end: field ECI (0..2) [T], illuminated fraction (3), density (4)
#: [kg/m^3], solar pressure (5) [N/m^2]
ENV_END_COLS = 6


class SimArrays(NamedTuple):
    """The record of the simulator's step (built by :func:`sim_step` around its arguments; the
    pipeline's SIMULATOR declaration): N spacecraft, W wheels."""

    state: SimState
    params: SpacecraftParams
    models: EnvModels
    out: EnvOutputs
    ok: np.ndarray  # (N,) bool: the step is finite
    torque_ctrl_b: np.ndarray  # (N, 3) control torque, body axes, held [N m]
    wheel_torque: np.ndarray  # (N, W) wheel motor torques [N m]
    force_thrust_b: np.ndarray  # (N, 3) thrust, body axes [N]
    mdot_kg_s: np.ndarray  # (N,) propellant flow [kg/s]
    dt_s: float  # step [s]
    method: int  # dynamics integration code
    env_end: np.ndarray  # (N, ENV_END_COLS) space environment at the step's end (scratch)
    power_w: np.ndarray  # (N,) actuator power (none: 0) [W]


def _code(table: dict[str, int], name: str, what: str) -> int:
    try:
        return table[name]
    except KeyError:
        raise ValueError(f"unknown {what} model {name!r}; allowed: {sorted(table)}") from None


def env_models(gravity: str = "j2", magnetic: str = "igrf", shadow: str = "conical",
               atmosphere: str = "exponential", disturbances="all", *,
               mag_model: MagModel = IGRF14, sun_update_s: float = 60.0,
               mu_m3_s2: float = MU_EARTH_M3_S2) -> EnvModels:
    """Model selection by name (the names of the modules' *_MODELS dicts).

    disturbances: "all", "none", an iterable of names of ``disturbances.DISTURBANCE_FLAGS``
    or a bitmask.
    """
    if not (np.isfinite(sun_update_s) and 0.0 <= sun_update_s <= 3600.0):
        raise ValueError(f"sun_update_s must be in [0, 3600] s, got {sun_update_s}")
    return EnvModels(
        _code(GRAVITY_MODELS, gravity, "gravity"), _code(MAG_MODELS, magnetic, "magnetic"),
        _code(SHADOW_MODELS, shadow, "shadow"), _code(ATMOSPHERE_MODELS, atmosphere, "atmosphere"),
        disturbance_flags(disturbances), mag_model.g_t, mag_model.h_t, mag_model.epochs_yr,
        int(mag_model.nmax), float(sun_update_s), float(mu_m3_s2))


def make_state(epoch_jd_utc, r_i, v_i, mass_kg, q_bi, omega_bi_b, wheel_rate) -> SimState:
    """SimState from per-spacecraft arrays (batch axis first; copied, float64, C order)."""
    r_i = np.array(r_i, dtype=np.float64, ndmin=2)
    n = r_i.shape[0]

    def arr(x, shape):
        a = np.array(np.broadcast_to(np.asarray(x, dtype=np.float64), shape), order="C")
        if not np.all(np.isfinite(a)):
            raise ValueError("initial state must be finite")
        return a

    wheel_rate = np.asarray(wheel_rate, dtype=np.float64)
    w = wheel_rate.shape[-1] if wheel_rate.ndim else 0
    return SimState(np.zeros(n), arr(epoch_jd_utc, (n,)), arr(r_i, (n, 3)), arr(v_i, (n, 3)),
                    arr(mass_kg, (n,)), arr(q_bi, (n, 4)), arr(omega_bi_b, (n, 3)),
                    arr(wheel_rate, (n, w)), np.zeros((n, 3)), np.zeros((n, 3)),
                    np.full(n, -np.inf))


def make_params(n: int, inertia_b, wheel_axis_b, wheel_inertia, dry_mass_kg, facets: Facets,
                m_res_b=(0.0, 0.0, 0.0), inertia_rate_b=None,
                eddy_k_m4_ohm=0.0) -> SpacecraftParams:
    """SpacecraftParams for n spacecraft sharing one design (tile per-spacecraft arrays
    yourself for domain randomisation: every field is a plain array); eddy_k_m4_ohm >= 0 the
    eddy-current damping coefficient (``disturbances.eddy_current_torque``)."""
    if not (np.isfinite(eddy_k_m4_ohm) and eddy_k_m4_ohm >= 0.0):
        raise ValueError(f"eddy_k_m4_ohm must be finite and >= 0 m^4/Ohm, got {eddy_k_m4_ohm}")
    axes = np.asarray(wheel_axis_b, dtype=np.float64).reshape(-1, 3)
    js = np.asarray(wheel_inertia, dtype=np.float64).reshape(-1)
    if axes.shape[0] != js.shape[0]:
        raise ValueError(f"{axes.shape[0]} wheel axes but {js.shape[0]} wheel inertias")
    if np.any(js <= 0):
        raise ValueError("wheel spin inertia must be > 0 kg m^2")
    inertia = np.asarray(inertia_b, dtype=np.float64)
    if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T) or np.any(
            np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) <= 0):
        raise ValueError("inertia_b must be a symmetric positive-definite (3, 3) matrix")
    jdot = np.zeros((3, 3)) if inertia_rate_b is None else np.asarray(inertia_rate_b, float)
    f = tile_facets(facets, n)

    def tile(x, shape):
        return np.array(np.broadcast_to(np.asarray(x, dtype=np.float64), shape), order="C")

    w = js.shape[0]
    return SpacecraftParams(tile(inertia, (n, 3, 3)), tile(jdot, (n, 3, 3)), tile(axes, (n, w, 3)),
                            tile(js, (n, w)), tile(dry_mass_kg, (n,)), tile(m_res_b, (n, 3)),
                            f.area_m2, f.normal_b, f.cop_b, f.cd, f.rho_s, f.rho_d,
                            tile(eddy_k_m4_ohm, (n,)))


def make_env_outputs(n: int) -> EnvOutputs:
    """Zeroed EnvOutputs for n spacecraft."""
    z3 = lambda: np.zeros((n, 3))  # noqa: E731
    return EnvOutputs(z3(), z3(), z3(), np.zeros(n), np.zeros(n), np.zeros(n), z3(), z3())


# ------------------------------------------------------------------------------------------
# compiled core
# ------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _environment_one(n, state, params, models, out, work):
    """Evaluate the environment of spacecraft n at its current state into out[n]."""
    jd = state.epoch_jd_utc[n] + state.t_s[n] / DAY_S
    _mag_field_i_work_k(state.r_i[n], jd, models.magnetic, models.mag_g_t, models.mag_h_t,
                        models.mag_epochs_yr, models.mag_nmax, work[:6], out.mag_i[n])
    environment_after_field(n, jd, state, params, models, out, work)


@njit(cache=True, inline="always")
def _sun_cache(n, jd, state, models):
    """Recompute lane n's cached Sun and Moon if its clock moved more than sun_update_s."""
    if abs(jd - state.ephem_jd_utc[n]) * DAY_S > models.sun_update_s:
        sun_position_i_k(jd, state.sun_i[n])
        moon_position_i_k(jd, state.moon_i[n])
        state.ephem_jd_utc[n] = jd


@njit(cache=True, inline="always")
def environment_after_field(n, jd, state, params, models, out, work):
    """:func:`_environment_one` at UTC Julian date jd (the lane's clock) once out.mag_i[n]
    holds the field (the task steps synthesise the field of a chunk of lanes at once:
    :func:`magnetic.igrf_synth_lanes_k`)."""
    r_i = state.r_i[n]
    _sun_cache(n, jd, state, models)
    sun_i = state.sun_i[n]
    nu = shadow_fraction_k(r_i, sun_i, models.shadow)
    out.nu[n] = nu
    out.rho_kg_m3[n] = density_k(r_i, jd, models.atmosphere)
    out.pressure_n_m2[n] = solar_pressure_k(r_i, sun_i, nu)
    environment_body(n, state, params, models, out, work)


@njit(cache=True, inline="always")
def environment_body(n, state, params, models, out, work):
    """The attitude-dependent part of lane n's environment: the field and Sun in body axes and
    the disturbance torque and force at the current attitude, from out.mag_i, nu, rho and
    pressure of the current state (work (10, 3) scratch)."""
    r_i = state.r_i[n]
    q = state.q_bi[n]
    sun_i = state.sun_i[n]
    quat_rotate_k(q, out.mag_i[n], out.mag_b[n])
    # body-axes inputs of the disturbance models: work rows 6.. are scratch
    s_rel, v_rel_i, v_rel_b, r_b = work[6], work[7], work[8], work[9]
    for j in range(3):
        s_rel[j] = sun_i[j] - r_i[j]
    quat_rotate_k(q, s_rel, out.sun_hat_b[n])
    s_norm = np.sqrt(out.sun_hat_b[n, 0] ** 2 + out.sun_hat_b[n, 1] ** 2
                     + out.sun_hat_b[n, 2] ** 2)
    for j in range(3):
        out.sun_hat_b[n, j] /= s_norm
    air_velocity_rel_i_k(r_i, state.v_i[n], v_rel_i)
    quat_rotate_k(q, v_rel_i, v_rel_b)
    quat_rotate_k(q, r_i, r_b)
    disturbance_torque_force_k(models.disturbances, r_b, params.inertia_b[n], models.mu_m3_s2,
                               v_rel_b, out.rho_kg_m3[n], out.sun_hat_b[n],
                               out.pressure_n_m2[n], out.mag_b[n], params.m_res_b[n],
                               params.area_m2[n], params.normal_b[n], params.cop_b[n],
                               params.cd[n], params.rho_s[n], params.rho_d[n],
                               out.torque_dist_b[n], out.force_dist_b[n])
    k_e = params.eddy_k_m4_ohm[n]
    if models.disturbances & DIST_EDDY_CURRENT and k_e > 0.0:  # needs the rate
        eddy_current_torque_k(k_e, state.omega_bi_b[n], out.mag_b[n], s_rel)
        for j in range(3):
            out.torque_dist_b[n, j] += s_rel[j]


@njit(cache=True)
def sim_reset_env(state, params, models, out):
    """Evaluate the environment of every spacecraft at its current state (after a reset)."""
    work = stack_empty((10, 3))
    for n in range(state.t_s.shape[0]):
        state.ephem_jd_utc[n] = -np.inf
        _environment_one(n, state, params, models, out, work)


@njit(cache=True)
def sim_step(state, params, models, torque_ctrl_b, wheel_torque, force_thrust_b, mdot_kg_s,
             dt_s, method, out, ok):
    """Advance N spacecraft by dt_s (see the module docstring for the order of operations):
    the step pipeline's stage order (``envs/pipeline.py``'s STEP_TEMPLATE, generated below as
    ``_simulator_lanes``) in chunks of CHUNK_LANES spacecraft.

    torque_ctrl_b (N, 3) [N m] external control torque (magnetorquers, thrusters), body-fixed
    and held over the step; wheel_torque (N, W) [N m] wheel motor torques (W <= MAX_WHEELS);
    force_thrust_b (N, 3) [N] thrust in body axes; mdot_kg_s (N,) propellant flow; method a
    ``dynamics`` integration code. ok (N,) receives False where a spacecraft's new state
    would be non-finite: that spacecraft's attitude and orbit are left as they were (the
    front end raises).
    """
    n = state.t_s.shape[0]
    if state.wheel_rate.shape[1] > MAX_WHEELS:
        raise ValueError("sim_step: more reaction wheels than MAX_WHEELS (wheel_rate)")
    a = SimArrays(state, params, models, out, ok, torque_ctrl_b, wheel_torque, force_thrust_b,
                  mdot_kg_s, float(dt_s), method, np.empty((n, ENV_END_COLS)), np.empty(n))
    for lo in range(0, n, CHUNK_LANES):
        _simulator_lanes(lo, min(n, lo + CHUNK_LANES), torque_ctrl_b, a)


@njit(cache=True)
def sim_propagate(state, params, models, torque_ctrl_b, wheel_torque, force_thrust_b,
                  mdot_kg_s, dt_s, method, n_steps, out, ok):
    """n_steps of :func:`sim_step` with constant inputs, in compiled code; stops early (and
    leaves ok False) when a spacecraft goes non-finite."""
    for _ in range(n_steps):
        sim_step(state, params, models, torque_ctrl_b, wheel_torque, force_thrust_b, mdot_kg_s,
                 dt_s, method, out, ok)
        for n in range(ok.shape[0]):
            if not ok[n]:
                return


@njit(cache=True)
def sim_reset_env_lanes(state, params, models, out, lanes):
    """:func:`sim_reset_env` for the given lane indices only (a vector env's auto-reset)."""
    work = stack_empty((10, 3))
    for k in range(lanes.shape[0]):
        n = lanes[k]
        state.ephem_jd_utc[n] = -np.inf
        _environment_one(n, state, params, models, out, work)


# ------------------------------------------------------------------------------------------
# per-lane pieces for task kernels that interleave actuators with attitude substeps
# ------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _attitude_lane(n, state, params, models, held, wheel_torque, dt_s, method, x, y, work):
    """One attitude step of lane n into y (7 + W,) without committing it, every external
    torque evaluated in each RK4 stage from held (3, HELD_ROWS, 3) (``coupled.coupled_step_k``);
    wheel_torque (W,) the motor torques; x (7 + W,) and work (5, 7 + W) scratch. Returns False
    if the result is non-finite."""
    nw = state.wheel_rate.shape[1]
    for j in range(4):
        x[j] = state.q_bi[n, j]
    for j in range(3):
        x[4 + j] = state.omega_bi_b[n, j]
    for j in range(nw):
        x[7 + j] = state.wheel_rate[n, j]
    coupled_step_k(x, params.inertia_b[n], params.inertia_rate_b[n], params.wheel_axis_b[n],
                   params.wheel_inertia[n], held, models.disturbances, params.area_m2[n],
                   params.normal_b[n], params.cop_b[n], params.cd[n], params.rho_s[n],
                   params.rho_d[n], wheel_torque, dt_s, method, work, y)
    for j in range(7 + nw):
        if not np.isfinite(y[j]):
            return False
    return True


@njit(cache=True, inline="always")
def _commit_attitude(n, state, y):
    for j in range(4):
        state.q_bi[n, j] = y[j]
    for j in range(3):
        state.omega_bi_b[n, j] = y[4 + j]
    for j in range(state.wheel_rate.shape[1]):
        state.wheel_rate[n, j] = y[7 + j]


@njit(cache=True, inline="always")
def attitude_lane_step(n, state, params, models, held, wheel_torque, dt_s, method, x, y, work):
    """:func:`_attitude_lane` and commit; returns False (state untouched) if non-finite."""
    good = _attitude_lane(n, state, params, models, held, wheel_torque, dt_s, method, x, y,
                          work)
    if good:
        _commit_attitude(n, state, y)
    return good


@njit(cache=True, inline="always")
def orbit_lane(n, state, params, models, out, force_thrust_b, mdot_kg_s, dt_s, r_new, v_new,
               m_new):
    """Orbit RK4 of lane n over dt_s into r_new, v_new (1, 3), m_new (1,) without committing:
    gravity, the held disturbance force and the thrust force_thrust_b (3,) [N], rotated to ECI
    with the attitude at the start of the step, and the propellant flow mdot_kg_s. Returns
    False if the result is non-finite."""
    qc = stack_empty(4)
    q = state.q_bi[n]
    qc[0], qc[1], qc[2], qc[3] = q[0], -q[1], -q[2], -q[3]  # dcm_bi^T v = rotate(conj(q), v)
    a_extra, f_i = stack_empty((1, 3)), stack_empty((1, 3))
    quat_rotate_k(qc, out.force_dist_b[n], a_extra[0])
    quat_rotate_k(qc, force_thrust_b, f_i[0])
    for j in range(3):
        a_extra[0, j] /= state.mass_kg[n]
    mdot = stack_empty(1)
    mdot[0] = mdot_kg_s
    orbit_rk4_step(state.r_i[n:n + 1], state.v_i[n:n + 1], state.mass_kg[n:n + 1],
                   params.dry_mass_kg[n:n + 1], a_extra, f_i, mdot, dt_s, models.gravity,
                   models.mu_m3_s2, r_new, v_new, m_new)
    good = np.isfinite(m_new[0])
    for j in range(3):
        good = good and np.isfinite(r_new[0, j]) and np.isfinite(v_new[0, j])
    return good


@njit(cache=True, inline="always")
def commit_orbit_env(n, state, params, models, out, dt_s, r_new, v_new, m_new, work):
    """Store lane n's new orbit, advance its clock by dt_s and evaluate the environment at the
    new state (work (10, 3) scratch)."""
    commit_orbit(n, state, dt_s, r_new, v_new, m_new)
    _environment_one(n, state, params, models, out, work)


@njit(cache=True, inline="always")
def commit_orbit(n, state, dt_s, r_new, v_new, m_new):
    """Store lane n's new orbit (r_new, v_new (1, 3), m_new (1,)) and advance its clock."""
    for j in range(3):
        state.r_i[n, j] = r_new[0, j]
        state.v_i[n, j] = v_new[0, j]
    state.mass_kg[n] = m_new[0]
    state.t_s[n] += dt_s


# ------------------------------------------------------------------------------------------
# the simulator's stages (composed by cubesat_env.envs.pipeline: SIMULATOR)
# ------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def sim_constants(a):
    """(substeps 1, step [s], step [s], no coils, the caller's integration code)."""
    return 1, a.dt_s, a.dt_s, 0, a.method


@njit(cache=True, inline="always")
def sim_orbit_stage(lo, hi, a, period, r_new, v_new, m_new):
    """Stage "orbit" evaluated for lanes lo..hi-1: :func:`orbit_lane` with the caller's thrust
    and propellant flow into r_new, v_new (hi - lo, 3), m_new (hi - lo,); then the
    attitude-independent space environment at the step's end (Sun cache, field, shadow,
    density, pressure) into a.env_end, which the attitude step interpolates and
    :func:`sim_commit_stage` stores."""
    state, models = a.state, a.models
    work = stack_empty((6, 3))
    for n in range(lo, hi):
        i = n - lo
        a.ok[n] = orbit_lane(n, state, a.params, models, a.out, a.force_thrust_b[n],
                             a.mdot_kg_s[n], period, r_new[i:i + 1], v_new[i:i + 1],
                             m_new[i:i + 1])
        if not a.ok[n]:
            continue
        jd1 = state.epoch_jd_utc[n] + (state.t_s[n] + period) / DAY_S
        _sun_cache(n, jd1, state, models)
        sun_i = state.sun_i[n]
        e = a.env_end[n]
        _mag_field_i_work_k(r_new[i], jd1, models.magnetic, models.mag_g_t, models.mag_h_t,
                            models.mag_epochs_yr, models.mag_nmax, work, e[0:3])
        e[3] = shadow_fraction_k(r_new[i], sun_i, models.shadow)
        e[4] = density_k(r_new[i], jd1, models.atmosphere)
        e[5] = solar_pressure_k(r_new[i], sun_i, e[3])


@njit(cache=True, inline="always")
def sim_commands(n, a, action, cmd, u_cmd):
    """No actuator commands (the caller's torques are the inputs): effort 0."""
    return 0.0


@njit(cache=True, inline="always")
def sim_actuators(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy):
    """No actuator model: energy unchanged."""
    return energy


@njit(cache=True, inline="always")
def sim_attitude_inputs(n, a, no_coils, no_torque):
    """(no coil dipole, the caller's wheel motor torques a.wheel_torque[n] (W,))."""
    return no_coils, a.wheel_torque[n]


@njit(cache=True, inline="always")
def sim_held_inputs(n, a, k, n_sub, period, r1, v1, dipole, held, r_s, v_s):
    """The attitude RK4's stage inputs held (3, HELD_ROWS, 3) of lane n's step (one substep):
    the orbit at the stage times by cubic Hermite interpolation of the step's ends (the state
    and r1, v1 (3,)), the field, density and pressure linear between the start (a.out) and the
    end (a.env_end), the Sun of the step's end, the caller's control torque and the residual
    dipole plus dipole (3,)."""
    state, out, mu = a.state, a.out, a.models.mu_m3_s2
    e = a.env_end[n]
    b_mid = stack_empty(3)
    rho0, p0 = out.rho_kg_m3[n], out.pressure_n_m2[n]
    sun_i = state.sun_i[n]
    tau = a.torque_ctrl_b[n]
    hermite_k(state.r_i[n], state.v_i[n], r1, v1, period, 0.5, r_s, v_s)
    for j in range(3):
        b_mid[j] = 0.5 * (out.mag_i[n, j] + e[j])
    held_fill_k(held[0], state.r_i[n], state.v_i[n], sun_i, out.mag_i[n], rho0, p0, mu, tau)
    held_fill_k(held[1], r_s, v_s, sun_i, b_mid, 0.5 * (rho0 + e[4]), 0.5 * (p0 + e[5]), mu,
                tau)
    held_fill_k(held[2], r1, v1, sun_i, e[0:3], e[4], e[5], mu, tau)
    for st in range(3):
        held_dipole_k(held[st], a.models.disturbances, dipole, a.params.m_res_b[n],
                      a.params.eddy_k_m4_ohm[n])


@njit(cache=True, inline="always")
def sim_actuators_end(n, a, dipole_sum, n_sub):
    """Nothing after the attitude step."""


@njit(cache=True, inline="always")
def sim_commit_stage(lo, hi, a, period, r_new, v_new, m_new):
    """Stage "orbit" committed and stage "space environment" of the good lanes: the new orbit
    and clock, the end-of-step environment of :func:`sim_orbit_stage` and the
    attitude-dependent part at the new attitude (:func:`environment_body`)."""
    state, out = a.state, a.out
    work = stack_empty((10, 3))
    for n in range(lo, hi):
        i = n - lo
        if a.ok[n]:
            commit_orbit(n, state, period, r_new[i:i + 1], v_new[i:i + 1], m_new[i:i + 1])
            e = a.env_end[n]
            for j in range(3):
                out.mag_i[n, j] = e[j]
            out.nu[n], out.rho_kg_m3[n], out.pressure_n_m2[n] = e[3], e[4], e[5]
            environment_body(n, state, a.params, a.models, out, work)


@njit(cache=True, inline="always")
def sim_no_stage(lo, hi, a):
    """No sensors and no estimator in the simulator's step (the caller samples them:
    ``estimation/montecarlo.py``)."""


@njit(cache=True, inline="always")
def sim_task(lo, hi, a, effort):
    """No task: the number of lanes lo..hi-1 whose step went non-finite."""
    bad = 0
    for n in range(lo, hi):
        if not a.ok[n]:
            bad += 1
    return bad


# --- generated by envs/pipeline.py (STEP_TEMPLATE, SIMULATOR): do not edit ---


@njit(cache=True, _nrt=False)
def _simulator_lanes(lo, hi, action, record):
    """One control period of the simulator step for lanes lo..hi-1 (at most CHUNK_LANES),
    stage by stage (each stage's code stays hot in the instruction cache across the lanes);
    its SimArrays record is the argument. Returns the number of non-finite lanes."""
    a = record
    state, params, models = a.state, a.params, a.models
    n_sub, dt, period, n_coils, method = sim_constants(a)
    nw = state.wheel_rate.shape[1]
    r_new, v_new = stack_empty((CHUNK_LANES, 3)), stack_empty((CHUNK_LANES, 3))
    m_new, effort = stack_empty(CHUNK_LANES), stack_empty(CHUNK_LANES)
    cmd = stack_empty(MAX_COILS)[:n_coils]
    u_cmd = stack_empty(MAX_WHEELS)[:nw]
    no_torque = stack_zeros(MAX_WHEELS)[:nw]
    no_coils = stack_zeros(3)
    mag_b = stack_empty(3)
    dipole_sum = stack_empty(3)
    held = stack_empty((3, HELD_ROWS, 3))
    r_s, v_s = stack_empty(3), stack_empty(3)
    x, y = stack_empty(MAX_ATT_STATE)[:7 + nw], stack_empty(MAX_ATT_STATE)[:7 + nw]
    work = stack_empty((5, MAX_ATT_STATE))  # rows used up to 7 + nw
    # 3. orbit: evaluated first (stage 2 interpolates it), committed after stage 2
    sim_orbit_stage(lo, hi, a, period, r_new, v_new, m_new)
    # 1.-2. actuators and attitude in substeps, every torque evaluated in each RK4 stage
    for n in range(lo, hi):
        i = n - lo
        effort[i] = sim_commands(n, a, action, cmd, u_cmd)
        energy = 0.0
        good = a.ok[n]
        dipole_sum[:] = 0.0
        for s_k in range(n_sub):
            energy = sim_actuators(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy)
            if good:
                coil_dipole, wheel_torque = sim_attitude_inputs(n, a, no_coils, no_torque)
                sim_held_inputs(
                    n, a, s_k, n_sub, period, r_new[i], v_new[i], coil_dipole, held, r_s, v_s)
                good = attitude_lane_step(n, state, params, models, held, wheel_torque, dt,
                                          method, x, y, work)
        a.ok[n] = good
        a.power_w[n] = energy / period
        sim_actuators_end(n, a, dipole_sum, n_sub)
    # 3. orbit committed, 4. space environment at the new state
    sim_commit_stage(lo, hi, a, period, r_new, v_new, m_new)
    sim_no_stage(lo, hi, a)  # 5.
    sim_no_stage(lo, hi, a)  # 6.
    return sim_task(lo, hi, a, effort)  # 7.


# --- end of the generated block ---
