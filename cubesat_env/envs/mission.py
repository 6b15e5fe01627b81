"""Gymnasium front ends of the mission task (from separation to the mission pointing,
magnetorquers and wheels); the task itself is declared in :mod:`cubesat_env.tasks.mission`
(its env id, config keys, observation, reward and rules)."""

from __future__ import annotations

from ..tasks import TASKS
from .base import CubeSatEnv, CubeSatVectorEnv

_DOC = """Take a tumbling CubeSat from separation to the mission pointing.

    The whole flight-software job in one episode: remove the tip-off tumble with the
    magnetorquers, then point body +z at the target with the reaction wheels (keeping their
    momentum down with the coils). The physics, sensors and estimator are those of
    PointingEnv, plus DetumbleEnv's magnetorquers (coil lag, limits, the field rotated into
    body axes each substep, the coils' field coupling into the magnetometer).
    ``agents.baselines.ModeManagerAgent`` is the classical answer (detumble -> sun acquisition
    -> pointing).

    ## Action Space
    ``Box(-1, 1, (W + K,), float32)``: wheel motor torques as fractions of
    ``reaction_wheels.max_torque_nm`` (W), then coil dipoles as fractions of
    ``magnetorquers.max_dipole_am2`` (K). Clipped to [-1, 1]; non-finite values or a wrong
    shape raise ``ValueError``. One action per ``control_period_s`` (0.5 s), RK4 substeps of
    ``physics_dt_s`` (0.1 s).

    ## Observation Space
    ``Box(-1e4, 1e4, (20 + W,), float32)``: PointingEnv's observation (10 + W: error quaternion
    to the target, rate error, target rate, wheel speeds), then the measured field / 5e-5 T
    (3), its finite difference over the period / (5e-5 T x rate scale) (3), the unit Sun
    vector in the body axes of the observed attitude (3) and the illuminated fraction of the
    Sun (1, 0 in umbra: the panels' current). ``observation_source`` as PointingEnv
    ("estimate", the default: the MEKF with gyro, star-tracker heads, magnetometer and fine sun
    sensor). PointingEnv's error features (``obs_error_features``) are off by default here;
    set, they follow these 20 + W columns (26 + W).

    ## Rewards
    PointingEnv's weighted per-step terms (state: the true pointing error; effort over wheels
    and coils; its log-error term only if ``reward.log_error`` > 0, default 0 here), +1
    on success, -1 on failure (terminal); terms in ``info["reward_terms"]``.

    ## Starting State
    Random attitude, body rate of magnitude U(initial_rate_min_deg_s, initial_rate_max_deg_s)
    (5-15 deg/s) about a random axis, wheels at rest (``initial_wheel_fraction``), target drawn
    per episode from ``targets`` as PointingEnv; orbit and epoch as DetumbleEnv. The MEKF
    starts from the first star-tracker fix or from the deployer's attitude, 1 deg off.

    ## Episode End
    Terminated with success (+1) once the true error has stayed below ``success_error_deg``
    (0.1 deg) for ``success_dwell_s`` (30 s); with failure (-1) when |omega| exceeds
    ``failure_rate_deg_s`` (60 deg/s) or a wheel stays at its speed limit for
    ``failure_wheel_saturated_s`` (10 s); truncated at ``max_episode_s`` (17,000 s; registered
    ``max_episode_steps`` = 34,000, docs/gymnasium.md).

    ## Arguments
    As PointingEnv (configs/tasks/mission.yaml); the spacecraft needs magnetorquers, reaction
    wheels, a gyro, a star tracker and a magnetometer. ``info`` carries PointingEnv's keys and
    the period-mean dipole ``dipole_b_am2``.
"""


class MissionEnv(CubeSatEnv):
    __doc__ = _DOC
    task = "mission"
    # one frame per control period of the default task file (0.5 s); an instance made
    # with another control_period_s carries its own render_fps
    metadata = {**CubeSatEnv.metadata, "render_fps": TASKS["mission"].render_fps}


class MissionVectorEnv(CubeSatVectorEnv):
    __doc__ = "Native vector version of MissionEnv (one compiled call for all lanes).\n\n" + _DOC
    task = "mission"
    metadata = {**CubeSatVectorEnv.metadata, "render_fps": TASKS["mission"].render_fps}
