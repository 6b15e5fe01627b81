"""The coupled attitude step keeps RK4's fourth order with every torque on (issue 15).

Every attitude-dependent torque (gravity gradient, drag, SRP, residual dipole, coils) is
evaluated in each RK4 stage from that stage's attitude (``cubesat_env.coupled``). Held in body
axes over a step, the torque lags the attitude of a tumbling body and the error becomes first
order in dt (the code before this change: error ratio ~2 per halving). Here the error against
a fine-dt reference drops ~16x per halving, in ``simulator.sim_step`` and in every task step.

The rounding floor: each step rounds the state by about eps, so after N steps of the reference
the accumulated rounding is ~eps N (a random walk gives eps sqrt(N)); only halvings whose
errors lie 10x above that floor enter the ratio (there truncation dominates).
"""

import numpy as np
import pytest

from cubesat_env import dynamics as D
from cubesat_env import simulator as S
from cubesat_env.constants import MU_EARTH_M3_S2, OMEGA_EARTH_RAD_S, WGS84_A_M
from cubesat_env.coupled import H_SCAL, H_V, HELD_ROWS, coupled_step_k, held_dipole_k, held_fill_k
from cubesat_env.disturbances import DIST_AERO, box_facets, disturbance_torque_force
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.spec import resolve
from cubesat_env.orbit import elements_to_state
from cubesat_env.rotations import quat_rotate

EPS = np.finfo(float).eps
INERTIA = np.array([[0.0410, 0.0004, -0.0002], [0.0004, 0.0415, 0.0003],
                    [-0.0002, 0.0003, 0.0072]])  # 3U with products of inertia
Q0 = np.array([0.8, 0.3, -0.4, 0.33]) / np.linalg.norm([0.8, 0.3, -0.4, 0.33])
W0 = np.radians([3.0, -2.0, 5.0])  # tumbling, ~6 deg/s


def _angle(qa, qb):
    """Rotation angle [rad] between two unit quaternions (accurate for small angles)."""
    v = qa[0] * qb[1:] - qb[0] * qa[1:] + np.cross(qa[1:], qb[1:])
    return 2.0 * np.arctan2(np.linalg.norm(v), abs(np.dot(qa, qb)))


def _floor(n_steps):
    return EPS * n_steps


def _check_fourth_order(errors, n_ref):
    """Ratios of successive errors (dt halved each time) where truncation dominates."""
    floor = 10.0 * _floor(n_ref)
    ratios = [a / b for a, b in zip(errors, errors[1:]) if b > floor]
    assert len(ratios) >= 2, (errors, floor)
    assert min(ratios) > 12.0, (ratios, errors)
    assert max(ratios) < 20.0, (ratios, errors)
    return ratios


# ------------------------------------------------------------------------------------------
# the stage torque is the disturbance model
# ------------------------------------------------------------------------------------------


def test_stage_torque_equals_the_disturbance_model_at_any_attitude():
    from numba import njit

    from cubesat_env.coupled import stage_torque_k

    @njit
    def torque(q, h, flags, j, a, n, c, cd, rs, rd):
        out = np.empty(3)
        stage_torque_k(q, h, flags, j, a, n, c, cd, rs, rd, out)
        return out

    fac = box_facets("3U", com_offset_m=(0.002, -0.001, 0.005), rho_s=0.1, rho_d=0.3)
    rng = np.random.default_rng(3)
    r_i, _ = elements_to_state(WGS84_A_M + 500e3, 0.0, 1.2, 0.3, 0.0, 0.5)
    v_rel_i = rng.normal(size=3) * 7e3
    s_i = rng.normal(size=3)
    s_i /= np.linalg.norm(s_i)
    b_i = rng.normal(size=3) * 3e-5
    m_b = np.array([0.01, -0.02, 0.005])
    rho, p = 1e-12, 4.5e-6
    h = np.zeros((HELD_ROWS, 3))
    h[0] = r_i / np.linalg.norm(r_i)
    h[1] = v_rel_i / np.linalg.norm(v_rel_i)
    h[2], h[3], h[4] = s_i, b_i, m_b
    h[6] = [3 * MU_EARTH_M3_S2 / np.linalg.norm(r_i) ** 3, 0.5 * rho * v_rel_i @ v_rel_i, p]
    for _ in range(20):
        q = rng.normal(size=4)
        qs = q * rng.uniform(0.5, 2.0)  # any norm: the stage quaternions are not unit
        q /= np.linalg.norm(q)
        got = torque(qs, h, 15, INERTIA, fac.area_m2, fac.normal_b, fac.cop_b, fac.cd,
                     fac.rho_s, fac.rho_d)
        tau, _ = disturbance_torque_force(15, fac, quat_rotate(q, r_i), INERTIA,
                                          quat_rotate(q, v_rel_i), rho, quat_rotate(q, s_i), p,
                                          quat_rotate(q, b_i), m_b)
        scale = np.abs(tau).max()
        assert np.abs(got - tau).max() < 1e3 * EPS * scale


