"""The RL algorithms train.py, load_agent and the benchmark know, by name: stable-baselines3's
PPO and SAC, and sb3-contrib's TQC (truncated quantile critics, Kuznetsov et al. 2020), an
optional import (``pip install sb3-contrib``, in the project's ``train`` extra).

Off-policy algorithms (SAC, TQC) on the batched adapter step all n_envs lanes at once: one
collection is ``train_freq`` steps of every lane (``train_freq x n_envs`` transitions into the
replay buffer), followed by ``gradient_steps`` updates of ``batch_size`` samples.
"""

from __future__ import annotations

#: algorithm name -> (module, class); the module is imported only when the class is needed
ALGO_CLASSES: dict[str, tuple[str, str]] = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "tqc": ("sb3_contrib", "TQC"),
}
ALGOS = tuple(ALGO_CLASSES)
#: the off-policy algorithms (a replay buffer, saved with checkpoints)
OFF_POLICY = ("sac", "tqc")


def algo_class(algo: str):
    """The SB3 class of an algorithm name; ValueError for an unknown name, ImportError naming
    the package to install for TQC without sb3-contrib."""
    if algo not in ALGO_CLASSES:
        raise ValueError(f"algo {algo!r} is not one of {list(ALGOS)}")
    module, cls = ALGO_CLASSES[algo]
    try:
        mod = __import__(module, fromlist=[cls])
    except ImportError as e:
        raise ImportError(f"algo {algo!r} needs the {module.replace('_', '-')} package "
                          f"(pip install {module.replace('_', '-')}, or the project's train "
                          f"extra: pip install -e '.[train]'): {e}") from None
    return getattr(mod, cls)
