"""Disturbance torques and forces against analytic formulas.

Independent references: the gravity-gradient pitch law (3 mu / 2 r^3) dI sin 2 theta in the
Hill and LVLH frames built by cubesat_env.frames, numpy cross products, projected areas of a box
from scipy's convex hull of its projected corners, closed-form plate and sphere results for drag
and radiation pressure, and the orders of magnitude of Montalvo section 6.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from cubesat_env import disturbances as d
from cubesat_env import frames
from cubesat_env.constants import MU_EARTH_M3_S2, R_EARTH_EQ_M

MU = MU_EARTH_M3_S2
R_600_M = R_EARTH_EQ_M + 600e3
RHO_600_KG_M3 = 1.454e-13  # Vallado 4th ed. table 8-4, 600 km base density
V_ORBIT_M_S = 7.56e3
P_SUN_N_M2 = 4.56e-6  # solar pressure at 1 AU (1361 W/m^2 / c)
J_1U = np.diag([1.7e-3, 1.8e-3, 1.5e-3])  # slightly asymmetric 1 kg 1U [kg m^2]

RNG = np.random.default_rng(20240611)
# Tolerances: multiples of the double-precision unit roundoff times the scale of the quantity
# (closed-form expressions of a few to a few dozen flops; no iteration, no ill-conditioning
# beyond the cancellations named where they occur).
EPS = np.finfo(float).eps


def _close(actual, desired, scale=None, k=64):
    """|actual - desired| <= k EPS scale elementwise; scale defaults to max |desired| (a vector's
    rounding error scales with its magnitude, not with each component's)."""
    desired = np.asarray(desired, dtype=float)
    scale = np.abs(desired).max() if scale is None else scale
    np.testing.assert_allclose(actual, desired, rtol=0, atol=k * EPS * scale)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _plate(normal, area=1.0, cop=(0.0, 0.0, 0.0), cd=2.0, rho_s=0.0, rho_d=0.0):
    """One-sided single facet."""
    return d.Facets(np.array([area]), _unit([normal]), np.array([cop], dtype=float),
                    np.array([cd]), np.array([rho_s]), np.array([rho_d]))


def _random_dcm(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def _circular_orbit(r_m, inc_rad, u_rad):
    """ECI position and velocity on a circular orbit (RAAN 0), argument of latitude u."""
    p = np.array([np.cos(u_rad), np.sin(u_rad) * np.cos(inc_rad), np.sin(u_rad) * np.sin(inc_rad)])
    t = np.array([-np.sin(u_rad), np.cos(u_rad) * np.cos(inc_rad),
                  np.cos(u_rad) * np.sin(inc_rad)])
    return r_m * p, np.sqrt(MU / r_m) * t


def _box_projected_area(size_m, v_hat_b):
    """Area of the box's shadow on the plane normal to v_hat (2-D convex hull of the corners)."""
    half = 0.5 * np.asarray(size_m)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = corners * half
    e1 = _unit(np.cross(v_hat_b, [0.3, -0.5, 0.8]))
    e2 = np.cross(v_hat_b, e1)
    return ConvexHull(np.stack([corners @ e1, corners @ e2], axis=1)).volume


def _sphere_facets(radius_m, n_lat=240, n_lon=480, cd=2.0, rho_s=0.0, rho_d=0.0):
    """Latitude-longitude tiling of a sphere about the centre of mass; exact band areas."""
    th = np.linspace(0.0, np.pi, n_lat + 1)
    ph = np.linspace(0.0, 2.0 * np.pi, n_lon + 1)
    thm, phm = np.meshgrid(0.5 * (th[1:] + th[:-1]), 0.5 * (ph[1:] + ph[:-1]), indexing="ij")
    area = radius_m**2 * (np.cos(th[:-1]) - np.cos(th[1:]))[:, None] * np.diff(ph)[None, :]
    n = np.stack([np.sin(thm) * np.cos(phm), np.sin(thm) * np.sin(phm), np.cos(thm)], -1)
    n = n.reshape(-1, 3)
    k = n.shape[0]
    return d.Facets(area.ravel(), n, radius_m * n, np.full(k, cd), np.full(k, rho_s),
                    np.full(k, rho_d))


# ------------------------------------------------------------------------------------------
# facet builder
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["1U", "3U", "6U"])
def test_box_facets_geometry(name):
    size = np.array(d.CUBESAT_SIZES_M[name])
    com = np.array([0.004, -0.007, 0.01])
    f = d.box_facets(name, com, cd=2.2, rho_s=0.1, rho_d=0.3)
    lx, ly, lz = size
    assert f.area_m2.sum() == pytest.approx(2 * (lx * ly + ly * lz + lx * lz), rel=16 * EPS)
    np.testing.assert_allclose(np.linalg.norm(f.normal_b, axis=1), 1.0, atol=4 * EPS)
    # outward: each face centroid (cop + com, relative to the box centre) lies at +h along n,
    # h = half the edge normal to the face, and on the box surface
    centre = f.cop_b + com
    np.testing.assert_allclose(np.sum(centre * f.normal_b, axis=1),
                               0.5 * np.abs(f.normal_b) @ size, atol=8 * EPS * size.max())
    # closed surface: sum A n = 0 (divergence theorem)
    np.testing.assert_allclose(f.area_m2 @ f.normal_b, 0.0, atol=8 * EPS * f.area_m2.sum())
    np.testing.assert_allclose(f.rho_a, 0.6, atol=4 * EPS)


def test_box_with_wings_closed_and_validated():
    box = d.box_facets("3U", (0.0, 0.0, -0.01), rho_s=0.05, rho_d=0.2)
    wings = [d.panel_facets((0.0, s * 0.2, -0.15), (0.0, 0.0, 1.0), 0.1 * 0.3, (0.0, 0.0, -0.01),
                            rho_s=(0.1, 0.0), rho_d=(0.05, 0.8)) for s in (1.0, -1.0)]
    f = d.concat_facets(box, *wings)
    assert f.area_m2.shape == (10,) and f.normal_b.shape == (10, 3)
    assert f.area_m2.sum() == pytest.approx(2 * (0.01 + 2 * 0.034) + 4 * 0.03, rel=16 * EPS)
    np.testing.assert_allclose(f.area_m2 @ f.normal_b, 0.0, atol=8 * EPS * f.area_m2.sum())
    np.testing.assert_allclose(f.cop_b[6], [0.0, 0.2, -0.14], atol=4 * EPS)
    np.testing.assert_array_equal(f.normal_b[7], [0.0, 0.0, -1.0])
    tiled = d.tile_facets(f, 4)
    assert tiled.normal_b.shape == (4, 10, 3) and tiled.normal_b.flags.c_contiguous


def test_facet_validation():
    with pytest.raises(ValueError, match="inside the box"):
        d.box_facets("1U", (0.0, 0.0, 0.05))
    with pytest.raises(ValueError, match="unknown CubeSat"):
        d.box_facets("2U")
    with pytest.raises(ValueError, match="size_m"):
        d.box_facets((0.1, -0.1, 0.1))
    with pytest.raises(ValueError, match="rho_s"):
        d.box_facets("1U", rho_s=0.7, rho_d=0.4)
    with pytest.raises(ValueError, match="unit"):
        d.validate_facets(d.Facets(np.ones(1), np.array([[1.0, 0.1, 0.0]]), np.zeros((1, 3)),
                                   np.ones(1), np.zeros(1), np.zeros(1)))
    with pytest.raises(ValueError, match="normal_b must have shape"):
        d.validate_facets(d.Facets(np.ones(2), np.array([[1.0, 0.0, 0.0]]), np.zeros((2, 3)),
                                   np.ones(2), np.zeros(2), np.zeros(2)))
    with pytest.raises(ValueError, match="area_m2"):
        d.validate_facets(_plate([1, 0, 0], area=-1.0))


# ------------------------------------------------------------------------------------------
# gravity gradient
# ------------------------------------------------------------------------------------------


def test_gravity_gradient_zero_when_principal_axes_on_hill_and_lvlh():
    r_i, v_i = _circular_orbit(R_600_M, np.radians(51.6), 0.7)
    j = np.diag([0.03, 0.05, 0.01])
    for dcm in (frames.dcm_hill_i(r_i, v_i), frames.dcm_lvlh_i(r_i, v_i)):
        tau = d.gravity_gradient_torque(dcm @ r_i, j)
        # r_hat is a principal axis: the cross product cancels to rounding of r_hat (a few EPS
        # off-axis) times the torque scale 3 mu / r^3 max(J) ~ 1.6e-7 N m
        assert np.max(np.abs(tau)) < 64 * EPS * 3 * MU / R_600_M**3 * j.max()


def test_gravity_gradient_pitch_law():
    r_i, v_i = _circular_orbit(R_600_M, np.radians(97.8), 2.1)
    ix, iy, iz = 0.05, 0.04, 0.012
    j = np.diag([ix, iy, iz])
    n2 = MU / R_600_M**3
    for theta in np.radians([-70.0, -20.0, 5.0, 30.0, 45.0, 80.0]):
        c, s = np.cos(theta), np.sin(theta)
        # LVLH (x along-track, y = -orbit normal, z nadir): pitch = rotation theta about y.
        # dcm_bl = R2(theta); r_hat_lvlh = (0, 0, -1) -> r_hat_b = (sin t, 0, -cos t);
        # r_hat x J r_hat has y component sin t cos t (Iz - Ix):
        # tau_y = -(3 mu / 2 r^3) (Ix - Iz) sin 2 theta  (restoring for Iz < Ix)
        r2 = np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])
        tau = d.gravity_gradient_torque(r2 @ frames.dcm_lvlh_i(r_i, v_i) @ r_i, j)
        expected = -1.5 * n2 * (ix - iz) * np.sin(2 * theta)
        # scale 3 mu / r^3 max(J): the torque before the (Ix - Iz) cancellation
        _close(tau, [0.0, expected, 0.0], 3 * n2 * j.max())
        assert np.sign(tau[1]) == -np.sign(theta)  # minimum axis on nadir: restoring
        # Hill (x radial, z orbit normal): pitch = rotation theta about z, dcm_bh = R3(theta);
        # r_hat_b = (cos t, -sin t, 0) -> tau_z = +(3 mu / 2 r^3) (Ix - Iy) sin 2 theta
        r3 = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
        tau = d.gravity_gradient_torque(r3 @ frames.dcm_hill_i(r_i, v_i) @ r_i, j)
        expected = 1.5 * n2 * (ix - iy) * np.sin(2 * theta)
        _close(tau, [0.0, 0.0, expected], 3 * n2 * j.max())


