"""The shipped residual detumble agent (models/detumble_residual_ppo): a residual PPO on the
tuned B-dot whose base is frozen in its config.yaml (a later re-tune does not change it),
acting as clip(B-dot + scale x policy) on Detumble-v0's observation, and (slow) reproducing
its metrics.json figures on the benchmark's 100 seeds (the loop is deterministic: seeded
episodes, deterministic policy, so the medians match to rounding)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from cubesat_env.tasks import ENV_ID  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "detumble_residual_ppo"
DET = ENV_ID["detumble"]


def test_shipped_residual_agent_is_bdot_plus_its_policy():
    from agents.baselines import BDotAgent
    from agents.rl import load_agent
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    assert sorted(p.name for p in MODEL.iterdir()) == ["config.yaml", "metrics.json",
                                                       "model.zip", "vecnormalize.pkl"]
    agent = load_agent(MODEL)
    assert agent.kind == "residual_ppo" and agent.env_id == DET
    res = agent.residual
    assert res["base"] == "bdot_tuned" and res["class"] == "BDotAgent"
    venv = CubeSatSB3VecEnv(DET, num_envs=4, seed=1000)
    obs = venv.reset()
    bdot = BDotAgent(venv.core.spec, **res["params"])
    pi, _ = agent.model.predict(agent.normalize_obs(obs), deterministic=True)
    want = np.clip(bdot.predict(obs)[0].astype(np.float64)
                   + res["scale"] * np.clip(pi, -1, 1), -1, 1)
    got, _ = agent.predict(obs)
    np.testing.assert_allclose(got, want, rtol=0, atol=2 * np.finfo(np.float32).eps)
    assert got.shape == (4, 3) and got.dtype == np.float32


@pytest.mark.slow
def test_shipped_residual_metrics_hold_on_the_benchmark_seeds():
    from agents.benchmark import benchmark
    from agents.rl import load_agent

    doc = json.loads((MODEL / "metrics.json").read_text())["benchmark"]
    out = benchmark(DET, [load_agent(MODEL)], doc["episodes"], doc["seeds"][0], progress=False)
    ep = next(iter(out["results"].values()))
    want = doc["summary"]
    # the same seeded episodes: the medians are those of metrics.json up to float rounding
    assert np.nanmedian(ep["detumble_orbits"]) == pytest.approx(
        want["detumble_orbits_median"], rel=1e-9)
    assert np.nanmedian(ep["mtq_energy_j"]) == pytest.approx(
        want["mtq_energy_j_median"], rel=1e-9)
    assert np.mean(ep["success"]) == want["success_rate"]
