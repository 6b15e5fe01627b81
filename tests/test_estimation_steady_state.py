"""Steady-state Kalman filter and closed-loop linear covariance analysis: the DARE and Lyapunov
solvers against scipy, the MEKF's converged covariance against the DARE, and the LinCov
prediction against a Monte Carlo of the nonlinear simulator in closed loop (real gyro and
star-tracker models, the constant-gain filter, the quaternion PD)."""

import math

import numpy as np
import pytest
from numba import njit
from scipy.linalg import solve_discrete_are
from scipy.linalg import solve_discrete_lyapunov as scipy_lyap

from cubesat_env import simulator as S
from cubesat_env.control.pd import quaternion_pd_gains
from cubesat_env.estimation import (
    MEKF,
    SteadyStateFilter,
    attitude_steady_state,
    closed_loop_lincov,
    mekf_propagate_batch,
    mekf_update_star_tracker_batch,
    solve_dare,
    solve_discrete_lyapunov,
    star_tracker_covariance_b,
    steady_state_propagate_k,
    steady_state_update_k,
)
from cubesat_env.estimation.montecarlo import acceptance_scenario
from cubesat_env.rng import normal_k, seed_states
from cubesat_env.rotations import prv_to_quat, quat_error_k, quat_mul, quat_to_prv_k
from cubesat_env.sensors import GyroConfig, StarTrackerConfig, gyro_sample_k, star_tracker_sample_k

RNG = np.random.default_rng(5)
ARCSEC = math.pi / 180 / 3600
SV, SU = 1e-4, 1e-6  # gyro ARW [rad/s^0.5], RRW [rad/s^1.5]
R_ST = star_tracker_covariance_b(np.eye(3), 10 * ARCSEC, 70 * ARCSEC)


def test_dare_matches_scipy():
    """Doubling solution of a random stabilisable/detectable DARE and of the attitude-error
    model equals scipy.linalg.solve_discrete_are (relative 1e-10)."""
    a = RNG.normal(size=(5, 5))
    b = RNG.normal(size=(5, 2))
    q = np.eye(5)
    r = np.diag([0.5, 2.0])
    x = solve_dare(a, b, q, r)
    ref = solve_discrete_are(a, b, q, r)
    assert np.abs(x - ref).max() < 1e-10 * np.abs(ref).max()
    ss = attitude_steady_state(0.2, SV, SU, R_ST)
    from cubesat_env.estimation import mekf_phi, mekf_process_noise
    phi = mekf_phi(np.zeros(3), 0.2)
    h = np.hstack([np.eye(3), np.zeros((3, 3))])
    ref = solve_discrete_are(phi.T, h.T, mekf_process_noise(0.2, SV, SU), R_ST)
    assert np.abs(ss.p_prior - ref).max() < 1e-10 * np.abs(ref).max()


def test_mekf_covariance_converges_to_the_dare_solution():
    """Inertial pointing (omega_hat = 0), star-tracker updates at 5 Hz: after 20 000 steps the
    MEKF's P+ equals the steady-state P+ (relative 1e-6), at a nonzero constant rate too.
    (Batch kernels called directly: 40 000 calls through the validating front end take 4 s.)"""
    for w in ([0.0, 0.0, 0.0], [0.01, -0.02, 0.005]):
        ss = attitude_steady_state(0.2, SV, SU, R_ST, omega_b=w)
        f = MEKF(1, SV, SU)
        args = (np.array([w]), np.full(1, 0.2), f.sigma_v, f.sigma_u, np.ones(1, dtype=bool))
        r_cov = R_ST[None].copy()
        gate, valid, nis = np.full(1, np.inf), np.ones(1, dtype=bool), np.empty(1)
        for _ in range(20000):
            mekf_propagate_batch(f.q_hat, f.beta_hat, f.P, *args)
            # the measurement's value does not enter P: measure the estimate itself
            mekf_update_star_tracker_batch(f.q_hat, f.beta_hat, f.P, f.q_hat.copy(), r_cov, gate,
                                       valid, nis)
        assert np.abs(f.P[0] - ss.p_post).max() < 1e-6 * np.abs(ss.p_post).max()


