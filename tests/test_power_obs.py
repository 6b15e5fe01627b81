"""The power stage seen by a learner: the optional observation fields (``task.power.observe``),
the depletion reward term (``task.reward.depletion``, old key ``power.depletion_penalty``), and
the baselines reading the declared observation layout (field names, not column numbers)."""

from __future__ import annotations

import numpy as np
import pytest

from cubesat_env.config import ConfigError, load_section
from cubesat_env.envs import DetumbleEnv, DetumbleVectorEnv, PointingEnv
from cubesat_env.envs.spec import TaskConfig, resolve
from cubesat_env.tasks import TASKS

SHORT = {"max_episode_s": 20.0}
POWER = {"enabled": True}
OBSERVE = {"enabled": True, "observe": True}
S0 = 1361.0  # W/m^2 (the solar constant, IAU 2015 B3)
F32_EPS = float(np.finfo(np.float32).eps)


def _task(task="detumble", **kw):
    """Task overrides of a short episode (the ground task's pass inside it)."""
    short = dict(SHORT, pass_time_min_s=2.0, pass_time_max_s=5.0) if task == "ground_target" \
        else SHORT
    return {"task": {**short, **kw}}


def _run(env, steps, action):
    out = []
    for _ in range(steps):
        out.append(env.step(action))
    return out


# ------------------------------------------------------------------------------ config
@pytest.mark.parametrize("task, key", [
    ({"power": {"observe": True}}, "task.power.observe"),
    ({"power": {"terminate_on_depletion": True}}, "task.power.terminate_on_depletion"),
    ({"reward": {"depletion": 1.0}}, "task.reward.depletion"),
    ({"power": {"enabled": True, "depletion_penalty": 1.0}, "reward": {"depletion": 2.0}},
     "task.power.depletion_penalty"),
    ({"power": {"enabled": True}, "reward": {"depletion": -1.0}}, "task.reward.depletion"),
    ({"power": {"enabled": True}, "reward": {"depletion": 101.0}}, "task.reward.depletion"),
    ({"power": {"enabled": True, "observe": 1.5}}, "task.power.observe"),
])
def test_power_keys_errors_name_the_key(task, key):
    with pytest.raises(ConfigError) as e:
        resolve("detumble", overrides={"task": task})
    assert f"{key}:" in str(e.value), str(e.value)


def test_depletion_penalty_is_the_old_name_of_reward_depletion():
    old = resolve("pointing", overrides=_task(power={"enabled": True, "depletion_penalty": 3.0}))
    new = resolve("pointing", overrides=_task(power=POWER, reward={"depletion": 3.0}))
    assert old.reward_weights == new.reward_weights and old.reward_weights["depletion"] == 3.0
    assert "depletion_penalty" not in old.power
    for name, t in TASKS.items():  # every task declares the term, off by default
        assert t.reward_weights["depletion"] == 0.0, name


# ------------------------------------------------------------------------------ observation
def _solar_ref_w(spacecraft="3U"):
    """S0 x sum_k eta_k A_k from the spacecraft file's panels (independent of cubesat_env.power)."""
    panels = load_section("spacecraft", spacecraft)[0]["power"]["panels"]
    return S0 * sum(p["efficiency"] * p["area_m2"] for p in panels)


@pytest.mark.parametrize("name", list(TASKS))
def test_power_fields_are_declared_last_and_hold_soc_and_generated_power(name):
    """With power.observe the observation gains battery_soc and solar_power after every other
    field (declared layout = observation_space, bounds [0, 1] and [0, ..]); the other columns
    equal the power-off observation's bit for bit, on every step (the power stage does not act
    on the physics); the fields hold info's state of charge and the generated power over
    S0 sum eta_k A_k of the spacecraft file."""
    cls = TASKS[name].front_end()
    off = cls(overrides=_task(name, power=POWER))
    on = cls(overrides=_task(name, power=OBSERVE))
    lay = on.task_spec.obs_layout
    dim = off.observation_space.shape[0]
    assert list(lay)[-2:] == ["battery_soc", "solar_power"]
    assert lay["battery_soc"] == slice(dim, dim + 1) and lay["solar_power"] == slice(dim + 1,
                                                                                    dim + 2)
    assert on.observation_space.shape == (dim + 2,)
    assert on.observation_space.low[dim] == 0.0 and on.observation_space.high[dim] == 1.0
    assert on.observation_space.low[dim + 1] == 0.0
    assert list(off.task_spec.obs_layout) == list(lay)[:-2]
    ref = _solar_ref_w()
    o1, _ = off.reset(seed=7)
    o2, info = on.reset(seed=7)
    act = np.full(on.action_space.shape, 0.3, dtype=np.float32)
    for _ in range(6):
        np.testing.assert_array_equal(o2[:dim], o1)
        assert o2 in on.observation_space
        assert o2[dim] == np.float32(info["battery_soc"])
        np.testing.assert_allclose(o2[dim + 1], info["solar_power_w"] / ref, rtol=2 * F32_EPS,
                                   atol=F32_EPS)
        o1, *_ = off.step(act)
        o2, _, _, _, info = on.step(act)
    assert info["solar_power_w"] > 0 or info["sun_fraction"] == 0.0


