"""agents.benchmark: files, numbers against an independent vector-env run, determinism, agents."""

import csv
import sys
import types

import numpy as np
import pytest

from agents import benchmark as B
from agents.baselines import BDotAgent, QuaternionPDAgent
from cubesat_env.envs import DetumbleEnv, DetumbleVectorEnv, PointingVectorEnv
from cubesat_env.tasks import ENV_ID

DET = ENV_ID["detumble"]
PNT = ENV_ID["pointing"]
K = 4
# short detumble episodes from low rates: seeds 0..3 give a mix of successes and truncations
DET_KW = {"overrides": {"task": {"max_episode_s": 2000.0, "initial_rate_min_deg_s": 1.5,
                                 "initial_rate_max_deg_s": 4.0}}}
PNT_KW = {"observation_source": "truth", "overrides": {"task": {"max_episode_s": 200.0}}}


@pytest.fixture(scope="module")
def det(tmp_path_factory):
    out = tmp_path_factory.mktemp("det")
    return B.benchmark(DET, ["bdot"], K, seed=0, env_kwargs=DET_KW, out_dir=out, examples=2,
                       progress=False)


@pytest.fixture(scope="module")
def pnt(tmp_path_factory):
    out = tmp_path_factory.mktemp("pnt")
    return B.benchmark(PNT, ["pd"], K, seed=3, env_kwargs=PNT_KW, out_dir=out, examples=1,
                       progress=False)


def _independent_run(vec_cls, agent_cls, kw, seed):
    """A separate rollout: per lane the end time, final success flag, the true histories."""
    venv = vec_cls(num_envs=K, **kw)
    agent = agent_cls(venv.task_spec)
    obs, info = venv.reset(seed=seed)
    done = np.zeros(K, bool)
    t_end, success = np.full(K, np.nan), np.zeros(K, bool)
    energy = np.zeros(K)
    hist = {"t": [info["t_s"]], "err": [info.get("att_err_deg", np.zeros(K))], "h": []}
    j_w = None
    if venv.core.is_pointing:
        w = venv.task_spec.spacecraft.wheels
        j_w, axes = np.broadcast_to(w.inertia_kgm2, (len(w.axes_b),)), w.axes_b
        hist["h"].append(np.linalg.norm((venv.core.state.wheel_rate * j_w) @ axes, axis=1))
    while not done.all():
        obs, r, te, tr, info = venv.step(agent.predict(obs)[0])
        energy += np.where(done, 0.0, venv.core.power_w) * venv.task_spec.control_period_s
        hist["t"].append(np.where(done, np.nan, info["t_s"]))
        hist["err"].append(np.where(done, np.nan, info.get("att_err_deg", np.zeros(K))))
        if j_w is not None:
            hist["h"].append(np.where(done, np.nan, np.linalg.norm(
                (venv.core.state.wheel_rate * j_w) @ axes, axis=1)))
        ended = (te | tr) & ~done
        t_end[ended], success[ended] = info["t_s"][ended], info["success"][ended]
        done |= ended
    return venv.task_spec, t_end, success, energy, {k: np.array(v) for k, v in hist.items()}


def _read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def _same(a, b):
    return np.array_equal(np.asarray(a, float), np.asarray(b, float), equal_nan=True)


def test_files_are_written(det, pnt):
    for res in (det, pnt):
        for key in ("csv", "md", "episodes_csv", "distributions", "examples"):
            p = res["paths"][key]
            assert p.exists() and p.stat().st_size > 0, key
        for key in ("distributions", "examples"):
            assert res["paths"][key].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        md = res["paths"]["md"].read_text()
        assert res["table"] in md and "| agent |" in md


