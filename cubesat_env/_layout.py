"""Where the package finds its default configs and caches its compiled kernels, for a source
checkout and for an installed wheel. Light on purpose (imported first, before numba).

Default configs (:func:`config_dir`): the package data ``cubesat_env/configs`` of an installed
wheel (the repository's configs/ directory, installed there; found with importlib.resources),
else the ``configs/`` directory of the source checkout.

numba's kernel cache (``cache=True``; :func:`configure_numba_cache`, before numba is imported):

- Source checkout (editable install or PYTHONPATH, ``pyproject.toml`` beside the package):
  ``<checkout>/.numba_cache/src-<hash of every .py>`` (:func:`checkout_cache_dir`; the test
  session seeds each pytest-xdist worker's own cache from it, tests/conftest.py). Keyed on the
  source for the reason below: numba keys a cached function on its own file only, so after an
  edit of a function that others inline (the task steps inline most of the physics) a cache
  shared across edits hands the callers their old machine code. Any edit of a package ``.py``
  therefore compiles the kernels anew on first use (minutes); the newest
  :data:`CHECKOUT_CACHES_KEPT` folders are kept (switching branches back is free), older ones
  are deleted.
- Installed package, a checkout that is not writable, or ``CUBESAT_ENV_NUMBA_CACHE=user``
  (what ``agents._ray`` sets on a cluster's workers): a per-user folder keyed on the package's
  source, :func:`tree_cache_dir` (``<user cache>/src-<hash of every .py>``), so nothing is
  written into site-packages and every copy of the same source shares one cache. numba keys
  its cache folders on the source file's absolute path, so a copy at a new path (Ray ships the
  checkout to a new ``working_dir`` each job) would compile cold; for this cache the package's
  own locator (:mod:`cubesat_env._cache_locator`, named in ``NUMBA_CACHE_LOCATOR_CLASSES``,
  numba >= 0.68) keys it on the path inside the package instead. The folder changes with any
  source change, so a kernel never loads code compiled against an older callee.

Both set ``NUMBA_CACHE_DIR`` for the process (numba's one public switch; it then also applies
to other numba code in this process and its children). ``NUMBA_CACHE_DIR`` set by the user
always wins. Nothing here imports numba.
"""

from __future__ import annotations

import hashlib
import os
import sys
from importlib import resources
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
#: written into the cache folder by ``python -m cubesat_env.compile`` when it has finished
COMPILED_STAMP = ".compiled-ahead"
#: ``user`` always uses the per-user, source-keyed cache (:func:`tree_cache_dir`); unset or
#: ``auto``: the checkout's cache when writable, else that one
CACHE_MODE_VAR = "CUBESAT_ENV_NUMBA_CACHE"
CACHE_MODES = ("auto", "user")
#: numba's locators, after the package's own (numba.core.caching.CacheImpl._locator_classes)
LOCATORS = ("cubesat_env._cache_locator.PackageCacheLocator,UserProvidedCacheLocator,"
            "InTreeCacheLocator,UserWideCacheLocator,IPythonCacheLocator,ZipCacheLocator")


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


#: source-keyed kernel caches a checkout keeps (:func:`prune_checkout_caches`)
CHECKOUT_CACHES_KEPT = 3


def checkout_cache_dir(package_dir: Path = PACKAGE_DIR) -> Path:
    """The kernel cache of a source checkout for its current source:
    ``<checkout>/.numba_cache/src-<source_key>``."""
    return package_dir.parent / ".numba_cache" / f"src-{source_key(package_dir)}"


def prune_checkout_caches(current: Path, keep: int = CHECKOUT_CACHES_KEPT) -> list[Path]:
    """Delete the checkout's kernel caches of other sources (``src-*`` folders beside
    ``current`` and their pytest-xdist copies ``src-*-gw<k>``) but the ``keep`` - 1 most
    recently used; returns the folders deleted. A folder that cannot be deleted is left; one
    that another process deleted meanwhile is no error (this runs at import)."""
    import shutil

    root = current.parent
    if not root.is_dir():
        return []
    groups: dict[str, list[Path]] = {}
    for d in root.glob("src-*"):
        if d.is_dir():
            groups.setdefault(d.name.split("-")[1], []).append(d)
    mine = current.name.split("-")[1]

    def used(key: str) -> float:  # 0 for a folder another process deleted meanwhile
        times = []
        for d in groups[key]:
            try:
                times.append(d.stat().st_mtime)
            except OSError:
                times.append(0.0)
        return max(times)

    others = sorted((k for k in groups if k != mine), key=used, reverse=True)
    gone = []
    for key in others[max(keep - 1, 0):]:
        for d in groups[key]:
            shutil.rmtree(d, ignore_errors=True)
            if not d.exists():
                gone.append(d)
    return gone


def source_key(package_dir: Path = PACKAGE_DIR) -> str:
    """16 hex digits of the SHA-256 of every ``.py`` file of the package (relative paths and
    contents, in path order): equal for two copies of the same source, different after any
    edit. About 10 ms for the package's ~90 files."""
    h = hashlib.sha256()
    files = sorted(p for p in package_dir.rglob("*.py") if "__pycache__" not in p.parts)
    for p in files:
        h.update(p.relative_to(package_dir).as_posix().encode() + b"\0")
        h.update(p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def tree_cache_dir(package_dir: Path = PACKAGE_DIR, environ=None) -> Path:
    """The per-user cache of this source: ``user_cache_dir() / "src-<source_key>"``."""
    return user_cache_dir(environ) / f"src-{source_key(package_dir)}"


def config_dir() -> Path:
    """The folder of the default configurations (``<section>s/<name>.yaml``,
    ``hyperparams/<algo>.yaml``): installed package data, else the checkout's configs/."""
    packaged = resources.files(__package__) / "configs"
    if isinstance(packaged, Path) and packaged.is_dir():
        return packaged
    return PACKAGE_DIR.parent / "configs"


def configure_numba_cache(package_dir: Path = PACKAGE_DIR, environ=None) -> str | None:
    """Set ``NUMBA_CACHE_DIR`` (in ``environ``, default ``os.environ``) unless already set;
    returns the directory set, or None (left alone). For the per-user cache also names the
    package's locator in ``NUMBA_CACHE_LOCATOR_CLASSES`` (unless that is set). ValueError for
    an unknown ``CUBESAT_ENV_NUMBA_CACHE``."""
    env = os.environ if environ is None else environ
    mode = env.get(CACHE_MODE_VAR) or "auto"
    if mode not in CACHE_MODES:
        raise ValueError(f"{CACHE_MODE_VAR}={mode!r}: expected one of {', '.join(CACHE_MODES)}")
    if env.get("NUMBA_CACHE_DIR"):
        return None
    if (mode == "auto" and is_source_checkout(package_dir)
            and os.access(package_dir.parent, os.W_OK)):
        path = checkout_cache_dir(package_dir)
        if not path.is_dir():  # a new source: the caches of old ones go (but the newest)
            prune_checkout_caches(path)
    else:
        path = tree_cache_dir(package_dir, env)
        env.setdefault("NUMBA_CACHE_LOCATOR_CLASSES", LOCATORS)
    env["NUMBA_CACHE_DIR"] = str(path)
    if environ is None and "numba" in sys.modules:  # imported before us: re-read its config
        from numba.core import config

        config.reload_config()
    return str(path)


def cache_location() -> str:
    """Where the kernels are cached (for messages)."""
    return os.environ.get("NUMBA_CACHE_DIR") or "numba's default (__pycache__ of the sources)"
