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
