"""Where the kernel's compiled code is cached, and the ``njit`` that caches there.

Numba fixes a function's cache location when the function is decorated, from its setting at
that moment. Every kernel function (here and in the element modules of ``core``) is decorated by
``njit`` below, which sets that location for the one decoration: whatever module is imported
first, the kernel caches in ``cache_dir()``, and numba's own setting stays as it was for other code.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from numba import njit as _njit
from numba.core import config as _numba_config

CORE = Path(__file__).parent.parent
numba_config: Any = _numba_config     # its settings are module attributes made at import


def cache_dir(sources: Path = CORE) -> Path:
    """Where the kernel's compiled code is cached: under numba's ``NUMBA_CACHE_DIR`` when it is set,
    else the user's cache folder (``$XDG_CACHE_HOME``, else ``~/.cache``), never beside the sources
    (an installed package may be read-only, or owned by another user).

    Numba keys a cached function on its own source file only, but ``stepper.run`` carries the
    compiled code of every kernel function and the constants it bakes in (header slots, the
    tableau, tolerances): an edit to ``core/springs.py`` alone would keep running the old code. So
    the folder is named for the digest of every source under ``sources`` (all of ``core``), and
    code compiled from other sources is never found (nothing is deleted or written into the package).
    """
    files = sorted(sources.rglob("*.py"))
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in files)).hexdigest()[:16]
    if numba_config.CACHE_DIR:
        folder = Path(numba_config.CACHE_DIR) / f"jettison-kernel-{digest}"
    else:
        base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        folder = Path(base) / "jettison" / f"kernel-{digest}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if os.access(folder, os.W_OK | os.X_OK):
            return folder
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / f"jettison-{os.getuid()}" / f"kernel-{digest}"


@functools.cache
def _folder() -> Path:
    return cache_dir()


@contextmanager
def caching_in(folder: Path) -> Iterator[None]:
    """Functions decorated inside the block cache in ``folder``."""
    saved = numba_config.CACHE_DIR
    numba_config.CACHE_DIR = str(folder)
    try:
        yield
    finally:
        numba_config.CACHE_DIR = saved


def njit(**options: Any) -> Callable[[Callable], Any]:
    """numba's ``njit(**options)``; a cached function caches in ``cache_dir()``."""
    def decorate(fn: Callable) -> Any:
        if not options.get("cache"):
            return _njit(**options)(fn)
        with caching_in(_folder()):
            return _njit(**options)(fn)
    return decorate


def compiled(folder: Path | None = None) -> bool:
    """True when the kernel's compiled code is in its cache (``folder``, else ``cache_dir()``):
    the stepping loop carries every kernel function, so its cached entry stands for all."""
    return any((folder or cache_dir()).rglob("stepper.run-*.nbc"))
