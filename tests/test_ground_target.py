"""CubeSat/GroundTarget-v0: the ground-target geometry of control/targets.py against
independent references (astropy's WGS-84 conversion, the ellipsoid's gradient, finite
differences of the attitude, the LVLH frame), the sampler's pass, the env (single, vector,
lane equivalence, options, config errors) and the GroundTrackPD baseline."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import cubesat_env  # noqa: F401  (registers the ids)
from cubesat_env import orbit
from cubesat_env.config import ConfigError
from cubesat_env.constants import DAY_S, WGS84_A_M, WGS84_F
from cubesat_env.control import targets as T
from cubesat_env.envs import kernels as K
from cubesat_env.frames import eci_to_ecef
from cubesat_env.rotations import quat_angle, quat_error, quat_to_dcm
from cubesat_env.tasks import ENV_ID
from cubesat_env.timescale import gmst_rate_rad_s

EPS = np.finfo(float).eps
JD0 = 2460755.25  # 2025-03-20 18:00 UTC
ID = ENV_ID["ground_target"]


def _sso(nu_rad=0.1):
    return orbit.elements_to_state(WGS84_A_M + 500e3, 0.001, np.radians(97.4), 0.3, 0.2, nu_rad)


# ------------------------------------------------------------------------------ geometry
def test_site_matches_astropy_wgs84_and_the_ellipsoid_normal():
    """ground_site_k: ECEF position vs astropy's EarthLocation (erfa gd2gc, WGS-84) and the up
    vector vs the normalised gradient of x^2/a^2 + y^2/a^2 + z^2/b^2 at the site."""
    coords = pytest.importorskip("astropy.coordinates")
    u = pytest.importorskip("astropy.units")
    rng = np.random.default_rng(7)
    lat = rng.uniform(-np.pi / 2, np.pi / 2, 50)
    lon = rng.uniform(-np.pi, np.pi, 50)
    alt = rng.uniform(-400.0, 8000.0, 50)
    loc = coords.EarthLocation.from_geodetic(lon * u.rad, lat * u.rad, alt * u.m,
                                             ellipsoid="WGS84")
    ref = np.column_stack([loc.x.to_value(u.m), loc.y.to_value(u.m), loc.z.to_value(u.m)])
    b = WGS84_A_M * (1.0 - WGS84_F)
    for k in range(50):
        r_e, up = np.empty(3), np.empty(3)
        T.ground_site_k(lat[k], lon[k], alt[k], r_e, up)
        # a few roundings of |r| ~ 6.4e6 m through the trig: 1e3 eps |r| is ~1.4e-6 m
        assert np.all(np.abs(r_e - ref[k]) <= 1e3 * EPS * WGS84_A_M)
        foot = r_e - alt[k] * up  # the foot point on the ellipsoid
        grad = foot / np.array([WGS84_A_M ** 2, WGS84_A_M ** 2, b ** 2])
        assert np.all(np.abs(up - grad / np.linalg.norm(grad)) <= 100 * EPS)


def test_site_motion_in_eci_is_the_derivative_of_its_position():
    """ground_site_eci_k's velocity and acceleration vs central differences of its position.
    Bounds: truncation h^2/6 |r''' | = h^2/6 w^3 |r|, plus the Julian date's rounding
    (ulp(jd) DAY_S w |r| / h for the velocity, / h^2 for the acceleration)."""
    r_e = np.array([4.0e6, 3.0e6, 3.6e6])
    h = 1.0
    w = float(gmst_rate_rad_s(JD0))
    ulp_t = np.spacing(JD0) * DAY_S  # time quantum of the Julian date [s]

    def site(t):
        r, v, a = np.empty(3), np.empty(3), np.empty(3)
        T.ground_site_eci_k(r_e, JD0 + t / DAY_S, r, v, a)
        return r, v, a

    rn = float(np.linalg.norm(r_e))
    for t in (0.0, 1000.0, 40000.0):
        r, v, a = site(t)
        rp, vp, _ = site(t + h)
        rm, vm, _ = site(t - h)
        v_fd = (rp - rm) / (2 * h)
        a_fd = (vp - vm) / (2 * h)
        assert np.all(np.abs(v - v_fd) <= 2 * (h * h / 6 * w ** 3 * rn + ulp_t * w * rn / h))
        assert np.all(np.abs(a - a_fd) <= 2 * (h * h / 6 * w ** 4 * rn + ulp_t * w * w * rn / h))
        assert abs(np.linalg.norm(v) - w * np.hypot(r[0], r[1])) <= 10 * EPS * w * rn


def _pass(t, lat, lon, r0, v0, axis=(0.0, 0.0, 1.0), secondary=(0.0, 1.0, 0.0)):
    r, v = orbit.kepler_propagate(r0, v0, t)
    return T.ground_target(lat, lon, 0.0, JD0 + np.asarray(t) / DAY_S, r, v, axis, secondary)


def test_target_rate_and_acceleration_match_finite_differences_of_the_attitude():
    """omega_ri against the central difference of the reference DCM along a two-body pass
    ([omega_r x] = -C' C^T), alpha_ri against that of omega_ri. The central difference's
    error is h^2/6 x''' + O(h^4): bounded with |C'''| <= |w|^3 + 3 |w| |alpha| + |alpha'| and
    omega''' = alpha'' (from differences of the analytic alpha), and it falls 4x when h halves
    (second order: a wrong analytic value leaves a constant error, ratio -> 1)."""
    r0, v0 = _sso()
    gen = np.random.default_rng(3)
    lat, lon, _, t_pass, _ = T.sample_ground_target(gen, r0, v0, JD0, (300.0, 300.0),
                                                    (80.0, 80.0))
    ts = t_pass + np.arange(-250.0, 250.0, 10.0)
    g = _pass(ts, lat, lon, r0, v0)
    c = quat_to_dcm(g["q_ri"])
    w_max = np.linalg.norm(g["omega_ri_i"], axis=1).max()
    a_max = np.linalg.norm(g["alpha_ri_i"], axis=1).max()
    # the pass is an overhead-ish one: the rates are large enough to test something
    assert np.degrees(w_max) > 0.5
    errors = []
    for h in (1.0, 0.5):
        gp, gm = _pass(ts + h, lat, lon, r0, v0), _pass(ts - h, lat, lon, r0, v0)
        cp, cm = quat_to_dcm(gp["q_ri"]), quat_to_dcm(gm["q_ri"])
        skew = -np.einsum("nij,nkj->nik", (cp - cm) / (2 * h), c)
        w_fd = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
        a_fd = (gp["omega_ri_i"] - gm["omega_ri_i"]) / (2 * h)
        a_d = np.linalg.norm(gp["alpha_ri_i"] - gm["alpha_ri_i"], axis=1).max() / (2 * h)
        a_dd = np.linalg.norm(gp["alpha_ri_i"] - 2 * g["alpha_ri_i"] + gm["alpha_ri_i"],
                              axis=1).max() / h ** 2
        e_w = np.abs(g["omega_ri_r"] - w_fd).max()
        e_a = np.abs(g["alpha_ri_i"] - a_fd).max()
        assert e_w <= 3 * h * h / 6 * (w_max ** 3 + 3 * w_max * a_max + a_d), h
        assert e_a <= 3 * h * h / 6 * a_dd, h
        errors.append((e_w, e_a))
    for before, after in zip(*errors):
        assert 3.5 <= before / after <= 4.5
    # alpha in reference axes is alpha_ri_i rotated (omega x omega = 0)
    assert np.allclose(g["alpha_ri_r"], np.einsum("nij,nj->ni", c, g["alpha_ri_i"]),
                       rtol=0, atol=10 * EPS * a_max)


def test_instrument_axis_on_the_line_of_sight_and_lvlh_at_nadir():
    """The instrument axis lies on rho; the secondary axis in the plane of rho and the
    negative orbit normal; with the site at nadir the reference is the LVLH nadir target."""
    r0, v0 = _sso()
    rng = np.random.default_rng(4)
    for axis, sec in (((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)), ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0))):
        for _ in range(5):
            lat, lon = rng.uniform(-1.2, 1.2), rng.uniform(-np.pi, np.pi)
            t = rng.uniform(0, 3000)
            r, v = orbit.kepler_propagate(r0, v0, t)
            g = T.ground_target(lat, lon, 0.0, JD0 + t / DAY_S, r, v, axis, sec)
            r_e, up = np.empty(3), np.empty(3)
            T.ground_site_k(lat, lon, 0.0, r_e, up)
            s_i = np.empty(3)
            T.ground_site_eci_k(r_e, JD0 + t / DAY_S, s_i, np.empty(3), np.empty(3))
            rho = s_i - r
            c = quat_to_dcm(g["q_ri"])  # R <- I
            assert np.allclose(c.T @ np.asarray(axis), rho / np.linalg.norm(rho), atol=10 * EPS)
            normal = np.cross(rho, np.cross(v, r))
            assert abs(c.T @ np.asarray(sec) @ normal) <= 100 * EPS * np.linalg.norm(normal)
            assert c.T @ np.asarray(sec) @ np.cross(v, r) > 0  # towards -h, not +h
    r, v = orbit.kepler_propagate(r0, v0, 100.0)
    q, w, a = np.empty(4), np.empty(3), np.empty(3)
    zero = np.zeros(3)
    T.ground_track_target_i_k(-r, zero, zero, np.cross(v, r), np.array([0.0, 0, 1]),
                              np.array([0.0, 1, 0]), q, w, a)
    q_lvlh, _, _ = T.nadir_target(r, v)
    assert quat_angle(quat_error(q, q_lvlh)) <= 100 * EPS


def test_elevation_against_the_ellipsoid_normal_in_ecef():
    """Elevation from ground_target vs one computed in ECEF from the spacecraft's ECEF
    position and the ellipsoid's gradient at the site; visible() thresholds it."""
    r0, v0 = _sso()
    b = WGS84_A_M * (1.0 - WGS84_F)
    ts = np.arange(0.0, 5000.0, 50.0)
    lat, lon = 0.7, 0.4
    g = _pass(ts, lat, lon, r0, v0)
    r, _ = orbit.kepler_propagate(r0, v0, ts)
    r_sc_e = eci_to_ecef(r, JD0 + ts / DAY_S)
    r_e, up = np.empty(3), np.empty(3)
    T.ground_site_k(lat, lon, 0.0, r_e, up)
    n = r_e / np.array([WGS84_A_M ** 2, WGS84_A_M ** 2, b ** 2])
    n /= np.linalg.norm(n)
    d = r_sc_e - r_e
    el = np.arcsin(d @ n / np.linalg.norm(d, axis=1))
    # rounding of |r| ~ 7e6 m positions over ranges >= 500 km: ~1e3 eps relative
    assert np.abs(g["elevation_rad"] - el).max() <= 1e3 * EPS * 7e6 / 5e5
    assert np.array_equal(T.visible(g["elevation_rad"], 10.0), el >= np.radians(10.0))
    # the linear time to closest approach vanishes at the range minimum
    k = int(np.argmin(g["range_m"]))
    assert abs(g["t_closest_s"][k]) <= 50.0


