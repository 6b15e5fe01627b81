"""Ray Tune sweeps (agents.sweep) and RLlib (cubesat_env.envs.rllib, agents.rllib). Skipped
without the ``ray`` extra; the Ray runs (minutes: Ray start-up, trials, an interrupted sweep)
are marked slow. ``make test-ray`` installs the extra and runs the whole file. Tiny budgets:
the tests check the plumbing (trials, reports, run folders, resume, RLlib iterations and the
evaluation agent), not learning."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import yaml  # noqa: E402

pytest.importorskip("ray.tune")
pytest.importorskip("stable_baselines3")

import gymnasium as gym  # noqa: E402

import cubesat_env  # noqa: E402, F401
from agents import sweep  # noqa: E402
from agents.rl import ConfigError, parse_overrides  # noqa: E402
from cubesat_env.envs import DetumbleEnv, DetumbleVectorEnv  # noqa: E402
from cubesat_env.envs.rllib import env_creator, split_env_config  # noqa: E402
from cubesat_env.tasks import ENV_ID

ROOT = Path(sweep.__file__).resolve().parents[1]
SHORT_EP = {"overrides": {"task": {"max_episode_s": 300}}}

TINY_SWEEP = {
    "env": ENV_ID["detumble"], "algo": "ppo", "metric": "agent_detumble_orbits_median",
    "mode": "min", "nan_value": 3.0, "num_samples": 2, "seeds": [0],
    "hyperparams": {"n_envs": 8, "n_steps": 64, "batch_size": 256, "n_epochs": 1,
                    "n_timesteps": 2048, "eval_freq_steps": 1024, "eval_episodes": 2,
                    "env_kwargs": SHORT_EP},
    "space": {"learning_rate": {"loguniform": [1e-4, 1e-3]},
              "policy_kwargs.net_arch": {"choice": [[16], [16, 16]]}},
    "scheduler": {"name": "fifo"}, "cpus_per_trial": 1,
}


@pytest.fixture(scope="module")
def ray_local():
    """One embedded Ray for the module (2 CPUs, as the target machine)."""
    import ray

    from agents._ray import init_ray
    init_ray(num_cpus=2)
    yield
    ray.shutdown()


def _write(tmp: Path, spec: dict, name: str = "tiny.yaml") -> Path:
    p = tmp / name
    p.write_text(yaml.safe_dump(spec, sort_keys=False))
    return p


# --------------------------------------------------------------------------------------------
# sweep files


def test_shipped_sweep_files_load():
    files = sorted((ROOT / "configs" / "sweeps").glob("*.yaml"))
    assert {"detumble_ppo.yaml", "pointing_ppo.yaml", "detumble_ppo_demo.yaml"} <= {
        f.name for f in files}
    for f in files:
        spec = sweep.load_sweep(f)
        assert spec["_eval_freq_steps"] > 0 and spec["_n_timesteps"] > spec["_eval_freq_steps"]
        assert spec["metric"].startswith("agent_")


@pytest.mark.parametrize("change, message", [
    ({"bogus": 1}, "unknown key(s) ['bogus']"),
    ({"metric": "reward"}, "metric: 'reward' is not one of"),
    ({"algo": "a2c"}, "algo: 'a2c' is not one of ['ppo', 'sac', 'tqc']"),
    ({"mode": "up"}, "mode: 'up'"),
    ({"seeds": []}, "seeds: expected a non-empty list"),
    ({"space": {"gamma": {"normal": [0.9, 0.1]}}}, "space.gamma: expected one of"),
    ({"space": {"gamma": {"uniform": [0.99, 0.9]}}}, "space.gamma.uniform: expected [low, high]"),
    ({"space": {"learning_rate": {"loguniform": [0, 1e-3]}}}, "low must be > 0"),
    ({"space": {"n_epochs": {"randint": [1.5, 3]}}}, "expected integers"),
    ({"space": {"n_stepz": {"choice": [64]}}}, "n_stepz"),
    ({"space": {"n_epochs": {"choice": [0]}}}, "n_epochs"),
    ({"hyperparams": {"eval_freq_steps": 0, "n_timesteps": 100}}, "eval_freq_steps: a sweep "),
    ({"scheduler": {"name": "pbt"}}, "scheduler.name: 'pbt'"),
    ({"scheduler": {"name": "asha", "reduction_factor": 1}}, "reduction_factor"),
])
def test_sweep_file_errors_name_file_and_key(tmp_path, change, message):
    spec = {**TINY_SWEEP, **change}
    path = _write(tmp_path, spec)
    with pytest.raises(ConfigError) as e:
        sweep.load_sweep(path)
    assert str(path) in str(e.value) and message in str(e.value)


def test_space_values_reach_train_py_unchanged():
    """A sampled value written as --hyperparams text reads back as the same value."""
    for v in ([64, 64], 3.0e-4, np.float64(2.5e-4), np.int64(7), "lin_3e-4", 0.995, True):
        back = parse_overrides([f"k={sweep._yaml_value(v)}"])["k"]
        assert back == (v.item() if hasattr(v, "item") else v), (v, back)
        assert type(back) is type(v.item() if hasattr(v, "item") else v)


def test_param_space_grids_the_seeds():
    spec = sweep.load_sweep(ROOT / "configs" / "sweeps" / "detumble_ppo.yaml")
    ps = sweep.param_space(spec)
    assert ps["seed"] == {"grid_search": [0, 1]}
    assert set(ps["space"]) == set(spec["space"])
    lr = ps["space"]["learning_rate"]
    assert 1e-4 <= lr.sample() <= 1e-3


# --------------------------------------------------------------------------------------------
# RLlib env creator


def test_env_creator_single_and_native_vector():
    single = env_creator({"env_id": ENV_ID["detumble"], **SHORT_EP})
    assert isinstance(single.unwrapped, DetumbleEnv)
    venv = env_creator({"env_id": ENV_ID["detumble"], "num_envs": 3, **SHORT_EP})
    assert isinstance(venv.unwrapped, DetumbleVectorEnv) and venv.num_envs == 3
    # lane k of the vector env is the single env seeded s + k (the project's seeding rule)
    obs_v, _ = venv.reset(seed=5)
    for k in range(3):
        obs_s, _ = single.reset(seed=5 + k)
        np.testing.assert_array_equal(obs_v[k], obs_s)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP


@pytest.mark.parametrize("cfg, message", [
    ({"env_id": "CubeSat/Nope-v0"}, "env_id: 'CubeSat/Nope-v0'"),
    ({"num_envs": 0}, "num_envs: 0"),
    ({"spacecraf": "3U"}, "unknown key(s) ['spacecraf']"),
])
def test_env_creator_errors_name_the_key(cfg, message):
    with pytest.raises(ConfigError, match=None) as e:
        split_env_config(cfg)
    assert message in str(e.value)


# --------------------------------------------------------------------------------------------
# RLlib PPO


@pytest.mark.slow
def test_rllib_ppo_two_iterations_and_evaluation(ray_local):
    """Two PPO iterations with 2 remote env runners on the native vector env: the sampled
    env steps add up, the weights move, the observation filter has statistics, and the
    deterministic agent acts in [-1, 1] through agents.evaluate on seeded episodes."""
    import torch

    from agents.evaluate import evaluate
    from agents.rl import resolve_hyperparams
    from agents.rllib import RLlibAgent, ppo_config
    hp, _ = resolve_hyperparams("ppo", ENV_ID["detumble"], {
        "n_envs": 8, "n_steps": 32, "batch_size": 64, "n_epochs": 1,
        "policy_kwargs": {"net_arch": [16, 16]}})
    cfg = ppo_config(ENV_ID["detumble"], hp, env_runners=2, seed=3, env_kwargs=SHORT_EP)
    assert cfg.num_envs_per_env_runner == 4 and cfg.train_batch_size_per_learner == 256
    algo = cfg.build_algo()
    try:
        w0 = [p.detach().clone() for p in algo.get_module().parameters()]
        steps = []
        for _ in range(2):
            res = algo.train()
            steps.append(res["env_runners"]["num_env_steps_sampled_lifetime"])
        assert steps[0] >= 256 and steps[1] >= steps[0] + 256
        w1 = list(algo.get_module().parameters())
        assert any(not torch.equal(a, b) for a, b in zip(w0, w1))
        agent = RLlibAgent.from_algorithm(algo)
        assert agent.obs_filter is not None
        assert agent.obs_filter.running_stats.n >= steps[0]  # merged from both runners
        obs = np.random.default_rng(0).normal(size=(5, 9)).astype(np.float32)
        a, _ = agent.predict(obs)
        assert a.shape == (5, 3) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
        a1, _ = agent.predict(obs[0])
        np.testing.assert_allclose(a1, a[0], rtol=1e-6, atol=1e-7)
        res = evaluate(ENV_ID["detumble"], 2, 1000, agent=agent, **SHORT_EP)
        assert res["episodes"] == 2 and 0.0 <= res["success_rate"] <= 1.0
    finally:
        algo.stop()


def test_rllib_help():
    r = subprocess.run([sys.executable, "-m", "agents.rllib", "--help"], capture_output=True,
                       text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0 and "vector_entry_point" in r.stdout, r.stderr


# --------------------------------------------------------------------------------------------
# sweeps


def test_sweep_help():
    r = subprocess.run([sys.executable, "-m", "agents.sweep", "--help"], capture_output=True,
                       text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0 and "--resume" in r.stdout and "--address" in r.stdout, r.stderr


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_sweep_runs_trials_and_summarizes(tmp_path, ray_local):
    """2 trials: each a train.py run folder, every evaluation reported (2 per trial), the
    summary table sorted by the metric and the plot written."""
    path = _write(tmp_path, TINY_SWEEP)
    out = sweep.main([str(path), "--out", str(tmp_path / "sw"), "--name", "t"])
    rows = _rows(out / "summary.csv")
    assert len(rows) == 2
    metric = "best_agent_detumble_orbits_median"
    vals = [float(r[metric]) for r in rows]
    assert vals == sorted(vals)
    for r in rows:
        run = Path(r["run_dir"])
        assert (run / "model.zip").exists() and (run / "config.yaml").exists()
        m = _rows(run / "metrics.csv")
        evals = [x for x in m if x["agent_detumble_orbits_median"] != "" or
                 x["agent_success_rate"] != ""]
        assert len(evals) == int(r["evaluations"]) == 2
        assert r["status"] == "complete"
        # the trial's sampled values went into train.py's resolved hyperparameters
        hp = yaml.safe_load((run / "config.yaml").read_text())["hyperparams"]
        assert hp["learning_rate"] == pytest.approx(float(r["learning_rate"]), rel=1e-12)
        assert hp["n_envs"] == 8 and hp["env_kwargs"] == SHORT_EP
    assert (out / "best_trials.png").stat().st_size > 1000
    assert "| trial | seed |" in (out / "summary.md").read_text()


@pytest.mark.slow
def test_sweep_resumes_after_interruption(tmp_path):
    """Ctrl-C a sweep once a trial has reported (and train.py has checkpointed), then
    --resume: the interrupted trials continue with train.py --resume and every trial
    reaches its budget."""
    spec = {**TINY_SWEEP, "num_samples": 1, "seeds": [0, 1],
            "hyperparams": {**TINY_SWEEP["hyperparams"], "n_timesteps": 8192}}
    path = _write(tmp_path, spec)
    sw = tmp_path / "sw"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-m", "agents.sweep", str(path), "--out", str(sw),
                             "--name", "r", "--num-cpus", "2"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sweep_dir = sw / "detumble_ppo_r"
    deadline = time.monotonic() + 600
    try:
        while time.monotonic() < deadline:
            if list((sweep_dir / "tune").glob("*/checkpoint_*/trial.json")):
                break
            if proc.poll() is not None:
                pytest.fail(f"the sweep ended (status {proc.returncode}) before a report")
            time.sleep(0.5)
        else:
            pytest.fail("no trial reported within 600 s")
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    runs = sorted((sweep_dir / "runs").iterdir())
    steps_at_stop = {r.name: max((int(x["timesteps"]) for x in _rows(r / "metrics.csv")),
                                 default=0) if (r / "metrics.csv").exists() else 0
                     for r in runs}
    assert min(steps_at_stop.values(), default=0) < 8192  # something was left to do
    import ray
    try:
        out = sweep.main(["--resume", str(sweep_dir), "--num-cpus", "2"])
    finally:
        ray.shutdown()
    rows = _rows(out / "summary.csv")
    assert len(rows) == 2 and all(r["status"] == "complete" for r in rows)
    resumed = 0
    for r in rows:
        run = Path(r["run_dir"])
        assert max(int(x["timesteps"]) for x in _rows(run / "metrics.csv")) >= 8192
        args = json.loads((run / "args.json").read_text())
        resumed += "resume_args" in args
    assert resumed >= 1  # at least one trial continued from its checkpoint