def test_gravity_gradient_matches_numpy_general_inertia():
    n = 64
    a = RNG.normal(size=(n, 3, 3)) * 0.01
    j = a @ np.swapaxes(a, 1, 2) + 1e-3 * np.eye(3)  # symmetric positive definite, full
    r_b = _unit(RNG.normal(size=(n, 3))) * RNG.uniform(6.6e6, 4.2e7, size=(n, 1))
    rn = np.linalg.norm(r_b, axis=1, keepdims=True)
    rh = r_b / rn
    expected = 3 * MU / rn**3 * np.cross(rh, np.einsum("nij,nj->ni", j, rh))
    tau = d.gravity_gradient_torque(r_b, j)
    err = np.max(np.abs(tau - expected) / np.max(np.abs(expected), axis=1, keepdims=True))
    assert err < 64 * EPS
    # broadcasting: one inertia for a (2, 32) grid of positions
    tau2 = d.gravity_gradient_torque(r_b.reshape(2, 32, 3), j[0])
    assert tau2.shape == (2, 32, 3)


def test_gravity_gradient_1u_magnitude_vs_seed():
    # Montalvo sec 6: gradient 0.24 um/s^2 over 10 cm x 1 kg x 10 cm arm = 2.4e-8 N m. That is
    # the crude bound (2 mu / r^3) L m L; reproduce it, then the torque of a real 1U.
    n2 = MU / R_600_M**3
    crude = 2 * n2 * 0.1 * 1.0 * 0.1
    assert crude == pytest.approx(2.4e-8, rel=0.03)  # 2.35e-8 at 600 km
    theta = np.radians(45.0)  # roll 45 deg about x: r_hat between the y and z axes
    r_b = R_600_M * np.array([0.0, np.cos(theta), np.sin(theta)])
    tau = d.gravity_gradient_torque(r_b, J_1U)
    expected = 1.5 * n2 * (1.8e-3 - 1.5e-3)  # (3 mu / 2 r^3) (Iy - Iz) sin 90 deg
    _close(np.abs(tau), [expected, 0.0, 0.0], 3 * n2 * J_1U.max())
    assert 5.2e-10 < np.linalg.norm(tau) < 5.4e-10  # 5.28e-10 N m: ~45x below the bound
    # no attitude exceeds (3 mu / 2 r^3)(Imax - Imin); random attitudes come close to it
    r_rand = R_600_M * _unit(RNG.normal(size=(4000, 3)))
    tmax = np.max(np.linalg.norm(d.gravity_gradient_torque(r_rand, J_1U), axis=1))
    # rounding of the torque is EPS times 3 mu / r^3 Imax = 6x the (Imax - Imin) bound
    assert 0.9 * expected < tmax <= expected + 64 * EPS * 3 * n2 * J_1U.max()


