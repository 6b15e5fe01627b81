# CubeSat/GroundTarget-v0: reaction wheels keep a body-fixed instrument axis on a ground site
# through a pass (the site drawn per episode under the ground track).
control_period_s: 0.5
physics_dt_s: 0.1
max_episode_s: 800.0
# observation_source as Pointing: "estimate" (the default, the MEKF on gyro + star-tracker heads
# + magnetometer + fine sun sensor), "sensors" or "truth"
observation_source: estimate
instrument_axis_b: [0.0, 0.0, 1.0]  # the body axis kept on the site (normalised)
secondary_axis_b: [0.0, 1.0, 0.0]   # as close as it allows to the negative orbit normal
min_elevation_deg: 10.0       # the site sees the spacecraft at elevations >= this
pass_time_min_s: 300.0        # closest approach at t ~ U(pass_time_min_s, pass_time_max_s)
pass_time_max_s: 500.0
peak_elevation_min_deg: 30.0  # the pass's peak elevation ~ U(min, max) (either side)
peak_elevation_max_deg: 90.0
site_alt_m: 0.0               # the site's height above the WGS-84 ellipsoid
initial_error_max_deg: 30.0   # initial error about the target attitude at t = 0
initial_rate_max_deg_s: 0.5
initial_wheel_fraction: 0.1
success_error_deg: 0.2        # success: error below this, while visible, for success_dwell_s
success_dwell_s: 60.0
failure_rate_deg_s: 10.0
failure_wheel_saturated_s: 10.0
hidden_error_weight: 0.1      # factor of the state term while the site is below min elevation
rate_scale_deg_s: 1.0
randomize_inertia_fraction: 0.0
randomize_sensor_noise_fraction: 0.0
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
