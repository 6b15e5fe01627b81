"""The inertial target's star-tracker-aware roll (``task.target_roll``,
cubesat_env/control/target_roll.py), checked with geometry computed here independently: the
orbit from scipy's integration of the two-body equations, the exclusion test from angles
(arccos), the roll from scipy's rotations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from cubesat_env.config import ConfigError
from cubesat_env.constants import DAY_S, MU_EARTH_M3_S2, R_EARTH_EQ_M
from cubesat_env.control import target_roll as TR
from cubesat_env.control.targets import TARGETS
from cubesat_env.envs import kernels as K
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.spec import resolve
from cubesat_env.ephemeris import moon_position_i, sun_position_i
from cubesat_env.rotations import quat_to_dcm
from cubesat_env.sensors.star_tracker import star_tracker_blinded_k

EPS = np.finfo(float).eps
SEEDS = list(range(1000, 1100))


def _cones(core):
    p = core.st_p
    fov = p.fov_half_angle_rad
    return np.stack([np.maximum(p.sun_exclusion_rad, fov), np.maximum(p.moon_exclusion_rad, fov),
                     np.maximum(p.earth_exclusion_rad, fov)], axis=1)


def test_roll_turns_the_target_about_body_z():
    """dcm_r'i = R_z(psi) dcm_ri (scipy: the passive R_z(psi) is the active rotation by -psi):
    body +z keeps its inertial direction; a quaternion round trip: within 16 eps."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        psi = rng.uniform(-math.pi, math.pi)
        out = np.empty(4)
        TR.roll_target_k(q, psi, out)
        rz = Rotation.from_rotvec([0.0, 0.0, -psi]).as_matrix()
        np.testing.assert_allclose(quat_to_dcm(out), rz @ quat_to_dcm(q), atol=16 * EPS, rtol=0)
        np.testing.assert_allclose(quat_to_dcm(out)[2], quat_to_dcm(q)[2], atol=16 * EPS,
                                   rtol=0)


def test_clear_samples_agree_with_the_star_trackers_blinding():
    """clear_samples_k without margin counts the samples at which the sensor's own test
    (star_tracker_blinded_k) leaves a head unblinded, on random geometries."""
    core = BatchCore(resolve("pointing"), 1)
    p, h = core.st_p, core.n_heads
    cones = _cones(core)[:h]
    rng = np.random.default_rng(5)
    n_t = 400
    r_t = rng.normal(size=(n_t, 3))
    r_t *= (R_EARTH_EQ_M + 5e5) / np.linalg.norm(r_t, axis=1)[:, None]
    sun_t = rng.normal(size=(n_t, 3)) * 1.5e11
    moon_t = rng.normal(size=(n_t, 3)) * 3.8e8
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    want = 0
    for t in range(n_t):
        want += any(not star_tracker_blinded_k(
            q, np.zeros(3), r_t[t], sun_t[t], moon_t[t], p.dcm_sb[j], p.cos_sun_cone[j],
            p.cos_moon_cone[j], p.cos_earth_cone[j], p.sin_earth_cone[j], 1.0)
            for j in range(h))
    assert 0 < want < n_t  # both outcomes occur
    assert TR.clear_samples_k(q, r_t, sun_t, moon_t, p.dcm_sb[:h], cones) == want


def test_target_roll_key_is_validated():
    assert resolve("pointing").params["target_roll"] == "star_tracker_clear"
    assert resolve("mission").params["target_roll"] == "random"
    with pytest.raises(ConfigError, match="target_roll"):
        resolve("pointing", overrides={"task": {"target_roll": "sideways"}})


def _orbit_scipy(r0, v0, times):
    """Two-body positions (T, 3) [m] at times [s] (scipy DOP853, rtol 1e-12)."""
    def f(_, y):
        r = y[:3]
        return np.concatenate([y[3:], -MU_EARTH_M3_S2 * r / np.linalg.norm(r) ** 3])
    sol = solve_ivp(f, (0.0, times[-1]), np.concatenate([r0, v0]), method="DOP853",
                    t_eval=times, rtol=1e-12, atol=1e-6)
    return sol.y[:3].T


