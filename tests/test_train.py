"""train.py and agents.rl: run folders, loading agents on every front end, resume, Ctrl-C,
hyperparameter validation. Tiny runs (a few thousand steps, small nets, 300-s episodes)."""

from __future__ import annotations

import csv
import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

pytest.importorskip("stable_baselines3")

import cubesat_env  # noqa: E402, F401
from agents import train  # noqa: E402
from agents.rl import (  # noqa: E402
    ALGOS,
    ENV_IDS,
    ConfigError,
    load_agent,
    load_hyperparams_file,
    resolve_hyperparams,
)
from cubesat_env.envs import DetumbleVectorEnv  # noqa: E402
from cubesat_env.envs.sb3 import CubeSatSB3VecEnv  # noqa: E402
from cubesat_env.tasks import ENV_ID

ROOT = Path(train.__file__).resolve().parents[1]
SHORT = ["--env-kwargs", "overrides.task.max_episode_s=300"]
TINY_PPO = ["--hyperparams", "n_steps=64", "batch_size=256", "n_epochs=1",
            "policy_kwargs.net_arch=[16,16]", "log_freq_steps=512"]


def _tiny(tmp: Path, *extra: str, name: str = "tiny") -> list[str]:
    return ["--env", ENV_ID["detumble"], "--algo", "ppo", "--n-envs", "8",
            "--total-steps", "2048", "--eval-freq", "1024", "--eval-episodes", "2",
            "--checkpoint-freq", "1024", "--out", str(tmp), "--name", name, "--no-progress",
            *SHORT, *TINY_PPO, *extra]


def _rows(run: Path) -> list[dict]:
    with open(run / "metrics.csv") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return train.main(_tiny(tmp_path_factory.mktemp("runs")))


