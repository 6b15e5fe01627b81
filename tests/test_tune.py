"""agents.tune: disjoint seeds, the selection rule, the YAML round trip, the B-dot forms, and a
tiny sweep whose winner and numbers equal a separate benchmark run."""

import numpy as np
import pytest

from agents import benchmark as B
from agents import tune as T
from agents.baselines import BDotAgent
from cubesat_env.envs import DetumbleVectorEnv
from cubesat_env.tasks import ENV_ID

DET = ENV_ID["detumble"]
# short detumble episodes from low rates (the test_benchmark settings)
DET_KW = {"overrides": {"task": {"max_episode_s": 2000.0, "initial_rate_min_deg_s": 1.5,
                                 "initial_rate_max_deg_s": 4.0}}}


def test_overlapping_seeds_are_refused():
    T.check_disjoint(0, 50, 1000, 100)
    T.check_disjoint(2000, 32, 1000, 100)
    T.check_disjoint(900, 100, 1000, 100)  # 900..999 touches nothing
    for seed, n in ((990, 11), (1099, 5), (1050, 1), (0, 2000)):
        with pytest.raises(ValueError, match="overlap the evaluation seeds 1000..1099"):
            T.check_disjoint(seed, n, 1000, 100)
    with pytest.raises(SystemExit, match="overlap"):
        T.main(["--seed", "1010", "--episodes", "4", "--no-progress"])


def test_best_point_is_fastest_eligible():
    pts = [{"success_rate": 1.0, "detumble_orbits_median": 0.5, "mtq_energy_j_median": 50.0},
           {"success_rate": 0.97, "detumble_orbits_median": 0.3, "mtq_energy_j_median": 90.0},
           {"success_rate": 0.80, "detumble_orbits_median": 0.1, "mtq_energy_j_median": 10.0},
           {"success_rate": 1.0, "detumble_orbits_median": 0.3, "mtq_energy_j_median": 70.0}]
    # 0.80 is more than 0.05 below the best: excluded; of the 0.3 ties the less energy wins
    assert T.best_point(pts, "bdot") is pts[3]
    assert T.best_point(pts, "bdot", success_tol=0.0) is pts[3]
    assert T.best_point(pts, "bdot", success_tol=0.5) is pts[2]


def test_yaml_round_trip_and_clear_errors(tmp_path):
    path = tmp_path / "tuned.yaml"
    with pytest.raises(ValueError, match="run `python -m agents.tune` first"):
        T.tuned_params("bdot", path)
    r = {"params": {"gain_scale": 7.0, "saturation": "scale"},
         "points": [{"gain_scale": 7.0, "saturation": "scale", "success_rate": 1.0}]}
    T.write_tuned(path, {"bdot": r}, {"seeds": [0, 31]})
    assert T.tuned_params("bdot", path) == {"gain_scale": 7.0, "saturation": "scale"}
    with pytest.raises(ValueError, match="no 'pd.params'"):
        T.tuned_params("pd", path)
    pd = {"params": {"wn_rad_s": 0.1, "zeta": 0.9, "max_rate_deg_s": 0.8}, "points": []}
    T.write_tuned(path, {"pd": pd}, {"seeds": [0, 31]})  # merged: bdot kept
    assert T.tuned_params("bdot", path)["gain_scale"] == 7.0
    assert T.load_tuned(path)["pd"]["tuning"]["seeds"] == [0, 31]


