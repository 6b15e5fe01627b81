"""Faults (cubesat_env.faults and the fault stage), the power stage in the env, and the
curriculum (set_curriculum, the schedule, the SB3 callback, train.py --curriculum)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cubesat_env.config import ConfigError
from cubesat_env.envs import DetumbleEnv, DetumbleVectorEnv, PointingEnv
from cubesat_env.envs.spec import resolve
from cubesat_env.faults import FaultConfig, fault_state, sample_lane

SHORT = {"max_episode_s": 40.0}


def _faults(**kinds):
    return {"spacecraft": {"faults": kinds}, "task": dict(SHORT)}


# ------------------------------------------------------------------------------ schema
@pytest.mark.parametrize("faults, key", [
    ({"wheel_jammed": {"probability": 0.1, "onset_s": 0}}, "spacecraft.faults.wheel_jammed"),
    ({"coil_open": {"probability": 1.5, "onset_s": 0}}, "spacecraft.faults.coil_open.probability"),
    ({"coil_open": {"onset_s": 0}}, "spacecraft.faults.coil_open.probability"),
    ({"coil_open": {"probability": 0.1, "onset_s": [5, 1]}},
     "spacecraft.faults.coil_open.onset_s"),
    ({"coil_open": {"probability": 0.1, "onset_s": -1}}, "spacecraft.faults.coil_open.onset_s"),
    ({"coil_open": {"probability": 0.1, "onset_s": 0, "unit": -1}},
     "spacecraft.faults.coil_open.unit"),
    ({"coil_open": {"probability": 0.1, "onset_s": 0, "fraction": 0.5}},
     "spacecraft.faults.coil_open"),
    ({"wheel_torque_limit": {"probability": 0.1, "onset_s": 0}},
     "spacecraft.faults.wheel_torque_limit.fraction"),
    ({"wheel_friction": {"probability": 0.1, "onset_s": 0, "factor": 0.5}},
     "spacecraft.faults.wheel_friction.factor"),
    ({"sensor_dropout": {"probability": 0.1, "onset_s": 0, "sensor": "lidar"}},
     "spacecraft.faults.sensor_dropout.sensor"),
    ({"sensor_dropout": [{"probability": 0.1, "onset_s": 0, "sensor": "gyro"},
                         {"probability": 0.1, "onset_s": 0}]},
     "spacecraft.faults.sensor_dropout[1].sensor"),
    ({"gyro_bias_jump": {"probability": 0.1, "onset_s": 0, "magnitude_deg_s": [1, math.nan]}},
     "spacecraft.faults.gyro_bias_jump.magnitude_deg_s"),
    ({"star_tracker_loss": {"probability": 0.1, "onset_s": 0, "duration_s": [-1, 2]}},
     "spacecraft.faults.star_tracker_loss.duration_s"),
])
def test_fault_config_errors_name_the_key(faults, key):
    with pytest.raises(ConfigError) as e:
        resolve("detumble", overrides={"spacecraft": {"faults": faults}})
    assert f"{key}:" in str(e.value) and "3U.yaml" in str(e.value), str(e.value)


def test_sampler_rates_onsets_and_independence():
    """Occurrence frequency ~ probability (5 binomial sigmas), onsets uniform inside their
    range, and an entry's draws do not depend on another entry's probability."""
    raw = {"coil_open": {"probability": 0.3, "onset_s": [10, 20]},
           "gyro_bias_jump": {"probability": 1.0, "onset_s": [0, 5], "magnitude_deg_s": 0.5}}
    cfg = FaultConfig.from_dict(raw)
    cfg0 = cfg.with_probability("coil_open", 0.0)
    n = 4000
    st, st0 = fault_state(n, 0, 3, 0), fault_state(n, 0, 3, 0)
    for k in range(n):
        sample_lane(cfg, np.random.default_rng(k), st, k)
        sample_lane(cfg0, np.random.default_rng(k), st0, k)
    onset = st.coil_open_s.min(axis=1)
    hit = np.isfinite(onset)
    assert abs(hit.mean() - 0.3) <= 5 * math.sqrt(0.3 * 0.7 / n)
    assert np.all((onset[hit] >= 10) & (onset[hit] <= 20))
    assert abs(onset[hit].mean() - 15.0) <= 5 * 10 / math.sqrt(12 * hit.sum())
    assert not np.isfinite(st0.coil_open_s).any()
    np.testing.assert_array_equal(st.gyro_jump_s, st0.gyro_jump_s)
    np.testing.assert_array_equal(st.gyro_jump_rad_s, st0.gyro_jump_rad_s)
    np.testing.assert_allclose(np.linalg.norm(st.gyro_jump_rad_s, axis=1), math.radians(0.5),
                               rtol=4e-16 * 4)


# ------------------------------------------------------------------------------ in the env
def _run(env, n, action):
    out = []
    for _ in range(n):
        out.append(env.step(action))
    return out


def test_no_fault_drawn_is_bit_identical_to_no_faults_section():
    """Faults configured with probability 0 change nothing: the trajectory equals the
    default env's bit for bit (the fault draws come after the initial state)."""
    a = DetumbleEnv(overrides={"task": dict(SHORT)})
    b = DetumbleEnv(overrides=_faults(coil_open={"probability": 0.0, "onset_s": [0, 10]},
                                      gyro_bias_jump={"probability": 0.0, "onset_s": 1,
                                                      "magnitude_deg_s": 1.0}))
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    np.testing.assert_array_equal(oa, ob)
    act = np.array([0.3, -0.7, 1.0])
    for (o1, r1, *_), (o2, r2, *_) in zip(_run(a, 10, act), _run(b, 10, act)):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


