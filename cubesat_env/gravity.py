"""Earth gravity in ECI: point mass and the zonal harmonics J2..J6.

Model
-----
The axisymmetric (zonal) part of the geopotential, with ECI z taken as the Earth's spin axis
(the approximation of :mod:`cubesat_env.frames`: precession, nutation and polar motion are
neglected, so the field does not depend on time or on the Earth's rotation angle):

    Phi(r) = -(mu / r) [1 - sum_{n=2}^{N} J_n (R / r)^n P_n(sin phi)],     a = -grad Phi,

``Phi`` the specific potential energy [J/kg] (``v^2/2 + Phi`` is conserved), ``sin phi = z/r``
the sine of the geocentric latitude, ``P_n`` the Legendre polynomials, ``R = R_EARTH_EQ_M``.
The geodesist's potential is ``V = -Phi`` and its zonal part
``U = -(mu/r) sum J_n (R/r)^n P_n(sin phi)`` gives the perturbing acceleration ``+grad U``.
Differentiating term by term with ``d(sin phi)/dr = (z_hat - sin phi r_hat) / r`` gives

    a = (mu / r^2) sum_n J_n (R/r)^n [((n + 1) P_n + s P_n') r_hat - P_n' z_hat],   s = sin phi,

and with the Legendre recurrences ``(n + 1) P_n + s P_n' = P_{n+1}'`` and
``s P_{n+1}' - P_n' = (n + 1) P_{n+1}`` (both from the generating function; Arfken & Weber,
*Mathematical Methods for Physicists*, Legendre recurrence relations) its components are

    (a_x, a_y) = (mu / r^2) sum_n J_n (R/r)^n P_{n+1}'(s) (x, y) / r,
    a_z        = (mu / r^2) sum_n J_n (R/r)^n (n + 1) P_{n+1}(s),

evaluated with Bonnet's recursion ``n P_n = (2n - 1) s P_{n-1} - (n - 1) P_{n-2}`` and
``P_n' = n P_{n-1} + s P_{n-1}'`` (the first recurrence again) up to degree N + 1. Nothing
divides by cos phi, so the poles need no special case, and a_z has no cancellation between
two terms. Montenbruck & Gill, *Satellite Orbits* (2000), sec 3.2, give the same potential;
for n = 2 the sum reduces to Vallado's closed form (*Fundamentals of Astrodynamics and
Applications*, 4th ed., eq 8-30), which it reproduces to float64 round-off (2e-15 relative,
see tests/test_gravity.py).

Coefficients
------------
J_n = -sqrt(2n + 1) C_n0 from the fully normalised EGM96 zonal coefficients (Lemoine et al.,
*The Development of the Joint NASA GSFC and NIMA Geopotential Model EGM96*,
NASA/TP-1998-206861): C20 = -0.484165371736e-3, C30 = 0.957254173792e-6,
C40 = 0.539873863789e-6, C50 = 0.685323475630e-7, C60 = -0.149957994714e-6. EGM96 is used
because ``constants.J2_EARTH`` (1.08262668e-3) is the EGM96 J2 (EGM2008's tide-free C20 gives
1.0826261738e-3); J2 here is ``constants.J2_EARTH`` itself. EGM2008 (Pavlis et al. 2012)
differs in J3..J6 by 3e-5 (J6) to 2e-3 (J5) relatively. EGM96's own reference radius and GM
(6378136.3 m, 3.986004415e14 m^3/s^2) differ from the ``R_EARTH_EQ_M`` and ``mu`` used here by
1e-7 and 8e-10 relatively: a ~1e-6 relative change of each zonal term, far below the
truncation at degree 6 and the neglect of the tesseral terms (C22 alone is ~1e-3 of J2).

Model codes (``GRAVITY_MODELS``): 0 point mass, 1 point mass + J2, 2 point mass + J2..J6.
Kernels (``*_k``) are ``numba.njit(cache=True)`` on one position; vector results go into
``out``, which must not alias the inputs. An unknown model code gives NaN (kernels do not
raise). Public functions broadcast over leading axes and validate their inputs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ._checks import mode_code
from .constants import J2_EARTH, MU_EARTH_M3_S2, R_EARTH_EQ_M

__all__ = [
    "EGM96_CBAR_N0",
    "GRAVITY_MODELS",
    "ZONAL_J",
    "ZONAL_MAX_DEGREE",
    "accel_gravity",
    "accel_gravity_k",
    "accel_point_mass_k",
    "accel_zonal",
    "accel_zonal_k",
    "gravity_model_degree_k",
    "gravity_potential",
    "gravity_potential_k",
    "zonal_potential_k",
]

#: Gravity model names -> integer codes taken by the kernels.
GRAVITY_MODELS = {"point_mass": 0, "j2": 1, "zonal_j6": 2}
#: Highest zonal degree available.
ZONAL_MAX_DEGREE = 6
#: Fully normalised EGM96 zonal coefficients C_n0, n = 0..6 (Lemoine et al. 1998).
EGM96_CBAR_N0 = np.array([1.0, 0.0, -0.484165371736e-3, 0.957254173792e-6, 0.539873863789e-6,
                          0.685323475630e-7, -0.149957994714e-6])
EGM96_CBAR_N0.setflags(write=False)
#: Unnormalised zonal harmonics J_n = -sqrt(2n+1) C_n0, n = 0..6 (J0, J1 unused = 0); J2 is
#: ``constants.J2_EARTH``.
ZONAL_J = np.array([0.0, 0.0, J2_EARTH]
                   + [-math.sqrt(2.0 * n + 1.0) * EGM96_CBAR_N0[n] for n in range(3, 7)])
ZONAL_J.setflags(write=False)

# ------------------------------------------------------------------------------------------
# kernels
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def gravity_model_degree_k(model):
    """Highest zonal degree of a GRAVITY_MODELS code: 0 -> 0, 1 -> 2, 2 -> 6; -1 if unknown."""
    if model == 0:
        return 0
    if model == 1:
        return 2
    if model == 2:
        return ZONAL_MAX_DEGREE
    return -1


@njit(cache=True)
def _point_mass_xyz(x, y, z, mu_m3_s2):
    """-mu r / |r|^3 as a tuple (Montalvo eq 55 divided by the spacecraft mass)."""
    r2 = x * x + y * y + z * z
    k = -mu_m3_s2 / (r2 * math.sqrt(r2))
    return k * x, k * y, k * z


@njit(cache=True)
def _zonal_xyz(x, y, z, n_min, n_max, mu_m3_s2):
    """Zonal acceleration of degrees n_min..n_max (n_min >= 2) and its potential, as a tuple.

    Returns (ax, ay, az, phi): with c_n = J_n (R/r)^n, (ax, ay) = (mu/r^2) sum c_n
    P_{n+1}'(s) (x, y)/r, az = (mu/r^2) sum c_n (n+1) P_{n+1}(s) and phi = (mu/r) sum c_n P_n(s),
    the zonal part of Phi (module docstring). P and P' run to degree n_max + 1.
    """
    r2 = x * x + y * y + z * z
    r = math.sqrt(r2)
    s = z / r
    rho = R_EARTH_EQ_M / r
    p_nm2, p_nm1 = 1.0, s  # P_0, P_1
    dp_nm1 = 1.0  # P_1'
    rho_m = rho  # (R/r)^m of the degree m = n - 1 whose term step n completes
    sum_h = 0.0  # sum c_m P_{m+1}'
    sum_z = 0.0  # sum c_m (m + 1) P_{m+1}
    sum_p = 0.0  # sum c_m P_m
    for n in range(2, n_max + 2):
        p_n = ((2 * n - 1) * s * p_nm1 - (n - 1) * p_nm2) / n
        dp_n = n * p_nm1 + s * dp_nm1
        if n - 1 >= n_min:
            c = ZONAL_J[n - 1] * rho_m
            sum_h += c * dp_n
            sum_z += c * n * p_n
            sum_p += c * p_nm1
        rho_m *= rho
        p_nm2, p_nm1 = p_nm1, p_n
        dp_nm1 = dp_n
    k = mu_m3_s2 / r2
    kh = k * sum_h / r
    return kh * x, kh * y, k * sum_z, mu_m3_s2 / r * sum_p


@njit(cache=True)
def accel_point_mass_k(r_i, mu_m3_s2, out):
    """Point-mass gravity -mu r/|r|^3 [m/s^2] (3,) at r_i [m] (3,)."""
    out[0], out[1], out[2] = _point_mass_xyz(r_i[0], r_i[1], r_i[2], mu_m3_s2)


@njit(cache=True)
def accel_zonal_k(r_i, n_min, n_max, mu_m3_s2, out):
    """Zonal perturbing acceleration of degrees n_min..n_max [m/s^2] (3,) at r_i [m] (3,).

    Point mass excluded; 2 <= n_min, n_max <= ZONAL_MAX_DEGREE (NaN otherwise; an empty
    range n_max < n_min gives zero). n_min = n_max = 2 is the J2 term.
    """
    if n_min < 2 or n_max > ZONAL_MAX_DEGREE:
        for k in range(3):
            out[k] = math.nan
        return
    out[0], out[1], out[2], _ = _zonal_xyz(r_i[0], r_i[1], r_i[2], n_min, n_max, mu_m3_s2)


@njit(cache=True)
def zonal_potential_k(r_i, n_min, n_max, mu_m3_s2):
    """Zonal part of Phi, (mu/r) sum_{n_min}^{n_max} J_n (R/r)^n P_n(z/r) [J/kg] (NaN as above).

    Its negative gradient is accel_zonal_k.
    """
    if n_min < 2 or n_max > ZONAL_MAX_DEGREE:
        return math.nan
    return _zonal_xyz(r_i[0], r_i[1], r_i[2], n_min, n_max, mu_m3_s2)[3]


@njit(cache=True)
def accel_gravity_k(r_i, model, mu_m3_s2, out):
    """Gravity acceleration [m/s^2] (3,) at r_i [m] (3,) for a GRAVITY_MODELS code.

    Point mass plus the zonal terms J2..J_N of the model (N = gravity_model_degree_k).
    mu_m3_s2 scales every term (0 gives free space). Unknown model: NaN.
    """
    n_max = gravity_model_degree_k(model)
    if n_max < 0:
        for k in range(3):
            out[k] = math.nan
        return
    x, y, z = r_i[0], r_i[1], r_i[2]
    ax, ay, az = _point_mass_xyz(x, y, z, mu_m3_s2)
    if n_max >= 2:
        zx, zy, zz, _ = _zonal_xyz(x, y, z, 2, n_max, mu_m3_s2)
        ax += zx
        ay += zy
        az += zz
    out[0] = ax
    out[1] = ay
    out[2] = az


@njit(cache=True)
def gravity_potential_k(r_i, model, mu_m3_s2):
    """Specific potential energy Phi [J/kg] at r_i [m] (3,) with a = -grad Phi (NaN if unknown).

    Phi = -mu/r + (mu/r) sum_{n=2}^{N} J_n (R/r)^n P_n(z/r); v^2/2 + Phi is the conserved
    energy of motion in this field.
    """
    n_max = gravity_model_degree_k(model)
    if n_max < 0:
        return math.nan
    x, y, z = r_i[0], r_i[1], r_i[2]
    phi = -mu_m3_s2 / math.sqrt(x * x + y * y + z * z)
    if n_max >= 2:
        phi += _zonal_xyz(x, y, z, 2, n_max, mu_m3_s2)[3]
    return phi


# ------------------------------------------------------------------------------------------
# batch loops (flattened, contiguous float64)
# ------------------------------------------------------------------------------------------


@njit(cache=True)
def _accel_gravity_batch(r, model, mu, out):
    for k in range(r.shape[0]):
        accel_gravity_k(r[k], model, mu, out[k])


@njit(cache=True)
def _gravity_potential_batch(r, model, mu, out):
    for k in range(r.shape[0]):
        out[k] = gravity_potential_k(r[k], model, mu)


@njit(cache=True)
def _accel_zonal_batch(r, n_min, n_max, mu, out):
    for k in range(r.shape[0]):
        accel_zonal_k(r[k], n_min, n_max, mu, out[k])


# ------------------------------------------------------------------------------------------
# public API
# ------------------------------------------------------------------------------------------


def _model_code(model: str | int) -> int:
    """GRAVITY_MODELS code of a model name or code; ValueError if unknown."""
    return mode_code("gravity model", model, GRAVITY_MODELS)


def _flat_positions(r_i: ArrayLike) -> tuple[tuple[int, ...], NDArray[np.float64]]:
    r = np.asarray(r_i, dtype=np.float64)
    if r.ndim == 0 or r.shape[-1] != 3:
        raise ValueError(f"r_i must have shape (..., 3), got {r.shape}")
    if not np.all(np.isfinite(r)) or np.any(np.einsum("...k,...k->...", r, r) == 0.0):
        raise ValueError("r_i must be finite and nonzero")
    return r.shape[:-1], np.ascontiguousarray(r).reshape(-1, 3)


def accel_gravity(
    r_i: ArrayLike, model: str | int = "j2", mu_m3_s2: float = MU_EARTH_M3_S2
) -> NDArray[np.float64]:
    """Gravity acceleration [m/s^2] (..., 3) at ECI positions r_i [m] (..., 3).

    ``model``: a GRAVITY_MODELS name ("point_mass", "j2", "zonal_j6") or its code.
    """
    code = _model_code(model)
    shape, r = _flat_positions(r_i)
    out = np.empty_like(r)
    _accel_gravity_batch(r, code, float(mu_m3_s2), out)
    return out.reshape((*shape, 3))


def gravity_potential(
    r_i: ArrayLike, model: str | int = "j2", mu_m3_s2: float = MU_EARTH_M3_S2
) -> NDArray[np.float64]:
    """Specific potential energy Phi [J/kg] (...) at r_i [m] (..., 3); a = -grad Phi."""
    code = _model_code(model)
    shape, r = _flat_positions(r_i)
    out = np.empty(r.shape[0])
    _gravity_potential_batch(r, code, float(mu_m3_s2), out)
    return out.reshape(shape)[()]


def accel_zonal(
    r_i: ArrayLike, n_min: int = 2, n_max: int = ZONAL_MAX_DEGREE,
    mu_m3_s2: float = MU_EARTH_M3_S2,
) -> NDArray[np.float64]:
    """Zonal perturbing acceleration of degrees n_min..n_max [m/s^2] (..., 3), point mass excluded.

    Needs 2 <= n_min <= n_max <= ZONAL_MAX_DEGREE.
    """
    if not (isinstance(n_min, (int, np.integer)) and isinstance(n_max, (int, np.integer))
            and 2 <= n_min <= n_max <= ZONAL_MAX_DEGREE):
        raise ValueError(f"need integers 2 <= n_min <= n_max <= {ZONAL_MAX_DEGREE}, "
                         f"got n_min={n_min!r}, n_max={n_max!r}")
    shape, r = _flat_positions(r_i)
    out = np.empty_like(r)
    _accel_zonal_batch(r, int(n_min), int(n_max), float(mu_m3_s2), out)
    return out.reshape((*shape, 3))
