"""The Pointing PPO entry of configs/hyperparams/ppo.yaml trains on a task whose spin-up failure
costs ``reward.terminal`` = 10 (docs/training.md, "Pointing, PPO with the failure weight"): the
env that train.py builds from the entry's env_kwargs pays -10 on a rate failure, the task
default pays -1, and the other terms are the default task's bit for bit."""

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
    assert hp["env_kwargs"] == {"overrides": {"task": {"reward": {"terminal": 10.0}}}}
    r_trained, term, trunc, info = _fail_once(PointingEnv(**hp["env_kwargs"]))
    r_default, term_d, _, info_d = _fail_once(PointingEnv())
    assert term and term_d and not trunc and not info["success"]
    # the terminal term is the weight times -1 exactly (a weight multiplies its term)
    assert info["reward_terms"]["terminal"] == -10.0
    assert info_d["reward_terms"]["terminal"] == -1.0
    for k in ("state", "effort", "log_error"):
        assert info["reward_terms"][k] == info_d["reward_terms"][k], k
    # the reward is the sum of the terms: the two differ by the terminal term's 9 alone
    # (rounding of a sum of terms of size <= 10: a few ulp of 10)
    assert abs((r_default - r_trained) - 9.0) <= 8 * np.spacing(10.0)
