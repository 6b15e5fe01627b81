"""Gymnasium/SB3 conformance, determinism, lane equivalence and input validation of the envs."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import cubesat_env  # noqa: F401  (registers the ids)
from cubesat_env.config import ConfigError
from cubesat_env.envs import (
    DetumbleEnv,
    DetumbleVectorEnv,
    MissionEnv,
    PointingEnv,
    PointingVectorEnv,
)
from cubesat_env.tasks import ENV_ID, ENV_IDS, TASKS

IDS = list(ENV_IDS)  # every registered task (cubesat_env.tasks)
SINGLE = {t.env_id: t.front_end() for t in TASKS.values()}
VECTOR = {t.env_id: t.front_end(vector=True) for t in TASKS.values()}
SHORT = {"task": {"max_episode_s": 20.0}}


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_without_warnings(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(SINGLE[env_id](), warn=True)


def rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, te, tr, info = env.step(a)
        out.append(np.concatenate([obs, [r, te, tr]]))
        if te or tr:
            break
    return np.concatenate(out), info


@pytest.mark.parametrize("env_id", IDS)
def test_determinism_under_a_fixed_seed(env_id):
    rng = np.random.default_rng(0)
    env = SINGLE[env_id]()
    actions = rng.uniform(-1, 1, (30, env.action_space.shape[0]))
    a, info_a = rollout(env, 123, actions)
    b, info_b = rollout(SINGLE[env_id](), 123, actions)
    assert np.array_equal(a, b)
    assert np.array_equal(info_a["q_bi"], info_b["q_bi"])
    c, _ = rollout(env, 124, actions)
    assert not np.array_equal(a[: len(c)], c[: len(a)])


@pytest.mark.parametrize("env_id", IDS)
def test_vector_and_sb3_lanes_equal_the_single_env(env_id):
    n, seed, steps = 3, 7, 25
    rng = np.random.default_rng(1)
    venv = VECTOR[env_id](num_envs=n)
    act = 0.1 * rng.uniform(-1, 1, (steps, n, venv.single_action_space.shape[0]))
    obs_v, _ = venv.reset(seed=seed)
    traj_v = [obs_v]
    for t in range(steps):
        o, r, te, tr, _ = venv.step(act[t])
        traj_v.append(o)
    traj_v = np.stack(traj_v)
    for k in range(n):
        env = SINGLE[env_id]()
        o, _ = env.reset(seed=seed + k)
        single = [o]
        for t in range(steps):
            o, *_ = env.step(act[t, k])
            single.append(o)
        assert np.array_equal(np.stack(single), traj_v[:, k]), f"lane {k}"
    pytest.importorskip("stable_baselines3")
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    sb3 = CubeSatSB3VecEnv(env_id, num_envs=n, seed=seed)
    traj_s = [sb3.reset()]
    for t in range(steps):
        o, *_ = sb3.step(act[t])
        traj_s.append(o)
    assert np.array_equal(np.stack(traj_s), traj_v)


def test_vector_env_next_step_autoreset():
    venv = DetumbleVectorEnv(num_envs=2, overrides=SHORT)  # 20 s episodes of 1 s steps
    obs, _ = venv.reset(seed=3)
    zero = np.zeros((2, 3))
    for _ in range(19):
        obs, r, te, tr, _ = venv.step(zero)
        assert not (te | tr).any()
    obs, r, te, tr, info = venv.step(zero)
    assert tr.all() and not te.any()
    obs2, r2, te2, tr2, info2 = venv.step(zero)
    assert np.all(r2 == 0.0) and not (te2 | tr2).any()
    assert np.all(info2["t_s"] == 0.0)  # fresh episodes


def test_sb3_adapter_reports_terminal_observation_and_truncation():
    pytest.importorskip("stable_baselines3")
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    env = CubeSatSB3VecEnv(ENV_ID["detumble"], num_envs=2, seed=0, overrides=SHORT)
    env.reset()
    for _ in range(19):
        _, _, dones, _ = env.step(np.zeros((2, 3)))
        assert not dones.any()
    obs, rewards, dones, infos = env.step(np.zeros((2, 3)))
    assert dones.all()
    assert all(i["TimeLimit.truncated"] for i in infos)
    assert all(i["terminal_observation"].shape == (9,) for i in infos)
    assert all(i["episode"]["l"] == 20 for i in infos)


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [0, 0], [[0, 0, 0]], "abc", [np.inf, 0, 0]])
def test_bad_actions_raise_value_error(bad):
    env = DetumbleEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must"):
        env.step(bad)


@pytest.mark.parametrize("env_id", IDS)
def test_a_non_finite_action_moves_nothing(env_id):
    """The step kernel checks the actions before anything moves: after a ValueError for a NaN
    in one lane, every lane's state and random streams are as before, and the next valid step
    equals that of an env that never saw the NaN (vector env, serial and parallel kernels)."""
    for n in (3, 70):
        a_env, b_env = VECTOR[env_id](num_envs=n), VECTOR[env_id](num_envs=n)
        a_env.reset(seed=5)
        b_env.reset(seed=5)
        act = np.full((n, a_env.single_action_space.shape[0]), 0.3)
        a_env.step(act)
        b_env.step(act)
        before = [x.copy() for x in (*a_env.core.state, a_env.core.rng, a_env.core.q_hat)]
        bad = act.copy()
        bad[n - 1, 0] = np.nan
        with pytest.raises(ValueError, match="action must be finite"):
            a_env.step(bad)
        after = (*a_env.core.state, a_env.core.rng, a_env.core.q_hat)
        assert all(np.array_equal(x, y) for x, y in zip(before, after, strict=True))
        obs_a, *_ = a_env.step(act)
        obs_b, *_ = b_env.step(act)
        assert np.array_equal(obs_a, obs_b)


def test_out_of_range_actions_are_clipped():
    a, _ = rollout(DetumbleEnv(), 5, [[5.0, -3.0, 0.5]] * 5)
    b, _ = rollout(DetumbleEnv(), 5, [[1.0, -1.0, 0.5]] * 5)
    assert np.array_equal(a, b)


def test_reset_options_set_the_initial_state():
    env = PointingEnv(observation_source="truth")
    q = np.array([0.5, 0.5, 0.5, 0.5])
    obs, info = env.reset(seed=0, options={"q_bi": q, "omega_bi_b": [0.0, 0.0, 0.0],
                                           "target": "inertial", "q_ri": q,
                                           "wheel_rate_rad_s": [10.0, -20.0, 30.0]})
    assert np.allclose(info["q_bi"], q) and info["att_err_deg"] < 1e-6
    assert np.allclose(obs[:4], [1, 0, 0, 0], atol=1e-6)
    assert np.allclose(info["wheel_rate_rad_s"], [10, -20, 30])
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(options={"q_ib": q})
    with pytest.raises(ValueError, match="omega_bi_b must be"):
        env.reset(options={"omega_bi_b": [np.nan, 0, 0]})


def test_config_errors_name_file_key_and_range():
    with pytest.raises(ConfigError, match=r"spacecraft\.mass_kg: = -1 is outside"):
        DetumbleEnv(overrides={"spacecraft": {"mass_kg": -1}})
    with pytest.raises(ConfigError, match="triangle inequality"):
        DetumbleEnv(overrides={"spacecraft": {"inertia_kgm2": [0.01, 0.01, 0.05]}})
    with pytest.raises(ConfigError, match=r"3U\.yaml: spacecraft: unknown key\(s\) \['mas_kg'\]"):
        DetumbleEnv(overrides={"spacecraft": {"mas_kg": 4.0}})
    with pytest.raises(ConfigError, match=r"detumble\.yaml: task\.physics_dt_s: must divide"):
        DetumbleEnv(overrides={"task": {"physics_dt_s": 0.3}})
    with pytest.raises(ConfigError, match=r"spacecraft\.sensors\.gyro: .*period_s"):
        DetumbleEnv(overrides={"spacecraft": {"sensors": {"gyro": {"period_s": -1.0}}}})
    with pytest.raises(ConfigError, match="known names"):
        DetumbleEnv(spacecraft="2U")
    with pytest.raises(ConfigError, match="observation_source"):
        DetumbleEnv(observation_source="oracle")
    # the kernels' stack scratch holds at most 8 wheels and 8 coils
    nine = [[np.cos(k) / np.sqrt(2), np.sin(k) / np.sqrt(2), np.sqrt(0.5)] for k in range(9)]
    with pytest.raises(ConfigError, match=r"3U\.yaml: spacecraft\.reaction_wheels\.axes_b: 9 "
                                          "wheels; the task kernels take 1 to 8"):
        PointingEnv(overrides={"spacecraft": {"reaction_wheels": {"axes_b": nine}}})


def test_rate_feedback_detumbles_through_the_env():
    """Closed loop through the env API: the rate B-dot law on the observation, m = k omega x B
    (seed eq 68; then omega . (m x B) = -k |omega x B|^2 <= 0), drives the true rate from
    ~10 deg/s below 2 deg/s within two orbits at 500 km."""
    env = DetumbleEnv(observation_source="sensors")
    obs, info = env.reset(seed=11, options={"omega_bi_b": np.radians([6.0, -5.0, 6.0])})
    w0 = info["rate_deg_s"]
    for _ in range(11000):
        b, w = obs[:3], obs[3:6]
        m = np.cross(w, b)
        a = m / (np.abs(m).max() + 1e-12)
        obs, r, te, tr, info = env.step(a)
        if te or tr:
            break
    assert w0 > 9.0
    assert info["rate_deg_s"] < 2.0, info["rate_deg_s"]


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_uses_the_native_vector_env(env_id):
    venv = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(venv, VECTOR[env_id])
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (4, venv.single_observation_space.shape[0])
    assert venv.observation_space.contains(obs)


def test_domain_randomisation_of_inertia_and_sensor_noise():
    over = {"task": {"randomize_inertia_fraction": 0.2, "randomize_sensor_noise_fraction": 0.5}}
    venv = PointingVectorEnv(num_envs=64, overrides=over)
    venv.reset(seed=0)
    core = venv.core
    j0 = core.spec.spacecraft.inertia_b
    eig = np.linalg.eigvalsh(core.params.inertia_b)
    ratio = eig / np.linalg.eigvalsh(j0)
    assert np.all((ratio > 0.8 - 1e-12) & (ratio < 1.2 + 1e-12)) and ratio.std() > 0.05
    assert np.all(eig[:, 0] + eig[:, 1] >= eig[:, 2])  # physical bodies only
    sv = core.gyro_p.sigma_v_rad_per_sqrt_s[:, 0] / 1e-4
    assert np.all((sv >= 0.5) & (sv <= 1.5)) and sv.std() > 0.1
    # nominal unless asked, and the same draw for the same seed
    plain = PointingVectorEnv(num_envs=4)
    plain.reset(seed=0)
    assert np.array_equal(plain.core.params.inertia_b[0], j0)
    again = PointingVectorEnv(num_envs=64, overrides=over)
    again.reset(seed=0)
    assert np.array_equal(again.core.params.inertia_b, core.params.inertia_b)


def test_info_rows_equal_the_state_arrays():
    """info is built from the kernels' info rows: it must equal the state it describes."""
    for env in (PointingEnv(), DetumbleEnv()):
        env.reset(seed=3)
        for _ in range(5):
            _, _, _, _, info = env.step(env.action_space.sample() * 0.3)
        c = env.core
        assert info["t_s"] == c.state.t_s[0]
        np.testing.assert_array_equal(info["q_bi"], c.state.q_bi[0])
        np.testing.assert_array_equal(info["omega_bi_b"], c.state.omega_bi_b[0])
        np.testing.assert_array_equal(info["wheel_rate_rad_s"], c.state.wheel_rate[0])
        np.testing.assert_array_equal(info["r_i"], c.state.r_i[0])
        np.testing.assert_array_equal(info["mag_b_t"], c.out.mag_b[0])
        assert info["rate_deg_s"] == pytest.approx(np.degrees(np.linalg.norm(
            c.state.omega_bi_b[0])), rel=1e-14)
        assert abs(np.linalg.norm(info["sun_hat_b"]) - 1.0) < 1e-12
        assert c.episode_steps[0] == 5
        # the info dict owns its arrays (a later step does not change it)
        q = info["q_bi"].copy()
        env.step(env.action_space.sample())
        np.testing.assert_array_equal(info["q_bi"], q)


