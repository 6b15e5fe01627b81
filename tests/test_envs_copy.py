"""Envs under hostile use: copies (deepcopy, pickle, cloudpickle) of every front end continue
bit-identically to an uncopied twin and are independent of the original; a lane whose physics
goes non-finite ends its episode, auto-resets and leaves the other lanes untouched; snapshots
(get_state / set_state) continue bit-identically."""

import copy
import gc
import pickle

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import cubesat_env  # noqa: F401  (registers the ids)
from cubesat_env.envs import DetumbleEnv, DetumbleVectorEnv, PointingEnv, PointingVectorEnv
from cubesat_env.envs.core import OBS_BOUND
from cubesat_env.tasks import ENV_ID
from tests.test_envs import IDS, SINGLE, VECTOR  # the ids and their front ends, spelled once

SHORT = {"task": {"max_episode_s": 6.0}}  # 6 (detumble) or 12 (pointing, mission) steps


def _short(env_id: str) -> dict:
    """SHORT for env_id: the ground task's pass must also fall inside the 6-s episode."""
    if env_id == ENV_ID["ground_target"]:
        return {"task": {**SHORT["task"], "pass_time_min_s": 2.0, "pass_time_max_s": 5.0}}
    return SHORT


def _pickle(env):
    return pickle.loads(pickle.dumps(env))


def _pickle5_out_of_band(env):
    """Protocol 5 with out-of-band buffers handed back read-only (as Ray's object store
    does): the copy must not write into them."""
    buffers = []
    data = pickle.dumps(env, protocol=5, buffer_callback=buffers.append)
    ro = [memoryview(bytes(b.raw())).toreadonly() for b in buffers]
    return pickle.loads(data, buffers=ro)


COPIES = {"deepcopy": copy.deepcopy, "pickle": _pickle, "cloudpickle":
          lambda e: cloudpickle.loads(cloudpickle.dumps(e)), "pickle5_oob": _pickle5_out_of_band}


