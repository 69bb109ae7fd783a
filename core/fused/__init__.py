"""A compiled (numba) kernel of the whole stepping loop, behind ``core.simulate.simulate``.

The numpy path of ``core.simulate`` is the reference: this package runs the same model, the same
step rule, events and metrics one sample at a time in compiled code, and the tests hold the two
to the same results. Single samples the kernel hands back (non-finite states, redundant
constraint sets) run on the numpy path.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from numba.core import config as _numba_config

HERE = Path(__file__).parent
numba_config: Any = _numba_config     # its settings are module attributes made at import


# modules outside this package whose constants the kernel compiles in (a tableau, root-finding
# tolerances, the solve's regularisation, the atmosphere's layers, the clearance tie)
BAKED = tuple(HERE.parent / name for name in ("tableau.py", "events.py", "cfe.py", "clearance.py", "atmosphere.py"))


def cache_dir(sources: Path = HERE, baked: tuple[Path, ...] = BAKED) -> Path:
    """Where the kernel's compiled code is cached: under numba's ``NUMBA_CACHE_DIR`` when it is set,
    else the user's cache folder (``$XDG_CACHE_HOME``, else ``~/.cache``), never beside the sources
    (an installed package may be read-only, or owned by another user).

    Numba keys a cached function on its own source file only, but ``stepper.run`` carries the
    compiled code of every module here: an edit to ``forces.py`` alone would keep running the old
    code. So the folder is named for the digest of all the package's sources, and code compiled
    from other sources is never found (nothing is deleted, nothing is written into the package).
    The digest covers ``baked`` too: the modules outside the package whose constants the kernel
    compiles in (an edit to the tableau alone would otherwise keep the old steps).
    """
    files = sorted(sources.glob("*.py")) + [p for p in baked if p.exists()]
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


@contextmanager
def _caching_in(folder: Path) -> Iterator[None]:
    """Functions decorated inside the block cache in ``folder`` (numba fixes a function's cache
    location when it is decorated); numba's setting for everything else is left as it was."""
    saved = numba_config.CACHE_DIR
    numba_config.CACHE_DIR = str(folder)
    try:
        yield
    finally:
        numba_config.CACHE_DIR = saved


with _caching_in(cache_dir()):
    from core.fused import layout, stepper
    from core.fused.indexing import compiled
from core.model import Model, Params  # noqa: E402

__all__ = ["RUNNING", "integrate"]

# the running arrays of core.simulate that the kernel reads and writes, in stepper.Out's order
RUNNING = ("t", "y", "steps", "release", "cl_min", "cl_time", "f_max", "m_max", "drift", "drift_rot", "work")


# samples per parameter block: the block of 1e5 samples was 290 MB, built in 2 s (4 % of the run,
# mostly first-touch page faults); 4096 rows (12 MB for the benchmark scenario) are reused warm
CHUNK = 4096


def integrate(model: Model, params: Params, idx: np.ndarray, out: dict[str, np.ndarray]) -> np.ndarray:
    """Run samples ``idx (M,)`` of the batch in the arrays of ``out``, in place.

    ``out`` maps the names of ``RUNNING`` to the running arrays of ``core.simulate`` (``t (B,)``,
    ``y (B, N, 13)`` holding the initial states, ``steps``, ``cl_min``/``cl_time (B, P)``, and
    ``release``/``f_max``/``m_max``/``drift (B, L + U)``, joints then bushings), initialised as
    that path initialises them. Returns the positions in ``idx`` that must be rerun by the numpy
    path.
    """
    idx = np.ascontiguousarray(idx, np.int64)
    status = np.zeros(params.batch, np.int64)
    o = stepper.Out(status=status, **{name: out[name] for name in RUNNING})
    w = None
    for lo in range(0, len(idx), CHUNK):
        rows = idx[lo:lo + CHUNK]
        p, st = layout.build(model, params.take(rows))
        w = layout.work(model, st) if w is None else w
        args = (rows, p, st, w, o)
        compiled(stepper.run, *args)(*args)
    return np.flatnonzero(status[idx] == stepper.DEFER)
