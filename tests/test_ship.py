"""agents.ship: a shipped folder loads with load_agent, acts as the run's own policy, and its
metrics.json is what agents.benchmark measures on the same seeds; the shipped detumble model."""

from __future__ import annotations

import json
import os
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

pytest.importorskip("stable_baselines3")

from agents import ship, train  # noqa: E402
from agents.benchmark import benchmark  # noqa: E402
from agents.rl import load_agent  # noqa: E402
from cubesat_env.envs import DetumbleVectorEnv  # noqa: E402
from cubesat_env.tasks import ENV_ID  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"overrides": {"task": {"max_episode_s": 120}}}


def test_ship_tiny_run(tmp_path):
    run = train.main(["--env", ENV_ID["detumble"], "--algo", "ppo", "--n-envs", "8",
                      "--total-steps", "1024", "--eval-freq", "0", "--eval-episodes", "1",
                      "--out", str(tmp_path), "--name", "tiny", "--no-progress",
                      "--env-kwargs", "overrides.task.max_episode_s=120", "--hyperparams",
                      "n_steps=64", "batch_size=256", "n_epochs=1",
                      "policy_kwargs.net_arch=[16,16]"])
    out = ship.ship(run, tmp_path / "models" / "detumble_ppo", episodes=3, seed=1000,
                    progress=False, env_kwargs=SHORT)
    assert sorted(p.name for p in out.iterdir()) == ["config.yaml", "metrics.json",
                                                     "model.zip", "vecnormalize.pkl"]
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["env_id"] == ENV_ID["detumble"] and doc["algo"] == "ppo"
    assert doc["training"]["env_steps"] == 1024
    shipped, original = load_agent(out), load_agent(run)
    obs = DetumbleVectorEnv(num_envs=4).reset(seed=3)[0]
    np.testing.assert_array_equal(shipped.predict(obs)[0], original.predict(obs)[0])
    # the summary is the benchmark's, on the same seeds (deterministic: exact)
    row = next(iter(benchmark(ENV_ID["detumble"], [original], 3, 1000, SHORT,
                              progress=False)["rows"].values()))
    summ = doc["benchmark"]["summary"]
    for k in ("success_rate", "return_mean", "mtq_energy_j_median", "dipole_effort_mean"):
        assert summ[k] == row[k], k
    with pytest.raises(FileNotFoundError, match="model.zip"):
        ship.ship(tmp_path, tmp_path / "x", episodes=1)


SHIPPED = ROOT / "models" / "detumble_ppo"


@pytest.mark.skipif(not SHIPPED.exists(), reason="no shipped detumble model")
def test_shipped_detumble_model_loads():
    agent = load_agent(SHIPPED)
    assert agent.env_id == ENV_ID["detumble"]
    obs = DetumbleVectorEnv(num_envs=2).reset(seed=0)[0]
    a = agent.predict(obs)[0]
    assert a.shape == (2, 3) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    doc = json.loads((SHIPPED / "metrics.json").read_text())
    assert doc["benchmark"]["seeds"] == [1000, 1099]
    assert sum(p.stat().st_size for p in SHIPPED.iterdir()) < 2_000_000


@pytest.mark.slow
@pytest.mark.skipif(not SHIPPED.exists(), reason="no shipped detumble model")
def test_shipped_detumble_model_reproduces_its_metrics():
    doc = json.loads((SHIPPED / "metrics.json").read_text())
    row = next(iter(benchmark(ENV_ID["detumble"], [load_agent(SHIPPED)], 100, 1000,
                              progress=False)["rows"].values()))
    ref = doc["benchmark"]["summary"]
    # bit-identical on the machine that wrote metrics.json; elsewhere a different rounding of
    # the chaotic closed loop may move a threshold crossing by a control period or two
    # (1 control period = 1 s; energy: a couple of periods at the coils' ~0.5 W of ~300 J)
    period_orbits = 1.0 / doc["benchmark"]["orbit_period_s"]
    assert row["success_rate"] == ref["success_rate"]
    for k in ("detumble_orbits_median", "detumble_orbits_p95"):
        assert abs(row[k] - ref[k]) <= 2 * period_orbits + 1e-12, k
    assert row["mtq_energy_j_median"] == pytest.approx(ref["mtq_energy_j_median"], rel=0.01)