def test_detumble_numbers_equal_an_independent_run(det):
    spec, t_end, success, energy, _ = _independent_run(DetumbleVectorEnv, BDotAgent, DET_KW, 0)
    assert 0 < success.sum() < K  # the fixture exercises both outcomes
    dwell = spec.params["success_dwell_s"]
    t_det = np.where(success, t_end - dwell, np.nan)  # agents.evaluate's definition
    res, row = det["results"]["bdot"], det["rows"]["bdot"]
    assert _same(res["success"], success)
    assert _same(res["detumble_s"], t_det)
    assert _same(res["t_end_s"], t_end)
    np.testing.assert_allclose(res["mtq_energy_j"], energy, rtol=1e-12)
    assert row["success_rate"] == success.mean()
    assert row["detumble_s_median"] == np.median(t_det[success])
    np.testing.assert_allclose(row["detumble_orbits_p95"], np.percentile(
        t_det[success], 95) / B.orbit_period_s(spec), rtol=1e-12)
    # the CSV carries the same numbers (repr round trip), agents as rows
    (csv_row,) = _read_csv(det["paths"]["csv"])
    assert csv_row["agent"] == "bdot"
    assert float(csv_row["success_rate"]) == row["success_rate"]
    assert float(csv_row["detumble_s_median"]) == row["detumble_s_median"]
    eps = _read_csv(det["paths"]["episodes_csv"])
    assert [int(e["seed"]) for e in eps] == list(range(K))
    assert _same([float(e["detumble_s"]) for e in eps], t_det)


def test_pointing_numbers_equal_an_independent_run(pnt):
    spec, t_end, success, _, h = _independent_run(PointingVectorEnv, QuaternionPDAgent, PNT_KW,
                                                  3)
    thr, dwell = spec.params["success_error_deg"], spec.params["success_dwell_s"]
    period = spec.control_period_s
    settle, ss, overshoot = np.full(K, np.nan), np.full(K, np.nan), np.full(K, np.nan)
    final = np.zeros(K)
    for k in range(K):
        t, e = h["t"][:, k], h["err"][:, k]
        m = np.isfinite(t)
        t, e = t[m], e[m]
        run = 0
        for i in range(1, len(t)):  # the dwell counted step by step, as the task does
            run = run + 1 if e[i] < thr else 0
            if run * period >= dwell - 1e-9:
                settle[k] = t[i] - dwell
                break
        final[k] = np.median(e[1:][t[1:] > t[-1] - dwell + 1e-9])  # the last dwell
        if np.isfinite(settle[k]):  # over the settling dwell, the same in every task
            ss[k] = np.median(e[(t > settle[k]) & (t <= settle[k] + dwell + 1e-9)])
            first_in = np.flatnonzero(e[1:] < thr)[0] + 1
            overshoot[k] = e[first_in:][t[first_in:] <= settle[k] + dwell + 1e-9].max()
    res, row = pnt["results"]["pd"], pnt["rows"]["pd"]
    assert success.any()
    assert _same(res["success"], success)
    assert _same(res["settle_s"], settle)
    np.testing.assert_allclose(res["steady_state_err_deg"], ss, rtol=1e-12)
    assert np.all(ss[np.isfinite(ss)] < thr)  # inside the band by construction
    np.testing.assert_allclose(res["final_err_deg"], final, rtol=1e-12)
    assert _same(res["overshoot_deg"], overshoot)
    np.testing.assert_allclose(res["peak_wheel_momentum_nms"], np.nanmax(h["h"], axis=0),
                               rtol=1e-12)
    assert row["success_rate"] == success.mean()
    np.testing.assert_allclose(row["steady_state_err_deg_p95"],
                               np.percentile(ss[np.isfinite(ss)], 95), rtol=1e-12)
    # physical sanity: a 3U's wheels (~1e-2 N m s capacity) and effort in [0, 1]
    assert np.all(res["peak_wheel_momentum_nms"] < 0.1)
    assert np.all((res["torque_effort"] >= 0) & (res["torque_effort"] <= 1))
    assert np.all(res["torque_impulse_nms"] > 0)


