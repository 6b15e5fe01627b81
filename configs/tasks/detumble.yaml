# CubeSat/Detumble-v0: magnetorquers drive |omega| below success_rate_deg_s.
control_period_s: 1.0        # one action per second (B-dot flies at 1-10 Hz)
physics_dt_s: 0.25           # RK4 substeps per action: 4
max_episode_s: 17000.0       # three orbits at 500 km
observation_source: estimate  # estimate (MEKF: gyro + magnetometer) | sensors | truth
initial_rate_min_deg_s: 5.0
initial_rate_max_deg_s: 15.0
success_rate_deg_s: 1.0
success_dwell_s: 60.0
failure_rate_deg_s: 60.0
rate_scale_deg_s: 10.0
randomize_inertia_fraction: 0.0       # principal moments x U(1-f, 1+f) per episode
randomize_sensor_noise_fraction: 0.0  # sensor noise stds x U(1-f, 1+f) per episode
reward:                      # weight of each reward term (docs/configuration.md, "Reward")
  state: 1.0
  effort: 0.01
  terminal: 1.0
environment:      # the space environment's models (not the Gym env)
  gravity: j2
  magnetic: igrf
  shadow: conical
  atmosphere: exponential
  disturbances: all
