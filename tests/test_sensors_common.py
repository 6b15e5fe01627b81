"""All sensors: sample-rate / hold semantics, determinism, lane equivalence, stream alignment,
configuration validation."""

import math

import numpy as np
import pytest

from cubesat_env import rng, rotations
from cubesat_env import sensors as S
from cubesat_env.sensors._common import CLK_LAST

_Q = rotations.quat_normalize(np.array([0.8, 0.2, -0.4, 0.3]))


def _truth(n, seed=0):
    """Per-lane truth inputs that keep every sensor valid (boresights at body +z, the Earth,
    Sun and Moon placed so that the star tracker sees none of them)."""
    g = np.random.default_rng(seed)
    q_bi = np.tile(_Q, (n, 1))
    bore_i = rotations.quat_to_dcm(q_bi).transpose(0, 2, 1) @ [0.0, 0.0, 1.0]
    r_i = 7000e3 * bore_i + g.normal(scale=1e3, size=(n, 3))  # nadir ~ -boresight
    return dict(
        q_bi=q_bi,
        omega=g.normal(scale=1e-3, size=(n, 3)),
        mag=g.normal(scale=3e-5, size=(n, 3)),
        dipole=g.normal(scale=0.1, size=(n, 3)),
        sun_b=np.array([0.1, 0.2, 1.0]) + g.normal(scale=0.05, size=(n, 3)),
        nu=np.ones(n),
        r_i=r_i,
        v_i=g.normal(scale=7e3, size=(n, 3)),
        far_i=r_i - 1e12 * bore_i,  # Sun and Moon for the star tracker: behind it
        moon_i=3.8e8 * bore_i,  # for the Moon sensor: in view, not behind the Earth
    )


NAMES = ["magnetometer", "gyro", "coarse_sun", "fine_sun", "star_tracker", "horizon", "moon",
         "gps"]


def _sensors(n, period_s=None):
    """{name: (state factory(rng_states), sample(t, state, rng_states, truth))}; every sensor
    at its default rate, or all at ``period_s``."""
    kw = {} if period_s is None else {"period_s": period_s}
    mag = S.magnetometer_params(S.MagnetometerConfig(coupling_t_per_am2=1e-7 * np.eye(3),
                                                     **kw), n)
    gyr = S.gyro_params(S.GyroConfig(bias_std_rad_s=1e-3, lsb_rad_s=0.0, **kw), n)
    css = S.coarse_sun_params(S.CoarseSunConfig(**kw), n)
    fss = S.fine_sun_params(S.FineSunConfig(**kw), n)
    sst = S.star_tracker_params(S.StarTrackerConfig(max_rate_rad_s=math.inf, **kw), n)
    hor = S.direction_sensor_params(S.DirectionSensorConfig(fov_half_angle_rad=math.pi, **kw),
                                    n)
    gps = S.gps_params(S.GpsConfig(**kw), n)
    return {
        "magnetometer": (lambda s: S.magnetometer_state(n), lambda t, st, s, tr:
                         S.magnetometer_sample(mag, st, s, t, tr["mag"], tr["dipole"])),
        "gyro": (lambda s: S.gyro_state(gyr, s), lambda t, st, s, tr:
                 S.gyro_sample(gyr, st, s, t, tr["omega"])),
        "coarse_sun": (lambda s: S.coarse_sun_state(n), lambda t, st, s, tr:
                       S.coarse_sun_sample(css, st, s, t, tr["sun_b"], tr["nu"])),
        "fine_sun": (lambda s: S.fine_sun_state(n), lambda t, st, s, tr:
                     S.fine_sun_sample(fss, st, s, t, tr["sun_b"], tr["nu"])),
        "star_tracker": (lambda s: S.star_tracker_state(n), lambda t, st, s, tr:
                         S.star_tracker_sample(sst, st, s, t, tr["q_bi"], tr["omega"],
                                               tr["r_i"], tr["far_i"], tr["far_i"])),
        "horizon": (lambda s: S.direction_sensor_state(n), lambda t, st, s, tr:
                    S.horizon_sample(hor, st, s, t, tr["q_bi"], tr["r_i"])),
        "moon": (lambda s: S.direction_sensor_state(n), lambda t, st, s, tr:
                 S.moon_sensor_sample(hor, st, s, t, tr["q_bi"], tr["r_i"], tr["moon_i"])),
        "gps": (lambda s: S.gps_state(n), lambda t, st, s, tr:
                S.gps_sample(gps, st, s, t, tr["r_i"], tr["v_i"])),
    }


