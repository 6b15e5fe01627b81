"""Validation of ``reset(options=...)``: every option is checked, and normalised, before the
env changes, so a refused reset (ValueError naming the option) leaves the env as it was.

Rules (docs/environment.md, "Reset options"):

* ``q_bi``, ``q_ri``: 4 finite numbers, scalar first. A quaternion with
  ``| |q| - 1 | <= UNIT_QUAT_TOL`` (1e-3: what rounding to four decimals, or float32 storage,
  leaves) is normalised; any other norm, zero included, is refused (it is not a typed-in unit
  quaternion, and normalising it would silently pick an attitude the user did not write).
* ``omega_bi_b``: 3 finite numbers [rad/s], ``|omega| <= MAX_TURN_PER_STEP_RAD / physics_dt_s``
  (the RK4 physics step must resolve the rotation: at most a quarter turn per step).
* ``wheel_rate_rad_s``: one finite number per wheel, ``|w_j| <= max_speed_rad_s_j``.
* ``r_i`` [m], ``v_i`` [m/s]: 3 finite numbers each; ``R_E + MIN_ALTITUDE_M <= |r_i| <=
  MAX_RADIUS_M``, and the trajectory (with the drawn partner when only one is given) is a bound
  orbit whose perigee radius is at least ``R_E + MIN_ALTITUDE_M`` (``check_orbit``).
* ``epoch_jd_utc``: a finite number; the whole episode ``[epoch, epoch + max_episode_s]`` lies in
  the models' common validity ``[SIM_JD_UTC_MIN, SIM_JD_UTC_MAX)`` (2000-01-01 .. 2030-01-01
  UTC: IGRF-14's, inside the ephemerides' 1800-2050), the same rule as the orbit config's.
* ``target``: one of ``TARGET_KINDS``; ``q_ri`` only for the inertial target (the nadir and sun
  targets follow the geometry). Both only in the pointing and mission tasks; the ground-target
  task takes ``target="ground"`` only.
* ``site_lla`` (ground target only): the site's geodetic latitude [rad] in [-pi/2, pi/2],
  longitude [rad] and height [m] in [-500, 9000] (instead of the drawn one).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..constants import MU_EARTH_M3_S2, WGS84_A_M
from ..rotations import quat_normalize
from .spec import (
    MAX_TURN_PER_STEP_RAD,
    MIN_ALTITUDE_M,
    SIM_JD_UTC_MAX,
    SIM_JD_UTC_MIN,
    TARGET_KINDS,
    TaskConfig,
)

#: | |q| - 1 | up to which a quaternion option is normalised (beyond it: refused).
UNIT_QUAT_TOL = 1e-3
#: Largest |r_i| of a reset option [m] (about 16 Earth radii; there the Moon's and the Sun's
#: tidal accelerations, which the models neglect, stay below 1e-3 of the Earth's gravity).
MAX_RADIUS_M = 1.0e8
#: The keys every task accepts, and those only the pointing and mission tasks accept.
COMMON_KEYS = ("q_bi", "omega_bi_b", "wheel_rate_rad_s", "r_i", "v_i", "epoch_jd_utc")
POINTING_KEYS = ("target", "q_ri")
GROUND_KEYS = ("target", "site_lla")


def _numbers(key: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A float64 copy of real numbers of ``shape``; ValueError naming the option otherwise."""
    try:
        a = np.array(value)
    except (TypeError, ValueError):
        a = None
    if a is None or a.dtype.kind not in "iuf" or a.shape != shape:
        raise ValueError(f"reset options: {key} must be {shape[0] if shape else 1} real "
                         f"number(s), got {value!r}")
    a = a.astype(np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"reset options: {key} must be finite, got {a.tolist()}")
    return a


def _quaternion(key: str, value: Any) -> np.ndarray:
    q = _numbers(key, value, (4,))
    norm = math.sqrt(float(q @ q))
    if abs(norm - 1.0) > UNIT_QUAT_TOL:
        raise ValueError(f"reset options: {key} = {q.tolist()} has norm {norm:.6g}: a unit "
                         f"quaternion (scalar first) is required (norms within "
                         f"{UNIT_QUAT_TOL:g} of 1 are normalised; zero is no rotation)")
    return quat_normalize(q)


def check_orbit(r: np.ndarray, v: np.ndarray, what: str) -> None:
    """ValueError unless (r_i, v_i) is a bound orbit with its perigee radius at least
    R_E + MIN_ALTITUDE_M (radial or escaping trajectories, and ones that re-enter, refused)."""
    rn = float(np.linalg.norm(r))
    energy = 0.5 * float(v @ v) - MU_EARTH_M3_S2 / rn
    h = np.cross(r, v)
    floor = WGS84_A_M + MIN_ALTITUDE_M
    if energy >= 0.0:
        raise ValueError(f"reset options: {what}: |v_i| = {np.linalg.norm(v):.6g} m/s reaches "
                         f"the escape speed {math.sqrt(2 * MU_EARTH_M3_S2 / rn):.6g} m/s at "
                         f"|r_i| = {rn:.6g} m (an unbound trajectory)")
    a = -MU_EARTH_M3_S2 / (2.0 * energy)
    ecc = math.sqrt(max(0.0, 1.0 - float(h @ h) / (MU_EARTH_M3_S2 * a)))
    r_p = a * (1.0 - ecc)
    if r_p < floor:
        raise ValueError(f"reset options: {what}: the orbit's perigee radius {r_p:.6g} m is "
                         f"below R_E + {MIN_ALTITUDE_M / 1e3:g} km = {floor:.6g} m (it "
                         "re-enters or hits the Earth)")


