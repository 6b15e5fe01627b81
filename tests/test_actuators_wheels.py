"""Reaction wheels: speed limit in closed loop with the dynamics, envelope, friction, power,
pyramid geometry and torque distribution."""

import math

import numpy as np
import pytest
from numba import njit
from scipy.optimize import linprog

from cubesat_env import dynamics as D
from cubesat_env.actuators import wheels as WH

# 3U-class body with products of inertia (as tests/test_dynamics.py) and a CubeSat wheel:
# 15 mN m s at 680 rad/s (6500 rpm), 2 mN m.
J_B = np.array([[0.052, 0.0021, -0.0013],
                [0.0021, 0.061, 0.0032],
                [-0.0013, 0.0032, 0.043]])
JS, TMAX, WMAX = 2.2e-5, 2e-3, 680.0
EPS = np.finfo(float).eps


def _closed_loop(cfg, params, cmd_fn, n_steps, dt, omega0, torque_b, n=1):
    """Wheel kernel then dynamics.attitude_step, repeatedly; returns the history."""
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    w = np.tile(np.asarray(omega0, float), (n, 1))
    nw = cfg.n_wheels
    wr = np.zeros((n, nw))
    ok = np.ones(n, dtype=np.bool_)
    axes, js = cfg.wheel_axis_b(n), cfg.wheel_inertia(n)
    jb, jdot = np.tile(J_B, (n, 1, 1)), np.zeros((n, 3, 3))
    tq = np.tile(np.asarray(torque_b, float), (n, 1))
    rates, body, s_sat = np.empty((n_steps, n, nw)), np.empty((n_steps, n)), []
    for k in range(n_steps):
        out = WH.reaction_wheel_step(params, cmd_fn(k), wr, dt)
        D.attitude_step(q, w, wr, jb, jdot, axes, js, tq, out.u_net_nm, dt, D.RK4, ok)
        assert ok.all()
        rates[k] = wr
        body[k] = np.linalg.norm(w, axis=1)
        s_sat.append(out.speed_saturated.any())
    return rates, body, np.array(s_sat)


