"""Per-spacecraft random streams for compiled kernels (xoshiro256**, Blackman & Vigna 2018).

Each spacecraft (lane) of a batch owns a 4-word uint64 state row, so lane k draws the same
numbers whether it runs alone or inside a batch of any size, and kernels need no Python objects.
States are seeded from one integer through numpy's SeedSequence (``reset(seed=...)``), never
from global state.

    state = seed_states(seed, n_lanes)       # (N, 4) uint64
    x = normal_k(state[n])                    # inside njit code, advances lane n

Normals come from a 256-layer ziggurat (Marsaglia & Tsang 2000, "The ziggurat method for
generating random variables", J. Stat. Softw. 5(8)): ~5 ns a draw against ~28 ns for
Box-Muller (a log and a cos per draw). It is exact (rejection sampling, not an approximation);
a draw consumes one 64-bit output 98.5 % of the time and more in the wedges and the tail, so
callers count normals, not words: a sensor sample draws the same number of normals whether or
not it is valid, which keeps every later draw of the lane the same.
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

_MASK53 = 1.0 / 9007199254740992.0  # 2**-53


def seed_states(seed: int | None, n_lanes: int) -> np.ndarray:
    """(n_lanes, 4) uint64 xoshiro256** states from one seed (None: fresh OS entropy).

    Lane k of ``seed_states(s, n)`` equals lane k of ``seed_states(s, m)`` for any m > k, so a
    single environment and lane k of a vector environment can share a stream.
    """
    if n_lanes < 1:
        raise ValueError(f"n_lanes must be >= 1, got {n_lanes}")
    root = np.random.SeedSequence(seed)
    states = np.array([c.generate_state(4, dtype=np.uint64) for c in root.spawn(n_lanes)])
    return _without_zero_states(states)


def stream_states(seed: int, n_streams: int) -> np.ndarray:
    """(n_streams, 4) uint64 states of one lane's independent streams (one per sensor), all
    from a single SeedSequence(seed) draw: ~8 us against ~100 us for spawning a child per
    stream (:func:`seed_states`), which dominated a lane reset."""
    if n_streams < 1:
        raise ValueError(f"n_streams must be >= 1, got {n_streams}")
    states = np.random.SeedSequence(seed).generate_state(4 * n_streams, np.uint64)
    return _without_zero_states(states.reshape(n_streams, 4))


def _without_zero_states(states: np.ndarray) -> np.ndarray:
    """states (N, 4) with any all-zero row (the one fixed point of xoshiro) set to [1, 0, 0, 0]."""
    states[~states.any(axis=1), 0] = 1
    return states


def lane_state(seed: int | None, lane: int) -> np.ndarray:
    """(1, 4) state of one lane of ``seed_states(seed, n)``, for a single env replaying lane k."""
    return seed_states(seed, lane + 1)[lane:lane + 1].copy()


@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << uint64(k)) | (x >> uint64(64 - k))


@njit(cache=True)
def next_u64_k(s):
    """Next 64-bit output of xoshiro256**; advances the (4,) uint64 state s in place."""
    result = _rotl(s[1] * uint64(5), 7) * uint64(9)
    t = s[1] << uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@njit(cache=True)
def uniform_k(s):
    """Uniform double in [0, 1) from the top 53 bits."""
    return float(next_u64_k(s) >> uint64(11)) * _MASK53


#: 256-layer ziggurat (Marsaglia & Tsang 2000) for the unnormalised density f(x) = exp(-x^2 / 2):
#: the base strip's edge r and the common layer area v (rectangle r f(r) plus the tail).
ZIG_R = 3.6541528853610088
ZIG_V = 4.92867323399e-3


def _ziggurat_tables(n_layers: int = 256):
    """Layer edges x_0 = v / f(r) > x_1 = r > ... > x_n = 0 as (k, w, f) tables for normal_k:
    k[i] = x_{i+1} / x_i in 52-bit fixed point (the part of layer i under the curve),
    w[i] = x_i 2^-52 (52-bit integer -> abscissa), f[i] = f(x_i) (f[n] = 1)."""
    x = np.empty(n_layers + 1)
    x[0] = ZIG_V / np.exp(-0.5 * ZIG_R * ZIG_R)
    x[1] = ZIG_R
    for i in range(1, n_layers - 1):
        x[i + 1] = np.sqrt(-2.0 * np.log(np.exp(-0.5 * x[i] * x[i]) + ZIG_V / x[i]))
    x[n_layers] = 0.0
    k = np.floor(x[1:] / x[:-1] * 2.0**52).astype(np.uint64)
    return k, x[:-1] * 2.0**-52, np.exp(-0.5 * x * x)


_ZIG_K, _ZIG_W, _ZIG_F = _ziggurat_tables()


@njit(cache=True)
def normal_k(s):
    """Standard normal deviate by the ziggurat method: one 64-bit draw (8 bits layer, 1 bit
    sign, 52 bits abscissa) accepted without any transcendental 98.5 % of the time; the
    wedges and the tail beyond r (Marsaglia's exponential method) are sampled exactly."""
    while True:
        r = next_u64_k(s)
        i = np.int64(r & uint64(0xFF))
        u = r >> uint64(12)
        x = float(u) * _ZIG_W[i]
        neg = (r >> uint64(8)) & uint64(1)
        if u < _ZIG_K[i]:
            return -x if neg else x
        if i == 0:  # tail x > r
            while True:
                xt = -np.log(1.0 - uniform_k(s)) / ZIG_R
                yt = -np.log(1.0 - uniform_k(s))
                if yt + yt > xt * xt:
                    return -(ZIG_R + xt) if neg else ZIG_R + xt
        if _ZIG_F[i] + uniform_k(s) * (_ZIG_F[i + 1] - _ZIG_F[i]) < np.exp(-0.5 * x * x):
            return -x if neg else x


@njit(cache=True)
def normal3_k(s, sigma, out):
    """out[j] = sigma * N(0, 1) for j = 0, 1, 2."""
    for j in range(3):
        out[j] = sigma * normal_k(s)


@njit(cache=True)
def fill_normal(states, out):
    """out (N, M) standard normals, row n from lane n (for tests and batch noise)."""
    for n in range(out.shape[0]):
        for m in range(out.shape[1]):
            out[n, m] = normal_k(states[n])


@njit(cache=True)
def fill_uniform(states, out):
    """out (N, M) uniforms in [0, 1), row n from lane n."""
    for n in range(out.shape[0]):
        for m in range(out.shape[1]):
            out[n, m] = uniform_k(states[n])