def test_coil_open_gyro_jump_and_dropout_take_effect_at_onset():
    """Bit-identical to the fault-free twin before the first onset; then the coil's dipole
    limit is 0 (its dipole gone within a step: tau = 20 ms), the gyro bias is the twin's plus
    the drawn jump, and the magnetometer is invalid inside its window only; the noise streams
    stay in step with the twin's."""
    faults = dict(coil_open={"probability": 1.0, "onset_s": 3, "unit": 0},
                  gyro_bias_jump={"probability": 1.0, "onset_s": 4, "magnitude_deg_s": 2.0},
                  sensor_dropout={"probability": 1.0, "onset_s": 5, "duration_s": 3,
                                  "sensor": "magnetometer"})
    env = DetumbleEnv(overrides=_faults(**faults))
    twin = DetumbleEnv(overrides={"task": dict(SHORT)})
    env.reset(seed=11)
    twin.reset(seed=11)
    act = np.ones(3)
    for step in range(1, 12):
        o1, _, _, _, i1 = env.step(act)
        o2, _, _, _, i2 = twin.step(act)
        t = i1["t_s"]
        assert t == step
        if t <= 3:  # the faults start at the boundary t = 3
            np.testing.assert_array_equal(o1, o2)
        else:
            assert env.core.mtq.max_dipole_am2[0, 0] == 0.0
            # the period mean of the decaying dipole: m0 tau (1 - e^(-T / tau)) / T, T = 1 s
            m0, tau = 0.2, 0.02
            expect = m0 * tau * -math.expm1(-1.0 / tau) if t == 4 else 0.0
            assert abs(i1["dipole_b_am2"][0]) == pytest.approx(expect, rel=1e-12, abs=1e-15)
        jump = env.core.faults.gyro_jump_rad_s[0]
        d_bias = env.core.gyro_s.bias_rad_s[0] - twin.core.gyro_s.bias_rad_s[0]
        if t < 4:
            np.testing.assert_array_equal(d_bias, 0.0)
        elif t >= 5:  # applied for the period from t = 4
            np.testing.assert_allclose(d_bias, jump, rtol=0, atol=64 * 2.2e-16 * np.abs(
                env.core.gyro_s.bias_rad_s[0]).max())
        if 5 < t <= 8:  # the periods 5-6, 6-7, 7-8: their samples, up to t = 8, are lost
            assert not i1["magnetometer_valid"]
        else:
            assert i1["magnetometer_valid"] == i2["magnetometer_valid"]
        np.testing.assert_array_equal(env.core.rng, twin.core.rng)
    assert np.linalg.norm(jump) == pytest.approx(math.radians(2.0), rel=1e-15)