def _run(n, lane_states, truth, t_list):
    res = {}
    for name, (make_state, sample) in _sensors(n).items():
        states = lane_states.copy()
        st = make_state(states)
        outs = []
        for t in t_list:
            out, valid = sample(t, st, states, truth)
            assert valid.all(), name
            outs.append(out.copy())
        res[name] = np.array(outs)
    return res


T_LIST = [0.0, 0.05, 0.1, 0.2, 1.0, 1.3, 2.0, 5.0]


def test_lane_equivalence_batch_of_8_vs_single():
    """Lane k of a batch of 8 equals a batch of 1 seeded with rng.lane_state(seed, k)."""
    seed = 1234
    truth = _truth(8)
    batch = _run(8, rng.seed_states(seed, 8), truth, T_LIST)
    for k in (0, 3, 7):
        one = _run(1, rng.lane_state(seed, k), {key: v[k:k + 1] for key, v in truth.items()},
                   T_LIST)
        for name in batch:
            np.testing.assert_array_equal(batch[name][:, k], one[name][:, 0], err_msg=name)


def test_determinism_same_seed_same_readings():
    truth = _truth(4)
    a = _run(4, rng.seed_states(99, 4), truth, T_LIST)
    b = _run(4, rng.seed_states(99, 4), truth, T_LIST)
    c = _run(4, rng.seed_states(100, 4), truth, T_LIST)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])
        assert not np.array_equal(a[name], c[name]), name


@pytest.mark.parametrize("name", NAMES)
def test_1hz_sensor_called_at_10hz_updates_once_per_second(name):
    """Period 1 s, caller t += 0.1 (accumulated, so 10 steps give 0.9999999999999999 s):
    exactly one update per second, at steps 0, 10, 20, ..., and held values in between."""
    n = 2
    make_state, sample = _sensors(n, period_s=1.0)[name]
    truth = _truth(n)
    states = rng.seed_states(3, n)
    st = make_state(states)
    outs, t, last = [], 0.0, []
    for _ in range(100):
        out, valid = sample(t, st, states, truth)
        assert valid.all()
        outs.append(out.copy())
        last.append(st.clock[0, CLK_LAST])
        t += 0.1
    outs = np.array(outs)
    changed = np.flatnonzero(np.any(np.diff(outs, axis=0) != 0, axis=(1, 2))) + 1
    np.testing.assert_array_equal(changed, np.arange(10, 100, 10))
    np.testing.assert_allclose(np.unique(np.round(last, 6)), np.arange(10.0), atol=1e-9)


def test_slow_caller_skips_grid_points_without_drift():
    """A 1 Hz magnetometer called every 0.7 s samples on the first call at or after each
    grid instant k s; the grid itself stays at integers."""
    p = S.magnetometer_params(S.MagnetometerConfig(period_s=1.0), 1)
    st = S.magnetometer_state(1, first_sample_t_s=0.0)
    states = rng.seed_states(0, 1)
    sampled = []
    for k in range(15):
        t = 0.7 * k
        before = st.clock[0, CLK_LAST]
        S.magnetometer_sample(p, st, states, t, [1e-5, 0, 0])
        if st.clock[0, CLK_LAST] != before:
            sampled.append(round(t, 9))
    expected = [0.0, 1.4, 2.1, 3.5, 4.2, 5.6, 6.3, 7.0, 8.4, 9.1]
    assert sampled == expected


def test_invalid_samples_keep_the_stream_aligned():
    """A blinded / disabled sample consumes the same draws: after it, the readings equal
    those of a sensor that was valid throughout (same seed)."""
    n = 1
    cfg = S.FineSunConfig(period_s=1.0)
    p = S.fine_sun_params(cfg, n)
    st_a, st_b = S.fine_sun_state(n), S.fine_sun_state(n)
    sa, sb = rng.seed_states(5, n), rng.seed_states(5, n)
    sun = [0.1, 0.0, 1.0]
    for t in range(6):
        nu_a = 0.0 if t in (2, 3) else 1.0  # eclipse for two samples
        out_a, va = S.fine_sun_sample(p, st_a, sa, float(t), sun, nu_a)
        out_b, vb = S.fine_sun_sample(p, st_b, sb, float(t), sun, 1.0)
        assert va[0] == (t not in (2, 3)) and vb[0]
        if va[0]:
            np.testing.assert_array_equal(out_a, out_b)
    np.testing.assert_array_equal(sa, sb)


