"""One line on stderr when a cold numba compile starts, one when it ends (with the seconds).

Kernels found in numba's disk cache load silently; only a real compile (numba's
``numba:compile`` event, emitted after a cache miss) is announced, once per block.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

from numba.core import event

from . import _layout

_depth = [0]  # nested blocks record but stay silent: the outermost one speaks


class _FirstCompile(event.Listener):
    """Records the start of the first compile inside the block and announces it."""

    def __init__(self, what: str, quiet: bool = False):
        self.what, self.t0, self.quiet = what, None, quiet

    @property
    def compiled(self) -> bool:
        """Whether anything was compiled (not loaded from the cache) inside the block."""
        return self.t0 is not None

    def on_start(self, ev) -> None:
        if self.t0 is None:
            self.t0 = time.perf_counter()
            if not self.quiet:
                print(f"cubesat_env: compiling {self.what} (once: cached in "
                      f"{_layout.cache_location()}; `python -m cubesat_env.compile` compiles "
                      "every kernel ahead) ...", file=sys.stderr, flush=True)

    def on_end(self, ev) -> None:
        pass


@contextmanager
def compile_notice(what: str):
    """Announce a cold compile of ``what`` inside the block, and its duration at the end;
    yields the listener (``.compiled``)."""
    listener = _FirstCompile(what, quiet=_depth[0] > 0)
    _depth[0] += 1
    try:
        with event.install_listener("numba:compile", listener):
            yield listener
    finally:
        _depth[0] -= 1
    if listener.compiled and not listener.quiet:
        print(f"cubesat_env: compiled {what} in {time.perf_counter() - listener.t0:.1f} s",
              file=sys.stderr, flush=True)