def test_vector_lane_k_equals_single_env_seeded_s_plus_k_with_faults():
    faults = dict(coil_open={"probability": 0.5, "onset_s": [0, 6]},
                  gyro_bias_jump={"probability": 0.5, "onset_s": [0, 6],
                                  "magnitude_deg_s": [0.1, 1.0]},
                  sensor_dropout={"probability": 0.5, "onset_s": [0, 6], "duration_s": [1, 3],
                                  "sensor": "gyro"})
    ov = _faults(**faults)
    vec = DetumbleVectorEnv(num_envs=4, overrides=ov)
    vec.reset(seed=30)
    act = np.tile([0.5, -0.5, 0.2], (4, 1))
    for _ in range(8):
        ov_obs, *_ = vec.step(act)
    for k in range(4):
        env = DetumbleEnv(overrides=ov)
        env.reset(seed=30 + k)
        for _ in range(8):
            o, *_ = env.step(act[k])
        np.testing.assert_array_equal(o, ov_obs[k])
        for name, a in env.core.faults._asdict().items():
            np.testing.assert_array_equal(a[0], getattr(vec.core.faults, name)[k], err_msg=name)


def test_snapshot_carries_faults_and_battery():
    ov = _faults(coil_open={"probability": 1.0, "onset_s": [4, 8]})
    ov["task"]["power"] = {"enabled": True}
    env = DetumbleEnv(overrides=ov)
    env.reset(seed=2)
    act = np.array([1.0, -1.0, 0.5])
    _run(env, 2, act)
    snap = env.get_state()
    a = _run(env, 8, act)
    other = DetumbleEnv(overrides=ov)
    other.reset(seed=99)
    other.set_state(snap)
    b = _run(other, 8, act)
    for (o1, r1, _, _, i1), (o2, r2, _, _, i2) in zip(a, b):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and i1["battery_soc"] == i2["battery_soc"]


def test_power_stage_energy_bookkeeping_and_depletion():
    """The battery integrates (solar - load) per period: E_{k+1} = E_k + battery_power_w x
    period, the load is base + actuator power; a too-small battery under a large base load is
    depleted and ends the episode when asked to."""
    ov = {"task": {**SHORT, "power": {"enabled": True}}}
    env = DetumbleEnv(overrides=ov)
    _, info = env.reset(seed=4)
    cap = env.core.power_cfg.battery.capacity_j
    e = info["battery_soc"] * cap
    assert info["battery_soc"] == 0.8
    for _ in range(5):
        _, _, term, _, info = env.step(np.array([1.0, 1.0, 1.0]))
        assert info["load_power_w"] == pytest.approx(3.0 + info["power_w"], rel=1e-15)
        assert info["battery_soc"] * cap == pytest.approx(e + info["battery_power_w"] * 1.0,
                                                          rel=1e-14)
        e = info["battery_soc"] * cap
        assert 0 <= info["solar_power_w"] <= 1361 * 0.28 * 0.2 and not term
    small = {"spacecraft": {"power": {"base_load_w": 500.0, "battery": {
        "capacity_wh": 0.1, "soc_min": 0.2, "initial_soc": 0.3}}},
        "task": {**SHORT, "power": {"enabled": True, "terminate_on_depletion": True,
                                    "depletion_penalty": 2.0}}}
    env = DetumbleEnv(overrides=small)
    env.reset(seed=4)
    _, r, term, _, info = env.step(np.zeros(3))
    assert info["power_depleted"] and term and info["battery_soc"] == pytest.approx(0.2)
    assert r == pytest.approx(info["reward_terms"]["state"] + info["reward_terms"]["effort"]
                              + info["reward_terms"]["terminal"] - 2.0, abs=1e-12)
    from cubesat_env.config import load_section
    bare = load_section("spacecraft", "3U")[0]
    bare.pop("power")
    with pytest.raises(ConfigError, match="power.enabled"):
        resolve("detumble", spacecraft=bare, overrides={"task": {"power": {"enabled": True}}})


