"""Classical control laws: algebra against independent constructions, and closed loops on the
coupled simulator (3U, 500 km, 51.6 deg, IGRF, all disturbances) with physical tolerances."""

import math

import numpy as np
import pytest
from numba import njit
from scipy.optimize import least_squares

from cubesat_env import control as C
from cubesat_env import orbit
from cubesat_env import simulator as S
from cubesat_env.actuators import wheel_distribution, wheel_torque_from_body_torque_k
from cubesat_env.constants import MU_EARTH_M3_S2, WGS84_A_M
from cubesat_env.disturbances import box_facets
from cubesat_env.dynamics import RK4
from cubesat_env.propulsion import allocation_system
from cubesat_env.rotations import (
    cross_k,
    prv_to_quat,
    quat_angle,
    quat_conj,
    quat_error_k,
    quat_mul,
    quat_rotate,
    quat_to_dcm,
)
from cubesat_env.timescale import julian_date

JD0 = float(julian_date(2025, 3, 20, 12, 0, 0.0))
J3U = np.diag([0.035, 0.036, 0.008])
ALT = 500e3
INC = math.radians(51.6)
DEG = math.pi / 180.0
# Rounding bounds: k EPS times the scale of the quantity (np.allclose's default atol of 1e-8 is
# always overridden: it would swamp quantities of 1e-3 and below).
EPS = np.finfo(float).eps
N_ORBIT = math.sqrt(MU_EARTH_M3_S2 / (WGS84_A_M + ALT) ** 3)
PERIOD = 2 * math.pi / N_ORBIT
JS = 1.6e-5  # wheel spin inertia [kg m^2] (10 mN m s at 6000 rpm)


def make_sim(q_bi, omega_bi_b, wheel_rate=None, models=None, dt_facets="3U"):
    r0, v0 = orbit.elements_to_state(WGS84_A_M + ALT, 0.0, INC, math.radians(30.0), 0.0,
                                     math.radians(10.0))
    nw = 0 if wheel_rate is None else len(wheel_rate)
    state = S.make_state(JD0, r0[None], v0[None], 4.0, np.asarray(q_bi)[None],
                         np.asarray(omega_bi_b)[None],
                         np.zeros((1, 0)) if nw == 0 else np.asarray(wheel_rate)[None])
    params = S.make_params(1, J3U, np.eye(3)[:nw], np.full(nw, JS), 4.0,
                           box_facets(dt_facets, com_offset_m=(0.001, -0.001, 0.005)),
                           m_res_b=(0.0, 0.0, 1e-3))
    models = S.env_models() if models is None else models
    out = S.make_env_outputs(1)
    S.sim_reset_env(state, params, models, out)
    return state, params, models, out


# ------------------------------------------------------------------------------------------
# compiled closed-loop drivers (a flight computer with ideal sensors)
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def _detumble_run(state, params, models, out, dt, n_steps, law, gain, gain_mode, max_dip,
                  sat_mode, cutoff_hz, bstate, w_norm):
    """B-dot on the magnetometer / gyro truth; returns (max_k omega . tau_ctrl [W], number of
    saturated steps)."""
    ok = np.ones(1, dtype=np.bool_)
    tau = np.zeros((1, 3))
    wt = np.zeros((1, 0))
    f = np.zeros((1, 3))
    md = np.zeros(1)
    m = np.empty(3)
    worst = -np.inf
    n_sat = 0
    for k in range(n_steps):
        w = state.omega_bi_b[0]
        if law == 0:
            s = C.bdot_rate_k(w, out.mag_b[0], gain, gain_mode, max_dip, sat_mode, m)
        else:
            s = C.bdot_fd_k(out.mag_b[0], dt, cutoff_hz, gain, gain_mode, max_dip, sat_mode,
                            bstate, m)
        n_sat += s < 1.0
        cross_k(m, out.mag_b[0], tau[0])
        worst = max(worst, w[0] * tau[0, 0] + w[1] * tau[0, 1] + w[2] * tau[0, 2])
        S.sim_step(state, params, models, tau, wt, f, md, dt, RK4, out, ok)
        if not ok[0]:
            return np.inf, n_sat
        w_norm[k] = math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2)
    return worst, n_sat


@njit(cache=True)
def _pd_run(state, params, models, out, dt, n_steps, kind, q_fixed, kp, kd, ff, max_rate,
            max_torque, dist_w3, null_w, dump_gain, max_dip, h_target, err_hist, h_hist, qe_hist):
    """Quaternion PD on the wheels (truth as the estimate), optional momentum dumping."""
    ok = np.ones(1, dtype=np.bool_)
    nw = state.wheel_rate.shape[1]
    u = np.zeros((1, nw))
    text = np.zeros((1, 3))
    f = np.zeros((1, 3))
    md = np.zeros(1)
    q_ri = np.empty(4)
    w_ri = np.empty(3)
    a_ri = np.empty(3)
    tau_b = np.empty(3)
    hw = np.empty(3)
    m = np.empty(3)
    qe = np.empty(4)
    sun_rel = np.empty(3)
    axis_b = np.array([0.0, 0.0, 1.0])
    sec_b = np.array([1.0, 0.0, 0.0])
    inv_lim = np.ones(nw)
    axes = params.wheel_axis_b[0]
    js = params.wheel_inertia[0]
    for k in range(n_steps):
        for j in range(3):
            sun_rel[j] = state.sun_i[0, j] - state.r_i[0, j]
        C.pointing_target_k(kind, q_fixed, state.r_i[0], state.v_i[0], sun_rel, axis_b, sec_b,
                            q_ri, w_ri, a_ri)
        for j in range(3):
            hw[j] = 0.0
        for i in range(nw):
            for j in range(3):
                hw[j] += js[i] * state.wheel_rate[0, i] * axes[i, j]
        C.quaternion_pd_k(state.q_bi[0], state.omega_bi_b[0], q_ri, w_ri, a_ri, hw,
                          params.inertia_b[0], kp, kd, ff, max_rate, max_torque, 0, tau_b)
        if dump_gain > 0.0:
            C.momentum_dump_k(out.mag_b[0], hw, h_target, dump_gain, max_dip, 0, m)
            cross_k(m, out.mag_b[0], text[0])
            for j in range(3):  # the wheels cancel the known magnetic torque (feed-forward)
                tau_b[j] -= text[0, j]
        wheel_torque_from_body_torque_k(tau_b, dist_w3, null_w, inv_lim, 0, u[0])
        S.sim_step(state, params, models, text, u, f, md, dt, RK4, out, ok)
        if not ok[0]:
            return False
        C.pointing_target_k(kind, q_fixed, state.r_i[0], state.v_i[0], sun_rel, axis_b, sec_b,
                            q_ri, w_ri, a_ri)
        quat_error_k(state.q_bi[0], q_ri, qe)
        err_hist[k] = 2.0 * math.atan2(math.sqrt(qe[1] ** 2 + qe[2] ** 2 + qe[3] ** 2), qe[0])
        for j in range(4):
            qe_hist[k, j] = qe[j]
        s = 0.0
        for j in range(3):
            e = -h_target[j]
            for i in range(nw):
                e += js[i] * state.wheel_rate[0, i] * axes[i, j]
            s += e * e
        h_hist[k] = math.sqrt(s)
    return True


