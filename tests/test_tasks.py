"""The task registry (cubesat_env.tasks): every consumer derives its ids, baselines and layouts
from it, each declared observation layout matches what the kernels write, and the reward
weights of the task files act term by term."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cubesat_env
from cubesat_env import tasks
from cubesat_env.config import ConfigError
from cubesat_env.envs.spec import resolve
from cubesat_env.tasks import ENV_IDS, TASKS

F32_EPS = float(np.finfo(np.float32).eps)


def test_registry_is_the_one_list():
    """Gymnasium's registrations, the SB3 adapter, the agents' and train.py's env lists and
    the hyperparameter entries all name the registry's ids."""
    from agents import benchmark, evaluate, rl, rollout
    from agents import train as train_mod
    from cubesat_env.envs import rllib as env_rllib
    from cubesat_env.envs import sb3

    ours = sorted(i for i in gym.registry if i.startswith("CubeSat/"))
    assert ours == sorted(ENV_IDS)
    for t in TASKS.values():
        spec = gym.spec(t.env_id)
        assert (spec.entry_point, spec.vector_entry_point) == (t.env_class, t.vector_env_class)
        assert spec.max_episode_steps == t.max_episode_steps
        assert cubesat_env.MAX_EPISODE_STEPS[t.env_id] == t.max_episode_steps
    assert sb3.TASKS == {t.env_id: t.name for t in TASKS.values()}
    assert tuple(rl.ENV_IDS) == ENV_IDS == tuple(env_rllib.ENV_IDS)
    assert set(benchmark.ENVS) == set(ENV_IDS)
    assert benchmark.DEFAULT_AGENT == {t.name: next(iter(t.baselines)) for t in TASKS.values()}
    assert set(rollout.TASK_BASELINE) == set(TASKS)
    for parser in (train_mod.build_parser(),):
        env_action = next(a for a in parser._actions if "--env" in a.option_strings)
        assert sorted(env_action.choices) == sorted(ENV_IDS)
        # a task's name is accepted for its id
        for t in TASKS.values():
            assert parser.parse_args(["--env", t.name]).env == t.env_id
    del evaluate  # imported: its parser is built from the same registry at import


@pytest.mark.parametrize("name", list(TASKS))
def test_task_makes_steps_and_its_baselines_resolve(name):
    """Every registered id is made (single and vector), stepped, and each declared baseline
    class is importable and acts on its observation."""
    t = TASKS[name]
    env = gym.make(t.env_id, max_episode_steps=3)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, r, term, trunc, info = env.step(env.action_space.sample() * 0)
    assert np.isfinite(r) and set(info["reward_terms"]) == {x.name for x in t.reward}
    assert set(t.info) <= set(info), sorted(set(t.info) - set(info))
    spec = env.unwrapped.task_spec
    for b in t.baselines:
        agent = t.baseline_class(b)(spec)
        a, _ = agent.predict(obs[None])
        assert a.shape == (1,) + env.action_space.shape
    env.close()
    venv = gym.make_vec(t.env_id, num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    venv.step(np.zeros(venv.action_space.shape))
    venv.close()
    assert t.front_end(vector=True) is type(venv.unwrapped)


def test_unknown_names_are_errors_naming_the_known():
    with pytest.raises(ValueError, match=r"unknown task 'detumbel'.*detumble"):
        tasks.get("detumbel")
    with pytest.raises(ValueError, match=r"unknown env id 'CubeSat/X-v0'"):
        tasks.by_env_id("CubeSat/X-v0")
    with pytest.raises(ValueError, match=r"unknown baseline 'pid'"):
        TASKS["detumble"].baseline_class("pid")


# ------------------------------------------------------------------------- observation layout
def _hamilton(p, q):
    """p (x) q, scalar-first (written out here, independent of cubesat_env.rotations)."""
    p0, pv, q0, qv = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[p0 * q0 - pv @ qv], p0 * qv + q0 * pv + np.cross(pv, qv)])