def test_same_seeds_give_identical_results(det):
    again = B.benchmark(DET, ["bdot"], K, seed=0, env_kwargs=DET_KW, progress=False)
    a, b = det["results"]["bdot"], again["results"]["bdot"]
    for key in B.EPISODE_KEYS["detumble"] + ["success", "steps", "return"]:
        assert _same(a[key], b[key]), key
    assert again["table"] == det["table"]


class StandIn:
    """What agents.rl.load_agent returns: SB3 predict and env_id / algo / name; here B-dot
    at a third of its gain (a different policy)."""

    algo = "standin"

    def __init__(self, env_id, name="standin-run"):
        self.env_id, self.name = env_id, name
        self._inner = None

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        if self._inner is None:
            self._inner = BDotAgent(DetumbleVectorEnv(1, **DET_KW).task_spec, gain_scale=0.3)
        return self._inner.predict(obs)


def test_a_trained_run_path_loads_through_agents_rl_and_gives_other_numbers(
        det, tmp_path, monkeypatch):
    run = tmp_path / "run"
    run.mkdir()
    fake = types.ModuleType("agents.rl")
    fake.load_agent = lambda path: StandIn(DET)
    monkeypatch.setitem(sys.modules, "agents.rl", fake)
    res = B.benchmark(DET, ["bdot", str(run)], K, seed=0, env_kwargs=DET_KW, progress=False)
    assert list(res["rows"]) == ["bdot", "standin-run"]
    assert res["table"].count("| standin-run |") == 1
    a, b = res["results"]["bdot"], res["results"]["standin-run"]
    assert _same(a["detumble_s"], det["results"]["bdot"]["detumble_s"])  # same ICs as before
    assert not _same(a["dipole_effort"], b["dipole_effort"])
    assert not _same(a["detumble_s"], b["detumble_s"])
    fake.load_agent = lambda path: StandIn(PNT)
    with pytest.raises(ValueError, match=f"trained on {ENV_ID['pointing']}"):
        B.benchmark(DET, [str(run)], K, env_kwargs=DET_KW, progress=False)


def test_bad_agents_raise_clear_errors(capsys):
    with pytest.raises(ValueError,
                       match=r"unknown agent 'nope'.*valid choices: \['bdot', 'bdot_tuned'\]"):
        B.benchmark(DET, ["nope"], 2, env_kwargs=DET_KW, progress=False)
    with pytest.raises(ValueError, match=f"'pd' does not act on {DET}" + r".*'bdot'"):
        B.benchmark(DET, ["pd"], 2, env_kwargs=DET_KW, progress=False)
    with pytest.raises(ValueError, match="unknown env"):
        B.benchmark("CubeSat/Nope-v0", ["bdot"], 2)
    with pytest.raises(ValueError, match="episodes must be a positive integer"):
        B.benchmark(DET, ["bdot"], 0)
    with pytest.raises(SystemExit) as e:
        B.main(["--env", PNT, "--agents", "bdot", "--episodes", "2", "--no-progress"])
    assert "valid choices: ['pd', 'pd_tuned']" in str(e.value)
    with pytest.raises(SystemExit) as e:
        B.main(["--env-kwargs", "[1, 2]", "--episodes", "2"])
    assert "JSON object" in str(e.value)


def test_help_documents_the_metrics(capsys):
    with pytest.raises(SystemExit) as e:
        B.main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "--agents" in out and "steady_state_err_deg" in out and "mtq_energy_j" in out


def test_example_history_equals_a_single_env_rollout(det):
    """The example histories come from the vector lanes; lane k = single env seeded k."""
    rollout = pytest.importorskip("agents.rollout")
    env = DetumbleEnv(**DET_KW)
    ro = rollout.collect_episode(env, BDotAgent(env.task_spec), 1)
    (_, h1) = B.example_histories(det["results"]["bdot"], 2)
    assert h1["seed"] == 1
    np.testing.assert_array_equal(ro["t_s"], h1["t_s"])
    np.testing.assert_array_equal(ro["rate_deg_s"], h1["rate_deg_s"])