def same(a, b, path="") -> None:
    """Assert a and b are bit for bit equal (dicts, lists, arrays, numbers)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), f"{path}: keys differ"
        for k in a:
            same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), f"{path}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray) and a.dtype != object:
        b = np.asarray(b)
        assert a.dtype == b.dtype and a.shape == b.shape, f"{path}: {a.dtype}{a.shape} vs " \
                                                          f"{b.dtype}{b.shape}"
        assert a.tobytes() == b.tobytes(), f"{path}: values differ"
    elif isinstance(a, np.ndarray):
        same(a.tolist(), np.asarray(b).tolist(), path)
    elif isinstance(a, float):
        assert np.float64(a).tobytes() == np.float64(b).tobytes(), f"{path}: {a} vs {b}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


def _actions(env_or_space, steps, seed=0):
    space = getattr(env_or_space, "action_space", env_or_space)
    # small commands: no episode of these tests ends early by a rate above the failure limit
    return np.random.default_rng(seed).uniform(-0.3, 0.3, (steps, *space.shape)).astype(
        np.float32)


def _play_single(env, actions, seed=None):
    """Steps with actions; after an episode end, reset (continuing the generator). Returns
    every (obs, reward, terminated, truncated, info)."""
    out = []
    for a in actions:
        r = env.step(a)
        out.append(r)
        if r[2] or r[3]:
            out.append(env.reset(seed=seed))
    return out


def _no_shared_memory(a_core, b_core):
    """No writeable array of b_core shares memory with a_core's (the read-only field-model
    coefficients are module constants shared by every core)."""
    def leaves(x, acc):
        if isinstance(x, np.ndarray):
            acc.append(x)
        elif isinstance(x, (tuple, list)):
            for y in x:
                leaves(y, acc)
        return acc
    mine = leaves(list(vars(b_core).values()), [])
    theirs = leaves(list(vars(a_core).values()), [])
    for x in mine:
        assert not (x.flags.writeable and any(x.size and np.shares_memory(x, y)
                                              for y in theirs))


# ------------------------------------------------------------------------------ copies
@pytest.mark.parametrize("how", sorted(COPIES))
@pytest.mark.parametrize("when", ["before_reset", "after_reset", "mid_episode", "episode_over"])
@pytest.mark.parametrize("env_id", IDS)
def test_single_env_copies_continue_like_an_uncopied_twin(env_id, when, how):
    env, twin = (SINGLE[env_id](overrides=_short(env_id)) for _ in range(2))
    acts = _actions(env, 40)
    prefix = {"before_reset": -1, "after_reset": 0, "mid_episode": 3,
              "episode_over": env.core.spec.max_episode_s / env.core.spec.control_period_s}
    n_pre = int(prefix[when])
    for e in (env, twin):
        if n_pre >= 0:
            e.reset(seed=5)
            for a in acts[:n_pre]:
                e.step(a)
    c = COPIES[how](env)
    if n_pre < 0:
        for e in (env, twin, c):
            e.reset(seed=5)
    elif when == "episode_over":
        with pytest.raises(RuntimeError, match="reset"):  # the copy knows the episode ended
            c.step(acts[0])
        for e in (env, twin, c):
            e.reset()
    _no_shared_memory(env.core, c.core)
    rest = acts[max(n_pre, 0):]
    a_twin, a_env, a_copy = (_play_single(e, rest[:10]) for e in (twin, env, c))
    same(a_copy, a_twin)
    same(a_env, a_twin)  # stepping the copy did not move the original
    assert c.core._args[1] == env.core._args[1]  # same packed layout: no new compile
    del env
    gc.collect()
    same(_play_single(c, rest[10:]), _play_single(twin, rest[10:]))


def _play_vector(venv, actions):
    return [venv.step(a) for a in actions]


@pytest.mark.parametrize("how", sorted(COPIES))
@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_copies_continue_like_an_uncopied_twin(env_id, how):
    """A copy taken at every step of two episodes of 3 lanes (mid-episode, on the step an
    episode ends with its autoreset pending, on the autoreset step) steps like the twin, and
    the original after it too; the last copy outlives the original."""
    venv, twin = (VECTOR[env_id](num_envs=3, overrides=_short(env_id)) for _ in range(2))
    steps = int(venv.core.spec.max_episode_s / venv.core.spec.control_period_s)
    acts = _actions(venv, 2 * steps + 6)
    for e in (venv, twin):
        e.reset(seed=11)
    for t in range(2 * steps + 2):
        c = COPIES[how](venv)
        out_c = c.step(acts[t])
        out_v, out_t = venv.step(acts[t]), twin.step(acts[t])
        same(out_c, out_t)
        same(out_v, out_t)
    _no_shared_memory(venv.core, c.core)
    same(c.step(acts[t + 1]), twin.step(acts[t + 1]))
    del venv
    gc.collect()
    same(_play_vector(c, acts[t + 2:]), _play_vector(twin, acts[t + 2:]))


def test_sb3_adapter_copies_continue_like_an_uncopied_twin():
    pytest.importorskip("stable_baselines3")
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    for how, f in COPIES.items():
        env, twin = (CubeSatSB3VecEnv(ENV_ID["detumble"], num_envs=3, seed=2, overrides=SHORT)
                     for _ in range(2))
        acts = _actions(gym.spaces.Box(-1, 1, (3, 3)), 16)
        for e in (env, twin):
            e.reset()
            for a in acts[:5]:  # the 6th step ends every episode and resets inside step_wait
                e.step(a)
        c = f(env)
        _no_shared_memory(env.core, c.core)
        same([c.step(a) for a in acts[5:10]], [twin.step(a) for a in acts[5:10]])
        del env
        gc.collect()
        same([c.step(a) for a in acts[10:]], [twin.step(a) for a in acts[10:]]), how


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_gymnasium_wrappers_copy(how):
    """gym.make's wrapper stack (TimeLimit, OrderEnforcing, PassiveEnvChecker) and
    gym.make_vec's native vector env copy with the env inside."""
    env, twin = (gym.make(ENV_ID["pointing"], max_episode_steps=7) for _ in range(2))
    acts = _actions(env, 12)
    for e in (env, twin):
        e.reset(seed=3)
        for a in acts[:3]:
            e.step(a)
    c = COPIES[how](env)
    ref = _play_single(twin, acts[3:])  # truncated by TimeLimit after 7 steps, then reset
    same(_play_single(c, acts[3:]), ref)
    same(_play_single(env, acts[3:]), ref)
    venv = gym.make_vec(ENV_ID["detumble"], num_envs=2, vectorization_mode="vector_entry_point")
    vtwin = gym.make_vec(ENV_ID["detumble"], num_envs=2,
                         vectorization_mode="vector_entry_point")
    va = _actions(venv, 6)
    for e in (venv, vtwin):
        e.reset(seed=1)
        e.step(va[0])
    vc = COPIES[how](venv)
    same(_play_vector(vc, va[1:]), _play_vector(vtwin, va[1:]))