# ------------------------------------------------------------------------------------------
# simulator.sim_step
# ------------------------------------------------------------------------------------------


def _sim_setup(alt_m=500e3, com=(0.002, -0.001, 0.005), w0=W0, m_res=(0.01, -0.005, 0.02)):
    r, v = elements_to_state(WGS84_A_M + alt_m, 0.001, np.radians(97.4), 0.3, 0.2, 0.1,
                             MU_EARTH_M3_S2)
    fac = box_facets("3U", com_offset_m=com, rho_s=0.1, rho_d=0.3)
    state = S.make_state(2461000.5, r, v, 4.0, Q0, w0, [400.0, -250.0, 150.0])
    params = S.make_params(1, INERTIA, np.eye(3), np.full(3, 5e-6), 4.0, fac, m_res)
    models = S.env_models(disturbances="all")
    out = S.make_env_outputs(1)
    S.sim_reset_env(state, params, models, out)
    return state, params, models, out


_SIM_INPUTS = (np.array([[1e-7, -2e-7, 5e-8]]), np.array([[1e-5, -1e-5, 2e-5]]), np.zeros((1, 3)),
               np.zeros(1))


def _sim_run(dt, t_end, **case):
    """A tumbling 3U (products of inertia, wheels spinning and torqued, a control torque,
    the residual dipole) with every disturbance on, a sun-synchronous orbit (500 km unless
    `case` says otherwise, :func:`_sim_setup`)."""
    state, params, models, out = _sim_setup(**case)
    ok = np.ones(1, dtype=np.bool_)
    n = int(round(t_end / dt))
    S.sim_propagate(state, params, models, *_SIM_INPUTS, dt, D.RK4, n, out, ok)
    assert ok[0]
    return state.q_bi[0].copy(), state.omega_bi_b[0].copy(), n


def test_simulator_converges_at_fourth_order_with_every_disturbance():
    t_end = 100.0
    q_ref, w_ref, n_ref = _sim_run(0.0125, t_end)
    errors = []
    for dt in (0.4, 0.2, 0.1, 0.05):
        q, w, _ = _sim_run(dt, t_end)
        errors.append(_angle(q, q_ref))
    # measured: [2.2e-6, 1.4e-7, 8.9e-9, 5.5e-10] rad, ratios 15.9, 15.9, 16.0 (15.4 last
    # without the facet-crossing split); the torques
    # held over the step (the code before): [1.2e-4, 5.8e-5, 2.7e-5, 1.2e-5] rad, ratio 2.1
    _check_fourth_order(errors, n_ref)


# a low, fast-tumbling 3U whose centre of mass sits 3 cm off: drag dominates the torque
# and four facets turn edge-on to the flow several times in the run
DRAG_TUMBLE = {"alt_m": 250e3, "com": (0.01, -0.008, 0.03), "w0": np.radians([12.0, -9.0, 20.0])}