# ------------------------------------------------------------------------------------------
# aerodynamic drag
# ------------------------------------------------------------------------------------------


def test_drag_flat_plate_normal_edge_and_wake():
    rho, v, cd, area = 3.2e-12, 7.6e3, 2.2, 0.03
    v_b = v * _unit([0.2, -0.4, 0.9])
    q = 0.5 * rho * v**2
    force, torque = d.aero_force_torque(v_b, rho, _plate(v_b, area, cd=cd))
    _close(force, -q * cd * area * _unit(v_b))
    np.testing.assert_array_equal(torque, 0.0)
    force, torque = d.aero_force_torque(v_b, rho, _plate(-v_b, area, cd=cd))  # in the wake
    np.testing.assert_array_equal(force, 0.0)
    edge = np.cross(v_b, [1.0, 0.0, 0.0])
    force, _ = d.aero_force_torque(v_b, rho, _plate(edge, area, cd=cd))  # edge-on
    assert np.max(np.abs(force)) < 16 * EPS * q * cd * area  # cos(incidence) rounds to ~EPS


def test_drag_single_plate_oblique_torque_is_c_cross_f():
    rho, cd, area = 1e-11, 2.4, 0.05
    normal = _unit([0.0, 0.0, 1.0])
    cop = np.array([0.12, -0.03, 0.05])
    for _ in range(20):
        v_b = RNG.normal(size=3) * 7e3
        cos_t = float(normal @ _unit(v_b))
        force, torque = d.aero_force_torque(v_b, rho, _plate(normal, area, cop, cd))
        expected = (-0.5 * rho * (v_b @ v_b) * cd * area * max(cos_t, 0.0) * _unit(v_b))
        # rounding of cos(incidence) is absolute: scale by the normal-incidence force
        f_scale = 0.5 * rho * (v_b @ v_b) * cd * area
        _close(force, expected, f_scale)
        _close(torque, np.cross(cop, force), np.linalg.norm(cop) * f_scale)