def test_a_copy_has_the_views_and_flags_of_the_original():
    venv = DetumbleVectorEnv(num_envs=2)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 3)))
    c = pickle.loads(pickle.dumps(venv))
    assert np.shares_memory(c.core.episode_return, c.core.stats)
    assert np.shares_memory(c.core.episode_steps, c.core.stats)
    c.step(np.zeros((2, 3)))
    assert np.all(c.core.episode_steps == 2) and np.all(venv.core.episode_steps == 1)
    for _, a, _ in c.core._lane_arrays():
        assert a.flags.owndata and a.flags.writeable and a.flags.c_contiguous


# ------------------------------------------------------------------------------ one bad lane
POISONS = {"nan_rate": lambda core, k: core.state.omega_bi_b.__setitem__(k, np.nan),
           "absurd_rate": lambda core, k: core.state.omega_bi_b.__setitem__(k, 1e200)}


def _same_lanes(info: dict, ref: dict, lanes: list[int]) -> None:
    """The batched infos agree bit for bit on the given lanes (nested dicts included)."""
    for key, v in ref.items():
        if key.startswith("_") or key == "episode":
            continue
        if isinstance(v, dict):
            _same_lanes(info[key], v, lanes)
        else:
            same(info[key][lanes], v[lanes])


@pytest.mark.parametrize("poison", sorted(POISONS))
@pytest.mark.parametrize("env_id", IDS)
def test_a_non_finite_lane_ends_its_episode_and_autoresets(env_id, poison):
    """Lane 1 of 3 is poisoned after step 4: on step 5 it is terminated with the failure flag
    and a finite reward and observation, on step 6 it restarts exactly as an episode reset
    from its generator does (a single env seeded s + 1 reset twice), and lanes 0 and 2 are
    bit-identical to the same lanes of a run without the poison."""
    n, seed, k = 3, 21, 1
    venv, clean = (gym.wrappers.vector.RecordEpisodeStatistics(VECTOR[env_id](num_envs=n))
                   for _ in range(2))
    acts = _actions(venv.unwrapped.single_action_space, 12, seed=4)
    acts = np.repeat(acts[:, None], n, axis=1)
    for e in (venv, clean):
        e.reset(seed=seed)
    for t in range(4):
        same(venv.step(acts[t]), clean.step(acts[t]))
    POISONS[poison](venv.unwrapped.core, k)
    obs, rew, te, tr, info = venv.step(acts[4])
    obs_c, rew_c, te_c, tr_c, info_c = clean.step(acts[4])
    _same_lanes(info, info_c, [0, 2])
    assert te[k] and not tr[k] and np.isfinite(rew[k]) and rew[k] <= -1.0 + 1e-12
    assert np.all(np.isfinite(obs[k])) and np.all(np.abs(obs[k]) <= OBS_BOUND)
    assert info["numerical_failure"].tolist() == [False, True, False]
    assert info["_numerical_failure"].tolist() == [False, True, False]
    assert "non-finite" in info["numerical_failure_msg"][k]
    ep = info["episode"]
    assert info["_episode"][k] and np.isfinite(ep["r"][k]) and ep["l"][k] == 5
    healthy = [0, 2]
    for a, b in ((obs, obs_c), (rew, rew_c), (te, te_c), (tr, tr_c)):
        same(a[healthy], b[healthy])
    single = SINGLE[env_id]()
    single.reset(seed=seed + k)
    first = single.reset()  # the second episode of lane k's generator
    out = [venv.step(acts[t]) for t in range(5, 12)]
    out_c = [clean.step(acts[t]) for t in range(5, 12)]
    assert "numerical_failure" not in out[0][4]
    same(out[0][0][k], first[0])  # the autoreset step: the new episode's first observation
    assert out[0][1][k] == 0.0 and not out[0][2][k]
    for t, (o, o_c) in enumerate(zip(out, out_c)):
        for i in range(4):
            same(o[i][healthy], o_c[i][healthy])
        if t:
            s = single.step(acts[5 + t, k])
            same(o[0][k], s[0])
            same(o[1][k], s[1])
    for o, o_c in zip(out, out_c):
        _same_lanes(o[4], o_c[4], healthy)


@pytest.mark.parametrize("env_id", IDS)
def test_a_non_finite_single_env_terminates_and_resets(env_id):
    env = SINGLE[env_id]()
    env.reset(seed=8)
    acts = _actions(env, 8)
    env.step(acts[0])
    env.core.state.omega_bi_b[0] = np.nan
    obs, rew, te, tr, info = env.step(acts[1])
    assert te and not tr and np.isfinite(rew) and rew <= -1.0 + 1e-12
    assert np.all(np.isfinite(obs)) and np.all(np.abs(obs) <= OBS_BOUND)
    assert info["numerical_failure"] is True and "non-finite" in info["numerical_failure_msg"]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(acts[2])
    fresh = SINGLE[env_id]()
    same(env.reset(seed=9), fresh.reset(seed=9))
    out, out_f = _play_single(env, acts[2:]), _play_single(fresh, acts[2:])
    same(out, out_f)
    assert not any("numerical_failure" in r[-1] for r in out)


