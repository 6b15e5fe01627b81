"""CubeSat/GroundTarget-v0: keep an instrument axis on a ground site through a pass."""

from __future__ import annotations

from .base import CubeSatEnv, CubeSatVectorEnv

_DOC = """Keep a body-fixed instrument axis on a ground site through a pass, with reaction wheels.

    The physics, sensors and estimator are PointingEnv's (reaction wheels, gyro, star-tracker
    heads, magnetometer, fine sun sensor, the MEKF). The target is a site at a WGS-84 geodetic
    latitude, longitude and height, drawn per episode under the ground track
    (``cubesat_env.control.targets.sample_ground_target``): the two-body orbit passes it at
    t ~ U(``pass_time_min_s``, ``pass_time_max_s``) (300-500 s) with a peak elevation ~
    U(``peak_elevation_min_deg``, ``peak_elevation_max_deg``) (30-90 deg), on either side of
    the track. The reference attitude puts ``instrument_axis_b`` (+z) on the line of sight to
    the site and ``secondary_axis_b`` (+y) as close as it allows to the negative orbit normal
    (LVLH with the site at nadir); its rate and acceleration are exact for the two-body orbit
    and the Earth's rotation (``control.targets.ground_target_i_k``; up to 0.87 deg/s and
    0.008 deg/s^2 on an overhead pass at 500 km). The site sees the spacecraft while the
    elevation is at least ``min_elevation_deg`` (10 deg). ``agents.baselines.GroundTrackPD``
    is the classical answer.

    ## Action Space
    ``Box(-1, 1, (W,), float32)``: wheel motor torques as fractions of
    ``reaction_wheels.max_torque_nm`` (as PointingEnv).

    ## Observation Space
    ``Box(-1e4, 1e4, (16 + W,), float32)``: PointingEnv's observation (10 + W: error quaternion
    to the tracking reference, rate error, reference rate / rate scale, wheel speeds), then the
    reference acceleration alpha_ri in body axes of the observed attitude / (rate scale / 100
    s) (3), visible (1: elevation >= ``min_elevation_deg``), sin(elevation) (1), the linear time
    to closest approach -rho.rho'/|rho'|^2 / 600 s (1; negative after it). The geometry uses
    the true orbit (as the nadir target does: a navigation solution); ``observation_source``
    as PointingEnv.

    ## Rewards
    Per step: ``-err / pi x period / 10`` while the site is visible, times
    ``hidden_error_weight`` (0.1) while it is not (pre-pointing before the pass), ``-
    effort_weight x mean(a^2) x period / 10``, -1 on failure; terms in
    ``info["reward_terms"]``.

    ## Starting State
    Site drawn as above; initial attitude error about the reference of a random axis and angle
    U(0, ``initial_error_max_deg`` = 30 deg); rate up to 0.5 deg/s; wheels at up to 10 % of
    their speed limit; orbit and epoch as DetumbleEnv.

    ## Episode End
    Terminated (failure, -1) as PointingEnv (rate above ``failure_rate_deg_s``, a wheel
    saturated for ``failure_wheel_saturated_s``); truncated at ``max_episode_s`` (800 s;
    registered ``max_episode_steps`` = 1,600). ``info["success"]`` becomes true once the true
    error has stayed below ``success_error_deg`` (0.2 deg) for ``success_dwell_s`` (60 s)
    while the site is visible (the timer restarts when the error leaves the threshold or the
    site sets); success does not end the episode.

    ## Arguments
    As PointingEnv (configs/tasks/ground_target.yaml); ``reset(options=...)`` accepts
    ``site_lla`` (latitude, longitude [rad], height [m]) and ``target="ground"``. ``info`` adds
    ``elevation_deg``, ``target_visible``, ``range_m``, ``t_closest_s`` and
    ``site_lat_lon_deg_alt_m`` to PointingEnv's keys (``att_err_deg`` is the tracking error).
"""


class GroundTargetEnv(CubeSatEnv):
    __doc__ = _DOC
    task = "ground_target"
    metadata = {**CubeSatEnv.metadata, "render_fps": 2}


class GroundTargetVectorEnv(CubeSatVectorEnv):
    __doc__ = ("Native vector version of GroundTargetEnv (one compiled call for all lanes).\n\n"
               + _DOC)
    task = "ground_target"
    metadata = {**CubeSatVectorEnv.metadata, "render_fps": 2}
