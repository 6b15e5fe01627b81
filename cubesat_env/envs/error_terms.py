"""The pointing tasks' error-shaping terms: a reward term sharp near zero error and amplified,
clipped error fields in the observation (task keys ``reward_log_error_*`` and ``obs_*``).

Both are functions of what the compiled step already produced (the true error angle, the
observed error quaternion and rate error), applied by :class:`.core.BatchCore` after each
step and reset, for all lanes at once. The dense error term of the kernel (``-err / pi``) is
nearly flat below a degree, and the observation's error quaternion is ~1e-3 there, so a
learner sees neither the reward nor the state of the sub-0.1 deg regime; these terms make
both visible (issue 18's pilot: 31 of 32 seeds settled with both, 0 with the features alone).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Observation fields the error features add: clipped amplified q_v (3), then rate error (3).
N_FEATURES = 6


def log_error_term(err_rad: np.ndarray, weight: float, floor_deg: float, period_s: float,
                   out: np.ndarray) -> None:
    """The log-error reward term of each lane into ``out`` (N,):
    ``-weight x log10(err_deg + floor_deg) x period_s / 10``.

    err_rad (N,) true pointing error [rad]; weight [-] (``reward_log_error_weight``);
    floor_deg [deg] (``reward_log_error_floor_deg``, > 0: bounds the term at zero error by
    ``-weight log10(floor_deg) period / 10``); period_s the control period [s] (the
    ``period / 10`` scaling of the task's other terms, so the return per simulated second does
    not depend on the control period). With weight 0 the term is exactly 0."""
    if weight == 0.0:
        out[:] = 0.0
        return
    np.multiply(np.log10(np.degrees(err_rad) + floor_deg), -weight * period_s / 10.0, out=out)


def error_features(obs_raw: np.ndarray, attitude_gain: float, rate_gain_s_deg: float,
                   rate_scale_deg_s: float, out: np.ndarray) -> None:
    """The error feature fields into ``out`` (N, 6) from the pointing observation ``obs_raw``
    (N, >= 7; columns 1..3 the error quaternion's vector part q_v, 4..6 the rate error over
    ``rate_scale_deg_s``): ``clip(attitude_gain x q_v, -1, 1)`` (3) and
    ``clip(rate_gain_s_deg x rate_error_deg_s, -1, 1)`` (3), in the observation's dtype.

    attitude_gain [-] (``obs_attitude_error_gain``; 200 saturates at q_v = 0.005, about
    0.57 deg about one axis); rate_gain_s_deg [s/deg] (``obs_rate_error_gain_s_deg``; 10
    saturates at 0.1 deg/s)."""
    np.clip(obs_raw[:, 1:4] * np.float32(attitude_gain), -1.0, 1.0, out=out[:, 0:3])
    np.clip(obs_raw[:, 4:7] * np.float32(rate_gain_s_deg * rate_scale_deg_s), -1.0, 1.0,
            out=out[:, 3:6])


@njit(cache=True, nogil=True)
def observation_with_features_k(obs_raw, attitude_gain, rate_gain, obs):
    """Every lane's observation row obs (N, >= D + 6) float32: the kernel's row obs_raw
    (N, D) float32 copied into its first D columns, the error features after it, as
    :func:`error_features` computes them with rate_gain = rate_gain_s_deg x rate_scale_deg_s
    (attitude_gain, rate_gain float32; the same float32 products and clips, bit for bit). One
    compiled pass: at one lane the seven numpy calls of the other path cost ~15 us a step."""
    n, d = obs_raw.shape
    for i in range(n):
        for j in range(d):
            obs[i, j] = obs_raw[i, j]
        for j in range(3):
            a = obs_raw[i, 1 + j] * attitude_gain
            obs[i, d + j] = -1.0 if a < -1.0 else (1.0 if a > 1.0 else a)
            w = obs_raw[i, 4 + j] * rate_gain
            obs[i, d + 3 + j] = -1.0 if w < -1.0 else (1.0 if w > 1.0 else w)


@njit(cache=True, nogil=True)
def add_log_error_k(err_rad, ok, scale, floor_deg, out, reward, stats):
    """The log-error term of every lane after a step, as :func:`log_error_term` computes it
    with scale = -weight x period_s / 10 (0 where ok is False: non-finite physics), into out
    (N,), added to reward (N,) and to the episode return stats[:, 0]; err_rad (N,) [rad]. One
    compiled pass (degrees as x (180 / pi), numpy's np.degrees; log10 the C library's)."""
    for i in range(err_rad.shape[0]):
        v = math.log10(err_rad[i] * (180.0 / math.pi) + floor_deg) * scale if ok[i] else 0.0
        out[i] = v
        reward[i] += v
        stats[i, 0] += v
