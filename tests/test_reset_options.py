"""reset(options=...) under hostile use: every option validated with a ValueError naming it,
near-unit quaternions normalised, and a refused reset leaving the env exactly as it was (it
continues bit-identically to a twin that never saw the refused reset), on the single env, the
native vector env and the SB3 adapter."""

import numpy as np
import pytest

from cubesat_env.constants import MU_EARTH_M3_S2, WGS84_A_M
from cubesat_env.envs import DetumbleEnv, DetumbleVectorEnv, PointingEnv, PointingVectorEnv
from cubesat_env.envs.options import UNIT_QUAT_TOL
from cubesat_env.envs.spec import SIM_JD_UTC_MAX
from cubesat_env.tasks import ENV_ID
from cubesat_env.timescale import julian_date

SHORT = {"task": {"max_episode_s": 30.0}}
R_LEO = WGS84_A_M + 500e3
V_LEO = float(np.sqrt(MU_EARTH_M3_S2 / R_LEO))
JD_2040 = float(julian_date(2040, 1, 1, 0, 0, 0))

# (task, options, words the message must contain); before this change: a zero q_bi or q_ri gave
# NaN observations / FloatingPointError on every later step, q_ri = [5, 0, 0, 0] was used
# unnormalised (84 deg of error for an identity target), r_i = 0 raised ZeroDivisionError, an
# epoch of 2040 was accepted by Detumble and refused by Pointing only after the lane had changed
BAD = [
    ("detumble", {"q_bi": [0.0, 0.0, 0.0, 0.0]}, "q_bi"),
    ("pointing", {"q_bi": [0.0, 0.0, 0.0, 0.0]}, "q_bi"),
    ("pointing", {"target": "inertial", "q_ri": [0.0, 0.0, 0.0, 0.0]}, "q_ri"),
    ("pointing", {"target": "inertial", "q_ri": [5.0, 0.0, 0.0, 0.0]}, "q_ri"),
    ("pointing", {"target": "nadir", "q_ri": [1.0, 0.0, 0.0, 0.0]}, "q_ri"),
    ("pointing", {"q_ri": [1.0, 0.0, 0.0, 0.0]}, "q_ri"),  # the task may draw nadir or sun
    ("detumble", {"q_bi": [1.0, 0.0, np.inf, 0.0]}, "q_bi"),
    ("detumble", {"q_bi": [1.0, 0.0, 0.0]}, "q_bi"),
    ("detumble", {"q_bi": "identity"}, "q_bi"),
    ("detumble", {"omega_bi_b": [np.nan, 0.0, 0.0]}, "omega_bi_b"),
    ("detumble", {"omega_bi_b": [1e3, 0.0, 0.0]}, "omega_bi_b"),
    ("detumble", {"r_i": [0.0, 0.0, 0.0]}, "r_i"),
    ("detumble", {"r_i": [6.0e6, 0.0, 0.0], "v_i": [0.0, 7.8e3, 0.0]}, "r_i"),
    ("detumble", {"r_i": [1e9, 0.0, 0.0]}, "r_i"),
    ("detumble", {"r_i": [R_LEO, 0.0, 0.0], "v_i": [2 * V_LEO, 0.0, 0.0]}, "escape"),
    ("detumble", {"r_i": [R_LEO, 0.0, 0.0], "v_i": [1e3, 0.0, 0.0]}, "perigee"),
    ("detumble", {"r_i": [WGS84_A_M + 150e3, 0.0, 0.0]}, "drawn v_i"),
    ("detumble", {"v_i": [0.0, 0.0, 0.0]}, "drawn r_i"),
    ("detumble", {"v_i": [1.0, "a", 0.0]}, "v_i must be"),
    ("detumble", {"epoch_jd_utc": JD_2040}, "epoch_jd_utc"),
    ("pointing", {"epoch_jd_utc": JD_2040}, "epoch_jd_utc"),
    ("detumble", {"epoch_jd_utc": SIM_JD_UTC_MAX - 1e-6}, "epoch_jd_utc"),
    ("detumble", {"epoch_jd_utc": "2025-01-01"}, "epoch_jd_utc"),
    ("pointing", {"wheel_rate_rad_s": [651.0, 0.0, 0.0]}, "wheel_rate_rad_s[0]"),
    ("pointing", {"wheel_rate_rad_s": [0.0, 0.0]}, "wheel_rate_rad_s"),
    ("pointing", {"target": "moon"}, "target"),
    ("pointing", {"target": ["inertial"]}, "target"),
    ("detumble", {"target": "inertial"}, "unknown key"),
    ("detumble", {"q_ib": [1.0, 0.0, 0.0, 0.0]}, "unknown key"),
]
SINGLE = {"detumble": DetumbleEnv, "pointing": PointingEnv}
VECTOR = {"detumble": DetumbleVectorEnv, "pointing": PointingVectorEnv}


def _run(env, actions):
    """Observations, rewards and true states of the steps, as one array."""
    rows = []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        rows.append(np.concatenate([np.ravel(obs), np.ravel(r), np.ravel(term), np.ravel(trunc),
                                    np.ravel(env.core.state.q_bi), np.ravel(env.core.state.r_i),
                                    np.ravel(env.core.state.omega_bi_b)]))
    return np.array(rows)


