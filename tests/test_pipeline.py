"""The step pipeline (envs/pipeline.py): every task is one declaration of stage functions run
in one fixed stage order (the template generated into envs/_steps.py); a task is recognised by
its declaration and record class, never by array widths or flags; its common stages are the
simulator's."""

from __future__ import annotations

import numpy as np
import pytest

from cubesat_env import dynamics
from cubesat_env import simulator as S
from cubesat_env._records import RecordError, make_record
from cubesat_env.envs import kernels as K
from cubesat_env.envs import pipeline as P
from cubesat_env.envs import records as R
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.spec import resolve
from cubesat_env.tasks import TASKS

EPS = np.finfo(float).eps


def test_generated_steps_are_current():
    """envs/_steps.py is STEP_TEMPLATE filled with the declarations (regenerate with
    ``python -m cubesat_env.envs.pipeline --write``)."""
    assert P.STEPS_FILE.read_text() == P.generate()
    assert P.main(["--check"]) == 0


def test_template_has_every_stage_once_in_order():
    """One copy of the order: each stage call appears once in the template, in the declared
    order (orbit evaluated before the substeps, committed with the environment after)."""
    t = P.STEP_TEMPLATE
    marks = ["{constants}(", "{orbit}(", "{commands}(", "{actuators}(", "{attitude_inputs}(",
             "{held}(", "attitude_lane_step(", "{actuators_end}(", "{commit}(", "{sensors}(",
             "{estimator}(", "{task}("]
    pos = [t.index(m) for m in marks]
    assert pos == sorted(pos)
    assert all(t.count(m) == 1 for m in marks)
    assert set(P.STAGE_FIELDS) == {m[1:-2] for m in marks if m.startswith("{")}
    assert P.STAGE_ORDER == ("actuators", "attitude", "orbit", "space environment", "sensors",
                             "estimator", "task")


def _stage_calls(src: str, decl) -> list[str]:
    """The declaration's stage function calls in src, in order (one name per call)."""
    import re

    names = {getattr(decl, f) for f in P.STAGE_FIELDS}
    return [m.group(1) for m in re.finditer(r"\b(\w+)\(", src) if m.group(1) in names]


def test_simulator_step_is_generated_from_the_template():
    """simulator.sim_step runs the template's chunk function filled with the SIMULATOR
    declaration (the generated block of simulator.py is current), whose stage calls come in
    the template's order, the same as a task's: the step order exists once."""
    import inspect

    text = P.SIM_FILE.read_text()
    assert P.generate_simulator() in text and text.count(P.SIM_BEGIN) == 1
    assert P.pipeline_of("simulator") is P.SIMULATOR and not P.SIMULATOR.packed
    assert P.stages_of(S.SimArrays) is P.SIMULATOR
    with pytest.raises(TypeError, match="sim_step"):
        P.step_kernels(S.SimArrays)
    for f in P.STAGE_FIELDS:
        assert callable(getattr(S, getattr(P.SIMULATOR, f))), f
    by_pos = sorted(P.STAGE_FIELDS, key=lambda f: P.STEP_TEMPLATE.index("{" + f + "}("))
    steps = P.STEPS_FILE.read_text()
    for decl, src in ((P.SIMULATOR, inspect.getsource(S._simulator_lanes.py_func)),
                      (P.POINTING, steps.split("def _pointing_lanes")[1].split("def ")[0])):
        assert _stage_calls(src, decl) == [getattr(decl, f) for f in by_pos]
    assert "_simulator_lanes(" in inspect.getsource(S.sim_step.py_func)


def test_simulator_step_equals_the_hand_written_order_bit_for_bit():
    """The generated sim_step against the hand-written loop it replaced
    (tests/_sim_reference.py, the same per-lane functions in the old order), every input in
    use (control torque, wheel torques, thrust, propellant flow, all disturbances), 37
    spacecraft (two chunks), RK4 and RK4_EXACT_QUAT: states and environment bit-identical."""
    from tests._sim_reference import sim_step_reference
    from tests.sim_fingerprints import sim_case

    for method in (dynamics.RK4, dynamics.RK4_EXACT_QUAT):
        s1, o1, ok1, inputs = sim_case(37, method, steps=0, propagate=0)
        s2, o2, ok2, _ = sim_case(37, method, steps=0, propagate=0)
        for _ in range(25):
            S.sim_step(s1, *inputs, o1, ok1)
            sim_step_reference(s2, *inputs, o2, ok2)
        assert ok1.all() and ok2.all()
        for name, x1, x2 in zip(S.SimState._fields + S.EnvOutputs._fields, (*s1, *o1),
                                (*s2, *o2)):
            np.testing.assert_array_equal(x1, x2, err_msg=f"{name} (method {method})")


