"""The step pipeline: one copy of the step order, shared by every task.

One control period of a chunk of lanes runs these named stages, in this order, for every task
(:func:`_lanes`); a task supplies its stage functions, everything else is common:

    1. actuators    action -> actuator commands and effort                  [task: commands]
    2. attitude     physics_dt_s substeps: the task's actuators (wheels, coils), then one
                    coupled RK4 attitude step with every torque in each RK4 stage (the orbit
                    Hermite-interpolated over the period, field, density and pressure held
                    from its start)        [task: actuators, attitude_inputs, actuators_end]
    3. orbit        one RK4 step of the period from its start state (force of the start,
                    rotated with the start attitude): evaluated before stage 2, which
                    interpolates it, and committed after it (the clock advances) [common]
    4. space env.   the environment at the new state: field (the chunk's lanes at once), Sun,
                    Moon, shadow, density, pressure, body-axes vectors, disturbances [common]
    5. sensors      the task's sensors at the new state                     [task: sensors]
    6. estimator    the task's MEKF updates                                 [task: estimator]
    7. task         target, observation, reward, episode end, info rows     [task: task]

A task is declared by a :class:`TaskStages` of compiled stage functions (``kernels.py``),
registered in :data:`PIPELINES` under its arrays record class (``records.py``); the stage
calls in :func:`_lanes` are resolved at compile time from the record's class (numba
``overload``), every stage inlined, so each task gets its own specialised kernel without a
hand-written lane function, and no task is recognised from array shapes. The step drivers
(:func:`step`, :func:`step_parallel`) and :func:`first_samples` serve every task.
``simulator.sim_step`` runs the same common stages (orbit, attitude RK4 with every torque in
each stage, environment) with its own held inputs (docs/architecture.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import literally, njit, prange, types
from numba.core.dispatcher import Dispatcher
from numba.extending import overload

from .._packed import unpack
from .._stack import stack_empty, stack_zeros
from ..coupled import HELD_ROWS
from ..simulator import attitude_lane_step
from . import kernels as K
from .kernels import CHUNK_LANES, MAX_ATT_STATE, MAX_COILS, MAX_WHEELS  # literal sizes
from .records import DetumbleArrays, MissionArrays, PointingArrays

__all__ = ["PIPELINES", "STAGE_ORDER", "TaskStages", "first_samples", "step", "step_parallel"]

#: the stages of a control period, in order (module docstring)
STAGE_ORDER = ("actuators", "attitude", "orbit", "space environment", "sensors", "estimator",
               "task")


class TaskStages(NamedTuple):
    """A task's stage functions (compiled, ``inline="always"``), by stage.

    commands(n, a, action, cmd, u_cmd) -> effort     action -> coil (K,) and wheel (W,)
                                                     commands of lane n
    actuators(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy) -> energy
                                                     one substep of the actuators
    attitude_inputs(n, a, no_coils, no_torque) -> (coil dipole (3,), wheel torques (W,))
                                                     what the attitude substep sees
    actuators_end(n, a, dipole_sum, n_sub)           after the substeps
    sensors(lo, hi, a), estimator(lo, hi, a)         stages 5 and 6
    task(lo, hi, a, effort) -> non-finite lanes      stage 7
    first_samples(lanes, a)                          after a reset: first readings, estimator
                                                     start, first observation (a dispatcher
                                                     called from Python)
    """

    commands: Dispatcher
    actuators: Dispatcher
    attitude_inputs: Dispatcher
    actuators_end: Dispatcher
    sensors: Dispatcher
    estimator: Dispatcher
    task: Dispatcher
    first_samples: Dispatcher


DETUMBLE = TaskStages(K.detumble_commands, K.coils_substep, K.coils_attitude_inputs,
                      K.mean_dipole_end, K.detumble_sensors_stage, K.detumble_estimator_stage,
                      K.detumble_task_stage, K.detumble_first_samples)
POINTING = TaskStages(K.pointing_commands, K.wheels_substep, K.wheels_attitude_inputs,
                      K.no_actuators_end, K.pointing_sensors_stage, K.pointing_estimator_stage,
                      K.pointing_task_stage, K.pointing_first_samples)
MISSION = TaskStages(K.pointing_commands, K.wheels_coils_substep,
                     K.wheels_coils_attitude_inputs, K.mean_dipole_end, K.mission_sensors_stage,
                     K.pointing_estimator_stage, K.mission_task_stage, K.mission_first_samples)

#: arrays record class -> the task's stages
PIPELINES: dict[type, TaskStages] = {DetumbleArrays: DETUMBLE, PointingArrays: POINTING,
                                     MissionArrays: MISSION}


def stages_of(record_type) -> TaskStages:
    """The stages registered for a record (an instance, its class or its numba type)."""
    cls = getattr(record_type, "instance_class", record_type)
    if not isinstance(cls, type):
        cls = type(cls)
    try:
        return PIPELINES[cls]
    except KeyError:
        raise TypeError(f"no step pipeline is registered for {cls.__name__} (PIPELINES: "
                        f"{sorted(c.__name__ for c in PIPELINES)})") from None


# stage calls resolved at compile time from the record's class ------------------------------
# Python stubs with the stages' exact signatures (numba binds an inlined overload's arguments
# by the stub's signature); their overloads are the task's stage functions.
def _commands(n, a, action, cmd, u_cmd):
    raise NotImplementedError("pipeline stages are only callable in compiled code")


def _actuators(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy):
    raise NotImplementedError("pipeline stages are only callable in compiled code")


def _attitude_inputs(n, a, no_coils, no_torque):
    raise NotImplementedError("pipeline stages are only callable in compiled code")


def _actuators_end(n, a, dipole_sum, n_sub):
    raise NotImplementedError("pipeline stages are only callable in compiled code")


def _sensors(lo, hi, a):
    raise NotImplementedError("pipeline stages are only callable in compiled code")


def _estimator(lo, hi, a):
    raise NotImplementedError("pipeline stages are only callable in compiled code")


def _task(lo, hi, a, effort):
    raise NotImplementedError("pipeline stages are only callable in compiled code")


def _record_arg(a):
    return isinstance(a, types.BaseNamedTuple) and a.instance_class in PIPELINES


@overload(_commands, inline="always")
def _ov_commands(n, a, action, cmd, u_cmd):
    if _record_arg(a):
        f = stages_of(a).commands
        return lambda n, a, action, cmd, u_cmd: f(n, a, action, cmd, u_cmd)


@overload(_actuators, inline="always")
def _ov_actuators(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy):
    if _record_arg(a):
        f = stages_of(a).actuators
        return (lambda n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy:
                f(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy))


@overload(_attitude_inputs, inline="always")
def _ov_attitude_inputs(n, a, no_coils, no_torque):
    if _record_arg(a):
        f = stages_of(a).attitude_inputs
        return lambda n, a, no_coils, no_torque: f(n, a, no_coils, no_torque)


@overload(_actuators_end, inline="always")
def _ov_actuators_end(n, a, dipole_sum, n_sub):
    if _record_arg(a):
        f = stages_of(a).actuators_end
        return lambda n, a, dipole_sum, n_sub: f(n, a, dipole_sum, n_sub)


@overload(_sensors, inline="always")
def _ov_sensors(lo, hi, a):
    if _record_arg(a):
        f = stages_of(a).sensors
        return lambda lo, hi, a: f(lo, hi, a)


@overload(_estimator, inline="always")
def _ov_estimator(lo, hi, a):
    if _record_arg(a):
        f = stages_of(a).estimator
        return lambda lo, hi, a: f(lo, hi, a)


@overload(_task, inline="always")
def _ov_task(lo, hi, a, effort):
    if _record_arg(a):
        f = stages_of(a).task
        return lambda lo, hi, a, effort: f(lo, hi, a, effort)


# the pipeline ----------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _attitude_stage(lo, hi, a, action, r_new, v_new, effort):
    """Stages 1-2 of lanes lo..hi-1: the task's commands, then n_sub substeps of the task's
    actuators and the coupled attitude RK4 (inputs held from the period's start, the orbit
    Hermite-interpolated to r_new, v_new (hi - lo, 3)); power_w and ok per lane; effort
    (hi - lo,) out."""
    state, params, models, out, tp = a.state, a.params, a.models, a.out, a.tp
    n_sub = int(tp[K.TP_NSUB])
    dt = tp[K.TP_DT]
    period = tp[K.TP_PERIOD]
    nw = state.wheel_rate.shape[1]
    cmd = stack_empty(MAX_COILS)[:a.m_coil.shape[1]]
    u_cmd = stack_empty(MAX_WHEELS)[:nw]
    no_torque = stack_zeros(MAX_WHEELS)[:nw]
    no_coils = stack_zeros(3)
    mag_b = stack_empty(3)
    dipole_sum = stack_empty(3)
    held = stack_empty((3, HELD_ROWS, 3))
    r_s, v_s = stack_empty(3), stack_empty(3)
    x, y = stack_empty(MAX_ATT_STATE)[:7 + nw], stack_empty(MAX_ATT_STATE)[:7 + nw]
    work = stack_empty((5, MAX_ATT_STATE))  # rows used up to 7 + nw
    for n in range(lo, hi):
        i = n - lo
        effort[i] = _commands(n, a, action, cmd, u_cmd)
        energy = 0.0
        good = a.ok[n]
        dipole_sum[:] = 0.0
        for s_k in range(n_sub):
            energy = _actuators(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy)
            if good:
                coil_dipole, wheel_torque = _attitude_inputs(n, a, no_coils, no_torque)
                K._held_substep(n, s_k, n_sub, period, state, params, models, out, r_new[i],
                                v_new[i], coil_dipole, held, r_s, v_s)
                good = attitude_lane_step(n, state, params, models, held, wheel_torque, dt, 0,
                                          x, y, work)
        a.ok[n] = good
        a.power_w[n] = energy / period
        _actuators_end(n, a, dipole_sum, n_sub)


@njit(cache=True, _nrt=False)
def _lanes(lo, hi, action, table, layout):
    """One control period of lanes lo..hi-1 (at most CHUNK_LANES), stage by stage (each
    stage's code stays hot in the instruction cache across the lanes); the task's arrays
    record comes packed in table (:func:`cubesat_env._packed.pack`). Returns the number of
    non-finite lanes."""
    a = unpack(table, literally(layout))
    period = a.tp[K.TP_PERIOD]
    r_new, v_new = stack_empty((CHUNK_LANES, 3)), stack_empty((CHUNK_LANES, 3))
    m_new, effort = stack_empty(CHUNK_LANES), stack_empty(CHUNK_LANES)
    # 3 (evaluated first: stage 2 interpolates it; committed at 4)
    K._orbit_stage(lo, hi, a.state, a.params, a.models, a.out, period, a.ok, r_new, v_new,
                   m_new)
    _attitude_stage(lo, hi, a, action, r_new, v_new, effort)  # 1 and 2
    K._commit_stage(lo, hi, a.state, a.params, a.models, a.out, period, a.ok, r_new, v_new,
                    m_new)  # 3 committed, 4
    _sensors(lo, hi, a)  # 5
    _estimator(lo, hi, a)  # 6
    return _task(lo, hi, a, effort)  # 7


@njit(cache=True, inline="always")
def _finite(action):
    for v in action.flat:
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True)
def step(action, table, layout):
    """Advance all lanes by one control period with normalised actions action (N, A) (the
    task's actuators); its arrays record packed in table under layout (one array to unbox
    per call). Returns the number of lanes whose physics went non-finite (kept at their last
    state), or -1 (nothing moved) if an action is not finite."""
    if not _finite(action):
        return -1
    n = action.shape[0]
    bad = 0
    for lo in range(0, n, CHUNK_LANES):
        bad += _lanes(lo, min(n, lo + CHUNK_LANES), action, table, layout)
    return bad


@njit(cache=True, parallel=True)
def step_parallel(action, table, layout):
    """:func:`step` with the chunks of CHUNK_LANES lanes spread over the cores."""
    if not _finite(action):
        return -1
    n = action.shape[0]
    n_chunks = (n + CHUNK_LANES - 1) // CHUNK_LANES
    bad = np.zeros(n_chunks, dtype=np.int64)
    for c in prange(n_chunks):
        lo = c * CHUNK_LANES
        bad[c] = _lanes(lo, min(n, lo + CHUNK_LANES), action, table, layout)
    total = 0  # after the loop: a prange reduction here costs ~8 ms per call
    for b in bad:
        total += b
    return total


def first_samples(lanes: np.ndarray, record) -> None:
    """First readings, estimator start and first observation of freshly reset lanes (the
    task's ``first_samples`` stage)."""
    stages_of(record).first_samples(lanes, record)