@pytest.mark.parametrize("axes_name", ["orthogonal", "pyramid"])
def test_wheels_never_exceed_speed_limit_at_max_torque(axes_name):
    """Max torque, full-torque envelope up to w_max (worst case for the guard), dt = 0.5 s,
    tumbling body with an external torque: |w| <= w_max at every step."""
    axes = WH.orthogonal_axes() if axes_name == "orthogonal" else WH.pyramid_axes()
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX,
                                 axes_b=axes, coulomb_nm=1e-5, viscous_nms=1e-8,
                                 omega_eps_rad_s=0.05)
    body_rate_bound = 1.5
    params = cfg.params(2, inertia_b=J_B, max_external_torque_nm=1e-5,
                        max_body_rate_rad_s=body_rate_bound)
    nw = cfg.n_wheels
    signs = np.array([np.ones(nw), np.where(np.arange(nw) % 2 == 0, 1.0, -1.0)])

    def cmd(k):  # saturate one way for 1000 steps, then the other
        return (1.0 if (k // 1000) % 2 == 0 else -1.0) * 10.0 * TMAX * signs

    rates, body, s_sat = _closed_loop(cfg, params, cmd, 3000, 0.5, [0.1, -0.05, 0.08],
                                      [2e-6, -3e-6, 1e-6], n=2)
    assert body.max() <= body_rate_bound  # the guard's declared bound held (measured 0.93 rad/s)
    assert np.abs(rates).max() <= WMAX  # measured 677.97 (pyramid), 678.31 (orthogonal)
    assert np.abs(rates).max() > WMAX - 0.5 * params.guard_band_rad_s2.max() - 1.0
    assert s_sat.any()


def test_uncoupled_guard_is_not_enough():
    """Why the coupled gain and band exist: with g = 1/Js, beta = 0 the same run overshoots."""
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX,
                                 axes_b=WH.pyramid_axes())
    params = cfg.params(1)
    rates, _, _ = _closed_loop(cfg, params, lambda k: np.full((1, 4), 10 * TMAX), 400, 0.5,
                               [0.1, -0.05, 0.08], [0.0, 0.0, 0.0])
    assert np.abs(rates).max() > WMAX  # by ~Js / J of the last increment (measured 0.055 rad/s)


def test_envelope_reached_without_guard_with_knee():
    """With a knee the envelope alone stops the spin-up below w_max (friction balance)."""
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX,
                                 knee_speed_rad_s=400.0, coulomb_nm=2e-5, viscous_nms=1e-7)
    params = cfg.params(1, inertia_b=J_B)
    rates, _, s_sat = _closed_loop(cfg, params, lambda k: np.full((1, 3), TMAX), 3000, 0.1,
                                   [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    # equilibrium: TMAX (WMAX - w) / (WMAX - 400) = c + b w
    w_eq = (TMAX * WMAX / 280.0 - 2e-5) / (TMAX / 280.0 + 1e-7)
    np.testing.assert_allclose(rates[-1, 0], w_eq, rtol=1e-6)
    assert not s_sat.any()


def _expected_motor_torque(u, w, tmax, wmax, knee):
    """Independent statement of the envelope (module docstring of wheels.py)."""
    if u * w > 0.0:
        lim = tmax * min(1.0, max(0.0, (wmax - abs(w)) / (wmax - knee)))
    else:
        lim = tmax
    return float(np.clip(u, -lim, lim))


def test_available_torque_follows_envelope():
    knee = 300.0
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX,
                                 knee_speed_rad_s=knee, axes_b=[[0, 0, 1]])
    params = cfg.params(1)
    speeds = np.linspace(-WMAX, WMAX, 341)
    for w in speeds:
        for u in (10 * TMAX, -10 * TMAX, 0.3 * TMAX, -0.3 * TMAX):
            out = WH.reaction_wheel_step(params, [[u]], [[w]], 1e-6)
            exp = _expected_motor_torque(u, w, TMAX, WMAX, knee)
            assert out.u_motor_nm[0, 0] == pytest.approx(exp, rel=8 * EPS, abs=8 * EPS * TMAX)
            assert out.u_net_nm[0, 0] == out.u_motor_nm[0, 0]  # no friction configured
            assert out.torque_saturated[0, 0] == (abs(u) > abs(exp))
    # spot values: half-way between knee and limit, accelerating -> half torque
    out = WH.reaction_wheel_step(params, [[1.0]], [[490.0]], 1e-6)
    assert out.u_motor_nm[0, 0] == pytest.approx(0.5 * TMAX, rel=64 * EPS)
    out = WH.reaction_wheel_step(params, [[-1.0]], [[490.0]], 1e-6)
    assert out.u_motor_nm[0, 0] == -TMAX
    # above the limit (pushed there by the body): the guard brakes back to the limit in one
    # step, with at most the full torque
    out = WH.reaction_wheel_step(params, [[1.0]], [[WMAX + 5.0]], 0.1)
    # (WMAX - w) cancels: rounding of EPS |w| on a 5 rad/s difference
    assert out.u_motor_nm[0, 0] == pytest.approx(-5.0 * JS / 0.1, rel=8 * EPS * WMAX / 5.0)
    assert out.speed_saturated[0, 0] and out.torque_saturated[0, 0]
    out = WH.reaction_wheel_step(params, [[1.0]], [[WMAX + 50.0]], 0.1)
    assert out.u_motor_nm[0, 0] == -TMAX and out.speed_saturated[0, 0]
    # the kernel function itself
    assert WH.wheel_available_torque_k(-490.0, TMAX, WMAX, knee) == pytest.approx(0.5 * TMAX)


def _single_wheel_free_decay(cfg, w0, dt, n_steps):
    params = cfg.params(1, inertia_b=np.diag([0.05, 0.06, 0.04]))
    q, w = np.array([[1.0, 0, 0, 0]]), np.zeros((1, 3))
    wr = np.array([[w0]])
    ok = np.ones(1, dtype=np.bool_)
    hist = []
    for _ in range(n_steps):
        out = WH.reaction_wheel_step(params, [[0.0]], wr, dt)
        D.attitude_step(q, w, wr, np.diag([0.05, 0.06, 0.04])[None], np.zeros((1, 3, 3)),
                        cfg.wheel_axis_b(1), cfg.wheel_inertia(1), np.zeros((1, 3)),
                        out.u_net_nm, dt, D.RK4, ok)
        hist.append(wr[0, 0])
    return np.array(hist), params.accel_gain_rad_s2_nm[0, 0]


def test_viscous_friction_exponential_decay():
    """Free wheel on z, body at rest: w' = -g b w, g = 1/Js + 1/(Jz - Js) (body reacts)."""
    b, dt, n = 1e-8, 1.0, 4000
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX,
                                 viscous_nms=b, axes_b=[[0, 0, 1]])
    hist, g = _single_wheel_free_decay(cfg, 500.0, dt, n)
    # from the body + wheel inertia: conditioning up to J_body / J_s
    assert g == pytest.approx(1.0 / JS + 1.0 / (0.04 - JS), rel=16 * EPS * 0.04 / JS)
    k = np.arange(1, n + 1)
    # the step holds the start-of-step friction (zero-order hold): exact discrete solution
    np.testing.assert_allclose(hist, 500.0 * (1.0 - g * b * dt) ** k, rtol=8 * n * EPS)  # N EPS
    # continuous solution within the hold's error n (g b dt)^2 / 2 = 5.0e-4 at the end
    rel = np.abs(hist / (500.0 * np.exp(-g * b * dt * k)) - 1.0)
    assert np.all(rel <= k * (g * b * dt) ** 2 / 2 * 1.01)


