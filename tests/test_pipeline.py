"""The step pipeline (envs/pipeline.py): every task is one registered set of stage functions
run in one fixed stage order; its common stages are the simulator's."""

from __future__ import annotations

import numpy as np
import pytest

from cubesat_env import dynamics
from cubesat_env import simulator as S
from cubesat_env.envs import pipeline as P
from cubesat_env.envs import records as R
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.spec import resolve

EPS = np.finfo(float).eps


def test_every_task_record_has_a_pipeline():
    assert P.STAGE_ORDER == ("actuators", "attitude", "orbit", "space environment", "sensors",
                             "estimator", "task")
    for task, cls, stages in (("detumble", R.DetumbleArrays, P.DETUMBLE),
                              ("pointing", R.PointingArrays, P.POINTING),
                              ("mission", R.MissionArrays, P.MISSION)):
        core = BatchCore(resolve(task), 2)
        assert type(core._record) is cls
        assert P.stages_of(core._record) is stages  # by class: the mission is no shape test
        assert all(callable(f) for f in stages)
    assert P.MISSION.task is not P.POINTING.task  # same arrays, its own task stage
    with pytest.raises(TypeError, match="no step pipeline is registered for tuple"):
        P.stages_of(())


def test_env_pipeline_equals_the_simulator_torque_free():
    """Detumble with disturbances off, coils commanded off and one substep per period: the
    pipeline's orbit, attitude and environment stages must move the spacecraft as
    simulator.sim_step does from the same state (the same orbit RK4 and coupled attitude RK4;
    only their held inputs differ, which no torque reads here). 40 steps; tolerance: a few
    roundings per step."""
    spec = resolve("detumble", overrides={"task": {"physics_dt_s": 1.0, "environment": {
        "disturbances": "none"}}})
    n = 3
    core = BatchCore(spec, n)
    core.reset_lanes(np.arange(n), [7, 8, 9])
    st = core.state
    state = S.make_state(st.epoch_jd_utc, st.r_i, st.v_i, st.mass_kg, st.q_bi, st.omega_bi_b,
                         st.wheel_rate)
    params = S.SpacecraftParams(*(a.copy() for a in core.params))
    out = S.make_env_outputs(n)
    S.sim_reset_env(state, params, core.models, out)
    ok = np.ones(n, dtype=np.bool_)
    nw = st.wheel_rate.shape[1]
    zero3, zero_w, zero = np.zeros((n, 3)), np.zeros((n, nw)), np.zeros(n)
    dt = spec.control_period_s
    steps = 40
    for _ in range(steps):
        core.step(np.zeros((n, core.act_dim)))
        S.sim_step(state, params, core.models, zero3, zero_w, zero3, zero, dt, dynamics.RK4, out,
                   ok)
    assert ok.all() and core.ok.all()
    np.testing.assert_array_equal(core.state.t_s, state.t_s)
    tol = 8 * steps * EPS
    np.testing.assert_allclose(core.state.q_bi, state.q_bi, rtol=0, atol=tol)
    w = np.abs(state.omega_bi_b).max()
    np.testing.assert_allclose(core.state.omega_bi_b, state.omega_bi_b, rtol=0, atol=tol * w)
    np.testing.assert_allclose(core.state.r_i, state.r_i, rtol=tol, atol=0)
    np.testing.assert_allclose(core.state.v_i, state.v_i, rtol=tol, atol=0)
    # the environment both evaluate at the new state (the envs' field: lanes at once)
    np.testing.assert_allclose(core.out.mag_b, out.mag_b, rtol=0,
                               atol=tol * np.abs(out.mag_b).max())