def _sim_edge_on_crossings(dt, t_end, **case):
    """Facet crossings (sign changes of n_f . u, u the air-relative velocity in body axes)
    between successive steps of the dt run, counted per facet (6,)."""
    state, params, models, out = _sim_setup(**case)
    ok = np.ones(1, dtype=np.bool_)
    normals = params.normal_b[0]

    def signs():
        r, v = state.r_i[0], state.v_i[0]
        v_rel = v - np.cross([0.0, 0.0, OMEGA_EARTH_RAD_S], r)
        return np.sign(normals @ quat_rotate(state.q_bi[0], v_rel))

    count, last = np.zeros(6, dtype=int), signs()
    for _ in range(int(round(t_end / dt))):
        S.sim_propagate(state, params, models, *_SIM_INPUTS, dt, D.RK4, 1, out, ok)
        now = signs()
        count += now != last
        last = now
    return count


def test_simulator_converges_at_fourth_order_across_facet_crossings():
    """Drag-dominated tumble (:data:`DRAG_TUMBLE`, every disturbance on, 40 s): each facet turns
    edge-on to the flow three or four times, and the step split at each crossing keeps fourth order.
    Measured: errors 5.8e-5, 3.4e-6, 2.1e-7, 1.3e-8 rad, ratios 17.1 / 16.5 / 16.3; without
    the split (the code before): 6.6e-5, 4.9e-6, 7.7e-8, 3.6e-8 rad, ratios 13.6 / 63.1 / 2.1
    (the kinks' errors, of either sign, in place of the truncation's)."""
    t_end = 40.0
    crossings = _sim_edge_on_crossings(0.05, t_end, **DRAG_TUMBLE)
    assert (crossings >= 2).sum() >= 4, crossings  # measured: 0, 0, 3, 3, 4, 4
    q_ref, _, n_ref = _sim_run(0.0125, t_end, **DRAG_TUMBLE)
    errors = [_angle(_sim_run(dt, t_end, **DRAG_TUMBLE)[0], q_ref) for dt in (0.4, 0.2, 0.1, 0.05)]
    _check_fourth_order(errors, n_ref)


def _crossing_case():
    """A 1U turning at 0.3 rad/s about z whose +x/-x facets turn edge-on to a constant flow
    (dynamic pressure 1 Pa, a 1 cm centre-of-mass offset: a large, kinked drag torque) at
    about 0.17 s from the start."""
    fac = box_facets("1U", com_offset_m=(0.01, -0.005, 0.008))
    j = np.diag([2e-3, 2.2e-3, 1.8e-3])
    j[0, 1] = j[1, 0] = 1e-4
    h = np.zeros((3, HELD_ROWS, 3))
    h[:, H_V] = [np.sin(-0.05), np.cos(-0.05), 0.0]
    h[:, H_SCAL, 1] = 1.0
    x = np.array([1.0, 0.0, 0.0, 0.0, 0.05, -0.03, 0.3])
    rest = (j, np.zeros((3, 3)), np.zeros((0, 3)), np.zeros(0), h, DIST_AERO, fac.area_m2,
            fac.normal_b, fac.cop_b, fac.cd, fac.rho_s, fac.rho_d, np.zeros(0))
    return x, fac, rest


def _jit_steps():
    from numba import njit

    from cubesat_env.coupled import _rk4_k
    from cubesat_env.dynamics import _effective_inertia_inverse_k

    @njit
    def split(x, j, jd, axes, js, h, flags, area, normal, cop, cd, rs, rd, u, dt):
        out = np.empty_like(x)
        work = np.empty((5, x.shape[0]))
        coupled_step_k(x, j, jd, axes, js, h, flags, area, normal, cop, cd, rs, rd, u, dt, 0,
                       work, out)
        return out

    @njit
    def plain(x, j, jd, axes, js, h, flags, area, normal, cop, cd, rs, rd, u, dt):
        out = np.empty_like(x)
        work = np.empty((5, x.shape[0]))
        minv = _effective_inertia_inverse_k(j, axes, js)
        _rk4_k(x, j, jd, axes, js, h, flags, area, normal, cop, cd, rs, rd, u, dt, 0, minv,
               work, out)
        return out

    return split, plain