def test_coulomb_friction_linear_decay_then_rest():
    c, eps, dt = 5e-6, 0.01, 1.0
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX,
                                 coulomb_nm=c, omega_eps_rad_s=eps, axes_b=[[0, 0, 1]])
    hist, g = _single_wheel_free_decay(cfg, 100.0, dt, 600)
    t = dt * np.arange(1, 601)
    t_stop = 100.0 / (g * c)  # 399.8 s
    lin = t < t_stop - 2.0
    # tanh(w / eps) = 1 to 2e-26 for w > 0.3 rad/s: the decay is linear to rounding
    np.testing.assert_allclose(hist[lin], 100.0 - g * c * t[lin], rtol=1e-10, atol=1e-10)
    # friction stops the wheel and never reverses it
    assert np.all(hist >= 0.0)
    assert np.all(hist[t > t_stop + 1.0] == 0.0)


def test_power_formula_and_non_negative():
    rng = np.random.default_rng(4)
    nw, n = 4, 200
    eta = rng.uniform(0.3, 1.0, nw)
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX,
                                 axes_b=WH.pyramid_axes(), efficiency=eta,
                                 winding_loss_w_nm2=20.0, idle_power_w=0.05, coulomb_nm=1e-5)
    params = cfg.params(n, inertia_b=J_B)
    u = rng.normal(0.0, 2 * TMAX, (n, nw))
    w = rng.uniform(-WMAX, WMAX, (n, nw))
    out = WH.reaction_wheel_step(params, u, w, 0.1)
    um = out.u_motor_nm
    expected = (np.abs(um * w) / eta + 20.0 * um**2 + 0.05).sum(axis=1)
    np.testing.assert_allclose(out.power_w, expected, rtol=32 * EPS)  # 12 positive terms
    assert np.all(out.power_w >= 4 * 0.05)
    assert np.all(np.abs(um) <= TMAX)


