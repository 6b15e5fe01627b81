"""Where the package finds its default configs and caches its compiled kernels, for a source
checkout and for an installed wheel. Light on purpose (imported first, before numba).

Default configs (:func:`config_dir`): the package data ``cubesat_env/configs`` of an installed
wheel (the repository's configs/ directory, installed there; found with importlib.resources),
else the ``configs/`` directory of the source checkout.

numba's kernel cache (``cache=True``; :func:`configure_numba_cache`, before numba is imported):

- Source checkout (editable install or PYTHONPATH, ``pyproject.toml`` beside the package):
  ``<checkout>/.numba_cache/main`` (:func:`checkout_cache_dir`; the test session seeds each
  pytest-xdist worker's own cache from it, tests/conftest.py).
- Installed package, or a checkout that is not writable: a per-user cache directory,
  :func:`user_cache_dir`, so nothing is written into site-packages.

Both set ``NUMBA_CACHE_DIR`` for the process (numba's one public switch; it then also applies
to other numba code in this process and its children). ``NUMBA_CACHE_DIR`` set by the user
always wins. Nothing here imports numba.
"""

from __future__ import annotations

import os
import sys
from importlib import resources
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
#: written into the cache folder by ``python -m cubesat_env.compile`` when it has finished
COMPILED_STAMP = ".compiled-ahead"


def user_cache_dir(environ=None) -> Path:
    """The per-user cache folder of cubesat-env's kernels: ``$XDG_CACHE_HOME/cubesat-env/numba``
    (default ``~/.cache``), ``~/Library/Caches/cubesat-env/numba`` on macOS,
    ``%LOCALAPPDATA%\\cubesat-env\\numba`` on Windows."""
    env = os.environ if environ is None else environ
    if sys.platform == "win32":
        base = Path(env.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(env.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "cubesat-env" / "numba"


def is_source_checkout(package_dir: Path = PACKAGE_DIR) -> bool:
    """True when the package is imported from the repository (pyproject.toml beside it)."""
    return (package_dir.parent / "pyproject.toml").is_file()


def checkout_cache_dir(package_dir: Path = PACKAGE_DIR) -> Path:
    """The kernel cache of a source checkout: ``<checkout>/.numba_cache/main``."""
    return package_dir.parent / ".numba_cache" / "main"


def config_dir() -> Path:
    """The folder of the default configurations (``<section>s/<name>.yaml``,
    ``hyperparams/<algo>.yaml``): installed package data, else the checkout's configs/."""
    packaged = resources.files(__package__) / "configs"
    if isinstance(packaged, Path) and packaged.is_dir():
        return packaged
    return PACKAGE_DIR.parent / "configs"


def configure_numba_cache(package_dir: Path = PACKAGE_DIR, environ=None) -> str | None:
    """Set ``NUMBA_CACHE_DIR`` (in ``environ``, default ``os.environ``) unless already set;
    returns the directory set, or None (left alone)."""
    env = os.environ if environ is None else environ
    if env.get("NUMBA_CACHE_DIR"):
        return None
    path = user_cache_dir(env)
    if is_source_checkout(package_dir) and os.access(package_dir.parent, os.W_OK):
        path = checkout_cache_dir(package_dir)
    env["NUMBA_CACHE_DIR"] = str(path)
    if environ is None and "numba" in sys.modules:  # imported before us: re-read its config
        from numba.core import config

        config.reload_config()
    return str(path)


def cache_location() -> str:
    """Where the kernels are cached (for messages)."""
    return os.environ.get("NUMBA_CACHE_DIR") or "numba's default (__pycache__ of the sources)"
