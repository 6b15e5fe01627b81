"""Orbit mechanics: Kepler's equation, classical elements, gravity, batched RK4 translation.

Frames and units
----------------
SI throughout. ``r_i``, ``v_i``, ``a_i`` are position [m], velocity [m/s] and acceleration
[m/s^2] in ECI, whose z axis is the Earth's spin axis (the zonal gravity models assume it).
Batched state of N spacecraft, batch axis first: ``r_i (N, 3)``, ``v_i (N, 3)``,
``mass_kg (N,)``.

Layers
------
* Element kernels (suffix ``_k``) are ``numba.njit(cache=True)`` functions on one element; a
  vector result is written into ``out`` (which must not alias the inputs). They use only
  float64 scalars and arrays, so the compiled simulation step can call them.
* Batched kernels (``accel_total``, ``orbit_rk4_step``, ``orbit_rk4_propagate``) are njit
  loops ``for n in range(N)`` over the kernels, writing into caller-provided out arrays.
* Public conversion functions (``elements_to_state``, ``state_to_elements``,
  ``solve_kepler``, ...) are numba gufuncs/ufuncs over the kernels and broadcast over any
  leading axes. They validate their inputs and raise ``ValueError``; the kernels do not
  raise: an invalid input (``ecc >= 1`` for Kepler's equation) returns NaN.

Equations: Kepler's equation M = E - e sin E (Montalvo eq 58, in radians, not eq 58's
degree-scaled e*), perifocal position (eq 59) rotated 3-1-3 by (RAAN, i, argp) into ECI
(eq 60), classical RK4 (eq 84). Gravity (point mass, Montalvo eq 55, and the zonal
harmonics J2..J6) is :mod:`cubesat_env.gravity`, selected by the integer ``gravity_model``
(``gravity.GRAVITY_MODELS``) of ``accel_total_k`` and ``orbit_rk4_*``.

Undefined angles of ``state_to_elements`` (documented once here)
---------------------------------------------------------------
* equatorial (sin i <= ``EQUATORIAL_TOL``): the node is taken on ECI +x, so ``raan = 0`` and
  ``argp`` is the longitude of periapsis measured from +x in the direction of motion;
* circular (e <= ``CIRCULAR_TOL``): ``argp = 0`` and ``true_anom`` is the argument of latitude
  (angle from the node, or from +x when also equatorial: the true longitude).
These conventions are exactly what ``elements_to_state`` inverts, so state -> elements ->
state round-trips for every orbit, and ``kepler_propagate`` works for circular/equatorial
orbits too.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import guvectorize, njit, vectorize
from numpy.typing import ArrayLike, NDArray

from ._stack import stack_empty, stack_zeros
from .constants import J2_EARTH, MU_EARTH_M3_S2, R_EARTH_EQ_M
from .gravity import accel_gravity_k
from .rotations import cross_k

__all__ = [
    "CIRCULAR_TOL",
    "EQUATORIAL_TOL",
    "KEPLER_TOL_RAD",
    "OrbitalElements",
    "accel_total",
    "accel_total_k",
    "ecc_to_true_anomaly_k",
    "elements_to_state",
    "elements_to_state_k",
    "j2_secular_rates",
    "j2_secular_rates_k",
    "kepler_mean_anomaly_k",
    "kepler_propagate",
    "kepler_propagate_k",
    "mean_motion",
    "mean_motion_k",
    "mean_to_true_anomaly",
    "mean_to_true_anomaly_k",
    "orbit_rk4_propagate",
    "orbit_rk4_step",
    "orbital_period",
    "solve_kepler",
    "solve_kepler_k",
    "specific_angular_momentum",
    "specific_energy",
    "specific_energy_k",
    "state_to_elements",
    "state_to_elements_k",
    "true_to_ecc_anomaly_k",
    "true_to_mean_anomaly",
    "true_to_mean_anomaly_k",
]

#: Newton iterations of Kepler's equation stop once |dE| < this [rad].
KEPLER_TOL_RAD = 1e-12
_KEPLER_MAX_ITER = 100
#: Eccentricity at or below which an orbit is treated as circular (argp := 0).
CIRCULAR_TOL = 1e-11
#: sin(inclination) at or below which an orbit is treated as equatorial (raan := 0).
EQUATORIAL_TOL = 1e-11

_TWO_PI = 2.0 * math.pi
_F8 = "float64"

# ------------------------------------------------------------------------------------------
# anomalies and Kepler's equation (elliptic, 0 <= e < 1)
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def _wrap_2pi_k(x):
    """Angle wrapped into [0, 2 pi)."""
    y = x % _TWO_PI
    return y if y < _TWO_PI else 0.0


@njit(cache=True)
def kepler_mean_anomaly_k(ecc_anom_rad, ecc):
    """Kepler's equation M = E - e sin E [rad] (Montalvo eq 58 in radians)."""
    return ecc_anom_rad - ecc * math.sin(ecc_anom_rad)