def test_star_tracker_heads_from_a_list_and_their_errors():
    env = PointingEnv(observation_source="estimate")
    assert env.core.n_heads == 2  # the 3U default carries two heads
    env.reset(seed=0)
    fixes = [env.step(np.zeros(3))[4]["star_tracker_fixes"] for _ in range(20)]
    assert set(fixes) <= {0, 1, 2}
    one = PointingEnv(overrides={"spacecraft": {"sensors": {"star_tracker": [
        {"period_s": 0.2}]}}})  # a list replaces the list of heads
    assert one.core.n_heads == 1
    with pytest.raises(ConfigError, match=r"3U.yaml: spacecraft.sensors.star_tracker\[1\].*"
                                          "sigma_cross_rad"):
        PointingEnv(overrides={"spacecraft": {"sensors": {"star_tracker": [
            {"period_s": 0.2}, {"sigma_cross_rad": -1.0}]}}})
    with pytest.raises(ConfigError, match="1 to 4 heads"):
        PointingEnv(overrides={"spacecraft": {"sensors": {"star_tracker": []}}})


def test_detumble_estimate_removes_the_gyro_bias():
    """The detumble MEKF (gyro + magnetometer) estimates the gyro bias while tumbling: after
    20 min its rate error is well below the raw gyro's (turn-on bias 1e-3 rad/s = 0.057 deg/s
    per axis, 1 sigma)."""
    venv = DetumbleVectorEnv(num_envs=16, observation_source="estimate")
    venv.reset(seed=5)
    for _ in range(1200):
        venv.step(np.zeros((16, 3)))
    c = venv.core
    est = np.degrees(np.linalg.norm(c.gyro_out - c.beta_hat - c.state.omega_bi_b, axis=1))
    raw = np.degrees(np.linalg.norm(c.gyro_out - c.state.omega_bi_b, axis=1))
    np.testing.assert_allclose(c.inf[:, 28], est, rtol=1e-12)  # info column I_EST_RATE_ERR
    assert np.median(raw) > 0.04
    assert np.median(est) < 0.25 * np.median(raw), (np.median(est), np.median(raw))


