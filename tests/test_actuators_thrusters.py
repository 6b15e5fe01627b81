"""Thrusters: PWM with a minimum on-time, propellant use, bounded allocation vs scipy."""

import numpy as np
import pytest
from numba import njit
from scipy.optimize import lsq_linear

from cubesat_env import orbit, propulsion
from cubesat_env.actuators import thrusters as TH
from cubesat_env.constants import G0_M_S2

# 3U body (0.1 x 0.1 x 0.34 m), centre of mass at the centre.
HX, HY, HZ = 0.05, 0.05, 0.17
T_N = 0.05
# Rounding bounds: a least-squares residual is accurate to ~EPS cond(M) |tau| (backward error of
# the final solve on the free set); sums of n terms to ~n EPS of their magnitude.
EPS = np.finfo(float).eps


def rcs_pure_couples():
    """Classic 12-thruster RCS: a +/- pure couple about each body axis (zero net force)."""
    r, d = [], []
    for s in (1.0, -1.0):
        # about z: at (+-HX, 0, 0) pushing +-y
        r += [[HX, 0, 0], [-HX, 0, 0]]
        d += [[0, s, 0], [0, -s, 0]]
        # about x: at (0, 0, +-HZ) pushing -+y
        r += [[0, 0, HZ], [0, 0, -HZ]]
        d += [[0, -s, 0], [0, s, 0]]
        # about y: at (0, 0, +-HZ) pushing +-x
        r += [[0, 0, HZ], [0, 0, -HZ]]
        d += [[s, 0, 0], [-s, 0, 0]]
    return np.array(r, float), np.array(d, float), np.full(12, T_N)


def corner_clusters():
    """Four clusters of three on alternate corners of the 3U, each pushing inward along the
    three face normals, canted 20 deg about the corner diagonal so that couples exist."""
    r, d = [], []
    cant = np.radians(20.0)
    for sx, sy, sz in [(1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)]:
        corner = np.array([sx * HX, sy * HY, sz * HZ])
        k = corner / np.linalg.norm(corner)
        for e in np.eye(3) * -np.array([sx, sy, sz]):
            # rotate e about the corner diagonal by the cant angle (Rodrigues)
            v = (e * np.cos(cant) + np.cross(k, e) * np.sin(cant)
                 + k * (k @ e) * (1 - np.cos(cant)))
            r.append(corner)
            d.append(v / np.linalg.norm(v))
    return np.array(r), np.array(d), np.full(12, T_N)


LAYOUTS = {"pure_couples": rcs_pure_couples, "corner_clusters": corner_clusters}