def test_power_fields_in_the_vector_env_and_the_sb3_adapter():
    """Lane k of the native vector env and of the SB3 adapter observe what a single env seeded
    s + k observes, power fields included, up to the 3-s episode's end (the SB3 adapter's
    last observation: the reset lane's)."""
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    ov = {"task": {"max_episode_s": 3.0, "power": OBSERVE}}
    vec = DetumbleVectorEnv(num_envs=3, overrides=ov)
    sb3 = CubeSatSB3VecEnv("CubeSat/Detumble-v0", num_envs=3, seed=40, overrides=ov)
    assert vec.single_observation_space == DetumbleEnv(overrides=ov).observation_space
    assert sb3.observation_space == vec.single_observation_space
    ov_obs, _ = vec.reset(seed=40)
    sb_obs = sb3.reset()
    act = np.tile([0.5, -0.5, 0.2], (3, 1)).astype(np.float32)
    singles = [DetumbleEnv(overrides=ov) for _ in range(3)]
    s_obs = [e.reset(seed=40 + k)[0] for k, e in enumerate(singles)]
    for step in range(3):
        for k in range(3):
            np.testing.assert_array_equal(ov_obs[k], s_obs[k], err_msg=f"step {step} lane {k}")
            np.testing.assert_array_equal(sb_obs[k], s_obs[k], err_msg=f"step {step} lane {k}")
        assert s_obs[0][-2] > 0.0  # the state of charge is written
        ov_obs, *_ = vec.step(act)
        sb_obs, *_ = sb3.step(act)
        s_obs = [e.step(act[k])[0] for k, e in enumerate(singles)]


# ------------------------------------------------------------------------------ reward term
def test_depletion_term_weight_zero_removes_it_and_weight_w_costs_w_per_depleted_step():
    """A 500-W base load empties a 0.1-Wh battery at once: every step is depleted. Weight 0:
    rewards equal the power-off env's bit for bit; weight w: each reward is the weight-0 reward
    minus w exactly, and info's reward_terms carry the term."""
    small = {"spacecraft": {"power": {"base_load_w": 500.0, "battery": {
        "capacity_wh": 0.1, "soc_min": 0.2, "initial_soc": 0.3}}}}
    base = DetumbleEnv(overrides={"task": dict(SHORT)})
    zero = DetumbleEnv(overrides={**small, **_task(power=POWER, reward={"depletion": 0.0})})
    w = 2.5
    weighted = DetumbleEnv(overrides={**small, **_task(power=POWER, reward={"depletion": w})})
    for e in (base, zero, weighted):
        e.reset(seed=9)
    act = np.array([0.4, -0.2, 0.9])
    for (_, r0, *_), (_, r1, _, _, i1), (_, r2, _, _, i2) in zip(
            _run(base, 5, act), _run(zero, 5, act), _run(weighted, 5, act)):
        assert i1["power_depleted"] and i2["power_depleted"]
        assert r1 == r0 and i1["reward_terms"]["depletion"] == 0.0
        assert r2 == r0 - w and i2["reward_terms"]["depletion"] == -w
    assert weighted.core.episode_return[0] == pytest.approx(base.core.episode_return[0] - 5 * w,
                                                            abs=1e-12)


# ------------------------------------------------------------------------------ baselines
def _baseline_cases():
    """(task, baseline name) of every declared baseline."""
    return [(name, b) for name, t in TASKS.items() for b in t.baselines
            if not b.endswith("_tuned")]


@pytest.mark.parametrize("task, baseline", _baseline_cases())
def test_baselines_read_fields_by_name_not_column(task, baseline, monkeypatch):
    """Each baseline on an observation whose fields sit at other columns (one padding column
    in front, the layout saying so) acts exactly as on the real layout: it reads the declared
    layout, never fixed columns (before: it read the padding and every field one column off)."""
    t = TASKS[task]
    env = t.front_end()(overrides=_task(task))
    spec = env.task_spec
    obs, _ = env.reset(seed=5)
    obs = np.stack([obs, env.step(np.full(env.action_space.shape, 0.2, np.float32))[0]])
    agent = t.baseline_class(baseline)(spec)
    expect, _ = agent.predict(obs)
    shifted = {k: slice(s.start + 1, s.stop + 1) for k, s in spec.obs_layout.items()}
    monkeypatch.setattr(TaskConfig, "obs_layout", property(lambda self: shifted))
    moved = t.baseline_class(baseline)(spec)
    pad = np.concatenate([np.full((2, 1), 0.37, np.float32), obs], axis=1)
    got, _ = moved.predict(pad)
    np.testing.assert_array_equal(got, expect)


@pytest.mark.parametrize("task, baseline", _baseline_cases())
def test_baselines_act_identically_with_the_power_fields_on(task, baseline):
    """A seeded episode start with power.observe on: every baseline's actions equal those with
    the power fields off, step for step (the observation has two more columns)."""
    t = TASKS[task]
    cls = t.front_end()
    runs = []
    for power in (POWER, OBSERVE):
        env = cls(overrides=_task(task, power=power))
        agent = t.baseline_class(baseline)(env.task_spec)
        obs, _ = env.reset(seed=12)
        acts = []
        for _ in range(8):
            a, _ = agent.predict(obs[None], episode_start=np.array([not acts]))
            acts.append(a[0])
            obs, *_ = env.step(a[0])
        runs.append(np.array(acts))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_pointing_layout_follows_the_error_features_switch():
    """The declared layout follows obs_error_features (on in Pointing by default): off, the
    layout ends at the wheels and the power fields follow them."""
    env = PointingEnv(overrides=_task(obs_error_features=False, power=OBSERVE))
    lay = env.task_spec.obs_layout
    assert "q_br_v_amplified" not in lay
    assert lay["battery_soc"].start == lay["wheel_rate"].stop
    assert env.observation_space.shape == (lay["solar_power"].stop,)
