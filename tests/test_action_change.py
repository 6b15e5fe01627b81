"""The action-change reward term (``task.reward.action_change``, computed in the compiled task
stage of the pointing family) and the previous-action observation group (``obs_last_action``,
Pointing): the term against a hand computation from two known actions, a reset zeroing the
previous action, the observation holding it, single env == vector lane with both on, weight 0
and the group off changing nothing, and the weight's range check."""

import numpy as np
import pytest

from cubesat_env.config import ConfigError
from cubesat_env.envs import MissionEnv, PointingEnv, PointingVectorEnv

W = 0.3
ON = {"reward": {"action_change": W}, "obs_last_action": True}


def _env(**task):
    return PointingEnv(observation_source="truth", overrides={"task": task})


def _expected(a, prev, period_s, w=W):
    """-w mean((clip(a) - clip(prev))^2) period / 10, by hand."""
    d = np.clip(np.asarray(a, float), -1, 1) - np.clip(np.asarray(prev, float), -1, 1)
    return -w * np.mean(d * d) * period_s / 10.0


def test_term_equals_the_hand_computation_from_two_known_actions():
    env = _env(**ON)
    period = env.task_spec.control_period_s
    env.reset(seed=4)
    a1 = np.array([0.25, -0.5, 1.5])  # the last one clipped to 1
    a2 = np.array([-0.75, 0.125, 0.5])
    _, r1, *_, i1 = env.step(a1)
    # the first step of an episode: a_{t-1} = 0
    assert i1["reward_terms"]["action_change"] == pytest.approx(
        _expected(a1, np.zeros(3), period), rel=1e-15)
    _, r2, *_, i2 = env.step(a2)
    t = i2["reward_terms"]
    # (0.25 + 0.75)^2 + (-0.5 - 0.125)^2 + (1 - 0.5)^2 = 1 + 0.390625 + 0.25, exact in binary
    assert t["action_change"] == -W * (1.640625 / 3.0) * period / 10.0
    assert t["action_change"] == pytest.approx(_expected(a2, a1, period), rel=1e-15)
    # the reward is the sum of the named terms: the kernel's four, then the log-error term
    assert r2 == (t["state"] + t["effort"] + t["terminal"] + t["action_change"]) + t["log_error"]
    # and it joined the episode return
    assert env.core.episode_return[0] == pytest.approx(r1 + r2, rel=1e-14)


def test_reset_zeroes_the_previous_action():
    env = _env(**ON)
    period = env.task_spec.control_period_s
    lay = env.task_spec.obs_layout["last_action"]
    obs, info = env.reset(seed=5)
    np.testing.assert_array_equal(obs[lay], 0.0)
    assert info["reward_terms"]["action_change"] == 0.0
    for _ in range(3):
        obs, *_ = env.step(np.array([0.9, -0.9, 0.4]))
    assert np.all(obs[lay] != 0.0)
    obs, info = env.reset(seed=6)
    np.testing.assert_array_equal(obs[lay], 0.0)
    assert info["reward_terms"]["action_change"] == 0.0
    a = np.array([0.5, 0.0, -0.25])
    _, _, *_, info = env.step(a)  # pays for a itself: a_{t-1} is zero again
    assert info["reward_terms"]["action_change"] == pytest.approx(
        _expected(a, np.zeros(3), period), rel=1e-15)


def test_the_observation_group_holds_the_previous_clipped_action():
    off = _env()
    on = _env(**ON)
    n_w = on.core.n_wheels
    assert on.observation_space.shape == (off.observation_space.shape[0] + n_w,)
    lay = on.task_spec.obs_layout
    # after the error features, the last field (no power fields)
    assert lay["last_action"] == slice(lay["omega_br_b_amplified"].stop,
                                       lay["omega_br_b_amplified"].stop + n_w)
    assert lay["last_action"].stop == on.observation_space.shape[0]
    assert "last_action" not in off.task_spec.obs_layout
    o_on, _ = on.reset(seed=8)
    o_off, _ = off.reset(seed=8)
    rng = np.random.default_rng(3)
    # small torques (full torque spins the 3U past the failure rate in a few steps), and a
    # pair clipped to +-1
    acts = 0.2 * rng.uniform(-1, 1, (10, n_w))
    acts[2], acts[3] = [1.4, -1.3, 0.0], [-1.4, 1.3, 0.0]
    for a in acts:
        o_on, *_ = on.step(a)
        o_off, *_ = off.step(a)
        np.testing.assert_array_equal(o_on[lay["last_action"]],
                                      np.clip(a, -1, 1).astype(np.float32))
        # the other fields are those of the env without the group, bit for bit
        np.testing.assert_array_equal(o_on[:lay["last_action"].start], o_off)
    # without the error features the group follows the wheel speeds
    bare = _env(obs_error_features=False, obs_last_action=True)
    lay_b = bare.task_spec.obs_layout
    assert lay_b["last_action"].start == lay_b["wheel_rate"].stop
    bare.reset(seed=8)
    o, *_ = bare.step(np.array([0.1, 0.2, -0.3]))
    np.testing.assert_array_equal(o[lay_b["last_action"]], np.float32([0.1, 0.2, -0.3]))