def test_rerun_recording_of_the_example_seeds(tmp_path):
    pytest.importorskip("rerun")
    viz = pytest.importorskip("cubesat_env.viz")
    if not hasattr(viz, "record"):
        pytest.skip("cubesat_env.viz.record not there yet")
    path = tmp_path / "bench.rrd"
    kw = {"overrides": {"task": {"max_episode_s": 20.0}}}
    res = B.benchmark(DET, ["bdot"], 2, env_kwargs=kw, examples=1, rerun=str(path),
                      progress=False)
    assert res["paths"]["rerun"] == path and path.stat().st_size > 0


def test_rerun_without_the_viz_module_says_what_is_missing(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "cubesat_env.viz", None)  # import fails
    with pytest.raises(RuntimeError, match="--rerun needs"):
        B.benchmark(DET, ["bdot"], 1, env_kwargs={"overrides": {"task": {"max_episode_s": 5.0}}},
                    rerun=str(tmp_path / "x.rrd"), progress=False)


def test_front_from_reuses_an_earlier_front(tmp_path):
    """--front-from places agents on the family points of an earlier --front run (front.json)
    exactly as rerunning the family would, and refuses a front of other seeds."""
    import yaml

    from agents.benchmark import benchmark

    tuned = tmp_path / "tuned.yaml"
    tuned.write_text(yaml.safe_dump({"bdot": {"params": {"gain_scale": 2.0,
                                                         "saturation": "scale"},
                                              "tuning": {"points": [
                                                  {"gain_scale": 2.0, "saturation": "scale"}]}}}))
    kw = {"overrides": {"task": {"max_episode_s": 900.0, "initial_rate_min_deg_s": 1.2,
                                 "initial_rate_max_deg_s": 1.5}}}
    full = benchmark(ENV_ID["detumble"], ["bdot"], 2, 7, kw, tmp_path / "a", examples=0,
                     progress=False, tuned=tuned, front=True)
    assert (tmp_path / "a" / "front.json").exists()
    again = benchmark(ENV_ID["detumble"], ["bdot"], 2, 7, kw, None, progress=False,
                      front_from=tmp_path / "a")
    assert [p["label"] for p in again["front"]["points"]] == ["bdot x1 scale", "bdot x2 scale"]
    assert again["front"]["front"].tolist() == full["front"]["front"].tolist() != []
    for key in ("time", "energy", "dominated"):
        a, b = full["front"]["agents"]["bdot"][key], again["front"]["agents"]["bdot"][key]
        assert a == b or (np.isnan(a) and np.isnan(b)), key
    with pytest.raises(ValueError, match="seed 7 .this run: 8"):
        benchmark(ENV_ID["detumble"], ["bdot"], 2, 8, kw, None, progress=False,
                  front_from=tmp_path / "a" / "front.json")


def test_reference_baseline_is_the_tuned_one_where_tuned(tmp_path):
    """train.py's in-training evaluation compares with this agent: the tuned baseline of the
    repository's tuned YAML (bdot_tuned, pd_tuned), the default one for families not tuned
    there or without a tuned file."""
    from agents.benchmark import reference_baseline
    assert reference_baseline("detumble") == "bdot_tuned"
    assert reference_baseline("pointing") == "pd_tuned"
    assert reference_baseline("mission") == "mode_tuned"  # configs/baselines/tuned.yaml has mode
    only_bdot = tmp_path / "tuned.yaml"
    only_bdot.write_text("bdot:\n  params: {gain_scale: 2.0, saturation: scale}\n")
    assert reference_baseline("pointing", only_bdot) == "pd"
    assert reference_baseline("detumble", only_bdot) == "bdot_tuned"
    assert reference_baseline("detumble", tmp_path / "missing.yaml") == "bdot"