def test_step_with_a_crossing_is_the_two_steps_split_at_the_crossing():
    """One 0.4-s step across an edge-on crossing against two plain RK4 steps split at the
    crossing time (found by bisection to 1e-15 of the step): the split step agrees with them
    to a small fraction of the unsplit step's error (both against a 4096-step reference).
    Measured (crossing at 0.161 s): split step vs exact split 3.7e-9, unsplit step vs exact
    split 1.9e-4 (the kink); against the reference: exact split 8.5e-8, split step 8.1e-8,
    unsplit 1.9e-4. The split step's remaining difference is truncation (its extra split
    points), O(dt^5), against the kink's O(dt^3)."""
    split, plain = _jit_steps()
    x, fac, rest = _crossing_case()
    dt = 0.4
    normals, flow = fac.normal_b, rest[4][0, H_V]

    def cos_x(state):
        return normals[0] @ quat_rotate(state[:4] / np.linalg.norm(state[:4]), flow)

    assert cos_x(x) * cos_x(plain(x, *rest, dt)) < 0.0  # the +x facet turns edge-on
    lo, hi = 0.0, dt
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cos_x(plain(x, *rest, mid)) * cos_x(x) > 0.0 else (lo, mid)
    t_c = 0.5 * (lo + hi)
    assert 0.05 * dt < t_c < 0.95 * dt, t_c
    exact = plain(plain(x, *rest, t_c), *rest, dt - t_c)
    ref = x.copy()
    for _ in range(4096):
        ref = split(ref, *rest, dt / 4096)
    got, unsplit = split(x, *rest, dt), plain(x, *rest, dt)
    d_split, d_plain = np.abs(got - exact).max(), np.abs(unsplit - exact).max()
    assert d_split < 1e-3 * d_plain, (d_split, d_plain)
    assert np.abs(got - ref).max() < 2.0 * np.abs(exact - ref).max()
    assert np.abs(exact - ref).max() < 1e-2 * np.abs(unsplit - ref).max()


def test_step_without_a_crossing_is_the_plain_step_to_the_last_bit():
    """Drag on, no facet changing sign in the step (dt = 0.1 s ends before the crossing), and
    drag on with zero dynamic pressure across a crossing: the plain RK4 step, bit for bit."""
    split, plain = _jit_steps()
    x, _, rest = _crossing_case()
    assert np.array_equal(split(x, *rest, 0.1), plain(x, *rest, 0.1))
    h0 = rest[4].copy()
    h0[:, H_SCAL, 1] = 0.0
    rest0 = rest[:4] + (h0,) + rest[5:]
    assert np.array_equal(split(x, *rest0, 0.4), plain(x, *rest0, 0.4))


def test_held_between_is_the_quadratic_through_the_three_stage_inputs():
    from numba import njit

    from cubesat_env.coupled import held_between_k

    @njit
    def between(h, s_a, s_b):
        out = np.empty_like(h)
        held_between_k(h, s_a, s_b, out)
        return out

    rng = np.random.default_rng(5)
    c0, c1, c2 = rng.normal(size=(3, HELD_ROWS, 3))  # h(s) = c0 + c1 s + c2 s^2

    def h(s):
        return c0 + c1 * s + c2 * s * s

    held = np.stack([h(0.0), h(0.5), h(1.0)])
    assert np.array_equal(between(held, 0.0, 1.0), held)
    got = between(held, 0.3, 0.7)
    want = np.stack([h(0.3), h(0.5), h(0.7)])
    assert np.abs(got - want).max() < 16 * EPS * np.abs(held).max()


