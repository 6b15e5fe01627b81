# Mission task: from separation (tumbling) to the mission pointing with magnetorquers and
# reaction wheels: what a full flight-software mode manager does (detumble -> sun acquisition
# -> pointing). Success (true pointing error below success_error_deg for success_dwell_s) ends
# the episode with +1.
control_period_s: 0.5
physics_dt_s: 0.1
max_episode_s: 17000.0       # three orbits at 500 km
observation_source: estimate  # estimate (MEKF: gyro + star trackers + magnetometer + fine sun) | sensors | truth
targets: [inertial, nadir, sun]
initial_rate_min_deg_s: 5.0
initial_rate_max_deg_s: 15.0
initial_wheel_fraction: 0.0
success_error_deg: 0.1
success_dwell_s: 30.0
failure_rate_deg_s: 60.0
failure_wheel_saturated_s: 10.0
rate_scale_deg_s: 1.0
# Pointing's error shaping (configs/tasks/pointing.yaml), off here: the mission keeps its
# observation and reward unless these are set
reward_log_error_floor_deg: 0.005
obs_error_features: false
obs_attitude_error_gain: 200.0
obs_rate_error_gain_s_deg: 10.0
randomize_inertia_fraction: 0.0
randomize_sensor_noise_fraction: 0.0
reward:                      # weight of each reward term (docs/configuration.md, "Reward")
  state: 1.0
  effort: 0.01
  terminal: 1.0
  log_error: 0.0              # Pointing's log-error term, off here
environment:      # the space environment's models (not the Gym env)
  gravity: j2
  magnetic: igrf
  shadow: conical
  atmosphere: exponential
  disturbances: all