def check_reset_options(spec: TaskConfig, options: Any) -> dict[str, Any]:
    """The validated, normalised options (a new dict of float64 arrays, floats and strings).

    ValueError naming the option for an unknown key, a wrong type or shape, a non-finite value
    or a value outside the rules of the module docstring. The orbit pair check of a single
    ``r_i`` or ``v_i`` needs the drawn partner: the caller runs :func:`check_orbit`."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
    pointing = spec.task in ("pointing", "mission")
    ground = spec.task == "ground_target"
    allowed = COMMON_KEYS + (POINTING_KEYS if pointing else GROUND_KEYS if ground else ())
    unknown = sorted(set(map(str, options)) - set(allowed))
    if unknown:
        extra = "" if pointing else f" ({list(POINTING_KEYS)}: pointing and mission only)"
        raise ValueError(f"reset options: unknown key(s) {unknown}; allowed: {sorted(allowed)}"
                         + extra)
    out: dict[str, Any] = {}
    if "q_bi" in options:
        out["q_bi"] = _quaternion("q_bi", options["q_bi"])
    if "omega_bi_b" in options:
        w = _numbers("omega_bi_b", options["omega_bi_b"], (3,))
        w_max = MAX_TURN_PER_STEP_RAD / spec.physics_dt_s
        if float(np.linalg.norm(w)) > w_max:
            raise ValueError(f"reset options: omega_bi_b: |omega| = {np.linalg.norm(w):.6g} "
                             f"rad/s outside the allowed range [0, {w_max:.6g}] rad/s (a "
                             f"quarter turn per physics step of {spec.physics_dt_s:g} s)")
        out["omega_bi_b"] = w
    if "wheel_rate_rad_s" in options:
        wheels = spec.spacecraft.wheels
        w_lim = (np.zeros(0) if wheels is None
                 else np.asarray(wheels.max_speed_rad_s, dtype=np.float64))
        w = _numbers("wheel_rate_rad_s", options["wheel_rate_rad_s"], w_lim.shape)
        bad = np.flatnonzero(np.abs(w) > w_lim)
        if bad.size:
            j = int(bad[0])
            raise ValueError(f"reset options: wheel_rate_rad_s[{j}] = {w[j]:g} outside the "
                             f"allowed range [-{w_lim[j]:g}, {w_lim[j]:g}] rad/s (the wheel's "
                             "speed limit)")
        out["wheel_rate_rad_s"] = w
    if "r_i" in options:
        r = _numbers("r_i", options["r_i"], (3,))
        rn = float(np.linalg.norm(r))
        lo = WGS84_A_M + MIN_ALTITUDE_M
        if not lo <= rn <= MAX_RADIUS_M:
            raise ValueError(f"reset options: r_i: |r_i| = {rn:.6g} m outside the allowed "
                             f"range [{lo:.6g}, {MAX_RADIUS_M:g}] m (R_E + "
                             f"{MIN_ALTITUDE_M / 1e3:g} km .. about 16 Earth radii)")
        out["r_i"] = r
    if "v_i" in options:
        out["v_i"] = _numbers("v_i", options["v_i"], (3,))
    if "r_i" in out and "v_i" in out:
        check_orbit(out["r_i"], out["v_i"], "r_i, v_i")
    if "epoch_jd_utc" in options:
        jd = float(_numbers("epoch_jd_utc", options["epoch_jd_utc"], ()))
        hi = SIM_JD_UTC_MAX - spec.max_episode_s / 86400.0
        if not SIM_JD_UTC_MIN <= jd < hi:
            raise ValueError(f"reset options: epoch_jd_utc = {jd!r} outside the allowed range "
                             f"[{SIM_JD_UTC_MIN}, {hi}) (the episode of {spec.max_episode_s:g} s"
                             " must end before 2030-01-01 UTC, the field and ephemeris models' "
                             "common validity from 2000-01-01)")
        out["epoch_jd_utc"] = jd
    if "target" in options:
        kind = options["target"]
        kinds = ("ground",) if ground else TARGET_KINDS
        if not isinstance(kind, str) or kind not in kinds:
            raise ValueError(f"reset options: target {kind!r} not one of {kinds}")
        out["target"] = kind
    if "site_lla" in options:
        lla = _numbers("site_lla", options["site_lla"], (3,))
        if abs(lla[0]) > math.pi / 2 or not -500.0 <= lla[2] <= 9000.0:
            raise ValueError(f"reset options: site_lla = {lla.tolist()}: latitude [rad] must "
                             "be in [-pi/2, pi/2] and height [m] in [-500, 9000]")
        out["site_lla"] = lla
    if "q_ri" in options:
        out["q_ri"] = _quaternion("q_ri", options["q_ri"])
        kind = out.get("target", spec.targets[0] if len(set(spec.targets)) == 1 else None)
        if kind != "inertial":
            raise ValueError("reset options: q_ri sets the inertial target only; give "
                             "target='inertial' with it (the nadir and sun targets follow the "
                             f"geometry; this task draws from {list(spec.targets)})")
    return out
