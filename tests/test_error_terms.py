"""The pointing tasks' error-shaping terms (cubesat_env/envs/error_terms.py): the log-error
reward term and the amplified clipped error fields of the observation, against their formulas
evaluated independently from the true and observed state; weight 0 / features off remove them
exactly; their keys are validated."""

import numpy as np
import pytest

from cubesat_env.config import ConfigError
from cubesat_env.envs import MissionEnv, PointingEnv, PointingVectorEnv

EPS = np.finfo(np.float64).eps
Q_RI = np.array([1.0, 0.0, 0.0, 0.0])


def _quat_mul(a, b):
    a0, av, b0, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)])


def _error_angle_deg(q_bi, q_ri):
    """Angle of q_br = conj(q_ri) x q_bi [deg] (atan2 form: well conditioned near zero)."""
    q = _quat_mul(np.array([q_ri[0], *(-np.asarray(q_ri[1:]))]), q_bi)
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(q[1:]), abs(q[0])))


def _small_rotation(angle_deg, axis):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    h = np.radians(angle_deg) / 2.0
    return np.array([np.cos(h), *(np.sin(h) * axis)])


def _env(**task):
    return PointingEnv(observation_source="truth", overrides={"task": task})


@pytest.mark.parametrize("angle_deg", [0.002, 0.3, 20.0])
def test_log_error_term_equals_its_formula_on_a_constructed_state(angle_deg):
    w, floor = 0.05, 0.003
    env = _env(reward_log_error_weight=w, reward_log_error_floor_deg=floor)
    env.reset(seed=3, options={"target": "inertial", "q_ri": Q_RI,
                               "q_bi": _small_rotation(angle_deg, [1, -2, 0.5]),
                               "omega_bi_b": [0.0, 0.0, 0.0]})
    for _ in range(3):
        _, reward, _, _, info = env.step(np.zeros(3, np.float32))
        terms = info["reward_terms"]
        err = _error_angle_deg(info["q_bi"], info["q_ri"])  # independent of the kernel
        expected = -w * np.log10(err + floor) * env.task_spec.control_period_s / 10.0
        # d(term)/d(err) = w period / (10 ln10 (err + floor)); err to ~4 eps rad (atan2 form)
        tol = w * 0.5 / 10.0 / np.log(10) / (err + floor) * np.degrees(8 * EPS) + 4 * EPS
        assert abs(terms["log_error"] - expected) <= tol
        # the reward is the sum of the named terms (the kernel's three, then this one)
        assert reward == (terms["state"] + terms["effort"] + terms["terminal"]) + \
            terms["log_error"]
    assert abs(info["att_err_deg"] - err) <= np.degrees(8 * EPS) + 4 * EPS * err


def test_log_error_term_joins_the_episode_return_and_is_zero_at_reset():
    venv = PointingVectorEnv(3, overrides={"task": {"max_episode_s": 5.0}})
    _, info = venv.reset(seed=11)
    assert np.all(info["reward_terms"]["log_error"] == 0.0)
    total, magnitude = np.zeros(3), np.zeros(3)
    for _ in range(4):
        _, r, _, _, info = venv.step(np.zeros((3, 3), np.float32))
        t = info["reward_terms"]
        total += r
        magnitude += np.abs(r) + np.abs(t["log_error"])
        assert np.all(t["log_error"] != 0.0)
    # the return adds the kernel's sum and the term separately: rounding of 2 adds per step
    assert np.all(np.abs(venv.core.episode_return - total) <= 2 * EPS * magnitude)


def test_error_features_equal_the_clip_formula():
    g_q, g_w = 150.0, 7.0
    env = _env(obs_attitude_error_gain=g_q, obs_rate_error_gain_s_deg=g_w,
               rate_scale_deg_s=2.0)
    n_w = env.core.n_wheels
    kd = 10 + n_w
    assert env.observation_space.shape == (kd + 6,)
    # small error and rate: the fields are not clipped; then a large one: clipped at +-1
    for angle_deg, rate_deg_s in ((0.1, 0.02), (30.0, 0.5)):
        q_bi = _small_rotation(angle_deg, [0.3, 1.0, -0.7])
        omega = np.radians(rate_deg_s) * np.array([0.6, -0.8, 0.0])
        obs, info = env.reset(seed=5, options={"target": "inertial", "q_ri": Q_RI,
                                               "q_bi": q_bi, "omega_bi_b": omega})
        for _ in range(2):
            # exactly the formula on the observation's own columns
            q_v, w_err = obs[1:4], obs[4:7]
            np.testing.assert_array_equal(obs[kd:kd + 3],
                                          np.clip(q_v * np.float32(g_q), -1, 1))
            np.testing.assert_array_equal(obs[kd + 3:], np.clip(w_err * np.float32(g_w * 2.0),
                                                                -1, 1))
            # and against the true state (truth source, inertial target: q_br = q_bi, the
            # target rate 0): float32 storage of the observation (2^-24 relative)
            q = info["q_bi"] * np.sign(info["q_bi"][0])
            w_deg = np.degrees(info["omega_bi_b"])
            # unclipped fields are <= 1: two float32 roundings (the stored column, the
            # product) of 2^-24 relative each
            tol = 2.0 ** -22
            np.testing.assert_allclose(obs[kd:kd + 3], np.clip(g_q * q[1:], -1, 1), rtol=0,
                                       atol=tol)
            np.testing.assert_allclose(obs[kd + 3:], np.clip(g_w * w_deg, -1, 1), rtol=0,
                                       atol=tol)
            obs, _, _, _, info = env.step(np.zeros(n_w, np.float32))
        if angle_deg > 1.0:
            assert np.max(np.abs(obs[kd:kd + 3])) == 1.0


