"""Train a stable-baselines3 agent on a CubeSat task: a thin wrapper of :mod:`agents.train`
(``python -m agents.train`` and the ``cubesat-train`` command are the same program).

    python train.py --env detumble --algo ppo
    python train.py --help
"""

import sys

from agents.train import cli

if __name__ == "__main__":
    sys.exit(cli())