def test_simulator_refuses_more_wheels_than_its_scratch():
    """More wheels than MAX_WHEELS is refused by name (the step's scratch is on the stack)."""
    from tests.sim_fingerprints import sim_case

    st, out, ok, inputs = sim_case(1, dynamics.RK4, steps=0, propagate=0)
    w = S.MAX_WHEELS + 1
    st = st._replace(wheel_rate=np.zeros((1, w)))
    with pytest.raises(ValueError, match="MAX_WHEELS"):
        S.sim_step(st, *inputs[:3], np.zeros((1, w)), *inputs[4:], out, ok)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_every_task_is_its_declaration(task):
    """Every registered task has a declaration; the core builds that declaration's record
    class, and the record's class alone picks the step kernels (no shape test)."""
    decl = P.pipeline_of(task)
    core = BatchCore(resolve(task), 2)
    assert type(core._record) is decl.record
    assert P.stages_of(core._record) is decl
    serial, parallel = P.step_kernels(core._record)
    assert serial.__name__ == f"{task}_step" and parallel.__name__ == f"{task}_step_parallel"
    for f in (*P.STAGE_FIELDS, "first_samples"):
        assert callable(getattr(K, getattr(decl, f))), (task, f)


def test_mission_is_not_recognised_by_widths():
    """A record of the mission's class built over a pointing core's arrays (K = 0 coils, the
    pointing widths) still resolves to the mission's stages, and the pointing record to the
    pointing ones: the class decides, not the widths."""
    core = BatchCore(resolve("pointing"), 2)
    as_mission = R.MissionArrays(*core._record)
    assert P.stages_of(as_mission) is P.MISSION
    assert P.stages_of(core._record) is P.POINTING
    assert P.MISSION.task != P.POINTING.task and P.GROUND_TARGET.task != P.POINTING.task
    assert len({p.record for p in P.PIPELINES.values()}) == len(P.PIPELINES)
    with pytest.raises(TypeError, match="no step pipeline is registered for tuple"):
        P.stages_of(())
    with pytest.raises(ValueError, match="no step pipeline is declared for task 'nope'"):
        P.pipeline_of("nope")


def test_record_with_a_wrong_typed_field_is_refused_naming_it():
    """The record the pipeline takes refuses a field of the wrong kind, naming the field (a
    float32 obs would otherwise compile a second kernel; a wheel array of ints would be read
    as garbage)."""
    core = BatchCore(resolve("pointing"), 2)
    fields = dict(zip(core._record._fields, core._record))
    bad = dict(fields, tsat=fields["tsat"].astype(np.float64))
    with pytest.raises(RecordError, match=r"PointingArrays\.tsat: expected dtype bool"):
        make_record(R.PointingArrays, {"N": 2}, **bad)
    bad = dict(fields, state=tuple(fields["state"]))
    with pytest.raises(RecordError, match=r"PointingArrays\.state: expected a SimState"):
        make_record(R.PointingArrays, {"N": 2}, **bad)


def test_task_step_equals_the_simulator_torque_free():
    """Detumble with disturbances off, the coils commanded off and one substep per period:
    the pipeline's orbit, attitude and environment stages move the spacecraft as
    simulator.sim_step does from the same state (the same orbit RK4 of the period and the
    same coupled attitude RK4; only their held inputs differ, and no torque reads them here),
    so clock, orbit and attitude agree bit for bit; the field both evaluate at the new state
    agrees to the rounding of the chunk's IGRF synthesis (lanes at once vs one lane: a sum of
    ~200 terms in another order, |B| x 200 eps)."""
    spec = resolve("detumble", overrides={"task": {"physics_dt_s": 1.0, "control_period_s": 1.0,
                                                   "environment": {"disturbances": "none"}}})
    assert spec.n_substeps == 1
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
    for _ in range(20):
        core.step(np.zeros((n, core.act_dim)))
        S.sim_step(state, params, core.models, zero3, zero_w, zero3, zero,
                   spec.control_period_s, dynamics.RK4, out, ok)
    assert ok.all() and core.ok.all()
    for f in ("t_s", "r_i", "v_i", "q_bi", "omega_bi_b"):
        np.testing.assert_array_equal(getattr(core.state, f), getattr(state, f), err_msg=f)
    np.testing.assert_allclose(core.out.mag_b, out.mag_b, rtol=0,
                               atol=200 * EPS * np.abs(out.mag_b).max())