@njit(cache=True)
def solve_kepler_k(mean_anomaly_rad, ecc):
    """Eccentric anomaly E [rad] with E - e sin E = M, for 0 <= e < 1 (NaN otherwise).

    E is returned on the same revolution as M (|E - M| <= e), for any real M. Newton's
    iteration of the seed (Montalvo eq 58) on M reduced to [0, pi], stopped at
    |dE| < KEPLER_TOL_RAD. The start is M + e sin M for e < 0.8 (the seed's) and Danby's
    M + 0.85 e above; every iterate is kept inside the root bracket [M, min(M + e, pi)],
    falling back to bisection, so the iteration converges for every e < 1.
    """
    if not (0.0 <= ecc < 1.0) or not math.isfinite(mean_anomaly_rad):
        return math.nan
    turns = math.floor((mean_anomaly_rad + math.pi) / _TWO_PI)
    m_red = mean_anomaly_rad - _TWO_PI * turns  # [-pi, pi)
    sign = 1.0 if m_red >= 0.0 else -1.0
    m = abs(m_red)  # E(-M) = -E(M): solve on [0, pi]
    lo = m
    hi = min(m + ecc, math.pi)
    e_anom = m + ecc * math.sin(m) if ecc < 0.8 else m + 0.85 * ecc
    e_anom = min(max(e_anom, lo), hi)
    for _ in range(_KEPLER_MAX_ITER):
        f = kepler_mean_anomaly_k(e_anom, ecc) - m
        if f > 0.0:
            hi = e_anom
        else:
            lo = e_anom
        step = -f / (1.0 - ecc * math.cos(e_anom))
        e_new = e_anom + step
        if not (lo <= e_new <= hi):
            e_new = 0.5 * (lo + hi)
            step = e_new - e_anom
        e_anom = e_new
        if abs(step) < KEPLER_TOL_RAD:
            break
    return sign * e_anom + _TWO_PI * turns


@njit(cache=True)
def _half_beta_k(ecc):
    """beta = e / (1 + sqrt(1 - e^2)), the parameter of the continuous anomaly relations."""
    return ecc / (1.0 + math.sqrt(1.0 - ecc * ecc))


@njit(cache=True)
def ecc_to_true_anomaly_k(ecc_anom_rad, ecc):
    """True anomaly nu = E + 2 atan2(beta sin E, 1 - beta cos E) [rad], same revolution as E."""
    b = _half_beta_k(ecc)
    return ecc_anom_rad + 2.0 * math.atan2(
        b * math.sin(ecc_anom_rad), 1.0 - b * math.cos(ecc_anom_rad)
    )


@njit(cache=True)
def true_to_ecc_anomaly_k(true_anom_rad, ecc):
    """Eccentric anomaly E = nu - 2 atan2(beta sin nu, 1 + beta cos nu) [rad], same revolution."""
    b = _half_beta_k(ecc)
    return true_anom_rad - 2.0 * math.atan2(
        b * math.sin(true_anom_rad), 1.0 + b * math.cos(true_anom_rad)
    )


