"""Gymnasium front ends of the detumble task (magnetorquer detumbling); the task itself is declared
in :mod:`cubesat_env.tasks.detumble` (its env id, config keys, observation, reward and rules)."""

from __future__ import annotations

from ..tasks import TASKS
from .base import CubeSatEnv, CubeSatVectorEnv

_DOC = """Detumble a CubeSat with three magnetorquers.

    The full simulator runs underneath: rigid body (+ inert reaction wheels) with J2 orbit,
    IGRF-14 field, Sun/Moon and conical eclipse, exponential atmosphere, gravity-gradient,
    aerodynamic, SRP and residual-dipole torques, magnetorquers with current/dipole limits and
    coil lag, and a noisy magnetometer and gyro (configs/spacecraft/*.yaml).

    ## Action Space
    ``Box(-1, 1, (K,), float32)``: dipole command of each coil as a fraction of its limit
    (``magnetorquers.max_dipole_am2``). Values outside [-1, 1] are clipped; non-finite values
    or a wrong shape raise ``ValueError``. One action per ``control_period_s`` (default 1 s),
    integrated in ``physics_dt_s`` RK4 substeps (default 0.25 s).

    ## Observation Space
    ``Box(-1e4, 1e4, (9,), float32)``: measured field B_b / 5e-5 T (3), body rate / the rate
    scale (default 10 deg/s) (3), and the finite difference of the measured field over the
    control period, (dB/dt) / (5e-5 T x rate scale) (3). ``observation_source="estimate"``
    (default): the magnetometer and the gyro rate less the MEKF's bias estimate (gyro
    propagation and magnetometer updates against the onboard IGRF at the control rate; it
    starts at separation from the deployer's attitude, drawn 1 deg (1 sigma per axis) off the
    truth, with P0 = (1 deg)^2 and the gyro's
    turn-on bias spread; ``info["est_rate_err_deg_s"]`` is its rate error); ``"sensors"``:
    the raw magnetometer and gyro; ``"truth"``: the true field and rate. Within a control
    period the coils act in RK4 substeps on the field rotated into body axes with each
    substep's attitude (the ECI field is held over the period).

    ## Rewards
    Per step, each term times its weight (task key ``reward: {state, effort, terminal}``,
    defaults 1, 0.01, 1; docs/configuration.md): ``-|omega| / rate_scale x period / 100``
    (state), ``-mean(a^2) x period / 100`` (effort), +1 on success, -1 on failure (terminal);
    the weighted terms are in ``info["reward_terms"]``.

    ## Starting State
    Random attitude; body rate of magnitude U(initial_rate_min_deg_s, initial_rate_max_deg_s)
    (default 5-15 deg/s) about a random axis; circular orbit from configs/orbits (default
    500 km, 51.6 deg) with random RAAN and anomaly; epoch drawn over a year.

    ## Episode End
    Terminated with success when the true |omega| stays below ``success_rate_deg_s``
    (default 1 deg/s) for ``success_dwell_s`` (60 s); terminated with failure above
    ``failure_rate_deg_s`` (60 deg/s); truncated at ``max_episode_s`` (17,000 s, three orbits:
    the registered ``max_episode_steps`` = 17,000 control periods, docs/gymnasium.md).

    Domain randomisation (task keys, default off): ``randomize_inertia_fraction`` scales the
    principal moments by U(1 - f, 1 + f) per episode (physical bodies only),
    ``randomize_sensor_noise_fraction`` the sensors' noise standard deviations.

    ## Arguments
    ``spacecraft`` ("1U", "3U", "6U", a YAML path or a dict), ``orbit`` (name, path or dict),
    ``task_config`` (path or dict replacing configs/tasks/detumble.yaml), ``overrides``
    ({"spacecraft": {...}, "orbit": {...}, "task": {...}} merged on top), and
    ``observation_source``. Invalid values raise ``ConfigError`` naming file, key and range
    (the rules and the CubeSat-class physical ranges: docs/configuration.md).
    ``reset(options=...)`` accepts ``q_bi``, ``omega_bi_b``, ``wheel_rate_rad_s``, ``r_i``,
    ``v_i``, ``epoch_jd_utc``, each validated before the env changes (a ValueError naming the
    option leaves the env as it was; unit quaternions within 1e-3 of norm 1 are normalised,
    other norms refused; docs/configuration.md). ``info`` carries the true state (``q_bi``,
    ``omega_bi_b``, ``wheel_rate_rad_s``, ``rate_deg_s``, ``r_i``), the period-mean dipole,
    the field (``mag_b_t``), the unit Sun vector (``sun_hat_b``), the power and the reward terms.
"""


class DetumbleEnv(CubeSatEnv):
    __doc__ = _DOC
    task = "detumble"
    # one frame per control period of the default task file (1 s); an instance made
    # with another control_period_s carries its own render_fps
    metadata = {**CubeSatEnv.metadata, "render_fps": TASKS["detumble"].render_fps}


class DetumbleVectorEnv(CubeSatVectorEnv):
    __doc__ = "Native vector version of DetumbleEnv (one compiled call for all lanes).\n\n" + _DOC
    task = "detumble"
    metadata = {**CubeSatVectorEnv.metadata, "render_fps": TASKS["detumble"].render_fps}
