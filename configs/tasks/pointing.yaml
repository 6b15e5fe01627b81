# CubeSat/Pointing-v0: reaction wheels point the body at a target drawn per episode.
control_period_s: 0.5
physics_dt_s: 0.1
max_episode_s: 600.0
# observation_source: "estimate" (the default): the MEKF on gyro + star-tracker heads +
# magnetometer + fine sun sensor; "sensors": the first star-tracker head with a fix (gyro
# dead-reckoning while all are blinded) and the gyro rate; "truth"
observation_source: estimate
targets: [inertial, nadir, sun]
initial_error_max_deg: 90.0
initial_rate_max_deg_s: 0.5
initial_wheel_fraction: 0.1
success_error_deg: 0.1
success_dwell_s: 30.0
failure_rate_deg_s: 10.0
failure_wheel_saturated_s: 10.0  # failure: a wheel at its speed limit this long without a break
rate_scale_deg_s: 1.0
# error shaping (docs/environment.md, "Pointing: error terms"): a reward term sharp near zero
# error, -weight x log10(err_deg + floor_deg) x period / 10 per step (its weight: reward.log_error;
# 0: no term), and six
# observation fields after the wheel speeds, clip(gain x q_v, -1, 1) and
# clip(gain x rate error [deg/s], -1, 1)
reward_log_error_floor_deg: 0.005
obs_error_features: true
obs_attitude_error_gain: 200.0     # on the error quaternion's vector part (saturates at ~0.57 deg)
obs_rate_error_gain_s_deg: 10.0    # on the rate error in deg/s (saturates at 0.1 deg/s)
randomize_inertia_fraction: 0.0       # principal moments x U(1-f, 1+f) per episode
randomize_sensor_noise_fraction: 0.0  # sensor noise stds x U(1-f, 1+f) per episode
reward:                      # weight of each reward term (docs/configuration.md, "Reward")
  state: 1.0
  effort: 0.01
  terminal: 1.0
  log_error: 0.02             # the log-error term (error shaping above)
environment:      # the space environment's models (not the Gym env)
  gravity: j2
  magnetic: igrf
  shadow: conical
  atmosphere: exponential
  disturbances: all