def test_wheel_momentum_saturation_ends_the_episode_as_a_failure():
    """A wheel held within 1 % of its speed limit for failure_wheel_saturated_s ends the
    episode with -1."""
    env = PointingEnv(observation_source="truth",
                      overrides={"task": {"failure_wheel_saturated_s": 5.0}})
    w_max = float(np.max(env.task_spec.spacecraft.wheels.max_speed_rad_s))
    env.reset(seed=1, options={"wheel_rate_rad_s": [w_max * 0.999, 0.0, 0.0],
                               "omega_bi_b": [0.0, 0.0, 0.0]})
    steps, terminated = 0, False
    while not terminated and steps < 100:
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0, 0.0]))
        steps += 1
    assert terminated and info["reward_terms"]["terminal"] == -1.0
    assert not info["success"]
    # saturated from (about) the first step: 5 s at 0.5 s per step
    assert 10 <= steps <= 14, steps


def test_a_star_tracker_key_override_applies_to_every_head():
    """A mapping override onto the 3U's list of heads merges into each head (boresights kept)."""
    env = PointingEnv(overrides={"spacecraft": {"sensors": {"star_tracker": {
        "sigma_cross_rad": 2e-5}}}})
    base = PointingEnv()
    assert env.core.n_heads == 2
    np.testing.assert_array_equal(env.core.st_p.dcm_sb, base.core.st_p.dcm_sb)
    np.testing.assert_array_equal(env.core.st_p.sigma_cross_rad, [2e-5, 2e-5])


