"""Gymnasium front ends of the pointing task (reaction-wheel pointing); the task itself is declared
in :mod:`cubesat_env.tasks.pointing` (its env id, config keys, observation, reward and rules)."""

from __future__ import annotations

from ..tasks import TASKS
from .base import CubeSatEnv, CubeSatVectorEnv

_DOC = """Point a CubeSat at a target attitude with reaction wheels.

    The full simulator runs underneath (see DetumbleEnv) with the reaction wheels' torque
    limit, torque-speed envelope, friction and speed guard, a gyro, star-tracker heads with
    Sun/Moon/Earth exclusion and a 1 deg/s tracking limit (the 3U carries two, 65 deg from -z
    toward +y and -y), a magnetometer and a fine sun sensor on +z.

    ## Action Space
    ``Box(-1, 1, (W,), float32)``: motor torque of each wheel as a fraction of
    ``reaction_wheels.max_torque_nm``; clipped to [-1, 1]; non-finite values or a wrong shape
    raise ``ValueError``. One action per ``control_period_s`` (0.5 s), RK4 substeps of
    ``physics_dt_s`` (0.1 s).

    ## Observation Space
    ``Box(-1e4, 1e4, (16 + W,), float32)``: attitude error quaternion q_br = conj(q_ri) (x) q_bi
    with q0 >= 0 (4), body rate minus the target rate / rate scale (1 deg/s) (3), the target
    rate / rate scale (3) (both in body axes of the observed attitude), wheel speeds / their
    limit (W), then the error features (6; ``obs_error_features``, default true; without them
    the observation is the first 10 + W): ``clip(obs_attitude_error_gain x q_v, -1, 1)`` (3;
    gain 200: saturates at ~0.57 deg) and ``clip(obs_rate_error_gain_s_deg x rate error [deg/s],
    -1, 1)`` (3; gain 10 s/deg: saturates at 0.1 deg/s), both of the observed error
    (:mod:`cubesat_env.envs.error_terms`); then, with ``obs_last_action`` (default false), the
    previous step's clipped action (W; zero after a reset). ``observation_source="estimate"``
    (default): the
    MEKF's attitude and bias-corrected rate (gyro propagation, updates from every star-tracker
    head with a fix, the magnetometer and the fine sun sensor at the control rate, the
    simulator's field and Sun models as onboard references; it starts from the first fix, or,
    when every head is blinded at t = 0, from a ground-supplied attitude drawn 1 deg (1 sigma
    per axis) off the truth, with P0 = (1 deg)^2 and the gyro's turn-on bias spread);
    ``"sensors"``: the attitude of the first head with a fix, dead-reckoned with the gyro while
    all are blinded, and the gyro rate; ``"truth"``: the true attitude and rate. Wheel speeds
    come from tachometers (exact). ``info`` adds the estimator's error, 3-sigma and bias with
    ``"estimate"``, and the number of heads with a fix.

    ## Rewards
    Per step, each term times its weight (task key ``reward: {state, effort, terminal}``,
    defaults 1, 0.01, 1; docs/configuration.md): ``-err / pi x period / 10`` (state: the true
    pointing error), ``-mean(a^2) x period / 10`` (effort), -1 on failure (terminal); and the
    log-error term ``- reward.log_error x log10(err_deg + reward_log_error_floor_deg) x
    period / 10`` (``"log_error"``: sharp near zero error, weight 0.02 and floor 0.005 deg by
    default, i.e. -0.001 log10(err_deg + 0.005) per 0.5-s step; weight 0 removes it exactly);
    the action-change term ``- reward.action_change x mean((a_t - a_{t-1})^2) x period / 10``
    (``"action_change"``: a the clipped action, a_{t-1} zero after a reset; default weight 0);
    the weighted terms are in ``info["reward_terms"]``.

    ## Starting State
    Target drawn per episode from ``targets`` (inertial: a random fixed attitude, turned about
    body +z so that a star-tracker head stays clear where a roll can, ``target_roll``; nadir:
    body +z to nadir, +x along-track (CCSDS LVLH); sun: body +z to the Sun). Initial attitude
    error of a
    random axis and angle U(0, initial_error_max_deg = 90 deg); rate up to 0.5 deg/s; wheels at
    up to 10 % of their speed limit; orbit and epoch as in DetumbleEnv.

    ## Episode End
    Terminated (failure, -1) when |omega| exceeds ``failure_rate_deg_s`` (10 deg/s) or a wheel
    stays within 1 % of its speed limit (or its speed guard acts) for
    ``failure_wheel_saturated_s`` (10 s: momentum saturation, the wheels need dumping);
    truncated at ``max_episode_s`` (600 s; registered ``max_episode_steps`` = 1,200,
    docs/gymnasium.md). ``info["success"]`` becomes true once the true error has stayed below
    ``success_error_deg`` (0.1 deg) for ``success_dwell_s`` (30 s).

    Domain randomisation (task keys, default off): ``randomize_inertia_fraction`` scales the
    principal moments by U(1 - f, 1 + f) per episode (physical bodies only),
    ``randomize_sensor_noise_fraction`` the sensors' noise standard deviations.

    ## Arguments
    As DetumbleEnv; ``reset(options=...)`` also accepts ``target`` and ``q_ri``. ``info``
    carries ``att_err_deg``, ``q_ri``, the wheel saturation flags and the true state.
"""


class PointingEnv(CubeSatEnv):
    __doc__ = _DOC
    task = "pointing"
    # one frame per control period of the default task file (0.5 s); an instance made
    # with another control_period_s carries its own render_fps
    metadata = {**CubeSatEnv.metadata, "render_fps": TASKS["pointing"].render_fps}


class PointingVectorEnv(CubeSatVectorEnv):
    __doc__ = "Native vector version of PointingEnv (one compiled call for all lanes).\n\n" + _DOC
    task = "pointing"
    metadata = {**CubeSatVectorEnv.metadata, "render_fps": TASKS["pointing"].render_fps}
