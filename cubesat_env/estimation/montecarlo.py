"""Compiled Monte Carlo consistency runs of the attitude filters on the coupled simulator.

One compiled loop advances N spacecraft (runs) with :func:`cubesat_env.simulator.sim_step` (the
step pipeline's order, ``envs/pipeline.py``, with the simulator's stages),
samples the real sensor models (gyro, star tracker, magnetometer, fine sun sensor, horizon
sensor) at the filter rate and runs F filters per spacecraft side by side on the *same*
measurements (MEKF and/or USQUE, each with its own sensor set), accumulating the statistics of
the consistency tests (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4): run-averaged NEES, the
fraction of errors inside the filter's 3-sigma, the ensemble error and predicted sigma per
axis, and the attitude-error angle.

Scenario of :func:`acceptance_scenario` (the acceptance tests and docs/estimation.md):
500 km circular orbit, i = 51.6 deg, RAAN = 0 at the 2025 March equinox, so the Sun lies in
the orbit plane (beta ~ 0: a 36-minute eclipse each orbit). The spacecraft is inertially
pointed, torque-free (disturbances off), with body z on the orbit normal and body x on the Sun
(each run perturbed by ``attitude_spread_deg`` and a random rate ~ ``rate_std_rad_s``). Star
tracker on +z (never blinded by Sun or Earth there: Earth exclusion 10 deg), fine sun sensor on
+x, horizon sensor on -x (nadir in its 60-deg field for a third of the orbit, around noon;
the runs start at noon).
The onboard reference models are the truth models (field: the simulator's IGRF stands in for
the onboard IGRF; Sun: the simulator's cached ephemeris; nadir: the true position, i.e. a
perfect GPS): the runs test the filters, not model errors. Gyro quantisation is off (it would
add lsb^2/12 of white rate noise that the filters do not model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .. import dynamics
from .. import simulator as S
from ..constants import WGS84_A_M
from ..disturbances import box_facets
from ..orbit import elements_to_state
from ..rng import seed_states
from ..rotations import dcm_to_quat, prv_to_quat, quat_mul
from ..sensors import (
    DirectionSensorConfig,
    FineSunConfig,
    GyroConfig,
    MagnetometerConfig,
    StarTrackerConfig,
    direction_sensor_params,
    direction_sensor_state,
    fine_sun_params,
    fine_sun_sample_k,
    fine_sun_state,
    gyro_params,
    gyro_sample_k,
    gyro_state,
    horizon_sample_k,
    magnetometer_params,
    magnetometer_sample_k,
    magnetometer_state,
    star_tracker_params,
    star_tracker_sample_k,
    star_tracker_state,
)
from ..timescale import julian_date
from ._common import WORK_ROWS, estimation_error_k, nees_k
from .mekf import (
    mekf_propagate_k,
    mekf_update_star_tracker_k,
    mekf_update_vector_k,
    star_tracker_covariance_b,
)
from .usque import (
    USQUE_WORK_ROWS,
    usque_propagate_k,
    usque_update_star_tracker_k,
    usque_update_vector_k,
)

__all__ = [
    "FILTERS",
    "USE_STAR_TRACKER",
    "USE_MAG",
    "USE_SUN",
    "USE_HORIZON",
    "FilterSpec",
    "Scenario",
    "MonteCarloResult",
    "acceptance_scenario",
    "run_monte_carlo",
]

#: Filter codes of the Monte Carlo loop.
FILTERS = {"mekf": 0, "usque": 1}
#: Sensor-set bits (a filter uses the sensors whose bits are set; the gyro always).
USE_STAR_TRACKER = 1
USE_MAG = 2
USE_SUN = 4
USE_HORIZON = 8


@njit(cache=True)
def _mc_loop(state, params, models, env, dt, n_steps, method,
             gp, gs, g_rng, stp, sts, st_rng, mp, ms, m_rng, sp, ss, s_rng, hp, hs, h_rng,
             f_code, f_set, f_q, f_beta, f_p, lam, grp_a, grp_f, r_st, sig_mag, sig_sun,
             sig_hzn, conv_rad, out_nees, out_nees_att, out_inside, out_err2, out_var,
             out_ang_max, out_ang_sum, out_conv_k, out_ok):
    n_sc = state.t_s.shape[0]
    n_f = f_code.shape[0]
    S.sim_reset_env(state, params, models, env)
    torque = np.zeros((n_sc, 3))
    wheel = np.zeros((n_sc, state.wheel_rate.shape[1]))
    thrust = np.zeros((n_sc, 3))
    mdot = np.zeros(n_sc)
    ok = np.ones(n_sc, dtype=np.bool_)
    work = np.empty((max(WORK_ROWS, USQUE_WORK_ROWS), 6))
    wm = np.empty(3)
    qm = np.empty(4)
    magm = np.empty(3)
    sunm = np.empty(5)
    hzm = np.empty(3)
    sref = np.empty(3)
    nref = np.empty(3)
    zero3 = np.zeros(3)
    e = np.empty(6)
    for n in range(n_sc):
        for f in range(n_f):
            out_ok[f, n] = True
    for k in range(n_steps):
        S.sim_step(state, params, models, torque, wheel, thrust, mdot, dt, method, env, ok)
        for n in range(n_sc):
            t = state.t_s[n]
            sv_n = gp.sigma_v_rad_per_sqrt_s[n]
            su_n = gp.sigma_u_rad_per_s_sqrt_s[n]
            gv = gyro_sample_k(gp, gs, n, state.omega_bi_b[n], g_rng[n], t, wm)
            stv = star_tracker_sample_k(stp, sts, n, state.q_bi[n], state.omega_bi_b[n],
                                        state.r_i[n], state.sun_i[n], state.moon_i[n],
                                        st_rng[n], t, qm)
            mv = magnetometer_sample_k(mp, ms, n, env.mag_b[n], zero3, m_rng[n], t, magm)
            sv = fine_sun_sample_k(sp, ss, n, env.sun_hat_b[n], env.nu[n], s_rng[n], t, sunm)
            hv = horizon_sample_k(hp, hs, n, state.q_bi[n], state.r_i[n], h_rng[n], t, hzm)
            rs = 0.0
            rn = 0.0
            for j in range(3):
                sref[j] = state.sun_i[n, j] - state.r_i[n, j]
                nref[j] = -state.r_i[n, j]
                rs += sref[j] * sref[j]
                rn += nref[j] * nref[j]
            rs = math.sqrt(rs)
            rn = math.sqrt(rn)
            for j in range(3):
                sref[j] /= rs
                nref[j] /= rn
            for f in range(n_f):
                q = f_q[f, n]
                beta = f_beta[f, n]
                p = f_p[f, n]
                usq = f_code[f] == 1
                if gv and out_ok[f, n]:
                    if usq:
                        out_ok[f, n] = usque_propagate_k(q, beta, p, wm, dt, sv_n, su_n, lam,
                                                         grp_a, grp_f, work)
                    else:
                        mekf_propagate_k(q, beta, p, wm, dt, sv_n, su_n, work)
                sset = f_set[f]
                if (sset & USE_STAR_TRACKER) != 0 and stv:
                    if usq:
                        usque_update_star_tracker_k(q, beta, p, qm, r_st[n], grp_a, grp_f,
                                                    np.inf, work)
                    else:
                        mekf_update_star_tracker_k(q, beta, p, qm, r_st[n], np.inf, work)
                if (sset & USE_MAG) != 0 and mv:
                    if usq:
                        usque_update_vector_k(q, beta, p, magm, env.mag_i[n], sig_mag[n], lam,
                                              grp_a, grp_f, np.inf, work)
                    else:
                        mekf_update_vector_k(q, beta, p, magm, env.mag_i[n], sig_mag[n],
                                             np.inf, work)
                if (sset & USE_SUN) != 0 and sv:
                    if usq:
                        usque_update_vector_k(q, beta, p, sunm[2:5], sref, sig_sun[n], lam,
                                              grp_a, grp_f, np.inf, work)
                    else:
                        mekf_update_vector_k(q, beta, p, sunm[2:5], sref, sig_sun[n], np.inf,
                                             work)
                if (sset & USE_HORIZON) != 0 and hv:
                    if usq:
                        usque_update_vector_k(q, beta, p, hzm, nref, sig_hzn[n], lam, grp_a,
                                              grp_f, np.inf, work)
                    else:
                        mekf_update_vector_k(q, beta, p, hzm, nref, sig_hzn[n], np.inf, work)
                estimation_error_k(state.q_bi[n], gs.bias_rad_s[n], q, beta, e)
                v = nees_k(e, p, work)
                va = nees_k(e[0:3], p[0:3, 0:3], work)
                if not (math.isfinite(v) and math.isfinite(va)):
                    out_ok[f, n] = False
                out_nees[f, k] += v
                out_nees_att[f, k] += va
                ang = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
                out_ang_sum[f, k] += ang
                if ang > out_ang_max[f, k]:
                    out_ang_max[f, k] = ang
                if ang > conv_rad:
                    out_conv_k[f, n] = k
                for j in range(6):
                    out_err2[f, k, j] += e[j] * e[j]
                    out_var[f, k, j] += p[j, j]
                    if e[j] * e[j] <= 9.0 * p[j, j]:
                        out_inside[f, j] += 1.0


@dataclass(frozen=True)
class FilterSpec:
    """One filter of a Monte Carlo: ``filter`` in FILTERS, ``sensors`` a USE_* bitmask."""

    filter: str = "mekf"
    sensors: int = USE_STAR_TRACKER

    def __post_init__(self) -> None:
        if self.filter not in FILTERS:
            raise ValueError(f"unknown filter {self.filter!r}; allowed: {sorted(FILTERS)}")
        if not 0 < int(self.sensors) < 16:
            raise ValueError("sensors must be a non-empty USE_* bitmask")


@dataclass
class Scenario:
    """Everything a Monte Carlo needs (built by :func:`acceptance_scenario`)."""

    state: S.SimState
    params: S.SpacecraftParams
    models: S.EnvModels
    dt_s: float
    n_steps: int
    gyro: tuple
    star_tracker: tuple
    mag: tuple
    sun: tuple
    horizon: tuple
    q0_hat: NDArray[np.float64]  # (N, 4) initial estimates
    p0: NDArray[np.float64]  # (N, 6, 6) initial covariance
    r_st: NDArray[np.float64]  # (N, 3, 3) star-tracker noise in body axes [rad^2]
    sig_mag: NDArray[np.float64]  # (N, 3) [T]
    sig_sun: NDArray[np.float64]  # (N, 3) [rad]
    sig_hzn: NDArray[np.float64]  # (N, 3) [rad]
    info: dict = field(default_factory=dict)


class MonteCarloResult(NamedTuple):
    """Statistics of one Monte Carlo, filter index first (F filters, T steps, N runs)."""

    t_s: NDArray[np.float64]  # (T,) time of each step [s]
    nees: NDArray[np.float64]  # (F, T) run-averaged 6-state NEES
    nees_att: NDArray[np.float64]  # (F, T) run-averaged attitude NEES (3 dof)
    inside_3sigma: NDArray[np.float64]  # (F, 6) fraction of |e_i| <= 3 sigma_i over runs x steps
    rms_err: NDArray[np.float64]  # (F, T, 6) ensemble RMS error per state
    rms_sigma: NDArray[np.float64]  # (F, T, 6) RMS of the filter's sigma per state
    ang_max_rad: NDArray[np.float64]  # (F, T) largest attitude-error angle over the runs
    ang_mean_rad: NDArray[np.float64]  # (F, T) mean attitude-error angle
    conv_t_s: NDArray[np.float64]  # (F, N) last time the attitude error exceeded conv_deg
    ok: NDArray[np.bool_]  # (F, N) no non-finite NEES and no loss of positive definiteness
    final_err: NDArray[np.float64]  # (F, N, 6) error state at the end
    final_sigma: NDArray[np.float64]  # (F, N, 6) filter sigma at the end
    n_runs: int


def _lane_quats(rng: np.random.Generator, base: NDArray[np.float64], spread_rad: float,
                n: int) -> NDArray[np.float64]:
    """base (x) dq(theta), theta ~ N(0, spread^2 I) per lane."""
    th = rng.normal(0.0, spread_rad, (n, 3)) if spread_rad > 0 else np.zeros((n, 3))
    return quat_mul(np.broadcast_to(base, (n, 4)), prv_to_quat(th))


def acceptance_scenario(n_runs: int = 100, duration_s: float = 5700.0, dt_s: float = 1.0,
                        seed: int = 0, *, p0_att_deg: float = 1.0,
                        bias_std_rad_s: float = 1e-3, init_error_deg: float | None = None,
                        attitude_spread_deg: float = 2.0, rate_std_rad_s: float = 5e-6,
                        gyro: GyroConfig | None = None, star_tracker: StarTrackerConfig | None
                        = None, mag: MagnetometerConfig | None = None,
                        sun: FineSunConfig | None = None,
                        horizon: DirectionSensorConfig | None = None) -> Scenario:
    """The acceptance scenario (module docstring) for n_runs spacecraft over duration_s.

    Initial estimates: attitude error ~ N(0, p0_att_deg^2 I) per axis, or, with
    init_error_deg, exactly that angle about a random axis per run (P0 attitude sigma then
    p0_att_deg); bias estimate 0 with the gyro's turn-on bias ~ N(0, bias_std_rad_s^2 I) and
    the same P0 bias block. Sensors at 1/dt_s unless configs are given (their periods should
    be dt_s: the filters run at the simulator step).
    """
    if n_runs < 1 or not duration_s > 0 or not dt_s > 0:
        raise ValueError("n_runs >= 1, duration_s > 0 and dt_s > 0 required")
    n = int(n_runs)
    rng = np.random.default_rng(seed)
    jd0 = float(julian_date(2025, 3, 20, 12, 0, 0.0))
    inc = math.radians(51.6)
    r0, v0 = elements_to_state(WGS84_A_M + 500e3, 0.0, inc, 0.0, 0.0, 0.0)
    # body z = orbit normal, body x = the Sun's direction projected normal to z
    from ..ephemeris import sun_position_i

    z_i = np.cross(r0, v0)
    z_i /= np.linalg.norm(z_i)
    s_i = np.asarray(sun_position_i(jd0), dtype=float) - r0
    x_i = s_i - (s_i @ z_i) * z_i
    x_i /= np.linalg.norm(x_i)
    y_i = np.cross(z_i, x_i)
    q_base = dcm_to_quat(np.vstack([x_i, y_i, z_i]))  # rows: body axes in ECI = dcm_bi
    q_true = _lane_quats(rng, q_base, math.radians(attitude_spread_deg), n)
    omega = rng.normal(0.0, rate_std_rad_s, (n, 3))
    state = S.make_state(jd0, np.tile(r0, (n, 1)), np.tile(v0, (n, 1)), 4.0, q_true, omega,
                         np.zeros((n, 0)))
    params = S.make_params(n, np.diag([0.035, 0.040, 0.012]), np.zeros((0, 3)), np.zeros(0),
                           4.0, box_facets("3U"))
    models = S.env_models(gravity="j2", magnetic="igrf", shadow="conical",
                          atmosphere="exponential", disturbances="none")
    t1 = dt_s
    gyro = gyro or GyroConfig(period_s=dt_s, lsb_rad_s=0.0, bias_std_rad_s=bias_std_rad_s)
    star_tracker = star_tracker or StarTrackerConfig(
        period_s=dt_s, earth_exclusion_rad=math.radians(10.0))
    mag = mag or MagnetometerConfig(period_s=dt_s)
    sun_dcm = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # sensor z = body x
    sun = sun or FineSunConfig(period_s=dt_s, dcm_sb=sun_dcm)
    # horizon sensor boresight on body -x: nadir is in view for +-60 deg of orbit around noon
    hzn_dcm = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    horizon = horizon or DirectionSensorConfig(period_s=dt_s, dcm_sb=hzn_dcm)
    seeds = np.random.SeedSequence(seed).spawn(5)

    def lane_rng(ss):
        return seed_states(int(ss.generate_state(1)[0]), n)

    gp = gyro_params(gyro, n)
    g_rng = lane_rng(seeds[0])
    gs = gyro_state(gp, g_rng, t1)
    stp = star_tracker_params(star_tracker, n)
    mp = magnetometer_params(mag, n)
    sp = fine_sun_params(sun, n)
    hp = direction_sensor_params(horizon, n)
    # initial estimates
    p0_att = math.radians(p0_att_deg)
    if init_error_deg is None:
        err = rng.normal(0.0, p0_att, (n, 3))
    else:
        ax = rng.normal(size=(n, 3))
        err = ax / np.linalg.norm(ax, axis=1, keepdims=True) * math.radians(init_error_deg)
    # q_true = q_hat (x) dq(err)  ->  q_hat = q_true (x) dq(-err)
    q0_hat = quat_mul(q_true, prv_to_quat(-err))
    p0 = np.zeros((n, 6, 6))
    p0[:, [0, 1, 2], [0, 1, 2]] = p0_att ** 2
    p0[:, [3, 4, 5], [3, 4, 5]] = bias_std_rad_s ** 2
    r_st = np.broadcast_to(star_tracker_covariance_b(
        star_tracker.dcm_sb, star_tracker.sigma_cross_rad, star_tracker.sigma_roll_rad),
        (n, 3, 3)).copy()
    sig_mag = np.broadcast_to(np.asarray(mp.noise_std_t[0]), (n, 3)).copy()
    sig_sun = np.full((n, 3), float(np.max(sp.noise_std_rad[0])))
    sig_hzn = np.full((n, 3), float(hp.noise_std_rad[0]))
    return Scenario(
        state, params, models, float(dt_s), int(round(duration_s / dt_s)),
        (gp, gs, g_rng),
        (stp, star_tracker_state(n, t1), lane_rng(seeds[1])),
        (mp, magnetometer_state(n, t1), lane_rng(seeds[2])),
        (sp, fine_sun_state(n, t1), lane_rng(seeds[3])),
        (hp, direction_sensor_state(n, t1), lane_rng(seeds[4])),
        q0_hat, p0, r_st, sig_mag, sig_sun, sig_hzn,
        info=dict(jd0=jd0, q_base=q_base, seed=seed))


def run_monte_carlo(scn: Scenario, filters: list[FilterSpec], lam: float = 1.0,
                    grp_a: float = 1.0, grp_f: float = 4.0, conv_deg: float = 1.0
                    ) -> MonteCarloResult:
    """Run the filters of ``filters`` on the scenario (mutates its state and sensor states).

    lam, grp_a, grp_f: USQUE parameters; conv_deg: threshold of the convergence time
    (``conv_t_s``: the last time a run's attitude error exceeded it; 0 if never).
    """
    if not filters:
        raise ValueError("give at least one FilterSpec")
    n = scn.q0_hat.shape[0]
    n_f = len(filters)
    t_n = scn.n_steps
    f_code = np.array([FILTERS[f.filter] for f in filters], dtype=np.int64)
    f_set = np.array([int(f.sensors) for f in filters], dtype=np.int64)
    f_q = np.array(np.broadcast_to(scn.q0_hat, (n_f, n, 4)), order="C")
    f_beta = np.zeros((n_f, n, 3))
    f_p = np.array(np.broadcast_to(scn.p0, (n_f, n, 6, 6)), order="C")
    out = dict(nees=np.zeros((n_f, t_n)), nees_att=np.zeros((n_f, t_n)),
               inside=np.zeros((n_f, 6)), err2=np.zeros((n_f, t_n, 6)),
               var=np.zeros((n_f, t_n, 6)), ang_max=np.zeros((n_f, t_n)),
               ang_sum=np.zeros((n_f, t_n)), conv=np.full((n_f, n), -1, dtype=np.int64),
               ok=np.ones((n_f, n), dtype=np.bool_))
    gp, gs, g_rng = scn.gyro
    stp, sts, st_rng = scn.star_tracker
    mp, ms, m_rng = scn.mag
    sp, ss, s_rng = scn.sun
    hp, hs, h_rng = scn.horizon
    _mc_loop(scn.state, scn.params, scn.models, S.make_env_outputs(n), scn.dt_s, t_n, dynamics.RK4,
             gp, gs, g_rng, stp, sts, st_rng, mp, ms, m_rng, sp, ss, s_rng, hp, hs, h_rng,
             f_code, f_set, f_q, f_beta, f_p, float(lam), float(grp_a), float(grp_f),
             scn.r_st, scn.sig_mag, scn.sig_sun, scn.sig_hzn, math.radians(conv_deg),
             out["nees"], out["nees_att"], out["inside"], out["err2"], out["var"],
             out["ang_max"], out["ang_sum"], out["conv"], out["ok"])
    from ._common import estimation_error

    final_err = np.stack([estimation_error(scn.state.q_bi, gs.bias_rad_s, f_q[f], f_beta[f])
                          for f in range(n_f)])
    final_sigma = np.sqrt(np.diagonal(f_p, axis1=2, axis2=3))
    return MonteCarloResult(
        scn.dt_s * np.arange(1, t_n + 1), out["nees"] / n, out["nees_att"] / n,
        out["inside"] / (n * t_n), np.sqrt(out["err2"] / n), np.sqrt(out["var"] / n),
        out["ang_max"], out["ang_sum"] / n, scn.dt_s * (out["conv"] + 1.0), out["ok"],
        final_err, final_sigma, n)