def test_lyapunov_matches_scipy_and_rejects_unstable_loops():
    a = RNG.normal(size=(6, 6))
    a *= 0.95 / np.max(np.abs(np.linalg.eigvals(a)))
    q = np.diag(RNG.uniform(0.1, 1.0, 6))
    ref = scipy_lyap(a, q)
    assert np.abs(solve_discrete_lyapunov(a, q) - ref).max() < 1e-10 * np.abs(ref).max()
    with pytest.raises(ValueError, match="not stable"):
        solve_discrete_lyapunov(1.01 * np.eye(2), np.eye(2))


def test_lincov_knowledge_equals_filter_covariance_without_control_coupling():
    """With a negligible controller (tiny gains) the closed loop's knowledge covariance equals
    the filter's steady-state P+ attitude block (rel 1e-3): the separation principle."""
    j = np.diag([0.035, 0.040, 0.012])
    ss = attitude_steady_state(0.2, SV, SU, R_ST)
    kp, kd = quaternion_pd_gains(j, 1e-3, 0.7)
    lc = closed_loop_lincov(j, kp, kd, 0.2, SV, SU, R_ST, ss.gain)
    ref = ss.p_post[:3, :3]
    assert np.abs(lc.knowledge_cov - ref).max() < 1e-3 * np.abs(ref).max()
    assert np.abs(lc.bias_error_cov - ss.p_post[3:, 3:]).max() < 1e-3 * ss.p_post[3, 3]


@njit(cache=True)
def _closed_loop_mc(state, params, models, env, dt, n_steps, gp, gs, g_rng, stp, sts, st_rng,
                    q_hat, beta_hat, gain, q_ref, kp, kd, tau_std, tau_rng, u, sums):
    """n_steps of: disturbed simulator step, gyro + star-tracker samples, constant-gain filter,
    quaternion PD on the estimate. sums (6, 3): sum / sum of squares of the knowledge error,
    the control error and the count of invalid star-tracker samples (row 4)."""
    n_sc = state.t_s.shape[0]
    torque = np.empty((n_sc, 3))
    wheel = np.zeros((n_sc, 0))
    ok = np.ones(n_sc, dtype=np.bool_)
    wm = np.empty(3)
    qm = np.empty(4)
    dq = np.empty(4)
    e = np.empty(3)
    w_hat = np.empty(3)
    S.sim_reset_env(state, params, models, env)
    for _ in range(n_steps):
        for n in range(n_sc):
            for j in range(3):
                torque[n, j] = u[n, j] + tau_std * normal_k(tau_rng[n])
        S.sim_step(state, params, models, torque, wheel, np.zeros((n_sc, 3)), np.zeros(n_sc),
                   dt, 0, env, ok)
        for n in range(n_sc):
            t = state.t_s[n]
            gyro_sample_k(gp, gs, n, state.omega_bi_b[n], g_rng[n], t, wm)
            stv = star_tracker_sample_k(stp, sts, n, state.q_bi[n], state.omega_bi_b[n],
                                        state.r_i[n], state.sun_i[n], state.moon_i[n],
                                        st_rng[n], t, qm)
            steady_state_propagate_k(q_hat[n], beta_hat[n], wm, dt)
            if stv:
                steady_state_update_k(q_hat[n], beta_hat[n], qm, gain)
            else:
                sums[4, 0] += 1.0
            for j in range(3):
                w_hat[j] = wm[j] - beta_hat[n, j]
            # quaternion PD on the estimate, torque = -Kp q_br_v - Kd omega_hat (inertial
            # target, no feed-forward: control.pd.quaternion_pd_k's law, written out here so
            # that this test does not follow that kernel's evolving argument list)
            quat_error_k(q_hat[n], q_ref, dq)
            for r in range(3):
                acc = 0.0
                for c in range(3):
                    acc -= kp[r, c] * dq[1 + c] + kd[r, c] * w_hat[c]
                u[n, r] = acc
            quat_error_k(state.q_bi[n], q_hat[n], dq)
            quat_to_prv_k(dq, e)
            for j in range(3):
                sums[0, j] += e[j]
                sums[1, j] += e[j] * e[j]
            quat_error_k(state.q_bi[n], q_ref, dq)
            quat_to_prv_k(dq, e)
            for j in range(3):
                sums[2, j] += e[j]
                sums[3, j] += e[j] * e[j]


