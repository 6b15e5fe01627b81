"""The Pointing PPO entry of configs/hyperparams/ppo.yaml trains on a task whose spin-up failure
costs ``reward.terminal`` = 10, whose log-error term weighs 0.3 and which pays for the action's
change with the previous action observed (docs/training.md, "Pointing, PPO with the failure
weight" and "... with a sharper log-error term and the action-change term"): the env that
train.py builds from the entry's env_kwargs pays -10 on a rate failure, the task default pays
-1; its log-error term is 15x the default's, its observation the default's plus the previous
action."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.rl import resolve_hyperparams  # noqa: E402
from cubesat_env.envs import PointingEnv  # noqa: E402
from cubesat_env.tasks import ENV_ID  # noqa: E402

#: body rate above the 10 deg/s failure limit [rad/s], body z
SPUN_UP = [0.0, 0.0, float(np.radians(12.0))]


def _fail_once(env):
    env.reset(seed=1000, options={"omega_bi_b": SPUN_UP})
    _, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape,
                                                               np.float32))
    env.close()
    return reward, terminated, truncated, info


def test_pointing_ppo_entry_weights_the_rate_failure_ten_times():
    hp, _ = resolve_hyperparams("ppo", ENV_ID["pointing"])
    assert hp["env_kwargs"] == {"overrides": {"task": {
        "reward": {"terminal": 10.0, "log_error": 0.3, "action_change": 0.05},
        "obs_last_action": True}}}
    r_trained, term, trunc, info = _fail_once(PointingEnv(**hp["env_kwargs"]))
    r_default, term_d, _, info_d = _fail_once(PointingEnv())
    assert term and term_d and not trunc and not info["success"]
    # the terminal term is the weight times -1 exactly (a weight multiplies its term)
    assert info["reward_terms"]["terminal"] == -10.0
    assert info_d["reward_terms"]["terminal"] == -1.0
    for k in ("state", "effort"):
        assert info["reward_terms"][k] == info_d["reward_terms"][k], k
    lt, ld = info["reward_terms"]["log_error"], info_d["reward_terms"]["log_error"]
    assert ld != 0.0 and abs(lt - 15.0 * ld) <= 8 * np.spacing(abs(lt))  # 0.3 / 0.02
    assert info["reward_terms"]["action_change"] == 0.0  # a zero action after a reset
    # the reward is the sum of the terms (rounding: a few ulp of 10)
    want = r_default - 9.0 + (lt - ld)
    assert abs(r_trained - want) <= 8 * np.spacing(10.0)


def test_pointing_ppo_entry_observes_the_previous_action():
    hp, _ = resolve_hyperparams("ppo", ENV_ID["pointing"])
    trained, default = PointingEnv(**hp["env_kwargs"]), PointingEnv()
    o_t, _ = trained.reset(seed=1000)
    o_d, _ = default.reset(seed=1000)
    n = default.observation_space.shape[0]
    assert trained.observation_space.shape == (n + 3,)  # three wheels
    np.testing.assert_array_equal(o_t[:n], o_d)
    np.testing.assert_array_equal(o_t[n:], 0.0)  # zero after a reset
    a = np.array([0.5, -0.25, 1.0], dtype=np.float32)
    o_t, *_ = trained.step(a)
    o_d, *_ = default.step(a)
    np.testing.assert_array_equal(o_t[:n], o_d)
    np.testing.assert_allclose(o_t[n:], a)
