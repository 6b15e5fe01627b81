"""The records a task's step kernel takes, and the lanes' random streams by name.

:class:`DetumbleArrays`, :class:`PointingArrays`, :class:`MissionArrays` and
:class:`GroundTargetArrays` hold every array
of a :class:`~cubesat_env.envs.core.BatchCore` that the compiled step, the first samples and
the reset kernels read or write (batch axis first; ``N`` lanes, ``R`` = N x star-tracker
heads rows of the head arrays). They are built by keyword through
:func:`cubesat_env._records.make_record`, which checks every field's class, dtype and axes
and names the field it refuses; the kernels read the fields by name. The class tells the
compiled step which task's stages it runs (``envs/pipeline.py``: one class per task, never a
shape test or a flag).

Streams: every lane owns ``n_streams(n_heads)`` xoshiro256** states (``BatchCore.rng``
(N, S, 4)), one per noise source, assigned here by name. The order is part of every seeded
trajectory: appending a stream keeps the others' draws, renumbering changes them all.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .. import simulator as S
from ..actuators.magnetorquers import MagnetorquerParams
from ..actuators.wheels import ReactionWheelParams
from ..sensors import FineSunParams, GyroParams, MagnetometerParams, StarTrackerParams
from ..sensors._common import SensorState
from ..sensors.gyro import GyroState

__all__ = ["STREAMS", "N_STREAMS", "DetumbleArrays", "PointingArrays", "MissionArrays",
           "GroundTargetArrays", "n_streams", "stream", "star_tracker_stream"]

#: per-lane noise streams by name, in their fixed order; star-tracker heads after the first
#: take the streams after these (:func:`star_tracker_stream`)
STREAMS = ("gyro", "magnetometer", "star_tracker", "fine_sun")
N_STREAMS = len(STREAMS)
STREAM_GYRO = STREAMS.index("gyro")
STREAM_MAGNETOMETER = STREAMS.index("magnetometer")
STREAM_STAR_TRACKER = STREAMS.index("star_tracker")
STREAM_FINE_SUN = STREAMS.index("fine_sun")


def stream(name: str) -> int:
    """Index of the named stream in a lane's streams; ValueError naming the allowed ones."""
    try:
        return STREAMS.index(name)
    except ValueError:
        raise ValueError(f"unknown noise stream {name!r}; allowed: {list(STREAMS)}") from None


def n_streams(n_heads: int) -> int:
    """Streams per lane with n_heads star-tracker heads (head 0 has its own named stream)."""
    return N_STREAMS + max(n_heads, 1) - 1


@njit(cache=True, inline="always")
def star_tracker_stream(h):
    """Stream of star-tracker head h: the named one for head 0, N_STREAMS + h - 1 after."""
    return STREAM_STAR_TRACKER if h == 0 else N_STREAMS + h - 1


_COMMON = {
    "state": S.SimState, "params": S.SpacecraftParams, "models": S.EnvModels,
    "out": S.EnvOutputs, "mtq": MagnetorquerParams, "m_coil": "f8[N,K]", "dipole_b": "f8[N,3]",
    "torque_b": "f8[N,3]", "current_a": "f8[N,K]", "power_w": "f8[N]", "gyro_p": GyroParams,
    "gyro_s": GyroState, "mtm_p": MagnetometerParams, "mtm_s": SensorState,
    "rng": "u8[N,S,4]", "gyro_out": "f8[N,3]", "gyro_valid": "b1[N]", "mtm_out": "f8[N,3]",
    "mtm_valid": "b1[N]", "q_hat": "f8[N,4]", "beta_hat": "f8[N,3]", "p_hat": "f8[N,6,6]",
    "est_work": "f8[N,E,6]", "q_start": "f8[N,4]", "task": "f8[N,T]", "tp": "f8[P]",
    "obs": "f4[N,O]", "reward": "f8[N]", "terminated": "b1[N]", "truncated": "b1[N]",
    "terms": "f8[N,3]", "ok": "b1[N]", "stats": "f8[N,2]", "inf": "f8[N,I]",
}