def _dcm(q):
    """dcm_bi of q_bi (v_b = dcm v_i), scalar-first."""
    q0, q1, q2, q3 = q
    return np.array([
        [q0**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 + q0 * q3), 2 * (q1 * q3 - q0 * q2)],
        [2 * (q1 * q2 - q0 * q3), q0**2 - q1**2 + q2**2 - q3**2, 2 * (q2 * q3 + q0 * q1)],
        [2 * (q1 * q3 + q0 * q2), 2 * (q2 * q3 - q0 * q1), q0**2 - q1**2 - q2**2 + q3**2]])


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("name", list(TASKS))
def test_declared_obs_layout_matches_the_kernel(name):
    """The declared fields tile observation_space exactly, and on a constructed state (truth
    source, set attitude, rate and wheel speeds) each field holds its declared quantity over
    its declared scale, computed here from the state in info."""
    t = TASKS[name]
    env = t.front_end()(observation_source="truth")
    sc = env.task_spec.spacecraft
    n_w = sc.wheels.axes_b.shape[0] if sc.wheels is not None and \
        "reaction_wheels" in t.actuators else 0
    n_c = sc.magnetorquers.n_coils if "magnetorquers" in t.actuators else 0
    lay = t.obs_layout(n_w, n_c)
    assert t.obs_dim(n_w, n_c) == env.observation_space.shape[0]
    covered = np.concatenate([np.arange(s.start, s.stop) for s in lay.values()])
    assert np.array_equal(covered, np.arange(env.observation_space.shape[0]))

    q_bi = _unit([0.3, -0.5, 0.6, 0.2])
    w = np.radians([0.4, -0.3, 0.2])
    opts = {"q_bi": q_bi, "omega_bi_b": w}
    if n_w:
        opts["wheel_rate_rad_s"] = np.linspace(-0.5, 0.6, n_w) * sc.wheels.max_speed_rad_s
    ground = t.extra.get("target") == "ground"  # the site's line of sight, not a fixed q_ri
    if t.targets and not ground:
        opts.update(target="inertial", q_ri=_unit([0.9, 0.1, -0.2, 0.3]))
    obs, info = env.reset(seed=3, options=opts)
    p = env.task_spec.params
    scale = np.radians(p["rate_scale_deg_s"])
    # float32 observation of O(1) values: a few float32 ulps
    tol = dict(rtol=4 * F32_EPS, atol=4 * F32_EPS)
    expect = {}
    if "mag_b" in lay:
        expect["mag_b"] = info["mag_b_t"] / 5e-5
        expect["mag_rate_b"] = np.zeros(3)  # no previous reading at reset
    if name == "detumble":
        expect["omega_bi_b"] = w / scale
    if ground:  # the reference from the geometry at the lane's state
        from cubesat_env.control.targets import ground_target

        st = env.core.state
        lat, lon = np.radians(info["site_lat_lon_deg_alt_m"][:2])
        g = ground_target(lat, lon, info["site_lat_lon_deg_alt_m"][2],
                          st.epoch_jd_utc[0] + st.t_s[0] / 86400.0, st.r_i[0], st.v_i[0])
        opts["q_ri"] = g["q_ri"]
        w_ref_b = _dcm(q_bi) @ g["omega_ri_i"]
        el = float(g["elevation_rad"])
        expect["alpha_ri_b"] = _dcm(q_bi) @ g["alpha_ri_i"] / (scale / 100.0)
        expect["visible"] = [1.0 if el >= np.radians(p["min_elevation_deg"]) else 0.0]
        expect["sin_elevation"] = [np.sin(el)]
        expect["t_closest"] = [float(g["t_closest_s"]) / 600.0]
    if t.targets:
        q_ri = opts["q_ri"]
        q_br = _hamilton(q_ri * [1, -1, -1, -1], q_bi)
        expect["q_br"] = q_br if q_br[0] >= 0 else -q_br
        expect["omega_br_b"] = w / scale  # an inertial target does not turn
        expect["omega_ri_b"] = np.zeros(3)
        if ground:
            expect["omega_br_b"] = (w - w_ref_b) / scale
            expect["omega_ri_b"] = w_ref_b / scale
        expect["wheel_rate"] = opts["wheel_rate_rad_s"] / sc.wheels.max_speed_rad_s
    if "q_br_v_amplified" in lay:  # the error features (envs/error_terms.py)
        expect["q_br_v_amplified"] = np.clip(p["obs_attitude_error_gain"] * expect["q_br"][1:],
                                             -1, 1)
        expect["omega_br_b_amplified"] = np.clip(
            p["obs_rate_error_gain_s_deg"] * np.degrees(w), -1, 1)
    if "sun_hat_b" in lay:
        expect["sun_hat_b"] = info["sun_hat_b"]
        expect["sun_fraction"] = [info["sun_fraction"]]
    assert set(expect) == set(lay), sorted(set(lay) ^ set(expect))
    for key, value in expect.items():
        np.testing.assert_allclose(obs[lay[key]], value, err_msg=key, **tol)
    if "sun_hat_b" in lay:  # and the Sun direction from the geometry, independently
        s_b = _dcm(q_bi) @ (env.core.state.sun_i[0] - info["r_i"])
        np.testing.assert_allclose(obs[lay["sun_hat_b"]], _unit(s_b), err_msg="sun", **tol)