def test_bdot_forms_agree_with_their_definitions():
    spec = DetumbleVectorEnv(1).task_spec
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (64, 6))
    mag, omega = obs[:, :3], obs[:, 3:6]
    v = np.cross(omega, mag)  # the positive scales of field and rate do not change signs
    sign = BDotAgent(spec, saturation="sign").predict(obs)[0]
    np.testing.assert_array_equal(sign, np.sign(v))
    lin = BDotAgent(spec, gain_scale=1e9).predict(obs)[0]  # far into saturation
    np.testing.assert_allclose(np.max(np.abs(lin), axis=1), 1.0, rtol=1e-6)
    clip = BDotAgent(spec, gain_scale=1e9, saturation="clip").predict(obs)[0]
    np.testing.assert_array_equal(clip, np.sign(v))  # clip at infinite gain = the sign law
    for a in (sign, lin, clip):
        assert np.all(np.sum(a * v, axis=1) >= 0)  # omega . tau <= 0 for tau = m x B
    with pytest.raises(ValueError, match="saturation must be one of"):
        BDotAgent(spec, saturation="tanh")
    with pytest.raises(ValueError, match="gain_scale"):
        BDotAgent(spec, gain_scale=0.0)


def test_inertia_weighted_bdot_damps_the_rate_norm_in_every_form():
    """BDotAgent(inertia_weight=p) weights the rate by (J_max J^-1)^p: p = 0 is the plain law
    to the bit; at p = 1 the weight is J_max J^-1 (against numpy's inverse) and the torque part
    of d|omega|^2/dt, 2 omega . J^-1 (m x B), is <= 0 in every saturation form, where the plain
    law only guarantees omega . tau <= 0 (kinetic energy)."""
    spec = DetumbleVectorEnv(1).task_spec
    j = np.asarray(spec.spacecraft.inertia_b, dtype=np.float64)
    rng = np.random.default_rng(1)
    obs = rng.uniform(-1, 1, (256, 6))
    for sat in ("scale", "clip", "sign"):
        plain = BDotAgent(spec, gain_scale=3.0, saturation=sat).predict(obs)[0]
        zero = BDotAgent(spec, gain_scale=3.0, saturation=sat, inertia_weight=0.0)
        np.testing.assert_array_equal(zero.predict(obs)[0], plain)
        w1 = BDotAgent(spec, gain_scale=3.0, saturation=sat, inertia_weight=1.0)
        j_max = np.linalg.eigvalsh(j)[-1]
        np.testing.assert_allclose(w1.rate_weight, j_max * np.linalg.inv(j),
                                   rtol=0, atol=64 * np.finfo(float).eps * np.linalg.cond(j))
        m = w1.predict(obs)[0].astype(np.float64) * w1.limit
        mag, omega = obs[:, :3], obs[:, 3:6]
        tau = np.cross(m, mag)
        w_tau = np.einsum("ni,ni->n", omega @ np.linalg.inv(j), tau)
        # <= 0 up to the rounding of the products summed (16 eps of their magnitudes)
        bound = 16 * np.finfo(float).eps * np.einsum("ni,ni->n", np.abs(omega @ np.linalg.inv(j)),
                                                     np.abs(tau))
        assert np.all(w_tau <= bound)
        assert not np.array_equal(m / w1.limit, plain)  # the weight changes the command
    half = BDotAgent(spec, inertia_weight=0.5)
    np.testing.assert_allclose(half.rate_weight @ half.rate_weight, w1.rate_weight, rtol=0,
                               atol=64 * np.finfo(float).eps * np.linalg.cond(j)
                               * np.abs(w1.rate_weight).max())  # W(1/2)^2 = W(1)
    for bad in (-0.1, 2.5, float("nan")):
        with pytest.raises(ValueError, match="inertia_weight"):
            BDotAgent(spec, inertia_weight=bad)


def test_sweep_over_inertia_weights_keeps_the_plain_points_unweighted(tmp_path):
    res = T.tune_bdot(gains=(4.0,), saturations=("clip",), seed=2000, episodes=2,
                      env_kwargs=DET_KW, progress=False, inertia_weights=(0.0, 1.0))
    assert [p.get("inertia_weight") for p in res["points"]] == [None, 1.0]
    assert set(res["params"]) <= {"gain_scale", "saturation", "inertia_weight"}
    for p in res["points"]:  # each point is the benchmark of that agent
        agent = BDotAgent(DetumbleVectorEnv(1, **DET_KW).task_spec,
                          **{k: p[k] for k in ("gain_scale", "saturation", "inertia_weight")
                             if k in p})
        r = B.run_episodes(ENV_ID["detumble"], agent, 2, 2000, DET_KW)
        assert float(np.median(r["mtq_energy_j"])) == p["mtq_energy_j_median"]


