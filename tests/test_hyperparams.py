"""agents.rl's hyperparameter files: number spellings, rl-zoo3's string forms, the train.py
entry, and that rl-zoo3 and train.py read the shipped files into the same settings."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
import yaml

from agents.rl import (
    ALGOS,
    ENV_IDS,
    HYPERPARAMS_DIR,
    PROJECT_SCHEMA,
    TRAIN_KEYS,
    ConfigError,
    load_yaml,
    parse_number,
    parse_overrides,
    parse_python_literal,
    resolve_hyperparams,
    sb3_kwargs,
)
from cubesat_env.tasks import ENV_ID

DET = ENV_ID["detumble"]

SPELLINGS = [("1e-3", 1e-3), ("1E-3", 1e-3), ("1.0e-3", 1e-3), ("1.e-3", 1e-3), ("+1e-3", 1e-3),
             (".001", 1e-3), ("0.001", 1e-3), ("1e-03", 1e-3), ("10e-4", 1e-3)]
INT_SPELLINGS = [("3e4", 30000), ("3E4", 30000), ("30_000", 30000), ("3.0e4", 30000),
                 ("30000.0", 30000), ("30000", 30000), ("3e+4", 30000)]


@pytest.mark.parametrize("text, value", SPELLINGS + INT_SPELLINGS)
def test_parse_number(text, value):
    assert parse_number(text) == value


@pytest.mark.parametrize("text", ["1e", "e3", "1e-3x", "1__0", "_1", "1_", "inf", "nan", "0x10",
                                  "", "1,5", "--1"])
def test_parse_number_rejects(text):
    with pytest.raises(ValueError):
        parse_number(text)


@pytest.mark.parametrize("text, value", SPELLINGS)
def test_learning_rate_spellings_cli(text, value):
    """Before: '1e-3' (a string in YAML 1.1) was refused ("expected a number or 'lin_<x>'")."""
    hp, _ = resolve_hyperparams("ppo", DET, parse_overrides([f"learning_rate={text}"]))
    assert hp["learning_rate"] == pytest.approx(value, rel=4 * np.finfo(float).eps)
    hp, _ = resolve_hyperparams("ppo", DET, parse_overrides([f"clip_range=lin_{text}"]))
    sched = sb3_kwargs("ppo", hp)["clip_range"]
    assert sched(1.0) == pytest.approx(value, rel=4 * np.finfo(float).eps)
    assert sched(0.5) == pytest.approx(value / 2, rel=4 * np.finfo(float).eps)


@pytest.mark.parametrize("text, value", INT_SPELLINGS)
def test_integer_spellings_cli_and_file(tmp_path, text, value):
    hp, _ = resolve_hyperparams("ppo", DET, parse_overrides([f"n_timesteps={text}",
                                                             f"batch_size={text}"]))
    assert hp["n_timesteps"] == value and type(hp["n_timesteps"]) is int
    path = tmp_path / "ppo.yaml"
    path.write_text(f"default:\n  n_envs: 4\n  n_timesteps: {text}\n  learning_rate: 1e-3\n"
                    f"  clip_range: lin_2E-1\n  gae_lambda: .5\n  batch_size: 1_024\n")
    hp, _ = resolve_hyperparams("ppo", DET, path=path)
    assert hp["n_timesteps"] == value and hp["learning_rate"] == 1e-3
    assert hp["gae_lambda"] == 0.5 and hp["batch_size"] == 1024
    assert hp["clip_range"] == "lin_0.2"  # rl-zoo3 splits "lin_<x>" at its one "_"


def test_bad_numbers_still_refused(tmp_path):
    for bad, key in (("learning_rate=1e-3x", "learning_rate"), ("n_envs=2.5e0", "n_envs"),
                     ("learning_rate=lin_1e", "learning_rate"), ("gamma=2e0", "gamma")):
        with pytest.raises(ConfigError, match=f"{key}:"):
            resolve_hyperparams("ppo", DET, parse_overrides([bad]))


def test_loader_reads_yaml12_floats_only():
    assert load_yaml("a: 1e-3\nb: 3e4\nc: 1_000\nd: .5\ne: '1e-3'\nf: 1.0.0\ng: 0x10") == {
        "a": 1e-3, "b": 3e4, "c": 1000, "d": 0.5, "e": "1e-3", "f": "1.0.0", "g": 16}


@pytest.mark.parametrize("algo", ALGOS)
def test_shipped_files_read_the_same_by_plain_yaml(algo):
    """rl-zoo3 reads the files with yaml.safe_load: every number in them must be one there too
    (a "1e-3" would reach rl-zoo3 as a string)."""
    text = (HYPERPARAMS_DIR / f"{algo}.yaml").read_text()
    assert yaml.safe_load(text) == load_yaml(text)


def test_python_literal_is_parsed_not_evaluated():
    assert parse_python_literal("dict(net_arch=dict(pi=[64], vf=[32, 32]), "
                                "activation_fn=nn.ReLU, log_std_init=-1.5, ortho_init=False)") \
        == {"net_arch": {"pi": [64], "vf": [32, 32]}, "activation_fn": "relu",
            "log_std_init": -1.5, "ortho_init": False}
    assert parse_python_literal("{'norm_obs': True, 'clip_obs': 5.0}") == {
        "norm_obs": True, "clip_obs": 5.0}
    for bad in ("__import__('os').system('true')", "dict(a=open('x'))", "nn.Module",
                "dict(**x)", "dict(a=1 + 2)", "lambda: 0"):
        with pytest.raises(ValueError):
            parse_python_literal(bad)


def test_policy_kwargs_and_normalize_forms():
    hp, _ = resolve_hyperparams("ppo", DET, parse_overrides([
        'policy_kwargs=dict(net_arch=[32], activation_fn=nn.Tanh)', "normalize=true"]))
    assert hp["policy_kwargs"] == {"net_arch": [32], "activation_fn": "tanh"}
    assert hp["normalize"] == {"norm_obs": True, "norm_reward": True}
    # dotted overrides merge into the file's string form
    hp, _ = resolve_hyperparams("ppo", DET, parse_overrides([
        "policy_kwargs.net_arch=[16,16]", "normalize.norm_reward=false"]))
    assert hp["policy_kwargs"] == {"net_arch": [16, 16], "activation_fn": "relu",
                                   "log_std_init": 0.0}
    assert hp["normalize"] == {"norm_obs": True, "norm_reward": False}
    import torch.nn as nn
    assert sb3_kwargs("ppo", hp)["policy_kwargs"]["activation_fn"] is nn.ReLU
    for bad, key in (("policy_kwargs=dict(activation_fn=nn.Sigmoid)", "policy_kwargs"),
                     ("policy_kwargs=dict(bogus=1)", "policy_kwargs.bogus"),
                     ("normalize=dict(obs=True)", "normalize.obs")):
        with pytest.raises(ConfigError, match=f"{key}:"):
            resolve_hyperparams("ppo", DET, parse_overrides([bad]))


def test_project_keys_kept_apart(tmp_path):
    path = tmp_path / "ppo.yaml"
    path.write_text("default:\n  n_envs: 4\n  n_timesteps: 10\n  eval_freq_steps: 5\n")
    with pytest.raises(ConfigError, match=r"default: eval_freq_steps: a train.py setting.*"
                                          r"'train.py' entry"):
        resolve_hyperparams("ppo", DET, path=path)
    path.write_text("default:\n  n_envs: 4\n  n_timesteps: 10\ntrain.py:\n  default:\n"
                    "    eval_freq_steps: 5\n    eval_episodes: 3\n  " + DET + ":\n"
                    "    eval_episodes: 7\n")
    hp, src = resolve_hyperparams("ppo", DET, path=path)
    assert (hp["eval_freq_steps"], hp["eval_episodes"]) == (5, 7)
    assert src["entries"] == ["default", "train.py: default", "train.py: " + DET]
    assert not set(sb3_kwargs("ppo", hp)) & set(PROJECT_SCHEMA)
    path.write_text("default:\n  n_envs: 4\n  n_timesteps: 10\ntrain.py:\n  default:\n"
                    "    gamma: 0.9\n")
    with pytest.raises(ConfigError, match=r"train.py: default: gamma: unknown train.py"):
        resolve_hyperparams("ppo", DET, path=path)


def test_env_entry_replaces_default(tmp_path):
    """rl-zoo3's rule: the env id's entry alone (no merge with default)."""
    path = tmp_path / "ppo.yaml"
    path.write_text("default: &d\n  n_envs: 4\n  n_timesteps: 10\n  gamma: 0.9\n"
                    + DET + ":\n  n_envs: 2\n  n_timesteps: 20\n"
                    + ENV_ID["pointing"] + ":\n  <<: *d\n  n_envs: 3\n")
    assert "gamma" not in resolve_hyperparams("ppo", DET, path=path)[0]
    hp, src = resolve_hyperparams("ppo", ENV_ID["pointing"], path=path)
    assert (hp["n_envs"], hp["n_timesteps"], hp["gamma"]) == (3, 10, 0.9)
    assert resolve_hyperparams("ppo", ENV_ID["mission"], path=path)[1]["entries"] == [
        "default"]


# ---------------------------------------------------------------------------------------------
# rl-zoo3 reads the same files into the same settings


def _zoo_settings(algo: str, env_id: str, tmp_path, path=None):
    pytest.importorskip("rl_zoo3")
    from rl_zoo3.exp_manager import ExperimentManager

    import cubesat_env  # noqa: F401  (registers the ids, as --gym-packages does)
    path = path or HYPERPARAMS_DIR / f"{algo}.yaml"
    em = ExperimentManager(argparse.Namespace(), algo, env_id, str(tmp_path / "logs"),
                           config=str(path), eval_freq=-1, verbose=0)
    raw, _ = em.read_hyperparameters()
    kwargs, _, _, _ = em._preprocess_hyperparams(raw)
    return em, kwargs


def _assert_same(algo, env_id, tmp_path, path=None):
    em, zoo = _zoo_settings(algo, env_id, tmp_path, path)
    hp, _ = resolve_hyperparams(algo, env_id, path=path)
    ours = sb3_kwargs(algo, hp)
    assert set(zoo) == set(ours)
    for k, v in ours.items():
        if callable(v) or callable(zoo[k]):  # schedules: SB3 calls them with progress 1 -> 0
            for p in (1.0, 0.5, 0.0):
                assert zoo[k](p) == (v(p) if callable(v) else v), k
        else:
            assert zoo[k] == v, k
    assert (em.n_envs, em.n_timesteps) == (hp["n_envs"], hp["n_timesteps"])
    zoo_norm = {k: v for k, v in em.normalize_kwargs.items() if k != "gamma"}
    assert em.normalize and {"norm_obs": True, "norm_reward": True, **zoo_norm} == hp[
        "normalize"]
    assert em.normalize_kwargs.get("gamma") == hp.get("gamma")
    assert not set(TRAIN_KEYS) & set(zoo)
    return hp


@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_zoo_and_train_py_resolve_the_same(algo, env_id, tmp_path):
    """rl-zoo3's own loader (ExperimentManager) and agents.rl on the shipped files: the same
    constructor kwargs, lanes, steps and VecNormalize settings."""
    _assert_same(algo, env_id, tmp_path)


@pytest.mark.parametrize("algo, text", [
    ("ppo", "default:\n  n_envs: 3\n  n_timesteps: 3000\n  policy: MlpPolicy\n"
            "  learning_rate: lin_3.0e-4\n  clip_range: lin_0.2\n  gamma: 0.9\n"
            "  policy_kwargs: 'dict(net_arch=dict(pi=[32], vf=[64, 64]), "
            "activation_fn=nn.ELU, ortho_init=False)'\n"
            "  normalize: {norm_obs: true, norm_reward: false, clip_obs: 5.0}\n"
            "train.py:\n  default: {eval_episodes: 2}\n"),
    ("sac", ENV_ID["pointing"] + ":\n  n_envs: 2\n  n_timesteps: 1000\n  policy: MlpPolicy\n"
            "  train_freq: [2, step]\n  ent_coef: auto_0.1\n  learning_rate: lin_1.0e-3\n"
            "  normalize: true\n  policy_kwargs: 'dict(net_arch=dict(pi=[8], qf=[16]), "
            "n_critics=3, activation_fn=nn.LeakyReLU)'\n"),
])
def test_zoo_and_train_py_resolve_the_same_other_forms(algo, text, tmp_path):
    """Schedules, dict net_arch, normalize as a mapping or true, tuples, auto_<init>."""
    path = tmp_path / f"{algo}.yaml"
    path.write_text(text)
    hp = _assert_same(algo, ENV_ID["pointing"], tmp_path, path)
    assert isinstance(hp["learning_rate"], str)  # a schedule reached both


def test_env_kwargs_overrides_merge_at_every_depth():
    """--env-kwargs overrides.task.reward.<term>=... over the Pointing entry's
    env_kwargs {overrides: {task: {reward: {terminal: 10}}}}: both weights survive (before,
    the one-level merge replaced the entry's whole 'overrides', dropping terminal: 10)."""
    pt = ENV_ID["pointing"]
    base, _ = resolve_hyperparams("ppo", pt)
    assert base["env_kwargs"]["overrides"]["task"]["reward"]["terminal"] == 10.0
    hp, _ = resolve_hyperparams("ppo", pt, {"env_kwargs": {
        "overrides": {"task": {"reward": {"effort": 0.1}}}, "spacecraft": "6U"}})
    reward = hp["env_kwargs"]["overrides"]["task"]["reward"]
    assert reward == {**base["env_kwargs"]["overrides"]["task"]["reward"], "effort": 0.1}
    assert reward["terminal"] == 10.0
    assert hp["env_kwargs"]["spacecraft"] == "6U"
    hp, _ = resolve_hyperparams("ppo", pt, {"env_kwargs": {
        "overrides": {"task": {"reward": {"terminal": 1.0}}}}})  # a leaf still replaces
    assert hp["env_kwargs"]["overrides"]["task"]["reward"] == {
        **base["env_kwargs"]["overrides"]["task"]["reward"], "terminal": 1.0}