def test_invalid_sample_is_held_with_its_flag():
    p = S.fine_sun_params(S.FineSunConfig(period_s=1.0), 1)
    st = S.fine_sun_state(1)
    s = rng.seed_states(1, 1)
    out, v = S.fine_sun_sample(p, st, s, 0.0, [0, 0, 1.0], 0.0)
    assert not v[0] and np.all(out == 0)
    out, v = S.fine_sun_sample(p, st, s, 0.5, [0, 0, 1.0], 1.0)  # not due: held invalid
    assert not v[0] and np.all(out == 0)
    out, v = S.fine_sun_sample(p, st, s, 1.0, [0, 0, 1.0], 1.0)
    assert v[0] and out[0, 4] > 0.99


_BAD = [
    (S.MagnetometerConfig, "noise_std_t", -1e-7, "noise_std_t must be >= 0"),
    (S.MagnetometerConfig, "period_s", 0.0, "period_s must be > 0"),
    (S.MagnetometerConfig, "scale_factor", -1.0, "scale_factor must be > -1"),
    (S.MagnetometerConfig, "misalignment_rad", 0.2, "misalignment_rad must be in"),
    (S.MagnetometerConfig, "coupling_t_per_am2", np.zeros(3), "coupling_t_per_am2 must be"),
    (S.MagnetometerConfig, "enabled", 1, "enabled must be a bool"),
    (S.GyroConfig, "sigma_v_rad_per_sqrt_s", -1.0, "sigma_v_rad_per_sqrt_s must be >= 0"),
    (S.GyroConfig, "sigma_u_rad_per_s_sqrt_s", math.nan, "sigma_u_rad_per_s_sqrt_s must be"),
    (S.GyroConfig, "period_s", -0.1, "period_s must be > 0"),
    (S.GyroConfig, "lsb_rad_s", -1e-3, "lsb_rad_s must be >= 0"),
    (S.GyroConfig, "max_rate_rad_s", 0.0, "max_rate_rad_s must be > 0"),
    (S.CoarseSunConfig, "fov_half_angle_rad", 0.0, r"fov_half_angle_rad must be in \(0"),
    (S.CoarseSunConfig, "fov_half_angle_rad", 3.5, r"fov_half_angle_rad must be in \(0"),
    (S.CoarseSunConfig, "normals_b", [[2.0, 0, 0]], "normals_b must be unit"),
    (S.CoarseSunConfig, "noise_std", [0.01, 0.01], "noise_std must be a scalar or have"),
    (S.FineSunConfig, "fov_half_angle_rad", math.pi / 2, "fov_half_angle_rad must be in"),
    (S.FineSunConfig, "dcm_sb", np.diag([1.0, 1.0, -1.0]), "dcm_sb must be a rotation"),
    (S.FineSunConfig, "min_sun_fraction", 1.5, "min_sun_fraction must be in"),
    (S.StarTrackerConfig, "sun_exclusion_rad", -0.1, "sun_exclusion_rad must be in"),
    (S.StarTrackerConfig, "moon_exclusion_rad", 4.0, "moon_exclusion_rad must be in"),
    (S.StarTrackerConfig, "earth_exclusion_rad", math.inf, "earth_exclusion_rad must be"),
    (S.StarTrackerConfig, "sigma_roll_rad", -1e-5, "sigma_roll_rad must be >= 0"),
    (S.StarTrackerConfig, "fov_half_angle_rad", 2.0, "fov_half_angle_rad must be in"),
    (S.DirectionSensorConfig, "noise_std_rad", -0.01, "noise_std_rad must be in"),
    (S.DirectionSensorConfig, "fov_half_angle_rad", 0.0, "fov_half_angle_rad must be in"),
    (S.GpsConfig, "pos_noise_std_m", [1.0, -1.0, 1.0], "pos_noise_std_m must be >= 0"),
    (S.GpsConfig, "vel_noise_std_m_s", "fast", "vel_noise_std_m_s must be numeric"),
]