@pytest.mark.parametrize("name", ["1U", "3U", "6U"])
def test_drag_box_projected_area_and_com_torque(name):
    size = d.CUBESAT_SIZES_M[name]
    com = np.array([0.01, -0.02, 0.015])
    rho, cd = 2e-12, 2.2
    f = d.box_facets(name, com, cd=cd)
    v_b = 7.5e3 * _unit(RNG.normal(size=(40, 3)))
    force, torque = d.aero_force_torque(v_b, rho, f)
    q = 0.5 * rho * np.sum(v_b**2, axis=1)
    a_proj = np.array([_box_projected_area(size, u) for u in _unit(v_b)])
    # three lit faces summed against qhull's hull area (a few dozen flops each side)
    np.testing.assert_allclose(force, -(q * cd * a_proj)[:, None] * _unit(v_b), rtol=256 * EPS)
    # about the box centre the face torques cancel (h_f A_f = volume / 2 on every face), so
    # about the centre of mass tau = (-com) x F
    # face torques ~ |cop| |F| cancel down to |com| |F|: rounding scales with the former
    _close(torque, np.cross(-com, force), np.abs(f.cop_b).max() * np.abs(force).max(), k=256)


def test_drag_sphere_limit():
    radius, rho, v, cd = 0.3, 1e-12, 7.7e3, 2.2
    f = _sphere_facets(radius, cd=cd)
    u = _unit([0.3, 0.5, -0.8])
    force, torque = d.aero_force_torque(v * u, rho, f)
    expected = -0.5 * rho * v**2 * cd * np.pi * radius**2 * u
    # tiling error of the lit hemisphere with 240 x 480 cells: 5e-6 observed
    np.testing.assert_allclose(force, expected, rtol=5e-5, atol=5e-5 * np.linalg.norm(expected))
    # zero by symmetry; the tiling leaves |tau| / (R |F|) ~ 7e-6
    assert np.linalg.norm(torque) < 5e-5 * radius * np.linalg.norm(expected)


def test_aero_1u_magnitude_vs_seed():
    # Montalvo sec 6 quotes <= 1.5e-10 N m for the aerodynamic centre 5 cm from the centre of
    # mass; at 600 km (rho 1.454e-13, v 7.56 km/s, C_D 2.2, 1U face 0.01 m^2) the dynamic
    # pressure gives F = 9.14e-8 N normal to a face, so 5 cm gives 4.57e-9 N m (the seed's
    # figure corresponds to rho ~ 5e-15 kg/m^3, i.e. ~900 km); a 45 deg attitude raises the
    # force by sqrt(2).
    q = 0.5 * RHO_600_KG_M3 * V_ORBIT_M_S**2
    plate = _plate([0, 1, 0], 0.01, cop=(0.0, 0.0, 0.05), cd=2.2)
    _, torque = d.aero_force_torque([0.0, V_ORBIT_M_S, 0.0], RHO_600_KG_M3, plate)
    assert np.linalg.norm(torque) == pytest.approx(q * 2.2 * 0.01 * 0.05, rel=64 * EPS)
    assert 4.5e-9 < np.linalg.norm(torque) < 4.65e-9
    # 1U box, 45 deg in the y-z plane, centre of mass offset along x (normal to the flow):
    # 2 cm (CubeSat Design Specification limit) and 1 mm (a well-balanced unit)
    theta = np.radians(45.0)
    v_b = V_ORBIT_M_S * np.array([0.0, np.cos(theta), np.sin(theta)])
    for dx, lo, hi in ((0.02, 2.5e-9, 2.7e-9), (0.001, 1.25e-10, 1.35e-10)):
        force, torque = d.aero_force_torque(v_b, RHO_600_KG_M3, d.box_facets("1U", (dx, 0, 0)))
        assert np.linalg.norm(force) == pytest.approx(q * 2.2 * 0.01 * np.sqrt(2), rel=64 * EPS)
        assert np.linalg.norm(torque) == pytest.approx(dx * np.linalg.norm(force),
                                                       rel=64 * EPS * 0.05 / dx)  # |cop| / dx
        assert lo < np.linalg.norm(torque) < hi


