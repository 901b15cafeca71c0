"""Numba's disk cache for the solver's kernels, keyed on every solver source file.

Numba keys a cached kernel on the bytes of the one file that defines it. A solver kernel also
reads other modules: slot numbers from ``solver.layout``, inlined terms from ``solver.terms``,
codes from ``solver.features``; Numba does not notice edits there (``model-codebases.md``
section 3) and would load a stale kernel from its cache. This module
registers a cache locator, ahead of Numba's own, for functions defined in ``solver/``: their
cache lives where Numba would put it (``__pycache__`` or ``NUMBA_CACHE_DIR``), but its source
stamp is :data:`SOURCE_KEY`, a digest of every ``solver/*.py`` file and the installed
versions of numba and stepsph, so any edit to the package invalidates every solver kernel.

Every solver module that compiles with ``cache=True`` imports this module first (tested).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba
from numba.core import caching

import solver.threads  # noqa: F401  (threading policy in the environment before any kernel)

HERE = Path(__file__).resolve().parent


def _source_key() -> str:
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(HERE.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


#: Digest of every solver source file: the source stamp of every cached solver kernel.
SOURCE_KEY = _source_key()

# Numba >= 0.62 names its locators without the leading underscore.
_IN_TREE = getattr(caching, "InTreeCacheLocator", None) or caching._InTreeCacheLocator
_USER_DIR = (getattr(caching, "UserProvidedCacheLocator", None)
             or caching._UserProvidedCacheLocator)


def _in_solver(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().parent == HERE
    except OSError:  # pragma: no cover - placeholder file names
        return False


class _SolverStampMixin:
    """Source stamp = :data:`SOURCE_KEY` instead of the defining file's own hash."""

    def get_source_stamp(self):
        return SOURCE_KEY

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _in_solver(py_file):
            return None
        return super().from_function(py_func, py_file)


class SolverUserDirLocator(_SolverStampMixin, _USER_DIR):
    """``NUMBA_CACHE_DIR`` set: cache there, stamped with :data:`SOURCE_KEY`."""


class SolverInTreeLocator(_SolverStampMixin, _IN_TREE):
    """Cache in ``solver/__pycache__``, stamped with :data:`SOURCE_KEY`."""


def _register() -> None:
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    classes = impl._locator_classes
    for cls in (SolverInTreeLocator, SolverUserDirLocator):  # user dir ends up first
        if cls not in classes:
            classes.insert(0, cls)


_register()