def pd_run(state, params, models, out, dt, n_steps, kp, kd, kind=C.TARGET_INERTIAL,
           q_fixed=(1.0, 0.0, 0.0, 0.0), ff=C.PD_FF_NONE, max_rate=np.inf, max_torque=np.inf,
           dump_gain=0.0, max_dip=0.2, h_target=(0.0, 0.0, 0.0)):
    dist, null = wheel_distribution(params.wheel_axis_b[0])
    err, h, qe = np.empty(n_steps), np.empty(n_steps), np.empty((n_steps, 4))
    assert _pd_run(state, params, models, out, dt, n_steps, kind, np.asarray(q_fixed, float),
                   kp, kd, ff, max_rate, np.full(3, max_torque), dist, null, dump_gain,
                   np.full(3, max_dip), np.asarray(h_target, float), err, h, qe)
    return err, h, qe


# ------------------------------------------------------------------------------------------
# saturation and B-dot algebra
# ------------------------------------------------------------------------------------------


def test_saturation_modes():
    v = np.array([0.3, -0.1, 0.05])
    lim = np.array([0.2, 0.2, 0.01])
    out = np.empty(3)
    s = C.saturate_k(v, lim, C.SAT_SCALE, out)
    assert s == pytest.approx(0.2)  # z axis is 5x over its limit
    assert np.allclose(out, 0.2 * v, rtol=8 * EPS, atol=0)
    assert np.all(np.abs(out) <= lim * (1 + 4 * EPS))
    C.saturate_k(v, lim, C.SAT_CLIP, out)
    assert out.tolist() == [0.2, -0.1, 0.01]
    assert C.saturate_k(v, np.full(3, np.inf), C.SAT_SCALE, out) == 1.0 and np.all(out == v)


def test_bdot_rate_matches_eq_68_and_eq_70():
    rng = np.random.default_rng(1)
    w = rng.normal(size=(200, 3)) * 0.1
    b = rng.normal(size=(200, 3)) * 3e-5
    k = 2.0e4
    m = C.bdot_rate(w, b, k, gain_mode="plain")
    wb_scale = k * np.abs(w).max(axis=1) * np.abs(b).max(axis=1)  # per row; components cancel
    assert np.all(np.abs(m - k * np.cross(w, b)) <= 16 * EPS * wb_scale[:, None])  # eq 68
    # eq 70: tau = -k (|B|^2 I - B B^T) omega
    w_mat = np.einsum("ni,ni->n", b, b)[:, None, None] * np.eye(3) - b[:, :, None] * b[:, None]
    tau = np.cross(m, b)
    scale = k * np.sum(b * b, axis=1) * np.linalg.norm(w, axis=1)  # |B|^2 |w| k, per row
    assert np.all(np.abs(tau + k * np.einsum("nij,nj->ni", w_mat, w))
                  <= 64 * EPS * scale[:, None])
    kn = 3e-5
    mn = C.bdot_rate(w, b, kn)
    taun = np.cross(mn, b)
    b_hat = b / np.linalg.norm(b, axis=1)[:, None]
    w_perp = w - np.einsum("ni,ni->n", w, b_hat)[:, None] * b_hat
    assert np.all(np.abs(taun + kn * w_perp)  # field-independent damping
                  <= 64 * EPS * kn * np.linalg.norm(w, axis=1)[:, None])
    # saturation: scale keeps the direction, clip keeps signs; both dissipate
    for sat in ("scale", "clip"):
        ms = C.bdot_rate(w, b, kn, 0.05, saturation=sat)
        assert np.all(np.abs(ms) <= 0.05 * (1 + 4 * EPS))
        power_scale = (np.linalg.norm(w, axis=1) * np.linalg.norm(ms, axis=1)
                       * np.linalg.norm(b, axis=1))  # omega . (m x B) <= 0 up to its rounding
        assert np.all(np.einsum("ni,ni->n", w, np.cross(ms, b)) <= 16 * EPS * power_scale)
        assert np.all(np.sign(ms) == np.sign(mn))
    ms = C.bdot_rate(w, b, kn, 0.05)
    cosang = np.einsum("ni,ni->n", ms, mn) / np.linalg.norm(ms, axis=1) / np.linalg.norm(mn, axis=1)
    assert np.all(cosang > 1 - 32 * EPS)
    assert np.all(C.bdot_rate(w, np.zeros(3), kn) == 0.0)  # zero field: no command


def test_bdot_fd_matches_the_filtered_derivative_of_a_rotating_field():
    """Body rotating at constant omega in a fixed field: B_b rotates at -omega, dB/dt =
    -omega x B. The raw difference is the chord: the midpoint tangent times
    sinc = sin(W/2)/(W/2), W = |omega| dt. The first-order filter acts on this rotating vector
    as H(e^jW) = alpha / (1 - (1 - alpha) e^-jW): it scales by |H| and delays by -arg(H)/|omega|.
    """
    w = np.array([0.05, -0.12, 0.08])
    wn = np.linalg.norm(w)
    b0_i = np.array([2e-5, -1e-5, 3.5e-5])
    dt = 0.1
    t = np.arange(400) * dt
    k = 1.0e4
    big_w = wn * dt
    for fc in (np.inf, 2.0, 0.3):
        st = C.make_bdot_state()
        b_b = quat_rotate(prv_to_quat(w[None] * t[:, None]), b0_i)
        ms = np.array([C.bdot_fd(b, st, dt, k, fc, gain_mode="plain") for b in b_b])
        assert np.all(ms[0] == 0.0)
        alpha = 1.0 - math.exp(-2 * math.pi * fc * dt)
        h = alpha / (1 - (1 - alpha) * np.exp(-1j * big_w))
        delay = dt / 2 - np.angle(h) / wn
        t_eff = t - delay
        b_eff = quat_rotate(prv_to_quat(w[None] * t_eff[:, None]), b0_i)
        expect = abs(h) * math.sin(big_w / 2) / (big_w / 2) * k * np.cross(w, b_eff)
        err = np.abs(ms[200:] - expect[200:]).max() / np.abs(expect).max()
        print(f"fc {fc} Hz: |H| {abs(h):.4f}, delay {delay:.3f} s, max rel. error {err:.1e}")
        assert err < 1e-9, (fc, err)


