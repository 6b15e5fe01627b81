"""Environmental disturbance torques and forces on a faceted CubeSat (compiled, batched).

Everything is in body axes (``_b``) about the centre of mass: forces [N], torques [N m]. The
environment quantities are *inputs* (other modules compute them), already in body axes:

    r_b          (3,)  spacecraft position from the Earth's centre [m] (r_b = dcm_bi r_i)
    v_rel_b      (3,)  velocity of the spacecraft relative to the local air [m/s]
                       (v_rel = v_i - w_earth x r_i for a co-rotating atmosphere, rotated to
                       body axes). The air streams past the spacecraft along -v_rel: the flow
                       comes *from* the +v_rel direction, so the ram faces are those with
                       n_f . v_rel > 0, and drag points along -v_rel.
    rho_kg_m3    ()    air density [kg/m^3]
    sun_hat_b    (3,)  direction from the spacecraft to the Sun (normalised inside; only its
                       direction is used; a zero vector gives no force)
    pressure_n_m2 ()   solar radiation pressure [N/m^2] at the spacecraft, already scaled by
                       (1 AU / d)^2 and by the shadow function (0 in umbra)
    mag_b        (3,)  geomagnetic field [T]
    m_res_b      (3,)  residual magnetic dipole of the spacecraft [A m^2]

Models
------
* Gravity gradient (Wertz 1978, sec 17.2; Markley & Crassidis 2014, ch. 3; Montalvo sec 6):
      tau = 3 mu / |r|^5  r_b x (J r_b) = 3 mu / |r|^3  r_hat_b x (J r_hat_b).
  No net force is returned: the orbit integrator owns gravity.
* Free-molecular flat-plate drag per facet (Wertz 1978, sec 17.2; Basilisk
  facetDragDynamicEffector; Vallado's cannonball drag summed over plates), for facets with
  cos_f = n_f . v_hat > 0:
      F_f = -0.5 rho |v|^2 C_D,f A_f cos_f v_hat,    tau_f = c_f x F_f.
  Summed over the ram facets of a convex body this is 0.5 rho v^2 C_D A_proj along -v_hat.
* Solar radiation pressure per facet (Montenbruck & Gill 2000, sec 3.4, flat-plate model;
  Wertz 1978, sec 17.2), for lit facets with cos_f = n_f . s_hat > 0:
      F_f = -P A_f cos_f [ (1 - rho_s,f) s_hat + 2 (rho_s,f cos_f + rho_d,f / 3) n_f ],
      tau_f = c_f x F_f,
  with rho_s specular, rho_d diffuse (Lambertian) and rho_a = 1 - rho_s - rho_d absorbed.
* Residual magnetic dipole (Wertz 1978, sec 17.2): tau = m_res_b x B_b.

Faceted body
------------
F flat plates, each with area ``area_m2`` (F,), outward unit normal ``normal_b`` (F, 3), centre
of pressure ``cop_b`` (F, 3) measured from the centre of mass (body axes), drag coefficient
``cd`` (F,) and optical coefficients ``rho_s``, ``rho_d`` (F,) (see :class:`Facets`,
:func:`box_facets`, :func:`panel_facets`). Self-shadowing (one facet hiding another from the
flow or the Sun, e.g. a solar wing shading the bus) and multiple reflections are ignored: every
facet facing the flow/Sun is fully exposed. For a convex body (a bare box) this is exact; with
wings it overestimates the exposed area at attitudes where the parts overlap. Thin panel edges
are not modelled. A facet of zero area contributes nothing, so sets of different size can be
padded to a common F for the batched kernel.

Terms are switched by a bitmask (``DISTURBANCE_FLAGS``, :func:`disturbance_flags`).

Layers: element kernels (suffix ``_k``, njit, one spacecraft, results written into ``out``
arrays that must not alias the inputs; they do not validate or raise), a batched njit loop
(:func:`disturbance_torque_force_batch`), and public functions that validate, broadcast over
leading axes and raise ``ValueError``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple

import numpy as np
from numba import guvectorize, njit
from numpy.typing import ArrayLike, NDArray

from ._stack import stack_empty, stack_zeros
from .constants import MU_EARTH_M3_S2
from .rotations import cross_k

__all__ = [
    "CUBESAT_SIZES_M",
    "DISTURBANCE_FLAGS",
    "DIST_AERO",
    "DIST_ALL",
    "DIST_EDDY_CURRENT",
    "DIST_GRAVITY_GRADIENT",
    "DIST_RESIDUAL_DIPOLE",
    "DIST_SRP",
    "Facets",
    "UNIT_TOL",
    "aero_force_torque",
    "aero_force_torque_k",
    "box_facets",
    "concat_facets",
    "disturbance_flags",
    "disturbance_torque_force",
    "disturbance_torque_force_batch",
    "disturbance_torque_force_k",
    "eddy_current_torque",
    "eddy_current_torque_k",
    "gravity_gradient_torque",
    "gravity_gradient_torque_k",
    "panel_facets",
    "residual_dipole_torque",
    "residual_dipole_torque_k",
    "srp_force_torque",
    "srp_force_torque_k",
    "tile_facets",
    "validate_facets",
]

#: Bits of the disturbance mask.
DIST_GRAVITY_GRADIENT = 1
DIST_AERO = 2
DIST_SRP = 4
DIST_RESIDUAL_DIPOLE = 8
DIST_EDDY_CURRENT = 16  # rate-dependent: coupled.stage_torque_k, simulator.environment_body
DIST_ALL = (DIST_GRAVITY_GRADIENT | DIST_AERO | DIST_SRP | DIST_RESIDUAL_DIPOLE
            | DIST_EDDY_CURRENT)

#: Configuration names of the disturbance terms -> bit.
DISTURBANCE_FLAGS = {
    "gravity_gradient": DIST_GRAVITY_GRADIENT,
    "aero": DIST_AERO,
    "srp": DIST_SRP,
    "residual_dipole": DIST_RESIDUAL_DIPOLE,
    "eddy_current": DIST_EDDY_CURRENT,
}

#: Outer dimensions [m] of standard CubeSats (long axis along body z); 3U and 6U after the
#: CubeSat Design Specification rails-included envelope, rounded.
CUBESAT_SIZES_M = {
    "1U": (0.1, 0.1, 0.1),
    "3U": (0.1, 0.1, 0.34),
    "6U": (0.1, 0.226, 0.366),
}

#: Tolerance on | |n_f| - 1 | accepted by validate_facets.
UNIT_TOL = 1e-9

_F8 = "float64"
_I8 = "int64"


class Facets(NamedTuple):
    """Flat-plate model of the spacecraft surface; F facets (leading batch axes allowed).

    area_m2 (F,) [m^2]; normal_b (F, 3) outward unit normals; cop_b (F, 3) centre of pressure
    from the centre of mass [m]; cd (F,) drag coefficient; rho_s, rho_d (F,) specular and
    diffuse reflectivities (absorbed fraction rho_a = 1 - rho_s - rho_d).
    """

    area_m2: NDArray[np.float64]
    normal_b: NDArray[np.float64]
    cop_b: NDArray[np.float64]
    cd: NDArray[np.float64]
    rho_s: NDArray[np.float64]
    rho_d: NDArray[np.float64]

    @property
    def rho_a(self) -> NDArray[np.float64]:
        """Absorbed fraction 1 - rho_s - rho_d (F,)."""
        return 1.0 - self.rho_s - self.rho_d


# ------------------------------------------------------------------------------------------
# element kernels
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def gravity_gradient_torque_k(r_b, inertia_b, mu_m3_s2, out):
    """Gravity-gradient torque (3,) [N m] = 3 mu / |r|^5 r_b x (J r_b).

    r_b (3,) position from the Earth's centre in body axes [m]; inertia_b (3, 3) [kg m^2]
    about the centre of mass; mu_m3_s2 [m^3/s^2]. r_b = 0 gives NaN.
    """
    r2 = r_b[0] * r_b[0] + r_b[1] * r_b[1] + r_b[2] * r_b[2]
    jr = stack_empty(3)
    for i in range(3):
        jr[i] = inertia_b[i, 0] * r_b[0] + inertia_b[i, 1] * r_b[1] + inertia_b[i, 2] * r_b[2]
    cross_k(r_b, jr, out)
    k = 3.0 * mu_m3_s2 / (r2 * r2 * math.sqrt(r2)) if r2 > 0.0 else math.nan
    for i in range(3):
        out[i] *= k


@njit(cache=True)
def aero_force_torque_k(v_rel_b, rho_kg_m3, area_m2, normal_b, cop_b, cd, force_out, torque_out):
    """Free-molecular flat-plate drag force (3,) [N] and torque (3,) [N m], body axes.

    v_rel_b (3,) spacecraft velocity relative to the air [m/s] (flow comes from +v_rel);
    rho_kg_m3 density; facet arrays area_m2 (F,), normal_b (F, 3), cop_b (F, 3), cd (F,).
    Facets with n . v_hat <= 0 are in the wake and feel nothing; v_rel = 0 gives zero.
    """
    v2 = v_rel_b[0] * v_rel_b[0] + v_rel_b[1] * v_rel_b[1] + v_rel_b[2] * v_rel_b[2]
    for k in range(3):
        force_out[k] = 0.0
        torque_out[k] = 0.0
    if v2 <= 0.0:
        return
    vn = math.sqrt(v2)
    ux, uy, uz = v_rel_b[0] / vn, v_rel_b[1] / vn, v_rel_b[2] / vn
    # F_f = -q w_f u with w_f = C_D A cos: sum F = -q (sum w) u, sum c x F = -q (sum w c) x u
    wc = stack_zeros(3)
    wsum = 0.0
    for f in range(area_m2.shape[0]):
        c = normal_b[f, 0] * ux + normal_b[f, 1] * uy + normal_b[f, 2] * uz
        if c > 0.0:
            w = cd[f] * area_m2[f] * c
            wsum += w
            for k in range(3):
                wc[k] += w * cop_b[f, k]
    q_dyn = 0.5 * rho_kg_m3 * v2
    force_out[0], force_out[1], force_out[2] = ux, uy, uz
    cross_k(wc, force_out, torque_out)
    for k in range(3):
        torque_out[k] *= -q_dyn
        force_out[k] *= -q_dyn * wsum


@njit(cache=True)
def srp_force_torque_k(sun_hat_b, pressure_n_m2, area_m2, normal_b, cop_b, rho_s, rho_d,
                       force_out, torque_out):
    """Solar-radiation-pressure force (3,) [N] and torque (3,) [N m] (flat plates, sec 3.4 M&G).

    sun_hat_b (3,) spacecraft -> Sun direction (normalised here; zero gives zero force);
    pressure_n_m2 [N/m^2] (distance and shadow applied); facet arrays area_m2 (F,),
    normal_b (F, 3), cop_b (F, 3), rho_s, rho_d (F,). Only facets with n . s_hat > 0 are lit.
    """
    for k in range(3):
        force_out[k] = 0.0
        torque_out[k] = 0.0
    sn = math.sqrt(sun_hat_b[0] ** 2 + sun_hat_b[1] ** 2 + sun_hat_b[2] ** 2)
    if sn <= 0.0:
        return
    sx, sy, sz = sun_hat_b[0] / sn, sun_hat_b[1] / sn, sun_hat_b[2] / sn
    ff = stack_empty(3)
    tf = stack_empty(3)
    for f in range(area_m2.shape[0]):
        c = normal_b[f, 0] * sx + normal_b[f, 1] * sy + normal_b[f, 2] * sz
        if c > 0.0:
            a = -pressure_n_m2 * area_m2[f] * c
            k_s = a * (1.0 - rho_s[f])
            k_n = a * 2.0 * (rho_s[f] * c + rho_d[f] / 3.0)
            ff[0] = k_s * sx + k_n * normal_b[f, 0]
            ff[1] = k_s * sy + k_n * normal_b[f, 1]
            ff[2] = k_s * sz + k_n * normal_b[f, 2]
            cross_k(cop_b[f], ff, tf)
            for k in range(3):
                force_out[k] += ff[k]
                torque_out[k] += tf[k]


@njit(cache=True)
def residual_dipole_torque_k(m_res_b, mag_b, out):
    """Residual-dipole torque (3,) [N m] = m_res_b [A m^2] x mag_b [T]."""
    cross_k(m_res_b, mag_b, out)


@njit(cache=True, inline="always")
def eddy_current_torque_k(k_e, omega_b, mag_b, out):
    """Eddy-current damping torque (3,) [N m] of a conducting structure turning at omega_b
    (3,) [rad/s] in the field mag_b (3,) [T] (both body axes): k_e (omega x B) x B =
    -k_e |B|^2 omega_perp, omega_perp the rate normal to B; k_e [m^4/Ohm] >= 0."""
    wx = omega_b[1] * mag_b[2] - omega_b[2] * mag_b[1]
    wy = omega_b[2] * mag_b[0] - omega_b[0] * mag_b[2]
    wz = omega_b[0] * mag_b[1] - omega_b[1] * mag_b[0]
    out[0] = k_e * (wy * mag_b[2] - wz * mag_b[1])
    out[1] = k_e * (wz * mag_b[0] - wx * mag_b[2])
    out[2] = k_e * (wx * mag_b[1] - wy * mag_b[0])


@njit(cache=True, inline="always")
def _disturbance_core_k(flags, r_b, inertia_b, mu_m3_s2, v_rel_b, rho_kg_m3, sun_hat_b,
                        pressure_n_m2, mag_b, m_res_b, area_m2, normal_b, cop_b, cd, rho_s,
                        rho_d, torque_out, force_out, tmp_f, tmp_t):
    """disturbance_torque_force_k with caller-provided (3,) scratch arrays tmp_f, tmp_t."""
    for k in range(3):
        torque_out[k] = 0.0
        force_out[k] = 0.0
    if flags & DIST_GRAVITY_GRADIENT:
        gravity_gradient_torque_k(r_b, inertia_b, mu_m3_s2, tmp_t)
        for k in range(3):
            torque_out[k] += tmp_t[k]
    if flags & DIST_AERO:
        aero_force_torque_k(v_rel_b, rho_kg_m3, area_m2, normal_b, cop_b, cd, tmp_f, tmp_t)
        for k in range(3):
            force_out[k] += tmp_f[k]
            torque_out[k] += tmp_t[k]
    if flags & DIST_SRP:
        srp_force_torque_k(sun_hat_b, pressure_n_m2, area_m2, normal_b, cop_b, rho_s, rho_d,
                           tmp_f, tmp_t)
        for k in range(3):
            force_out[k] += tmp_f[k]
            torque_out[k] += tmp_t[k]
    if flags & DIST_RESIDUAL_DIPOLE:
        residual_dipole_torque_k(m_res_b, mag_b, tmp_t)
        for k in range(3):
            torque_out[k] += tmp_t[k]


@njit(cache=True)
def disturbance_torque_force_k(flags, r_b, inertia_b, mu_m3_s2, v_rel_b, rho_kg_m3, sun_hat_b,
                               pressure_n_m2, mag_b, m_res_b, area_m2, normal_b, cop_b, cd,
                               rho_s, rho_d, torque_out, force_out):
    """Sum of the disturbance terms enabled in the bitmask flags (DIST_*), one spacecraft.

    Inputs as in the module docstring; torque_out (3,) [N m] and force_out (3,) [N] in body
    axes. A disabled term's inputs are not read (pass anything of the right type).
    """
    tmp_f = stack_empty(3)
    tmp_t = stack_empty(3)
    _disturbance_core_k(flags, r_b, inertia_b, mu_m3_s2, v_rel_b, rho_kg_m3, sun_hat_b,
                        pressure_n_m2, mag_b, m_res_b, area_m2, normal_b, cop_b, cd, rho_s,
                        rho_d, torque_out, force_out, tmp_f, tmp_t)


@njit(cache=True)
def disturbance_torque_force_batch(flags, r_b, inertia_b, mu_m3_s2, v_rel_b, rho_kg_m3,
                                   sun_hat_b, pressure_n_m2, mag_b, m_res_b, area_m2, normal_b,
                                   cop_b, cd, rho_s, rho_d, torque_out, force_out):
    """Batched disturbance_torque_force_k over N spacecraft (one mask for all).

    r_b, v_rel_b, sun_hat_b, mag_b, m_res_b (N, 3); inertia_b (N, 3, 3); rho_kg_m3,
    pressure_n_m2 (N,); facets per spacecraft: area_m2, cd, rho_s, rho_d (N, F), normal_b,
    cop_b (N, F, 3) (see tile_facets); results into torque_out, force_out (N, 3).
    """
    tmp_f = stack_empty(3)
    tmp_t = stack_empty(3)
    for n in range(r_b.shape[0]):
        _disturbance_core_k(flags, r_b[n], inertia_b[n], mu_m3_s2, v_rel_b[n], rho_kg_m3[n],
                            sun_hat_b[n], pressure_n_m2[n], mag_b[n], m_res_b[n], area_m2[n],
                            normal_b[n], cop_b[n], cd[n], rho_s[n], rho_d[n], torque_out[n],
                            force_out[n], tmp_f, tmp_t)


# ------------------------------------------------------------------------------------------
# gufuncs over the kernels (broadcast over leading axes)
# ------------------------------------------------------------------------------------------


@guvectorize([f"void({_F8}[:], {_F8}[:,:], {_F8}, {_F8}[:])"], "(n),(n,n),()->(n)",
             cache=True)
def _gravity_gradient_g(r_b, inertia_b, mu, out):
    gravity_gradient_torque_k(r_b, inertia_b, mu, out)


@guvectorize([f"void({_F8}[:], {_F8}, {_F8}[:], {_F8}[:,:], {_F8}[:,:], {_F8}[:], {_F8}[:], "
              f"{_F8}[:])"], "(n),(),(f),(f,n),(f,n),(f)->(n),(n)", cache=True)
def _aero_g(v_rel_b, rho, area, normal, cop, cd, force_out, torque_out):
    aero_force_torque_k(v_rel_b, rho, area, normal, cop, cd, force_out, torque_out)


@guvectorize([f"void({_F8}[:], {_F8}, {_F8}[:], {_F8}[:,:], {_F8}[:,:], {_F8}[:], {_F8}[:], "
              f"{_F8}[:], {_F8}[:])"], "(n),(),(f),(f,n),(f,n),(f),(f)->(n),(n)", cache=True)
def _srp_g(sun_hat_b, pressure, area, normal, cop, rho_s, rho_d, force_out, torque_out):
    srp_force_torque_k(sun_hat_b, pressure, area, normal, cop, rho_s, rho_d, force_out,
                       torque_out)


@guvectorize([f"void({_F8}[:], {_F8}[:], {_F8}[:])"], "(n),(n)->(n)", cache=True)
def _residual_dipole_g(m_res_b, mag_b, out):
    residual_dipole_torque_k(m_res_b, mag_b, out)


@guvectorize([f"void({_I8}, {_F8}[:], {_F8}[:,:], {_F8}, {_F8}[:], {_F8}, {_F8}[:], {_F8}, "
              f"{_F8}[:], {_F8}[:], {_F8}[:], {_F8}[:,:], {_F8}[:,:], {_F8}[:], {_F8}[:], "
              f"{_F8}[:], {_F8}[:], {_F8}[:])"],
             "(),(n),(n,n),(),(n),(),(n),(),(n),(n),(f),(f,n),(f,n),(f),(f),(f)->(n),(n)",
             cache=True)
def _disturbance_g(flags, r_b, inertia_b, mu, v_rel_b, rho, sun_hat_b, pressure, mag_b, m_res_b,
                   area, normal, cop, cd, rho_s, rho_d, torque_out, force_out):
    disturbance_torque_force_k(flags, r_b, inertia_b, mu, v_rel_b, rho, sun_hat_b, pressure,
                               mag_b, m_res_b, area, normal, cop, cd, rho_s, rho_d, torque_out,
                               force_out)


# ------------------------------------------------------------------------------------------
# validation helpers
# ------------------------------------------------------------------------------------------


def _f8(name: str, x: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _vec(name: str, x: ArrayLike, n: int = 3) -> NDArray[np.float64]:
    arr = _f8(name, x)
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ValueError(f"{name} must have shape (..., {n}), got {arr.shape}")
    return arr


def _nonneg(name: str, x: ArrayLike) -> NDArray[np.float64]:
    arr = _f8(name, x)
    if np.any(arr < 0.0):
        raise ValueError(f"{name} must be >= 0, got min {float(arr.min())}")
    return arr


def _inertia(x: ArrayLike) -> NDArray[np.float64]:
    j = _f8("inertia_b", x)
    if j.ndim < 2 or j.shape[-2:] != (3, 3):
        raise ValueError(f"inertia_b must have shape (..., 3, 3), got {j.shape}")
    scale = max(float(np.max(np.abs(j))), np.finfo(float).tiny)
    if np.max(np.abs(j - np.swapaxes(j, -1, -2))) > 1e-12 * scale:
        raise ValueError("inertia_b must be symmetric")
    return j


def _position(r_b: ArrayLike) -> NDArray[np.float64]:
    r = _vec("r_b", r_b)
    if np.any(np.linalg.norm(r, axis=-1) <= 0.0):
        raise ValueError("r_b must be non-zero (position from the Earth's centre)")
    return r


def validate_facets(facets: Facets, unit_tol: float = UNIT_TOL) -> Facets:
    """Check a facet set; return it as C-contiguous float64 arrays.

    Shapes: area_m2, cd, rho_s, rho_d (..., F); normal_b, cop_b (..., F, 3). ValueError for
    other shapes, non-finite values, area_m2 < 0, cd < 0, non-unit normals (| |n| - 1 | >
    unit_tol), rho_s or rho_d outside [0, 1] or rho_s + rho_d > 1.
    """
    if not isinstance(facets, Facets):
        raise ValueError(f"facets must be a Facets tuple, got {type(facets).__name__}")
    arrs = {k: np.ascontiguousarray(_f8(k, v)) for k, v in facets._asdict().items()}
    shape = arrs["area_m2"].shape
    if len(shape) == 0 or shape[-1] == 0:
        raise ValueError(f"area_m2 must have shape (..., F) with F >= 1, got {shape}")
    for k in ("cd", "rho_s", "rho_d"):
        if arrs[k].shape != shape:
            raise ValueError(f"{k} must have the shape of area_m2 {shape}, got {arrs[k].shape}")
    for k in ("normal_b", "cop_b"):
        if arrs[k].shape != (*shape, 3):
            raise ValueError(f"{k} must have shape {(*shape, 3)}, got {arrs[k].shape}")
    for k in ("area_m2", "cd"):
        _nonneg(k, arrs[k])
    norm_err = np.abs(np.linalg.norm(arrs["normal_b"], axis=-1) - 1.0)
    if np.any(norm_err > unit_tol):
        raise ValueError(f"normal_b must be unit vectors (max | |n| - 1 | = "
                         f"{float(norm_err.max()):.3g} > {unit_tol:g})")
    rs, rd = arrs["rho_s"], arrs["rho_d"]
    if np.any((rs < 0) | (rs > 1) | (rd < 0) | (rd > 1)) or np.any(rs + rd > 1.0 + 1e-12):
        raise ValueError("rho_s, rho_d must lie in [0, 1] with rho_s + rho_d <= 1")
    return Facets(**arrs)


# ------------------------------------------------------------------------------------------
# facet builders
# ------------------------------------------------------------------------------------------


def _per_face(name: str, x: ArrayLike, n: int) -> NDArray[np.float64]:
    arr = _f8(name, x)
    if arr.shape not in ((), (n,)):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got {arr.shape}")
    return np.ascontiguousarray(np.broadcast_to(arr, (n,)))


def box_facets(
    size_m: ArrayLike | str,
    com_offset_m: ArrayLike = (0.0, 0.0, 0.0),
    cd: ArrayLike = 2.2,
    rho_s: ArrayLike = 0.0,
    rho_d: ArrayLike = 0.0,
) -> Facets:
    """Six facets of a rectangular box with edges along the body axes.

    size_m (3,) edge lengths [m] along body x, y, z, or a key of CUBESAT_SIZES_M ("1U", "3U",
    "6U"); com_offset_m (3,) position of the centre of mass relative to the box's geometric
    centre [m] (must lie inside the box); cd, rho_s, rho_d scalars or (6,) per face. Faces in
    the order +x, -x, +y, -y, +z, -z; the centre of pressure of each is its centroid.
    """
    if isinstance(size_m, str):
        if size_m not in CUBESAT_SIZES_M:
            raise ValueError(f"unknown CubeSat size {size_m!r}; known: {list(CUBESAT_SIZES_M)}")
        size_m = CUBESAT_SIZES_M[size_m]
    size = _vec("size_m", size_m)
    com = _vec("com_offset_m", com_offset_m)
    if size.shape != (3,) or com.shape != (3,):
        raise ValueError("size_m and com_offset_m must have shape (3,)")
    if np.any(size <= 0.0):
        raise ValueError(f"size_m must be > 0, got {size.tolist()}")
    if np.any(np.abs(com) >= 0.5 * size):
        raise ValueError(f"com_offset_m {com.tolist()} must lie inside the box {size.tolist()}")
    normal = np.zeros((6, 3))
    area = np.empty(6)
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        for s, sign in enumerate((1.0, -1.0)):
            normal[2 * axis + s, axis] = sign
            area[2 * axis + s] = size[others[0]] * size[others[1]]
    cop = normal * (0.5 * size) - com
    return validate_facets(Facets(area, normal, cop, _per_face("cd", cd, 6),
                                  _per_face("rho_s", rho_s, 6), _per_face("rho_d", rho_d, 6)))


def panel_facets(
    centre_m: ArrayLike,
    normal_b: ArrayLike,
    area_m2: float,
    com_offset_m: ArrayLike = (0.0, 0.0, 0.0),
    cd: ArrayLike = 2.2,
    rho_s: ArrayLike = 0.0,
    rho_d: ArrayLike = 0.0,
) -> Facets:
    """Thin flat panel (e.g. a deployed solar wing) as two facets: front (+normal_b), back.

    centre_m (3,) panel centroid relative to the same reference as com_offset_m (the box's
    geometric centre) [m]; normal_b (3,) front-face normal (normalised here); area_m2 one side
    [m^2]; cd, rho_s, rho_d scalars or (2,) for (front, back) (e.g. cells on the front, a
    painted back). Edges and shadowing between panel and bus are ignored (module docstring).
    """
    centre = _vec("centre_m", centre_m)
    n = _vec("normal_b", normal_b)
    com = _vec("com_offset_m", com_offset_m)
    if centre.shape != (3,) or n.shape != (3,) or com.shape != (3,):
        raise ValueError("centre_m, normal_b and com_offset_m must have shape (3,)")
    nn = float(np.linalg.norm(n))
    if nn <= 0.0:
        raise ValueError("normal_b must be non-zero")
    n = n / nn
    area = _nonneg("area_m2", area_m2)
    if area.shape != ():
        raise ValueError("area_m2 must be a scalar")
    cop = np.stack([centre - com, centre - com])
    return validate_facets(Facets(np.full(2, float(area)), np.stack([n, -n]), cop,
                                  _per_face("cd", cd, 2), _per_face("rho_s", rho_s, 2),
                                  _per_face("rho_d", rho_d, 2)))


def concat_facets(*sets: Facets) -> Facets:
    """Join facet sets (e.g. box_facets(...) and two panel_facets(...)) along the facet axis."""
    if not sets:
        raise ValueError("concat_facets needs at least one facet set")
    sets = tuple(validate_facets(s) for s in sets)
    vector_fields = ("normal_b", "cop_b")  # (..., F, 3): join on axis -2; the rest on -1
    return Facets(**{
        k: np.ascontiguousarray(np.concatenate([getattr(s, k) for s in sets],
                                               axis=-2 if k in vector_fields else -1))
        for k in Facets._fields
    })


def tile_facets(facets: Facets, n: int) -> Facets:
    """Copy one facet set (F,) for N spacecraft: arrays (N, F) and (N, F, 3), for the batch."""
    f = validate_facets(facets)
    if f.area_m2.ndim != 1:
        raise ValueError("tile_facets takes a single facet set with area_m2 of shape (F,)")
    if int(n) < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    # always a copy: for n = 1 ascontiguousarray would return the read-only broadcast view, and
    # read-only arrays are another numba type (a second compilation of every kernel)
    return Facets(*(np.array(np.broadcast_to(a, (int(n), *a.shape)), order="C") for a in f))


# ------------------------------------------------------------------------------------------
# public API (validate, broadcast over leading axes)
# ------------------------------------------------------------------------------------------


def disturbance_flags(names: int | str | Iterable[str]) -> int:
    """Bitmask from term names (keys of DISTURBANCE_FLAGS, or "all"/"none"), or check an int."""
    if isinstance(names, (int, np.integer)) and not isinstance(names, bool):
        if not 0 <= int(names) <= DIST_ALL:
            raise ValueError(f"disturbance mask must lie in [0, {DIST_ALL}], got {names}")
        return int(names)
    if isinstance(names, str):
        names = [names]
    mask = 0
    for name in names:
        if name == "all":
            mask |= DIST_ALL
        elif name == "none":
            continue
        elif name in DISTURBANCE_FLAGS:
            mask |= DISTURBANCE_FLAGS[name]
        else:
            raise ValueError(f"unknown disturbance {name!r}; known: "
                             f"{[*DISTURBANCE_FLAGS, 'all', 'none']}")
    return mask


def eddy_current_torque(k_e_m4_ohm: ArrayLike, omega_bi_b: ArrayLike,
                        mag_b: ArrayLike) -> NDArray[np.float64]:
    """Eddy-current damping torque (..., 3) [N m] = k_e (omega x B) x B (body axes), for a
    coefficient k_e_m4_ohm [m^4/Ohm] >= 0 (scalar or (...,)), rates omega_bi_b [rad/s] and
    fields mag_b [T] (..., 3). Slow-rotation model: omega much below the structure's inverse
    magnetic diffusion time (docs/environment.md)."""
    k = _nonneg("k_e_m4_ohm", k_e_m4_ohm)
    w = _vec("omega_bi_b", omega_bi_b)
    b = _vec("mag_b", mag_b)
    return k[..., None] * np.cross(np.cross(w, b), b)


def gravity_gradient_torque(
    r_b: ArrayLike, inertia_b: ArrayLike, mu_m3_s2: float = MU_EARTH_M3_S2
) -> NDArray[np.float64]:
    """Gravity-gradient torque (..., 3) [N m] from r_b (..., 3) [m], inertia_b (..., 3, 3)."""
    return _gravity_gradient_g(_position(r_b), _inertia(inertia_b), _nonneg("mu_m3_s2", mu_m3_s2))


def aero_force_torque(
    v_rel_b: ArrayLike, rho_kg_m3: ArrayLike, facets: Facets
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Drag (force_b, torque_b) (..., 3) [N, N m] from v_rel_b (..., 3) [m/s], rho (...)."""
    f = validate_facets(facets)
    return _aero_g(_vec("v_rel_b", v_rel_b), _nonneg("rho_kg_m3", rho_kg_m3), f.area_m2,
                   f.normal_b, f.cop_b, f.cd)