class DetumbleArrays(NamedTuple):
    """Everything the detumble step reads or writes (magnetorquers, gyro, magnetometer)."""

    state: S.SimState
    params: S.SpacecraftParams
    models: S.EnvModels
    out: S.EnvOutputs
    mtq: MagnetorquerParams
    m_coil: np.ndarray  # (N, K) coil dipoles [A m^2]
    dipole_b: np.ndarray  # (N, 3) period-mean dipole [A m^2]
    torque_b: np.ndarray  # (N, 3) coil torque [N m]
    current_a: np.ndarray  # (N, K) [A]
    power_w: np.ndarray  # (N,) actuator electrical power [W]
    gyro_p: GyroParams
    gyro_s: GyroState
    mtm_p: MagnetometerParams
    mtm_s: SensorState
    rng: np.ndarray  # (N, S, 4) uint64 noise streams (STREAMS)
    gyro_out: np.ndarray  # (N, 3) [rad/s]
    gyro_valid: np.ndarray  # (N,)
    mtm_out: np.ndarray  # (N, 3) [T]
    mtm_valid: np.ndarray  # (N,)
    q_hat: np.ndarray  # (N, 4) MEKF attitude
    beta_hat: np.ndarray  # (N, 3) MEKF gyro bias [rad/s]
    p_hat: np.ndarray  # (N, 6, 6) MEKF covariance
    est_work: np.ndarray  # (N, WORK_ROWS, 6) MEKF scratch
    q_start: np.ndarray  # (N, 4) attitude handed over at reset
    task: np.ndarray  # (N, TASK_SIZE) task state (kernels.T_*)
    tp: np.ndarray  # (TP_SIZE,) task parameters (kernels.TP_*)
    obs: np.ndarray  # (N, O) float32
    reward: np.ndarray  # (N,)
    terminated: np.ndarray  # (N,)
    truncated: np.ndarray  # (N,)
    terms: np.ndarray  # (N, 3) reward terms
    ok: np.ndarray  # (N,) physics finite
    stats: np.ndarray  # (N, 2) episode return, steps
    inf: np.ndarray  # (N, I) info rows (kernels.I_*)

    KINDS = _COMMON


class PointingArrays(NamedTuple):
    """Everything the pointing step reads or writes (wheels, gyro, star-tracker heads,
    magnetometer, fine sun sensor; coils with K = 0)."""

    state: S.SimState
    params: S.SpacecraftParams
    models: S.EnvModels
    out: S.EnvOutputs
    rw: ReactionWheelParams
    wheel_u_net: np.ndarray  # (N, W) net wheel torques [N m]
    wheel_u_motor: np.ndarray  # (N, W) motor torques [N m]
    tsat: np.ndarray  # (N, W) torque-saturated
    ssat: np.ndarray  # (N, W) speed-saturated
    power_w: np.ndarray
    mtq: MagnetorquerParams
    m_coil: np.ndarray
    dipole_b: np.ndarray
    torque_b: np.ndarray
    current_a: np.ndarray
    gyro_p: GyroParams
    gyro_s: GyroState
    st_p: StarTrackerParams  # R = N x heads rows: head h of lane k is row k H + h
    st_s: SensorState
    mtm_p: MagnetometerParams
    mtm_s: SensorState
    fs_p: FineSunParams
    fs_s: SensorState
    rng: np.ndarray
    gyro_out: np.ndarray
    gyro_valid: np.ndarray
    st_out: np.ndarray  # (R, 4) measured q_bi
    st_valid: np.ndarray  # (R,)
    mtm_out: np.ndarray
    mtm_valid: np.ndarray
    fs_out: np.ndarray  # (N, 5) [alpha, beta, u_b]
    fs_valid: np.ndarray  # (N,)
    q_hat: np.ndarray
    beta_hat: np.ndarray
    p_hat: np.ndarray
    est_work: np.ndarray
    st_cov: np.ndarray  # (R, 3, 3) star-tracker noise in body axes [rad^2]
    q_start: np.ndarray
    task: np.ndarray
    tp: np.ndarray
    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    terms: np.ndarray
    err_rad: np.ndarray  # (N,) true attitude error [rad]
    ok: np.ndarray
    stats: np.ndarray
    inf: np.ndarray

    KINDS = {**_COMMON, "rw": ReactionWheelParams, "wheel_u_net": "f8[N,W]",
             "wheel_u_motor": "f8[N,W]", "tsat": "b1[N,W]", "ssat": "b1[N,W]",
             "st_p": StarTrackerParams, "st_s": SensorState, "fs_p": FineSunParams,
             "fs_s": SensorState, "st_out": "f8[R,4]", "st_valid": "b1[R]",
             "fs_out": "f8[N,5]", "fs_valid": "b1[N]", "st_cov": "f8[R,3,3]",
             "err_rad": "f8[N]"}


class MissionArrays(PointingArrays):
    """The mission's arrays: the pointing ones with K > 0 coils (and the mission's extra
    observation and info columns)."""

    __slots__ = ()


class GroundTargetArrays(PointingArrays):
    """The ground target's arrays: the pointing ones (K = 0 coils), with its extra observation
    and info columns; its own class, so its step is compiled with its own task stage."""

    __slots__ = ()
