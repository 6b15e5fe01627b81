# 6U CubeSat, 10 kg, 0.1 x 0.226 x 0.366 m.
name: 6U
mass_kg: 10.0
size_m: [0.1, 0.226, 0.366]
inertia_kgm2:
  - [0.1540, 0.0010, -0.0006]
  - [0.0010, 0.1200, 0.0008]
  - [-0.0006, 0.0008, 0.0510]
com_offset_m: [0.002, 0.003, -0.004]
residual_dipole_am2: [0.002, 0.001, -0.002]
cd: 2.2
rho_s: 0.1
rho_d: 0.3
magnetorquers:
  dipole_per_amp_am2_a: 4.0
  max_current_a: 0.1
  resistance_ohm: 25.0
  max_dipole_am2: 0.4
  tau_s: 0.02
reaction_wheels:
  inertia_kgm2: 2.0e-5
  max_torque_nm: 4.0e-3
  max_speed_rad_s: 650.0
  knee_speed_rad_s: 500.0
  coulomb_nm: 2.0e-6
  viscous_nms: 2.0e-9
  efficiency: 0.8
  idle_power_w: 0.15
sensors:
  gyro: {bias_std_rad_s: 1.0e-3}
  magnetometer: {}
  star_tracker:             # two heads (a list; one mapping for a single head)
    - period_s: 0.2         # head 0: boresight (0, 0.906, -0.423), 65 deg from -z toward +y
      dcm_sb: [[1.0, 0.0, 0.0], [0.0, -0.42261826174069944, -0.9063077870366499], [0.0, 0.9063077870366499, -0.42261826174069944]]
    - period_s: 0.2         # head 1: boresight (0, -0.906, -0.423), 65 deg from -z toward -y
      dcm_sb: [[1.0, 0.0, 0.0], [0.0, -0.42261826174069944, 0.9063077870366499], [0.0, -0.9063077870366499, -0.42261826174069944]]
      # 130 deg apart: the Sun (45 deg exclusion) never blinds both; 115 deg from nadir when
      # +z points down and 115 deg from the Sun when +z points at it (the Earth's limb at
      # 500 km plus the 25 deg exclusion spans 93 deg around nadir)
  fine_sun:                 # boresight along body +z (the Sun-pointing axis)
    period_s: 0.1
