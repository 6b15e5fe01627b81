"""Shared timing helper of the bench scripts."""

from __future__ import annotations

import time


def seconds_per_call(fn, seconds: float) -> float:
    """Best-of-3 wall time of one fn() call [s], over about `seconds` in total."""
    fn()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 0.05:
        fn()
        n += 1
    block = max(1, int(n / 0.05 * seconds / 3))
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(block):
            fn()
        best = min(best, (time.perf_counter() - t) / block)
    return best


def with_resets(rate: float, reset_s: float, episode_steps: float) -> float:
    """Sustained env-steps/s of a vector env measured at `rate` with no reset in its window,
    once every lane resets (reset_s of serial Python each) once per episode of episode_steps."""
    return 1.0 / (1.0 / rate + reset_s / episode_steps)