@pytest.mark.parametrize("cls, field, value, msg", _BAD,
                         ids=[f"{c.__name__}.{f}" for c, f, _, _ in _BAD])
def test_bad_config_raises_naming_the_field(cls, field, value, msg):
    with pytest.raises(ValueError, match=f"{cls.__name__}.{msg}"):
        cls(**{field: value})


def test_front_end_input_validation():
    p = S.magnetometer_params(S.MagnetometerConfig(), 2)
    st = S.magnetometer_state(2)
    s = rng.seed_states(0, 2)
    with pytest.raises(ValueError, match="mag_b_t must have shape"):
        S.magnetometer_sample(p, st, s, 0.0, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="rng_states"):
        S.magnetometer_sample(p, st, rng.seed_states(0, 3), 0.0, np.zeros(3))
    with pytest.raises(ValueError, match="state.clock"):
        S.magnetometer_sample(p, S.magnetometer_state(3), s, 0.0, np.zeros(3))
    with pytest.raises(ValueError, match="got 3 configs for n = 2"):
        S.magnetometer_params([S.MagnetometerConfig()] * 3, 2)
    with pytest.raises(ValueError, match="different shapes"):
        S.coarse_sun_params([S.CoarseSunConfig(), S.CoarseSunConfig(normals_b=[[1.0, 0, 0]])])
    with pytest.raises(ValueError, match="r_i must lie outside"):
        S.star_tracker_sample(S.star_tracker_params(S.StarTrackerConfig(), 1),
                              S.star_tracker_state(1), rng.seed_states(0, 1), 0.0,
                              [1.0, 0, 0, 0], np.zeros(3), [1e3, 0, 0], [1e11, 0, 0],
                              [4e8, 0, 0])


def test_heterogeneous_batch():
    """Different configs per lane: lane 1's magnetometer disabled, lane 0's biased."""
    cfgs = [S.MagnetometerConfig(noise_std_t=0.0, bias_t=1e-6),
            S.MagnetometerConfig(enabled=False)]
    p = S.magnetometer_params(cfgs)
    out, valid = S.magnetometer_sample(p, S.magnetometer_state(2), rng.seed_states(0, 2), 0.0,
                                       [1e-5, 0.0, 0.0])
    np.testing.assert_array_equal(valid, [True, False])
    np.testing.assert_allclose(out[0], [1.1e-5, 1e-6, 1e-6], rtol=8 * np.finfo(float).eps)
    np.testing.assert_array_equal(out[1], 0.0)


def test_reset_lanes():
    """Auto-reset of lane 1 at t = 50 s: that lane samples at once and restarts its grid;
    lane 0 is untouched. The gyro lane also gets a fresh turn-on bias."""
    p = S.magnetometer_params(S.MagnetometerConfig(period_s=1.0), 2)
    st = S.magnetometer_state(2)
    s = rng.seed_states(0, 2)
    S.magnetometer_sample(p, st, s, 49.0, [1e-5, 0, 0])
    S.reset_lanes(st, np.array([False, True]), first_sample_t_s=49.5)
    assert st.clock[0, 0] == 50.0 and st.clock[1, 0] == 49.5
    assert np.all(st.held[1] == 0) and st.clock[1, 2] == 0.0
    _, valid = S.magnetometer_sample(p, st, s, 49.5, [1e-5, 0, 0])
    assert st.clock[1, CLK_LAST] == 49.5 and st.clock[0, CLK_LAST] == 49.0
    assert valid.all()  # lane 0 holds its valid sample, lane 1 sampled
    g = S.gyro_params(S.GyroConfig(bias_std_rad_s=1e-2), 3)
    gs = rng.seed_states(1, 3)
    gst = S.gyro_state(g, gs)
    b0 = gst.bias_rad_s.copy()
    S.gyro_reset_lanes(g, gst, gs, [2])
    np.testing.assert_array_equal(gst.bias_rad_s[:2], b0[:2])
    assert np.all(gst.bias_rad_s[2] != b0[2])
    with pytest.raises(ValueError, match="lanes must index"):
        S.reset_lanes(st, [5])