@njit(cache=True)
def mean_to_true_anomaly_k(mean_anomaly_rad, ecc):
    """True anomaly [rad] from mean anomaly, same revolution (NaN for e outside [0, 1))."""
    return ecc_to_true_anomaly_k(solve_kepler_k(mean_anomaly_rad, ecc), ecc)


@njit(cache=True)
def true_to_mean_anomaly_k(true_anom_rad, ecc):
    """Mean anomaly [rad] from true anomaly, same revolution (elliptic)."""
    return kepler_mean_anomaly_k(true_to_ecc_anomaly_k(true_anom_rad, ecc), ecc)


@njit(cache=True)
def mean_motion_k(a_m, mu_m3_s2):
    """Two-body mean motion n = sqrt(mu / a^3) [rad/s]."""
    return math.sqrt(mu_m3_s2 / (a_m * a_m * a_m))


# ------------------------------------------------------------------------------------------
# classical elements <-> ECI state
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def specific_energy_k(r_i, v_i, mu_m3_s2):
    """Specific orbital energy v^2/2 - mu/|r| [J/kg] of one state (r_i, v_i: (3,))."""
    v2 = v_i[0] * v_i[0] + v_i[1] * v_i[1] + v_i[2] * v_i[2]
    return 0.5 * v2 - mu_m3_s2 / math.sqrt(r_i[0] * r_i[0] + r_i[1] * r_i[1] + r_i[2] * r_i[2])


@njit(cache=True)
def elements_to_state_k(a_m, ecc, inc_rad, raan_rad, argp_rad, true_anom_rad, mu_m3_s2, r_out,
                        v_out):
    """ECI position [m] and velocity [m/s] (3,) from classical elements.

    Perifocal state (Montalvo eq 59 written with the true anomaly) rotated by the 3-1-3
    matrix of eq 60; P and Q are its first two columns. Valid for any conic with
    p = a (1 - e^2) > 0 (a < 0 for e > 1).
    """
    p = a_m * (1.0 - ecc * ecc)
    cn = math.cos(true_anom_rad)
    sn = math.sin(true_anom_rad)
    r = p / (1.0 + ecc * cn)
    vs = math.sqrt(mu_m3_s2 / p)
    co, so = math.cos(raan_rad), math.sin(raan_rad)
    cw, sw = math.cos(argp_rad), math.sin(argp_rad)
    ci, si = math.cos(inc_rad), math.sin(inc_rad)
    px, py, pz = co * cw - so * sw * ci, so * cw + co * sw * ci, sw * si
    qx, qy, qz = -co * sw - so * cw * ci, -so * sw + co * cw * ci, cw * si
    xp, yp = r * cn, r * sn
    vxp, vyp = -vs * sn, vs * (ecc + cn)
    r_out[0] = xp * px + yp * qx
    r_out[1] = xp * py + yp * qy
    r_out[2] = xp * pz + yp * qz
    v_out[0] = vxp * px + vyp * qx
    v_out[1] = vxp * py + vyp * qy
    v_out[2] = vxp * pz + vyp * qz


