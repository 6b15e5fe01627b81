"""The ground-target task (``CubeSat/GroundTarget-v0``): reaction wheels keep a body-fixed
instrument axis on a ground site (drawn per episode under the ground track) through a pass,
with the estimator in the loop. The pointing task with the target kind "ground"
(``control.targets.ground_target_i_k``): the state term and the success timer count while the
site sees the spacecraft. Front ends: :mod:`cubesat_env.envs.ground_target`; compiled step:
its own declaration in ``envs/pipeline.py`` (Pointing's stages, its own task stage);
docs/ground_target.md."""

from __future__ import annotations

from . import pointing
from ._def import ObsField, RewardTerm, Rule, TaskDef

#: the numeric task keys: pointing's, with the pass and the visibility rule
NUMBERS: dict[str, tuple[float, float, float]] = {
    **pointing.NUMBERS,
    # pointing's error terms off here (the ground task keeps its own reward and observation)
    "initial_error_max_deg": (30.0, 0.0, 180.0),
    "success_error_deg": (0.2, 1e-4, 90.0),
    "success_dwell_s": (60.0, 0.0, 1e5),
    "min_elevation_deg": (10.0, 0.0, 89.0),
    "pass_time_min_s": (300.0, 0.0, 1e7),
    "pass_time_max_s": (500.0, 0.0, 1e7),
    "peak_elevation_min_deg": (30.0, 0.0, 90.0),
    "peak_elevation_max_deg": (90.0, 0.0, 90.0),
    "site_alt_m": (0.0, -500.0, 9000.0),
    "hidden_error_weight": (0.1, 0.0, 1.0),
}

OBS = pointing.OBS + (
    ObsField("alpha_ri_b", 3, "rate_scale_deg_s / 100 s", "rad/s^2",
             "reference acceleration, body axes of the observed attitude"),
    ObsField("visible", 1, "1", "-", "1 while the elevation is >= min_elevation_deg"),
    ObsField("sin_elevation", 1, "1", "-", "sine of the elevation seen from the site"),
    ObsField("t_closest", 1, "600 s", "s",
             "linear time to closest approach -rho.rho'/|rho'|^2 (negative after it)"),
)

REWARD = (
    RewardTerm("state", 1.0, "-err / pi x period / 10 while the site is visible, x "
                             "hidden_error_weight while not (err: true tracking error [rad])"),
    *pointing.REWARD_NO_LOG_ERROR[1:],
)

TASK = TaskDef(
    name="ground_target",
    env_id="CubeSat/GroundTarget-v0",
    summary="keep an instrument axis on a ground site through a pass",
    max_episode_steps=1600,  # 800 s at 0.5 s
    render_fps=2,
    config="ground_target",
    numbers=NUMBERS,
    actuators=("reaction_wheels",),
    sensors=("gyro", "star_tracker"),
    targets=True,
    obs=OBS,
    reward=REWARD,
    rules=(
        Rule("tracked", "success", ("success_error_deg", "success_dwell_s",
                                    "min_elevation_deg"),
             "true error below success_error_deg for success_dwell_s while the site is "
             "visible: info['success'] (the episode runs on)"),
        *(r for r in pointing.TASK.rules if r.kind != "success"),
    ),
    info=pointing.TASK.info + ("elevation_deg", "target_visible", "range_m", "t_closest_s",
                               "site_lat_lon_deg_alt_m"),
    baselines={"ground_pd": "agents.baselines:GroundTrackPD"},
    env_class="cubesat_env.envs.ground_target:GroundTargetEnv",
    vector_env_class="cubesat_env.envs.ground_target:GroundTargetVectorEnv",
    start="near_target",
    extra={"target": "ground"},
)
