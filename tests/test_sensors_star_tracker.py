"""Star tracker: exclusion cones exact at the edge (Sun, Moon, Earth limb), tracking-rate limit,
error convention and noise statistics (cross-boresight vs roll)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cubesat_env import rng, rotations
from cubesat_env import sensors as S
from cubesat_env.constants import AU_M, R_EARTH_EQ_M

_DCM_SB = Rotation.from_euler("xyz", [70.0, -20.0, 40.0], degrees=True).as_matrix()
_Q_BI = rotations.quat_normalize(np.array([0.3, -0.5, 0.6, 0.2]))
_R_M = 7000e3
EPS = np.finfo(float).eps


def _rotate_about(v, axis, angle):
    """Rodrigues rotation of v about the unit axis (independent of the package)."""
    axis = axis / np.linalg.norm(axis)
    return (v * math.cos(angle) + np.cross(axis, v) * math.sin(angle)
            + axis * np.dot(axis, v) * (1 - math.cos(angle)))


def _boresight_i():
    dcm_bi = rotations.quat_to_dcm(_Q_BI)
    return dcm_bi.T @ _DCM_SB.T @ np.array([0.0, 0.0, 1.0])


def _perp(b):
    p = np.cross(b, [0.3, 0.4, 0.5])
    return p / np.linalg.norm(p)


def _sample(cfg, r_i, sun_dir, moon_dir, omega=(0.0, 0.0, 0.0), seed=0):
    """One sample; Sun and Moon given as directions from the spacecraft."""
    p = S.star_tracker_params(cfg, 1)
    st = S.star_tracker_state(1)
    sun_i = r_i + AU_M * sun_dir
    moon_i = r_i + 3.844e8 * moon_dir
    out, valid = S.star_tracker_sample(p, st, rng.seed_states(seed, 1), 0.0, _Q_BI, omega, r_i,
                                       sun_i, moon_i)
    return out[0], bool(valid[0])


def _config(**kw):
    return S.StarTrackerConfig(dcm_sb=_DCM_SB, **kw)


def test_sun_exclusion_edge():
    """Sun scanned across the 45 deg cone: 1e-9 rad inside -> blinded, 1e-9 outside -> valid."""
    cfg = _config()
    b = _boresight_i()
    r_i = _R_M * b  # nadir = -boresight: the Earth far from every cone
    axis = _perp(b)
    for d, ok in ((-1e-9, False), (1e-9, True), (-0.3, False), (0.3, True)):
        sun = _rotate_about(b, axis, cfg.sun_exclusion_rad + d)
        out, valid = _sample(cfg, r_i, sun, -b)
        assert valid == ok, d
        if not ok:
            np.testing.assert_array_equal(out, 0.0)
    # on the far side of the boresight too (angle, not signed offset)
    assert not _sample(cfg, r_i, _rotate_about(b, -axis, 0.7), -b)[1]


def test_moon_exclusion_edge():
    cfg = _config(moon_exclusion_rad=math.radians(20.0))
    b = _boresight_i()
    r_i = _R_M * b
    axis = _perp(b)
    for d, ok in ((-1e-9, False), (1e-9, True)):
        moon = _rotate_about(b, axis, cfg.moon_exclusion_rad + d)
        assert _sample(cfg, r_i, -b, moon)[1] == ok


def test_earth_limb_exclusion_edge():
    """Nadir at asin(R/|r|) + 25 deg -+ 1e-9 rad from the boresight."""
    cfg = _config()
    b = _boresight_i()
    axis = _perp(b)
    rho = math.asin(R_EARTH_EQ_M / _R_M)
    for d, ok in ((-1e-9, False), (1e-9, True)):
        nadir = _rotate_about(b, axis, rho + cfg.earth_exclusion_rad + d)
        r_i = -_R_M * nadir
        assert _sample(cfg, r_i, -b, -b)[1] == ok


def test_fov_bounds_small_exclusion():
    """An exclusion angle below the FOV half-angle: the FOV governs."""
    cfg = _config(sun_exclusion_rad=0.0, fov_half_angle_rad=math.radians(8.0))
    b = _boresight_i()
    axis = _perp(b)
    for d, ok in ((-1e-9, False), (1e-9, True)):
        sun = _rotate_about(b, axis, math.radians(8.0) + d)
        assert _sample(cfg, _R_M * b, sun, -b)[1] == ok


def test_rate_limit():
    cfg = _config(max_rate_rad_s=0.02)
    b = _boresight_i()
    u = np.array([1.0, 2.0, -2.0]) / 3.0
    # |u| = 1 to a few EPS: step 64 EPS either side of the limit
    assert _sample(cfg, _R_M * b, -b, -b, omega=u * 0.02 * (1 - 64 * EPS))[1]
    assert not _sample(cfg, _R_M * b, -b, -b, omega=u * 0.02 * (1 + 64 * EPS))[1]


def test_error_convention_and_misalignment_exact():
    """Noise off, misalignment theta_s: quat_error(q_meas, q_true) = dq(dcm_sb^T theta_s)."""
    th_s = np.array([1e-3, -2e-3, 5e-3])
    cfg = _config(sigma_cross_rad=0.0, sigma_roll_rad=0.0, misalignment_rad=th_s)
    b = _boresight_i()
    q, valid = _sample(cfg, _R_M * b, -b, -b)
    assert valid
    assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 8 * EPS
    # independent: scipy, R_meas = R_true * R_err with R_err the body-axes rotation
    r_true = Rotation.from_quat(rotations.to_xyzw(_Q_BI))
    r_meas = Rotation.from_quat(rotations.to_xyzw(q))
    rotvec_b = (r_true.inv() * r_meas).as_rotvec()
    # a few unit-quaternion products: the rotation vector errs by a few EPS (absolute, rad)
    np.testing.assert_allclose(rotvec_b, _DCM_SB.T @ th_s, rtol=0, atol=16 * EPS)
    err = rotations.quat_error(q, _Q_BI)
    np.testing.assert_allclose(rotations.quat_to_prv(err), _DCM_SB.T @ th_s, rtol=0,
                               atol=16 * EPS)


def test_noise_statistics_cross_vs_roll():
    """1000 lanes (random attitudes) x 100 samples: the error rotation in sensor axes has
    std sigma_cross on x, y and sigma_roll on z within 5 % (s.e. 0.45 %), correlations < 0.02,
    and the total angle matches E|theta|^2 = 2 sc^2 + sr^2 within 5 %."""
    sc, sr = 2e-5, 1.5e-4
    cfg = S.StarTrackerConfig(dcm_sb=_DCM_SB, sigma_cross_rad=sc, sigma_roll_rad=sr,
                              sun_exclusion_rad=0.0, moon_exclusion_rad=0.0,
                              earth_exclusion_rad=0.0, fov_half_angle_rad=1e-6)
    n = 1000
    q_true = Rotation.random(n, random_state=3)
    q_bi = rotations.from_xyzw(q_true.as_quat())
    bore_i = np.einsum("nji,j->ni", rotations.quat_to_dcm(q_bi), _DCM_SB.T @ [0, 0, 1.0])
    r_i = _R_M * bore_i
    far = r_i - 1e12 * bore_i  # Sun and Moon behind the tracker
    p = S.star_tracker_params(cfg, n)
    st = S.star_tracker_state(n)
    states = rng.seed_states(77, n)
    th = []
    for k in range(100):
        q, valid = S.star_tracker_sample(p, st, states, 0.2 * k, q_bi, np.zeros(3), r_i, far,
                                         far)
        assert valid.all()
        rot_b = (q_true.inv() * Rotation.from_quat(rotations.to_xyzw(q))).as_rotvec()
        th.append(rot_b @ _DCM_SB.T)  # theta_s = dcm_sb theta_b, row-wise
    th = np.concatenate(th)
    c = np.cov(th.T)
    np.testing.assert_allclose(np.sqrt(np.diag(c)), [sc, sc, sr], rtol=0.05)
    corr = c / np.sqrt(np.outer(np.diag(c), np.diag(c)))
    assert np.max(np.abs(corr - np.eye(3))) < 0.02
    ang2 = np.mean(np.sum(th**2, axis=1))
    assert ang2 / (2 * sc**2 + sr**2) == pytest.approx(1.0, abs=0.05)


def test_update_rate_and_hold():
    """5 Hz tracker called at 50 Hz for 2 s: 10 distinct outputs, held in between."""
    cfg = _config(period_s=0.2)
    b = _boresight_i()
    p = S.star_tracker_params(cfg, 1)
    st = S.star_tracker_state(1)
    states = rng.seed_states(5, 1)
    outs, t = [], 0.0
    for _ in range(100):
        q, valid = S.star_tracker_sample(p, st, states, t, _Q_BI, np.zeros(3), _R_M * b,
                                         -AU_M * b, -4e8 * b)
        assert valid[0]
        outs.append(q[0].copy())
        t += 0.02
    outs = np.array(outs)
    changes = np.flatnonzero(np.any(np.diff(outs, axis=0) != 0, axis=1)) + 1
    np.testing.assert_array_equal(changes, np.arange(10, 100, 10))


def test_blinding_matches_angles_on_random_geometry():
    """2,000 random boresights, Sun, Moon and orbit radii against the cone rules evaluated
    here with arccos-free angles (numpy atan2); geometries within 1e-12 rad of an edge skipped."""
    gen = np.random.default_rng(17)
    cfg = _config(fov_half_angle_rad=math.radians(12.0), sun_exclusion_rad=math.radians(40.0),
                  moon_exclusion_rad=math.radians(5.0), earth_exclusion_rad=math.radians(100.0))
    p = S.star_tracker_params(cfg, 1)
    dcm_bi = rotations.quat_to_dcm(_Q_BI)
    b = dcm_bi.T @ _DCM_SB.T @ np.array([0.0, 0.0, 1.0])

    def ang(u, v):
        return math.atan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v))

    checked = blinded_count = 0
    for _ in range(2000):
        r_i = gen.normal(size=3)
        r_i *= gen.uniform(R_EARTH_EQ_M * 1.001, 5 * R_EARTH_EQ_M) / np.linalg.norm(r_i)
        sun_i = r_i + AU_M * _unit(gen.normal(size=3))
        moon_i = r_i + 3.844e8 * _unit(gen.normal(size=3))
        rho = math.asin(R_EARTH_EQ_M / np.linalg.norm(r_i))
        margins = (ang(b, sun_i - r_i) - math.radians(40.0),
                   ang(b, moon_i - r_i) - math.radians(12.0),
                   ang(b, -r_i) - rho - math.radians(100.0))
        if min(abs(m) for m in margins) < 1e-12:
            continue
        expected = min(margins) < 0.0
        got = S.star_tracker_blinded_k(_Q_BI, np.zeros(3), r_i, sun_i, moon_i, _DCM_SB,
                                       p.cos_sun_cone[0], p.cos_moon_cone[0],
                                       p.cos_earth_cone[0], p.sin_earth_cone[0], 1.0)
        assert got == expected
        checked += 1
        blinded_count += expected
    assert checked > 1990 and 200 < blinded_count < checked - 200


def _unit(v):
    return v / np.linalg.norm(v)
