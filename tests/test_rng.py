"""Statistical and reference tests of the per-lane xoshiro256** streams."""

import numpy as np
import pytest
from scipy import stats

from cubesat_env import rng


def test_xoshiro_reference_sequence():
    """First outputs for state [1, 2, 3, 4], from the reference C implementation's recurrence
    (computed independently here with Python integers)."""
    s = np.array([1, 2, 3, 4], dtype=np.uint64)
    m = (1 << 64) - 1
    ref_s = [1, 2, 3, 4]

    def rotl(x, k):
        return ((x << k) | (x >> (64 - k))) & m

    for _ in range(100):
        expected = (rotl((ref_s[1] * 5) & m, 7) * 9) & m
        t = (ref_s[1] << 17) & m
        ref_s[2] ^= ref_s[0]
        ref_s[3] ^= ref_s[1]
        ref_s[1] ^= ref_s[2]
        ref_s[0] ^= ref_s[3]
        ref_s[2] ^= t
        ref_s[3] = rotl(ref_s[3], 45)
        assert int(rng.next_u64_k(s)) == expected
    # published first output of xoshiro256** for state {1, 2, 3, 4}
    s = np.array([1, 2, 3, 4], dtype=np.uint64)
    assert int(rng.next_u64_k(s)) == 11520


def test_normal_distribution_ks_and_moments():
    states = rng.seed_states(123, 4)
    x = np.empty((4, 50_000))
    rng.fill_normal(states, x)
    flat = x.ravel()
    assert stats.kstest(flat, "norm").pvalue > 1e-3
    # 200k samples: mean s.e. 2.2e-3, variance s.e. 3.2e-3; 5-sigma bounds
    assert abs(flat.mean()) < 0.011
    assert abs(flat.var() - 1.0) < 0.016
    # lanes are uncorrelated
    c = np.corrcoef(x)
    assert np.abs(c - np.eye(4)).max() < 5 / np.sqrt(50_000)


def test_uniform_distribution():
    states = rng.seed_states(7, 2)
    u = np.empty((2, 100_000))
    rng.fill_uniform(states, u)
    assert u.min() >= 0.0 and u.max() < 1.0
    assert stats.kstest(u.ravel(), "uniform").pvalue > 1e-3


def test_determinism_and_lane_independence_of_batch_size():
    a = rng.seed_states(42, 8)
    b = rng.seed_states(42, 3)
    assert np.array_equal(a[:3], b)
    assert np.array_equal(rng.lane_state(42, 5)[0], a[5])
    xa, xb = np.empty((8, 10)), np.empty((3, 10))
    rng.fill_normal(a, xa)
    rng.fill_normal(b, xb)
    assert np.array_equal(xa[:3], xb)
    assert not np.array_equal(rng.seed_states(43, 1), rng.seed_states(42, 1))


def test_normal_tail_and_wedges():
    """The ziggurat's rare paths: 2e7 draws. Counts beyond the base strip's edge r = 3.654 and
    beyond 4 and 4.5 match the normal tail within 4.5 Poisson sigma; the conditional law of
    |x| > r (sampled by Marsaglia's tail method) passes KS; a 400-bin chi-square over the body
    (where the wedge rejection test decides 1.5 % of draws) passes at p > 1e-4."""
    states = rng.seed_states(2024, 1)
    x = np.empty((1, 20_000_000))
    rng.fill_normal(states, x)
    a = np.abs(x.ravel())
    for t in (rng.ZIG_R, 4.0, 4.5):
        expected = a.size * 2 * stats.norm.sf(t)
        assert abs((a > t).sum() - expected) < 4.5 * np.sqrt(expected), t
    tail = a[a > rng.ZIG_R]
    sf_r = stats.norm.sf(rng.ZIG_R)
    assert stats.kstest(tail, lambda y: 1.0 - stats.norm.sf(y) / sf_r).pvalue > 1e-4
    edges = stats.norm.ppf(np.linspace(0.0, 1.0, 401)[1:-1])
    counts = np.bincount(np.searchsorted(edges, x.ravel()), minlength=400)
    assert stats.chisquare(counts).pvalue > 1e-4
    # the sign is balanced
    assert abs((x > 0).mean() - 0.5) < 4.5 * 0.5 / np.sqrt(x.size)


def test_ziggurat_tables_close_the_layers():
    """Every layer has the same area v: x_i (f(x_{i+1}) - f(x_i)) = v within 2e-9 relative
    (ZIG_V is the published 12-digit constant: the top layer closes to 1e-9), and the base
    strip is r f(r) + the normal tail = v to 1e-12."""
    k, w, f = rng._ZIG_K, rng._ZIG_W, rng._ZIG_F
    x = w * 2.0**52
    areas = x[1:] * (f[2:] - f[1:-1])
    np.testing.assert_allclose(areas, rng.ZIG_V, rtol=2e-9)
    tail = np.sqrt(2 * np.pi) * stats.norm.sf(rng.ZIG_R)
    assert abs(rng.ZIG_R * np.exp(-0.5 * rng.ZIG_R**2) + tail - rng.ZIG_V) < 1e-12
    np.testing.assert_allclose(k / 2.0**52, np.append(x[1:] / x[:-1], 0.0)[:256], rtol=1e-15,
                               atol=2.0**-52)


def test_stream_states_of_one_lane():
    """One lane's streams from one seed: deterministic, distinct, never the all-zero state,
    the first rows independent of how many streams are asked for, and their normals
    uncorrelated across streams (5-sigma bound on 20k draws)."""
    a = rng.stream_states(99, 6)
    assert a.shape == (6, 4) and a.dtype == np.uint64 and a.flags.c_contiguous
    assert np.array_equal(a, rng.stream_states(99, 6))
    assert np.array_equal(a[:3], rng.stream_states(99, 3))
    assert len({tuple(r) for r in a}) == 6 and a.any(axis=1).all()
    assert not np.array_equal(a, rng.stream_states(100, 6))
    x = np.empty((6, 20_000))
    rng.fill_normal(a.copy(), x)
    c = np.corrcoef(x)
    assert np.abs(c - np.eye(6)).max() < 5 / np.sqrt(20_000)
    with pytest.raises(ValueError, match="n_streams"):
        rng.stream_states(1, 0)