def test_aero_zero_velocity_gives_zero():
    force, torque = d.aero_force_torque(np.zeros(3), 1e-12, d.box_facets("1U", (0.01, 0, 0)))
    np.testing.assert_array_equal(force, 0.0)
    np.testing.assert_array_equal(torque, 0.0)


# ------------------------------------------------------------------------------------------
# solar radiation pressure
# ------------------------------------------------------------------------------------------


def test_srp_absorbing_plate_normal_and_oblique():
    p, area = P_SUN_N_M2, 0.06
    s = _unit([0.5, -0.2, 0.7])
    force, _ = d.srp_force_torque(s, p, _plate(s, area))
    _close(force, -p * area * s)
    n = _unit([0.0, 0.0, 1.0])
    force, _ = d.srp_force_torque(s, p, _plate(n, area))
    _close(force, -p * area * (n @ s) * s)  # along -s
    force, torque = d.srp_force_torque(s, p, _plate(-s, area))  # back to the Sun
    np.testing.assert_array_equal(force, 0.0)
    np.testing.assert_array_equal(torque, 0.0)


def test_srp_specular_plate_pushes_along_minus_normal():
    p, area = P_SUN_N_M2, 0.02
    n = np.array([0.0, 0.0, 1.0])
    cop = np.array([0.2, 0.0, -0.05])
    for theta in np.radians([0.0, 10.0, 35.0, 60.0, 85.0]):
        s = np.array([np.sin(theta), 0.0, np.cos(theta)])
        force, torque = d.srp_force_torque(s, p, _plate(n, area, cop, rho_s=1.0))
        _close(force, -2 * p * area * np.cos(theta) ** 2 * n, p * area)
        _close(torque, np.cross(cop, force), np.linalg.norm(cop) * p * area)


def test_srp_diffuse_plate_two_thirds_term():
    p, area = P_SUN_N_M2, 0.02
    n = np.array([0.0, 1.0, 0.0])
    force, _ = d.srp_force_torque(n, p, _plate(n, area, rho_d=1.0))
    _close(force, -(1 + 2 / 3) * p * area * n)  # 5/3 P A
    for theta in np.radians([20.0, 50.0, 75.0]):
        s = np.array([np.sin(theta), np.cos(theta), 0.0])
        force, _ = d.srp_force_torque(s, p, _plate(n, area, rho_d=1.0))
        # incident momentum (along -s) plus the Lambertian recoil 2/3 P A cos along -n
        _close(force, -p * area * np.cos(theta) * (s + 2 / 3 * n), p * area)
    # mixed surface: linear in the coefficients
    s = _unit([0.3, 0.9, 0.1])
    fa, _ = d.srp_force_torque(s, p, _plate(n, area))
    fs, _ = d.srp_force_torque(s, p, _plate(n, area, rho_s=1.0))
    fd, _ = d.srp_force_torque(s, p, _plate(n, area, rho_d=1.0))
    fm, _ = d.srp_force_torque(s, p, _plate(n, area, rho_s=0.3, rho_d=0.5))
    _close(fm, 0.2 * fa + 0.3 * fs + 0.5 * fd, p * area)


@pytest.mark.parametrize("rho_s, rho_d", [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.3, 0.4)])
def test_srp_sphere_limit(rho_s, rho_d):
    # Sphere: F = -P pi R^2 (1 + 4/9 rho_d) s_hat for any rho_s (specular = absorbing);
    # the 240 x 480 tiling leaves 4e-6 to 7e-6 relative
    radius = 0.5
    f = _sphere_facets(radius, rho_s=rho_s, rho_d=rho_d)
    s = _unit([-0.4, 0.7, 0.2])
    force, _ = d.srp_force_torque(s, P_SUN_N_M2, f)
    expected = -P_SUN_N_M2 * np.pi * radius**2 * (1 + 4 / 9 * rho_d) * s
    np.testing.assert_allclose(force, expected, rtol=5e-5, atol=5e-5 * np.linalg.norm(expected))


def test_srp_absorbing_box_projected_area_and_eclipse():
    com = np.array([-0.01, 0.005, 0.03])
    f = d.box_facets("6U", com)
    s = _unit(RNG.normal(size=(30, 3)))
    force, torque = d.srp_force_torque(s, P_SUN_N_M2, f)
    a_proj = np.array([_box_projected_area(d.CUBESAT_SIZES_M["6U"], u) for u in s])
    np.testing.assert_allclose(force, -P_SUN_N_M2 * a_proj[:, None] * s, rtol=256 * EPS)
    _close(torque, np.cross(-com, force), np.abs(f.cop_b).max() * np.abs(force).max(), k=256)
    # umbra (pressure 0) and a zero Sun vector both give nothing
    force, torque = d.srp_force_torque(np.stack([s[0], np.zeros(3)]), [0.0, P_SUN_N_M2], f)
    np.testing.assert_array_equal(force, 0.0)
    np.testing.assert_array_equal(torque, 0.0)