def test_sb3_adapter_survives_a_non_finite_lane():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecMonitor

    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    env = CubeSatSB3VecEnv(ENV_ID["pointing"], num_envs=3, seed=4)
    clean = CubeSatSB3VecEnv(ENV_ID["pointing"], num_envs=3, seed=4)
    mon = VecMonitor(env)
    mon.reset()
    clean.reset()
    acts = _actions(env, 8)
    acts = np.repeat(acts[:, None], 3, axis=1)
    for t in range(3):
        mon.step(acts[t])
        clean.step(acts[t])
    env.core.state.omega_bi_b[2] = 1e200
    obs, rew, dones, infos = mon.step(acts[3])
    obs_c, rew_c, dones_c, infos_c = clean.step(acts[3])
    assert dones.tolist() == [False, False, True]
    assert infos[2]["numerical_failure"] and not infos[2]["TimeLimit.truncated"]
    assert np.all(np.isfinite(infos[2]["terminal_observation"]))
    assert np.isfinite(infos[2]["episode"]["r"]) and infos[2]["episode"]["l"] == 4
    same(obs[:2], obs_c[:2])
    same(rew[:2], rew_c[:2])
    assert np.all(np.isfinite(obs)) and np.isfinite(rew[2])
    for t in range(4, 8):
        o, r, d, _ = mon.step(acts[t])
        o_c, r_c, d_c, _ = clean.step(acts[t])
        same(o[:2], o_c[:2])
        assert not d[2] and np.all(np.isfinite(o))


# ------------------------------------------------------------------------------ snapshots
@pytest.mark.parametrize("env_id", IDS)
def test_single_env_snapshot_restores_bit_identically(env_id):
    """get_state mid-episode, pickled, set into another env (reset with another seed): both
    continue identically through the episode end and the next reset (the generator is in
    the snapshot); set into the original later, it rewinds it."""
    env = SINGLE[env_id](overrides=_short(env_id))
    other = SINGLE[env_id](overrides=_short(env_id))
    acts = _actions(env, 30)
    env.reset(seed=1)
    other.reset(seed=99)
    for a in acts[:2]:
        env.step(a)
    snap = pickle.loads(pickle.dumps(env.get_state()))
    assert all(type(v) is np.ndarray for v in snap["arrays"].values())
    other.set_state(snap)
    first = _play_single(env, acts[2:])
    same(_play_single(other, acts[2:]), first)
    env.set_state(snap)  # rewind
    same(_play_single(env, acts[2:]), first)


@pytest.mark.parametrize("env_id", IDS)
def test_lane_snapshots_move_between_single_and_vector_envs(env_id):
    """A single env's snapshot set into lane 2 of a vector env (reset with other seeds): the
    lane continues like the single env to the episode end, and its autoreset equals the
    single env's next reset (the generator travels in the snapshot); lane 0's snapshot set
    into a single env continues like the lane."""
    venv = VECTOR[env_id](num_envs=3, overrides=_short(env_id))
    single = SINGLE[env_id](overrides=_short(env_id))
    acts = _actions(venv.single_action_space, 40, seed=2)
    venv.reset(seed=40)
    single.reset(seed=7)
    single.step(acts[0])
    venv.set_state(single.get_state(), 2)
    t, done = 1, False
    while not done:
        o_s, r_s, te_s, tr_s, i_s = single.step(acts[t])
        o_v, r_v, te_v, tr_v, i_v = venv.step(np.repeat(acts[t][None], 3, axis=0))
        same([o_v[2], r_v[2], te_v[2], tr_v[2], i_v["t_s"][2]], [o_s, r_s, te_s, tr_s,
                                                                   i_s["t_s"]])
        t, done = t + 1, te_s or tr_s
    o_v = venv.step(np.repeat(acts[t][None], 3, axis=0))[0]
    same(o_v[2], single.reset()[0])
    if venv.get_state(0)["episode_over"]:  # lane 0's own episode ended: let it autoreset
        t += 1
        venv.step(np.repeat(acts[t][None], 3, axis=0))
    snap = venv.get_state(0)
    assert not snap["episode_over"]
    s2 = SINGLE[env_id](overrides=_short(env_id))
    s2.reset(seed=123)
    s2.set_state(snap)
    for a in acts[t + 1:t + 4]:
        same(s2.step(a)[0], venv.step(np.repeat(a[None], 3, axis=0))[0][0])