def test_pass_central_angle_gives_the_elevation():
    """Law of cosines: a site at central angle lambda sees a spacecraft at radius r at the
    elevation the angle was computed for."""
    r = WGS84_A_M + 500e3
    for el in np.radians([0.0, 10.0, 30.0, 60.0, 89.0, 90.0]):
        lam = T.pass_central_angle(r, el)
        site = WGS84_A_M * np.array([math.cos(lam), math.sin(lam), 0.0])
        d = np.array([r, 0.0, 0.0]) - site
        el_back = math.asin(d @ site / (np.linalg.norm(d) * WGS84_A_M))
        assert abs(el_back - el) <= 1e3 * EPS


def test_sampler_draws_a_pass_inside_the_episode():
    """Over 20 draws, the realised pass (two-body orbit, rotating Earth) peaks within 1.5 deg of
    the drawn elevation and 15 s of the drawn time, and is visible above 10 deg."""
    for seed in range(20):
        gen = np.random.default_rng(seed)
        r0, v0 = _sso(gen.uniform(0, 2 * np.pi))
        lat, lon, alt, t_pass, el = T.sample_ground_target(gen, r0, v0, JD0, (300.0, 500.0),
                                                           (30.0, 90.0))
        assert 300.0 <= t_pass <= 500.0 and np.radians(30) <= el <= np.radians(90)
        ts = np.arange(0.0, 800.0, 1.0)
        g = _pass(ts, lat, lon, r0, v0)
        k = int(np.argmax(g["elevation_rad"]))
        assert abs(g["elevation_rad"][k] - el) <= np.radians(1.5), seed
        assert abs(ts[k] - t_pass) <= 15.0, seed
        assert T.visible(g["elevation_rad"], 10.0).sum() > 100


