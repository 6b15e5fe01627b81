"""Gymnasium environments: CubeSat/Detumble-v0, Pointing-v0, Mission-v0 and GroundTarget-v0
(single and vector)."""

from .._jit_notice import compile_notice

# the physics modules compile their numpy ufuncs (guvectorize) when first imported
with compile_notice("the simulator's array functions"):
    from .base import CubeSatEnv, CubeSatVectorEnv
    from .core import BatchCore
    from .detumble import DetumbleEnv, DetumbleVectorEnv
    from .ground_target import GroundTargetEnv, GroundTargetVectorEnv
    from .mission import MissionEnv, MissionVectorEnv
    from .pointing import PointingEnv, PointingVectorEnv
    from .spec import EnvSpec, resolve

__all__ = ["BatchCore", "CubeSatEnv", "CubeSatVectorEnv", "DetumbleEnv", "DetumbleVectorEnv",
           "EnvSpec", "GroundTargetEnv", "GroundTargetVectorEnv", "MissionEnv", "MissionVectorEnv", "PointingEnv", "PointingVectorEnv",
           "resolve"]
