"""The shipped residual pointing agent (models/pointing_residual_ppo: PPO correction on the tuned
quaternion PD): loads with load_agent in a fresh process, rebuilds the PD under it from the
parameters frozen in its config.yaml, acts as clip(PD + scale * policy, -1, 1) on Pointing-v0's
raw observation, and settles the first evaluation seeds as its metrics.json says."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from cubesat_env.tasks import ENV_ID  # noqa: E402
from tests._shipped import acts_in_fresh_process, pointing_child  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "pointing_residual_ppo"
F32 = np.finfo(np.float32).eps

CHILD = pointing_child(
    'assert agent.kind == "residual_ppo" and type(agent.base).__name__ == "QuaternionPDAgent"')


def test_shipped_residual_agent_loads_and_acts_in_a_fresh_process():
    acts_in_fresh_process(MODEL, CHILD)


def test_shipped_residual_agent_is_the_frozen_pd_plus_scaled_policy():
    """The action is rebuilt here from config.yaml's frozen PD parameters and the SB3 policy on
    the normalised observation, not through load_agent's own sum."""
    from agents import baselines
    from agents.rl import load_agent
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    cfg = yaml.safe_load((MODEL / "config.yaml").read_text())
    res = cfg["residual"]
    assert res["base"] == "pd_tuned" and res["class"] == "QuaternionPDAgent"
    agent = load_agent(MODEL)
    assert agent.kind == "residual_ppo" and "pd_tuned" in agent.label
    venv = CubeSatSB3VecEnv(ENV_ID["pointing"], num_envs=8, seed=1000, **agent.env_kwargs)
    pd = baselines.QuaternionPDAgent(venv.core.spec, **res["params"])
    obs = venv.reset()
    for _ in range(3):
        pi, _ = agent.model.predict(agent.normalize_obs(obs), deterministic=True)
        base = pd.predict(obs)[0].astype(np.float64)
        want = np.clip(base + res["scale"] * np.clip(pi, -1, 1), -1, 1)
        got, _ = agent.predict(obs)
        # one float32 rounding of the sum (|a| <= 1)
        np.testing.assert_allclose(got, want, rtol=0, atol=2 * F32)
        assert not np.allclose(got, base)  # the learned correction is there
        obs, *_ = venv.step(got)


@pytest.mark.slow
def test_shipped_residual_beats_the_tuned_pd_on_the_first_seeds():
    """metrics.json's claim (the PD's settle rate, with shorter settle times and a smaller
    steady-state error than the tuned PD's on seeds 1000-1099) holds on seeds 1000-1007, both
    agents run by the benchmark loop on the same initial conditions. A broken load (no policy
    correction, or a base other than the frozen PD) gives the PD's figures or worse."""
    from agents.benchmark import benchmark
    from agents.rl import load_agent

    doc = json.loads((MODEL / "metrics.json").read_text())
    assert doc["benchmark"]["summary"]["success_rate"] >= 0.95
    agent = load_agent(MODEL)
    res = benchmark(ENV_ID["pointing"], [agent, "pd_tuned"], 8, 1000, progress=False)
    (name, ours), (_, pd) = res["results"].items()
    assert name != "pd_tuned"

    def figures(ep):
        settle = np.asarray(ep["settle_s"], dtype=float)
        ss = np.asarray(ep["steady_state_err_deg"], dtype=float)
        ok = np.isfinite(settle)
        return ok.sum(), np.median(settle[ok]), np.median(ss[ok])

    n_ours, settle_ours, ss_ours = figures(ours)
    n_pd, settle_pd, ss_pd = figures(pd)
    assert n_ours >= n_pd >= 1
    assert settle_ours < settle_pd and ss_ours < ss_pd