def test_ground_target_argument_errors_name_the_argument():
    r0, v0 = _sso()
    with pytest.raises(ValueError, match="lat_rad"):
        T.ground_target(2.0, 0.0, 0.0, JD0, r0, v0)
    with pytest.raises(ValueError, match="parallel"):
        T.ground_target(0.1, 0.0, 0.0, JD0, r0, v0, (0, 0, 1.0), (0, 0, 1.0))
    with pytest.raises(ValueError, match="axis_b"):
        T.ground_target(0.1, 0.0, 0.0, JD0, r0, v0, (0, 0, 2.0))


# ------------------------------------------------------------------------------ env
SHORT = {"task": {"max_episode_s": 60.0, "pass_time_min_s": 30.0, "pass_time_max_s": 50.0}}


def test_env_made_and_stepped_single_and_vector_lanes_equal_single_envs():
    """gym.make / make_vec; observation 16 + W; lane k of a vector env seeded s equals a single
    env seeded s + k, bit for bit, with the ground-target info keys."""
    from cubesat_env.envs import GroundTargetEnv

    env = gym.make(ID)
    assert env.spec.max_episode_steps == 1600
    n_w = env.unwrapped.core.n_wheels
    assert env.observation_space.shape == (16 + n_w,)
    env.close()
    venv = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point",
                        overrides=SHORT)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (20, 3, n_w)).astype(np.float32)
    obs_v, info_v = venv.reset(seed=11)
    seq_v = [obs_v]
    for a in actions:
        obs_v, r, te, tr, info_v = venv.step(a)
        seq_v.append(obs_v)
    for k in range(3):
        single = GroundTargetEnv(overrides=SHORT)
        obs, info = single.reset(seed=11 + k)
        assert np.array_equal(obs, seq_v[0][k])
        for j, a in enumerate(actions):
            obs, r, te, tr, info = single.step(a[k])
            assert np.array_equal(obs, seq_v[j + 1][k]), (k, j)
        for key in ("elevation_deg", "target_visible", "range_m", "t_closest_s", "att_err_deg"):
            assert info[key] == info_v[key][k], key
        assert np.array_equal(info["site_lat_lon_deg_alt_m"], info_v["site_lat_lon_deg_alt_m"][k])
        assert info["target"] == "ground"
    venv.close()