def test_help():
    r = subprocess.run([sys.executable, str(ROOT / "train.py"), "--help"], capture_output=True,
                       text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 0, r.stderr
    for flag in ("--env", "--algo", "--resume", "--hyperparams", "--env-kwargs", "--eval-freq"):
        assert flag in r.stdout


def test_run_folder(run_dir):
    assert run_dir.name == "detumble_ppo_tiny"
    for f in ("model.zip", "vecnormalize.pkl", "config.yaml", "args.json", "metrics.csv"):
        assert (run_dir / f).is_file(), f
    assert sorted(p.name for p in (run_dir / "checkpoints").glob("ckpt_*.zip")) == [
        "ckpt_1024.zip", "ckpt_2048.zip"]
    rows = _rows(run_dir)
    # a training-statistics row every rollout of 8 x 64 (log_freq_steps 512), evaluations at
    # 1024 and at the end
    assert [int(r["timesteps"]) for r in rows] == [512, 1024, 1536, 2048]
    assert [r["agent_success_rate"] != "" for r in rows] == [False, True, False, True]
    assert {"agent_success_rate", "baseline_detumble_orbits_median", "wall_s"} <= set(rows[0])
    # B-dot cannot detumble in 300 s: the baseline figures are the real (0 %) result
    assert float(rows[-1]["baseline_success_rate"]) == 0.0
    import yaml
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert cfg["hyperparams"]["n_envs"] == 8 and cfg["hyperparams"]["n_steps"] == 64
    assert cfg["env_kwargs"] == {"overrides": {"task": {"max_episode_s": 300}}}
    assert cfg["env_spec"]["max_episode_s"] == 300.0
    assert cfg["hyperparams_sources"]["entries"] == [
        ENV_ID["detumble"], "train.py: default", f"train.py: {ENV_ID['detumble']}"]


def test_load_agent_front_ends(run_dir):
    agent = load_agent(run_dir)
    assert (agent.env_id, agent.algo, agent.name) == (ENV_ID["detumble"], "ppo", run_dir.name)
    src = agent.env_kwargs["observation_source"]  # pinned: the source it was trained on
    assert src in ("sensors", "estimate", "truth")
    assert agent.env_kwargs["overrides"] == {"task": {"max_episode_s": 300}}
    seed, n = 5, 4
    kw = {"observation_source": src}
    single = gym.make(ENV_ID["detumble"], max_episode_steps=None, **kw)
    obs1, _ = single.reset(seed=seed + 2)
    venv = DetumbleVectorEnv(num_envs=n, **kw)
    obs_v, _ = venv.reset(seed=seed)
    sb3 = CubeSatSB3VecEnv(ENV_ID["detumble"], num_envs=n, seed=seed, **kw)
    obs_s = sb3.reset()
    np.testing.assert_array_equal(obs_v, obs_s)
    np.testing.assert_array_equal(obs_v[2], obs1)
    a1, _ = agent.predict(obs1)
    a_v, _ = agent.predict(obs_v)
    a_s, _ = agent.predict(obs_s)
    assert a1.shape == (3,) and a_v.shape == (n, 3) and a_s.shape == (n, 3)
    assert a1.dtype == a_v.dtype == a_s.dtype == np.float32
    np.testing.assert_array_equal(a_v, a_s)
    # a single row vs a batch: torch's float32 matmul may differ by an ulp (~1e-7 relative)
    np.testing.assert_allclose(a_v[2], a1, rtol=1e-5, atol=1e-6)
    assert np.all(np.abs(a_v) <= 1.0)
    # the saved VecNormalize statistics are applied (not the raw observation)
    with open(run_dir / "vecnormalize.pkl", "rb") as f:
        vn = pickle.load(f)
    norm = np.clip((obs_v - vn.obs_rms.mean) / np.sqrt(vn.obs_rms.var + vn.epsilon),
                   -vn.clip_obs, vn.clip_obs).astype(np.float32)
    np.testing.assert_array_equal(agent.model.predict(norm, deterministic=True)[0], a_v)
    assert not np.allclose(norm, obs_v)
    # acts in the env (one step of each front end)
    single.step(a1)
    venv.step(a_v)
    sb3.step(a_s)
    with pytest.raises(ValueError, match="shape"):
        agent.predict(np.zeros(7))


def test_resume_appends(run_dir, tmp_path):
    import shutil
    run = tmp_path / run_dir.name
    shutil.copytree(run_dir, run)
    before = _rows(run)
    out = train.main(["--resume", str(run), "--total-steps", "3072", "--no-progress"])
    assert out == run
    after = _rows(run)
    assert after[:len(before)] == before and len(after) > len(before)
    steps = [int(r["timesteps"]) for r in after]
    assert steps == sorted(steps) and steps[-1] >= 3072
    assert float(after[-1]["wall_s"]) >= float(before[-1]["wall_s"])
    assert load_agent(run).model.num_timesteps >= 3072
    assert (run / "checkpoints" / f"ckpt_{steps[-1]}.zip").exists()


def test_keyboard_interrupt_leaves_checkpoint(tmp_path):
    from stable_baselines3.common.callbacks import BaseCallback

    class Interrupt(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps >= 800:
                raise KeyboardInterrupt
            return True

    with pytest.raises(KeyboardInterrupt):
        train.main(_tiny(tmp_path, name="ctrlc"), extra_callbacks=[Interrupt()])
    run = tmp_path / "detumble_ppo_ctrlc"
    ck = list((run / "checkpoints").glob("interrupted_*.zip"))
    assert len(ck) == 1 and int(ck[0].stem.split("_")[1]) >= 800
    agent = load_agent(ck[0])
    obs = np.zeros((2, 9), np.float32)
    assert agent.predict(obs)[0].shape == (2, 3)
    assert load_agent(run).model.num_timesteps == agent.model.num_timesteps
    # and it resumes from that checkpoint
    train.main(["--resume", str(run), "--total-steps", "1600", "--no-progress"])
    assert int(_rows(run)[-1]["timesteps"]) >= 1600


def test_sac_tiny(tmp_path):
    run = train.main(["--env", ENV_ID["pointing"], "--algo", "sac", "--n-envs", "4",
                      "--total-steps", "400", "--eval-freq", "0", "--eval-episodes", "2",
                      "--out", str(tmp_path), "--name", "s", "--no-progress", "--env-kwargs",
                      "overrides.task.max_episode_s=20", "--hyperparams", "learning_starts=100",
                      "batch_size=64", "policy_kwargs.net_arch=[16,16]", "buffer_size=2000"])
    agent = load_agent(run)
    assert agent.algo == "sac" and agent.env_id == ENV_ID["pointing"]
    venv = CubeSatSB3VecEnv(ENV_ID["pointing"], num_envs=3, seed=1)
    a, _ = agent.predict(venv.reset())
    assert a.shape == (3, venv.action_space.shape[0]) and a.dtype == np.float32
    assert "agent_steady_state_err_deg_median" in _rows(run)[-1]


@pytest.mark.parametrize("algo", ALGOS)
def test_shipped_hyperparams_valid(algo):
    table, _ = load_hyperparams_file(algo)
    assert "default" in table
    for env_id in ENV_IDS:
        hp, src = resolve_hyperparams(algo, env_id)
        assert hp["n_envs"] >= 1 and hp["n_timesteps"] >= 1


@pytest.mark.parametrize("entry, key", [
    ({"bogus_key": 1}, "bogus_key"),
    ({"gamma": 1.5}, "gamma"),
    ({"learning_rate": "lin_x"}, "learning_rate"),
    ({"n_envs": 2.5}, "n_envs"),
    ({"policy_kwargs": {"activation_fn": "sigmoid"}}, "policy_kwargs.activation_fn"),
    ({"policy_kwargs": "dict(activation_fn=nn.Sigmoid)"}, "policy_kwargs"),
    ({"learning_rate": "1e-3x"}, "learning_rate"),
    ({"policy_kwargs": {"net_arch": [64, -1]}}, "policy_kwargs.net_arch"),
    ({"normalize": {"norm_obs": "yes"}}, "normalize.norm_obs"),
])
def test_bad_hyperparams_name_file_entry_key(tmp_path, entry, key):
    import yaml
    path = tmp_path / "ppo.yaml"
    path.write_text(yaml.safe_dump({"default": {"n_envs": 4, "n_timesteps": 10},
                                    ENV_ID["detumble"]: entry}))
    with pytest.raises(ConfigError) as e:
        resolve_hyperparams("ppo", ENV_ID["detumble"], path=path)
    msg = str(e.value)
    assert str(path) in msg and ENV_ID["detumble"] in msg and f"{key}:" in msg


def test_bad_entry_and_cli_override(tmp_path):
    import yaml
    path = tmp_path / "sac.yaml"
    path.write_text(yaml.safe_dump({"CubeSat/Nope-v0": {"n_envs": 1}}))
    with pytest.raises(ConfigError, match=r"sac\.yaml: CubeSat/Nope-v0: unknown entry"):
        resolve_hyperparams("sac", ENV_ID["detumble"], path=path)
    with pytest.raises(ConfigError, match=f"<--hyperparams>: {ENV_ID['detumble']}: n_epochs"):
        train.main(["--algo", "sac", "--out", str(tmp_path), "--hyperparams", "n_epochs=3"])
    r = subprocess.run([sys.executable, str(ROOT / "train.py"), "--out", str(tmp_path),
                        "--hyperparams", "gamma=7"], capture_output=True, text=True, cwd=ROOT,
                       timeout=120)
    assert r.returncode != 0 and "gamma" in r.stderr and "ppo.yaml" not in r.stdout


# ---------------------------------------------------------------------------------------------
# rolling training statistics, resume rules, the progress bar's total


def test_rollout_statistics_logged(run_dir):
    """Detumble episodes (here 300 s, 256 steps per lane in the run) do not end inside the run,
    so SB3's episode figures stay empty (before: the only training figures in metrics.csv);
    the per-rollout statistics fill every row."""
    rows = _rows(run_dir)
    for r in rows:
        assert r["train_ep_reward_mean"] == ""
        assert int(r["train_episodes"]) == 0 and r["train_ep_success_frac"] == ""
        # a 5-15 deg/s tumble, B-dot-less random policy: far above the 1 deg/s region
        assert 1.0 < float(r["train_rate_deg_s"]) < 60.0
        assert float(r["train_in_success_frac"]) == 0.0
        assert np.isfinite(float(r["train_reward_per_step"]))
        state, effort = float(r["train_reward_state"]), float(r["train_reward_effort"])
        # no terminal terms inside: reward per step = state + effort terms
        np.testing.assert_allclose(float(r["train_reward_per_step"]), state + effort,
                                   rtol=1e-6, atol=1e-9)


def test_rollout_stats_against_single_envs():
    """RolloutStats against single envs stepped beside it (lane k == a single env seeded s + k;
    rates from omega_bi_b, episodes ended by the 20-s time limit and auto-reset)."""
    from agents.train_stats import RolloutStats
    n, seed, steps = 3, 11, 30
    kw = {"overrides": {"task": {"max_episode_s": 20}}}
    venv = RolloutStats(CubeSatSB3VecEnv(ENV_ID["detumble"], num_envs=n, seed=seed, **kw))
    singles = [gym.make(ENV_ID["detumble"], max_episode_steps=None, **kw) for _ in range(n)]
    for k, e in enumerate(singles):
        e.reset(seed=seed + k)
    venv.reset()
    rng = np.random.default_rng(0)
    rates, rewards, ended = [], [], 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        venv.step(a)
        for k, e in enumerate(singles):
            _, r, term, trunc, info = e.step(a[k])
            rates.append(np.degrees(np.linalg.norm(info["omega_bi_b"])))
            rewards.append(r)
            if term or trunc:
                ended += 1
                e.reset()
    assert venv.lane_steps == n * steps
    out = venv.pop()
    eps = 1e-12 * steps
    np.testing.assert_allclose(out["train_rate_deg_s"], np.mean(rates), rtol=eps + 1e-12)
    # rewards reach SB3 as float32
    np.testing.assert_allclose(out["train_reward_per_step"], np.mean(rewards), rtol=1e-6)
    assert out["train_episodes"] == ended == n  # each lane's 20-s episode ended once
    assert out["train_ep_success_frac"] == 0.0
    assert venv.lane_steps == 0 and venv.pop()["train_reward_per_step"] == ""


def test_resume_finished_run_stops(run_dir, tmp_path, capsys):
    """Before: a finished run re-evaluated and appended a duplicate row."""
    import shutil
    run = tmp_path / run_dir.name
    shutil.copytree(run_dir, run)
    before = (run / "metrics.csv").read_text(), (run / "config.yaml").read_text()
    capsys.readouterr()
    # flags that agree with the run's config are accepted
    assert train.main(["--resume", str(run), "--no-progress", "--algo", "ppo", "--env",
                       ENV_ID["detumble"], "--n-envs", "8"]) == run
    assert "is finished: 2048 env steps trained" in capsys.readouterr().out
    assert train.main(["--resume", str(run), "--total-steps", "1000", "--no-progress"]) == run
    assert ((run / "metrics.csv").read_text(), (run / "config.yaml").read_text()) == before


@pytest.mark.parametrize("flags, named", [
    (["--algo", "sac"], "--algo sac (the run's: ppo)"),
    (["--env", ENV_ID["pointing"]], f"--env {ENV_ID['pointing']}"),
    (["--seed", "3"], "--seed 3 (the run's: 0)"),
    (["--n-envs", "16"], "--n-envs 16 (the run's: 8)"),
    (["--hyperparams", "gamma=0.5"], "gamma=0.5 (the run's: 0.995)"),
    (["--env-kwargs", "spacecraft=6U"], "--env-kwargs spacecraft=6U"),
    (["--name", "x"], "--name"),
    (["--hyperparams-file", "configs/hyperparams/ppo.yaml"], "--hyperparams-file"),
])
def test_resume_refuses_conflicting_flags(run_dir, flags, named):
    """Before: silently ignored (the run went on with its own config)."""
    with pytest.raises(ConfigError) as e:
        train.main(["--resume", str(run_dir), "--total-steps", "4096", *flags])
    assert named in str(e.value) and "start a new run" in str(e.value)


def test_progress_total_is_the_real_step_count(tmp_path, monkeypatch, capsys):
    """2500 steps asked, rollouts of 8 x 64 = 512: 2560 really run; the bar says so (before:
    SB3's bar had total 2500 and ended at 2560)."""
    import tqdm.rich

    bars = []

    class Bar:
        def __init__(self, total, **kw):
            self.total, self.n = total, 0
            bars.append(self)

        def update(self, k):
            self.n += k

        def refresh(self):
            pass

        def close(self):
            pass

    monkeypatch.setattr(tqdm.rich, "tqdm", Bar)
    args = [a for a in _tiny(tmp_path, name="bar") if a != "--no-progress"]
    args[args.index("--total-steps") + 1] = "2500"
    args[args.index("--eval-freq") + 1] = "0"
    run = train.main(args)
    assert "0 -> 2560 env steps (n_timesteps 2500" in capsys.readouterr().out
    assert len(bars) == 1 and bars[0].total == 2560 and bars[0].n == 2560
    assert load_agent(run).model.num_timesteps == 2560
    assert train.planned_end(load_agent(run).model, 2560, 2561)[0] == 3072