@njit(cache=True)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def state_to_elements_k(r_i, v_i, mu_m3_s2, out):
    """Classical elements of one ECI state into out (6,) = [a_m, ecc, inc, raan, argp, nu].

    Angles [rad]: inc in [0, pi], the others in [0, 2 pi); a < 0 for a hyperbola. The
    circular / equatorial conventions are in the module docstring. Every angle comes from
    atan2 of two projections, so none loses precision near 0 or pi. Allocates small
    scratch arrays: a conversion kernel, not for the integrator's inner loop.
    """
    h = stack_empty(3)
    cross_k(r_i, v_i, h)
    h_mag = math.sqrt(_dot3(h, h))
    r_mag = math.sqrt(_dot3(r_i, r_i))
    vxh = stack_empty(3)
    cross_k(v_i, h, vxh)
    e_vec = stack_empty(3)
    for k in range(3):
        e_vec[k] = vxh[k] / mu_m3_s2 - r_i[k] / r_mag
    ecc = math.sqrt(_dot3(e_vec, e_vec))
    a_m = -0.5 * mu_m3_s2 / specific_energy_k(r_i, v_i, mu_m3_s2)
    n_xy = math.hypot(h[0], h[1])  # |z x h| = |h| sin i
    inc = math.atan2(n_xy, h[2])
    node = stack_empty(3)  # unit vector to the ascending node (ECI +x if equatorial)
    if n_xy <= EQUATORIAL_TOL * h_mag:
        raan = 0.0
        node[0], node[1], node[2] = 1.0, 0.0, 0.0
    else:
        raan = math.atan2(h[0], -h[1])
        node[0], node[1], node[2] = -h[1] / n_xy, h[0] / n_xy, 0.0
    h_hat = stack_empty(3)
    for k in range(3):
        h_hat[k] = h[k] / h_mag
    ahead = stack_empty(3)  # in-plane unit vector 90 deg past the node, in the direction of motion
    cross_k(h_hat, node, ahead)
    arg_lat = math.atan2(_dot3(r_i, ahead), _dot3(r_i, node))
    argp = 0.0 if ecc <= CIRCULAR_TOL else math.atan2(_dot3(e_vec, ahead), _dot3(e_vec, node))
    out[0] = a_m
    out[1] = ecc
    out[2] = inc
    out[3] = _wrap_2pi_k(raan)
    out[4] = _wrap_2pi_k(argp)
    out[5] = _wrap_2pi_k(arg_lat - argp)


@njit(cache=True)
def kepler_propagate_k(r_i, v_i, t_s, mu_m3_s2, r_out, v_out):
    """Two-body state (3,) after t_s [s] (negative allowed): elements, M += n t, Kepler.

    Elliptic orbits only; a hyperbolic or parabolic state gives NaN.
    """
    coe = stack_empty(6)
    state_to_elements_k(r_i, v_i, mu_m3_s2, coe)
    a_m, ecc = coe[0], coe[1]
    if not (a_m > 0.0 and ecc < 1.0):
        for k in range(3):
            r_out[k] = math.nan
            v_out[k] = math.nan
        return
    m_anom = true_to_mean_anomaly_k(coe[5], ecc) + mean_motion_k(a_m, mu_m3_s2) * t_s
    nu = mean_to_true_anomaly_k(m_anom, ecc)
    elements_to_state_k(a_m, ecc, coe[2], coe[3], coe[4], nu, mu_m3_s2, r_out, v_out)


@njit(cache=True)
def j2_secular_rates_k(a_m, ecc, inc_rad, mu_m3_s2, out):
    """First-order J2 secular rates into out (3,) = [raan_dot, argp_dot, mean_anom_dot] [rad/s].

    Vallado eqs 9-41: with n = sqrt(mu/a^3), p = a (1 - e^2), k = 3 n J2 R^2 / (4 p^2),
    raan_dot = -2 k cos i, argp_dot = k (5 cos^2 i - 1),
    M_dot = n + k sqrt(1 - e^2) (3 cos^2 i - 1) (the total rate, n included).
    Use mean elements (orbit-averaged osculating elements are mean to O(J2)).
    """
    n = mean_motion_k(a_m, mu_m3_s2)
    p = a_m * (1.0 - ecc * ecc)
    k = 0.75 * n * J2_EARTH * (R_EARTH_EQ_M / p) ** 2
    c2 = math.cos(inc_rad) ** 2
    out[0] = -2.0 * k * math.cos(inc_rad)
    out[1] = k * (5.0 * c2 - 1.0)
    out[2] = n + k * math.sqrt(1.0 - ecc * ecc) * (3.0 * c2 - 1.0)


# ------------------------------------------------------------------------------------------
# accelerations (gravity formulas live in cubesat_env.gravity)
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def accel_total_k(r_i, mass_kg, a_extra_i, force_i, gravity_model, mu_m3_s2, out):
    """Total acceleration [m/s^2] (3,): gravity + a_extra_i + force_i / mass_kg.

    gravity_model is a ``gravity.GRAVITY_MODELS`` code (0 point mass, 1 J2, 2 J2..J6; see
    gravity.accel_gravity_k). a_extra_i (3,) [m/s^2] is the hook for drag, SRP, third
    bodies; force_i (3,) [N] is the thrust in ECI (Montalvo eq 39).
    """
    accel_gravity_k(r_i, gravity_model, mu_m3_s2, out)
    for k in range(3):
        out[k] = out[k] + a_extra_i[k] + force_i[k] / mass_kg


