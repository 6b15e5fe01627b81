"""The detumble task (``CubeSat/Detumble-v0``): three magnetorquers bring the body rate of a
tumbling CubeSat below a threshold. The front ends are :mod:`cubesat_env.envs.detumble`; the
compiled step is the detumble lane function of :mod:`cubesat_env.envs.kernels`."""

from __future__ import annotations

from ._def import ObsField, RewardTerm, Rule, TaskDef

#: the numeric task keys: name -> (default, lo, hi)
NUMBERS: dict[str, tuple[float, float, float]] = {
    "initial_rate_min_deg_s": (5.0, 0.0, 180.0),
    "initial_rate_max_deg_s": (15.0, 0.0, 180.0),
    "success_rate_deg_s": (1.0, 1e-3, 90.0),
    "success_dwell_s": (60.0, 0.0, 1e5),
    "failure_rate_deg_s": (60.0, 1.0, 720.0),
    "rate_scale_deg_s": (10.0, 1e-3, 720.0),
    "randomize_inertia_fraction": (0.0, 0.0, 0.3),
    "randomize_sensor_noise_fraction": (0.0, 0.0, 0.9),
}

TASK = TaskDef(
    name="detumble",
    env_id="CubeSat/Detumble-v0",
    summary="magnetorquer detumbling",
    max_episode_steps=17000,  # 17,000 s at 1 s
    render_fps=1,
    config="detumble",
    numbers=NUMBERS,
    actuators=("magnetorquers",),
    sensors=("gyro", "magnetometer"),
    targets=False,
    obs=(
        ObsField("mag_b", 3, "5e-5 T", "T", "measured field in body axes"),
        ObsField("omega_bi_b", 3, "rate_scale_deg_s", "rad/s", "body rate"),
        ObsField("mag_rate_b", 3, "5e-5 T x rate_scale_deg_s", "T/s",
                 "finite difference of the measured field over the control period"),
    ),
    reward=(
        RewardTerm("state", 1.0, "-|omega| / rate_scale x period / 100"),
        RewardTerm("effort", 0.01, "-mean(a^2) x period / 100 (a: coil commands in [-1, 1])"),
        RewardTerm("terminal", 1.0, "+1 on success, -1 on failure"),
    ),
    rules=(
        Rule("detumbled", "success", ("success_rate_deg_s", "success_dwell_s"),
             "true |omega| below success_rate_deg_s for success_dwell_s: terminated"),
        Rule("spun_up", "failure", ("failure_rate_deg_s",),
             "true |omega| above failure_rate_deg_s: terminated"),
        Rule("time_limit", "truncation", ("max_episode_s",), "t >= max_episode_s: truncated"),
    ),
    info=("t_s", "q_bi", "omega_bi_b", "rate_deg_s", "r_i", "mag_b_t", "sun_hat_b",
          "sun_fraction", "reward_terms", "success", "power_w", "wheel_rate_rad_s",
          "dipole_b_am2", "magnetometer_valid", "est_rate_err_deg_s"),
    baselines={"bdot": "agents.baselines:BDotAgent",
               "bdot_tuned": "agents.baselines:BDotAgent"},  # configs/baselines/tuned.yaml
    env_class="cubesat_env.envs.detumble:DetumbleEnv",
    vector_env_class="cubesat_env.envs.detumble:DetumbleVectorEnv",
    start="tumbling",
    end_on_success=True,
)