def test_weight_zero_and_features_off_remove_the_terms_exactly():
    on = _env()
    off = _env(reward_log_error_weight=0.0, obs_error_features=False)
    kd = 10 + on.core.n_wheels
    assert off.observation_space.shape == (kd,) and on.observation_space.shape == (kd + 6,)
    o_on, _ = on.reset(seed=21)
    o_off, _ = off.reset(seed=21)
    rng = np.random.default_rng(0)
    for _ in range(20):
        np.testing.assert_array_equal(o_on[:kd], o_off)
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        o_on, r_on, *_, i_on = on.step(a)
        o_off, r_off, *_, i_off = off.step(a)
        t = i_off["reward_terms"]
        assert t["log_error"] == 0.0
        assert r_off == t["state"] + t["effort"] + t["terminal"]  # the kernel's sum, unchanged
        assert r_on == r_off + i_on["reward_terms"]["log_error"]
        np.testing.assert_array_equal(i_on["q_bi"], i_off["q_bi"])  # the physics is untouched


def test_mission_keeps_its_observation_unless_asked():
    env = MissionEnv()
    n = 20 + env.core.n_wheels
    assert env.observation_space.shape == (n,)
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert info["reward_terms"]["log_error"] == 0.0
    on = MissionEnv(overrides={"task": {"obs_error_features": True}})
    obs, _ = on.reset(seed=1)
    assert obs.shape == (n + 6,)
    np.testing.assert_array_equal(obs[n:n + 3], np.clip(obs[1:4] * np.float32(200.0), -1, 1))


@pytest.mark.parametrize("key,value", [
    ("reward_log_error_weight", -0.1), ("reward_log_error_weight", 11.0),
    ("reward_log_error_floor_deg", 0.0), ("obs_attitude_error_gain", 0.0),
    ("obs_rate_error_gain_s_deg", -1.0), ("obs_error_features", "yes"),
    ("reward_log_error_weight", "0.1")])
def test_error_term_keys_are_validated(key, value):
    # the weight's old key is an alias of task.reward.log_error: the error names the term
    name = "reward.log_error" if key == "reward_log_error_weight" else key
    with pytest.raises(ConfigError, match=name):
        PointingEnv(overrides={"task": {key: value}})


def test_compiled_passes_equal_the_numpy_functions_bit_for_bit():
    """BatchCore's per-step passes (observation_with_features_k, add_log_error_k) against the
    numpy definitions (error_features, log_error_term) on random rows, saturating values, a
    NaN and a lane whose physics failed (its term 0)."""
    from cubesat_env.envs import error_terms as et

    rng = np.random.default_rng(5)
    n, d = 9, 13
    raw = rng.normal(0.0, 0.01, (n, d)).astype(np.float32)
    raw[0, 1:7] = [0.5, -0.5, 1e-6, 2.0, -3.0, 0.0]  # saturated both ways, tiny, zero
    raw[1, 2] = np.nan
    g_q, g_w, scale = 200.0, 10.0, 0.7
    want = np.empty((n, 6), dtype=np.float32)
    et.error_features(raw, g_q, g_w, scale, want)
    obs = np.full((n, d + 6 + 2), 7.0, dtype=np.float32)  # two columns after: untouched
    et.observation_with_features_k(raw, np.float32(g_q), np.float32(g_w * scale), obs)
    np.testing.assert_array_equal(obs[:, :d], raw)
    np.testing.assert_array_equal(obs[:, d:d + 6], want)  # NaN == NaN here
    assert np.all(obs[:, d + 6:] == 7.0)

    err = np.abs(rng.normal(0.0, 0.01, n))
    err[2] = 0.0
    ok = np.ones(n, dtype=np.bool_)
    ok[3] = False
    w, floor, period = 0.02, 0.005, 0.5
    want_term = np.empty(n)
    et.log_error_term(err, w, floor, period, want_term)
    want_term[~ok] = 0.0
    reward, stats = rng.normal(size=n), rng.normal(size=(n, 2))
    want_reward, want_ret = reward + want_term, stats[:, 0] + want_term
    out = np.empty(n)
    et.add_log_error_k(err, ok, -w * period / 10.0, floor, out, reward, stats)
    np.testing.assert_array_equal(out, want_term)
    np.testing.assert_array_equal(reward, want_reward)
    np.testing.assert_array_equal(stats[:, 0], want_ret)