@njit(cache=True)
def accel_total(r_i, mass_kg, a_extra_i, force_i, gravity_model, mu_m3_s2, a_out):
    """Batched total acceleration (N, 3) [m/s^2]; see accel_total_k. mass_kg (N,)."""
    for n in range(r_i.shape[0]):
        accel_total_k(r_i[n], mass_kg[n], a_extra_i[n], force_i[n], gravity_model, mu_m3_s2,
                      a_out[n])


# ------------------------------------------------------------------------------------------
# RK4 translation with a mass state (Montalvo eq 84)
# ------------------------------------------------------------------------------------------
# One spacecraft's state is s = [x, y, z, vx, vy, vz, m] (7,); `work` (6, 7) holds the state
# (row 0), the four slopes (rows 1-4) and the stage state (row 5).


@njit(cache=True)
def _orbit_deriv_k(s, a_extra_i, force_i, mdot_kg_s, gravity_model, mu_m3_s2, ds):
    """ds = d/dt [r, v, m] = [v, a_total, -mdot]."""
    for k in range(3):
        ds[k] = s[3 + k]
    accel_total_k(s[0:3], s[6], a_extra_i, force_i, gravity_model, mu_m3_s2, ds[3:6])
    ds[6] = -mdot_kg_s


@njit(cache=True)
def _rk4_substep_k(work, a_extra_i, force_i, mdot_kg_s, h_s, gravity_model, mu_m3_s2):
    """One classical RK4 step of length h_s on work[0] (in place), inputs held constant."""
    s, tmp = work[0], work[5]
    _orbit_deriv_k(s, a_extra_i, force_i, mdot_kg_s, gravity_model, mu_m3_s2, work[1])
    for stage, frac in ((2, 0.5), (3, 0.5), (4, 1.0)):
        for k in range(7):
            tmp[k] = s[k] + frac * h_s * work[stage - 1, k]
        _orbit_deriv_k(tmp, a_extra_i, force_i, mdot_kg_s, gravity_model, mu_m3_s2,
                       work[stage])
    for k in range(7):
        s[k] += h_s / 6.0 * (work[1, k] + 2.0 * work[2, k] + 2.0 * work[3, k] + work[4, k])


@njit(cache=True)
def _rk4_step_k(work, dry_mass_kg, a_extra_i, force_i, mdot_kg_s, dt_s, gravity_model,
                mu_m3_s2, no_force):
    """RK4 step of dt_s on work[0] with propellant accounting.

    At or below dry mass the thrust and mdot are zero for the whole step. If the propellant
    runs out inside the step, the step is split at the burn-out time
    t_b = (m - m_dry) / mdot: thrusting RK4 over t_b, mass set to m_dry, coasting RK4 over
    dt_s - t_b.
    """
    m0 = work[0, 6]
    if m0 <= dry_mass_kg:
        _rk4_substep_k(work, a_extra_i, no_force, 0.0, dt_s, gravity_model, mu_m3_s2)
    elif mdot_kg_s > 0.0 and m0 - mdot_kg_s * dt_s < dry_mass_kg:
        t_burn = (m0 - dry_mass_kg) / mdot_kg_s
        _rk4_substep_k(work, a_extra_i, force_i, mdot_kg_s, t_burn, gravity_model, mu_m3_s2)
        work[0, 6] = dry_mass_kg
        _rk4_substep_k(work, a_extra_i, no_force, 0.0, dt_s - t_burn, gravity_model, mu_m3_s2)
    else:
        _rk4_substep_k(work, a_extra_i, force_i, mdot_kg_s, dt_s, gravity_model, mu_m3_s2)


