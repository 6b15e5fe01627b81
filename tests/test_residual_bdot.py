"""Residual RL on the B-dot (issue 18, detumble beyond the tuned front): ResidualVecEnv on
``bdot_tuned`` with a zero correction is the B-dot, bit for bit; ``--residual-params`` moves
the base along the front (gain_scale) and is frozen in the run's config.yaml; unknown
parameters are refused naming the flag. Tiny runs (a few hundred steps, 20-s episodes)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import cubesat_env  # noqa: E402, F401
from agents import train  # noqa: E402
from agents.baselines import BDotAgent  # noqa: E402
from agents.residual import ResidualVecEnv, resolve_base  # noqa: E402
from agents.rl import ConfigError, load_agent  # noqa: E402
from agents.tune import tuned_params  # noqa: E402
from cubesat_env.envs.sb3 import CubeSatSB3VecEnv  # noqa: E402
from cubesat_env.tasks import ENV_ID  # noqa: E402

DET = ENV_ID["detumble"]
KW = {"overrides": {"task": {"max_episode_s": 20}}}


def test_residual_on_bdot_with_zero_policy_is_the_bdot():
    """A zero correction on a front point (gain x2.5 via params) follows the plain env driven
    by BDotAgent(gain_scale=2.5) exactly, autoresets included; the other params stay tuned."""
    entry = resolve_base("bdot_tuned", DET, 0.5, params={"gain_scale": 2.5})
    assert entry["params"] == {**tuned_params("bdot"), "gain_scale": 2.5}
    env = ResidualVecEnv(CubeSatSB3VecEnv(DET, num_envs=3, seed=5, **KW), entry)
    plain = CubeSatSB3VecEnv(DET, num_envs=3, seed=5, **KW)
    bdot = BDotAgent(plain.core.spec, gain_scale=2.5, saturation=entry["params"]["saturation"])
    o1, o2 = env.reset(), plain.reset()
    ended = np.zeros(3, bool)
    moved = False
    for _ in range(45):
        np.testing.assert_array_equal(o1, o2)
        a = bdot.predict(o2)[0]
        moved |= bool(np.abs(a).max() > 0.1)
        o1, r1, d1, _ = env.step(np.zeros((3, 3), np.float32))
        o2, r2, d2, _ = plain.step(a)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        ended |= d1
    assert ended.all() and moved  # autoresets, and the coils were driven


def test_residual_params_refused_naming_the_flag():
    with pytest.raises(ConfigError, match=r"--residual-params: 'gain' is not a parameter of "
                       r"bdot_tuned \(BDotAgent\); valid: \['gain_scale', 'saturation'\]"):
        resolve_base("bdot_tuned", DET, 0.5, params={"gain": 3.0})
    with pytest.raises(ConfigError, match=r"--residual-params: gain_scale: a number"):
        resolve_base("bdot_tuned", DET, 0.5, params={"gain_scale": [3.0]})


def test_residual_bdot_run_freezes_the_front_gain(tmp_path):
    run = train.main(["--env", DET, "--n-envs", "4", "--total-steps", "256", "--eval-freq", "0",
                      "--eval-episodes", "2", "--out", str(tmp_path), "--name", "rb",
                      "--no-progress", "--env-kwargs", "overrides.task.max_episode_s=20",
                      "--hyperparams", "n_steps=32", "batch_size=64", "n_epochs=1",
                      "policy_kwargs.net_arch=[16,16]", "--residual", "bdot_tuned",
                      "--residual-scale", "0.5", "--residual-params", "gain_scale=3"])
    assert run.name == "detumble_residual_ppo_rb"
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg["residual"] == {"base": "bdot_tuned", "class": "BDotAgent",
                               "params": {**tuned_params("bdot"), "gain_scale": 3},
                               "scale": 0.5}
    agent = load_agent(run)
    assert agent.kind == "residual_ppo" and "bdot_tuned" in agent.label
    assert agent.base.gain_scale == 3.0
    with pytest.raises(ConfigError, match=r"--residual-params"):
        train.main(["--resume", str(run), "--total-steps", "384",
                    "--residual-params", "gain_scale=2"])
