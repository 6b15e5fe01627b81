"""agents.rollout: whole episodes of one env stacked into arrays."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cubesat_env  # noqa: F401
from agents.baselines import BDotAgent, QuaternionPDAgent
from agents.rollout import collect_episode, collect_episodes, flatten_info, make_agent
from cubesat_env.envs.spec import TARGET_KINDS
from cubesat_env.tasks import ENV_ID

N_STEPS = 50


@pytest.fixture(scope="module")
def pointing_env():
    env = gym.make(ENV_ID["pointing"])
    yield env
    env.close()


@pytest.fixture(scope="module")
def pointing(pointing_env):
    agent = QuaternionPDAgent(pointing_env.unwrapped.task_spec)
    return collect_episode(pointing_env, agent, seed=3, max_steps=N_STEPS)


@pytest.fixture(scope="module")
def detumble():
    return collect_episodes(ENV_ID["detumble"], BDotAgent, [5], max_steps=N_STEPS)[0]


def _arrays(rollout):
    return {k: v for k, v in rollout.items() if k != "meta"}


def test_shapes_and_meta(pointing, pointing_env):
    core = pointing_env.unwrapped.core
    n = N_STEPS + 1
    assert pointing["obs"].shape == (n, core.obs_dim)
    assert pointing["action"].shape == (n, core.act_dim)
    assert pointing["reward"].shape == (n,)
    assert pointing["t_s"].shape == (n,)
    assert pointing["q_bi"].shape == (n, 4)
    assert pointing["omega_bi_b"].shape == (n, 3)
    assert pointing["r_i"].shape == (n, 3)
    assert pointing["wheel_rate_rad_s"].shape == (n, core.n_wheels)
    assert pointing["est_att_3sigma_deg"].shape == (n, 3)
    assert pointing["reward_terms/state"].shape == (n,)
    assert pointing["success"].dtype == np.bool_
    assert pointing["wheel_torque_saturated"].dtype == np.bool_
    # row 0 is the reset: no action, no reward; then one control period per row
    assert np.all(np.isnan(pointing["action"][0])) and pointing["reward"][0] == 0.0
    assert pointing["t_s"][0] == 0.0
    np.testing.assert_allclose(np.diff(pointing["t_s"]), 0.5, rtol=0, atol=1e-9)
    m = pointing["meta"]
    assert m["env_id"] == ENV_ID["pointing"] and m["task"] == "pointing"
    assert m["seed"] == 3 and m["spacecraft"] == "3U" and m["agent"] == "QuaternionPDAgent"
    assert m["control_period_s"] == 0.5 and m["observation_source"] == "estimate"
    assert m["orbit"]["alt_km"] == 500.0
    np.testing.assert_allclose(m["spacecraft_size_m"], [0.1, 0.1, 0.34])
    assert m["target"] in TARGET_KINDS  # strings go to meta, not to the arrays
    assert "target" not in pointing
    assert m["steps"] == N_STEPS and m["stopped_early"]
    assert not m["terminated"] and not m["truncated"]
    assert m["episode_return"] == pytest.approx(pointing["reward"].sum(), abs=1e-12)


def test_numeric_arrays_are_finite(pointing, detumble):
    for rollout in (pointing, detumble):
        for key, v in _arrays(rollout).items():
            if key == "action":
                v = v[1:]
            assert v.dtype == np.bool_ or np.all(np.isfinite(v)), key


def test_detumble_keys(detumble):
    n = N_STEPS + 1
    assert detumble["dipole_b_am2"].shape == (n, 3)
    assert detumble["magnetometer_valid"].dtype == np.bool_
    assert detumble["wheel_rate_rad_s"].shape[0] == n  # the 3U carries (idle) wheels
    assert detumble["meta"]["task"] == "detumble" and detumble["meta"]["agent"] == "BDotAgent"
    assert np.all(np.abs(detumble["action"][1:]) <= 1.0)
    # the recorded rate is the norm of the recorded body rate
    np.testing.assert_allclose(detumble["rate_deg_s"],
                               np.degrees(np.linalg.norm(detumble["omega_bi_b"], axis=1)),
                               rtol=1e-12)


def test_deterministic_with_seed(pointing, pointing_env):
    agent = QuaternionPDAgent(pointing_env.unwrapped.task_spec)
    again = collect_episode(pointing_env, agent, seed=3, max_steps=N_STEPS)
    other = collect_episode(pointing_env, agent, seed=4, max_steps=N_STEPS)
    a, b = _arrays(pointing), _arrays(again)
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert not np.array_equal(pointing["q_bi"], other["q_bi"])


def test_arrays_equal_the_env_info(pointing, pointing_env):
    """Stepping the env by hand with the same agent and seed gives the stacked values."""
    env = pointing_env
    agent = QuaternionPDAgent(env.unwrapped.task_spec)
    obs, info = env.reset(seed=3)
    checked = 0
    for t in range(N_STEPS + 1):
        if t in (0, 1, 17, N_STEPS):
            flat = flatten_info(info)
            for key, value in flat.items():
                if isinstance(value, str):
                    assert pointing["meta"][key] == value
                else:
                    np.testing.assert_array_equal(pointing[key][t], value, err_msg=key)
            np.testing.assert_array_equal(pointing["obs"][t], obs)
            checked += 1
        if t < N_STEPS:
            action, _ = agent.predict(obs)
            obs, reward, _, _, info = env.step(action)
            np.testing.assert_array_equal(pointing["action"][t + 1], action)
            assert pointing["reward"][t + 1] == reward
    assert checked == 4


def test_whole_episode_ends_as_the_env_says(pointing_env):
    """A full pointing episode runs to truncation (600 s) and meta says so."""
    env = pointing_env
    r = collect_episode(env, QuaternionPDAgent(env.unwrapped.task_spec), seed=1,
                        options={"target": "inertial"})
    m = r["meta"]
    assert m["truncated"] and not m["stopped_early"] and m["target"] == "inertial"
    assert r["t_s"][-1] == pytest.approx(env.unwrapped.task_spec.max_episode_s, abs=1e-6)
    assert m["steps"] == len(r["t_s"]) - 1
    assert m["success"] == bool(r["success"][-1])


def test_flatten_and_missing_keys():
    assert flatten_info({"a": 1, "b": {"c": 2, "d": {"e": 3}}}) == {"a": 1, "b/c": 2,
                                                                    "b/d/e": 3}

    class FakeAgent:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros(3, np.float32), state

    class ExtraKeyEnv(gym.Wrapper):
        """Adds a key at the steps only (not at reset): the reset row must be NaN."""

        def step(self, action):
            obs, r, te, tr, info = super().step(action)
            return obs, r, te, tr, {**info, "extra_w": 2.0}

    env = ExtraKeyEnv(gym.make(ENV_ID["pointing"]))
    r = collect_episode(env, FakeAgent(), seed=0, max_steps=3)
    assert np.isnan(r["extra_w"][0]) and np.all(r["extra_w"][1:] == 2.0)


def test_bad_input(pointing_env):
    spec = pointing_env.unwrapped.task_spec
    with pytest.raises(ValueError, match="predict"):
        collect_episode(pointing_env, object(), seed=0)
    with pytest.raises(ValueError, match="max_steps"):
        collect_episode(pointing_env, QuaternionPDAgent(spec), seed=0, max_steps=0)
    with pytest.raises(ValueError, match="does not act"):
        make_agent("bdot", spec)
    with pytest.raises(ValueError, match="unknown baseline"):
        make_agent("lqr", spec)
    assert isinstance(make_agent(None, spec), QuaternionPDAgent)
    with pytest.raises(ValueError, match="task_spec"):
        collect_episode(gym.make("CartPole-v1"), QuaternionPDAgent(spec), seed=0)