def test_lincov_matches_nonlinear_monte_carlo():
    """PD (wn = 0.1 rad/s, zeta = 0.7) + steady-state filter at 5 Hz, gyro 1e-4/1e-6, star
    tracker 10"/70", disturbance torque 2e-6 N m per 0.2 s step: 200 runs x 300 s of the
    nonlinear simulator, each started from a draw of the LinCov stationary covariance, give
    per-axis 1-sigma knowledge and control errors within 10 % of the LinCov prediction (the
    estimate's sampling error is ~3 %; means within 3 sampling sigma of 0)."""
    n_runs, dt, t_end = 200, 0.2, 300.0
    j = np.diag([0.035, 0.040, 0.012])
    kp, kd = quaternion_pd_gains(j, 0.1, 0.7)
    tau_std = 2e-6
    ss = attitude_steady_state(dt, SV, SU, R_ST)
    lc = closed_loop_lincov(j, kp, kd, dt, SV, SU, R_ST, ss.gain, tau_std)
    gyro = GyroConfig(period_s=dt, lsb_rad_s=0.0, sigma_v_rad_per_sqrt_s=SV,
                      sigma_u_rad_per_s_sqrt_s=SU)
    st = StarTrackerConfig(period_s=dt, earth_exclusion_rad=math.radians(10.0))
    scn = acceptance_scenario(n_runs, t_end, dt, seed=1, attitude_spread_deg=0.0,
                              rate_std_rad_s=0.0, gyro=gyro, star_tracker=st)
    scn.params.inertia_b[:] = j
    models = S.env_models(gravity="point_mass", magnetic="dipole", shadow="none",
                          disturbances="none")
    q_ref = scn.info["q_base"]
    # initial state from the stationary covariance: z = [theta, omega, e_b, theta_hat, u]
    z = RNG.multivariate_normal(np.zeros(15), lc.cov, n_runs)
    scn.state.q_bi[:] = quat_mul(q_ref, prv_to_quat(z[:, 0:3]))
    scn.state.omega_bi_b[:] = z[:, 3:6]
    gp, gs, g_rng = scn.gyro
    gs.bias_rad_s[:] = RNG.normal(0, 1e-4, (n_runs, 3))
    filt = SteadyStateFilter(n_runs, ss.gain, quat_mul(q_ref, prv_to_quat(z[:, 9:12])),
                             gs.bias_rad_s - z[:, 6:9])
    u = np.ascontiguousarray(z[:, 12:15])
    sums = np.zeros((6, 3))
    stp, sts, st_rng = scn.star_tracker
    n_steps = scn.n_steps
    _closed_loop_mc(scn.state, scn.params, models, S.make_env_outputs(n_runs), dt, n_steps,
                    gp, gs, g_rng, stp, sts, st_rng, filt.q_hat, filt.beta_hat, ss.gain,
                    q_ref, kp, kd, tau_std, seed_states(99, n_runs), u, sums)
    m = n_runs * n_steps
    assert sums[4, 0] == 0.0  # the star tracker was never blinded
    know = np.sqrt(sums[1] / m)
    ctrl = np.sqrt(sums[3] / m)
    pred_k, pred_c = lc.knowledge_sigma_rad, lc.control_sigma_rad
    print(f"\nknowledge 1-sigma [arcsec] MC {np.round(know / ARCSEC, 2)} LinCov "
          f"{np.round(pred_k / ARCSEC, 2)}; control MC {np.round(ctrl / ARCSEC, 2)} LinCov "
          f"{np.round(pred_c / ARCSEC, 2)}")
    assert np.all(np.abs(know / pred_k - 1) < 0.10), know / pred_k
    assert np.all(np.abs(ctrl / pred_c - 1) < 0.10), ctrl / pred_c
    assert np.all(np.abs(sums[0] / m) < 3 * pred_k / math.sqrt(n_runs))
    assert np.all(np.abs(sums[2] / m) < 3 * pred_c / math.sqrt(n_runs))


def test_steady_state_filter_front_end():
    ss = attitude_steady_state(1.0, SV, SU, R_ST)
    f = SteadyStateFilter(2, ss.gain)
    f.propagate(np.zeros((2, 3)), 1.0)
    f.update_star_tracker(np.tile([1.0, 0, 0, 0], (2, 1)))
    assert np.allclose(f.q_hat, [1.0, 0, 0, 0])
    with pytest.raises(ValueError, match="shape"):
        SteadyStateFilter(2, np.zeros((3, 6)))
