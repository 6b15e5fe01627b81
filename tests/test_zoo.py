"""rl-baselines3-zoo (rl_zoo3) on the shipped hyperparameter files, through its own command
line: train a few thousand steps, load the saved model and act, enjoy it; Optuna (slow)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cubesat_env.tasks import ENV_ID

pytest.importorskip("rl_zoo3")

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "configs" / "hyperparams"
SHORT = ["--env-kwargs", "overrides:dict(task=dict(max_episode_s=300))"]


def _zoo(module: str, *args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_WAIT_POLICY": "PASSIVE"}
    r = subprocess.run([sys.executable, "-m", f"rl_zoo3.{module}", "--gym-packages",
                        "cubesat_env", *args], capture_output=True, text=True, cwd=ROOT,
                       env=env, timeout=timeout)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r


def test_zoo_train_load_enjoy(tmp_path):
    """python -m rl_zoo3.train on configs/hyperparams/ppo.yaml as it is (before: PPO.__init__()
    got an unexpected keyword argument 'eval_freq_steps'); lanes and rollout shrunk on the
    command line to fit a test."""
    env_id = ENV_ID["detumble"]
    r = _zoo("train", "--algo", "ppo", "--env", env_id, "--conf-file", str(CONF / "ppo.yaml"),
             "-n", "2048", "--eval-freq", "-1", "-f", str(tmp_path), "--seed", "0",
             "--device", "cpu", "--num-threads", "1", "-params", "n_envs:4", "n_steps:256",
             "batch_size:256", "n_epochs:1", *SHORT)
    assert "Using 4 environments" in r.stdout
    zoo_name = env_id.replace("/", "-")  # rl-zoo3's folder and file name of the id
    run = tmp_path / "ppo" / f"{zoo_name}_1"
    params = run / zoo_name
    # rl-zoo3's saved config: the file's values (the string forms it evaluated)
    import yaml
    saved = dict(yaml.unsafe_load((params / "config.yml").read_text()))
    assert saved["policy_kwargs"] == ("dict(net_arch=[64, 64], activation_fn=nn.ReLU, "
                                      "log_std_init=0.0)")
    assert saved["gamma"] == 0.995 and saved["n_envs"] == 4
    import gymnasium as gym
    import torch.nn as nn
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import cubesat_env  # noqa: F401
    model = PPO.load(str(run / f"{zoo_name}.zip"), device="cpu")
    assert model.num_timesteps == 2048
    assert model.policy.activation_fn is nn.ReLU and model.gamma == 0.995
    venv = VecNormalize.load(str(params / "vecnormalize.pkl"), DummyVecEnv(
        [lambda: gym.make(env_id, overrides={"task": {"max_episode_s": 300}})]))
    venv.training = False
    obs = venv.reset()
    for _ in range(5):
        action, _ = model.predict(obs, deterministic=True)
        assert action.shape == (1, 3) and np.all(np.abs(action) <= 1.0)
        obs, _, _, _ = venv.step(action)
    assert np.all(np.isfinite(obs)) and not np.allclose(venv.obs_rms.var, 1.0)
    # rl-zoo3's enjoy on the saved run (no window: --no-render)
    r = _zoo("enjoy", "--algo", "ppo", "--env", env_id, "-f", str(tmp_path), "--exp-id", "1",
             "-n", "50", "--no-render", "--device", "cpu", "--deterministic", *SHORT)
    assert "Loading" in r.stdout


@pytest.mark.slow
@pytest.mark.parametrize("algo, env_id", [("ppo", ENV_ID["detumble"]),
                                          ("sac", ENV_ID["pointing"]),
                                          ("ppo", ENV_ID["mission"])])
def test_zoo_optimize_tiny(tmp_path, algo, env_id):
    """rl-zoo3's Optuna search (-optimize) on the shipped file: one trial, a tiny budget."""
    extra = (["n_envs:2"] if algo == "ppo" else ["n_envs:2", "learning_starts:50",
                                                 "buffer_size:2000"])
    r = _zoo("train", "--algo", algo, "--env", env_id, "--conf-file",
             str(CONF / f"{algo}.yaml"), "-optimize", "--n-trials", "1", "--n-jobs", "1",
             "-n", "600", "--n-evaluations", "1", "--eval-episodes", "1", "--sampler",
             "random", "--pruner", "none", "--no-optim-plots", "-f", str(tmp_path), "--seed",
             "1", "--device", "cpu", "--num-threads", "1", "-params", *extra,
             "--env-kwargs", "overrides:dict(task=dict(max_episode_s=60))")
    assert "Number of finished trials:  1" in r.stdout
    assert list((tmp_path / algo).glob("report_*.csv"))


@pytest.mark.slow
def test_zoo_record_video(tmp_path):
    """rl-zoo3's record_video (render_mode="rgb_array", VecVideoRecorder) on a run it trained."""
    import gymnasium as gym

    import cubesat_env  # noqa: F401
    env_id = ENV_ID["pointing"]
    if "rgb_array" not in gym.make(env_id).metadata.get("render_modes", []):
        pytest.skip("the env has no rgb_array rendering")
    _zoo("train", "--algo", "ppo", "--env", env_id, "--conf-file", str(CONF / "ppo.yaml"),
         "-n", "256", "--eval-freq", "-1", "-f", str(tmp_path), "--seed", "0", "--device",
         "cpu", "-params", "n_envs:2", "n_steps:128", "batch_size:64", "n_epochs:1",
         "--env-kwargs", "overrides:dict(task=dict(max_episode_s=60))")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_WAIT_POLICY": "PASSIVE"}
    r = subprocess.run([sys.executable, "-c", "import cubesat_env, runpy; runpy.run_module("
                        "'rl_zoo3.record_video', run_name='__main__')", "--algo", "ppo",
                        "--env", env_id, "-f", str(tmp_path), "--exp-id", "1", "-n", "40",
                        "--deterministic", "-o", str(tmp_path / "video")], capture_output=True,
                       text=True, cwd=ROOT, env=env, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    videos = list((tmp_path / "video").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 10_000