# ------------------------------------------------------------------------------------------
# residual dipole
# ------------------------------------------------------------------------------------------


def test_residual_dipole_perpendicular_and_magnitude():
    m = RNG.normal(size=(100, 3)) * 1e-3  # A m^2
    b = RNG.normal(size=(100, 3)) * 3e-5  # T
    tau = d.residual_dipole_torque(m, b)
    mn, bn = np.linalg.norm(m, axis=1), np.linalg.norm(b, axis=1)
    sin_a = np.sin(np.arccos(np.clip(np.sum(m * b, axis=1) / (mn * bn), -1, 1)))
    np.testing.assert_allclose(np.linalg.norm(tau, axis=1), mn * bn * sin_a,
                               rtol=1e-10)  # sin(arccos(c)) loses EPS / sin near c = +-1
    # perpendicular to both: tau . B / (|m| |B|^2) and tau . m / (|m|^2 |B|) at rounding level
    assert np.max(np.abs(np.sum(tau * b, axis=1)) / (mn * bn * bn)) < 16 * EPS
    assert np.max(np.abs(np.sum(tau * m, axis=1)) / (mn * mn * bn)) < 16 * EPS
    # right-handed: x-dipole in a y-field -> +z torque
    np.testing.assert_array_equal(d.residual_dipole_torque([1e-3, 0, 0], [0, 2e-5, 0]),
                                  [0.0, 0.0, 2e-8])


# ------------------------------------------------------------------------------------------
# combined and batched kernels
# ------------------------------------------------------------------------------------------


def _scenario(n):
    r_b = R_600_M * _unit(RNG.normal(size=(n, 3)))
    j = np.broadcast_to(J_1U, (n, 3, 3)).copy()
    v_b = V_ORBIT_M_S * _unit(RNG.normal(size=(n, 3)))
    rho = RHO_600_KG_M3 * RNG.uniform(0.5, 2.0, n)
    sun = _unit(RNG.normal(size=(n, 3)))
    p = P_SUN_N_M2 * (RNG.uniform(size=n) > 0.3)
    mag = RNG.normal(size=(n, 3)) * 3e-5
    m_res = RNG.normal(size=(n, 3)) * 5e-3
    return r_b, j, v_b, rho, sun, p, mag, m_res


def test_combined_equals_sum_of_enabled_terms_and_batch():
    n = 16
    f = d.concat_facets(d.box_facets("3U", (0.002, -0.003, 0.01), rho_s=0.1, rho_d=0.2),
                        d.panel_facets((0, 0.2, 0), (1, 0, 0), 0.03, (0.002, -0.003, 0.01),
                                       rho_s=(0.05, 0.0), rho_d=(0.1, 0.7)))
    r_b, j, v_b, rho, sun, p, mag, m_res = _scenario(n)
    tg = d.gravity_gradient_torque(r_b, j)
    fa, ta = d.aero_force_torque(v_b, rho, f)
    fs, ts = d.srp_force_torque(sun, p, f)
    tm = d.residual_dipole_torque(m_res, mag)
    ft = d.tile_facets(f, n)
    for mask in range(d.DIST_ALL + 1):
        on = [(mask >> k) & 1 for k in range(4)]
        t_exp = on[0] * tg + on[1] * ta + on[2] * ts + on[3] * tm
        f_exp = on[1] * fa + on[2] * fs
        torque, force = d.disturbance_torque_force(mask, f, r_b, j, v_b, rho, sun, p, mag, m_res)
        # the same four terms summed (a zero mask gives exact zeros)
        _close(torque, t_exp, np.abs(np.stack([tg, ta, ts, tm])).max() * any(on))
        _close(force, f_exp, np.abs(np.stack([fa, fs])).max() * (on[1] or on[2]))
        torque_bt, force_bt = np.empty((n, 3)), np.empty((n, 3))
        d.disturbance_torque_force_batch(mask, r_b, j, MU, v_b, rho, sun, p, mag, m_res,
                                         ft.area_m2, ft.normal_b, ft.cop_b, ft.cd, ft.rho_s,
                                         ft.rho_d, torque_bt, force_bt)
        np.testing.assert_array_equal(torque_bt, torque)
        np.testing.assert_array_equal(force_bt, force)
    # per-spacecraft facets broadcast through the public function too
    torque, _ = d.disturbance_torque_force("all", ft, r_b, j, v_b, rho, sun, p, mag, m_res)
    _close(torque, tg + ta + ts + tm, np.abs(np.stack([tg, ta, ts, tm])).max())


