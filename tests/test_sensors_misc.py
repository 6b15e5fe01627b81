"""Horizon sensor, Moon sensor, GPS: field of view, occultation, noise statistics."""

import math

import numpy as np
from scipy.spatial.transform import Rotation

from cubesat_env import rng, rotations
from cubesat_env import sensors as S
from cubesat_env.constants import R_EARTH_EQ_M

_DCM_SB = Rotation.from_euler("xyz", [10.0, 100.0, -30.0], degrees=True).as_matrix()


def _tangent_angles(u_true, u_meas):
    """Deviation of u_meas from u_true as a tangent-plane angle vector (independent inverse
    of the rotation: angle acos(u.u') along the tangent component), in a fixed basis."""
    e1 = np.cross(u_true, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u_true, e1)
    c = np.clip(u_meas @ u_true, -1, 1)
    t = u_meas - np.outer(c, u_true)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    ang = np.arccos(c)
    return np.column_stack([ang * (t @ e1), ang * (t @ e2)])


def _direction_noise(sample, sig, u_true, n=1000, steps=100):
    e = []
    for k in range(steps):
        out, valid = sample(k)
        assert valid.all()
        e.append(_tangent_angles(u_true, out))
    e = np.concatenate(e)
    c = np.cov(e.T)
    np.testing.assert_allclose(np.sqrt(np.diag(c)), sig, rtol=0.05)
    assert abs(c[0, 1]) / math.sqrt(c[0, 0] * c[1, 1]) < 0.02
    assert np.all(np.abs(e.mean(axis=0)) < 5 * sig / math.sqrt(len(e)))


def test_horizon_noise_statistics():
    """Tangent-plane angle errors: std = noise_std_rad per axis within 5 % over 100k samples
    (1000 lanes x 100), correlation < 0.02."""
    sig = math.radians(0.25)
    n = 1000
    q_bi = rotations.quat_normalize(np.array([0.9, 0.1, -0.3, 0.2]))
    r_i = np.array([3000e3, -4000e3, 4500e3])
    u_true = rotations.quat_to_dcm(q_bi) @ (-r_i / np.linalg.norm(r_i))
    cfg = S.DirectionSensorConfig(noise_std_rad=sig, fov_half_angle_rad=math.pi)
    p = S.direction_sensor_params(cfg, n)
    st = S.direction_sensor_state(n)
    states = rng.seed_states(21, n)
    _direction_noise(lambda k: S.horizon_sample(p, st, states, float(k), q_bi, r_i), sig, u_true)


def test_horizon_fov_edge():
    """Nadir 1e-9 rad inside / outside the 30 deg cone about the sensor boresight."""
    fov = math.radians(30.0)
    cfg = S.DirectionSensorConfig(dcm_sb=_DCM_SB, fov_half_angle_rad=fov, noise_std_rad=0.0)
    p = S.direction_sensor_params(cfg, 1)
    bore_b = _DCM_SB.T @ [0.0, 0.0, 1.0]
    q_bi = np.array([1.0, 0.0, 0.0, 0.0])
    axis = np.cross(bore_b, [1.0, 0.0, 0.0])
    axis /= np.linalg.norm(axis)
    for d, ok in ((-1e-9, True), (1e-9, False)):
        a = fov + d
        nadir = bore_b * math.cos(a) + np.cross(axis, bore_b) * math.sin(a)
        out, valid = S.horizon_sample(p, S.direction_sensor_state(1), rng.seed_states(0, 1),
                                      0.0, q_bi, -7000e3 * nadir)
        assert valid[0] == ok
        if ok:
            np.testing.assert_allclose(out[0], nadir, atol=8 * np.finfo(float).eps)  # unit
        else:
            np.testing.assert_array_equal(out[0], 0.0)


def test_moon_sensor_noise_and_occultation():
    sig = math.radians(0.1)
    n = 1000
    q_bi = rotations.quat_normalize(np.array([0.2, 0.7, -0.1, 0.4]))
    r_i = np.array([7000e3, 0.0, 0.0])
    moon_i = np.array([2e8, 3e8, 1e8])  # 121 deg from nadir: not behind the Earth
    d = moon_i - r_i
    u_true = rotations.quat_to_dcm(q_bi) @ (d / np.linalg.norm(d))
    cfg = S.DirectionSensorConfig(noise_std_rad=sig, fov_half_angle_rad=math.pi)
    p = S.direction_sensor_params(cfg, n)
    st = S.direction_sensor_state(n)
    states = rng.seed_states(22, n)
    _direction_noise(lambda k: S.moon_sensor_sample(p, st, states, float(k), q_bi, r_i, moon_i),
                     sig, u_true)
    # Moon behind the Earth: direction 1e-6 rad inside / outside the Earth's disc
    rho = math.asin(R_EARTH_EQ_M / 7000e3)
    p1 = S.direction_sensor_params(cfg, 1)
    for dd, ok in ((-1e-6, False), (1e-6, True)):
        a = rho + dd
        dirn = np.array([-math.cos(a), math.sin(a), 0.0])  # from nadir (-x) towards +y
        m_i = r_i + 3.8e8 * dirn
        _, valid = S.moon_sensor_sample(p1, S.direction_sensor_state(1), rng.seed_states(0, 1),
                                        0.0, q_bi, r_i, m_i)
        assert valid[0] == ok


def test_gps_noise_covariance():
    """6x6 covariance of [r, v] errors: diagonal within 5 % over 100k fixes, correlations
    < 0.02; a 1 Hz receiver called at 4 Hz holds its fix."""
    sr = np.array([10.0, 5.0, 8.0])
    sv = np.array([0.1, 0.05, 0.2])
    n = 1000
    p = S.gps_params(S.GpsConfig(pos_noise_std_m=sr, vel_noise_std_m_s=sv), n)
    st = S.gps_state(n)
    states = rng.seed_states(23, n)
    r_i = np.array([7000e3, 100e3, -200e3])
    v_i = np.array([10.0, 7500.0, 300.0])
    e = []
    for k in range(100):
        out, valid = S.gps_sample(p, st, states, float(k), r_i, v_i)
        assert valid.all()
        e.append(out - np.concatenate([r_i, v_i]))
        held, _ = S.gps_sample(p, st, states, k + 0.25, r_i + 1.0, v_i)
        np.testing.assert_array_equal(held, out)
    e = np.concatenate(e)
    c = np.cov(e.T)
    np.testing.assert_allclose(np.sqrt(np.diag(c)), np.concatenate([sr, sv]), rtol=0.05)
    corr = c / np.sqrt(np.outer(np.diag(c), np.diag(c)))
    assert np.max(np.abs(corr - np.eye(6))) < 0.02