def test_env_geometry_and_reward_follow_the_site():
    """A site given by reset option: the info's elevation is the geometry's at the lane's
    state; the state term is the error term while visible and hidden_error_weight of it
    while not; success flags once the error has been below the threshold for the dwell."""
    from cubesat_env.envs import GroundTargetEnv

    env = GroundTargetEnv(observation_source="truth", overrides=SHORT)
    _, info = env.reset(seed=2)
    lat, lon, alt = np.radians(info["site_lat_lon_deg_alt_m"][:2]).tolist() + [0.0]
    env.reset(seed=2, options={"site_lla": [lat, lon, alt]})
    obs, r, te, tr, info = env.step(np.zeros(env.action_space.shape, np.float32))
    core = env.core
    g = T.ground_target(lat, lon, alt, core.state.epoch_jd_utc[0] + core.state.t_s[0] / DAY_S,
                        core.state.r_i[0], core.state.v_i[0])
    assert abs(info["elevation_deg"] - np.degrees(g["elevation_rad"])) <= 1e-9
    assert abs(info["range_m"] - g["range_m"]) <= 1e-6
    q_ri = core.task[0, K.T_Q_REF:K.T_Q_REF + 4]
    assert quat_angle(quat_error(q_ri, g["q_ri"])) <= 1e-12
    err = np.radians(info["att_err_deg"])
    w = 1.0 if info["target_visible"] else env.task_spec.params["hidden_error_weight"]
    assert math.isclose(info["reward_terms"]["state"], -err / np.pi * 0.5 / 10.0 * w,
                        rel_tol=1e-12)
    assert obs[-3] == (1.0 if info["target_visible"] else 0.0)


