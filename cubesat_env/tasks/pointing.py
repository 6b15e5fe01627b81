"""The pointing task (``CubeSat/Pointing-v0``): reaction wheels hold a target attitude drawn per
episode. The front ends are :mod:`cubesat_env.envs.pointing`; the compiled step is the pointing
lane function of :mod:`cubesat_env.envs.kernels` (shared with the mission task)."""

from __future__ import annotations

from ._def import DEPLETION, PER_WHEEL, ObsField, ObsGroup, RewardTerm, Rule, TaskDef

#: The error-shaping keys' ranges, both ends inclusive (cubesat_env.envs.limits re-exports
#: them): the weight keeps the term (at most ``weight x |log10(floor_deg)| x period / 10`` per
#: step) of the order of the other terms; the floor keeps it finite at zero error; the gains
#: amplify errors of ~1e-5 (a star tracker's arcseconds) to ~1e-3 into the clip range.
ERROR_TERM_RANGES: dict[str, tuple[float, float]] = {
    "reward_log_error_weight": (0.0, 10.0),
    "reward_log_error_floor_deg": (1e-6, 10.0),
    "obs_attitude_error_gain": (1.0, 1e5),
    "obs_rate_error_gain_s_deg": (1e-3, 1e4),
}

#: the numeric task keys: name -> (default, lo, hi)
NUMBERS: dict[str, tuple[float, float, float]] = {
    "initial_error_max_deg": (90.0, 0.0, 180.0),
    "initial_rate_max_deg_s": (0.5, 0.0, 30.0),
    "initial_wheel_fraction": (0.1, 0.0, 0.9),
    "success_error_deg": (0.1, 1e-4, 90.0),
    "success_dwell_s": (30.0, 0.0, 1e5),
    "failure_rate_deg_s": (10.0, 0.1, 360.0),
    "failure_wheel_saturated_s": (10.0, 0.5, 1e7),
    "rate_scale_deg_s": (1.0, 1e-3, 360.0),
    "randomize_inertia_fraction": (0.0, 0.0, 0.3),
    "randomize_sensor_noise_fraction": (0.0, 0.0, 0.9),
    # error-shaping terms (envs/error_terms.py; docs/configuration.md, "Pointing: error terms")
    "reward_log_error_floor_deg": (0.005, *ERROR_TERM_RANGES["reward_log_error_floor_deg"]),
    "obs_attitude_error_gain": (200.0, *ERROR_TERM_RANGES["obs_attitude_error_gain"]),
    "obs_rate_error_gain_s_deg": (10.0, *ERROR_TERM_RANGES["obs_rate_error_gain_s_deg"]),
}
#: task flags: name -> default (the error features, the mission's default false; the previous
#: action, off)
FLAGS: dict[str, bool] = {"obs_error_features": True, "obs_last_action": False}
#: the inertial target's roll about body +z (cubesat_env/control/target_roll.py):
#: "star_tracker_clear" turns a drawn target whose heads are all in the Sun/Moon/Earth exclusion
#: until one is clear over the episode; "random" keeps the uniformly drawn roll
TARGET_ROLLS = ("star_tracker_clear", "random")
#: task choices: name -> (default, allowed values) (the mission's default is "random")
CHOICES: dict[str, tuple[str, tuple[str, ...]]] = {"target_roll": ("star_tracker_clear",
                                                                   TARGET_ROLLS)}

#: the observation of the pointing task (the mission's starts with it)
OBS = (
    ObsField("q_br", 4, "1", "-", "error quaternion conj(q_ri) x q_bi of the observed attitude, "
             "q0 >= 0"),
    ObsField("omega_br_b", 3, "rate_scale_deg_s", "rad/s",
             "body rate minus the target rate, body axes of the observed attitude"),
    ObsField("omega_ri_b", 3, "rate_scale_deg_s", "rad/s",
             "target rate, body axes of the observed attitude"),
    ObsField("wheel_rate", PER_WHEEL, "reaction_wheels.max_speed_rad_s", "rad/s",
             "wheel speeds (tachometers, exact)"),
)
#: the error features after them (task key obs_error_features: on in Pointing, off in Mission)
ERROR_FEATURES = (
    ObsField("q_br_v_amplified", 3, "1 / obs_attitude_error_gain", "-",
             "clip(obs_attitude_error_gain x q_br vector part, -1, 1)"),
    ObsField("omega_br_b_amplified", 3, "1 / obs_rate_error_gain_s_deg", "deg/s",
             "clip(obs_rate_error_gain_s_deg x rate error [deg/s], -1, 1)"),
)