def test_weight_zero_and_group_off_change_nothing():
    """Defaults (weight 0, group off): the term is exactly 0 and the reward and trajectory
    equal those of a run with the term on in everything but the term itself."""
    base = PointingEnv()
    on = PointingEnv(overrides={"task": {"reward": {"action_change": W}}})
    base.reset(seed=9)
    on.reset(seed=9)
    rng = np.random.default_rng(4)
    for _ in range(15):
        a = 0.2 * rng.uniform(-1, 1, 3)
        o_b, r_b, *_, i_b = base.step(a)
        o_o, r_o, *_, i_o = on.step(a)
        t = i_b["reward_terms"]
        assert t["action_change"] == 0.0
        assert r_b == (t["state"] + t["effort"] + t["terminal"]) + t["log_error"]
        np.testing.assert_array_equal(o_b, o_o)  # the term does not touch the physics
        assert i_o["reward_terms"]["action_change"] < 0.0
        assert r_o == pytest.approx(r_b + i_o["reward_terms"]["action_change"], abs=1e-15)


def test_single_env_equals_a_vector_lane_with_the_term_on():
    n, seed, steps = 3, 21, 12
    rng = np.random.default_rng(6)
    acts = 0.2 * rng.uniform(-1, 1, (steps, n, 3))
    acts[0, :, 0], acts[1, :, 0] = 1.3, -1.3  # clipped to +-1
    venv = PointingVectorEnv(n, overrides={"task": ON})
    obs_v, info_v = venv.reset(seed=seed)
    traj, rew, terms = [obs_v], [], []
    for t in range(steps):
        o, r, _, _, info = venv.step(acts[t])
        traj.append(o)
        rew.append(r)
        terms.append(info["reward_terms"]["action_change"])
    traj, rew, terms = np.stack(traj), np.stack(rew), np.stack(terms)
    for k in range(n):
        env = PointingEnv(overrides={"task": ON})
        o, _ = env.reset(seed=seed + k)
        single, r_s, t_s = [o], [], []
        for t in range(steps):
            o, r, _, _, info = env.step(acts[t, k])
            single.append(o)
            r_s.append(r)
            t_s.append(info["reward_terms"]["action_change"])
        assert np.array_equal(np.stack(single), traj[:, k]), f"lane {k}"
        assert np.array_equal(r_s, rew[:, k]) and np.array_equal(t_s, terms[:, k]), f"lane {k}"


def test_mission_term_covers_wheels_and_coils():
    """The mission shares the pointing lane code: weight 0 by default, and on, the mean runs
    over the wheels and the coils."""
    env = MissionEnv()
    env.reset(seed=2)
    _, _, *_, info = env.step(np.full(env.action_space.shape, 0.5))
    assert info["reward_terms"]["action_change"] == 0.0
    on = MissionEnv(overrides={"task": {"reward": {"action_change": 2.0}}})
    period = on.task_spec.control_period_s
    on.reset(seed=2)
    m = on.action_space.shape[0]
    a1, a2 = np.linspace(-1, 1, m), np.linspace(1, -0.5, m)
    on.step(a1)
    _, _, *_, info = on.step(a2)
    assert info["reward_terms"]["action_change"] == pytest.approx(
        _expected(a2, a1, period, 2.0), rel=1e-14)


@pytest.mark.parametrize("value", [-0.1, 10.5, "0.3"])
def test_refused_weights_raise_naming_the_key(value):
    with pytest.raises(ConfigError, match="task.reward.action_change"):
        PointingEnv(overrides={"task": {"reward": {"action_change": value}}})


def test_refused_group_switch_raises_naming_the_key():
    with pytest.raises(ConfigError, match="obs_last_action"):
        PointingEnv(overrides={"task": {"obs_last_action": "yes"}})
    with pytest.raises(ConfigError, match="obs_last_action"):  # a Pointing key only
        MissionEnv(overrides={"task": {"obs_last_action": True}})