def test_snapshot_errors_name_the_key_and_change_nothing():
    env = PointingEnv()
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        PointingEnv().get_state()
    snap = env.get_state()
    bad = copy.deepcopy(snap)
    bad["arrays"]["state.q_bi"] = np.zeros((1, 3))
    bad["arrays"]["state.omega_bi_b"] = np.full((1, 3), 5.0)
    twin = PointingEnv()
    twin.reset(seed=0)
    with pytest.raises(ValueError, match=r"state\.q_bi"):
        env.set_state(bad)
    with pytest.raises(ValueError, match="task"):
        env.set_state(DetumbleEnv().reset(seed=0) and _state_of(DetumbleEnv))
    missing = copy.deepcopy(snap)
    del missing["arrays"]["rng"]
    with pytest.raises(ValueError, match="rng"):
        env.set_state(missing)
    acts = _actions(env, 5)
    same(_play_single(env, acts), _play_single(twin, acts))


def _state_of(cls):
    e = cls()
    e.reset(seed=0)
    return e.get_state()


def test_vector_set_state_of_every_lane_is_all_or_nothing():
    venv, twin = DetumbleVectorEnv(num_envs=2), DetumbleVectorEnv(num_envs=2)
    for e in (venv, twin):
        e.reset(seed=3)
    snaps = venv.get_state()
    snaps[1] = copy.deepcopy(snaps[1])
    snaps[1]["arrays"]["task"] = np.zeros((1, 1))
    other = DetumbleVectorEnv(num_envs=2)
    other.reset(seed=50)
    good = other.get_state()
    with pytest.raises(ValueError, match="task"):
        venv.set_state([good[0], snaps[1]])
    acts = np.zeros((4, 2, 3))
    same(_play_vector(venv, acts), _play_vector(twin, acts))
    fresh = DetumbleVectorEnv(num_envs=2)
    fresh.set_state(twin.get_state())  # a never-reset env takes a full list
    same(_play_vector(fresh, acts), _play_vector(twin, acts))


def test_sb3_adapter_lane_snapshots():
    """A lane snapshot of the SB3 adapter moves to another lane of another adapter and to the
    native vector env; both continue like the source lane."""
    pytest.importorskip("stable_baselines3")
    from cubesat_env.envs.sb3 import CubeSatSB3VecEnv

    src = CubeSatSB3VecEnv(ENV_ID["pointing"], num_envs=2, seed=5)
    dst = CubeSatSB3VecEnv(ENV_ID["pointing"], num_envs=3, seed=60)
    venv = PointingVectorEnv(num_envs=2)
    src.reset()
    dst.reset()
    venv.reset(seed=70)
    acts = _actions(gym.spaces.Box(-1, 1, (2, src.action_space.shape[0])), 4)
    src.step(acts[0])
    snap = pickle.loads(pickle.dumps(src.get_state(1)))
    dst.set_state(snap, 2)
    venv.set_state(snap, 0)
    for a in acts[1:]:
        o_src = src.step(a)[0][1]
        same(dst.step(np.stack([a[0], a[0], a[1]]))[0][2], o_src)
        same(venv.step(np.stack([a[1], a[0]]))[0][0], o_src)
    with pytest.raises(ValueError, match="episode_over"):
        dst.set_state({"format": "x"}, 0)


def test_a_pickled_env_continues_in_another_process(tmp_path):
    """What SubprocVecEnv and Ray do: unpickled in a fresh interpreter (no layout registered
    there yet), the env steps like its uncopied twin here."""
    import subprocess
    import sys

    env, twin = DetumbleEnv(), DetumbleEnv()
    acts = _actions(env, 6)
    for e in (env, twin):
        e.reset(seed=17)
        e.step(acts[0])
    (tmp_path / "env.pkl").write_bytes(cloudpickle.dumps((env, acts[1:])))
    code = ("import pickle, sys\n"
            "env, acts = pickle.loads(open(sys.argv[1], 'rb').read())\n"
            "out = [env.step(a) for a in acts]\n"
            "open(sys.argv[2], 'wb').write(pickle.dumps(out))\n")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "env.pkl"),
                    str(tmp_path / "out.pkl")], check=True, timeout=600)
    same(pickle.loads((tmp_path / "out.pkl").read_bytes()), [twin.step(a) for a in acts[1:]])