def test_wheel_stuck_coasts_under_friction():
    """A stuck wheel gets no motor torque whatever the command: its speed changes by the
    friction alone (the guard keeps friction from reversing it)."""
    ov = {"spacecraft": {"faults": {"wheel_stuck": {"probability": 1.0, "onset_s": 0,
                                                    "unit": 1}}},
          "task": {"max_episode_s": 20.0}}
    env = PointingEnv(overrides=ov)
    env.reset(seed=3)
    assert env.core.rw.max_torque_nm[0, 1] == 0.0
    assert env.core.rw.max_torque_nm[0, 0] > 0.0
    for _ in range(3):
        env.step(np.array([0.0, 1.0, 0.0]))
        assert env.core.wheel_u_motor[0, 1] == 0.0


# ------------------------------------------------------------------------------ curriculum
def test_curriculum_changes_initial_conditions_at_next_reset():
    vec = DetumbleVectorEnv(num_envs=8, overrides={"task": dict(SHORT)})
    vec.reset(seed=0)
    now = vec.set_curriculum(initial_rate_min_deg_s=1.0, initial_rate_max_deg_s=2.0)
    assert now["initial_rate_max_deg_s"] == 2.0
    _, info = vec.reset(seed=1)
    rates = info["rate_deg_s"]
    assert np.all((rates >= 1.0 - 1e-9) & (rates <= 2.0 + 1e-9)), rates
    vec.set_curriculum({"initial_rate_min_deg_s": 20.0, "initial_rate_max_deg_s": 30.0})
    _, info = vec.reset(seed=1)
    assert np.all((info["rate_deg_s"] >= 20 - 1e-9) & (info["rate_deg_s"] <= 30 + 1e-9))


@pytest.mark.parametrize("changes, key", [
    ({"initial_rate_max_deg_s": 70.0}, "initial_rate_max_deg_s"),  # above failure_rate 60
    ({"initial_rate_min_deg_s": 20.0}, "initial_rate_min_deg_s"),  # above the max 15
    ({"initial_error_max_deg": 10.0}, "initial_error_max_deg"),  # not a detumble key
    ({"randomize_inertia_fraction": 0.5}, "randomize_inertia_fraction"),
    ({"faults": {"coil_open": 0.2}}, "faults.coil_open"),  # no faults section
])
def test_curriculum_errors_name_the_key_and_change_nothing(changes, key):
    env = DetumbleEnv(overrides={"task": dict(SHORT)})
    before = env.core.spec
    with pytest.raises(ConfigError) as e:
        env.set_curriculum(changes)
    assert f"{key}:" in str(e.value), str(e.value)
    assert env.core.spec is before


def test_curriculum_fault_probability():
    ov = _faults(coil_open={"probability": 0.0, "onset_s": 0})
    vec = DetumbleVectorEnv(num_envs=6, overrides=ov)
    vec.reset(seed=0)
    assert not np.isfinite(vec.core.faults.coil_open_s).any()
    vec.set_curriculum(faults={"coil_open": 1.0})
    vec.reset(seed=0)
    assert np.all(np.isfinite(vec.core.faults.coil_open_s).sum(axis=1) == 1)
    with pytest.raises(ConfigError, match="faults.coil_open.probability"):
        vec.set_curriculum({"faults.coil_open": 2.0})


def test_schedule_interpolation_and_errors(tmp_path):
    from agents.curriculum import Schedule
    s = Schedule.load({"points": [{"step": 0, "initial_rate_max_deg_s": 2.0},
                                  {"step": 50, "faults": {"coil_open": 0.5}},
                                  {"step": 100, "initial_rate_max_deg_s": 12.0}]})
    assert s.value_at(0) == {"initial_rate_max_deg_s": 2.0, "faults.coil_open": 0.5}
    assert s.value_at(25)["initial_rate_max_deg_s"] == 4.5
    assert s.value_at(1000)["initial_rate_max_deg_s"] == 12.0
    st = Schedule.load({"interpolate": "step", "points": s.to_dict()["points"]})
    assert st.value_at(99)["initial_rate_max_deg_s"] == 2.0
    p = tmp_path / "bad.yaml"
    p.write_text("points:\n  - {step: 10, initial_rate_max_deg_s: 1}\n"
                 "  - {step: 5, initial_rate_max_deg_s: 2}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: points\[1\].step"):
        Schedule.load(p)
    with pytest.raises(ConfigError, match=r"points\[0\].initial_rate_max_deg_s"):
        Schedule.load([{"step": 0, "initial_rate_max_deg_s": "fast"}])


