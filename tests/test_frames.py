"""Tests for cubesat_env.frames. Each test states its physical tolerance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from cubesat_env.constants import WGS84_A_M, WGS84_F
from cubesat_env.frames import (
    cartesian_from_spherical,
    dcm_ei,
    dcm_ei_k,
    dcm_hill_i,
    dcm_hill_i_k,
    dcm_lvlh_hill,
    dcm_lvlh_i,
    dcm_lvlh_i_k,
    dcm_ned_e,
    dcm_ned_e_k,
    dcm_ned_env,
    ecef_to_eci,
    ecef_to_eci_state,
    ecef_to_geodetic,
    ecef_to_geodetic_k,
    eci_to_ecef,
    eci_to_ecef_k,
    eci_to_ecef_state,
    eci_to_ecef_state_k,
    geodetic_to_ecef,
    geodetic_to_ecef_k,
    spherical_from_cartesian,
    spherical_from_cartesian_k,
)
from cubesat_env.timescale import gmst_rad, gmst_rate_rad_s, julian_date

WGS84_B_M = WGS84_A_M * (1.0 - WGS84_F)
MM = 1e-3  # geodetic requirement: 1 mm
JD_2025 = 2460676.5  # 2025-01-01 00:00 UTC, exactly representable
EPS = np.finfo(float).eps
ORTHO_TOL = 64 * EPS  # DCM orthonormality / determinant: a few EPS of rounding per entry


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def _random_jd(rng, n):
    return rng.uniform(julian_date(1990, 1, 1), julian_date(2050, 1, 1), n)


def _assert_rotation(c):
    eye = np.broadcast_to(np.eye(3), c.shape)
    assert np.max(np.abs(c @ np.swapaxes(c, -1, -2) - eye)) < ORTHO_TOL
    assert np.max(np.abs(np.linalg.det(c) - 1.0)) < ORTHO_TOL


def _random_orbits(rng, n):
    """LEO-to-GEO-ish states: |r| 6.6e6..4.3e7 m, speeds around circular, random planes."""
    r = rng.normal(size=(n, 3))
    r *= rng.uniform(6.6e6, 4.3e7, (n, 1)) / np.linalg.norm(r, axis=1, keepdims=True)
    v = rng.normal(size=(n, 3)) * 1e3 + np.cross([0.0, 0.0, 1.0], r) * 1e-3
    return r, v


# --------------------------------------------------------------------------------------
# ECI <-> ECEF
# --------------------------------------------------------------------------------------


def test_dcm_ei_rotation_and_inverse():
    rng = _rng(10)
    jd = _random_jd(rng, 2000)
    c = dcm_ei(jd)
    assert c.shape == (2000, 3, 3)
    _assert_rotation(c)
    g = gmst_rad(jd)
    # R3(GMST): x_e is the J2000 x axis rotated east by GMST (cos, -sin in ECI components).
    np.testing.assert_allclose(c[:, 0, 0], np.cos(g), atol=4 * EPS)
    np.testing.assert_allclose(c[:, 0, 1], np.sin(g), atol=4 * EPS)
    np.testing.assert_array_equal(c[:, 2], np.broadcast_to([0.0, 0.0, 1.0], (2000, 3)))
    r_i = rng.normal(size=(2000, 3)) * 7e6
    r_e = eci_to_ecef(r_i, jd)
    # float64 rounding of a rotation: a few EPS of the largest component (~3e7 m here)
    tol = 16 * EPS * np.abs(r_i).max()
    np.testing.assert_allclose(r_e, np.einsum("nij,nj->ni", c, r_i), rtol=0, atol=tol)
    np.testing.assert_allclose(ecef_to_eci(r_e, jd), r_i, rtol=0, atol=tol)


def test_eci_ecef_broadcasting():
    jd = JD_2025 + np.arange(4.0).reshape(4, 1) / 8.0
    r = np.arange(15.0).reshape(5, 3) * 1e6
    out = eci_to_ecef(r, jd)
    assert out.shape == (4, 5, 3)
    np.testing.assert_allclose(out[2, 3], dcm_ei(jd[2, 0]) @ r[3], rtol=0,
                               atol=16 * EPS * np.abs(r).max())
    assert dcm_ei(JD_2025).shape == (3, 3)
    with pytest.raises(ValueError):
        eci_to_ecef(np.zeros(4), JD_2025)


def test_ecef_velocity_matches_finite_difference():
    # v_e from eci_to_ecef_state vs a 4th-order central difference of eci_to_ecef positions
    # along inclined circular orbits, 2025-2035. JDs and times sit on an exact float64 grid
    # (step 2**-16 day = 1.318359375 s), so the difference sees no JD rounding; its truncation
    # error is ~1e-12 m/s. Tolerance 1e-6 m/s.
    rng = _rng(11)
    n = 64
    radius = rng.uniform(6.6e6, 8.4e6, n)
    mean_motion = np.sqrt(3.986004418e14 / radius**3)
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    q = np.cross(p, rng.normal(size=(n, 3)))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    jd0 = JD_2025 + np.floor(rng.uniform(0, 3650, n) * 1024) / 1024
    jd_c = jd0 + rng.uniform(0.0, 0.1, n)  # any float64 JD; offsets below are exact
    t_c = (jd_c - jd0) * 86400.0  # exact: both on the 2**-31 day grid
    h_day = 2.0**-16
    h_s = h_day * 86400.0

    def r_i_at(t_s):
        a = (mean_motion * t_s)[:, None]
        return radius[:, None] * (np.cos(a) * p + np.sin(a) * q)

    pos = [eci_to_ecef(r_i_at(t_c + k * h_s), jd_c + k * h_day) for k in (-2, -1, 1, 2)]
    v_fd = (pos[0] - 8.0 * pos[1] + 8.0 * pos[2] - pos[3]) / (12.0 * h_s)
    a = (mean_motion * t_c)[:, None]
    v_i = radius[:, None] * mean_motion[:, None] * (-np.sin(a) * p + np.cos(a) * q)
    r_e, v_e = eci_to_ecef_state(r_i_at(t_c), v_i, jd_c)
    np.testing.assert_allclose(r_e, eci_to_ecef(r_i_at(t_c), jd_c), rtol=0, atol=1e-8)
    err = np.max(np.linalg.norm(v_e - v_fd, axis=1))
    assert err < 1e-6, err


def test_state_round_trip_and_earth_fixed_point():
    rng = _rng(12)
    jd = _random_jd(rng, 1000)
    r_i, v_i = _random_orbits(rng, 1000)
    r_e, v_e = eci_to_ecef_state(r_i, v_i, jd)
    r_b, v_b = ecef_to_eci_state(r_e, v_e, jd)
    # two rotations (and w x r for the velocity): a few EPS of the largest magnitude involved
    np.testing.assert_allclose(r_b, r_i, rtol=0, atol=16 * EPS * np.abs(r_i).max())  # m
    v_scale = np.abs(v_i).max() + gmst_rate_rad_s(JD_2025) * np.abs(r_i).max()
    np.testing.assert_allclose(v_b, v_i, rtol=0, atol=16 * EPS * v_scale)  # m/s
    # A point fixed on the equator moves in ECI at w x r: |v| = w a = 465.1 m/s, due east.
    r_e0 = np.array([WGS84_A_M, 0.0, 0.0])
    r_i0, v_i0 = ecef_to_eci_state(r_e0, np.zeros(3), JD_2025)
    w = gmst_rate_rad_s(JD_2025)
    np.testing.assert_allclose(v_i0, np.cross([0.0, 0.0, w], r_i0), rtol=0,
                               atol=16 * EPS * w * WGS84_A_M)
    assert np.linalg.norm(v_i0) == pytest.approx(465.1, abs=0.05)


# --------------------------------------------------------------------------------------
# geodetic and spherical
# --------------------------------------------------------------------------------------


def test_geodetic_known_points():
    # Exact to 1 um: equator/prime meridian, 90 E, both poles.
    cases = [
        ((0.0, 0.0, 0.0), (WGS84_A_M, 0.0, 0.0)),
        ((0.0, math.pi / 2, 0.0), (0.0, WGS84_A_M, 0.0)),
        ((math.pi / 2, 0.0, 0.0), (0.0, 0.0, WGS84_B_M)),
        ((-math.pi / 2, 0.0, 1000.0), (0.0, 0.0, -WGS84_B_M - 1000.0)),
    ]
    for (lat, lon, alt), r in cases:
        np.testing.assert_allclose(geodetic_to_ecef(lat, lon, alt), r, rtol=0, atol=1e-6)
        la, lo, al = ecef_to_geodetic(r)
        assert la == pytest.approx(lat, abs=8 * EPS)
        assert al == pytest.approx(alt, abs=1e-6)
        if abs(lat) < 1.0:
            assert lo == pytest.approx(lon, abs=8 * EPS)
    assert WGS84_B_M == pytest.approx(6356752.314245, abs=1e-6)


def test_geodetic_vallado_example_3_3():
    # Vallado ex 3-3: r = (6524.834, 6862.875, 6448.296) km -> lat_gd 34.352496 deg,
    # lon 46.4464 deg, h 5085.22 km. Vallado's rounded e (0.081819221456) moves lat by
    # ~1e-6 deg, hence 2e-6 deg; h to the printed 10 m.
    lat, lon, alt = ecef_to_geodetic(np.array([6524.834, 6862.875, 6448.296]) * 1e3)
    assert math.degrees(lat) == pytest.approx(34.352496, abs=2e-6)
    assert math.degrees(lon) == pytest.approx(46.4464, abs=1e-4)
    assert alt == pytest.approx(5085.22e3, abs=10.0)


def test_geodetic_round_trip_random():
    # 200000 points, uniform on the sphere of directions, -1 km .. 2000 km, plus the poles and
    # the equator. Requirement < 1 mm; measured ~1e-8 m.
    rng = _rng(13)
    n = 200_000
    lat = np.arcsin(rng.uniform(-1.0, 1.0, n))
    lat[:4] = [math.pi / 2, -math.pi / 2, 0.0, math.pi / 2 - 1e-12]
    lon = rng.uniform(-math.pi, math.pi, n)
    alt = rng.uniform(-1e3, 2e6, n)
    alt[:4] = [-1e3, 2e6, -1e3, 0.0]
    r_e = geodetic_to_ecef(lat, lon, alt)
    la, lo, al = ecef_to_geodetic(r_e)
    r_back = geodetic_to_ecef(la, lo, al)
    pos_err = np.max(np.linalg.norm(r_back - r_e, axis=1))
    alt_err = np.max(np.abs(al - alt))
    # latitude error as a distance along the meridian (a * dlat bounds it)
    lat_err_m = np.max(np.abs(la - lat)) * WGS84_A_M
    assert pos_err < MM, pos_err
    assert alt_err < MM, alt_err
    assert lat_err_m < MM, lat_err_m
    polar = np.abs(lat) < math.pi / 2 - 1e-9
    dlon = np.mod(lo - lon + math.pi, 2 * math.pi) - math.pi
    lon_err_m = np.max(np.abs(dlon[polar]) * np.hypot(r_e[polar, 0], r_e[polar, 1]))
    assert lon_err_m < MM, lon_err_m


@settings(max_examples=300, deadline=None)
@given(
    lat=st.floats(-math.pi / 2, math.pi / 2),
    lon=st.floats(-math.pi, math.pi),
    alt=st.floats(-1e3, 2e6),
)
def test_geodetic_round_trip_hypothesis(lat, lon, alt):
    # Edge-seeking complement to the seeded sweep: < 1 mm position after round trip.
    r_e = geodetic_to_ecef(lat, lon, alt)
    la, lo, al = ecef_to_geodetic(r_e)
    assert np.linalg.norm(geodetic_to_ecef(la, lo, al) - r_e) < MM
    assert abs(al - alt) < MM


def test_geodetic_against_pyproj():
    pyproj = pytest.importorskip("pyproj")
    rng = _rng(14)
    lat = np.degrees(np.arcsin(rng.uniform(-1, 1, 1000)))
    lon = rng.uniform(-180, 180, 1000)
    alt = rng.uniform(-1e3, 2e6, 1000)
    tr = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    x, y, z = tr.transform(lon, lat, alt)
    r = geodetic_to_ecef(np.radians(lat), np.radians(lon), alt)
    assert np.max(np.abs(r - np.stack([x, y, z], axis=-1))) < MM


def test_spherical_matches_seed_and_round_trips():
    # Montalvo eqs 51-52 written out: rho, theta_E = acos(z/rho), psi_E = atan2(y, x).
    rng = _rng(15)
    r = rng.normal(size=(5000, 3)) * 7e6
    rho, colat, lon = spherical_from_cartesian(r)
    rho_ref = np.linalg.norm(r, axis=1)
    np.testing.assert_allclose(rho, rho_ref, rtol=64 * EPS)
    # acos(z / rho) amplifies the rounding of z / rho by 1 / sin(colat)
    colat_ref = np.arccos(r[:, 2] / rho_ref)
    assert np.all(np.abs(colat - colat_ref) <= 128 * EPS / np.sin(colat_ref))
    np.testing.assert_allclose(lon, np.arctan2(r[:, 1], r[:, 0]), rtol=0, atol=4 * EPS)
    # round trip to rounding (1/sin(colat) amplification, ~1e2 here), incl. the poles
    r[:2] = [[0.0, 0.0, 7e6], [0.0, 0.0, -7e6]]
    back = cartesian_from_spherical(*spherical_from_cartesian(r))
    np.testing.assert_allclose(back, r, rtol=0, atol=64 * EPS * np.abs(r).max())
    assert spherical_from_cartesian([0.0, 0.0, 7e6])[1] == 0.0


# --------------------------------------------------------------------------------------
# NED and ENV
# --------------------------------------------------------------------------------------


def test_ned_equatorial_points():
    # lat 0, lon 0: north = +z_e, east = +y_e, down = -x_e (cos(pi/2) = 6e-17: a few EPS).
    np.testing.assert_allclose(
        dcm_ned_e(0.0, 0.0), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], rtol=0, atol=4 * EPS
    )
    # lat 0, lon 90 E: east = -x_e, down = -y_e.
    np.testing.assert_allclose(
        dcm_ned_e(0.0, math.pi / 2), [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], rtol=0, atol=4 * EPS
    )


def test_ned_axes_follow_geodetic_coordinates():
    # NED rows are the directions of increasing lat (N), lon (E) and decreasing alt (D):
    # d r_e / d alt = -D exactly (to the rounding of a ~8e6 m position difference);
    # d r_e / d lat, d r_e / d lon parallel to N, E (1e-8 rad, central-difference truncation).
    rng = _rng(16)
    lat = np.arcsin(rng.uniform(-0.999, 0.999, 500))
    lon = rng.uniform(-math.pi, math.pi, 500)
    alt = rng.uniform(-1e3, 2e6, 500)
    c = dcm_ned_e(lat, lon)
    _assert_rotation(c)
    dh = geodetic_to_ecef(lat, lon, alt + 1.0) - geodetic_to_ecef(lat, lon, alt - 1.0)
    np.testing.assert_allclose(dh / 2.0, -c[:, 2], rtol=0,
                               atol=16 * EPS * (WGS84_A_M + alt.max()))
    eps = 1e-5
    dlat = geodetic_to_ecef(lat + eps, lon, alt) - geodetic_to_ecef(lat - eps, lon, alt)
    dlon = geodetic_to_ecef(lat, lon + eps, alt) - geodetic_to_ecef(lat, lon - eps, alt)
    for d, row in ((dlat, 0), (dlon, 1)):
        unit = d / np.linalg.norm(d, axis=1, keepdims=True)
        np.testing.assert_allclose(unit, c[:, row], rtol=0, atol=1e-8)


def test_ned_geocentric_down_points_to_centre():
    # With geocentric latitude pi/2 - colat, down is exactly -r/|r| (a few EPS).
    rng = _rng(17)
    r = rng.normal(size=(500, 3)) * 7e6
    _, colat, lon = spherical_from_cartesian(r)
    c = dcm_ned_e(math.pi / 2 - colat, lon)
    np.testing.assert_allclose(
        c[:, 2], -r / np.linalg.norm(r, axis=1, keepdims=True), rtol=0, atol=16 * EPS
    )


def test_ned_reproduces_montalvo_eq54():
    # Eq 54: b_I = T_IB(0, theta_E + pi, psi_E) b_NED with T_IB from eq 25 (phi = 0).
    def t_ib(theta, psi):
        ct, st_, cp, sp = math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
        return np.array([[ct * cp, -sp, st_ * cp], [ct * sp, cp, st_ * sp], [-st_, 0.0, ct]])

    rng = _rng(18)
    for theta_e, psi_e in zip(rng.uniform(0, math.pi, 50), rng.uniform(-3, 3, 50), strict=True):
        np.testing.assert_allclose(
            dcm_ned_e(math.pi / 2 - theta_e, psi_e).T,
            t_ib(theta_e + math.pi, psi_e),
            rtol=0,
            atol=128 * EPS,  # trig of pi/2 - theta and theta + pi: measured ~3 EPS
        )


def test_ned_env_permutation_eq53():
    e, n, v = 1.0, 2.0, 3.0
    np.testing.assert_array_equal(dcm_ned_env @ [e, n, v], [n, e, -v])
    np.testing.assert_array_equal(dcm_ned_env @ dcm_ned_env, np.eye(3))
    assert not dcm_ned_env.flags.writeable


# --------------------------------------------------------------------------------------
# Hill and LVLH
# --------------------------------------------------------------------------------------


def test_hill_frame():
    # Hill: r -> (|r|, 0, 0), h -> (0, 0, |h|), prograde along-track v_y > 0. A few EPS relative.
    rng = _rng(19)
    r, v = _random_orbits(rng, 2000)
    c = dcm_hill_i(r, v)
    _assert_rotation(c)
    rn = np.linalg.norm(r, axis=1)
    h = np.cross(r, v)
    hn = np.linalg.norm(h, axis=1)
    r_h = np.einsum("nij,nj->ni", c, r)
    h_h = np.einsum("nij,nj->ni", c, h)
    v_h = np.einsum("nij,nj->ni", c, v)
    np.testing.assert_allclose(r_h / rn[:, None], np.tile([1.0, 0, 0], (2000, 1)), atol=16 * EPS)
    np.testing.assert_allclose(h_h / hn[:, None], np.tile([0, 0, 1.0], (2000, 1)), atol=16 * EPS)
    np.testing.assert_allclose(v_h[:, 1], hn / rn, rtol=64 * EPS)
    assert np.max(np.abs(v_h[:, 2])) < 256 * EPS * np.max(np.abs(v))


def test_lvlh_frame():
    # CCSDS LVLH: r -> (0, 0, -|r|), h -> (0, -|h|, 0), x ~ velocity. A few EPS relative.
    rng = _rng(20)
    r, v = _random_orbits(rng, 2000)
    c = dcm_lvlh_i(r, v)
    _assert_rotation(c)
    rn = np.linalg.norm(r, axis=1)
    h = np.cross(r, v)
    hn = np.linalg.norm(h, axis=1)
    r_l = np.einsum("nij,nj->ni", c, r)
    h_l = np.einsum("nij,nj->ni", c, h)
    v_l = np.einsum("nij,nj->ni", c, v)
    np.testing.assert_allclose(r_l / rn[:, None], np.tile([0, 0, -1.0], (2000, 1)), atol=16 * EPS)
    np.testing.assert_allclose(h_l / hn[:, None], np.tile([0, -1.0, 0], (2000, 1)), atol=16 * EPS)
    assert np.all(v_l[:, 0] > 0.0)
    # x = y cross z, row by row (right-handed by construction, checked explicitly)
    np.testing.assert_allclose(np.cross(c[:, 1], c[:, 2]), c[:, 0], atol=8 * EPS)
    # a signed permutation of the Hill rows: exact up to a sign-flip's rounding (none, in practice)
    np.testing.assert_allclose(c, dcm_lvlh_hill @ dcm_hill_i(r, v), atol=2 * EPS)
    # circular equatorial orbit: x_lvlh = +y_i (velocity), z_lvlh = -x_i (nadir)
    np.testing.assert_allclose(
        dcm_lvlh_i([7e6, 0, 0], [0, 7.5e3, 0]), [[0, 1, 0], [0, 0, -1], [-1, 0, 0]], atol=4 * EPS
    )


# --------------------------------------------------------------------------------------
# kernels from compiled code
# --------------------------------------------------------------------------------------


def test_kernels_callable_from_njit():
    @njit
    def use_all(r_i, v_i, jd):
        c = np.empty((3, 3))
        dcm_ei_k(jd, c)
        r_e = np.empty(3)
        eci_to_ecef_k(r_i, jd, r_e)
        r_e2 = np.empty(3)
        v_e = np.empty(3)
        eci_to_ecef_state_k(r_i, v_i, jd, r_e2, v_e)
        lat, lon, alt = ecef_to_geodetic_k(r_e)
        r_g = np.empty(3)
        geodetic_to_ecef_k(lat, lon, alt, r_g)
        rho, colat, lon_s = spherical_from_cartesian_k(r_e)
        ned = np.empty((3, 3))
        dcm_ned_e_k(lat, lon, ned)
        hill = np.empty((3, 3))
        dcm_hill_i_k(r_i, v_i, hill)
        lvlh = np.empty((3, 3))
        dcm_lvlh_i_k(r_i, v_i, lvlh)
        return c, r_e, v_e, r_g, rho, ned, hill, lvlh

    r_i = np.array([7e6, 1e5, -2e5])
    v_i = np.array([10.0, 7.5e3, 1e3])
    c, r_e, v_e, r_g, rho, ned, hill, lvlh = use_all(r_i, v_i, JD_2025 + 0.3)
    np.testing.assert_allclose(c, dcm_ei(JD_2025 + 0.3), atol=0)
    # geodetic round trip (the iteration converges to rounding): a few EPS of |r|
    np.testing.assert_allclose(r_g, r_e, rtol=0, atol=16 * EPS * np.linalg.norm(r_i))
    assert rho == pytest.approx(np.linalg.norm(r_i), rel=8 * EPS)
    np.testing.assert_allclose(v_e, eci_to_ecef_state(r_i, v_i, JD_2025 + 0.3)[1], atol=0)
    np.testing.assert_allclose(ned, dcm_ned_e(*ecef_to_geodetic(r_e)[:2]), atol=0)
    np.testing.assert_allclose(lvlh, dcm_lvlh_i(r_i, v_i), atol=0)
    np.testing.assert_allclose(hill, dcm_hill_i(r_i, v_i), atol=0)