def test_bdot_fd_filter_step_response_is_first_order():
    st = C.make_bdot_state()
    dt, fc = 0.5, 0.05
    C.bdot_fd(np.zeros(3), st, dt, 1.0, fc, gain_mode="plain")
    C.bdot_fd(np.zeros(3), st, dt, 1.0, fc, gain_mode="plain")  # filter initialised at 0
    rate = np.array([1e-7, 0.0, 0.0])  # ramp: constant raw derivative
    b = np.zeros(3)
    ys = []
    for _ in range(40):
        b = b + rate * dt
        ys.append(-C.bdot_fd(b, st, dt, 1.0, fc, gain_mode="plain")[0])
    n = np.arange(1, 41)
    expect = rate[0] * (1 - np.exp(-2 * np.pi * fc * dt * n))
    assert np.allclose(ys, expect, rtol=1e-9, atol=0)


def test_bdot_gain_and_magnetic_inclination():
    k = C.bdot_gain_optimal(N_ORBIT, INC, 0.008)
    assert k == pytest.approx(2 * N_ORBIT * (1 + math.sin(INC)) * 0.008, rel=8 * EPS)
    # equatorial orbit: xi = the dipole's tilt from the spin axis (IGRF 2025: ~9.2-9.8 deg)
    r, v = orbit.elements_to_state(WGS84_A_M + ALT, 0.0, 0.0, 0.0, 0.0, 0.0)
    jd = JD0 + np.linspace(0, 1, 25)
    xi = np.degrees(C.magnetic_inclination_rad(r, v, jd))
    assert np.all(np.abs(xi - 9.5) < 0.4), xi
    # polar orbit: xi sweeps 90 - tilt .. 90 over a day as the dipole turns
    r, v = orbit.elements_to_state(WGS84_A_M + ALT, 0.0, np.pi / 2, 0.0, 0.0, 0.0)
    xi = np.degrees(C.magnetic_inclination_rad(r, v, JD0 + np.linspace(0, 1, 97)))
    assert 79.9 < xi.min() < 81.0 and xi.max() > 89.5


# ------------------------------------------------------------------------------------------
# B-dot closed loops
# ------------------------------------------------------------------------------------------


def _detumble(law, dt, n_orbits, sat="scale", max_dip=0.2, cutoff_hz=0.1, w0_deg_s=10.0):
    w0 = w0_deg_s * DEG * np.array([0.6, -0.5, 0.62]) / np.linalg.norm([0.6, -0.5, 0.62])
    q0 = np.array([0.8, 0.2, -0.4, 0.4]) / np.linalg.norm([0.8, 0.2, -0.4, 0.4])
    state, params, models, out = make_sim(q0, w0)
    gain = float(C.bdot_gain_optimal(N_ORBIT, INC, 0.008))
    n = int(n_orbits * PERIOD / dt)
    w_norm = np.empty(n)
    worst, n_sat = _detumble_run(state, params, models, out, dt, n, law, gain,
                                 C.BDOT_GAIN_NORMALIZED, np.full(3, max_dip),
                                 C.SATURATION_MODES[sat], cutoff_hz, C.make_bdot_state(), w_norm)
    above = np.flatnonzero(w_norm > 1 * DEG)
    t_detumbled = (above[-1] + 1) * dt if above.size else 0.0
    return worst, w_norm, t_detumbled, n_sat / n


@pytest.mark.parametrize("sat, max_dip, w0", [("scale", 0.2, 10.0), ("scale", 0.2, 15.0),
                                              ("scale", 0.05, 10.0), ("clip", 0.05, 10.0)])
def test_bdot_rate_form_detumbles_a_3u_and_never_adds_energy(sat, max_dip, w0):
    worst, w_norm, t_det, f_sat = _detumble(0, 1.0, 2.0, sat, max_dip, w0_deg_s=w0)
    print(f"rate form ({sat}, {max_dip} A m^2): {w0} -> 1 deg/s in {t_det:.0f} s = "
          f"{t_det / PERIOD:.2f} orbits; final {np.degrees(w_norm[-1]):.3f} deg/s; "
          f"saturated {100 * f_sat:.1f} % of steps; max omega.tau = {worst:.2e} W")
    # W: the control torque never adds kinetic energy (<= 0 exactly; 1e-15 W is ~1e-9 of the
    # |omega| |m| |B| ~ 1e-6 W power scale, far above rounding, far below any real injection)
    assert worst <= 1e-15
    assert t_det < (1.0 if max_dip == 0.2 else 2.0) * PERIOD
    assert np.degrees(w_norm[-600:]).max() < 0.5
    if max_dip < 0.2:
        assert f_sat > 0.05  # the weak coils saturate early on: both modes are exercised


def test_bdot_finite_difference_form_detumbles_a_3u():
    _, w_norm, t_det, _ = _detumble(1, 0.5, 2.5, cutoff_hz=0.1)
    print(f"finite-difference form: 10 -> 1 deg/s in {t_det:.0f} s = {t_det / PERIOD:.2f} "
          f"orbits; final {np.degrees(w_norm[-1]):.3f} deg/s")
    assert t_det < 1.0 * PERIOD
    # it settles near the field's own rotation rate (~2n = 0.13 deg/s), below 1 deg/s
    assert np.degrees(w_norm[-1200:]).max() < 0.6


# ------------------------------------------------------------------------------------------
# PD gains and closed loops
# ------------------------------------------------------------------------------------------


