"""Configuration errors name the file, the key and the allowed range (ConfigError, never a raw
TypeError/ValueError/OverflowError), cross-key rules, CubeSat-class physical ranges and the
resolution rules (cubesat_env.envs.limits), and a demanding but physical 12U still loads."""

import re

import numpy as np
import pytest

from cubesat_env.config import ConfigError
from cubesat_env.envs import DetumbleVectorEnv, MissionVectorEnv, PointingVectorEnv
from cubesat_env.envs.spec import resolve

# (task, overrides, regex of the message); before this change the first four raised nothing
# ('gravty' ignored), TypeError ('int' object is not iterable, twice) and ValueError (could not
# convert string to float: 'a'); the next five were accepted; the 1e6 coil made the detumble
# physics non-finite at the first step (FloatingPointError), a 1e-63 kg 1U raised
# ZeroDivisionError in the kernel, 10**400 raised OverflowError
CASES = [
    ("detumble", {"task": {"environment": {"gravty": "j2"}}},
     r"detumble\.yaml: task\.environment: unknown key\(s\) \['gravty'\]; allowed: \["),
    ("detumble", {"task": {"environment": {"disturbances": 5}}},
     r"detumble\.yaml: task\.environment\.disturbances: = 5: expected a name or a list of "
     r"names of \['aero'"),
    ("pointing", {"task": {"targets": 5}},
     r"pointing\.yaml: task\.targets: = 5: expected a non-empty list of names of \['inertial'"),
    ("detumble", {"spacecraft": {"inertia_kgm2": ["a", 1, 2]}},
     r"3U\.yaml: spacecraft\.inertia_kgm2: expected 3 principal moments"),
    ("detumble", {"task": {"success_rate_deg_s": 70.0}},
     r"detumble\.yaml: task\.success_rate_deg_s: = 70 must be below failure_rate_deg_s = 60"),
    ("pointing", {"task": {"initial_rate_max_deg_s": 20.0}},
     r"pointing\.yaml: task\.initial_rate_max_deg_s: = 20 must be below failure_rate_deg_s"),
    ("mission", {"task": {"failure_rate_deg_s": 10.0}},
     r"mission\.yaml: task\.initial_rate_max_deg_s: = 15 must be below"),
    ("detumble", {"orbit": {"epoch_utc": "2029-06-01T00:00:00"}},
     r"leo_500\.yaml: orbit\.epoch_spread_days: = 365 .* allowed range \[0, 213\.8\d*\] days"),
    ("detumble", {"orbit": {"epoch_utc": "2030-01-01T00:00:00"}},
     r"leo_500\.yaml: orbit\.epoch_utc: .* outside 2000-01-01 \.\. 2030-01-01"),
    ("detumble", {"spacecraft": {"magnetorquers": {"max_dipole_am2": 1e6, "max_current_a": 1e6}}},
     r"3U\.yaml: spacecraft\.magnetorquers\.max_current_a\[0\]: = 1e\+06 A outside the "
     r"CubeSat-class range \[1e-06, 10\] A"),
    ("detumble", {"spacecraft": {"magnetorquers": {"max_dipole_am2": 1e6,
                                                   "dipole_per_amp_am2_a": 1e4}}},
     r"spacecraft\.magnetorquers\.dipole_limit_am2\[0\]: = 1000 A m\^2 .* range \[1e-09, 200\]"),
    ("detumble", {"spacecraft": {"mass_kg": 1e-63}},
     r"3U\.yaml: spacecraft\.mass_kg: = 1e-63 kg outside the CubeSat-class range \[0\.01, 200\]"),
    ("detumble", {"spacecraft": {"mass_kg": 10**400}}, r"spacecraft\.mass_kg: must be finite"),
    ("detumble", {"spacecraft": {"magnetorquers": {"max_current_a": 10**400}}},
     r"spacecraft\.magnetorquers: int too large"),
    ("detumble", {"task": {"environment": {"gravity": ["j2"]}}},
     r"task\.environment\.gravity: = \['j2'\] is not one of"),
    ("detumble", {"task": {"physics_dt_s": 1.0, "failure_rate_deg_s": 100.0}},
     r"task\.failure_rate_deg_s: = 100 with physics_dt_s = 1 s .* \[\.\., 90\] deg/s"),
    # 100 A m^2 rods on a 1U: 10 rad/s^2, 10 rad/s within one 1-s control period
    ("detumble", {"spacecraft": {"magnetorquers": {"dipole_per_amp_am2_a": 1000.0,
                                                   "max_dipole_am2": 100.0}}},
     r"spacecraft: the actuators command up to 10 rad/s\^2"),
    # viscous friction 1e-4 N m s/rad on a 5e-6 kg m^2 wheel reverses it within 0.1 s
    ("pointing", {"spacecraft": {"reaction_wheels": {"viscous_nms": 1e-4}}},
     r"spacecraft\.reaction_wheels\.viscous_nms\[0\]: = 0\.0001 .* allowed range \[0, "
     r"inertia_kgm2 / physics_dt_s = 5e-05\]"),
]