def test_guard_gain_matches_dynamics_derivative():
    """g_i and the cross terms a_i^T M^-1 a_j are the dynamics' dOmega_dot/du (at omega = 0)."""
    axes = WH.pyramid_axes()
    js = np.array([2.2e-5, 1.9e-5, 2.5e-5, 2.0e-5])
    x = np.concatenate([[1.0, 0.0, 0.0, 0.0], np.zeros(3), [100.0, -50.0, 20.0, 0.0]])
    base = D.attitude_derivative(x, J_B, axes, js, wheel_torque=np.zeros(4))
    jac = np.empty((4, 4))
    for j in range(4):
        u = np.zeros(4)
        u[j] = 1e-3
        jac[:, j] = (D.attitude_derivative(x, J_B, axes, js, wheel_torque=u)[7:] - base[7:]) / 1e-3
    gain, band = WH.wheel_guard_parameters(J_B, axes, js, np.full(4, TMAX), np.full(4, WMAX),
                                           0.0, 0.0)
    np.testing.assert_allclose(gain, np.diag(jac), rtol=1e-9)
    off = np.abs(jac) - np.diag(np.diag(np.abs(jac)))
    np.testing.assert_allclose(band, off @ np.full(4, TMAX), rtol=1e-6)


def test_pyramid_geometry():
    for beta in (WH.PYRAMID_BETA_ISOTROPIC_RAD, WH.PYRAMID_BETA_EQUAL_AXIS_RAD, 0.3):
        axes = WH.pyramid_axes(beta)
        np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, rtol=4 * EPS)
        a_mat = axes.T
        assert np.linalg.matrix_rank(a_mat) == 3
        _, null = WH.wheel_distribution(axes)
        assert 4 - np.linalg.matrix_rank(a_mat) == 1
        np.testing.assert_allclose(null, np.array([1, -1, 1, -1]) / 2.0, atol=8 * EPS)
        np.testing.assert_allclose(a_mat @ null, 0.0, atol=64 * EPS)
        np.testing.assert_allclose(np.degrees(np.arccos(axes[:, 2])), np.degrees(beta))
    a_iso = WH.pyramid_axes(WH.PYRAMID_BETA_ISOTROPIC_RAD).T
    np.testing.assert_allclose(a_iso @ a_iso.T, 4.0 / 3.0 * np.eye(3), atol=64 * EPS * 4.0 / 3.0)
    assert np.degrees(WH.PYRAMID_BETA_ISOTROPIC_RAD) == pytest.approx(54.7356, abs=1e-4)
    assert 90 - np.degrees(WH.PYRAMID_BETA_EQUAL_AXIS_RAD) == pytest.approx(26.5651, abs=1e-4)
    # equal-axis pyramid: the maximum torque about x, y and z is the same (LP, independent)
    a_eq = WH.pyramid_axes(WH.PYRAMID_BETA_EQUAL_AXIS_RAD).T
    caps = [_max_torque_along(a_eq, e) for e in np.eye(3)]
    np.testing.assert_allclose(caps, 2 * np.sin(WH.PYRAMID_BETA_EQUAL_AXIS_RAD) * TMAX,
                               rtol=1e-9)
    axes4 = WH.nasa_standard_axes()
    np.testing.assert_allclose(np.linalg.norm(axes4, axis=1), 1.0, rtol=4 * EPS)
    np.testing.assert_allclose(np.degrees(np.arccos(axes4[3] @ np.eye(3))), 54.7356, atol=1e-4)


def _max_torque_along(a_mat, e):
    """max s with -A u = s e, |u_i| <= TMAX (scipy linprog)."""
    nw = a_mat.shape[1]
    c = np.zeros(nw + 1)
    c[-1] = -1.0
    a_eq = np.hstack([-a_mat, -e[:, None]])
    res = linprog(c, A_eq=a_eq, b_eq=np.zeros(3), bounds=[(-TMAX, TMAX)] * nw + [(0, None)])
    assert res.status == 0
    return res.x[-1]