# ------------------------------------------------------------------------- reward weights
def _run(name: str, reward: dict | None, steps: int, **task):
    """(rewards, terms per step) of a seeded run with the given reward weights."""
    t = TASKS[name]
    over = {"task": {**task, **({"reward": reward} if reward is not None else {})}}
    env = t.front_end()(overrides=over, observation_source="truth")
    env.reset(seed=11)
    rng = np.random.default_rng(5)
    rewards, terms, obs = [], [], []
    for _ in range(steps):
        o, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        rewards.append(r)
        terms.append([info["reward_terms"][r.name] for r in t.reward])
        obs.append(o)
        if term or trunc:
            break
    return np.array(rewards), np.array(terms), np.array(obs)


# detumble: a slow start inside the success region, so the +1 terminal fires in a few steps
DET_SHORT = {"initial_rate_min_deg_s": 0.0, "initial_rate_max_deg_s": 0.2,
             "success_dwell_s": 3.0}


@pytest.mark.parametrize("name, task", [("detumble", DET_SHORT), ("pointing", {})])
def test_reward_weight_zero_removes_the_term_exactly(name, task):
    r1, t1, o1 = _run(name, None, 8, **task)
    assert np.all(t1[:, 0] != 0) and np.all(t1[:, 1] != 0)
    if name == "detumble":
        assert t1[-1, 2] == 1.0  # success reached
    names = [r.name for r in TASKS[name].reward]  # every declared term (pointing: log_error)
    for i, term in enumerate(names):
        r0, t0, o0 = _run(name, {term: 0.0}, 8, **task)
        np.testing.assert_array_equal(o0, o1)  # the weights do not touch the physics
        assert np.all(t0[:, i] == 0.0)
        keep = [j for j in range(len(names)) if j != i]
        np.testing.assert_array_equal(t0[:, keep], t1[:, keep])
        # the reward is the sum of the other terms, bit for bit (in the order the step adds
        # them: the kernel's state + effort + terminal, then the log-error term after it)
        total = t1[:, keep[0]].copy()
        for j in keep[1:]:
            total = total + t1[:, j]
        np.testing.assert_array_equal(r0, total)
    # a power-of-two weight scales its term exactly
    r2, t2, _ = _run(name, {"state": 2.0, "terminal": 4.0}, 8, **task)
    np.testing.assert_array_equal(t2[:, 0], 2.0 * t1[:, 0])
    np.testing.assert_array_equal(t2[:, 2], 4.0 * t1[:, 2])


def test_reward_weight_config_errors_name_the_key():
    with pytest.raises(ConfigError, match=r"task\.reward\.stat: unknown reward term.*"
                                          r"\['state', 'effort', 'terminal', 'depletion'\]"):
        resolve("detumble", overrides={"task": {"reward": {"stat": 1.0}}})
    with pytest.raises(ConfigError, match=r"task\.reward\.effort: = -1 is outside"):
        resolve("pointing", overrides={"task": {"reward": {"effort": -1.0}}})
    with pytest.raises(ConfigError, match=r"task\.reward\.terminal: expected a number"):
        resolve("mission", overrides={"task": {"reward": {"terminal": "big"}}})
    with pytest.raises(ConfigError, match=r"task\.effort_weight: given twice"):
        resolve("detumble", overrides={"task": {"effort_weight": 0.1,
                                                "reward": {"effort": 0.2}}})
    with pytest.raises(ConfigError, match=r"task\.reward: expected a mapping"):
        resolve("detumble", overrides={"task": {"reward": 1.0}})


def test_effort_weight_is_the_alias_of_reward_effort():
    assert resolve("detumble").reward_weights == {"state": 1.0, "effort": 0.01,
                                                  "terminal": 1.0, "depletion": 0.0}
    a = resolve("pointing", overrides={"task": {"effort_weight": 0.5}})
    b = resolve("pointing", overrides={"task": {"reward": {"effort": 0.5}}})
    assert a.reward_weights == b.reward_weights == {"state": 1.0, "effort": 0.5,
                                                    "terminal": 1.0, "log_error": 0.02,
                                                    "depletion": 0.0, "action_change": 0.0}
    c = resolve("pointing", overrides={"task": {"reward_log_error_weight": 0.5}})
    assert c.reward_weights["log_error"] == 0.5  # the log-error weight's old key, likewise
    assert resolve("mission").reward_weights["log_error"] == 0.0