def test_coupled_step_with_no_torque_inputs_is_the_constant_torque_step():
    """Zero field, dipole and disturbances: the coupled step is dynamics' RK4 step with the
    body-fixed torque, to the last bits (the same stage order)."""
    from numba import njit

    @njit
    def step(x, j, jd, axes, js, h, area, normal, cop, cd, rs, rd, u, dt):
        out = np.empty_like(x)
        work = np.empty((5, x.shape[0]))
        coupled_step_k(x, j, jd, axes, js, h, 0, area, normal, cop, cd, rs, rd, u, dt, 0, work,
                       out)
        return out

    fac = box_facets("1U")
    x = np.concatenate([Q0, W0, [100.0, -50.0, 20.0]])
    tau = np.array([1e-6, -2e-6, 3e-7])
    u = np.array([1e-5, 0.0, -1e-5])
    h = np.zeros((3, HELD_ROWS, 3))
    h[:, 5] = tau
    got = step(x, INERTIA, np.zeros((3, 3)), np.eye(3), np.full(3, 5e-6), h, fac.area_m2,
               fac.normal_b, fac.cop_b, fac.cd, fac.rho_s, fac.rho_d, u, 0.1)
    q, w, wr = Q0[None].copy(), W0[None].copy(), np.array([[100.0, -50.0, 20.0]])
    ok = np.ones(1, dtype=np.bool_)
    D.attitude_step(q, w, wr, INERTIA[None], np.zeros((1, 3, 3)), np.eye(3)[None],
                    np.full((1, 3), 5e-6), tau[None], u[None], 0.1, D.RK4, ok)
    want = np.concatenate([q[0], w[0], wr[0]])
    assert np.abs(got - want).max() <= 4 * EPS * np.abs(want).max()


def test_held_fill_and_dipole_rows():
    from numba import njit

    @njit
    def fill(r, v, sun, b, rho, p, tau, flags, dip, m_res):
        h = np.zeros((HELD_ROWS, 3))
        held_fill_k(h, r, v, sun, b, rho, p, MU_EARTH_M3_S2, tau)
        held_dipole_k(h, flags, dip, m_res)
        return h

    r = np.array([7.0e6, 0.0, 0.0])
    v = np.array([0.0, 7.5e3, 0.0])
    sun = np.array([1.5e11, 1.0e9, 0.0])
    h = fill(r, v, sun, np.ones(3), 2e-12, 4e-6, np.full(3, 2.0), 8, np.ones(3), np.full(3, 3.0))
    assert np.allclose(h[0], [1, 0, 0])
    assert np.allclose(h[1], [0, 1, 0])  # v - w_E x r along y
    assert np.allclose(h[2], (sun - r) / np.linalg.norm(sun - r))
    assert np.allclose(h[4], 4.0) and np.allclose(h[5], 2.0)
    assert h[6, 0] == pytest.approx(3 * MU_EARTH_M3_S2 / 7e6 ** 3, rel=1e-14)
    assert h[6, 2] == 4e-6
    h = fill(r, v, sun, np.ones(3), 0.0, 0.0, np.zeros(3), 0, np.ones(3), np.full(3, 3.0))
    assert np.allclose(h[4], 1.0)  # residual dipole off


# ------------------------------------------------------------------------------------------
# the task steps
# ------------------------------------------------------------------------------------------


def _task_core(task, n_sub, disturbances="all"):
    """A one-lane task core, physics_dt_s = period / n_sub, the given disturbances, a
    tumbling start (seed 7), frictionless wheels (the wheel model holds its net torque over a
    substep: the drive's discrete update) and coils without lag (tau_s = 0: the constant
    command is a constant dipole from t = 0; with the 20 ms lag the first substep's transient
    enters as its exact mean, an O(dt) term of its own)."""
    period = {"detumble": 1.0, "pointing": 0.5, "mission": 0.5}[task]
    task_over = {"physics_dt_s": period / n_sub, "observation_source": "truth",
                 "max_episode_s": 1e4, "environment": {"disturbances": disturbances}}
    if task == "pointing":
        task_over["initial_rate_max_deg_s"] = 5.0
    sc_over = {"reaction_wheels": {"coulomb_nm": 0.0, "viscous_nms": 0.0},
               "magnetorquers": {"tau_s": 0.0}}
    spec = resolve(task, overrides={"task": task_over, "spacecraft": sc_over})
    core = BatchCore(spec, 1, parallel=False)
    core.reset_lanes(np.arange(1), [7])
    return core


