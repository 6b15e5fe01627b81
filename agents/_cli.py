"""The console entry points' exit statuses, shared by train, sweep and rllib."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from cubesat_env.config import ConfigError


def run_cli(main: Callable[[list[str] | None], Any], argv: list[str] | None = None) -> int:
    """Run main(argv) as a console command: 0 when it returns, 1 with the message on stderr
    for a :class:`~cubesat_env.config.ConfigError` (no traceback: the message names file and
    key), 130 after Ctrl-C (the shell's status for SIGINT; train.py has saved a checkpoint by
    then, a sweep can be resumed)."""
    try:
        main(argv)
    except KeyboardInterrupt:
        return 130
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0
