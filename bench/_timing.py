"""Shared timing helper of the bench scripts."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable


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


def progress_printer(on: bool = True) -> Callable[[str], None]:
    """A progress printer for long bench runs: each message on stderr (stdout keeps the
    report), or nothing when on is False."""
    if not on:
        return lambda msg: None
    return lambda msg: print(msg, file=sys.stderr, flush=True)


def add_json_option(ap: argparse.ArgumentParser) -> None:
    """The --json PATH option of every bench script (the figures as JSON besides the report)."""
    ap.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")


def emit(res: dict, report: Callable[[dict], str], json_path: str | None) -> int:
    """Print report(res) on stdout and, with json_path, write res there as JSON; returns 0
    (a bench main's exit status)."""
    print(report(res))
    if json_path:
        with open(json_path, "w") as f:
            json.dump(res, f, indent=1)
    return 0