def test_quaternion_pd_gains_give_the_designed_poles_for_a_full_inertia():
    """Linearised loop theta' = omega, J omega' = -Kp theta/2 - Kd omega (q_v = theta/2):
    eigenvalues -zeta_i wn_i +- j wn_i sqrt(1 - zeta_i^2), products of inertia included."""
    j = np.array([[0.035, 0.001, -0.0005], [0.001, 0.036, 0.0008], [-0.0005, 0.0008, 0.008]])
    wn = np.array([0.1, 0.08, 0.2])
    zeta = np.array([0.7, 0.9, 0.5])
    kp, kd = C.quaternion_pd_gains(j, wn, zeta)
    a = np.block([[np.zeros((3, 3)), np.eye(3)],
                  [-np.linalg.solve(j, kp) / 2, -np.linalg.solve(j, kd)]])
    lam, vec = np.linalg.eig(a)
    ev = np.sort_complex(lam)
    eig_tol = 64 * EPS * np.linalg.norm(a, 2) * np.linalg.cond(vec)  # Bauer-Fike
    want = np.sort_complex(np.concatenate([-zeta * wn + 1j * wn * np.sqrt(1 - zeta**2),
                                           -zeta * wn - 1j * wn * np.sqrt(1 - zeta**2)]))
    assert np.allclose(ev, want, rtol=0, atol=eig_tol)
    kp_d, kd_d = C.quaternion_pd_gains(J3U, 0.1, 0.7)
    assert np.allclose(np.diag(kp_d), 2 * np.diag(J3U) * 0.01, rtol=8 * EPS, atol=0)
    assert np.allclose(np.diag(kd_d), 2 * 0.7 * 0.1 * np.diag(J3U), rtol=8 * EPS, atol=0)
    kpe, kde = C.euler_pd_gains(J3U, 0.1, 0.7)
    assert np.allclose(kpe, np.diag(J3U) * 0.01) and np.allclose(kde, 1.4 * 0.1 * np.diag(J3U))


def _second_order(t, wn, zeta):
    wd = wn * np.sqrt(1 - zeta**2)
    return np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))


def _settling(t, x, band=0.02):
    out = np.flatnonzero(np.abs(x) > band)
    return t[out[-1] + 1]


def test_quaternion_pd_small_angle_response_matches_the_design():
    wn, zeta, theta0, dt = 0.1, 0.7, 1.0 * DEG, 0.05
    q0 = prv_to_quat(np.array([theta0, 0.0, 0.0]))
    models = S.env_models(gravity="point_mass", magnetic="dipole", shadow="none",
                          atmosphere="none", disturbances="none")
    state, params, models, out = make_sim(q0, np.zeros(3), np.zeros(3), models)
    kp, kd = C.quaternion_pd_gains(J3U - JS * np.eye(3), wn, zeta)  # accelerated inertia
    n = int(120 / dt)
    _, _, qe = pd_run(state, params, models, out, dt, n, kp, kd)
    t = (np.arange(n) + 1) * dt
    x = 2 * np.arcsin(qe[:, 1]) / theta0  # roll error, normalised
    assert np.abs(qe[:, 2:]).max() < 1e-9  # the other axes stay put
    fit = least_squares(lambda p: _second_order(t, p[0], p[1]) - x, [0.09, 0.6]).x
    tf = np.linspace(0, 120, 240001)
    x_ref = _second_order(tf, wn, zeta)
    os_sim, os_ref = -x.min(), -x_ref.min()
    ts_sim, ts_ref = _settling(t, x), _settling(tf, x_ref)
    print(f"fit wn {fit[0]:.5f} rad/s zeta {fit[1]:.5f}; overshoot {os_sim:.5f} vs "
          f"{os_ref:.5f}; 2% settling {ts_sim:.2f} s vs {ts_ref:.2f} s")
    assert abs(fit[0] / wn - 1) < 0.01 and abs(fit[1] / zeta - 1) < 0.01
    assert abs(os_sim / os_ref - 1) < 0.05
    assert abs(ts_sim / ts_ref - 1) < 0.05


@pytest.mark.parametrize("angle_deg", [179.9, 180.0])
def test_quaternion_pd_large_slew_converges_the_short_way(angle_deg):
    axis = np.array([1.0, 2.0, -1.0]) / math.sqrt(6.0)
    q0 = prv_to_quat(angle_deg * DEG * axis)
    state, params, models, out = make_sim(q0, np.zeros(3), np.zeros(3))
    kp, kd = C.quaternion_pd_gains(J3U, 0.05, 0.9)
    dt = 0.5
    n = int(700 / dt)
    err, _, _ = pd_run(state, params, models, out, dt, n, kp, kd, ff=C.PD_FF_GYRO,
                       max_torque=2e-3)
    print(f"{angle_deg} deg slew: error after 300 s {np.degrees(err[int(300 / dt)]):.3f} deg, "
          f"final {np.degrees(err[-1]) * 3600:.2f} arcsec")
    assert np.degrees(err.max()) <= angle_deg + 0.05  # it never turns the long way round
    # steady offset 2 tau_d / Kp: disturbances ~1e-9 N m against Kp_z = 4e-5 N m
    assert np.degrees(err[-1]) < 0.02


def test_rate_limited_slew_holds_the_rate_and_equals_the_pd_below_it():
    kp, kd = C.quaternion_pd_gains(J3U, 0.05, 0.9)
    rng = np.random.default_rng(4)
    for _ in range(20):  # small errors: the limit is inactive, the law is the PD
        q = prv_to_quat(rng.normal(size=3) * 1e-3)
        w = rng.normal(size=3) * 1e-4
        a = C.quaternion_pd(q, w, [1.0, 0, 0, 0], kp, kd)
        b = C.quaternion_pd(q, w, [1.0, 0, 0, 0], kp, kd, max_rate_rad_s=1.0 * DEG)
        assert np.allclose(a, b, rtol=0, atol=16 * EPS * np.abs(a).max())
    axis = np.array([2.0, -1.0, 1.0]) / math.sqrt(6.0)
    state, params, models, out = make_sim(prv_to_quat(120 * DEG * axis), np.zeros(3),
                                          np.zeros(3))
    dt = 0.5
    err, _, _ = pd_run(state, params, models, out, dt, int(400 / dt), kp, kd, ff=C.PD_FF_GYRO,
                       max_rate=1.0 * DEG)
    rate = -np.diff(err) / dt
    t_half = np.argmax(err < 60 * DEG) * dt
    print(f"rate-limited 120 deg slew: peak {np.degrees(rate.max()):.4f} deg/s, 60 deg at "
          f"{t_half:.0f} s, final {np.degrees(err[-1]):.4f} deg")
    assert np.degrees(rate.max()) < 1.02  # deg/s: the eigenaxis rate stays at the limit
    # 60 deg at 1 deg/s plus the lag of the rate loop J w' = -Kd (w - w_c): 1 / (2 zeta wn)
    assert abs(t_half - (60.0 + 1 / (2 * 0.9 * 0.05))) < 2.0
    assert np.degrees(err[-1]) < 0.02