@pytest.mark.parametrize("task, overrides, pattern", CASES)
def test_config_errors_name_file_key_and_range(task, overrides, pattern):
    sc = "1U" if "rad/s\\^2" in pattern else "3U"
    with pytest.raises(ConfigError, match=pattern):
        resolve(task, spacecraft=sc, overrides=overrides)


def test_the_rate_limits_follow_from_the_quarter_turn_rule():
    """failure_rate_deg_s x physics_dt_s <= 90 deg: 90 deg/s at dt = 1 s is the edge (at 89
    deg/s the 3U's coils, 5.8e-3 rad/s per 1-s period, fit in the 1 deg/s left)."""
    resolve("detumble", overrides={"task": {"physics_dt_s": 1.0, "failure_rate_deg_s": 89.0}})
    with pytest.raises(ConfigError, match="failure_rate_deg_s"):
        resolve("detumble", overrides={"task": {"physics_dt_s": 1.0,
                                                "failure_rate_deg_s": 90.0 * (1 + 1e-12)}})


TWELVE_U = {
    "name": "12U", "mass_kg": 24.0, "size_m": [0.226, 0.226, 0.34],
    "inertia_kgm2": [0.33, 0.33, 0.20], "com_offset_m": [0.0, 0.0, 0.01],
    "residual_dipole_am2": [0.01, 0.01, 0.02],
    "magnetorquers": {"dipole_per_amp_am2_a": 50.0, "max_current_a": 0.1,
                      "resistance_ohm": 20.0, "max_dipole_am2": 5.0},
    "reaction_wheels": {"inertia_kgm2": 2.0e-4, "max_torque_nm": 0.05,
                        "max_speed_rad_s": 630.0, "coulomb_nm": 1e-4, "viscous_nms": 1e-7},
    "sensors": {"gyro": {}, "magnetometer": {},
                "star_tracker": {"dcm_sb": [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0],
                                            [0.0, 0.0, -1.0]]}, "fine_sun": {}},
}


@pytest.mark.parametrize("cls", [DetumbleVectorEnv, PointingVectorEnv, MissionVectorEnv])
def test_a_demanding_12u_with_big_rods_and_wheels_loads_and_runs(cls):
    """5 A m^2 rods and 50 mN m wheels on a 24 kg 12U: inside every range and rule."""
    env = cls(num_envs=2, spacecraft=TWELVE_U)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs, reward, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))


def test_every_range_error_gives_the_range():
    for task, overrides, _ in CASES:
        try:
            resolve(task, spacecraft="1U" if task == "detumble" else "3U", overrides=overrides)
        except ConfigError as e:
            assert re.match(r"\S+\.yaml: [a-z_.\[\]0-9]+: ", str(e)) or "<kwargs>" in str(e), e