@pytest.mark.parametrize("override, key", [
    ({"pass_time_max_s": 900.0}, "pass_time_max_s"),
    ({"pass_time_min_s": 450.0, "pass_time_max_s": 400.0}, "pass_time_min_s"),
    ({"peak_elevation_min_deg": 5.0}, "peak_elevation_min_deg"),
    ({"secondary_axis_b": [0.0, 0.0, 2.0]}, "secondary_axis_b"),
    ({"instrument_axis_b": [0.0, 0.0, 0.0]}, "instrument_axis_b"),
    ({"min_elevation_deg": -1.0}, "min_elevation_deg"),
    ({"targets": ["nadir"]}, "targets"),
])
def test_config_errors_name_the_key(override, key):
    from cubesat_env.envs.spec import resolve

    with pytest.raises(ConfigError, match=key):
        resolve("ground_target", overrides={"task": override})


def test_reset_option_errors_name_the_option():
    from cubesat_env.envs import GroundTargetEnv

    env = GroundTargetEnv(overrides=SHORT)
    with pytest.raises(ValueError, match="site_lla"):
        env.reset(seed=0, options={"site_lla": [2.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match="target"):
        env.reset(seed=0, options={"target": "nadir"})
    with pytest.raises(ValueError, match="q_ri"):
        env.reset(seed=0, options={"q_ri": [1.0, 0, 0, 0]})


# ------------------------------------------------------------------------------ baseline
def test_ground_track_pd_tracks_within_the_threshold():
    """GroundTrackPD on three seeds, MEKF in the loop: success on each, and the true tracking
    error while visible (after the success dwell began) below success_error_deg."""
    from agents.baselines import GroundTrackPD

    venv = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point")
    spec = venv.unwrapped.task_spec if hasattr(venv.unwrapped, "task_spec") else venv.task_spec
    agent = GroundTrackPD(spec)
    obs, info = venv.reset(seed=1000)
    thr = spec.params["success_error_deg"]
    errs: list[list[float]] = [[], [], []]
    ok = np.zeros(3, bool)
    done = np.zeros(3, bool)
    while not done.all():
        action, _ = agent.predict(obs)
        obs, r, te, tr, info = venv.step(action)
        for k in range(3):
            if not done[k] and info["target_visible"][k] and ok[k]:
                errs[k].append(info["att_err_deg"][k])
        ok |= info["success"] & ~done
        done |= te | tr
    assert ok.all()
    for k in range(3):
        assert np.percentile(errs[k], 95) < thr, k
    venv.close()
