"""Test-session set-up.

numba's on-disk cache is not safe for processes compiling *different* specialisations of one
function at the same time (both may name their data file `f.1.nbc` and one process then loads
the other's machine code). Each pytest-xdist worker therefore gets its own cache directory. This
must run before numba is imported, which conftest.py does. A worker's cache starts as a copy of
the checkout's (``.numba_cache/src-<hash of the sources>``, where ``make test`` compiles every
task kernel ahead: ``python -m cubesat_env.compile``), taken again whenever that was compiled
anew; it is ``<that folder>-gw<k>``, so an edited source gets fresh worker caches too.
"""

import importlib.util
import os
import pathlib
import shutil

_worker = os.environ.get("PYTEST_XDIST_WORKER")
if _worker and "NUMBA_CACHE_DIR" not in os.environ:
    _root = pathlib.Path(__file__).resolve().parent.parent
    # cubesat_env._layout by its path: importing the package would configure numba first
    _spec = importlib.util.spec_from_file_location("_cubesat_layout",
                                                   _root / "cubesat_env" / "_layout.py")
    _layout = importlib.util.module_from_spec(_spec)
    _spec.loader.exec_module(_layout)
    _main = _layout.checkout_cache_dir(_root / "cubesat_env")
    _own = _main.with_name(f"{_main.name}-{_worker}")
    _stamp, _seeded = _main / ".compiled-ahead", _own / ".seeded"  # cubesat_env._layout
    if _stamp.is_file() and (not _seeded.is_file()
                             or _seeded.stat().st_mtime < _stamp.stat().st_mtime):
        shutil.rmtree(_own, ignore_errors=True)
        shutil.copytree(_main, _own)
        _seeded.touch()
    os.environ["NUMBA_CACHE_DIR"] = str(_own)

# cubesat_env sets OMP_WAIT_POLICY=PASSIVE (unless set) on import: imported here, before any
# test module loads torch or numba's OpenMP, so every test runs with the policy users get
import cubesat_env  # noqa: E402, F401