def _task_run(task, n_sub, periods, action, disturbances="all"):
    """True attitude after `periods` control periods of a constant action (:func:`_task_core`)."""
    core = _task_core(task, n_sub, disturbances)
    a = np.array([action], dtype=np.float64)
    for _ in range(periods):
        core.step(a)
    assert core.ok[0]
    return core.state.q_bi[0].copy(), n_sub * periods


def _task_errors(task, periods, action, disturbances="all"):
    q_ref, n_ref = _task_run(task, 128, periods, action, disturbances)
    return [_angle(_task_run(task, n, periods, action, disturbances)[0], q_ref)
            for n in (2, 4, 8, 16)], n_ref


WHEELS_AND_COILS = [0.02, -0.015, 0.01, 0.5, -0.3, 0.8]


@pytest.mark.parametrize("task, action", [
    ("detumble", [0.5, -0.3, 0.8]),  # constant coil command
    # constant wheel torques; the seed-7 start crosses a facet's edge-on drag kink (before the
    # split: ratios 16.4 / 14.7 / 1.9; now 15.7 / 15.7 / 15.9)
    ("pointing", [0.02, -0.015, 0.01]),
    ("mission", WHEELS_AND_COILS),  # wheels and coils
])
def test_task_steps_converge_at_fourth_order_with_every_disturbance(task, action):
    periods = {"detumble": 60, "pointing": 120, "mission": 120}[task]
    errors, n_ref = _task_errors(task, periods, action)
    _check_fourth_order(errors, n_ref)


def test_mission_converges_at_fourth_order_with_wheels_coils_and_the_smooth_torques():
    """Mission's wheels-and-coils step with gravity gradient, the residual dipole and the
    coils' m x B in every stage (every torque that is smooth in the attitude) over 60 s.
    Measured: errors 7.1e-7, 4.4e-8, 2.8e-9, 1.7e-10 rad, ratios 16.1 / 16.0 / 16.0; with
    drag added (every disturbance, the case above): 6.9e-7 .. 1.7e-10 rad, ratios 15.8 / 15.9 /
    16.0 (16.1 / 17.7 / 7.7 before the step was split at facet crossings: a strict xfail)."""
    errors, n_ref = _task_errors("mission", 120, WHEELS_AND_COILS,
                                 ["gravity_gradient", "residual_dipole"])
    _check_fourth_order(errors, n_ref)


def _first_edge_on_period(task, periods, action, disturbances):
    """Index of the first control period (of the n_sub = 128 run) at whose end a facet's
    n_f . u (u the air-relative velocity in body axes) has changed sign since the start, or
    `periods` if none: the drag torque is smooth in the attitude up to there."""
    core = _task_core(task, 128, disturbances)
    normals = core.params.normal_b[0]
    a = np.array([action], dtype=np.float64)

    def signs():
        r, v = core.state.r_i[0], core.state.v_i[0]
        v_rel = v - np.cross([0.0, 0.0, OMEGA_EARTH_RAD_S], r)
        return np.sign(normals @ quat_rotate(core.state.q_bi[0], v_rel))

    start = signs()
    for k in range(periods):
        core.step(a)
        if np.any(signs() != start):
            return k
    return periods


def test_mission_drag_converges_at_fourth_order_until_a_facet_turns_edge_on():
    """Mission (wheels and coils commanded) with drag as the only disturbance over the periods
    before the first facet turns edge-on to the flow (a kink of max(n_f . u, 0)), found in the
    reference run: fourth order with or without the split. Measured: 17 periods (8.5 s),
    errors 1.4e-8 .. 3.5e-12 rad, ratios 16.0 / 16.0 / 16.0; before the split, over 19 and 23
    periods (a crossing inside): 15.9 / 16.5 / 13.5 and 15.7 / 17.3 / 10.2; with the split,
    drag alone over all 120 periods: 15.8 / 15.9 / 16.0."""
    k = _first_edge_on_period("mission", 120, WHEELS_AND_COILS, ["aero"])
    assert 4 <= k < 120, k
    errors, n_ref = _task_errors("mission", k, WHEELS_AND_COILS, ["aero"])
    _check_fourth_order(errors, n_ref)


# ------------------------------------------------------------------------------------------
# the hold of the field, density and solar pressure over the control period
# ------------------------------------------------------------------------------------------