def test_initial_knowledge_is_one_degree_off_the_truth():
    """The detumble MEKF starts at the deployer's attitude, 1 deg (1 sigma) per axis off the
    truth: over 200 lanes the squared error angle averages 3 deg^2 (chi-square, 3 dof; the
    mean of 200 draws is within +-20 % at > 99.5 %)."""
    from cubesat_env.rotations import quat_angle, quat_error

    venv = DetumbleVectorEnv(num_envs=200, observation_source="estimate")
    venv.reset(seed=11)
    c = venv.core
    err = np.degrees(quat_angle(quat_error(c.q_hat, c.state.q_bi)))
    assert 0.8 * 3.0 < np.mean(err ** 2) < 1.2 * 3.0, np.mean(err ** 2)


@pytest.mark.parametrize("env_id", IDS)
def test_parallel_chunks_equal_the_single_env(env_id):
    """From 64 lanes the step runs chunks of lanes on both cores: lanes in the first, a middle
    and the last (partial) chunk equal single envs seeded s + k, bit for bit."""
    n, seed, steps = 70, 3, 6
    rng = np.random.default_rng(2)
    venv = VECTOR[env_id](num_envs=n)
    assert venv.core.parallel
    act = 0.2 * rng.uniform(-1, 1, (steps, n, venv.single_action_space.shape[0]))
    venv.reset(seed=seed)
    for t in range(steps):
        obs_v, *_ = venv.step(act[t])
    for k in (0, 33, 69):
        env = SINGLE[env_id]()
        env.reset(seed=seed + k)
        for t in range(steps):
            o, *_ = env.step(act[t, k])
        assert np.array_equal(o, obs_v[k]), f"lane {k}"


