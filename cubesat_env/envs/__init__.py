"""The Gymnasium front ends of the tasks of :mod:`cubesat_env.tasks` (single and vector envs).

"Env" here is the Gym env; the space environment (field, Sun, atmosphere, disturbances) is
:mod:`cubesat_env.simulator`'s, configured by a task file's ``environment:`` section."""

from .._jit_notice import compile_notice

# the physics modules compile their numpy ufuncs (guvectorize) when first imported
with compile_notice("the simulator's array functions"):
    from .base import CubeSatEnv, CubeSatVectorEnv
    from .core import BatchCore
    from .detumble import DetumbleEnv, DetumbleVectorEnv
    from .ground_target import GroundTargetEnv, GroundTargetVectorEnv
    from .mission import MissionEnv, MissionVectorEnv
    from .pointing import PointingEnv, PointingVectorEnv
    from .spec import TaskConfig, resolve

__all__ = ["BatchCore", "CubeSatEnv", "CubeSatVectorEnv", "DetumbleEnv", "DetumbleVectorEnv",
           "GroundTargetEnv", "GroundTargetVectorEnv", "MissionEnv", "MissionVectorEnv",
           "PointingEnv", "PointingVectorEnv", "TaskConfig", "resolve"]