def _detumble_core(period, seeds):
    spec = resolve("detumble", overrides={"task": {
        "physics_dt_s": 0.1, "control_period_s": period, "observation_source": "truth",
        "max_episode_s": 1e4}})
    core = BatchCore(spec, len(seeds), parallel=False)
    core.reset_lanes(np.arange(len(seeds)), list(seeds))
    return core


def test_field_hold_over_the_control_period_is_within_its_physical_bound():
    """Detumble's kernel evaluates the field, density and solar pressure once per control
    period (T = 1 s) and holds them over its ten 0.1-s substeps; the same run with the period
    set to the substep refreshes them every substep (nothing else changes: with the
    disturbances off and a zero command the two runs are bit-identical). In substep k the two
    torques differ by at most |m| |B(t_k) - B(0)| (the held field against that substep's; |m|
    the coils' commanded dipole plus the residual dipole) plus the density and pressure terms,
    so after the period the rates differ by at most dt sum_k dtau_k / lambda_min(J_eff), times
    the Gronwall factor (e^{LT} - 1) / (LT) of Euler's equations with
    L = (2 |J| |omega| + |h_w|) / lambda_min(J_eff). Figures over 100 s and one orbit:
    docs/environment.md, "Torques inside the step"."""
    seeds, cmd, dt, period = [0, 1, 2, 3], np.array([0.5, -0.3, 0.8]), 0.1, 1.0
    held = _detumble_core(period, seeds)
    ref = _detumble_core(dt, seeds)
    n = len(seeds)
    b0, rho0, p0 = ref.out.mag_i.copy(), ref.out.rho_kg_m3.copy(), ref.out.pressure_n_m2.copy()
    w0 = np.linalg.norm(ref.state.omega_bi_b, axis=1)
    db, drho, dp = np.zeros(n), np.zeros(n), np.zeros(n)  # sums over substeps 1..9
    a = np.tile(cmd, (n, 1))
    for _ in range(9):  # the environment of substeps 1..9 (substep 0 uses b0 in both runs)
        ref.step(a)
        db += np.linalg.norm(ref.out.mag_i - b0, axis=1)
        drho += np.abs(ref.out.rho_kg_m3 - rho0)
        dp += np.abs(ref.out.pressure_n_m2 - p0)
    ref.step(a)
    held.step(a)
    assert held.state.t_s == pytest.approx(ref.state.t_s)
    dw = np.linalg.norm(held.state.omega_bi_b - ref.state.omega_bi_b, axis=1)
    p, mtq = held.params, held.mtq
    for k in range(n):
        j = p.inertia_b[k]
        j_eff = j - sum(js * np.outer(ax, ax) for js, ax in zip(p.wheel_inertia[k],
                                                               p.wheel_axis_b[k]))
        lam = np.linalg.eigvalsh(j_eff).min()
        m = np.abs(cmd) @ mtq.max_dipole_am2[k] + np.linalg.norm(p.m_res_b[k])
        arm = np.linalg.norm(p.cop_b[k], axis=1)
        v = np.linalg.norm(held.state.v_i[k]) + 7.3e-5 * np.linalg.norm(held.state.r_i[k])
        impulse = dt * (m * db[k] + 0.5 * drho[k] * v * v * (p.cd[k] * p.area_m2[k]) @ arm
                        + 3.0 * dp[k] * p.area_m2[k] @ arm)  # SRP: |k_s|, |k_n| <= p A each
        w_max = 1.1 * max(w0[k], np.linalg.norm(held.state.omega_bi_b[k]))
        h_w = np.linalg.norm(p.wheel_inertia[k] * held.state.wheel_rate[k])
        lip = (2.0 * np.linalg.norm(j, 2) * w_max + h_w) / lam
        bound = impulse / lam * np.expm1(lip * period) / (lip * period)
        assert 0.0 < dw[k] <= bound, (k, dw[k], bound, impulse)
    # measured: dw 1.9e-7 .. 5.2e-7 rad/s after the period, dw / bound 0.04 .. 0.12
