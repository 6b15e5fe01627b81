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
power:                      # cubesat_env.power, docs/power.md
  # cells: triple-junction GaAs, 30.18 cm^2 each (Azur Space 3G30C class: 29.5 % at AM0,
  # 28 C, beginning of life); efficiency 0.28 = cell x ~0.95 MPPT conversion
  base_load_w: 6.0          # computer, EPS, radio receiver, payload standby (6U class)
  panels:                   # 18 cells per large face, 7 per narrow face, 4 per end
    - {name: +x, area_m2: 0.054324, normal_b: [1.0, 0.0, 0.0], efficiency: 0.28}
    - {name: -x, area_m2: 0.054324, normal_b: [-1.0, 0.0, 0.0], efficiency: 0.28}
    - {name: +y, area_m2: 0.021126, normal_b: [0.0, 1.0, 0.0], efficiency: 0.28}
    - {name: -y, area_m2: 0.021126, normal_b: [0.0, -1.0, 0.0], efficiency: 0.28}
    - {name: +z, area_m2: 0.012072, normal_b: [0.0, 0.0, 1.0], efficiency: 0.28}
    - {name: -z, area_m2: 0.012072, normal_b: [0.0, 0.0, -1.0], efficiency: 0.28}
    # two deployed 18-cell wings facing +z (the Sun-pointing axis): 40 cells, ~46 W
    - {name: wing+x, area_m2: 0.054324, normal_b: [0.0, 0.0, 1.0], efficiency: 0.28,
       deployable: true}
    - {name: wing-x, area_m2: 0.054324, normal_b: [0.0, 0.0, 1.0], efficiency: 0.28,
       deployable: true}
  battery:                  # eight Li-ion 18650 cells, 3.6 V x 2.6 Ah = 9.4 Wh each
    capacity_wh: 75.0
    charge_efficiency: 0.95     # Li-ion: ~90 % round trip
    discharge_efficiency: 0.95
    max_charge_power_w: 40.0    # C/2 per cell at 4.2 V
    max_discharge_power_w: 75.0 # 1C per cell
    soc_min: 0.2                # the EPS's undervoltage cut-off region
    soc_max: 1.0
    initial_soc: 0.8
