"""Named records between Python and the kernels (cubesat_env._records, envs/records.py): a
field of the wrong kind is refused with an error naming it; noise streams by name."""

from __future__ import annotations

import numpy as np
import pytest

from cubesat_env._records import RecordError, check_record, make_record
from cubesat_env.envs import records as R
from cubesat_env.envs.core import BatchCore
from cubesat_env.envs.spec import resolve


def _fields(core):
    return {f: getattr(core, f) for f in type(core._record)._fields}


@pytest.mark.parametrize("task,cls", [("detumble", R.DetumbleArrays),
                                      ("pointing", R.PointingArrays),
                                      ("mission", R.MissionArrays),
                                      ("ground_target", R.GroundTargetArrays)])
def test_core_builds_its_task_record(task, cls):
    core = BatchCore(resolve(task), 3)
    assert type(core._record) is cls  # the class names the task, not the array shapes
    assert check_record(core._record, N=3) is core._record
    for f, a in zip(cls._fields, core._record):
        # the record holds the core's own arrays (no copies); its obs is the kernel's columns
        # (obs_raw: Pointing's error features follow in Python, envs/error_terms.py)
        assert a is getattr(core, "obs_raw" if f == "obs" else f)


def test_wrong_dtype_is_refused_naming_the_field():
    core = BatchCore(resolve("pointing"), 2)
    f = _fields(core)
    f["obs"] = f["obs"].astype(np.float64)
    with pytest.raises(RecordError, match=r"PointingArrays\.obs: expected dtype float32"):
        make_record(R.PointingArrays, {"N": 2}, **f)


def test_swapped_arrays_are_refused():
    """Two float arrays swapped (what a positional list compiled silently): the axes do not
    fit their declared kinds."""
    core = BatchCore(resolve("pointing"), 2)
    f = _fields(core)
    f["q_hat"], f["beta_hat"] = f["beta_hat"], f["q_hat"]
    with pytest.raises(RecordError, match=r"PointingArrays\.q_hat: axis 1 has length 3"):
        make_record(R.PointingArrays, {"N": 2}, **f)
    f = _fields(core)
    f["gyro_valid"], f["err_rad"] = f["err_rad"], f["gyro_valid"]
    with pytest.raises(RecordError, match=r"gyro_valid: expected dtype bool"):
        make_record(R.PointingArrays, {"N": 2}, **f)


def test_lane_count_and_symbols_are_consistent():
    core = BatchCore(resolve("detumble"), 3)
    f = _fields(core)
    with pytest.raises(RecordError, match=r"DetumbleArrays\.m_coil: axis 0 has length 3, "
                                          r"expected N = 4"):
        make_record(R.DetumbleArrays, {"N": 4}, **f)
    f["current_a"] = np.zeros((3, f["m_coil"].shape[1] + 1))  # K differs from m_coil's
    with pytest.raises(RecordError, match=r"current_a: axis 1 .* expected K"):
        make_record(R.DetumbleArrays, {"N": 3}, **f)


def test_missing_unknown_and_nested_fields():
    core = BatchCore(resolve("detumble"), 2)
    f = _fields(core)
    del f["obs"]
    f["extra"] = np.zeros(2)
    with pytest.raises(RecordError, match=r"missing fields \['obs'\], unknown fields "
                                          r"\['extra'\]"):
        make_record(R.DetumbleArrays, **f)
    f = _fields(core)
    f["gyro_s"] = tuple(f["gyro_s"])  # a plain tuple is not the GyroState record
    with pytest.raises(RecordError, match=r"gyro_s: expected a GyroState, got tuple"):
        make_record(R.DetumbleArrays, **f)


def test_streams_by_name():
    assert R.STREAMS[R.stream("gyro")] == "gyro"
    assert R.stream("fine_sun") == R.STREAM_FINE_SUN
    with pytest.raises(ValueError, match=r"unknown noise stream 'sun'.*allowed"):
        R.stream("sun")
    heads = 4
    st = [R.star_tracker_stream.py_func(h) for h in range(heads)]
    assert st[0] == R.STREAM_STAR_TRACKER
    used = [R.stream(s) for s in R.STREAMS if s != "star_tracker"] + st
    assert sorted(used) == list(range(R.n_streams(heads)))  # every stream used exactly once
    core = BatchCore(resolve("pointing"), 2)
    assert core.rng.shape[1] == R.n_streams(core.n_heads)