@njit(cache=True)
def _thruster_run(state, params, models, out, dt, n_steps, kp, kd, m_mat, deadband, err_hist):
    ok = np.ones(1, dtype=np.bool_)
    q_ri = np.array([1.0, 0.0, 0.0, 0.0])
    z3 = np.zeros(3)
    tau = np.empty(3)
    text = np.zeros((1, 3))
    sigma = np.empty(m_mat.shape[1])
    qe = np.empty(4)
    for k in range(n_steps):
        C.quaternion_pd_k(state.q_bi[0], state.omega_bi_b[0], q_ri, z3, z3, z3,
                          params.inertia_b[0], kp, kd, C.PD_FF_NONE, math.inf,
                          np.full(3, math.inf), 0, tau)
        if C.thruster_allocate_k(tau, m_mat, deadband, 300, sigma) < 0:
            return False
        for j in range(3):
            text[0, j] = 0.0
            for p in range(sigma.shape[0]):
                text[0, j] += m_mat[j, p] * sigma[p]
        S.sim_step(state, params, models, text, np.zeros((1, 0)), np.zeros((1, 3)),
                   np.zeros(1), dt, RK4, out, ok)
        quat_error_k(state.q_bi[0], q_ri, qe)
        err_hist[k] = 2.0 * math.atan2(math.sqrt(qe[1] ** 2 + qe[2] ** 2 + qe[3] ** 2), qe[0])
    return True


def test_euler_pd_matches_quaternion_pd_near_the_target_and_wraps_yaw():
    """Near roll = pitch = 0, Euler-angle errors are body-axis errors: the seed's law with
    kp = J wn^2 equals the quaternion PD with Kp = 2 J wn^2 to first order."""
    rng = np.random.default_rng(3)
    yaw_des = 0.5
    q_ref = prv_to_quat(np.array([0.0, 0.0, yaw_des]))
    kpe, kde = C.euler_pd_gains(J3U, 0.1, 0.7)
    kpq, kdq = C.quaternion_pd_gains(J3U, 0.1, 0.7)
    for _ in range(20):
        d = rng.normal(size=3) * 1e-4
        q = quat_mul(q_ref, prv_to_quat(d))  # body = small body-axis rotation off q_ref
        w = rng.normal(size=3) * 1e-3
        te = C.euler_pd(q, w, [0.0, 0.0, yaw_des], kpe, kde)
        tq = C.quaternion_pd(q, w, q_ref, kpq, kdq)
        # equal up to the second-order terms kp |d|^2
        assert np.abs(te - tq).max() < 2 * np.abs(kpq).max() * (d @ d)
    # yaw error across +-180 deg is taken the short way
    q = prv_to_quat(np.array([0.0, 0.0, math.radians(179.0)]))
    te = C.euler_pd(q, np.zeros(3), [0.0, 0.0, math.radians(-179.0)], 1.0, 0.0)
    assert te[2] == pytest.approx(math.radians(2.0), rel=1e-9)


def test_nadir_tracking_with_tracking_feedforward():
    """Nadir pointing from a 20 deg offset: the reference turns at the orbit rate."""
    state, params, models, out = make_sim([1.0, 0.0, 0.0, 0.0], np.zeros(3), np.zeros(3))
    q_ri, w_ri, _ = C.nadir_target(state.r_i[0], state.v_i[0])
    state.q_bi[0] = quat_mul(q_ri, prv_to_quat(np.radians([12.0, -10.0, 12.0])))
    state.omega_bi_b[0] = quat_rotate(quat_mul(quat_conj(q_ri), state.q_bi[0]), w_ri)
    S.sim_reset_env(state, params, models, out)
    kp, kd = C.quaternion_pd_gains(J3U, 0.1, 0.8)
    err, _, _ = pd_run(state, params, models, out, 0.5, 2400, kp, kd, kind=C.TARGET_NADIR,
                       ff=C.PD_FF_TRACKING)
    print(f"nadir: error after 200 s {np.degrees(err[400]):.4f} deg, over the last 600 s "
          f"<= {np.degrees(err[-1200:].max()) * 3600:.2f} arcsec")
    assert np.degrees(err[-1200:].max()) < 0.01


def test_momentum_dumping_unloads_the_wheels_while_the_pd_holds_attitude():
    h0 = np.array([4e-3, -3e-3, 2e-3])  # N m s on x, y, z wheels, body inertially still
    dt, n = 1.0, int(PERIOD)
    kp, kd = C.quaternion_pd_gains(J3U, 0.1, 0.8)
    res = {}
    for k_dump in (0.0, 2e-3):
        state, params, models, out = make_sim([1.0, 0.0, 0.0, 0.0], np.zeros(3), h0 / JS)
        res[k_dump] = pd_run(state, params, models, out, dt, n, kp, kd, ff=C.PD_FF_GYRO,
                             dump_gain=k_dump, max_dip=0.2)
    err_off, h_off, _ = res[0.0]
    err_on, h_on, _ = res[2e-3]
    h_init = np.linalg.norm(h0)
    print(f"|h_w|: {h_init * 1e3:.3f} mNms -> {h_on[-1] * 1e3:.3f} mNms after one orbit with "
          f"dumping ({h_off[-1] * 1e3:.3f} without); pointing error <= "
          f"{np.degrees(err_on.max()):.4f} deg")
    assert h_on[-1] < 0.2 * h_init
    assert abs(h_off[-1] - h_init) < 0.05 * h_init  # without dumping nothing removes it
    assert np.degrees(err_on.max()) < 0.05


# ------------------------------------------------------------------------------------------
# sun acquisition, magnetorquer projection, thrusters
# ------------------------------------------------------------------------------------------


def test_sun_acquisition_equals_quaternion_pd_on_the_eigenaxis_rotation():
    rng = np.random.default_rng(5)
    kp, kd = C.quaternion_pd_gains(J3U, 0.1, 0.7)
    a = np.array([0.0, 0.0, 1.0])
    for _ in range(50):
        s = rng.normal(size=3)
        s /= np.linalg.norm(s)
        w = rng.normal(size=3) * 0.01
        tau, theta = C.sun_acquisition_torque(s, w, kp, kd, a)
        sin_t = np.linalg.norm(np.cross(a, s))  # acos amplifies rounding by 1 / sin(theta)
        assert theta == pytest.approx(math.acos(np.clip(a @ s, -1, 1)), abs=16 * EPS / sin_t)
        # an error quaternion whose dcm maps a (the Sun in the desired frame) onto s
        e = np.cross(a, s) / np.linalg.norm(np.cross(a, s))
        q_br = prv_to_quat(-theta * e)
        assert np.allclose(quat_to_dcm(q_br) @ a, s, rtol=0, atol=64 * EPS / sin_t)
        assert np.allclose(tau, -kp @ q_br[1:] - kd @ w, rtol=0,
                           atol=64 * EPS / sin_t * (np.abs(kp).max() + np.abs(kd).max()))
    tau, theta = C.sun_acquisition_torque([0.0, 0.0, -1.0], np.zeros(3), kp, kd)
    assert theta == pytest.approx(math.pi) and np.linalg.norm(tau) > 0  # leaves the antipode
    tau, theta = C.sun_acquisition_torque([0.0, 0.0, 0.0], [0.01, 0, 0], kp, kd, sun_valid=False)
    assert np.isnan(theta) and np.allclose(tau, -kd @ [0.01, 0, 0])