@njit(cache=True)
def orbit_rk4_propagate(r_i, v_i, mass_kg, dry_mass_kg, a_extra_i, force_i, mdot_kg_s, dt_s,
                        n_steps, gravity_model, mu_m3_s2, r_out, v_out, m_out):
    """n_steps RK4 steps of dt_s [s] for N spacecraft, all inputs held constant throughout.

    State: r_i, v_i (N, 3) ECI [m, m/s], mass_kg (N,). Inputs: dry_mass_kg (N,) floor of the
    mass; a_extra_i (N, 3) [m/s^2] extra acceleration (drag/SRP hook); force_i (N, 3) [N]
    thrust in ECI; mdot_kg_s (N,) >= 0 propellant flow. Thrust and flow are cut when the
    mass reaches dry mass (exactly, inside the step; see _rk4_step_k). gravity_model is a
    ``gravity.GRAVITY_MODELS`` code (0 point mass, 1 J2, 2 J2..J6; an int, not a name);
    mu_m3_s2 is the central body's mu (0 gives free space). Results go to r_out, v_out
    (N, 3), m_out (N,), which may be the input arrays themselves (in-place update).
    """
    work = stack_empty((6, 7))
    no_force = stack_zeros(3)
    for n in range(r_i.shape[0]):
        for k in range(3):
            work[0, k] = r_i[n, k]
            work[0, 3 + k] = v_i[n, k]
        work[0, 6] = mass_kg[n]
        for _ in range(n_steps):
            _rk4_step_k(work, dry_mass_kg[n], a_extra_i[n], force_i[n], mdot_kg_s[n], dt_s,
                        gravity_model, mu_m3_s2, no_force)
        for k in range(3):
            r_out[n, k] = work[0, k]
            v_out[n, k] = work[0, 3 + k]
        m_out[n] = work[0, 6]


@njit(cache=True)
def orbit_rk4_step(r_i, v_i, mass_kg, dry_mass_kg, a_extra_i, force_i, mdot_kg_s, dt_s,
                   gravity_model, mu_m3_s2, r_out, v_out, m_out):
    """One batched RK4 step (Montalvo eq 84); orbit_rk4_propagate with n_steps = 1."""
    orbit_rk4_propagate(r_i, v_i, mass_kg, dry_mass_kg, a_extra_i, force_i, mdot_kg_s, dt_s, 1,
                        gravity_model, mu_m3_s2, r_out, v_out, m_out)


# ------------------------------------------------------------------------------------------
# public, broadcasting wrappers
# ------------------------------------------------------------------------------------------
_C3 = np.empty(3)  # gufunc dimension carriers (an output core dim must appear in an input)
_C6 = np.empty(6)


@vectorize([f"{_F8}({_F8}, {_F8})"], cache=True)
def _solve_kepler_u(mean_anomaly_rad, ecc):
    return solve_kepler_k(mean_anomaly_rad, ecc)


@vectorize([f"{_F8}({_F8}, {_F8})"], cache=True)
def _mean_to_true_u(mean_anomaly_rad, ecc):
    return mean_to_true_anomaly_k(mean_anomaly_rad, ecc)


@vectorize([f"{_F8}({_F8}, {_F8})"], cache=True)
def _true_to_mean_u(true_anom_rad, ecc):
    return true_to_mean_anomaly_k(true_anom_rad, ecc)


@vectorize([f"{_F8}({_F8}, {_F8})"], cache=True)
def _mean_motion_u(a_m, mu_m3_s2):
    return mean_motion_k(a_m, mu_m3_s2)


@guvectorize([f"void({_F8}, {_F8}, {_F8}, {_F8}, {_F8}, {_F8}, {_F8}, {_F8}[:], {_F8}[:], "
              f"{_F8}[:])"], "(),(),(),(),(),(),(),(n)->(n),(n)", cache=True)
def _elements_to_state_g(a, e, i, raan, argp, nu, mu, carrier, r_out, v_out):
    elements_to_state_k(a, e, i, raan, argp, nu, mu, r_out, v_out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}, {_F8}[:], {_F8}[:])"], "(n),(n),(),(m)->(m)",
             cache=True)
