"""numba cache locator for the package's kernels that does not depend on where the package is.

numba's own locators put a function's cache in a folder named after the absolute path of its
source file, so the same source at another path (Ray ships a checkout to a new
``working_dir`` in every job; a copied or moved tree) finds nothing and compiles every kernel
cold. :class:`PackageCacheLocator` puts the cache of a file ``cubesat_env/<dir>/<file>.py`` in
``NUMBA_CACHE_DIR/cubesat_env/<dir>``; the source stamp stays numba's (a hash of the file's
content in numba >= 0.68). It is used for the per-user cache only (``_layout``: that folder is
keyed on the whole source, so copies of the same tree share it and an edited tree gets its own);
for any file outside the package it declines and numba's locators take over.
"""

from __future__ import annotations

import os
from pathlib import Path

from numba.core import config
from numba.core.caching import UserProvidedCacheLocator

#: the folder holding the cubesat_env package this locator belongs to
ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(__file__).resolve().parent


def package_subpath(py_file: str) -> str | None:
    """``cubesat_env/<dir>`` of a source file inside this package (``/``-free parts joined
    with os.sep), or None for any other file."""
    try:
        rel = Path(py_file).resolve().parent.relative_to(ROOT)
    except ValueError:
        return None
    if not rel.parts or rel.parts[0] != PACKAGE.name:
        return None
    return os.path.join(*rel.parts)


class PackageCacheLocator(UserProvidedCacheLocator):
    """``NUMBA_CACHE_DIR/cubesat_env/<dir>`` for the package's functions (module docstring)."""

    def __init__(self, py_func, py_file):
        super().__init__(py_func, py_file)
        self._cache_path = os.path.join(config.CACHE_DIR, package_subpath(py_file))

    @classmethod
    def from_function(cls, py_func, py_file):
        if not config.CACHE_DIR or package_subpath(py_file) is None:
            return None
        return super().from_function(py_func, py_file)
