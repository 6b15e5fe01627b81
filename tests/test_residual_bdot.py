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
                       r"bdot_tuned \(BDotAgent\); valid: \['gain_scale', 'saturation', "
                       r"'inertia_weight'\]"):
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



def test_residual_on_the_stateful_mode_manager_restarts_it_with_each_episode():
    """The mission's mode manager keeps its mode per lane: ResidualVecEnv hands it the lanes'
    episode starts, so with a zero correction it follows a ModeManagerAgent driven with
    episode_start through autoresets, bit for bit; without the starts the carried-over mode
    acts differently after the first autoreset (checked, so the test can fail)."""
    from agents.baselines import ModeManagerAgent

    mission = ENV_ID["mission"]
    kw = {"observation_source": "truth", "overrides": {"task": {
        "max_episode_s": 20.0, "initial_rate_min_deg_s": 0.1, "initial_rate_max_deg_s": 0.3}}}
    entry = resolve_base("mode", mission, 0.5, params={"dwell_s": 2.0})
    env = ResidualVecEnv(CubeSatSB3VecEnv(mission, num_envs=2, seed=3, **kw), entry)
    plain = CubeSatSB3VecEnv(mission, num_envs=2, seed=3, **kw)
    ref = ModeManagerAgent(plain.core.spec, dwell_s=2.0)
    o1, o2 = env.reset(), plain.reset()
    act_dim = plain.action_space.shape[0]
    starts, acts, modes_seen = np.ones(2, bool), [], set()
    for _ in range(70):  # 40 steps per episode: one autoreset of each lane
        np.testing.assert_array_equal(o1, o2)
        a = ref.predict(o2, episode_start=starts)[0]
        acts.append(a)
        modes_seen |= set(ref.modes.tolist())
        o1, r1, d1, _ = env.step(np.zeros((2, act_dim), np.float32))
        o2, r2, d2, _ = plain.step(a)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        starts = d2.copy()
    assert len(modes_seen) >= 2  # the mode changed inside an episode
    stale = CubeSatSB3VecEnv(mission, num_envs=2, seed=3, **kw)
    carry = ModeManagerAgent(stale.core.spec, dwell_s=2.0)
    o3 = stale.reset()
    same = []
    for a in acts:
        c = carry.predict(o3)[0]  # no episode_start: the mode carries over the autoreset
        same.append(np.array_equal(c, a))
        o3 = stale.step(c)[0]
    assert all(same[:40]) and not all(same[40:])
