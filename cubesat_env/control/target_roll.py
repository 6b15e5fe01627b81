"""Star-tracker-aware roll of an inertial pointing target (yaw steering at the target).

An inertial target fixes where the boresight, body +z (the axis the nadir and sun targets also
point), looks; its roll about that axis is free. Drawn uniformly (``task.target_roll:
"random"``), about one attitude in nine puts every star-tracker head into the Sun, Moon or
Earth exclusion (the 3U's heads, 65 deg from -z toward +-y, both see the Earth when +z looks
away from it): the estimator then has no fix at the target and no controller holds 0.1 deg.
``"star_tracker_clear"`` keeps the drawn attitude when a head is clear over the whole episode,
and otherwise turns it about body +z by the smallest multiple of ``ROLL_STEP_DEG`` (tried
+step, -step, +2 step, ...) that keeps at least one head clear, with ``CLEAR_MARGIN_DEG`` added
to every exclusion cone, at the samples ``t = 0, SAMPLE_S, ..., max_episode_s`` of the
two-body orbit (J2 moves the line of sight by < 0.1 deg in 600 s); no roll clearing every
sample: the one clearing the most. The roll is thus the drawn one, from the lane's random
stream, whenever it is already clear (those episodes are unchanged), and the draw consumes no
further random numbers.

The geometry is that of :func:`cubesat_env.sensors.star_tracker.star_tracker_blinded_k` (the
same cones, the Earth's limb angle asin(R_E / |r|)). Roll convention: dcm_r'i = R_z(psi)
dcm_ri with R_z(psi) = [[c, s, 0], [-s, c, 0], [0, 0, 1]], so the inertial direction of body +z
is unchanged.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .._stack import stack_empty
from ..constants import DAY_S, MU_EARTH_M3_S2, R_EARTH_EQ_M
from ..ephemeris import moon_position_i, sun_position_i
from ..orbit import kepler_propagate_k
from ..rotations import dcm_to_quat_k, quat_to_dcm_k
from ..tasks.pointing import TARGET_ROLLS  # the task key target_roll's values

__all__ = ["CLEAR_MARGIN_DEG", "ROLL_STEP_DEG", "SAMPLE_S", "TARGET_ROLLS", "clear_samples_k",
           "roll_target_k", "star_tracker_clear_roll"]

ROLL_STEP_DEG = 5.0  #: the roll search's step [deg]
CLEAR_MARGIN_DEG = 2.0  #: added to every exclusion cone [deg] (pointing error, J2, the Moon)
SAMPLE_S = 20.0  #: the episode's sample spacing [s]


@njit(cache=True)
def roll_target_k(q_ri, psi_rad, out):
    """q_r'i (4,) of R' = R turned by psi_rad [rad] about its +z: dcm_r'i = R_z(psi) dcm_ri."""
    d = stack_empty((3, 3))
    quat_to_dcm_k(q_ri, d)
    c, s = math.cos(psi_rad), math.sin(psi_rad)
    e = stack_empty((3, 3))
    for j in range(3):
        e[0, j] = c * d[0, j] + s * d[1, j]
        e[1, j] = -s * d[0, j] + c * d[1, j]
        e[2, j] = d[2, j]
    dcm_to_quat_k(e, out)


@njit(cache=True)
def _inside_k(a, d, cos_cone):
    ad = a[0] * d[0] + a[1] * d[1] + a[2] * d[2]
    return ad > math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2) * math.sqrt(
        d[0] ** 2 + d[1] ** 2 + d[2] ** 2) * cos_cone