def test_magnetic_projection_gives_the_normal_part_of_the_torque():
    rng = np.random.default_rng(7)
    tau = rng.normal(size=(100, 3)) * 1e-6
    b = rng.normal(size=(100, 3)) * 3e-5
    m = C.magnetic_dipole_for_torque(tau, b)
    bh = b / np.linalg.norm(b, axis=1)[:, None]
    normal = tau - np.einsum("ni,ni->n", tau, bh)[:, None] * bh
    tau_n = np.linalg.norm(tau, axis=1)
    assert np.all(np.abs(np.cross(m, b) - normal) <= 64 * EPS * tau_n[:, None])
    mb_scale = np.linalg.norm(m, axis=1) * np.linalg.norm(b, axis=1)
    assert np.all(np.abs(np.einsum("ni,ni->n", m, b)) <= 16 * EPS * mb_scale)  # m normal to B
    md = C.momentum_dump(b, tau * 1e3, 1e-3)  # tau_d = -k h
    assert np.allclose(md, C.magnetic_dipole_for_torque(-1e-3 * tau * 1e3, b), rtol=0,
                       atol=16 * EPS * np.abs(md).max())


def test_thruster_allocation_realises_reachable_torques():
    # 12 thrusters: a +- pair of couples about each axis (arm 0.05 m, 0.01 N)
    r, d = [], []
    for ax in range(3):
        e1, e2 = np.eye(3)[(ax + 1) % 3], np.eye(3)[(ax + 2) % 3]
        for s in (1.0, -1.0):
            r += [0.05 * e1, -0.05 * e1]
            d += [s * e2, -s * e2]
    r, d = np.array(r), np.array(d)
    thrust = np.full(12, 0.01)
    _, m_mat = allocation_system(np.zeros(3), r, d, thrust)
    rng = np.random.default_rng(2)
    tau = rng.uniform(-4e-4, 4e-4, size=(30, 3))  # within the 1e-3 N m per-axis capacity
    sigma = C.thruster_allocate(tau, r, d, thrust)
    assert np.all((sigma >= 0) & (sigma <= 1))
    # BVLS ends in a least-squares solve on its free set: EPS cond(M) of the torque
    assert np.allclose(sigma @ m_mat.T, tau, rtol=0,
                       atol=256 * EPS * np.linalg.cond(m_mat) * np.abs(tau).max())
    assert np.all(C.thruster_allocate([1e-6, 0, 0], r, d, thrust, deadband_nm=1e-5) == 0)
    big = C.thruster_allocate([5e-3, 0, 0], r, d, thrust)  # beyond capacity: best effort
    assert (big @ m_mat.T)[0] == pytest.approx(1e-3, rel=64 * EPS)
    # thruster PD: quaternion PD torque, bounded allocation of pure couples, 30 deg slew
    state, params, models, out = make_sim(prv_to_quat(np.radians([20.0, -15.0, 15.0])),
                                          np.zeros(3))
    kp, kd = C.quaternion_pd_gains(J3U, 0.1, 0.8)
    err = np.empty(600)
    assert _thruster_run(state, params, models, out, 0.5, 600, kp, kd, m_mat, 1e-7, err)
    # inside the deadband nothing fires: the error rests where Kp theta / 2 < deadband
    bound = 2 * 1e-7 / np.diag(kp).min()
    print(f"thruster PD: 30 deg -> {np.degrees(err[-1]) * 3600:.1f} arcsec in 300 s "
          f"(deadband bound {np.degrees(bound) * 3600:.0f} arcsec)")
    assert err[-1] < bound


# ------------------------------------------------------------------------------------------
# targets
# ------------------------------------------------------------------------------------------


def test_nadir_target_is_lvlh_and_its_rate_is_the_derivative():
    r0, v0 = orbit.elements_to_state(WGS84_A_M + 700e3, 0.05, 1.2, 0.3, 0.7, 0.4)
    ts = np.array([-0.5, 0.0, 0.5]) + 1000.0
    rr, vv = orbit.kepler_propagate(r0, v0, ts)
    q, w, a = C.nadir_target(rr, vv)
    for k in range(3):
        z = -rr[k] / np.linalg.norm(rr[k])
        h = np.cross(rr[k], vv[k])
        y = -h / np.linalg.norm(h)
        dcm = quat_to_dcm(q[k])
        assert np.allclose(dcm, np.stack([np.cross(y, z), y, z]), rtol=0, atol=64 * EPS)
        assert dcm[0] @ vv[k] > 0  # body +x along the velocity
    # omega_ri_r from the quaternion's derivative: [0, w] = 2 conj(q) (x) q_dot
    qd = (q[2] - q[0]) / 1.0
    w_fd = 2 * quat_mul(quat_conj(q[1]), qd)[1:]
    # central difference, h = 0.5 s: truncation ~ (|w| h)^2 / 24 ~ 1e-8 relative
    assert np.allclose(w[1], w_fd, rtol=0, atol=1e-7 * np.linalg.norm(w[1]))
    assert abs(w[1, 1]) > 0.9e-3 and w[1, 0] == 0.0 == w[1, 2]
    a_fd = (w[2] - w[0]) / 1.0
    assert np.allclose(a[1], a_fd, rtol=1e-6, atol=1e-16)
    assert abs(a[1, 1]) > 1e-8  # eccentric: the rate changes