def test_tiny_sweep_equals_the_benchmark_and_feeds_the_tuned_agent(tmp_path):
    res = T.tune_bdot(gains=(1.0, 10.0), saturations=("scale",), seed=2000, episodes=3,
                      env_kwargs=DET_KW, progress=False)
    assert len(res["points"]) == 2
    path = tmp_path / "tuned.yaml"
    T.write_tuned(path, {"bdot": res}, {"seeds": [2000, 2002]})
    out = B.benchmark(DET, ["bdot_tuned"], 3, seed=2000, env_kwargs=DET_KW, progress=False,
                      tuned=path, front=True, out_dir=tmp_path / "out", examples=0)
    row = out["rows"]["bdot_tuned"]
    best = next(p for p in res["points"] if p["gain_scale"] == res["params"]["gain_scale"])
    assert row["success_rate"] == best["success_rate"]
    assert _eq(row["detumble_orbits_median"], best["detumble_orbits_median"])
    assert _eq(row["mtq_energy_j_median"], best["mtq_energy_j_median"])
    # the front ran the swept gains on the same seeds: its points equal the sweep's
    fr = out["front"]
    assert [p["params"]["gain_scale"] for p in fr["points"]] == [1.0, 10.0]
    for p, q in zip(fr["points"], res["points"]):
        assert _eq(p["time"], q["detumble_orbits_median"])
        assert _eq(p["energy"], q["mtq_energy_j_median"])
    a = fr["agents"]["bdot_tuned"]
    assert not a["dominated"]  # it is one of the family's points
    assert out["paths"]["front"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Pareto front" in out["paths"]["md"].read_text()


def _eq(a, b):
    return (np.isnan(a) and np.isnan(b)) or a == b


def test_mode_manager_sweep_feeds_mode_tuned(tmp_path):
    """tune_mode sweeps the mission mode manager's detumble B-dot; its winner is the agent
    mode_tuned of the benchmark (the same seeded episodes give the same median settle time),
    and the mission's reference baseline once the tuned YAML holds it."""
    kw = {"observation_source": "truth", "overrides": {"task": {
        "max_episode_s": 4000.0, "initial_rate_min_deg_s": 1.0, "initial_rate_max_deg_s": 2.0}}}
    res = T.tune_mode(gains=(1.0, 5.0), saturations=("clip",), seed=2000, episodes=2,
                      env_kwargs=kw, progress=False)
    assert [(p["bdot_gain_scale"], p["bdot_saturation"]) for p in res["points"]] == [
        (1.0, "clip"), (5.0, "clip")]
    path = tmp_path / "tuned.yaml"
    T.write_tuned(path, {"mode": res}, {"seeds": [2000, 2001]})
    mission = ENV_ID["mission"]
    assert B.reference_baseline("mission", path) == "mode_tuned"
    out = B.benchmark(mission, ["mode_tuned"], 2, seed=2000, env_kwargs=kw, progress=False,
                      tuned=path, examples=0)
    best = next(p for p in res["points"]
                if p["bdot_gain_scale"] == res["params"]["bdot_gain_scale"])
    assert _eq(out["rows"]["mode_tuned"]["settle_s_median"], best["settle_s_median"])


def test_mode_sweep_refuses_saturations_it_cannot_fly(tmp_path):
    """--family mode with only forms the mode manager's B-dot lacks (sign) is refused naming
    the flag, before any episode runs (it was a bare max() of an empty sweep)."""
    with pytest.raises(SystemExit) as e:
        T.main(["--family", "mode", "--saturations", "sign", "--out", str(tmp_path / "t.yaml"),
                "--no-progress"])
    assert "--saturations: the mode manager's B-dot takes ('scale', 'clip')" in str(e.value.code)
    assert not (tmp_path / "t.yaml").exists()
