"""Where numba keeps the compiled kernels: a per-user cache folder, never inside the package.

numba's own default for ``cache=True`` is the ``__pycache__`` folder beside the source, i.e. inside
site-packages for a regular install. pip does not know those files: after a reinstall (the
README's two set-up commands in one virtual environment) they stay behind as a folder that
shadows an editable install, and a read-only install cannot cache at all. The kernel modules
(``pinocal.model.*_numba``) therefore decorate with :func:`njit` from here, which caches in

1. numba's own setting when the user made one (``NUMBA_CACHE_DIR``, or ``numba.config.CACHE_DIR``);
2. otherwise ``pinocal/numba`` in the user's cache folder: ``$XDG_CACHE_HOME`` or ``~/.cache`` on
   Linux, ``~/Library/Caches`` on macOS, ``%LOCALAPPDATA%`` on Windows (as platformdirs);

and compiles without a cache (logged once, a warning) when that folder cannot be created or
written. The folder is chosen while a kernel module is imported, never at ``import pinocal``;
numba's global setting is only lent to pinocal's own kernels while they are decorated, so other
numba code in the process keeps numba's defaults.
"""

from __future__ import annotations

import functools
import importlib
import logging
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

logger = logging.getLogger(__name__)


def user_cache_home() -> Path:
    """The user's cache folder (platformdirs' ``user_cache_dir`` without an application name).

    Raises:
        RuntimeError: The home folder cannot be determined (no ``HOME`` and no user entry).
    """
    if sys.platform == "win32":
        local = os.environ.get("LOCALAPPDATA")
        return Path(local) if local else Path.home() / "AppData" / "Local"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches"
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    # The XDG spec: a relative path is invalid and must be ignored.
    return Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"


def default_cache_dir() -> Path:
    """``pinocal/numba`` in :func:`user_cache_home` (not created here)."""
    return user_cache_home() / "pinocal" / "numba"


def _writable(folder: Path) -> bool:
    """Create ``folder`` if needed and check that a file can be written in it (as numba does)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _numba_config() -> Any:
    """``numba.core.config`` (its settings are set through ``globals()``, unknown to mypy)."""
    return importlib.import_module("numba.core.config")


@functools.cache
def cache_dir() -> Path | None:
    """The folder numba caches pinocal's kernels in, created; None when caching is off.

    Decided once per process, on the first kernel module's import (it imports numba).
    """
    config = _numba_config()
    if config.CACHE_DIR:
        folder, source = Path(config.CACHE_DIR), "NUMBA_CACHE_DIR"
    else:
        try:
            folder, source = default_cache_dir(), "the user's cache folder"
        except RuntimeError as exc:  # Path.home() without HOME or a user entry
            logger.warning(
                "no cache folder for the compiled kernels (%s): they are compiled in each process "
                "(set NUMBA_CACHE_DIR to a writable folder to cache them)",
                exc,
            )
            return None
    if not _writable(folder):
        logger.warning(
            "cannot write the compiled kernels' cache in %s (%s): they are compiled in each "
            "process (set NUMBA_CACHE_DIR to a writable folder to cache them)",
            folder,
            source,
        )
        return None
    return folder


def njit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(**options)`` whose ``cache=True`` caches in :func:`cache_dir` (or not at all).

    Returns:
        The decorator; it returns numba's dispatcher.
    """
    import numba

    config = _numba_config()

    def decorate(function: Callable[..., Any]) -> Any:
        folder = cache_dir() if options.get("cache") else None
        if folder is None:
            return numba.njit(**{**options, "cache": False})(function)
        # numba picks a function's cache locator (and its folder) when it is decorated, from
        # config.CACHE_DIR: lend it for that moment only.
        saved = config.CACHE_DIR
        config.CACHE_DIR = str(folder)
        try:
            return numba.njit(**options)(function)
        finally:
            config.CACHE_DIR = saved

    return decorate
