"""The RL comparisons' agent kinds (issue 18): TQC through train.py (sb3-contrib), frame-stacked
policies (load_agent's stack against SB3's VecFrameStack), residual agents on the tuned PD
(against the PD and the policy combined by hand), and the Pointing curriculum file. Tiny runs
(a few hundred steps, small nets, 10-20 s episodes)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import cubesat_env  # noqa: E402, F401
from agents import train  # noqa: E402
from agents.algos import algo_class  # noqa: E402
from agents.benchmark import make_agent, run_episodes  # noqa: E402
from agents.residual import ResidualVecEnv, combine, resolve_base  # noqa: E402
from agents.rl import ConfigError, load_agent, resolve_hyperparams  # noqa: E402
from cubesat_env.envs.sb3 import CubeSatSB3VecEnv  # noqa: E402
from cubesat_env.tasks import ENV_ID  # noqa: E402

POINT = ENV_ID["pointing"]
ROOT = Path(train.__file__).resolve().parents[1]
#: 20-s episodes (40 steps): episode boundaries inside a short test
SHORT = ["--env-kwargs", "overrides.task.max_episode_s=20"]
TINY_PPO = ["--hyperparams", "n_steps=32", "batch_size=64", "n_epochs=1",
            "policy_kwargs.net_arch=[16,16]"]


def _run(tmp: Path, name: str, *extra: str) -> Path:
    return train.main(["--env", POINT, "--n-envs", "4", "--total-steps", "256",
                       "--eval-freq", "0", "--eval-episodes", "2", "--out", str(tmp),
                       "--name", name, "--no-progress", *SHORT, *extra])


def test_tqc_tiny_trains_loads_and_benchmarks(tmp_path):
    pytest.importorskip("sb3_contrib")
    run = _run(tmp_path, "t", "--algo", "tqc", "--hyperparams", "learning_starts=64",
               "batch_size=32", "policy_kwargs.net_arch=[16,16]", "buffer_size=1000",
               "policy_kwargs.n_quantiles=5", "top_quantiles_to_drop_per_net=1")
    assert run.name == "pointing_tqc_t"
    assert (run / "checkpoints" / "replay_buffer.pkl").exists()
    agent = load_agent(run)
    assert agent.algo == agent.kind == "tqc"
    assert type(agent.model).__name__ == "TQC" and agent.model.top_quantiles_to_drop_per_net == 1
    res = run_episodes(POINT, agent, 2, 1000, env_kwargs=agent.env_kwargs)
    assert res["steps"].shape == (2,) and np.all(res["steps"] == 40)


def test_tqc_without_sb3_contrib_names_the_package(monkeypatch):
    monkeypatch.setitem(sys.modules, "sb3_contrib", None)  # import sb3_contrib -> ImportError
    with pytest.raises(ImportError, match=r"'tqc' needs the sb3-contrib package"):
        algo_class("tqc")
    with pytest.raises(ValueError, match="not one of"):
        algo_class("ddpg")


def test_tqc_file_keys_checked():
    hp, _ = resolve_hyperparams("tqc", POINT)
    assert hp["top_quantiles_to_drop_per_net"] == 2 and hp["n_envs"] == 128
    with pytest.raises(ConfigError, match="top_quantiles_to_drop_per_net"):
        resolve_hyperparams("tqc", POINT, {"top_quantiles_to_drop_per_net": -1})
    with pytest.raises(ConfigError, match="n_quantiles"):
        resolve_hyperparams("sac", POINT, {"policy_kwargs": {"n_quantiles": 5}})
    with pytest.raises(ConfigError, match="frame_stack"):
        resolve_hyperparams("ppo", POINT, {"frame_stack": 0})


def test_frame_stack_agent_matches_vecframestack(tmp_path):
    """load_agent's stack is what SB3's VecFrameStack (over the run's VecNormalize) feeds the
    policy, through two episode boundaries, lane by lane."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize
    run = _run(tmp_path, "fs", *TINY_PPO, "frame_stack=3")
    agent = load_agent(run)
    assert agent.frame_stack == 3 and agent.obs_dim * 3 == agent.model.observation_space.shape[0]
    kw = agent.env_kwargs
    ref = VecNormalize.load(str(run / "vecnormalize.pkl"),
                            CubeSatSB3VecEnv(POINT, num_envs=3, seed=7, **kw))
    ref.training, ref.norm_reward = False, False
    ref = VecFrameStack(ref, 3)
    raw = CubeSatSB3VecEnv(POINT, num_envs=3, seed=7, **kw)
    stacked, obs = ref.reset(), raw.reset()
    state, start = None, np.ones(3, bool)
    for _ in range(90):  # 40-step episodes: two resets of every lane
        action, state = agent.predict(obs, state, start)
        np.testing.assert_array_equal(state, stacked)
        ref_action, _ = agent.model.predict(stacked, deterministic=True)
        np.testing.assert_array_equal(action, ref_action)
        stacked, _, done_ref, _ = ref.step(action)
        obs, _, done, _ = raw.step(action)
        np.testing.assert_array_equal(done, done_ref)
        start = done
    # a single observation (no batch) with no state: zeros before it
    a1, s1 = agent.predict(obs[0])
    assert a1.shape == (agent.act_dim,) and np.all(s1[0, :2 * agent.obs_dim] == 0)


def test_residual_env_with_zero_policy_is_the_base_controller():
    """ResidualVecEnv stepped with a zero correction follows the trajectory of the plain env
    driven by the tuned PD's commands, bit for bit (episode boundaries included)."""
    kw = {"overrides": {"task": {"max_episode_s": 20}}}
    res_entry = resolve_base("pd_tuned", POINT, 0.3)
    env = ResidualVecEnv(CubeSatSB3VecEnv(POINT, num_envs=3, seed=11, **kw), res_entry)
    plain = CubeSatSB3VecEnv(POINT, num_envs=3, seed=11, **kw)
    _, pd = make_agent("pd_tuned", POINT, plain.core.spec)
    o1, o2 = env.reset(), plain.reset()
    ended = np.zeros(3, bool)
    for _ in range(50):
        np.testing.assert_array_equal(o1, o2)
        o1, r1, d1, _ = env.step(np.zeros((3, plain.core.act_dim), np.float32))
        o2, r2, d2, _ = plain.step(pd.predict(o2)[0])
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        ended |= d1
    assert ended.all()  # every lane went through an autoreset


def test_residual_agent_is_base_plus_scaled_policy(tmp_path):
    run = _run(tmp_path, "r", *TINY_PPO, "--residual", "pd_tuned", "--residual-scale", "0.2")
    assert run.name == "pointing_residual_ppo_r"
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    from agents.tune import tuned_params
    assert cfg["residual"] == {"base": "pd_tuned", "class": "QuaternionPDAgent",
                               "params": tuned_params("pd"), "scale": 0.2}
    agent = load_agent(run)
    assert agent.kind == "residual_ppo" and "pd_tuned" in agent.label
    venv = CubeSatSB3VecEnv(POINT, num_envs=4, seed=3, **agent.env_kwargs)
    obs = venv.reset()
    _, pd = make_agent("pd_tuned", POINT, venv.core.spec)
    pi, _ = agent.model.predict(agent.normalize_obs(obs), deterministic=True)
    want = np.clip(pd.predict(obs)[0].astype(np.float64) + 0.2 * np.clip(pi, -1, 1), -1, 1)
    got, _ = agent.predict(obs)
    np.testing.assert_allclose(got, want, rtol=0, atol=2 * np.finfo(np.float32).eps)
    assert not np.allclose(got, pd.predict(obs)[0])  # the policy's part is there
    # the residual entry is frozen in config.yaml: building the base needs no tuned file
    assert agent.base.kp.tolist() == pd.kp.tolist()
    # a resumed run stays residual; another base is refused
    with pytest.raises(ConfigError, match=r"--residual pd \(the run's: pd_tuned\)"):
        train.main(["--resume", str(run), "--total-steps", "384", "--residual", "pd"])
    train.main(["--resume", str(run), "--total-steps", "384", "--no-progress"])
    again = load_agent(run)
    assert again.kind == "residual_ppo" and again.model.num_timesteps >= 384


def test_residual_refuses_unknown_base_and_bad_scale(tmp_path):
    with pytest.raises(ConfigError, match=r"--residual: 'bdot' is not a baseline of"):
        _run(tmp_path, "x", "--residual", "bdot")
    with pytest.raises(ConfigError, match=r"--residual-scale: must be in \(0, 2\]"):
        _run(tmp_path, "y", "--residual", "pd_tuned", "--residual-scale", "0")


def test_combine_clips_policy_and_sum():
    a = combine(np.array([0.9, -0.5, 0.0]), np.array([2.0, -0.5, 0.1]), 0.5)
    np.testing.assert_allclose(a, [1.0, -0.75, 0.05], rtol=1e-6)
    assert a.dtype == np.float32


def test_pointing_curriculum_file_grows_to_the_full_ranges():
    from agents.curriculum import Schedule, check_schedule
    s = Schedule.load(ROOT / "configs" / "curricula" / "pointing_initial_error.yaml")
    task = yaml.safe_load((ROOT / "configs" / "tasks" / "pointing.yaml").read_text())
    end = s.value_at(10**9)
    assert end == {"initial_error_max_deg": task["initial_error_max_deg"],
                   "initial_rate_max_deg_s": task["initial_rate_max_deg_s"]}
    assert s.value_at(0)["initial_error_max_deg"] < end["initial_error_max_deg"]
    check_schedule(s, CubeSatSB3VecEnv(POINT, num_envs=1, seed=0))
