"""Numba's on-disk cache of this project's compiled functions, keyed by all of its source.

Numba reuses a cached function as long as *its own* file is unchanged. A function that
calls compiled functions of another file has them compiled into its machine code, so
after an edit of, say, ``robotsim/physics/kernel.py`` the fused engine
(``scenarios/engines/physics.py``) would load its old machine code and run the old
physics without a word (found when the fused and object loops disagreed after a kernel
change). :func:`configure` therefore stores the project's cached functions under
``robotsim/__pycache__/numba-<digest>/``, where the digest covers every Python file of
``robotsim``, ``controllers`` and ``scenarios``: any change of the source compiles
afresh. Folders of other digests older than a day are removed. Functions of other
libraries, and a user's ``NUMBA_CACHE_DIR``, are left to numba.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from pathlib import Path
from typing import Any

from numba.core import caching, config

PACKAGES = ("robotsim", "controllers", "scenarios")
_ROOT = Path(__file__).resolve().parents[1]
_configured = False


def source_digest() -> str:
    """A digest of every Python file of the project's packages (names and contents)."""
    h = hashlib.sha256()
    for pkg in PACKAGES:
        for path in sorted((_ROOT / pkg).rglob("*.py")):
            h.update(path.relative_to(_ROOT).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """The folder this version of the source caches its compiled functions in."""
    return Path(__file__).resolve().parent / "__pycache__" / f"numba-{source_digest()}"


def _ours(py_file: str) -> bool:
    path = Path(py_file).resolve()
    return any(path.is_relative_to(_ROOT / pkg) for pkg in PACKAGES)


def _prune(root: Path, keep_s: float = 86400.0) -> None:
    now = time.time()
    for old in root.parent.glob("numba-*"):
        try:
            if old != root and now - old.stat().st_mtime > keep_s:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass


def configure() -> None:
    """Make numba cache the project's functions under :func:`cache_root` (once per
    process; before the first compiled function is defined)."""
    global _configured
    if _configured:
        return
    _configured = True
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    locators = getattr(impl, "_locator_classes", None)
    base = getattr(caching, "_SourceFileBackedLocatorMixin", None)
    if not isinstance(locators, list) or base is None:  # pragma: no cover - another numba
        return
    root = cache_root()

    class SourceKeyedLocator(base, caching._CacheLocator):  # type: ignore[misc, valid-type]
        """Numba's user-directory locator, for this project's files, under ``root``."""

        def __init__(self, py_func: Any, py_file: str) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = str(root / self.get_suitable_cache_subpath(py_file))

        def get_cache_path(self) -> str:
            return self._cache_path

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if getattr(config, "CACHE_DIR", "") or not os.path.exists(py_file) or not _ours(py_file):
                return None
            locator = cls(py_func, py_file)
            try:
                locator.ensure_cache_path()
            except OSError:
                return None
            return locator

    locators.insert(0, SourceKeyedLocator)
    if root.parent.is_dir():
        _prune(root)