def test_sun_target_puts_the_axis_on_the_sun():
    rng = np.random.default_rng(11)
    for axis_b, sec_b in (((0, 0, 1), (1, 0, 0)), ((1, 0, 0), (0, 1, 1)),
                          ((0.6, 0.0, 0.8), (0.0, 1.0, 0.0))):
        axis_b = np.asarray(axis_b, float) / np.linalg.norm(axis_b)
        sec_b = np.asarray(sec_b, float) / np.linalg.norm(sec_b)
        s = rng.normal(size=(50, 3)) * 1.5e11
        d = rng.normal(size=(50, 3))
        q = C.sun_target(s, d, axis_b, sec_b)
        s_hat = s / np.linalg.norm(s, axis=1)[:, None]
        assert np.abs(quat_rotate(q, s_hat) - axis_b).max() < 64 * EPS
        # the body secondary axis, in ECI, lies in the (s, d) plane on d's side
        c_i = quat_rotate(quat_conj(q), sec_b)
        n = np.cross(s_hat, d)
        assert np.abs(np.einsum("ni,ni->n", c_i, n / np.linalg.norm(n, axis=1)[:, None])
                      ).max() < 64 * EPS
        d_perp = d - np.einsum("ni,ni->n", d, s_hat)[:, None] * s_hat
        c_perp = c_i - np.einsum("ni,ni->n", c_i, s_hat)[:, None] * s_hat
        assert np.all(np.einsum("ni,ni->n", d_perp, c_perp) > 0)
    # degenerate secondary (parallel to the Sun): still exact on the primary
    q = C.sun_target([1.0, 2.0, 3.0], [2.0, 4.0, 6.0])
    assert np.allclose(quat_rotate(q, np.array([1.0, 2, 3]) / math.sqrt(14)), [0, 0, 1],
                       rtol=0, atol=64 * EPS)
    # the dispatcher: sun target with the orbit normal as the secondary, inertial copy
    r, v = orbit.elements_to_state(WGS84_A_M + ALT, 0.0, INC, 0.0, 0.0, 0.0)
    qs, ws, _ = C.pointing_target("sun", r_i=r, v_i=v, sun_rel_i=[1e11, 5e10, 2e10])
    assert np.allclose(qs, C.sun_target([1e11, 5e10, 2e10], np.cross(r, v))) and not ws.any()
    qf = prv_to_quat(np.array([0.1, 0.2, 0.3]))
    assert np.array_equal(C.pointing_target("inertial", q_fixed_ri=qf)[0], qf)


# ------------------------------------------------------------------------------------------
# mode manager
# ------------------------------------------------------------------------------------------


def test_mode_manager_scripted_scenario():
    dt = 1.0
    kw = dict(omega_detumbled_rad_s=0.5 * DEG, omega_tumbling_rad_s=2.0 * DEG,
              sun_acquired_rad=10 * DEG, dwell_s=60.0)
    script = (  # (seconds, |omega| deg/s, sun error deg, sun visible, attitude valid)
        [(100, 5.0, 90, True, False)]  # tumbling
        + [(30, 0.3, 90, True, False), (5, 0.7, 90, True, False)]  # dip, then above: reset
        + [(70, 0.3, 90, True, False)]  # detumbled for 60 s -> sun acquisition at 60
        + [(50, 0.3, 30, True, True)]  # not yet on the Sun
        + [(40, 0.3, 5, True, True), (20, 0.3, np.nan, False, True)]  # eclipse resets
        + [(80, 0.3, 5, True, True)]  # on the Sun for 60 s -> pointing
        + [(30, 0.3, 5, True, False), (20, 0.3, 5, True, True)]  # short estimate dropout
        + [(65, 1.5, 5, True, True)]  # between thresholds: hysteresis, stays pointing
        + [(70, 0.3, 90, True, False)]  # estimate lost for 60 s -> sun acquisition
        + [(10, 3.0, 90, True, False)]  # re-tumble: detumble at once
    )
    st = C.make_mode_state()
    modes, t = [], []
    time = 0.0
    for secs, w, se, vis, valid in script:
        for _ in range(int(secs / dt)):
            time += dt
            modes.append(int(C.mode_manager_step(st, dt, w * DEG, np.radians(se), vis, valid,
                                                 **kw)))
            t.append(time)
    modes, t = np.array(modes), np.array(t)
    switch = np.flatnonzero(np.diff(modes)) + 1
    seq = [(int(modes[i - 1]), int(modes[i]), t[i]) for i in switch]
    D, A, P = C.MODE_DETUMBLE, C.MODE_SUN_ACQUISITION, C.MODE_POINTING
    assert seq == [(D, A, 195.0), (A, P, 375.0), (P, A, 570.0), (A, D, 581.0)], seq
    assert st[3] == 4 and st[0] == D


@njit(cache=True)
def _fsw_run(state, params, models, out, dt, n_steps, bdot_gain, kp_sun, kd_sun, kp, kd,
             dump_gain, max_dip, max_rate, max_torque, dist_w3, null_w, mode_hist, err_hist):
    """The classical flight software: mode manager + B-dot (finite difference) + sun
    acquisition on the wheels + nadir PD, momentum dumping outside detumble."""
    ok = np.ones(1, dtype=np.bool_)
    nw = state.wheel_rate.shape[1]
    u = np.zeros((1, nw))
    text = np.zeros((1, 3))
    f = np.zeros((1, 3))
    md = np.zeros(1)
    mst = np.zeros(C.MODE_STATE_SIZE)
    bst = np.zeros(C.BDOT_STATE_SIZE)
    q_ri, w_ri, a_ri = np.empty(4), np.empty(3), np.empty(3)
    tau_b, hw, m, qe, e = np.empty(3), np.empty(3), np.empty(3), np.empty(4), np.empty(3)
    panel = np.array([0.0, 0.0, 1.0])
    zero3 = np.zeros(3)
    inv_lim = np.ones(nw)
    axes = params.wheel_axis_b[0]
    js = params.wheel_inertia[0]
    mode_prev = -1
    for k in range(n_steps):
        w = state.omega_bi_b[0]
        wn = math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2)
        vis = out.nu[0] > 0.5
        th = C.sun_error_angle_k(out.sun_hat_b[0], panel, e) if vis else math.nan
        mode = C.mode_manager_k(mst, dt, wn, th, vis, True, 0.5 * DEG, 2.0 * DEG, 10.0 * DEG,
                                60.0)
        if mode == C.MODE_DETUMBLE and mode_prev != C.MODE_DETUMBLE:
            bst[6] = 0.0  # fresh finite difference on (re-)entry
        mode_prev = mode
        for i in range(nw):
            u[0, i] = 0.0
        if mode == C.MODE_DETUMBLE:
            C.bdot_fd_k(out.mag_b[0], dt, 0.1, bdot_gain, C.BDOT_GAIN_NORMALIZED, max_dip, 0,
                        bst, m)
            cross_k(m, out.mag_b[0], text[0])
        else:
            for j in range(3):
                hw[j] = 0.0
                for i in range(nw):
                    hw[j] += js[i] * state.wheel_rate[0, i] * axes[i, j]
            if mode == C.MODE_SUN_ACQUISITION:
                C.sun_acquisition_torque_k(out.sun_hat_b[0], vis, w, panel, kp_sun, kd_sun,
                                           max_rate, max_torque, 0, tau_b)
            else:
                C.nadir_target_k(state.r_i[0], state.v_i[0], q_ri, w_ri, a_ri)
                C.quaternion_pd_k(state.q_bi[0], w, q_ri, w_ri, a_ri, hw, params.inertia_b[0],
                                  kp, kd, C.PD_FF_TRACKING, max_rate, max_torque, 0, tau_b)
            C.momentum_dump_k(out.mag_b[0], hw, zero3, dump_gain, max_dip, 0, m)
            cross_k(m, out.mag_b[0], text[0])
            for j in range(3):
                tau_b[j] -= text[0, j]
            wheel_torque_from_body_torque_k(tau_b, dist_w3, null_w, inv_lim, 0, u[0])
        S.sim_step(state, params, models, text, u, f, md, dt, RK4, out, ok)
        if not ok[0]:
            return False
        mode_hist[k] = mode
        C.nadir_target_k(state.r_i[0], state.v_i[0], q_ri, w_ri, a_ri)
        quat_error_k(state.q_bi[0], q_ri, qe)
        err_hist[k] = 2.0 * math.atan2(math.sqrt(qe[1] ** 2 + qe[2] ** 2 + qe[3] ** 2), qe[0])
    return True