def test_flag_names_and_input_validation():
    assert d.disturbance_flags(["gravity_gradient", "srp"]) == 5
    assert d.disturbance_flags("all") == d.DIST_ALL == 31
    assert d.disturbance_flags("eddy_current") == d.DIST_EDDY_CURRENT == 16
    assert d.disturbance_flags([]) == d.disturbance_flags("none") == 0
    with pytest.raises(ValueError, match="unknown disturbance"):
        d.disturbance_flags(["drag"])
    with pytest.raises(ValueError, match="mask"):
        d.disturbance_flags(d.DIST_ALL + 1)
    f = d.box_facets("1U")
    with pytest.raises(ValueError, match="symmetric"):
        d.gravity_gradient_torque([7e6, 0, 0], [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="non-zero"):
        d.gravity_gradient_torque([0.0, 0.0, 0.0], np.eye(3))
    with pytest.raises(ValueError, match="rho_kg_m3"):
        d.aero_force_torque([7e3, 0, 0], -1.0, f)
    with pytest.raises(ValueError, match="finite"):
        d.srp_force_torque([np.nan, 0, 1], 4.5e-6, f)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        d.residual_dipole_torque([1.0, 0.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="Facets"):
        d.aero_force_torque([7e3, 0, 0], 1e-12, {"area_m2": 1})


# ------------------------------------------------------------------------------------------
# eddy-current damping: k_e (omega x B) x B
# ------------------------------------------------------------------------------------------


def test_eddy_current_torque_opposes_the_rate_normal_to_the_field():
    """(w x B) x B = -|B|^2 w_perp: the torque is -k_e |B|^2 times the rate's component
    normal to B, zero for a rate along B; the compiled kernel equals the public function."""
    from numba import njit

    rng = np.random.default_rng(5)
    w = rng.normal(size=(20, 3)) * 0.1
    b = rng.normal(size=(20, 3)) * 3e-5
    k = rng.uniform(0.0, 2.0, 20)
    t = d.eddy_current_torque(k, w, b)
    b_hat = b / np.linalg.norm(b, axis=1, keepdims=True)
    w_perp = w - np.sum(w * b_hat, axis=1, keepdims=True) * b_hat
    want = -k[:, None] * np.sum(b * b, axis=1, keepdims=True) * w_perp
    np.testing.assert_allclose(t, want, rtol=0, atol=8 * EPS * np.abs(want).max())
    along = d.eddy_current_torque(1.0, 0.3 * b_hat, b)
    assert np.abs(along).max() <= 8 * EPS * 0.3 * np.max(np.sum(b * b, axis=1))

    @njit
    def kernel(k, w, b):
        out = np.empty(3)
        d.eddy_current_torque_k(k, w, b, out)
        return out

    for j in range(5):
        np.testing.assert_allclose(kernel(k[j], w[j], b[j]), t[j], rtol=0,
                                   atol=4 * EPS * np.abs(t[j]).max())
    with pytest.raises(ValueError, match="k_e_m4_ohm must be >= 0"):
        d.eddy_current_torque(-1.0, w[0], b[0])


def test_eddy_current_damping_decays_the_normal_rate_as_the_analytic_exponential():
    """A sphere (J = I 1) in a constant inertial field B under eddy-current damping alone,
    through the coupled attitude step (the torque evaluated in each RK4 stage from that
    stage's rate and attitude, coupled.stage_torque_k): dH/dt = k_e (w x B) x B gives
    w_perp(t) = w_perp(0) exp(-k_e |B|^2 t / I) and w_par constant (both frame-invariant:
    |w x B| / |B|, w . B / |B|). Tolerance: 10 x the bound on the accumulated error, n steps
    of RK4's local truncation ((lambda dt)^5 + (|w| dt)^5) / 120 plus 10 eps rounding."""
    from numba import njit

    from cubesat_env.coupled import HELD_ROWS, coupled_step_k, held_dipole_k, held_fill_k
    from cubesat_env.dynamics import RK4
    from cubesat_env.rotations import quat_rotate

    inertia, b_i = 0.01, np.array([1.0e-5, -3.0e-5, 2.0e-5])
    lam = 2.0e-3  # 1/s
    k_e = lam * inertia / (b_i @ b_i)
    dt, n = 0.5, 3000
    fac = d.box_facets("1U")
    r_i = np.array([7.0e6, 0.0, 0.0])
    v_i = np.array([0.0, 7.5e3, 0.0])

    @njit
    def run(x0, k_e, flags):
        held = np.zeros((3, HELD_ROWS, 3))
        for st in range(3):
            held_fill_k(held[st], r_i, v_i, r_i, b_i, 0.0, 0.0, MU, np.zeros(3))
            held_dipole_k(held[st], flags, np.zeros(3), np.zeros(3), k_e)
        x, y, work = x0.copy(), np.empty(7), np.empty((5, 7))
        out = np.empty((n + 1, 7))
        out[0] = x
        for k in range(n):
            coupled_step_k(x, np.eye(3) * inertia, np.zeros((3, 3)), np.zeros((0, 3)),
                           np.zeros(0), held, flags, fac.area_m2, fac.normal_b, fac.cop_b,
                           fac.cd, fac.rho_s, fac.rho_d, np.zeros(0), dt, RK4, work, y)
            x[:] = y
            out[k + 1] = x
        return out

    q0 = np.array([0.9, 0.1, -0.3, 0.2])
    q0 /= np.linalg.norm(q0)
    w0 = np.array([0.006, -0.004, 0.007])
    traj = run(np.concatenate([q0, w0]), k_e, d.DIST_EDDY_CURRENT)
    t = dt * np.arange(n + 1)
    b_b = quat_rotate(traj[:, :4] / np.linalg.norm(traj[:, :4], axis=1, keepdims=True), b_i)
    bn = np.linalg.norm(b_i)
    w_b = traj[:, 4:7]
    w_perp = np.linalg.norm(np.cross(w_b, b_b), axis=1) / bn
    w_par = np.sum(w_b * b_b, axis=1) / bn
    wn = np.linalg.norm(w0)
    tol = 10 * n * (((lam * dt) ** 5 + (wn * dt) ** 5) / 120 + 10 * EPS)
    want = w_perp[0] * np.exp(-lam * t)
    assert want[-1] < 0.06 * w_perp[0]  # three time constants: the decay is exercised
    np.testing.assert_allclose(w_perp, want, rtol=0, atol=tol * wn)
    np.testing.assert_allclose(w_par, w_par[0], rtol=0, atol=tol * wn)
    # the bit off, or k_e = 0: no torque, and a torque-free sphere keeps its body rate (to
    # the rounding of w x J w, eps |w| per step)
    for flags, k in ((0, k_e), (d.DIST_EDDY_CURRENT, 0.0)):
        still = run(np.concatenate([q0, w0]), k, flags)
        np.testing.assert_allclose(still[:, 4:7], np.broadcast_to(w0, (n + 1, 3)), rtol=0,
                                   atol=10 * n * EPS * wn)


def test_eddy_current_key_damps_a_task_at_the_dissipation_rate_of_the_model():
    """The spacecraft key reaches a task step (envs/spec.py -> BatchCore -> the held row of
    each substep): Detumble with the coils off and eddy-current damping the only disturbance
    loses kinetic energy at dE/dt = omega . T = -k_e |omega x B_b|^2 (the gyroscopic term does
    no work), beyond what the same start loses with k_e = 0 (RK4's own energy drift of the
    torque-free tumble, ~5 % of the damping here). Per control period (0.5 s) the trapezoid of
    the rate's ends agrees to its error, (|omega| T)^2 / 12 ~ 1e-3 here, plus the held field's
    change over a period (~1e-3 of |B|^2): 1 % covers both. A bad key is refused by name."""
    from cubesat_env.config import ConfigError
    from cubesat_env.envs.core import BatchCore
    from cubesat_env.envs.spec import resolve

    k_e = 50.0
    cores = []
    for k in (k_e, 0.0):
        spec = resolve("detumble", overrides={
            "spacecraft": {"eddy_current_k_m4_ohm": k},
            "task": {"control_period_s": 0.5,
                     "environment": {"disturbances": ["eddy_current"]}}})
        assert spec.spacecraft.eddy_current_k_m4_ohm == k
        core = BatchCore(spec, 1)
        assert core.params.eddy_k_m4_ohm[0] == k
        core.reset_lanes(np.arange(1), [4])
        cores.append(core)
    j = cores[0].params.inertia_b[0]

    def energy(core):
        w = core.state.omega_bi_b[0]
        return 0.5 * w @ j @ w

    def power(core):
        return k_e * np.sum(np.cross(core.state.omega_bi_b[0], core.out.mag_b[0]) ** 2)

    period = spec.control_period_s
    assert np.linalg.norm(cores[0].state.omega_bi_b[0]) * period < 0.2
    e0, f0, p0 = energy(cores[0]), energy(cores[1]), power(cores[0])
    for _ in range(60):
        for core in cores:
            core.step(np.zeros((1, core.act_dim)))
        e1, f1, p1 = energy(cores[0]), energy(cores[1]), power(cores[0])
        np.testing.assert_allclose((e1 - e0) - (f1 - f0), -0.5 * (p0 + p1) * period,
                                   rtol=1e-2)
        e0, f0, p0 = e1, f1, p1
    with pytest.raises(ConfigError, match="eddy_current_k_m4_ohm"):
        resolve("detumble", overrides={"spacecraft": {"eddy_current_k_m4_ohm": -1.0}})