def _min_max_lp(a_mat, tau):
    """min t with -A u = tau, |u_i| <= t (scipy linprog), the reference for min_max."""
    nw = a_mat.shape[1]
    c = np.zeros(nw + 1)
    c[-1] = 1.0
    a_ub = np.vstack([np.hstack([np.eye(nw), -np.ones((nw, 1))]),
                      np.hstack([-np.eye(nw), -np.ones((nw, 1))])])
    res = linprog(c, A_ub=a_ub, b_ub=np.zeros(2 * nw), A_eq=np.hstack([-a_mat, np.zeros((3, 1))]),
                  b_eq=tau, bounds=[(None, None)] * nw + [(0, None)], method="highs")
    assert res.status == 0
    return res.x[-1]


def test_any_torque_within_envelope_is_producible():
    """Torques inside the pyramid's envelope (-A u, |u_i| <= TMAX, vertices included) are
    produced exactly by the min_max distribution within the limits, and by the kernel."""
    rng = np.random.default_rng(8)
    axes = WH.pyramid_axes()
    a_mat = axes.T
    u_in = np.vstack([rng.uniform(-TMAX, TMAX, (400, 4)),
                      TMAX * rng.choice([-1.0, 1.0], (100, 4))])  # interior and vertices
    tau = -u_in @ a_mat.T
    u_mm = WH.wheel_torque_from_body_torque(tau, axes, "min_max", TMAX)
    u_mn = WH.wheel_torque_from_body_torque(tau, axes, "min_norm")
    # distributions are solves with A: rounding EPS cond(A) of the torque scale
    cond = np.linalg.cond(a_mat)
    tau_tol = 64 * EPS * cond * np.abs(tau).max()
    u_margin = 1 + 64 * EPS * cond
    np.testing.assert_allclose(-u_mm @ a_mat.T, tau, rtol=0, atol=tau_tol)
    np.testing.assert_allclose(-u_mn @ a_mat.T, tau, rtol=0, atol=tau_tol)
    assert np.abs(u_mm).max() <= TMAX * u_margin
    # optimal: equal to the LP's least max |u| (checked on a subset); min_norm: least 2-norm
    for i in range(0, 500, 10):
        assert np.abs(u_mm[i]).max() == pytest.approx(_min_max_lp(a_mat, tau[i]), rel=1e-9)
    np.testing.assert_allclose(u_mn, tau @ np.linalg.pinv(-a_mat).T, rtol=0,
                               atol=64 * EPS * cond * np.abs(u_mn).max())
    assert np.all(np.linalg.norm(u_mn, axis=1) <= np.linalg.norm(u_mm, axis=1) * u_margin)
    # the min-norm answer alone leaves the envelope near its vertices: min_max is needed
    assert np.abs(u_mn).max() > TMAX
    # through the wheel kernel at rest: body torque -A u_net equals the request
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX * u_margin,
                                 max_speed_rad_s=WMAX, axes_b=axes)
    out = WH.reaction_wheel_step(cfg.params(500, inertia_b=J_B), u_mm, np.zeros((500, 4)), 0.1)
    assert not out.torque_saturated.any()
    np.testing.assert_allclose(-out.u_net_nm @ a_mat.T, tau, rtol=0, atol=tau_tol)


def test_three_wheels_distribution_is_the_inverse():
    axes = np.array([[1.0, 0.2, -0.1], [-0.15, 1.0, 0.25], [0.3, -0.1, 1.0]])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    tau = np.array([1e-4, -2e-4, 3e-4])
    for method in ("min_norm", "min_max"):
        u = WH.wheel_torque_from_body_torque(tau, axes, method)
        np.testing.assert_allclose(u, np.linalg.solve(-axes.T, tau), rtol=0,
                                   atol=64 * EPS * np.linalg.cond(axes) * np.abs(u).max())