def _state_to_elements_g(r, v, mu, carrier, out):
    state_to_elements_k(r, v, mu, out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}, {_F8}, {_F8}[:], {_F8}[:])"],
             "(n),(n),(),()->(n),(n)", cache=True)
def _kepler_propagate_g(r, v, t, mu, r_out, v_out):
    kepler_propagate_k(r, v, t, mu, r_out, v_out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}, {_F8}[:])"], "(n),(n),()->()", cache=True)
def _specific_energy_g(r, v, mu, out):
    out[0] = specific_energy_k(r, v, mu)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(n),(n)->(n)", cache=True)
def _cross_g(a, b, out):
    cross_k(a, b, out)


@guvectorize([f"void({_F8}, {_F8}, {_F8}, {_F8}, {_F8}[:], {_F8}[:])"],
             "(),(),(),(),(n)->(n)", cache=True)
def _j2_secular_rates_g(a, e, i, mu, carrier, out):
    j2_secular_rates_k(a, e, i, mu, out)


def _f8(x: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(x, dtype=np.float64)


def _check_elliptic_ecc(ecc: NDArray[np.float64]) -> None:
    if np.any(~((ecc >= 0.0) & (ecc < 1.0))):
        bad = ecc[~((ecc >= 0.0) & (ecc < 1.0))].ravel()[0]
        raise ValueError(f"elliptic orbits only: need 0 <= ecc < 1, got ecc = {bad!r}")


def _check_vectors(**arrays: NDArray[np.float64]) -> None:
    for name, arr in arrays.items():
        if arr.ndim == 0 or arr.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., 3), got {arr.shape}")


def solve_kepler(mean_anomaly_rad: ArrayLike, ecc: ArrayLike) -> NDArray[np.float64]:
    """Eccentric anomaly [rad] solving M = E - e sin E (broadcast); ValueError unless 0 <= e < 1.

    |dE| < 1e-12 at exit; E is on the same revolution as M.
    """
    e = _f8(ecc)
    _check_elliptic_ecc(e)
    return _solve_kepler_u(_f8(mean_anomaly_rad), e)


def mean_to_true_anomaly(mean_anomaly_rad: ArrayLike, ecc: ArrayLike) -> NDArray[np.float64]:
    """True anomaly [rad] from mean anomaly [rad] (broadcast), same revolution; 0 <= e < 1."""
    e = _f8(ecc)
    _check_elliptic_ecc(e)
    return _mean_to_true_u(_f8(mean_anomaly_rad), e)


def true_to_mean_anomaly(true_anom_rad: ArrayLike, ecc: ArrayLike) -> NDArray[np.float64]:
    """Mean anomaly [rad] from true anomaly [rad] (broadcast), same revolution; 0 <= e < 1."""
    e = _f8(ecc)
    _check_elliptic_ecc(e)
    return _true_to_mean_u(_f8(true_anom_rad), e)


def mean_motion(a_m: ArrayLike, mu_m3_s2: float = MU_EARTH_M3_S2) -> NDArray[np.float64]:
    """Two-body mean motion sqrt(mu / a^3) [rad/s] (broadcast)."""
    return _mean_motion_u(_f8(a_m), float(mu_m3_s2))


def orbital_period(a_m: ArrayLike, mu_m3_s2: float = MU_EARTH_M3_S2) -> NDArray[np.float64]:
    """Two-body period 2 pi / n [s] (broadcast)."""
    return _TWO_PI / mean_motion(a_m, mu_m3_s2)


class OrbitalElements(NamedTuple):
    """Classical orbital elements, each of the batch shape. Angles [rad]."""

    a_m: NDArray[np.float64]
    ecc: NDArray[np.float64]
    inc_rad: NDArray[np.float64]
    raan_rad: NDArray[np.float64]
    argp_rad: NDArray[np.float64]
    true_anom_rad: NDArray[np.float64]