#: the previous action after them (task key obs_last_action, default off): what the policy
#: needs to see the action-change reward term's cost of its next action
LAST_ACTION = (
    ObsField("last_action", PER_WHEEL, "1", "-",
             "the previous step's clipped action a_{t-1} in [-1, 1] (zero after a reset)"),
)
#: the action-change term's largest weight: at 10 a full reversal (a change of 2 on every
#: wheel) costs 2 per 0.5-s step, twice the task's failure
ACTION_CHANGE_MAX_WEIGHT = 10.0

REWARD = (
    RewardTerm("state", 1.0, "-err / pi x period / 10 (err: true pointing error [rad])"),
    RewardTerm("effort", 0.01, "-mean(a^2) x period / 10 (a: the action in [-1, 1])"),
    RewardTerm("terminal", 1.0, "-1 on failure (+1 on success where success ends the "
                                "episode)"),
    RewardTerm("log_error", 0.02, "-log10(err_deg + reward_log_error_floor_deg) x period / 10 "
               "(sharp near zero error; envs/error_terms.py; old key reward_log_error_weight)",
               ERROR_TERM_RANGES["reward_log_error_weight"][1]),
    DEPLETION,
    RewardTerm("action_change", 0.0, "-mean((a_t - a_{t-1})^2) x period / 10 (a_{t-1}: the "
               "previous step's clipped action, zero after a reset; smooth rather than small "
               "torque; off by default)", ACTION_CHANGE_MAX_WEIGHT),
)
#: the reward with the log-error term off (weight 0): the mission's and the ground task's
REWARD_NO_LOG_ERROR = tuple(RewardTerm(r.name, 0.0, r.doc, r.max_weight)
                            if r.name == "log_error" else r for r in REWARD)

TASK = TaskDef(
    name="pointing",
    env_id="CubeSat/Pointing-v0",
    summary="reaction-wheel pointing",
    max_episode_steps=1200,  # 600 s at 0.5 s
    render_fps=2,
    config="pointing",
    numbers=NUMBERS,
    actuators=("reaction_wheels",),
    sensors=("gyro", "star_tracker"),
    targets=True,
    obs=OBS,
    obs_optional=(ObsGroup("obs_error_features", FLAGS["obs_error_features"], ERROR_FEATURES),
                  ObsGroup("obs_last_action", FLAGS["obs_last_action"], LAST_ACTION)),
    reward=REWARD,
    rules=(
        Rule("settled", "success", ("success_error_deg", "success_dwell_s"),
             "true error below success_error_deg for success_dwell_s: info['success'] (the "
             "episode runs on)"),
        Rule("spun_up", "failure", ("failure_rate_deg_s",),
             "true |omega| above failure_rate_deg_s: terminated"),
        Rule("wheels_saturated", "failure", ("failure_wheel_saturated_s",),
             "a wheel within 1 % of its speed limit (or its guard acting) for "
             "failure_wheel_saturated_s: terminated"),
        Rule("time_limit", "truncation", ("max_episode_s",), "t >= max_episode_s: truncated"),
    ),
    info=("t_s", "q_bi", "omega_bi_b", "rate_deg_s", "r_i", "mag_b_t", "sun_hat_b",
          "sun_fraction", "reward_terms", "success", "power_w", "wheel_rate_rad_s", "q_ri",
          "est_att_3sigma_deg", "est_bias_rad_s", "att_err_deg", "target",
          "wheel_torque_saturated", "wheel_speed_saturated", "star_tracker_valid",
          "star_tracker_fixes", "est_att_err_deg"),
    baselines={"pd": "agents.baselines:QuaternionPDAgent",
               "pd_tuned": "agents.baselines:QuaternionPDAgent"},  # configs/baselines/tuned.yaml
    env_class="cubesat_env.envs.pointing:PointingEnv",
    vector_env_class="cubesat_env.envs.pointing:PointingVectorEnv",
    start="near_target",
)