def _requests(rng, m_mat, n):
    """Torques [N m]: half reachable (M sigma, sigma in the box), half random (may not be)."""
    cap = np.abs(m_mat).sum(axis=1)
    reach = rng.uniform(0.0, 1.0, (n // 2, m_mat.shape[1])) @ m_mat.T
    free = rng.uniform(-1.0, 1.0, (n - n // 2, m_mat.shape[0])) * cap
    return np.vstack([reach, free])


def _scipy_optimum(m_mat, target):
    """Least residual of scipy's two bounded solvers (the reference, never the product)."""
    best = np.inf
    for method in ("bvls", "trf"):
        res = lsq_linear(m_mat, target, bounds=(0.0, 1.0), method=method, tol=1e-15,
                         lsq_solver="exact")
        best = min(best, np.linalg.norm(m_mat @ np.clip(res.x, 0.0, 1.0) - target))
    return best


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_bvls_reaches_the_least_squares_optimum(layout):
    r, d, t = LAYOUTS[layout]()
    _, m_mat = propulsion.allocation_system(np.zeros(3), r, d, t)
    assert np.linalg.matrix_rank(m_mat) == 3
    rng = np.random.default_rng(21)
    tau = _requests(rng, m_mat, 400)
    sigma = TH.allocate_thrusters_bvls(tau, r, d, t)
    assert sigma.shape == (400, 12) and sigma.min() >= 0.0 and sigma.max() <= 1.0
    res = np.linalg.norm(sigma @ m_mat.T - tau, axis=1)
    ref = np.array([_scipy_optimum(m_mat, x) for x in tau])
    ls_tol = 256 * EPS * np.linalg.cond(m_mat) * np.abs(tau).max()
    assert np.max(res - ref) < ls_tol  # N m; measured <= 9e-18 (both layouts)
    # reachable requests are reproduced exactly
    assert res[:200].max() < ls_tol  # measured 1.1e-17 N m
    # KKT conditions, independently: gradient g = M^T (M s - tau) >= 0 at 0, <= 0 at 1
    g = (sigma @ m_mat.T - tau) @ m_mat
    scale = np.abs(m_mat).max() * np.abs(tau).max()
    # g's own rounding is ~p EPS scale (p = 12 columns), the free-set solve's EPS cond(M)^2 more
    kkt = 64 * m_mat.shape[1] * EPS * np.linalg.cond(m_mat) ** 2 * scale
    assert np.all(g[sigma <= 0.0] >= -kkt)
    assert np.all(g[sigma >= 1.0] <= kkt)
    inside = (sigma > 0.0) & (sigma < 1.0)
    assert np.all(np.abs(g[inside]) <= kkt)


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_bvls_never_worse_than_rounded_or_clipped_pinv(layout):
    r, d, t = LAYOUTS[layout]()
    _, m_mat = propulsion.allocation_system(np.zeros(3), r, d, t)
    rng = np.random.default_rng(7)
    tau = _requests(rng, m_mat, 1000)
    s_bvls = TH.allocate_thrusters_bvls(tau, r, d, t)
    s_round = propulsion.allocate_thrusters_pinv_rounded(tau, r, d, t)
    s_clip = propulsion.allocate_thrusters_pinv(tau, r, d, t)
    res = {k: np.linalg.norm(s @ m_mat.T - tau, axis=1)
           for k, s in (("bvls", s_bvls), ("round", s_round), ("clip", s_clip))}
    ls_tol = 256 * EPS * np.linalg.cond(m_mat) * np.linalg.norm(tau, axis=1)
    assert np.all(res["bvls"] <= res["round"] + ls_tol)
    assert np.all(res["bvls"] <= res["clip"] + ls_tol)
    assert set(np.unique(s_round)) <= {0.0, 1.0}
    # by a wide margin: reachable requests (first half) are met exactly by BVLS only
    assert np.all(res["bvls"][:500] < ls_tol[:500])
    assert res["round"][:500].mean() > 0.1 * np.abs(tau[:500]).max()


def test_rounded_pinv_is_the_seeds_literal_rule():
    r, d, t = rcs_pure_couples()
    tau = np.array([[0.004, -0.002, 0.001], [0.0, 0.0, 0.0], [-1e-3, 0.0, 0.0]])
    _, m_mat = propulsion.allocation_system(tau, r, d, t)
    raw = tau @ np.linalg.pinv(m_mat).T
    s = propulsion.allocate_thrusters_pinv_rounded(tau, r, d, t)
    np.testing.assert_array_equal(s, (raw > 0.0).astype(float))
    assert np.all(s[1] == 0.0)  # zero request: nothing fires
    # a pure couple about -x fires exactly its two thrusters (indices 8 and 9)
    np.testing.assert_array_equal(np.flatnonzero(s[2]), [8, 9])


def test_six_dof_allocation_against_scipy():
    r, d, t = corner_clusters()
    rng = np.random.default_rng(3)
    torque = rng.uniform(-0.005, 0.005, (50, 3))
    force = rng.uniform(-0.05, 0.05, (50, 3))
    sigma = TH.allocate_thrusters_bvls(torque, r, d, t, force_desired_b=force)
    target, m_mat = propulsion.allocation_system(torque, r, d, t, force)
    assert m_mat.shape == (6, 12)
    res = np.linalg.norm(sigma @ m_mat.T - target, axis=1)
    ref = np.array([_scipy_optimum(m_mat, x) for x in target])
    assert np.max(res - ref) < 1e-9


def test_bvls_kernel_general_bounds_against_scipy():
    """bvls_k with arbitrary bounds, over- and under-determined, rank-deficient columns."""
    rng = np.random.default_rng(5)
    for m, p in [(3, 12), (8, 5), (6, 6), (4, 9)]:
        for _ in range(30):
            a = rng.normal(size=(m, p))
            if p > 4:
                a[:, 1] = a[:, 0]  # duplicate column
            b = rng.normal(size=m) * 3
            lo = rng.uniform(-1.0, 0.0, p)
            hi = lo + rng.uniform(0.1, 2.0, p)
            x = np.empty(p)
            assert TH.bvls_k(a, b, lo, hi, x, 500) >= 0
            assert np.all(x >= lo) and np.all(x <= hi)
            ref = lsq_linear(a, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
            # residual backward error EPS (|A| |x| + |b|): well defined even for the
            # rank-deficient (duplicate-column) cases
            tol = 256 * EPS * (np.linalg.norm(a, 2) * np.linalg.norm(x) + np.linalg.norm(b))
            assert np.linalg.norm(a @ x - b) <= np.linalg.norm(a @ ref - b) + tol


@pytest.mark.parametrize(
    "duty, mode, t_on",
    [
        (0.5, "drop", 0.5), (0.05, "drop", 0.0), (0.1, "drop", 0.1), (0.0, "extend", 0.0),
        (0.05, "extend", 0.1), (0.01, "extend", 0.1), (0.05, "nearest", 0.1),
        (0.049, "nearest", 0.0), (1.0, "drop", 1.0), (1.5, "drop", 1.0), (-0.2, "extend", 0.0),
    ],
)
def test_pwm_on_time_rules(duty, mode, t_on):
    """Period 1 s, minimum on-time 0.1 s."""
    code = TH.THRUSTER_MIB_MODES[mode]
    assert TH.pwm_on_time_k(duty, 1.0, 0.1, code) == pytest.approx(t_on, abs=4 * EPS)


def test_pwm_sigma_and_step_average_integrate_to_the_on_time():
    period, t_min, dt = 0.8, 0.05, 0.01
    for duty in (0.0, 0.03, 0.0625, 0.37, 0.999, 1.0):
        t_on = TH.pwm_on_time_k(duty, period, t_min, TH.MIB_DROP)
        t_mid = (np.arange(80) + 0.5) * dt  # 80 sub-steps make the period
        sig = np.array([TH.pwm_on_fraction_k(duty, t, period, t_min) for t in t_mid])
        assert set(np.unique(sig)) <= {0.0, 1.0}
        assert np.all(np.diff(sig) <= 0.0)  # one pulse, at the start of the period
        avg = np.array([TH.pwm_step_average_k(duty, k * dt, dt, period, t_min, TH.MIB_DROP)
                        for k in range(80)])
        # a sum of 80 sub-step averages: <= 80 EPS of the period
        assert avg.sum() * dt == pytest.approx(t_on, abs=2 * 80 * EPS * period)
        assert TH.pwm_step_average_k(duty, 0.0, period, period, t_min, 0) == pytest.approx(
            t_on / period, abs=4 * EPS)
    # below the minimum on-time: no pulse (drop) or one minimum pulse (extend)
    assert TH.pwm_on_time_k(0.03, period, t_min, TH.MIB_DROP) == 0.0
    assert TH.pwm_on_time_k(0.03, period, t_min, TH.MIB_EXTEND) == t_min


def test_propellant_mass_decreases_at_sum_sigma_t_over_g0_isp():
    """One control period, sub-stepped through thruster_step and orbit_rk4_propagate."""
    r, d, _ = rcs_pure_couples()
    thrust = np.linspace(0.02, 0.13, 12)
    isp = np.linspace(50.0, 230.0, 12)
    cfg = TH.ThrusterConfig(r, d, thrust, isp, min_on_s=0.02)
    params = cfg.params(2)
    rng = np.random.default_rng(1)
    duty = rng.uniform(0.0, 1.0, (2, 12))
    duty[0, :3] = [0.005, 0.0, 1.0]  # one pulse below the minimum on-time
    period, dt, m0 = 1.0, 0.05, 4.0
    r_i = np.tile([7.0e6, 0.0, 0.0], (2, 1))
    v_i = np.tile([0.0, 7.5e3, 0.0], (2, 1))
    m = np.full(2, m0)
    for k in range(20):
        out = TH.thruster_step(params, duty, k * dt, dt, period)
        orbit.orbit_rk4_propagate(r_i, v_i, m, np.full(2, 1.0), np.zeros((2, 3)), out.force_b,
                                  out.mdot_kg_s, dt, 1, False, 0.0, r_i, v_i, m)
    t_on = np.where(duty * period < 0.02, 0.0, duty * period)
    dm = (t_on * thrust / (G0_M_S2 * isp)).sum(axis=1)
    # to the rounding of the mass state (20 steps of ~eps * m0)
    np.testing.assert_allclose(m0 - m, dm, rtol=0, atol=40 * np.finfo(float).eps * m0)
    assert np.all(cfg.minimum_impulse_bit_ns == thrust * 0.02)


def test_thruster_step_matches_propulsion_wrench():
    r, d, t = corner_clusters()
    cfg = TH.ThrusterConfig(r, d, t, 70.0, min_on_s=0.01, mib_mode="extend")
    params = cfg.params(3)
    duty = np.random.default_rng(2).uniform(0, 1, (3, 12))
    out = TH.thruster_step(params, duty, 0.0, 0.5, 0.5, cfg.mib_code)
    f, tq, md = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    propulsion.thruster_wrench(out.sigma, r, d, t, np.full(12, 70.0), f, tq, md)
    # sums over 12 thrusters, in either order: ~12 EPS of the summed magnitude
    f_scale = np.broadcast_to(t, (12,)).sum()
    np.testing.assert_allclose(out.force_b, f, rtol=0, atol=64 * EPS * f_scale)
    np.testing.assert_allclose(out.torque_b, tq, rtol=0,
                               atol=64 * EPS * f_scale * np.abs(r).max())
    np.testing.assert_allclose(out.mdot_kg_s, md, rtol=64 * EPS)
    np.testing.assert_allclose(out.sigma, np.maximum(duty, 0.02), rtol=4 * EPS)  # 0.01/0.5


def test_kernels_callable_from_njit():
    @njit
    def user(target, m_mat):
        n, p = target.shape[0], m_mat.shape[1]
        sigma, status = np.empty((n, p)), np.empty(n, dtype=np.int64)
        TH.allocate_bvls_batch(target, m_mat, 300, sigma, status)
        return sigma, status, TH.pwm_on_fraction_k(0.5, 0.1, 1.0, 0.05)

    r, d, t = rcs_pure_couples()
    _, m_mat = propulsion.allocation_system(np.zeros(3), r, d, t)
    sigma, status, on = user(np.array([[1e-3, 0.0, -2e-3]]), m_mat)
    assert status[0] >= 0 and on == 1.0
    np.testing.assert_allclose(m_mat @ sigma[0], [1e-3, 0.0, -2e-3], rtol=0,
                               atol=256 * EPS * np.linalg.cond(m_mat) * 2e-3)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(min_on_s=-0.1), r"min_on_s\[0\] = -0.1 outside the allowed range \[0, inf\)"),
        (dict(mib_mode="round"), "unknown mib_mode 'round'"),
        (dict(isp_s=0.0), r"isp_s\[0\] = 0.0 must be > 0"),
        (dict(min_on_s=[0.1, 0.1]), r"min_on_s must be a scalar or have shape \(12,\)"),
    ],
)
def test_config_rejects(kwargs, match):
    r, d, t = rcs_pure_couples()
    args = dict(r_thr_b=r, dir_thr_b=d, thrust_n=t, isp_s=np.full(12, 60.0))
    if "isp_s" in kwargs:
        kwargs = dict(isp_s=np.full(12, kwargs["isp_s"]))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        TH.ThrusterConfig(**args)


def test_step_rejects():
    r, d, t = rcs_pure_couples()
    params = TH.ThrusterConfig(r, d, t, np.full(12, 60.0), min_on_s=0.2).params(1)
    ok = dict(duty=np.zeros((1, 12)), t_in_period_s=0.0, dt_s=0.1, period_s=1.0)
    for change, match in [(dict(duty=np.full((1, 12), 1.1)), r"duty must lie in \[0, 1\]"),
                          (dict(t_in_period_s=0.95), "must lie inside the control period"),
                          (dict(period_s=0.1, dt_s=0.05), "min_on_s must be <= period_s"),
                          (dict(duty=np.zeros((2, 12))), r"duty must have shape \(1, 12\)")]:
        with pytest.raises(ValueError, match=match):
            TH.thruster_step(params, **{**ok, **change})
    with pytest.raises(ValueError, match=r"desired wrench must have shape \(\.\.\., 3\)"):
        TH.allocate_thrusters_bvls(np.zeros(4), r, d, t)