def elements_to_state(
    a_m: ArrayLike,
    ecc: ArrayLike,
    inc_rad: ArrayLike,
    raan_rad: ArrayLike,
    argp_rad: ArrayLike,
    true_anom_rad: ArrayLike,
    mu_m3_s2: float = MU_EARTH_M3_S2,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ECI (r_i [m], v_i [m/s]), each (..., 3), from classical elements broadcast to (...).

    Requires e >= 0 and p = a (1 - e^2) > 0 (ellipse: a > 0, e < 1; hyperbola: a < 0, e > 1).
    """
    a, e = _f8(a_m), _f8(ecc)
    if np.any(e < 0.0) or np.any(~(a * (1.0 - e * e) > 0.0)):
        raise ValueError("need ecc >= 0 and a_m * (1 - ecc**2) > 0 (a > 0 for an ellipse)")
    return _elements_to_state_g(a, e, _f8(inc_rad), _f8(raan_rad), _f8(argp_rad),
                                _f8(true_anom_rad), float(mu_m3_s2), _C3)


def state_to_elements(
    r_i: ArrayLike, v_i: ArrayLike, mu_m3_s2: float = MU_EARTH_M3_S2
) -> OrbitalElements:
    """Classical elements of ECI states r_i [m], v_i [m/s] (..., 3); fields of shape (...).

    inc in [0, pi], raan/argp/true_anom in [0, 2 pi). Circular (e <= CIRCULAR_TOL): argp = 0,
    true_anom = argument of latitude. Equatorial (sin i <= EQUATORIAL_TOL): raan = 0, the
    node taken on +x. Hyperbolic states give a < 0, e > 1; rectilinear states (r x v = 0)
    are not supported (NaN).
    """
    r, v = _f8(r_i), _f8(v_i)
    _check_vectors(r_i=r, v_i=v)
    coe = _state_to_elements_g(r, v, float(mu_m3_s2), _C6)
    return OrbitalElements(*(coe[..., k][()] for k in range(6)))


def kepler_propagate(
    r_i: ArrayLike, v_i: ArrayLike, t_s: ArrayLike, mu_m3_s2: float = MU_EARTH_M3_S2
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Analytic two-body state (r_i, v_i) (..., 3) after t_s [s] (broadcast over leading axes).

    Elements + Kepler's equation: the reference solution for the integrators. ValueError
    for a non-elliptic (specific energy >= 0) state.
    """
    r, v = _f8(r_i), _f8(v_i)
    _check_vectors(r_i=r, v_i=v)
    if np.any(~(specific_energy(r, v, mu_m3_s2) < 0.0)):
        raise ValueError("kepler_propagate needs elliptic states (specific energy < 0)")
    return _kepler_propagate_g(r, v, _f8(t_s), float(mu_m3_s2))


def specific_energy(
    r_i: ArrayLike, v_i: ArrayLike, mu_m3_s2: float = MU_EARTH_M3_S2
) -> NDArray[np.float64]:
    """Specific orbital energy v^2/2 - mu/r [J/kg] (...,) of ECI states (..., 3)."""
    return _specific_energy_g(_f8(r_i), _f8(v_i), float(mu_m3_s2))


def specific_angular_momentum(r_i: ArrayLike, v_i: ArrayLike) -> NDArray[np.float64]:
    """Specific angular momentum h_i = r_i x v_i [m^2/s] (..., 3)."""
    return _cross_g(_f8(r_i), _f8(v_i))


def j2_secular_rates(
    a_m: ArrayLike, ecc: ArrayLike, inc_rad: ArrayLike, mu_m3_s2: float = MU_EARTH_M3_S2
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """First-order J2 secular rates (raan_dot, argp_dot, M_dot) [rad/s] of mean elements.

    M_dot is the total mean-anomaly rate (n plus its J2 correction). Broadcast; 0 <= e < 1.
    """
    e = _f8(ecc)
    _check_elliptic_ecc(e)
    rates = _j2_secular_rates_g(_f8(a_m), e, _f8(inc_rad), float(mu_m3_s2), _C3)
    return rates[..., 0][()], rates[..., 1][()], rates[..., 2][()]