def test_mission_observation_and_actions():
    """The mission task: action = [wheels (W), coils (K)]; the observation appends the measured
    field, its finite difference, the Sun unit vector in body axes and the illuminated fraction."""
    env = MissionEnv(observation_source="truth")
    w, k = env.core.n_wheels, env.core.m_coil.shape[1]
    assert env.action_space.shape == (w + k,) and env.observation_space.shape == (20 + w,)
    obs, info = env.reset(seed=2)
    assert info["rate_deg_s"] > 4.9  # tumbling at separation
    obs, *_, info = env.step(np.r_[np.zeros(w), np.ones(k)])
    base = 10 + w
    c = env.core
    np.testing.assert_allclose(obs[base:base + 3], c.out.mag_b[0] / 5e-5, rtol=1e-6)
    from cubesat_env.rotations import quat_rotate

    s_b = quat_rotate(c.state.q_bi[0], c.state.sun_i[0] - c.state.r_i[0])
    np.testing.assert_allclose(obs[base + 6:base + 9], s_b / np.linalg.norm(s_b), atol=1e-6)
    assert obs[base + 9] == pytest.approx(info["sun_fraction"])
    # full positive coil command: the period-mean dipole is at the limit (coil lag 0.02 s)
    m_max = np.asarray(env.task_spec.spacecraft.magnetorquers.dipole_limit_am2)
    np.testing.assert_allclose(info["dipole_b_am2"], m_max * np.ones(3), rtol=0.05)


def test_pointing_targets_at_reset_are_the_episode_targets():
    """The target drawn at reset is the one the first step tracks (the sun target used to be
    built from the previous episode's Sun, i.e. none at the first reset, and jumped by
    80-170 deg at the first step): over 60 lanes of every kind, the initial true error is
    within initial_error_max_deg and the target then moves by no more than its own motion
    (nadir: the orbit rate, 0.063 deg/s x 0.5 s; sun: the target's secondary axis is the
    osculating orbit normal (control/targets.py), which J2's out-of-plane acceleration turns at
    ~a_J2 / v ~ 1.3e-6 rad/s, amplified by 1 / sin(Sun, normal) in the TRIAD: ~1e-4 deg per
    step measured, bound 1e-3 deg, five orders below the old bug's 80 deg)."""
    from cubesat_env.envs import kernels as K
    from cubesat_env.envs.spec import TARGET_KINDS
    from cubesat_env.rotations import quat_angle, quat_error

    n = 60
    venv = PointingVectorEnv(num_envs=n)
    _, info = venv.reset(seed=500)
    core = venv.core
    kind = core.task[:, K.T_KIND].astype(int)
    q_ref0 = core.task[:, K.T_Q_REF:K.T_Q_REF + 4].copy()
    max_err = venv.task_spec.params["initial_error_max_deg"]
    assert np.all(info["att_err_deg"] <= max_err + 1e-9)
    venv.step(np.zeros((n, core.act_dim), np.float32))
    jump_deg = np.degrees(quat_angle(quat_error(core.task[:, K.T_Q_REF:K.T_Q_REF + 4], q_ref0)))
    bound = {"inertial": 1e-12, "nadir": 0.04, "sun": 1e-3}
    for k, name in enumerate(TARGET_KINDS):
        assert (kind == k).sum() >= 10, name
        assert jump_deg[kind == k].max() < bound[name], name
