"""The task registry: every task of the package, declared once in its own module.

Each module (:mod:`.detumble`, :mod:`.pointing`, :mod:`.mission`) holds one :class:`TaskDef`;
this registry is the only list of them. From it come the Gymnasium registrations
(``import cubesat_env``), the task keys and rules the configuration checks
(:mod:`cubesat_env.envs.spec`), the SB3 adapter's ids, the env choices of ``train.py`` and the
agents' CLIs, the hyperparameter entries, the baselines and the tests' parametrisation. Adding
a task: a module here with its ``TASK``, its name in :data:`_MODULES`, a task file
``configs/tasks/<name>.yaml`` and its front ends (docs/architecture.md).

Light on purpose: no numpy, no numba (the package import reads it).
"""

from __future__ import annotations

from importlib import import_module

from ._def import PER_COIL, PER_WHEEL, ObsField, RewardTerm, Rule, TaskDef, load

#: the task modules, in registration order
_MODULES = ("detumble", "pointing", "mission", "ground_target")

#: task name -> its declaration
TASKS: dict[str, TaskDef] = {
    t.name: t for t in (import_module(f"{__name__}.{m}").TASK for m in _MODULES)}
#: the registered Gymnasium ids, in registration order
ENV_IDS: tuple[str, ...] = tuple(t.env_id for t in TASKS.values())
#: task name -> env id
ENV_ID: dict[str, str] = {t.name: t.env_id for t in TASKS.values()}
#: env id -> task name
TASK_OF: dict[str, str] = {t.env_id: t.name for t in TASKS.values()}
#: env id -> registered max_episode_steps
MAX_EPISODE_STEPS: dict[str, int] = {t.env_id: t.max_episode_steps for t in TASKS.values()}

__all__ = ["ENV_ID", "ENV_IDS", "MAX_EPISODE_STEPS", "PER_COIL", "PER_WHEEL", "TASKS",
           "TASK_OF", "ObsField", "RewardTerm", "Rule", "TaskDef", "by_env_id", "env_id_arg",
           "get", "load", "register_gym"]


def get(name: str) -> TaskDef:
    """The task called ``name`` ("detumble"); ValueError naming the known ones."""
    try:
        return TASKS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown task {name!r}; known: {sorted(TASKS)}") from None


def by_env_id(env_id: str) -> TaskDef:
    """The task registered as ``env_id``; ValueError naming the known ids."""
    try:
        return TASKS[TASK_OF[env_id]]
    except (KeyError, TypeError):
        raise ValueError(f"unknown env id {env_id!r}; known: {sorted(TASK_OF)}") from None


def env_id_arg(text: str) -> str:
    """An env id from a command line: the id itself or the task's name ("detumble")
    (argparse ``type=``; ``choices=ENV_IDS`` then names the ids)."""
    return ENV_ID.get(text, text)


def register_gym() -> None:
    """Register every task's single and vector entry points with Gymnasium (once)."""
    import gymnasium as gym

    for t in TASKS.values():
        if t.env_id not in gym.registry:
            gym.register(id=t.env_id, entry_point=t.env_class,
                         vector_entry_point=t.vector_env_class,
                         max_episode_steps=t.max_episode_steps, disable_env_checker=False)