@pytest.mark.parametrize("task, options, words", BAD)
def test_a_refused_reset_changes_nothing_in_the_single_env(task, options, words):
    a, b = (SINGLE[task](overrides=SHORT) for _ in range(2))
    acts = np.random.default_rng(0).uniform(-1, 1, (6, a.action_space.shape[0]))
    for env in (a, b):
        env.reset(seed=3)
        _run(env, acts[:2])
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
        a.reset(seed=99, options=options)
    assert np.array_equal(_run(a, acts[2:]), _run(b, acts[2:]))
    # neither the lane's generator nor gym's was touched: the next unseeded resets agree
    obs_a, _ = a.reset()
    obs_b, _ = b.reset()
    assert np.array_equal(obs_a, obs_b) and np.array_equal(_run(a, acts), _run(b, acts))
    assert a.np_random.bit_generator.state == b.np_random.bit_generator.state


@pytest.mark.parametrize("task, options, words", [BAD[1], BAD[3], BAD[11], BAD[16], BAD[19]])
def test_a_refused_reset_changes_nothing_in_the_vector_env(task, options, words):
    a, b = (VECTOR[task](num_envs=3, overrides=SHORT) for _ in range(2))
    acts = np.random.default_rng(1).uniform(-1, 1, (70, 3, a.single_action_space.shape[0]))
    for env in (a, b):
        env.reset(seed=5)
        _run(env, acts[:2])
    with pytest.raises(ValueError, match=words):
        a.reset(seed=7, options=options)
    # 70 steps of 0.5-1 s run past the 30 s episodes: the autoresets continue identically
    assert np.array_equal(_run(a, acts[2:]), _run(b, acts[2:]))


def test_a_refused_reset_changes_nothing_in_the_sb3_adapter():
    pytest.importorskip("stable_baselines3")
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    a, b = (CubeSatSB3VecEnv(ENV_ID["pointing"], num_envs=3, seed=2, overrides=SHORT)
            for _ in range(2))
    acts = np.random.default_rng(2).uniform(-1, 1, (70, 3, 3))

    def run(env, actions):
        out = []
        for act in actions:
            env.step_async(act)
            obs, rew, done, _ = env.step_wait()
            out.append(np.concatenate([obs.ravel(), rew, done, env.core.state.q_bi.ravel()]))
        return np.array(out)

    for env in (a, b):
        env.reset()
        run(env, acts[:2])
    # lane 2's option is refused: lanes 0 and 1 (valid options) are not reset either
    a.set_options([{"q_bi": [1.0, 0, 0, 0]}, {}, {"q_bi": [0.0, 0, 0, 0]}])
    with pytest.raises(ValueError, match="q_bi"):
        a.reset()
    assert np.array_equal(run(a, acts[2:]), run(b, acts[2:]))
    # valid options apply to the next reset only (SB3's set_options semantics)
    a.set_options({"q_bi": [0.0, 1.0, 0.0, 0.0], "omega_bi_b": [0.0, 0.0, 0.0]})
    a.reset()
    assert np.array_equal(a.core.state.q_bi, np.tile([0.0, 1.0, 0.0, 0.0], (3, 1)))
    a.reset()
    assert not np.allclose(a.core.state.q_bi, [0.0, 1.0, 0.0, 0.0])


def test_near_unit_quaternions_are_normalised_and_others_refused():
    env = PointingEnv(observation_source="truth", overrides=SHORT)
    d = 0.9 * UNIT_QUAT_TOL
    q = np.array([0.5, 0.5, 0.5, 0.5])
    _, info = env.reset(seed=0, options={"q_bi": q * (1 + d), "target": "inertial",
                                         "q_ri": q * (1 - d)})
    assert abs(np.linalg.norm(info["q_bi"]) - 1) < 4 * np.finfo(float).eps
    assert abs(np.linalg.norm(info["q_ri"]) - 1) < 4 * np.finfo(float).eps
    # both normalised to the same attitude: zero error (the error angle of quaternions equal
    # to rounding is ~sqrt(eps) at most: 2 acos(1 - eps) ~ 2 sqrt(2 eps) rad)
    assert info["att_err_deg"] < np.degrees(4 * np.sqrt(np.finfo(float).eps))
    for bad in (q * (1 + 1.1 * UNIT_QUAT_TOL), [5.0, 0, 0, 0]):
        with pytest.raises(ValueError, match="q_ri .* has norm"):
            env.reset(options={"target": "inertial", "q_ri": bad})


def test_valid_orbit_epoch_and_wheel_options_are_used():
    env = PointingEnv(observation_source="truth", overrides=SHORT)
    r, v = [0.0, R_LEO, 0.0], [-V_LEO, 0.0, 0.0]
    jd = float(julian_date(2029, 12, 31, 0, 0, 0))
    _, info = env.reset(seed=0, options={"r_i": r, "v_i": v, "epoch_jd_utc": jd,
                                         "wheel_rate_rad_s": [650.0, -650.0, 0.0]})
    assert np.array_equal(info["r_i"], r) and env.core.state.epoch_jd_utc[0] == jd
    assert np.array_equal(info["wheel_rate_rad_s"], [650.0, -650.0, 0.0])
    env.step(np.zeros(3))
    assert np.all(np.isfinite(env.core.state.r_i))