def test_flight_software_detumbles_acquires_the_sun_and_points_nadir():
    w0 = 10 * DEG * np.array([0.6, -0.5, 0.62]) / np.linalg.norm([0.6, -0.5, 0.62])
    q0 = np.array([0.8, 0.2, -0.4, 0.4]) / np.linalg.norm([0.8, 0.2, -0.4, 0.4])
    state, params, models, out = make_sim(q0, w0, np.zeros(3))
    dt = 0.5
    n = int(3 * PERIOD / dt)
    kp_s, kd_s = C.quaternion_pd_gains(J3U, 0.05, 0.9)
    kp, kd = C.quaternion_pd_gains(J3U, 0.1, 0.8)
    dist, null = wheel_distribution(params.wheel_axis_b[0])
    modes, err = np.empty(n, dtype=np.int64), np.empty(n)
    assert _fsw_run(state, params, models, out, dt, n,
                    float(C.bdot_gain_optimal(N_ORBIT, INC, 0.008)), kp_s, kd_s, kp, kd, 2e-3,
                    np.full(3, 0.2), 1.0 * DEG, np.full(3, 2e-3), dist, null, modes, err)
    t = (np.arange(n) + 1) * dt
    switch = np.flatnonzero(np.diff(modes)) + 1
    seq = [int(modes[0])] + [int(modes[i]) for i in switch]
    t_sun, t_point = t[switch[0]], t[switch[1]]
    h_end = np.linalg.norm(params.wheel_inertia[0] * state.wheel_rate[0])
    print(f"FSW: sun acquisition at {t_sun:.0f} s ({t_sun / PERIOD:.2f} orbits), pointing at "
          f"{t_point:.0f} s ({t_point / PERIOD:.2f}); nadir error over the last orbit <= "
          f"{np.degrees(err[-int(PERIOD / dt):].max()):.4f} deg; |h_w| = {h_end * 1e3:.3f} mNms")
    assert seq == [C.MODE_DETUMBLE, C.MODE_SUN_ACQUISITION, C.MODE_POINTING], seq
    assert t_point < 2 * PERIOD
    assert np.degrees(err[-int(PERIOD / dt):].max()) < 0.05


def test_mode_manager_validates():
    st = C.make_mode_state(2)
    with pytest.raises(ValueError, match="hysteresis"):
        C.mode_manager_step(st, 1.0, [0.0, 0.0], omega_detumbled_rad_s=0.1,
                            omega_tumbling_rad_s=0.05)
    with pytest.raises(ValueError, match="state must be"):
        C.mode_manager_step(st, 1.0, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="nan"):
        C.mode_manager_step(st, 1.0, [0.0, 0.0], sun_error_rad=np.nan)


def test_public_functions_validate_inputs():
    with pytest.raises(ValueError, match="unknown gain_mode"):
        C.bdot_rate([0, 0, 0.1], [1e-5, 0, 0], 1.0, gain_mode="fast")
    with pytest.raises(ValueError, match="max_dipole_am2"):
        C.bdot_rate([0, 0, 0.1], [1e-5, 0, 0], 1.0, max_dipole_am2=0.0)
    with pytest.raises(ValueError, match="omega_bi_b must have shape"):
        C.bdot_rate([0, 0.1], [1e-5, 0, 0], 1.0)
    with pytest.raises(ValueError, match="finite"):
        C.bdot_rate([0, np.nan, 0.1], [1e-5, 0, 0], 1.0)
    with pytest.raises(ValueError, match="gain"):
        C.momentum_dump([1e-5, 0, 0], [0, 0, 1e-3], -1.0)
    with pytest.raises(ValueError, match="unit quaternions"):
        C.quaternion_pd([1, 0, 0, 0.1], np.zeros(3), [1, 0, 0, 0], 1.0, 1.0)
    with pytest.raises(ValueError, match="feedforward needs inertia_b"):
        C.quaternion_pd([1, 0, 0, 0], np.zeros(3), [1, 0, 0, 0], 1.0, 1.0,
                        feedforward="gyroscopic")
    with pytest.raises(ValueError, match="positive definite"):
        C.quaternion_pd_gains(np.diag([1.0, -1.0, 1.0]), 0.1, 0.7)
    with pytest.raises(ValueError, match="state must be"):
        C.bdot_fd(np.zeros((2, 3)), C.make_bdot_state(), 1.0, 1.0)
    with pytest.raises(ValueError, match="dt_s"):
        C.bdot_fd(np.zeros(3), C.make_bdot_state(), 0.0, 1.0)
    with pytest.raises(ValueError, match="unknown target"):
        C.pointing_target("moon")
    # broadcasting over leading axes: per-lane gains
    m = C.bdot_rate(np.zeros((4, 2, 3)) + [0, 0, 0.1], [1e-5, 0, 0], np.arange(1.0, 3.0))
    assert m.shape == (4, 2, 3) and m[0, 1, 1] == pytest.approx(2 * m[0, 0, 1])
    assert quat_angle(C.pointing_target([0, 1, 2])[0]).shape == (3,)
