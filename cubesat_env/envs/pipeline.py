"""The step pipeline: one copy of the step order, shared by every task and the simulator.

One control period of a chunk of lanes runs these named stages, in this order, for every task
(:data:`STEP_TEMPLATE`); a task declares its stage functions (:class:`TaskStages`), everything
else is common:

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

Composition: the step of each task is :data:`STEP_TEMPLATE` with the names of its stage
functions (``kernels.py``) filled in, generated into ``_steps.py`` (``python -m
cubesat_env.envs.pipeline --write``; tests/test_pipeline.py checks the file is current), so
every task gets its own specialised, cached kernel with every stage inlined, without a
hand-written lane function, and no task is recognised from array shapes or flags: a task is
its declaration in :data:`PIPELINES`, whose record class (``records.py``) the core builds.
``simulator.sim_step`` runs the same template filled with :data:`SIMULATOR` (its record
``simulator.SimArrays`` passed as the argument; no actuators, sensors or task; its own orbit
stage with thrust, held inputs interpolated over the step and end-of-step environment),
generated into a marked block of ``simulator.py``; ``estimation/montecarlo.py`` steps it.
(Resolving the stage calls at compile time through numba overloads on the record class was
tried first: the kernel compiled but left the clock, rate and orbit unmoved.)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..simulator import SimArrays
from .records import DetumbleArrays, GroundTargetArrays, MissionArrays, PointingArrays

__all__ = ["PIPELINES", "SIMULATOR", "STAGE_FIELDS", "STAGE_ORDER", "STEP_TEMPLATE",
           "TASK_DRIVERS", "TaskStages", "first_samples", "generate", "generate_simulator",
           "pipeline_of", "stages_of", "step_kernels"]

#: the stages of a control period, in order (module docstring)
STAGE_ORDER = ("actuators", "attitude", "orbit", "space environment", "sensors", "estimator",
               "task")


class TaskStages(NamedTuple):
    """A step's declaration (a task's, or the simulator's): its arrays record class and the
    names of its stage functions, by stage (compiled, ``inline="always"``; a task's in
    ``kernels.py``, the simulator's in ``simulator.py``).

    record                                           the arrays record class (``records.py``)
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
                                                     start, first observation (called from
                                                     Python; "" for the simulator)
    constants(a) -> (n_sub, dt [s], period [s], coils, integration code)
    orbit(lo, hi, a, period, r_new, v_new, m_new)    stage 3 evaluated (before stage 2)
    held(n, a, k, n_sub, period, r1, v1, dipole, held, r_s, v_s)
                                                     the attitude RK4's stage inputs of
                                                     substep k (``coupled``'s held rows)
    commit(lo, hi, a, period, r_new, v_new, m_new)   stage 3 committed, stage 4
    packed                                           True: the step takes its record packed
                                                     (``_packed``; a task's, in _steps.py),
                                                     False: as the argument (the simulator's)
    """

    record: type
    commands: str
    actuators: str
    attitude_inputs: str
    actuators_end: str
    sensors: str
    estimator: str
    task: str
    first_samples: str
    constants: str = "step_constants"
    orbit: str = "orbit_stage"
    held: str = "held_inputs"
    commit: str = "commit_stage"
    packed: bool = True


#: the fields of a declaration that name a compiled stage function
STAGE_FIELDS = tuple(f for f in TaskStages._fields if f not in ("record", "first_samples",
                                                                 "packed"))

DETUMBLE = TaskStages(DetumbleArrays, "detumble_commands", "coils_substep",
                      "coils_attitude_inputs", "mean_dipole_end", "detumble_sensors_stage",
                      "detumble_estimator_stage", "detumble_task_stage",
                      "detumble_first_samples")
POINTING = TaskStages(PointingArrays, "pointing_commands", "wheels_substep",
                      "wheels_attitude_inputs", "no_actuators_end", "pointing_sensors_stage",
                      "pointing_estimator_stage", "pointing_task_stage",
                      "pointing_first_samples")
MISSION = TaskStages(MissionArrays, "pointing_commands", "wheels_coils_substep",
                     "wheels_coils_attitude_inputs", "mean_dipole_end", "mission_sensors_stage",
                     "pointing_estimator_stage", "mission_task_stage", "mission_first_samples")
GROUND_TARGET = TaskStages(GroundTargetArrays, "pointing_commands", "wheels_substep",
                           "wheels_attitude_inputs", "no_actuators_end",
                           "pointing_sensors_stage", "pointing_estimator_stage",
                           "ground_task_stage", "ground_first_samples")

#: the simulator's step (``simulator.sim_step``): no actuators, sensors or task; the caller's
#: control torque, wheel torques and thrust held over the step; the space environment of the
#: step's end evaluated with the orbit (stage 3) and interpolated over the step, and stored
#: as stage 4 (what the Monte Carlo's sensors read)
SIMULATOR = TaskStages(SimArrays, "sim_commands", "sim_actuators", "sim_attitude_inputs",
                       "sim_actuators_end", "sim_no_stage", "sim_no_stage", "sim_task", "",
                       constants="sim_constants", orbit="sim_orbit_stage",
                       held="sim_held_inputs", commit="sim_commit_stage", packed=False)

#: step name -> its declaration: the tasks (by their name in cubesat_env.tasks) and the
#: simulator
PIPELINES: dict[str, TaskStages] = {"detumble": DETUMBLE, "pointing": POINTING,
                                    "mission": MISSION, "ground_target": GROUND_TARGET,
                                    "simulator": SIMULATOR}
_BY_RECORD: dict[type, str] = {p.record: t for t, p in PIPELINES.items()}
if len(_BY_RECORD) != len(PIPELINES):
    raise ImportError("every task's pipeline must have its own arrays record class")

#: the one copy of the step order: the chunk function of a declaration (every task and the
#: simulator), with {name} and its stage functions' names filled in
STEP_TEMPLATE = '''

@njit(cache=True, _nrt=False)
def _{name}_lanes(lo, hi, action, {record_args}):
    """One control period of the {name} step for lanes lo..hi-1 (at most CHUNK_LANES),
    stage by stage (each stage's code stays hot in the instruction cache across the lanes);
    its {record} record {record_how}. Returns the number of non-finite lanes."""
    a = {record_of}
    state, params, models = a.state, a.params, a.models
    n_sub, dt, period, n_coils, method = {constants}(a)
    nw = state.wheel_rate.shape[1]
    r_new, v_new = stack_empty((CHUNK_LANES, 3)), stack_empty((CHUNK_LANES, 3))
    m_new, effort = stack_empty(CHUNK_LANES), stack_empty(CHUNK_LANES)
    cmd = stack_empty(MAX_COILS)[:n_coils]
    u_cmd = stack_empty(MAX_WHEELS)[:nw]
    no_torque = stack_zeros(MAX_WHEELS)[:nw]
    no_coils = stack_zeros(3)
    mag_b = stack_empty(3)
    dipole_sum = stack_empty(3)
    held = stack_empty((3, HELD_ROWS, 3))
    r_s, v_s = stack_empty(3), stack_empty(3)
    x, y = stack_empty(MAX_ATT_STATE)[:7 + nw], stack_empty(MAX_ATT_STATE)[:7 + nw]
    work = stack_empty((5, MAX_ATT_STATE))  # rows used up to 7 + nw
    # 3. orbit: evaluated first (stage 2 interpolates it), committed after stage 2
    {orbit}(lo, hi, a, period, r_new, v_new, m_new)
    # 1.-2. actuators and attitude in substeps, every torque evaluated in each RK4 stage
    for n in range(lo, hi):
        i = n - lo
        effort[i] = {commands}(n, a, action, cmd, u_cmd)
        energy = 0.0
        good = a.ok[n]
        dipole_sum[:] = 0.0
        for s_k in range(n_sub):
            energy = {actuators}(n, a, cmd, u_cmd, dt, mag_b, dipole_sum, energy)
            if good:
                coil_dipole, wheel_torque = {attitude_inputs}(n, a, no_coils, no_torque)
                {held}(
                    n, a, s_k, n_sub, period, r_new[i], v_new[i], coil_dipole, held, r_s, v_s)
                good = attitude_lane_step(n, state, params, models, held, wheel_torque, dt,
                                          method, x, y, work)
        a.ok[n] = good
        a.power_w[n] = energy / period
        {actuators_end}(n, a, dipole_sum, n_sub)
    # 3. orbit committed, 4. space environment at the new state
    {commit}(lo, hi, a, period, r_new, v_new, m_new)
    {sensors}(lo, hi, a)  # 5.
    {estimator}(lo, hi, a)  # 6.
    return {task}(lo, hi, a, effort)  # 7.
'''

#: the two drivers of a task's step (chunks of CHUNK_LANES lanes, serial or over the cores)
TASK_DRIVERS = '''

@njit(cache=True)
def {name}_step(action, table, layout):
    """Advance all lanes of the {name} task by one control period with normalised actions
    action (N, A); its arrays record packed in table under layout (one array to unbox per
    call). Returns the number of lanes whose physics went non-finite (kept at their last
    state), or -1 (nothing moved) if an action is not finite."""
    if not _finite(action):
        return -1
    n = action.shape[0]
    bad = 0
    for lo in range(0, n, CHUNK_LANES):
        bad += _{name}_lanes(lo, min(n, lo + CHUNK_LANES), action, table, layout)
    return bad


@njit(cache=True, parallel=True)
def {name}_step_parallel(action, table, layout):
    """:func:`{name}_step` with the chunks of CHUNK_LANES lanes spread over the cores."""
    if not _finite(action):
        return -1
    n = action.shape[0]
    n_chunks = (n + CHUNK_LANES - 1) // CHUNK_LANES
    bad = np.zeros(n_chunks, dtype=np.int64)
    for c in prange(n_chunks):
        lo = c * CHUNK_LANES
        bad[c] = _{name}_lanes(lo, min(n, lo + CHUNK_LANES), action, table, layout)
    return _count_bad(bad)  # after the loop: a prange reduction here costs ~8 ms per call
'''

_HEADER = '''"""The task steps, generated by :mod:`cubesat_env.envs.pipeline` from its
STEP_TEMPLATE and the tasks' declarations (PIPELINES). Do not edit: ``python -m
cubesat_env.envs.pipeline --write`` regenerates this file (tests/test_pipeline.py checks that
it is current)."""

from __future__ import annotations

import numpy as np
from numba import literally, njit, prange

from .._packed import unpack
from .._stack import stack_empty, stack_zeros
from ..coupled import HELD_ROWS
from ..simulator import attitude_lane_step
from .kernels import (
    CHUNK_LANES,
    MAX_ATT_STATE,
    MAX_COILS,
    MAX_WHEELS,
    _count_bad,
    _finite,
{imports})
'''

STEPS_FILE = Path(__file__).resolve().parent / "_steps.py"
SIM_FILE = Path(__file__).resolve().parent.parent / "simulator.py"
#: the markers around the simulator's generated chunk function in simulator.py
SIM_BEGIN = "# --- generated by envs/pipeline.py (STEP_TEMPLATE, SIMULATOR): do not edit ---"
SIM_END = "# --- end of the generated block ---"


def _fill(name: str, p: TaskStages) -> str:
    """:data:`STEP_TEMPLATE` filled with declaration p under name."""
    if p.packed:
        how = dict(record_args="table, layout", record_of="unpack(table, literally(layout))",
                   record_how="comes packed in table")
    else:
        how = dict(record_args="record", record_of="record", record_how="is the argument")
    return STEP_TEMPLATE.format(name=name, record=p.record.__name__,
                                **{f: getattr(p, f) for f in STAGE_FIELDS}, **how)


def generate() -> str:
    """The source of ``_steps.py``: :data:`STEP_TEMPLATE` and :data:`TASK_DRIVERS` for every
    task of :data:`PIPELINES`."""
    tasks = {t: p for t, p in PIPELINES.items() if p.packed}
    names = sorted({getattr(p, f) for p in tasks.values() for f in STAGE_FIELDS})
    src = _HEADER.replace("{imports}", "".join(f"    {nm},\n" for nm in names))
    for task, p in tasks.items():
        src += _fill(task, p) + TASK_DRIVERS.format(name=task)
    return src


def generate_simulator() -> str:
    """The generated block of ``simulator.py``: :data:`STEP_TEMPLATE` filled with
    :data:`SIMULATOR` (its chunk function ``_simulator_lanes``, which ``sim_step`` drives)."""
    return SIM_BEGIN + "\n" + _fill("simulator", SIMULATOR) + "\n\n" + SIM_END


def _with_simulator_block(text: str) -> str:
    """simulator.py's text with its generated block replaced by :func:`generate_simulator`."""
    try:
        i, j = text.index(SIM_BEGIN), text.index(SIM_END) + len(SIM_END)
    except ValueError:
        raise RuntimeError(f"{SIM_FILE} lost its generated-block markers") from None
    return text[:i] + generate_simulator() + text[j:]


def pipeline_of(task: str) -> TaskStages:
    """The step declaration of a task (by its name in the task registry)."""
    try:
        return PIPELINES[task]
    except KeyError:
        raise ValueError(f"no step pipeline is declared for task {task!r} (PIPELINES: "
                         f"{sorted(PIPELINES)})") from None


def stages_of(record) -> TaskStages:
    """The declaration whose record class is that of record (an instance or a class)."""
    cls = record if isinstance(record, type) else type(record)
    try:
        return PIPELINES[_BY_RECORD[cls]]
    except KeyError:
        raise TypeError(f"no step pipeline is registered for {cls.__name__} (records: "
                        f"{sorted(c.__name__ for c in _BY_RECORD)})") from None


def step_kernels(record):
    """(serial, parallel) step dispatchers of the task of record (``_steps.py``)."""
    from . import _steps

    decl = stages_of(record)
    if not decl.packed:
        raise TypeError(f"{decl.record.__name__} is the simulator's record: its step is "
                        "simulator.sim_step")
    task = _BY_RECORD[decl.record]
    return getattr(_steps, f"{task}_step"), getattr(_steps, f"{task}_step_parallel")


def first_samples(lanes: np.ndarray, record) -> None:
    """First readings, estimator start and first observation of freshly reset lanes (the
    task's ``first_samples`` stage)."""
    from . import kernels

    getattr(kernels, stages_of(record).first_samples)(lanes, record)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Generate the task steps (_steps.py) and the "
                                 "simulator's step (its block in simulator.py) from the step "
                                 "template and the declarations (PIPELINES).")
    ap.add_argument("--write", action="store_true",
                    help=f"write {STEPS_FILE.name} and {SIM_FILE.name}'s generated block")
    ap.add_argument("--check", action="store_true", help="exit 1 if either is not current")
    args = ap.parse_args(argv)
    src = generate()
    sim_text = SIM_FILE.read_text()
    sim_src = _with_simulator_block(sim_text)
    if args.write:
        STEPS_FILE.write_text(src)
        if sim_src != sim_text:
            SIM_FILE.write_text(sim_src)
        print(f"wrote {STEPS_FILE} and the generated block of {SIM_FILE}")
        return 0
    if args.check:
        good = True
        for path, want, have in ((STEPS_FILE, src, STEPS_FILE.is_file()
                                  and STEPS_FILE.read_text()), (SIM_FILE, sim_src, sim_text)):
            current = have == want
            good = good and current
            print(f"{path.name}: {'current' if current else 'STALE: run --write'}")
        return 0 if good else 1
    sys.stdout.write(src)
    return 0


if __name__ == "__main__":
    sys.exit(main())
