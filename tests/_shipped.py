"""Shared check of the shipped-agent tests: a model folder loads with ``agents.rl.load_agent``
in a fresh process (nothing of the test session's imports or caches in memory) and acts."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the files ``python -m agents.ship`` writes into a model folder
SHIPPED_FILES = ["config.yaml", "metrics.json", "model.zip", "vecnormalize.pkl"]


def acts_in_fresh_process(model: Path, child: str) -> None:
    """Assert the folder holds the shipped files and that ``child`` (Python source with a
    ``{path!r}`` field for the folder; it must print "acted" last) succeeds in a new
    interpreter run from the checkout."""
    assert sorted(p.name for p in model.iterdir()) == SHIPPED_FILES
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_WAIT_POLICY": "PASSIVE"}
    out = subprocess.run([sys.executable, "-c", child.format(path=str(model))], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("acted")


#: the child of the shipped Pointing agents' tests: load, build the env the agent was trained
#: on (its observation switches), 4 steps with finite actions inside the box; "{check}" takes
#: one more line of the caller's (after the load)
POINTING_CHILD = """
import numpy as np
from agents.rl import load_agent
from cubesat_env.envs import PointingEnv
from cubesat_env.tasks import ENV_ID
agent = load_agent({path!r})
{check}
env = PointingEnv(**agent.env_kwargs)  # its observation switches (obs_last_action)
obs, _ = env.reset(seed=1000)
assert agent.env_id == ENV_ID["pointing"] and obs.shape == (agent.obs_dim,)
for _ in range(4):
    a, _ = agent.predict(obs)
    assert a.shape == env.action_space.shape and a.dtype == np.float32
    assert np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1)
    obs, *_ = env.step(a)
print("acted")
"""


def pointing_child(check: str = "pass") -> str:
    """:data:`POINTING_CHILD` with the caller's check line, ready for
    :func:`acts_in_fresh_process` (its ``{path!r}`` field left to fill)."""
    return POINTING_CHILD.replace("{check}", check)