def _clear_by_angles(dcm_ri, dcm_sb, cones, margin_rad, r_t, sun_t, moon_t):
    """(R, T) bool: a head clear at each sample for each attitude dcm_ri (R, 3, 3), from the
    angles (arccos) to the Sun, the Moon and the Earth's limb."""
    bore = np.einsum("rji,hj->rhi", dcm_ri, dcm_sb[:, 2, :])  # (R, H, 3) ECI

    def ang(d):  # (R, H, T) angle between each boresight and d (T, 3)
        d = d / np.linalg.norm(d, axis=1)[:, None]
        return np.arccos(np.clip(np.einsum("rhi,ti->rht", bore, d), -1, 1))
    rho = np.arcsin(R_EARTH_EQ_M / np.linalg.norm(r_t, axis=1))
    ok = ((ang(sun_t - r_t) >= cones[None, :, 0, None] + margin_rad)
          & (ang(moon_t - r_t) >= cones[None, :, 1, None] + margin_rad)
          & (ang(-r_t) - rho >= cones[None, :, 2, None] + margin_rad))
    return ok.any(axis=1)


def test_star_tracker_clear_roll_on_the_evaluation_seeds():
    """Seeds 1000-1099 with target_roll "star_tracker_clear" against "random": episodes whose
    drawn target already keeps a head clear start identically (the choice draws no random
    numbers); every inertial target for which some roll (1-deg search) keeps a head clear over
    the 600-s episode with 4.5 deg to spare (the 5-deg search grid's half-step plus the 2-deg
    margin) gets a roll clear over the episode; none gets worse. Geometry: scipy's two-body
    orbit every 10 s, exclusion from arccos angles. Measured: of the 33 inertial targets, 17
    keep a head clear over the whole episode with the random roll (before), 27 with the
    chosen one (after), which are all 27 for which some roll does; the other 6 look within
    ~30 deg of the zenith at some time, where the Earth's exclusion (93 deg about nadir at
    500 km) covers the whole 65-deg cone of head directions about -z, whatever the roll."""
    spec_c, spec_r = resolve("pointing"), resolve("pointing",
                                                  overrides={"task": {"target_roll": "random"}})
    n = len(SEEDS)
    cores = {}
    for name, spec in (("clear", spec_c), ("random", spec_r)):
        cores[name] = BatchCore(spec, n)
        cores[name].reset_lanes(np.arange(n), SEEDS, [{}] * n)
    cc, cr = cores["clear"], cores["random"]
    h = cc.n_heads
    dcm_sb, cones = cc.st_p.dcm_sb[:h], _cones(cc)[:h]
    times = np.arange(0.0, spec_c.max_episode_s + 1e-9, 10.0)
    rolls = np.radians(np.arange(0.0, 360.0, 1.0))
    rz = Rotation.from_rotvec(np.outer(-rolls, [0.0, 0.0, 1.0])).as_matrix()
    counts = {"random": 0, "clear": 0, "feasible": 0, "inertial": 0}
    for k in range(n):
        q_c, q_r = cc.task[k, K.T_Q_REF:K.T_Q_REF + 4], cr.task[k, K.T_Q_REF:K.T_Q_REF + 4]
        np.testing.assert_array_equal(cc.state.r_i[k], cr.state.r_i[k])
        if cc.task[k, K.T_KIND] != TARGETS["inertial"]:
            np.testing.assert_array_equal(q_c, q_r)
            np.testing.assert_array_equal(cc.state.q_bi[k], cr.state.q_bi[k])
            continue
        counts["inertial"] += 1
        r_t = _orbit_scipy(cc.state.r_i[k], cc.state.v_i[k], times)
        jd = cc.state.epoch_jd_utc[k] + times / DAY_S
        sun_t, moon_t = sun_position_i(jd), moon_position_i(jd)
        ok_r = _clear_by_angles(quat_to_dcm(q_r)[None], dcm_sb, cones, 0.0, r_t, sun_t,
                                moon_t)[0]
        ok_c = _clear_by_angles(quat_to_dcm(q_c)[None], dcm_sb, cones, 0.0, r_t, sun_t,
                                moon_t)[0]
        best = _clear_by_angles(rz @ quat_to_dcm(q_r), dcm_sb, cones, math.radians(4.5), r_t,
                                sun_t, moon_t).all(axis=1).any()
        counts["random"] += bool(ok_r.all())
        counts["clear"] += bool(ok_c.all())
        counts["feasible"] += bool(best)
        assert ok_c.sum() >= ok_r.sum(), k
        if ok_r.all():  # kept as drawn: the same episode
            np.testing.assert_array_equal(q_c, q_r)
            np.testing.assert_array_equal(cc.state.q_bi[k], cr.state.q_bi[k])
        if best:
            assert ok_c.all(), (SEEDS[k], ok_c.mean())
    assert counts["clear"] == counts["feasible"] > counts["random"], counts
