"""Reference frames: ECI <-> ECEF, WGS-84 geodetic, geocentric spherical, NED, Hill and LVLH.

Frame names and direction-cosine matrices follow the project convention: ``dcm_ba`` maps
components in frame ``a`` to components in frame ``b`` (``r_e = dcm_ei @ r_i``).

ECI and ECEF as modelled here
-----------------------------
``ECI`` (``_i``) has the J2000/GCRF axes: x to the mean equinox of J2000, z to the J2000 mean
pole. ``ECEF`` (``_e``) is *those axes rotated about their own z axis by GMST*:

    r_e = R3(GMST(jd_ut1)) r_i,    R3(t) = [[cos t, sin t, 0], [-sin t, cos t, 0], [0, 0, 1]].

That is, the Earth is modelled as spinning about the fixed J2000 z axis, with its prime
meridian at hour angle GMST (IAU-1982, :func:`cubesat_env.timescale.gmst_rad_k`) from the
J2000 x axis. The true GCRF -> ITRF chain (IAU-76/FK5: W R3(GAST) N P) is truncated to
R3(GMST): precession P, nutation N (and the equation of equinoxes in GAST) and polar motion W
are neglected. Precession dominates: the IAU-76 precession matrix from J2000.0 to 2025.0 is a
rotation of 0.349 deg (1257 arcsec; 0.279 deg at 2020.0, 0.419 deg at 2030.0, growing
0.0140 deg/yr); nutation adds at most ~0.005 deg and polar motion ~1e-4 deg. So at 2025 the
ECEF here sits 0.35 deg from ITRF: 42.7 km at a 7000 km orbit radius, and sub-satellite
latitude/longitude errors of up to ~0.35 deg. That is well inside the accuracy needed to look
up the geomagnetic field for attitude work; it is not an orbit-determination-grade frame.
UT1 is taken as UTC (a further <= 6.6e-5 rad, see :mod:`cubesat_env.timescale`).

The ECEF velocity includes the transport term, ``v_e = R3 (v_i - w x r_i)`` with
``w = [0, 0, dGMST/dt]``. The rate used is the derivative of the GMST model (7.2921158553e-5
rad/s), not the WGS-84 ``OMEGA_EARTH_RAD_S`` (7.292115e-5 rad/s, 1.2e-7 relatively lower,
6e-5 m/s at 7000 km), so that ``v_e`` is exactly the time derivative of ``r_e``.

Local frames
------------
* NED (``_ned``): x north, y east, z down, on the WGS-84 normal for geodetic latitude
  (:func:`dcm_ned_e`); pass geocentric latitude to get the geocentric (spherical) NED.
* ENV (``_env``): east, north, vertical-up (Montalvo eq 53), ``b_ned = dcm_ned_env @ b_env``.
* Hill (``_hill``, :func:`dcm_hill_i`): x = r/|r| (radial out), z = h/|h| (orbit normal,
  h = r x v), y = z x x (along-track for a circular orbit). This is Basilisk's Hill frame
  {o_r, o_theta, o_h}, Vallado's RSW, the CCSDS RTN frame, and Orekit's ``LOFType.LVLH``.
* LVLH (``_lvlh``, :func:`dcm_lvlh_i`): z = -r/|r| (nadir), y = -h/|h|, x = y x z (along
  velocity for a circular orbit). This is the CCSDS/ISS-style LVLH (Orekit
  ``LOFType.LVLH_CCSDS``, JEOD's LVLH, Fehse's V-bar/H-bar/R-bar frame). Note the two
  conventions both go by "LVLH" in the literature; in this project ``lvlh`` means this one.

Kernels (``*_k``) are ``numba.njit(cache=True)`` functions on one element; vector results
go into ``out`` arrays, which must not alias the inputs. Public functions broadcast over
leading axes (vectors ``(..., 3)``, angles and dates ``(...)``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from cubesat_env.constants import WGS84_A_M, WGS84_F
from cubesat_env.timescale import gmst_rad_k, gmst_rate_rad_s_k

__all__ = [
    "dcm_ned_env",
    "dcm_lvlh_hill",
    "dcm_ei_k",
    "eci_to_ecef_k",
    "ecef_to_eci_k",
    "eci_to_ecef_state_k",
    "ecef_to_eci_state_k",
    "geodetic_to_ecef_k",
    "ecef_to_geodetic_k",
    "spherical_from_cartesian_k",
    "cartesian_from_spherical_k",
    "dcm_ned_e_k",
    "dcm_hill_i_k",
    "dcm_lvlh_i_k",
    "dcm_ei",
    "eci_to_ecef",
    "ecef_to_eci",
    "eci_to_ecef_state",
    "ecef_to_eci_state",
    "geodetic_to_ecef",
    "ecef_to_geodetic",
    "spherical_from_cartesian",
    "cartesian_from_spherical",
    "dcm_ned_e",
    "dcm_hill_i",
    "dcm_lvlh_i",
]

#: ENV (east, north, vertical-up) -> NED permutation, Montalvo eq 53. Symmetric, own inverse.
dcm_ned_env = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
dcm_ned_env.setflags(write=False)

#: Hill (radial, along-track, normal) -> CCSDS LVLH: x_lvlh = y_hill, y_lvlh = -z_hill,
#: z_lvlh = -x_hill. ``dcm_lvlh_i = dcm_lvlh_hill @ dcm_hill_i``.
dcm_lvlh_hill = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
dcm_lvlh_hill.setflags(write=False)

_EYE3 = np.eye(3)
_EYE3.setflags(write=False)
#: WGS-84 first eccentricity squared [-] and its square.
_E2 = WGS84_F * (2.0 - WGS84_F)
_E4 = _E2 * _E2


# --------------------------------------------------------------------------------------
# kernels: ECI <-> ECEF
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _rz_apply_k(c, s, v, out):
    """out = R3(t) v with c = cos t, s = sin t (frame rotation about z by angle t)."""
    x = v[0]
    y = v[1]
    out[0] = c * x + s * y
    out[1] = -s * x + c * y
    out[2] = v[2]


@njit(cache=True)
def dcm_ei_k(jd_ut1, out):
    """ECI -> ECEF DCM (3,3) at UT1 Julian date ``jd_ut1`` [day]: R3(GMST)."""
    t = gmst_rad_k(jd_ut1)
    c = math.cos(t)
    s = math.sin(t)
    for j in range(3):
        _rz_apply_k(c, s, _EYE3[j], out[:, j])


@njit(cache=True)
def eci_to_ecef_k(r_i, jd_ut1, out):
    """out = r_e = dcm_ei(jd_ut1) @ r_i, any ECI 3-vector (position [m] or direction)."""
    t = gmst_rad_k(jd_ut1)
    _rz_apply_k(math.cos(t), math.sin(t), r_i, out)


@njit(cache=True)
def ecef_to_eci_k(r_e, jd_ut1, out):
    """out = r_i = dcm_ei(jd_ut1).T @ r_e."""
    t = gmst_rad_k(jd_ut1)
    _rz_apply_k(math.cos(t), -math.sin(t), r_e, out)


@njit(cache=True)
def eci_to_ecef_state_k(r_i, v_i, jd_ut1, r_e_out, v_e_out):
    """ECI position [m] and velocity [m/s] -> ECEF: r_e = R r_i, v_e = R v_i - w x r_e."""
    t = gmst_rad_k(jd_ut1)
    c = math.cos(t)
    s = math.sin(t)
    w = gmst_rate_rad_s_k(jd_ut1)
    _rz_apply_k(c, s, r_i, r_e_out)
    _rz_apply_k(c, s, v_i, v_e_out)
    v_e_out[0] += w * r_e_out[1]
    v_e_out[1] -= w * r_e_out[0]


@njit(cache=True)
def ecef_to_eci_state_k(r_e, v_e, jd_ut1, r_i_out, v_i_out):
    """ECEF position [m] and velocity [m/s] -> ECI: r_i = R^T r_e, v_i = R^T v_e + w x r_i."""
    t = gmst_rad_k(jd_ut1)
    c = math.cos(t)
    s = math.sin(t)
    w = gmst_rate_rad_s_k(jd_ut1)
    _rz_apply_k(c, -s, r_e, r_i_out)
    _rz_apply_k(c, -s, v_e, v_i_out)
    v_i_out[0] -= w * r_i_out[1]
    v_i_out[1] += w * r_i_out[0]


# --------------------------------------------------------------------------------------
# kernels: geodetic, spherical
# --------------------------------------------------------------------------------------


@njit(cache=True)
def geodetic_to_ecef_k(lat_rad, lon_rad, alt_m, out):
    """WGS-84 geodetic latitude/longitude [rad], ellipsoidal height [m] -> r_e [m]."""
    sl = math.sin(lat_rad)
    cl = math.cos(lat_rad)
    n = WGS84_A_M / math.sqrt(1.0 - _E2 * sl * sl)
    rxy = (n + alt_m) * cl
    out[0] = rxy * math.cos(lon_rad)
    out[1] = rxy * math.sin(lon_rad)
    out[2] = (n * (1.0 - _E2) + alt_m) * sl


@njit(cache=True)
def ecef_to_geodetic_k(r_e):
    """r_e [m] -> WGS-84 ``(lat_rad, lon_rad, alt_m)``, exact closed form (Vermeille 2004).

    lat in [-pi/2, pi/2], lon in (-pi, pi]. Exact (to float64 rounding, ~1e-9 m) everywhere
    outside the ellipsoid's evolute, i.e. for |r| beyond ~43 km from the Earth's centre; that
    covers every altitude above -6300 km. Poles and equator need no special case.
    """
    x = r_e[0]
    y = r_e[1]
    z = r_e[2]
    rxy = math.hypot(x, y)
    p = (rxy / WGS84_A_M) ** 2
    q = (1.0 - _E2) * (z / WGS84_A_M) ** 2
    r = (p + q - _E4) / 6.0
    s = _E4 * p * q / (4.0 * r * r * r)
    t = (1.0 + s + math.sqrt(s * (2.0 + s))) ** (1.0 / 3.0)
    u = r * (1.0 + t + 1.0 / t)
    v = math.sqrt(u * u + _E4 * q)
    w = _E2 * (u + v - q) / (2.0 * v)
    k = math.sqrt(u + v + w * w) - w
    d = k * rxy / (k + _E2)
    dz = math.hypot(d, z)
    lat = 2.0 * math.atan2(z, d + dz)
    alt = (k + _E2 - 1.0) / k * dz
    return lat, math.atan2(y, x), alt


@njit(cache=True)
def spherical_from_cartesian_k(r):
    """Geocentric spherical coordinates of r [m]: ``(rho_m, colat_rad, lon_rad)``.

    Montalvo eq 51: rho = |r|, theta_E = acos(z/rho) (colatitude, evaluated as the
    equivalent, pole-safe atan2(sqrt(x^2+y^2), z)), psi_E = atan2(y, x) (longitude). Eq 52's
    latitude is pi/2 - colat (geocentric, not geodetic).
    """
    rxy = math.hypot(r[0], r[1])
    return math.hypot(rxy, r[2]), math.atan2(rxy, r[2]), math.atan2(r[1], r[0])


@njit(cache=True)
def cartesian_from_spherical_k(rho_m, colat_rad, lon_rad, out):
    """Inverse of :func:`spherical_from_cartesian_k`: out = r [m]."""
    sc = math.sin(colat_rad)
    out[0] = rho_m * sc * math.cos(lon_rad)
    out[1] = rho_m * sc * math.sin(lon_rad)
    out[2] = rho_m * math.cos(colat_rad)


# --------------------------------------------------------------------------------------
# kernels: local frames
# --------------------------------------------------------------------------------------


@njit(cache=True)
def dcm_ned_e_k(lat_rad, lon_rad, out):
    """ECEF -> NED DCM (3,3); rows are north, east, down in ECEF components.

    Geodetic ``lat_rad`` gives the WGS-84 NED (down along the ellipsoid normal); geocentric
    latitude gives the spherical NED (down to the Earth's centre).
    """
    dcm_ned_e_trig_k(math.sin(lat_rad), math.cos(lat_rad), math.sin(lon_rad),
                     math.cos(lon_rad), out)


@njit(cache=True, inline="always")
def dcm_ned_e_trig_k(sl, cl, so, co, out):
    """:func:`dcm_ned_e_k` from sin and cos of latitude (sl, cl) and longitude (so, co)."""
    out[0, 0] = -sl * co
    out[0, 1] = -sl * so
    out[0, 2] = cl
    out[1, 0] = -so
    out[1, 1] = co
    out[1, 2] = 0.0
    out[2, 0] = -cl * co
    out[2, 1] = -cl * so
    out[2, 2] = -sl


@njit(cache=True)
def dcm_hill_i_k(r_i, v_i, out):
    """ECI -> Hill DCM (3,3) from r_i [m], v_i [m/s]; rows o_r, o_theta, o_h (see module doc).

    Undefined (nan) for r x v = 0.
    """
    rn = math.sqrt(r_i[0] ** 2 + r_i[1] ** 2 + r_i[2] ** 2)
    hx = r_i[1] * v_i[2] - r_i[2] * v_i[1]
    hy = r_i[2] * v_i[0] - r_i[0] * v_i[2]
    hz = r_i[0] * v_i[1] - r_i[1] * v_i[0]
    hn = math.sqrt(hx * hx + hy * hy + hz * hz)
    for j in range(3):
        out[0, j] = r_i[j] / rn
    out[2, 0] = hx / hn
    out[2, 1] = hy / hn
    out[2, 2] = hz / hn
    out[1, 0] = out[2, 1] * out[0, 2] - out[2, 2] * out[0, 1]
    out[1, 1] = out[2, 2] * out[0, 0] - out[2, 0] * out[0, 2]
    out[1, 2] = out[2, 0] * out[0, 1] - out[2, 1] * out[0, 0]


@njit(cache=True)
def dcm_lvlh_i_k(r_i, v_i, out):
    """ECI -> CCSDS LVLH DCM (3,3): rows y_hill, -z_hill, -x_hill (z nadir, y = -h_hat)."""
    dcm_hill_i_k(r_i, v_i, out)
    for j in range(3):
        x_hill = out[0, j]
        out[0, j] = out[1, j]
        out[1, j] = -out[2, j]
        out[2, j] = -x_hill


# --------------------------------------------------------------------------------------
# batch loops (flattened, contiguous float64)
# --------------------------------------------------------------------------------------


@njit(cache=True)
def _dcm_ei_batch(jd, out):
    for k in range(jd.shape[0]):
        dcm_ei_k(jd[k], out[k])


@njit(cache=True)
def _eci_to_ecef_batch(r, jd, out):
    for k in range(jd.shape[0]):
        eci_to_ecef_k(r[k], jd[k], out[k])


@njit(cache=True)
def _ecef_to_eci_batch(r, jd, out):
    for k in range(jd.shape[0]):
        ecef_to_eci_k(r[k], jd[k], out[k])


@njit(cache=True)
def _eci_to_ecef_state_batch(r, v, jd, r_out, v_out):
    for k in range(jd.shape[0]):
        eci_to_ecef_state_k(r[k], v[k], jd[k], r_out[k], v_out[k])


@njit(cache=True)
def _ecef_to_eci_state_batch(r, v, jd, r_out, v_out):
    for k in range(jd.shape[0]):
        ecef_to_eci_state_k(r[k], v[k], jd[k], r_out[k], v_out[k])


@njit(cache=True)
def _geodetic_to_ecef_batch(lat, lon, alt, out):
    for k in range(lat.shape[0]):
        geodetic_to_ecef_k(lat[k], lon[k], alt[k], out[k])


@njit(cache=True)
def _ecef_to_geodetic_batch(r, out):
    for k in range(r.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = ecef_to_geodetic_k(r[k])


@njit(cache=True)
def _spherical_from_cartesian_batch(r, out):
    for k in range(r.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = spherical_from_cartesian_k(r[k])


@njit(cache=True)
def _cartesian_from_spherical_batch(rho, colat, lon, out):
    for k in range(rho.shape[0]):
        cartesian_from_spherical_k(rho[k], colat[k], lon[k], out[k])


@njit(cache=True)
def _dcm_ned_e_batch(lat, lon, out):
    for k in range(lat.shape[0]):
        dcm_ned_e_k(lat[k], lon[k], out[k])


@njit(cache=True)
def _dcm_hill_i_batch(r, v, out):
    for k in range(r.shape[0]):
        dcm_hill_i_k(r[k], v[k], out[k])


@njit(cache=True)
def _dcm_lvlh_i_batch(r, v, out):
    for k in range(r.shape[0]):
        dcm_lvlh_i_k(r[k], v[k], out[k])


def _prep(
    vectors: tuple[ArrayLike, ...], scalars: tuple[ArrayLike, ...]
) -> tuple[tuple[int, ...], list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """Broadcast (..., 3) vectors and (...) scalars together; return batch shape and flat copies."""
    vecs = [np.asarray(v, dtype=np.float64) for v in vectors]
    scals = [np.asarray(s, dtype=np.float64) for s in scalars]
    for v in vecs:
        if v.ndim == 0 or v.shape[-1] != 3:
            raise ValueError(f"expected a (..., 3) vector array, got shape {v.shape}")
    shape = np.broadcast_shapes(*(v.shape[:-1] for v in vecs), *(s.shape for s in scals))
    flat_v = [np.ascontiguousarray(np.broadcast_to(v, (*shape, 3))).reshape(-1, 3) for v in vecs]
    flat_s = [np.ascontiguousarray(np.broadcast_to(s, shape)).ravel() for s in scals]
    return shape, flat_v, flat_s


def _n(shape: tuple[int, ...]) -> int:
    return math.prod(shape)


def _split3(out: NDArray[np.float64], shape: tuple[int, ...]) -> tuple[ArrayLike, ...]:
    """(N, 3) kernel triples -> three arrays of the batch shape (scalars for shape ())."""
    return tuple(out[:, i].reshape(shape)[()] for i in range(3))


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------


def dcm_ei(jd_ut1: ArrayLike) -> NDArray[np.float64]:
    """ECI -> ECEF DCM, shape (..., 3, 3), at UT1 Julian dates ``jd_ut1`` (...) [day]."""
    shape, _, (jd,) = _prep((), (jd_ut1,))
    out = np.empty((_n(shape), 3, 3))
    _dcm_ei_batch(jd, out)
    return out.reshape((*shape, 3, 3))


def eci_to_ecef(r_i: ArrayLike, jd_ut1: ArrayLike) -> NDArray[np.float64]:
    """ECI vectors (..., 3) -> ECEF (..., 3) (rotation only: positions or directions)."""
    shape, (r,), (jd,) = _prep((r_i,), (jd_ut1,))
    out = np.empty((_n(shape), 3))
    _eci_to_ecef_batch(r, jd, out)
    return out.reshape((*shape, 3))


def ecef_to_eci(r_e: ArrayLike, jd_ut1: ArrayLike) -> NDArray[np.float64]:
    """ECEF vectors (..., 3) -> ECI (..., 3); inverse of :func:`eci_to_ecef`."""
    shape, (r,), (jd,) = _prep((r_e,), (jd_ut1,))
    out = np.empty((_n(shape), 3))
    _ecef_to_eci_batch(r, jd, out)
    return out.reshape((*shape, 3))


def eci_to_ecef_state(
    r_i: ArrayLike, v_i: ArrayLike, jd_ut1: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ECI position [m] / velocity [m/s] (..., 3) -> ECEF ``(r_e, v_e)``, v_e = R(v_i - w x r_i)."""
    shape, (r, v), (jd,) = _prep((r_i, v_i), (jd_ut1,))
    r_out = np.empty((_n(shape), 3))
    v_out = np.empty((_n(shape), 3))
    _eci_to_ecef_state_batch(r, v, jd, r_out, v_out)
    return r_out.reshape((*shape, 3)), v_out.reshape((*shape, 3))


def ecef_to_eci_state(
    r_e: ArrayLike, v_e: ArrayLike, jd_ut1: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ECEF position [m] / velocity [m/s] (..., 3) -> ECI ``(r_i, v_i)``; inverse of the above."""
    shape, (r, v), (jd,) = _prep((r_e, v_e), (jd_ut1,))
    r_out = np.empty((_n(shape), 3))
    v_out = np.empty((_n(shape), 3))
    _ecef_to_eci_state_batch(r, v, jd, r_out, v_out)
    return r_out.reshape((*shape, 3)), v_out.reshape((*shape, 3))


def geodetic_to_ecef(
    lat_rad: ArrayLike, lon_rad: ArrayLike, alt_m: ArrayLike
) -> NDArray[np.float64]:
    """WGS-84 geodetic latitude, longitude [rad] and height [m], (...) -> r_e [m] (..., 3)."""
    shape, _, (lat, lon, alt) = _prep((), (lat_rad, lon_rad, alt_m))
    out = np.empty((_n(shape), 3))
    _geodetic_to_ecef_batch(lat, lon, alt, out)
    return out.reshape((*shape, 3))


def ecef_to_geodetic(r_e: ArrayLike) -> tuple[ArrayLike, ArrayLike, ArrayLike]:
    """r_e [m] (..., 3) -> WGS-84 ``(lat_rad, lon_rad, alt_m)``, each (...); exact closed form."""
    shape, (r,), _ = _prep((r_e,), ())
    out = np.empty((_n(shape), 3))
    _ecef_to_geodetic_batch(r, out)
    return _split3(out, shape)


def spherical_from_cartesian(r: ArrayLike) -> tuple[ArrayLike, ArrayLike, ArrayLike]:
    """r [m] (..., 3) -> geocentric ``(rho_m, colat_rad, lon_rad)``, each (...) (Montalvo eq 51).

    Use with r_e for geocentric colatitude/longitude. The seed's altitude rho - 6371393 m
    (eq 52, spherical Earth) is superseded by :func:`ecef_to_geodetic`.
    """
    shape, (rr,), _ = _prep((r,), ())
    out = np.empty((_n(shape), 3))
    _spherical_from_cartesian_batch(rr, out)
    return _split3(out, shape)


def cartesian_from_spherical(
    rho_m: ArrayLike, colat_rad: ArrayLike, lon_rad: ArrayLike
) -> NDArray[np.float64]:
    """Geocentric radius [m], colatitude, longitude [rad], (...) -> r [m] (..., 3)."""
    shape, _, (rho, colat, lon) = _prep((), (rho_m, colat_rad, lon_rad))
    out = np.empty((_n(shape), 3))
    _cartesian_from_spherical_batch(rho, colat, lon, out)
    return out.reshape((*shape, 3))


def dcm_ned_e(lat_rad: ArrayLike, lon_rad: ArrayLike) -> NDArray[np.float64]:
    """ECEF -> NED DCM (..., 3, 3) at latitude/longitude [rad] (...) (geodetic or geocentric).

    ``dcm_ned_e(pi/2 - theta_E, psi_E).T`` is Montalvo's T_IB(0, theta_E + pi, psi_E) (eq 54).
    """
    shape, _, (lat, lon) = _prep((), (lat_rad, lon_rad))
    out = np.empty((_n(shape), 3, 3))
    _dcm_ned_e_batch(lat, lon, out)
    return out.reshape((*shape, 3, 3))


def dcm_hill_i(r_i: ArrayLike, v_i: ArrayLike) -> NDArray[np.float64]:
    """ECI -> Hill DCM (..., 3, 3): x radial out, z orbit normal, y = z x x (Basilisk, RSW)."""
    shape, (r, v), _ = _prep((r_i, v_i), ())
    out = np.empty((_n(shape), 3, 3))
    _dcm_hill_i_batch(r, v, out)
    return out.reshape((*shape, 3, 3))


def dcm_lvlh_i(r_i: ArrayLike, v_i: ArrayLike) -> NDArray[np.float64]:
    """ECI -> CCSDS LVLH DCM (..., 3, 3): z nadir (-r_hat), y = -h_hat, x = y x z."""
    shape, (r, v), _ = _prep((r_i, v_i), ())
    out = np.empty((_n(shape), 3, 3))
    _dcm_lvlh_i_batch(r, v, out)
    return out.reshape((*shape, 3, 3))