def test_bdot_front_members_cover_every_swept_saturation_form(tmp_path):
    """The B-dot front is drawn over every swept saturation form (not only the tuned one):
    "clip" at high gains is faster than the fastest "scale" point, so a front of one form
    would flatter the agents placed on it."""
    import yaml

    from agents.benchmark import family_members

    tuned = tmp_path / "tuned.yaml"
    pts = [{"gain_scale": g, "saturation": s} for s in ("scale", "clip") for g in (2.0, 4.0)]
    tuned.write_text(yaml.safe_dump({"bdot": {
        "params": {"gain_scale": 4.0, "saturation": "clip"},
        "tuning": {"points": pts + [{"gain_scale": 1.0, "saturation": "sign"}]}}}))
    labels = [lab for lab, _ in family_members("detumble", tuned)]
    assert labels == ["bdot x1 clip", "bdot x2 clip", "bdot x4 clip",
                      "bdot x1 scale", "bdot x2 scale", "bdot x4 scale", "bdot sign"]
    # inertia-weighted points form their own members (their weight kept in the params)
    pts_w = pts + [{"gain_scale": 4.0, "saturation": "clip", "inertia_weight": 0.5}]
    tuned.write_text(yaml.safe_dump({"bdot": {
        "params": {"gain_scale": 4.0, "saturation": "clip", "inertia_weight": 0.5},
        "tuning": {"points": pts_w}}}))
    members = family_members("detumble", tuned)
    assert [lab for lab, _ in members] == [
        "bdot x1 clip J^-0.5", "bdot x4 clip J^-0.5", "bdot x1 clip", "bdot x2 clip",
        "bdot x4 clip", "bdot x1 scale", "bdot x2 scale", "bdot x4 scale"]
    assert members[1][1] == {"gain_scale": 4.0, "saturation": "clip", "inertia_weight": 0.5}
    assert "inertia_weight" not in members[2][1]


class _RunLike:
    """A trained run's stand-in: its env kwargs switch the previous-action fields on, and its
    predict refuses an observation without them (as a policy's input layer would)."""

    env_id = PNT
    name = "obs_switch_run"
    env_kwargs = {"observation_source": "truth", "spacecraft": "6U",
                  "overrides": {"task": {"obs_last_action": True,
                                         "reward": {"action_change": 0.05}}}}

    def __init__(self, obs_dim):
        self.obs_dim = obs_dim

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        assert obs.shape[1] == self.obs_dim, obs.shape
        return np.zeros((obs.shape[0], 3)), state


def test_a_run_is_benchmarked_with_its_own_observation_switches():
    """Before: every agent got the benchmark's env, so a run trained with obs_last_action
    (3 more fields) saw an observation of the wrong width beside the PD. Now its obs_*
    switches and observation source come with it; its spacecraft and reward do not."""
    plain = PointingVectorEnv(num_envs=1, **PNT_KW).single_observation_space.shape[0]
    kw = B.agent_env_kwargs(_RunLike(plain + 3), PNT_KW)
    assert kw["overrides"]["task"] == {"max_episode_s": 200.0, "obs_last_action": True}
    assert "spacecraft" not in kw and kw["observation_source"] == "truth"
    assert PNT_KW == {"observation_source": "truth",  # not modified in place
                      "overrides": {"task": {"max_episode_s": 200.0}}}
    set_by_benchmark = {**PNT_KW, "overrides": {"task": {"obs_last_action": False}}}
    assert B.agent_env_kwargs(_RunLike(0), set_by_benchmark)["overrides"]["task"] == {
        "obs_last_action": False}  # the benchmark's own choice wins
    out = B.benchmark(PNT, ["pd", _RunLike(plain + 3)], 2, seed=3, env_kwargs=PNT_KW,
                      progress=False)
    assert set(out["rows"]) == {"pd", "obs_switch_run"}
    pd_alone = B.benchmark(PNT, ["pd"], 2, seed=3, env_kwargs=PNT_KW, progress=False)
    assert out["rows"]["pd"] == pd_alone["rows"]["pd"]
