"""Baseline agents close the loop through the environments."""

import numpy as np

from agents.baselines import ModeManagerAgent, QuaternionPDAgent
from agents.evaluate import evaluate
from cubesat_env.envs import MissionVectorEnv, PointingEnv
from cubesat_env.tasks import ENV_ID


def test_bdot_agent_detumbles_every_episode_with_sensors():
    res = evaluate(ENV_ID["detumble"], 6, seed=1)
    assert res["success_rate"] == 1.0
    assert 0.2 < res["detumble_orbits_median"] < 2.0


def test_pd_agent_settles_an_inertial_slew_on_truth():
    """90-degree class slew (seed 0 draws 84 deg) to an inertial target, truth observation:
    the true error settles below 0.1 deg and stays there."""
    env = PointingEnv(observation_source="truth")
    agent = QuaternionPDAgent(env.task_spec)
    obs, info = env.reset(seed=0, options={"target": "inertial"})
    assert info["att_err_deg"] > 60
    errs = []
    for _ in range(1200):
        action, _ = agent.predict(obs)
        obs, r, te, tr, info = env.step(action)
        errs.append(info["att_err_deg"])
        assert not te
    assert info["success"] and max(errs[-200:]) < 0.1
    assert np.all(np.abs(action) <= 1.0)


def test_pd_agent_slews_at_its_rate_limit_and_tracks_nadir():
    """The slew-rate limit holds the body rate near max_rate_deg_s (the star trackers track up
    to 1 deg/s) during a large slew, and the gyroscopic/tracking feed-forward removes the
    tracking offset on the rotating nadir target (without it ~0.2-0.4 deg remained)."""
    env = PointingEnv(observation_source="truth")
    agent = QuaternionPDAgent(env.task_spec, max_rate_deg_s=0.8)
    obs, info = env.reset(seed=4, options={"target": "nadir", "omega_bi_b": [0.0, 0.0, 0.0]})
    assert info["att_err_deg"] > 45
    rates, errs = [], []
    for _ in range(1200):
        action, _ = agent.predict(obs)
        obs, r, te, tr, info = env.step(action)
        rates.append(info["rate_deg_s"])
        errs.append(info["att_err_deg"])
    # body rate = slew rate + orbit rate (0.064 deg/s) + a small overshoot of the command
    assert max(rates) < 0.8 + 0.064 + 0.1, max(rates)
    assert max(rates) > 0.6  # it does slew at about the limit
    assert info["success"] and max(errs[-400:]) < 0.1, max(errs[-400:])


def test_mode_manager_flies_the_mission_detumble_sun_pointing():
    """The classical flight software on the mission task (truth observation, mild 3-4 deg/s
    tip-off): every episode passes detumble -> sun acquisition -> pointing in that order and
    ends with the pointing success (< 0.1 deg for 30 s)."""
    n = 2
    venv = MissionVectorEnv(num_envs=n, observation_source="truth", overrides={"task": {
        "initial_rate_min_deg_s": 3.0, "initial_rate_max_deg_s": 4.0, "max_episode_s": 9000.0}})
    agent = ModeManagerAgent(venv.task_spec)
    obs, info = venv.reset(seed=0)
    seen = [[] for _ in range(n)]
    done = np.zeros(n, dtype=bool)
    success = np.zeros(n, dtype=bool)
    start = np.ones(n, dtype=bool)
    while not done.all():
        action, _ = agent.predict(obs, episode_start=start)
        start[:] = False
        for k in np.flatnonzero(~done):
            if not seen[k] or seen[k][-1] != agent.modes[k]:
                seen[k].append(int(agent.modes[k]))
        obs, r, te, tr, info = venv.step(action)
        success |= te & info["success"] & ~done
        done |= te | tr
    assert success.all()
    for modes in seen:
        assert modes == [0, 1, 2], modes


def test_mode_manager_detumble_gain_is_the_bdot_law():
    """The mode manager's detumble-mode coils are BDotAgent's law at the given gain scale and
    saturation form (the default: the energy-optimal gain, scale form, as before); bad
    parameters raise ValueError naming them."""
    import pytest

    from cubesat_env.control import bdot_rate
    from cubesat_env.envs.kernels import MAG_SCALE_T

    venv = MissionVectorEnv(num_envs=4)
    spec = venv.task_spec
    obs, _ = venv.reset(seed=3)  # tumbling: every lane starts in the detumble mode
    lim = np.asarray(spec.spacecraft.magnetorquers.dipole_limit_am2, dtype=np.float64)
    default = ModeManagerAgent(spec)
    for g, sat in ((1.0, "scale"), (5.0, "clip")):
        agent = ModeManagerAgent(spec, bdot_gain_scale=g, bdot_saturation=sat)
        act, _ = agent.predict(obs, episode_start=np.ones(4, dtype=bool))
        assert (agent.modes == 0).all()
        c = agent.cols
        omega = (obs[:, c["omega_br_b"]] + obs[:, c["omega_ri_b"]]).astype(np.float64) * (
            agent.rate_scale)
        mag = obs[:, c["mag_b"]].astype(np.float64) * MAG_SCALE_T
        ref = bdot_rate(omega, mag, g * default.bdot_gain, max_dipole_am2=lim, saturation=sat)
        np.testing.assert_allclose(act[:, agent.n_w:], (ref / lim).astype(np.float32), rtol=1e-6,
                                   atol=1e-7)
        assert np.all(act[:, :agent.n_w] == 0.0)  # wheels idle while detumbling
    for kw, key in (({"bdot_saturation": "sign"}, "bdot_saturation"),
                    ({"bdot_gain_scale": 0.0}, "bdot_gain_scale")):
        with pytest.raises(ValueError, match=key):
            ModeManagerAgent(spec, **kw)
