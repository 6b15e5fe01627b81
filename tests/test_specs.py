"""Registered specs: the horizon (max_episode_steps) in both front ends, TimeAwareObservation,
and the native vector env's info (the single env's keys, batched with masks)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import cubesat_env
from cubesat_env.envs import resolve
from cubesat_env.envs.base import task_horizon_steps
from cubesat_env.tasks import ENV_ID, ENV_IDS, TASK_OF

IDS = list(ENV_IDS)  # every registered task (cubesat_env.tasks)
TASKS = TASK_OF


def vec(env_id, n=2, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


@pytest.mark.parametrize("env_id", IDS)
def test_registered_horizon_is_the_default_tasks(env_id):
    spec = resolve(TASKS[env_id])
    expected = round(spec.max_episode_s / spec.control_period_s)  # both exact in the files
    assert gym.spec(env_id).max_episode_steps == expected == task_horizon_steps(spec)
    assert cubesat_env.MAX_EPISODE_STEPS[env_id] == expected


def test_time_aware_observation_sees_the_horizon():
    env = gym.wrappers.TimeAwareObservation(gym.make(ENV_ID["pointing"]))
    assert env.unwrapped.spec.id == ENV_ID["pointing"] and env.spec.max_episode_steps == 1200
    obs, _ = env.reset(seed=0)
    assert obs[-1] == 0.0 and obs.shape == (env.unwrapped.core.obs_dim + 1,)
    for k in range(1, 4):
        obs, *_ = env.step(np.zeros(3, dtype=np.float32))
        assert obs[-1] == k


def run_until_done(env, action, limit):
    for k in range(1, limit + 1):
        _, _, te, tr, info = env.step(action)
        if te or tr:
            return k, te, tr, info
    return None


@pytest.mark.parametrize("steps", [5, 1500])
def test_gym_make_max_episode_steps_truncates_there_shorter_or_longer(steps):
    """gym.make's TimeLimit is the one limit (the env's own 600 s would end at 1200 steps)."""
    env = gym.make(ENV_ID["pointing"], max_episode_steps=steps, observation_source="truth")
    assert env.spec.max_episode_steps == steps
    env.reset(seed=3)
    k, te, tr, info = run_until_done(env, np.zeros(3, dtype=np.float32), 2000)
    assert (k, te, tr) == (steps, False, True)
    assert info["t_s"] == pytest.approx(0.5 * steps)


def test_gym_make_default_horizon_ends_where_the_task_says():
    env = gym.make(ENV_ID["pointing"], observation_source="truth")
    env.reset(seed=3)
    k, te, tr, info = run_until_done(env, np.zeros(3, dtype=np.float32), 2000)
    assert (k, te, tr) == (1200, False, True) and info["t_s"] == pytest.approx(600.0)


def test_a_kwargs_horizon_under_gym_make_is_kept_and_named_in_a_warning():
    kw = {"overrides": {"task": {"max_episode_s": 7.0}}, "observation_source": "truth"}
    with pytest.warns(UserWarning, match="max_episode_steps=14"):
        env = gym.make(ENV_ID["pointing"], **kw)
    assert env.unwrapped.max_episode_steps == 14
    env.reset(seed=0)
    assert run_until_done(env, np.zeros(3, dtype=np.float32), 50)[:3] == (14, False, True)
    # with the matching max_episode_steps both limits agree, and the spec says so
    env = gym.make(ENV_ID["pointing"], max_episode_steps=14, **kw)
    assert env.spec.max_episode_steps == env.unwrapped.max_episode_steps == 14


def test_make_vec_max_episode_steps_truncates_every_lane_and_autoresets():
    env = vec(ENV_ID["pointing"], 3, max_episode_steps=5, observation_source="truth")
    assert env.spec.max_episode_steps == 5 and env.unwrapped.max_episode_steps == 5
    env.reset(seed=0)
    a = np.zeros((3, 3))
    for k in range(1, 6):
        _, r, te, tr, info = env.step(a)
        assert not te.any() and tr.all() == (k == 5) and not (tr.any() and k < 5)
    np.testing.assert_allclose(info["t_s"], 2.5)
    _, r, te, tr, info = env.step(a)  # next-step autoreset
    assert (r == 0).all() and not (te | tr).any() and (info["t_s"] == 0).all()
    for _ in range(5):
        _, _, te, tr, _ = env.step(a)
    assert tr.all()


def test_make_vec_default_and_kwargs_horizons():
    env = vec(ENV_ID["detumble"])
    assert env.unwrapped.max_episode_steps == env.spec.max_episode_steps == 17000
    # the kwargs' horizon beats the registered value make_vec injects; an explicit count wins
    kw = {"overrides": {"task": {"max_episode_s": 4.0}}, "observation_source": "truth"}
    env = vec(ENV_ID["detumble"], **kw)
    assert env.unwrapped.max_episode_steps == env.spec.max_episode_steps == 4
    env.reset(seed=1)
    for _ in range(4):
        _, _, te, tr, _ = env.step(np.zeros((2, 3)))
    assert tr.all() and not te.any()
    env = vec(ENV_ID["detumble"], max_episode_steps=2, **kw)
    assert env.unwrapped.max_episode_steps == env.spec.max_episode_steps == 2


def test_bad_max_episode_steps_are_refused():
    for bad in (0, -3, 2.5, True):
        with pytest.raises((ValueError, TypeError), match="max_episode_steps"):
            cubesat_env.envs.PointingVectorEnv(2, max_episode_steps=bad)


def flat(info, prefix=""):
    """{key: value} of a (possibly nested) info dict, nested keys joined with '/'."""
    out = {}
    for k, v in info.items():
        if isinstance(v, dict):
            out.update(flat(v, prefix + k + "/"))
        else:
            out[prefix + k] = v
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_vector_info_has_the_single_keys_batched_and_lane_k_equals_seed_s_plus_k(env_id):
    n, seed, steps = 3, 11, 4
    v = vec(env_id, n)
    v_obs, v_info = v.reset(seed=seed)
    rng = np.random.default_rng(0)
    # small actions: no lane ends its episode (full torque spins a 3U past 10 deg/s in 3 s)
    shape = (steps, n, v.single_action_space.shape[0])
    actions = rng.uniform(-0.05, 0.05, shape).astype(np.float32)
    for a in actions:
        *_, v_info = v.step(a)
    singles = []
    for k in range(n):
        e = gym.make(env_id)
        _, info = e.reset(seed=seed + k)
        for a in actions:
            *_, info = e.step(a[k])
        singles.append(info)
    keys = {k for k in flat(v_info) if not k.split("/")[-1].startswith("_")}
    assert keys == set(flat(singles[0]))
    for key, value in flat(v_info).items():
        name = key.split("/")[-1]
        if name.startswith("_"):  # the mask: one True per lane
            assert value.dtype == np.bool_ and value.shape == (n,) and value.all()
            continue
        mask = flat(v_info)["/".join(key.split("/")[:-1] + ["_" + name])]
        assert mask.shape == (n,)
        assert len(value) == n
        for k in range(n):
            expected = flat(singles[k])[key]
            got = value[k]
            if isinstance(expected, np.ndarray):
                np.testing.assert_array_equal(got, expected, err_msg=key)
            else:
                assert got == expected, (key, k, got, expected)
                assert type(np.asarray(got).item()) is type(expected), key


def test_vector_info_matches_what_sync_vector_env_builds():
    """The batching convention is gymnasium's own: SyncVectorEnv over single envs gives the
    same keys, masks, dtypes and shapes."""
    n = 2
    ours = vec(ENV_ID["detumble"], n)
    sync = gym.make_vec(ENV_ID["detumble"], num_envs=n, vectorization_mode="sync")
    _, a = ours.reset(seed=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, b = sync.reset(seed=5)
    fa, fb = flat(a), flat(b)
    assert set(fa) == set(fb)
    for key in fa:
        assert np.asarray(fa[key]).shape == np.asarray(fb[key]).shape, key
        assert np.asarray(fa[key]).dtype == np.asarray(fb[key]).dtype, key
        if np.asarray(fb[key]).dtype != object:
            np.testing.assert_array_equal(fa[key], fb[key], err_msg=key)
