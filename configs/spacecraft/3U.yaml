# 3U CubeSat, 4 kg, 0.1 x 0.1 x 0.34 m, long axis along body z.
# Inertia: uniform box plus small products of inertia, wheels included (locked) [kg m^2].
name: 3U
mass_kg: 4.0
size_m: [0.1, 0.1, 0.34]
inertia_kgm2:
  - [0.0410, 0.0004, -0.0002]
  - [0.0004, 0.0415, 0.0003]
  - [-0.0002, 0.0003, 0.0072]
com_offset_m: [0.002, -0.001, 0.005]   # within the CubeSat spec's 2 cm
residual_dipole_am2: [0.001, -0.0005, 0.002]
cd: 2.2
rho_s: 0.1
rho_d: 0.3
magnetorquers:              # three torque rods, 0.2 A m^2 each (iMTQ class)
  dipole_per_amp_am2_a: 2.0
  max_current_a: 0.1
  resistance_ohm: 30.0
  max_dipole_am2: 0.2
  tau_s: 0.02
reaction_wheels:            # three orthogonal wheels, 3.2 mN m s at 6200 rpm
  inertia_kgm2: 5.0e-6
  max_torque_nm: 1.0e-3
  max_speed_rad_s: 650.0
  knee_speed_rad_s: 500.0
  coulomb_nm: 1.0e-6
  viscous_nms: 1.0e-9
  efficiency: 0.8
  idle_power_w: 0.1
sensors:
  gyro:
    period_s: 0.1
    sigma_v_rad_per_sqrt_s: 1.0e-4
    sigma_u_rad_per_s_sqrt_s: 1.0e-6
    bias_std_rad_s: 1.0e-3
  magnetometer:
    period_s: 0.1
    noise_std_t: 1.0e-7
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
power:                      # cubesat_env.power, docs/power.md
  # cells: triple-junction GaAs, 30.18 cm^2 each (Azur Space 3G30C class: 29.5 % at AM0,
  # 28 C, beginning of life); efficiency 0.28 = cell x ~0.95 MPPT conversion
  base_load_w: 3.0          # computer, EPS, radio receiver, payload standby (3U class)
  panels:                   # 7 cells per long face, 2 per end, two deployed 7-cell wings
    - {name: +x, area_m2: 0.021126, normal_b: [1.0, 0.0, 0.0], efficiency: 0.28}
    - {name: -x, area_m2: 0.021126, normal_b: [-1.0, 0.0, 0.0], efficiency: 0.28}
    - {name: +y, area_m2: 0.021126, normal_b: [0.0, 1.0, 0.0], efficiency: 0.28}
    - {name: -y, area_m2: 0.021126, normal_b: [0.0, -1.0, 0.0], efficiency: 0.28}
    - {name: +z, area_m2: 0.006036, normal_b: [0.0, 0.0, 1.0], efficiency: 0.28}
    - {name: -z, area_m2: 0.006036, normal_b: [0.0, 0.0, -1.0], efficiency: 0.28}
    # wings hinged at the +z end, deployed perpendicular to the long axis, cells facing +z
    # (the Sun-pointing axis): 16 cells, ~18 W when Sun-pointing
    - {name: wing+x, area_m2: 0.021126, normal_b: [0.0, 0.0, 1.0], efficiency: 0.28,
       deployable: true}
    - {name: wing-x, area_m2: 0.021126, normal_b: [0.0, 0.0, 1.0], efficiency: 0.28,
       deployable: true}
  battery:                  # four Li-ion 18650 cells, 3.6 V x 2.6 Ah = 9.4 Wh each
    capacity_wh: 37.4
    charge_efficiency: 0.95     # Li-ion: ~90 % round trip
    discharge_efficiency: 0.95
    max_charge_power_w: 20.0    # C/2 per cell at 4.2 V
    max_discharge_power_w: 37.0 # 1C per cell
    soc_min: 0.2                # the EPS's undervoltage cut-off region
    soc_max: 1.0
    initial_soc: 0.8