def test_kernels_callable_from_njit():
    @njit
    def user(u, w, params, dt):
        nw = u.shape[0]
        un, um = np.empty(nw), np.empty(nw)
        ts, ss = np.empty(nw, dtype=np.bool_), np.empty(nw, dtype=np.bool_)
        p = WH.reaction_wheel_k(u, w, params[0], params[1], params[2], params[3], params[4],
                                params[5], params[6], params[7], params[8], params[9],
                                params[10], dt, un, um, ts, ss)
        return p, un

    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX,
                                 efficiency=0.5)
    prm = tuple(f[0] for f in cfg.params(1, inertia_b=J_B))
    p, un = user(np.full(3, 1e-3), np.full(3, 100.0), prm, 0.1)
    assert p == pytest.approx(3 * 1e-3 * 100.0 / 0.5) and np.all(un == 1e-3)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(inertia_kgm2=0.0), r"inertia_kgm2\[0\] = 0.0 outside the allowed range \(0, inf\)"),
        (dict(max_torque_nm=[1e-3, -1e-3, 1e-3]), r"max_torque_nm\[1\] = -0.001 outside"),
        (dict(knee_speed_rad_s=700.0), r"knee_speed_rad_s\[0\] = 700.0 outside the allowed "
                                       r"range \[0, max_speed_rad_s\[0\] = 680.0\]"),
        (dict(efficiency=0.0), r"efficiency\[0\] = 0.0 outside the allowed range \(0, 1\]"),
        (dict(efficiency=1.2), r"efficiency\[0\] = 1.2 outside"),
        (dict(coulomb_nm=-1e-6), r"coulomb_nm\[0\] = -1e-06 outside .*\[0, inf\)"),
        (dict(axes_b=[[1, 0, 0], [0, 2, 0], [0, 0, 1]]), r"axes_b\[1\].*not a unit vector"),
        (dict(idle_power_w=[0.1, 0.1]), r"idle_power_w must be a scalar or have shape \(3,\)"),
    ],
)
def test_config_rejects(kwargs, match):
    args = dict(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        WH.ReactionWheelConfig(**args)


def test_functions_reject():
    with pytest.raises(ValueError, match=r"beta_rad = 2.0 outside"):
        WH.pyramid_axes(2.0)
    with pytest.raises(ValueError, match="span only 2 dimensions"):
        WH.wheel_distribution([[1, 0, 0], [0, 1, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="null space of dimension 2"):
        WH.wheel_distribution(np.vstack([np.eye(3), np.eye(3)[:2]]))
    with pytest.raises(ValueError, match="unknown method 'lsq'"):
        WH.wheel_torque_from_body_torque([0, 0, 1e-3], np.eye(3), "lsq")
    cfg = WH.ReactionWheelConfig(inertia_kgm2=JS, max_torque_nm=TMAX, max_speed_rad_s=WMAX)
    with pytest.raises(ValueError, match="positive definite"):
        cfg.params(1, inertia_b=np.eye(3) * 1e-5)
    with pytest.raises(ValueError, match="dt_max_s = 1000.0 too long"):
        cfg.params(1, inertia_b=J_B, dt_max_s=1000.0)
    p = cfg.params(1, inertia_b=J_B)
    with pytest.raises(ValueError, match=r"dt_s = 0.0 outside the allowed range \(0, inf\)"):
        WH.reaction_wheel_step(p, np.zeros((1, 3)), np.zeros((1, 3)), 0.0)
    with pytest.raises(ValueError, match=r"wheel_rate must have shape \(1, 3\)"):
        WH.reaction_wheel_step(p, np.zeros((1, 3)), np.zeros((1, 4)), 0.1)


def test_friction_saturation_fast_path_equals_tanh():
    """The friction's tanh is skipped where it rounds to +-1: same value as math.tanh, bit for
    bit, on both sides of the switch (|w / w_eps| = 20) and across it."""
    from cubesat_env.actuators.wheels import wheel_friction_torque_k
    eps = 0.1
    for x in np.concatenate([np.linspace(-60, 60, 20001), [19.999999, 20.0, 20.000001]]):
        w = x * eps
        expected = -(1e-6 * math.tanh(w / eps) + 1e-9 * w)
        assert wheel_friction_torque_k(w, 1e-6, 1e-9, eps) == expected