@njit(cache=True)
def clear_samples_k(q_ri, r_t, sun_t, moon_t, dcm_sb, cones_rad):
    """Number of samples t at which at least one head is clear with the body at q_ri (4,):
    r_t, sun_t, moon_t (T, 3) [m] ECI (geocentric Sun and Moon); dcm_sb (H, 3, 3); cones_rad
    (H, 3) the Sun, Moon and Earth-limb cones [rad] (margin included)."""
    dcm = stack_empty((3, 3))
    quat_to_dcm_k(q_ri, dcm)
    bore = stack_empty(3)
    d = stack_empty(3)
    n_clear = 0
    for t in range(r_t.shape[0]):
        rn = math.sqrt(r_t[t, 0] ** 2 + r_t[t, 1] ** 2 + r_t[t, 2] ** 2)
        rho = math.asin(min(1.0, R_EARTH_EQ_M / rn))
        for h in range(dcm_sb.shape[0]):
            for j in range(3):  # the boresight in ECI: dcm_bi^T dcm_sb^T e_z
                bore[j] = (dcm[0, j] * dcm_sb[h, 2, 0] + dcm[1, j] * dcm_sb[h, 2, 1]
                           + dcm[2, j] * dcm_sb[h, 2, 2])
            for j in range(3):
                d[j] = sun_t[t, j] - r_t[t, j]
            if _inside_k(bore, d, math.cos(cones_rad[h, 0])):
                continue
            for j in range(3):
                d[j] = moon_t[t, j] - r_t[t, j]
            if _inside_k(bore, d, math.cos(cones_rad[h, 1])):
                continue
            for j in range(3):
                d[j] = -r_t[t, j]
            earth = cones_rad[h, 2] + rho
            if earth >= math.pi or _inside_k(bore, d, math.cos(earth)):
                continue
            n_clear += 1
            break
    return n_clear


@njit(cache=True)
def _best_roll_k(q_ri, r_t, sun_t, moon_t, dcm_sb, cones_rad, step_rad, out):
    """The smallest roll (0, +step, -step, ...) clearing every sample, else the one clearing
    the most (the smaller roll on ties): q into out, returns the roll [rad]."""
    n_t = r_t.shape[0]
    n_steps = int(math.floor(math.pi / step_rad + 1e-9))
    q = stack_empty(4)
    best, best_psi = -1, 0.0
    for i in range(2 * n_steps + 1):
        k = (i + 1) // 2
        psi = k * step_rad if i % 2 == 1 else -k * step_rad
        if k * step_rad >= math.pi - 1e-9 and i % 2 == 0 and i > 0:
            continue  # +pi and -pi are one roll
        if i == 0:  # the drawn attitude itself, bit for bit
            for j in range(4):
                q[j] = q_ri[j]
        else:
            roll_target_k(q_ri, psi, q)
        n = clear_samples_k(q, r_t, sun_t, moon_t, dcm_sb, cones_rad)
        if n > best:
            best, best_psi = n, psi
            for j in range(4):
                out[j] = q[j]
            if n == n_t:
                break
    return best_psi


def star_tracker_clear_roll(q_ri: NDArray[np.float64], r_i: NDArray[np.float64],
                            v_i: NDArray[np.float64], epoch_jd_utc: float, duration_s: float,
                            dcm_sb: NDArray[np.float64], cones_rad: NDArray[np.float64],
                            margin_deg: float = CLEAR_MARGIN_DEG,
                            step_deg: float = ROLL_STEP_DEG,
                            sample_s: float = SAMPLE_S) -> tuple[NDArray[np.float64], float]:
    """(q_ri (4,), roll [rad]): the inertial target q_ri (4,) turned about its +z so that a
    head stays clear over [0, duration_s] (module docstring). r_i, v_i (3,) [m, m/s] ECI at
    t = 0, epoch_jd_utc [JD UTC]; dcm_sb (H, 3, 3) the heads' mountings; cones_rad (H, 3) their
    Sun, Moon and Earth-limb cones [rad] (each the max of the exclusion and the FOV
    half-angle)."""
    times = np.arange(0.0, duration_s + 1e-9, min(sample_s, duration_s) or 1.0)
    r_t = np.empty((times.size, 3))
    v = np.empty(3)
    for i, t in enumerate(times):
        kepler_propagate_k(np.asarray(r_i, float), np.asarray(v_i, float), float(t),
                           MU_EARTH_M3_S2, r_t[i], v)
    jd = epoch_jd_utc + times / DAY_S
    cones = np.minimum(np.asarray(cones_rad, float) + math.radians(margin_deg), math.pi)
    q = np.asarray(q_ri, float).copy()
    psi = _best_roll_k(np.asarray(q_ri, float), r_t, sun_position_i(jd), moon_position_i(jd),
                       np.ascontiguousarray(dcm_sb, float), cones, math.radians(step_deg), q)
    return q, psi
