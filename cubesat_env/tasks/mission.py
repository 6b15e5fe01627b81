"""The mission task (``CubeSat/Mission-v0``): from separation (tumbling) to the mission pointing
with magnetorquers and wheels. Pointing's observation, reward and failure rules from
detumble's tumbling start; success ends the episode. Front ends:
:mod:`cubesat_env.envs.mission`; compiled step: the pointing lane function with coils."""

from __future__ import annotations

from . import detumble, pointing
from ._def import ObsField, ObsGroup, Rule, TaskDef

#: pointing's numbers from detumble's tumbling start, failing above 60 deg/s
NUMBERS: dict[str, tuple[float, float, float]] = {
    **{k: v for k, v in pointing.NUMBERS.items()
       if k not in ("initial_error_max_deg", "initial_rate_max_deg_s")},
    "initial_rate_min_deg_s": detumble.NUMBERS["initial_rate_min_deg_s"],
    "initial_rate_max_deg_s": detumble.NUMBERS["initial_rate_max_deg_s"],
    "initial_wheel_fraction": (0.0, 0.0, 0.9),
    "failure_rate_deg_s": (60.0, 0.1, 720.0),
    # the mission keeps its observation and reward unless asked (the terms cost nothing)
}
#: task flags: name -> default
FLAGS: dict[str, bool] = {"obs_error_features": False}

TASK = TaskDef(
    name="mission",
    env_id="CubeSat/Mission-v0",
    summary="from separation to the mission pointing, magnetorquers and wheels",
    max_episode_steps=34000,  # 17,000 s at 0.5 s
    render_fps=2,
    config="mission",
    numbers=NUMBERS,
    actuators=("reaction_wheels", "magnetorquers"),
    sensors=("gyro", "star_tracker", "magnetometer"),
    targets=True,
    obs=pointing.OBS + (
        ObsField("mag_b", 3, "5e-5 T", "T", "measured field in body axes"),
        ObsField("mag_rate_b", 3, "5e-5 T x rate_scale_deg_s", "T/s",
                 "finite difference of the measured field over the control period"),
        ObsField("sun_hat_b", 3, "1", "-", "unit vector from the spacecraft to the Sun, body "
                 "axes of the observed attitude"),
        ObsField("sun_fraction", 1, "1", "-", "illuminated fraction of the Sun (0 in umbra)"),
    ),
    obs_optional=(ObsGroup("obs_error_features", FLAGS["obs_error_features"],
                           pointing.ERROR_FEATURES),),
    reward=pointing.REWARD_NO_LOG_ERROR,
    rules=(
        Rule("settled", "success", ("success_error_deg", "success_dwell_s"),
             "true error below success_error_deg for success_dwell_s: terminated (+1)"),
        *(r for r in pointing.TASK.rules if r.kind != "success"),
    ),
    info=pointing.TASK.info + ("dipole_b_am2",),
    baselines={"mode": "agents.baselines:ModeManagerAgent",
               "mode_tuned": "agents.baselines:ModeManagerAgent"},  # configs/baselines/tuned.yaml
    env_class="cubesat_env.envs.mission:MissionEnv",
    vector_env_class="cubesat_env.envs.mission:MissionVectorEnv",
    start="tumbling",
    end_on_success=True,
)