def srp_force_torque(
    sun_hat_b: ArrayLike, pressure_n_m2: ArrayLike, facets: Facets
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """SRP (force_b, torque_b) (..., 3) [N, N m] from sun_hat_b (..., 3), pressure (...)."""
    f = validate_facets(facets)
    return _srp_g(_vec("sun_hat_b", sun_hat_b), _nonneg("pressure_n_m2", pressure_n_m2),
                  f.area_m2, f.normal_b, f.cop_b, f.rho_s, f.rho_d)


def residual_dipole_torque(m_res_b: ArrayLike, mag_b: ArrayLike) -> NDArray[np.float64]:
    """Residual-dipole torque m_res_b x mag_b (..., 3) [N m]; m [A m^2], B [T]."""
    return _residual_dipole_g(_vec("m_res_b", m_res_b), _vec("mag_b", mag_b))


def disturbance_torque_force(
    flags: int | str | Iterable[str],
    facets: Facets,
    r_b: ArrayLike,
    inertia_b: ArrayLike,
    v_rel_b: ArrayLike,
    rho_kg_m3: ArrayLike,
    sun_hat_b: ArrayLike,
    pressure_n_m2: ArrayLike,
    mag_b: ArrayLike,
    m_res_b: ArrayLike,
    mu_m3_s2: float = MU_EARTH_M3_S2,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Total (torque_b, force_b) (..., 3) [N m, N] of the enabled terms, broadcast.

    flags: bitmask or names (disturbance_flags). Vectors (..., 3), inertia_b (..., 3, 3),
    rho_kg_m3 and pressure_n_m2 (...); facets (F,) or with matching leading axes.
    """
    mask = disturbance_flags(flags)
    f = validate_facets(facets)
    return _disturbance_g(np.int64(mask), _position(r_b), _inertia(inertia_b),
                          _nonneg("mu_m3_s2", mu_m3_s2), _vec("v_rel_b", v_rel_b),
                          _nonneg("rho_kg_m3", rho_kg_m3), _vec("sun_hat_b", sun_hat_b),
                          _nonneg("pressure_n_m2", pressure_n_m2), _vec("mag_b", mag_b),
                          _vec("m_res_b", m_res_b), f.area_m2, f.normal_b, f.cop_b, f.cd,
                          f.rho_s, f.rho_d)
