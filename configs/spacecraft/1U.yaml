# 1U CubeSat, 1.33 kg, 0.1 m cube.
name: 1U
mass_kg: 1.33
size_m: [0.1, 0.1, 0.1]
inertia_kgm2: [0.00225, 0.00230, 0.00210]
com_offset_m: [0.001, 0.001, -0.002]
residual_dipole_am2: [0.0005, 0.0005, 0.0005]
cd: 2.2
rho_s: 0.1
rho_d: 0.3
magnetorquers:
  dipole_per_amp_am2_a: 0.5
  max_current_a: 0.1
  resistance_ohm: 40.0
  max_dipole_am2: 0.05
reaction_wheels:
  inertia_kgm2: 1.5e-6
  max_torque_nm: 2.0e-4
  max_speed_rad_s: 800.0
  knee_speed_rad_s: 600.0
  coulomb_nm: 5.0e-7
sensors:
  gyro: {}
  magnetometer: {}
  star_tracker:             # boresight along body -z (zenith when +z points to nadir)
    dcm_sb: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
  fine_sun:                 # boresight along body +z (the Sun-pointing axis)
    period_s: 0.1
power:                      # cubesat_env.power, docs/power.md
  # cells: triple-junction GaAs, 30.18 cm^2 each (Azur Space 3G30C class: 29.5 % at AM0,
  # 28 C, beginning of life); efficiency 0.28 = cell x ~0.95 MPPT conversion
  base_load_w: 0.8          # computer, EPS, radio receiver, sensors (1U class, 0.5-1 W)
  panels:                   # two cells on each face
    - {name: +x, area_m2: 0.006036, normal_b: [1.0, 0.0, 0.0], efficiency: 0.28}
    - {name: -x, area_m2: 0.006036, normal_b: [-1.0, 0.0, 0.0], efficiency: 0.28}
    - {name: +y, area_m2: 0.006036, normal_b: [0.0, 1.0, 0.0], efficiency: 0.28}
    - {name: -y, area_m2: 0.006036, normal_b: [0.0, -1.0, 0.0], efficiency: 0.28}
    - {name: +z, area_m2: 0.006036, normal_b: [0.0, 0.0, 1.0], efficiency: 0.28}
    - {name: -z, area_m2: 0.006036, normal_b: [0.0, 0.0, -1.0], efficiency: 0.28}
  battery:                  # two Li-ion 18650 cells, 3.6 V x 2.6 Ah = 9.4 Wh each
    capacity_wh: 18.7
    charge_efficiency: 0.95     # Li-ion: ~90 % round trip
    discharge_efficiency: 0.95
    max_charge_power_w: 10.0    # C/2 per cell at 4.2 V
    max_discharge_power_w: 18.0 # 1C per cell
    soc_min: 0.2                # the EPS's undervoltage cut-off region
    soc_max: 1.0
    initial_soc: 0.8