def test_callback_applies_schedule_during_training_and_train_py_option(tmp_path):
    """train.py --curriculum: the schedule is checked, saved in config.yaml and applied as the
    run trains; the sampled initial rates follow it."""
    import yaml

    from agents import train
    sched = tmp_path / "curriculum.yaml"
    sched.write_text("interpolate: step\npoints:\n"
                     "  - {step: 0, initial_rate_min_deg_s: 1, initial_rate_max_deg_s: 2}\n"
                     "  - {step: 256, initial_rate_min_deg_s: 20, initial_rate_max_deg_s: 30}\n")
    seen = []
    from stable_baselines3.common.callbacks import BaseCallback

    class Spy(BaseCallback):
        def _on_step(self):
            venv = self.training_env
            while hasattr(venv, "venv"):
                venv = venv.venv
            seen.append((self.num_timesteps, venv.core.spec.params["initial_rate_max_deg_s"]))
            return True

    run = train.main(["--env", "CubeSat/Detumble-v0", "--algo", "ppo", "--n-envs", "4",
                      "--total-steps", "512", "--out", str(tmp_path), "--name", "cur",
                      "--no-progress", "--curriculum", str(sched), "--env-kwargs",
                      "overrides.task.max_episode_s=30", "--hyperparams", "n_steps=64",
                      "batch_size=256", "n_epochs=1", "policy_kwargs.net_arch=[8,8]",
                      "log_freq_steps=512"], extra_callbacks=[Spy()])
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg["curriculum"]["points"][1]["initial_rate_max_deg_s"] == 30.0
    assert (4, 2.0) in seen and any(s >= 256 and v == 30.0 for s, v in seen)
    bad = tmp_path / "bad.yaml"
    bad.write_text("points:\n  - {step: 0, initial_error_max_deg: 5}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: points\[0\] \(step 0\): "
                       "initial_error_max_deg"):  # checked before the model is built
        train.main(["--env", "CubeSat/Detumble-v0", "--n-envs", "2", "--total-steps", "64",
                    "--out", str(tmp_path), "--name", "bad", "--no-progress",
                    "--curriculum", str(bad)])


def test_pickled_env_with_faults_and_power_continues_like_the_original():
    import copy
    import pickle

    ov = _faults(coil_open={"probability": 1.0, "onset_s": [2, 6]},
                 sensor_dropout={"probability": 1.0, "onset_s": 1, "duration_s": 3,
                                 "sensor": "gyro"})
    ov["task"]["power"] = {"enabled": True}
    env = DetumbleVectorEnv(num_envs=3, overrides=ov)
    env.reset(seed=8)
    act = np.tile([0.2, 0.9, -0.4], (3, 1))
    env.step(act)
    for how in (copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e))):
        twin = how(env)
        a, b = copy.deepcopy(env), twin
        for _ in range(8):
            oa, ra, _, _, ia = a.step(act)
            ob, rb, _, _, ib = b.step(act)
            np.testing.assert_array_equal(oa, ob)
            np.testing.assert_array_equal(ra, rb)
            np.testing.assert_array_equal(ia["battery_soc"], ib["battery_soc"])
            np.testing.assert_array_equal(ia["faults_active"], ib["faults_active"])


def test_fault_benchmark_help(capsys):
    from agents import fault_benchmark
    with pytest.raises(SystemExit) as e:
        fault_benchmark.main(["--help"])
    assert e.value.code == 0 and "--episodes" in capsys.readouterr().out
    # every case is a valid faults section
    for task, cases in fault_benchmark.CASES.items():
        for faults in cases.values():
            if faults is not None:
                resolve(task, overrides={"spacecraft": {"faults": faults}})
