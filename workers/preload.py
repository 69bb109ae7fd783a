"""What a worker process does as it starts, before its first task: keep freed memory for reuse and
load the compiled kernel in a thread (pyarrow told that pandas is absent first,
``campaign.parquet.without_pandas``).

The local cluster names this module as its workers' dask preload, so the kernel loads while the
worker is still registering with the scheduler and the driver is still reading its scenario;
``workers.cluster.Warm`` calls the same on workers of an external cluster as they join. It imports
nothing heavy itself: the worker's start is not held up by Jettison's imports, the thread pays them.
"""

from __future__ import annotations

import ctypes
import logging
import os
import threading
from pathlib import Path
from typing import Any

LOG_ENV = "JETTISON_LOG_FILE"     # set by a command that sends dask's messages to a file, for its workers too

# glibc's mallopt parameters, and the values set on workers
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
KEEP_FREE, HEAP_UP_TO = 256 << 20, 32 << 20

_lock = threading.Lock()
_started = False


def keep_freed_memory() -> bool:
    """Have glibc serve arrays of up to 32 MB from the heap and keep up to 256 MB of freed memory,
    so that every chunk reuses the pages of the last one; False where there is no glibc.

    A dask nanny starts its worker with ``MALLOC_TRIM_THRESHOLD_=65536``, which also turns off
    glibc's own raising of the mmap threshold: every array over 128 kB was then mapped, and
    unmapped when freed, so each chunk took the page faults of its parameter block, work buffers
    and tables again (520 for a 16 MB array freed and allocated again, none with this). Outside
    the kernel a chunk then ran 2 to 3 times slower on a worker than in a plain process; with
    this, workers used 6 % less CPU for the same campaign. A worker's memory stays bounded by its
    largest chunk (``scenario.limits.chunk_rows``).
    """
    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(M_MMAP_THRESHOLD, HEAP_UP_TO)) and bool(libc.mallopt(M_TRIM_THRESHOLD, KEEP_FREE))
    except (OSError, AttributeError):
        return False


def prepare() -> bool:
    """``keep_freed_memory`` and the kernel's warm-up thread, once per process (the preload and the
    plugin both call it on a local worker); True when this call started them. A task that comes
    first waits for the same import and cache locks instead of paying for them again."""
    global _started
    with _lock:
        if _started:
            return False
        _started = True
    keep_freed_memory()
    if os.environ.get(LOG_ENV):
        log_to(Path(os.environ[LOG_ENV]))
    threading.Thread(target=_quietly_warm, name="jettison-warm-up", daemon=True).start()
    return True


class FileLog(logging.Handler):
    """Appends records to a file, one line each with the process id. Not a ``StreamHandler``: dask's
    ``silence_logs`` turns every stream handler of its logger down, and this one must stay."""

    def __init__(self, path: Path, level: int = logging.WARNING):
        super().__init__(level)
        self.path = path
        self.setFormatter(logging.Formatter(f"%(asctime)s pid {os.getpid()} %(name)s %(levelname)s: %(message)s"))

    def emit(self, record: logging.LogRecord) -> None:
        try:
            with open(self.path, "a") as f:
                f.write(self.format(record) + "\n")
        except OSError:
            pass         # a log that cannot be written must not fail the run


def log_to(path: Path, logger: str = "distributed") -> FileLog:
    """Send ``logger``'s records (tracebacks included) to ``path`` as well, once per process."""
    target = logging.getLogger(logger)
    for h in target.handlers:
        if isinstance(h, FileLog) and h.path == path:
            return h
    handler = FileLog(path)
    target.addHandler(handler)

    return handler


def _quietly_warm() -> None:
    try:
        from campaign.parquet import without_pandas
        without_pandas()             # before any conversion: the warm-up's tables are the first
        from campaign.chunk import warm_up
        warm_up()
    except Exception:                      # noqa: BLE001 - a failed warm-up costs only its time:
        logging.getLogger(__name__).exception("kernel warm-up failed")   # the first chunk loads it


def dask_setup(worker: Any) -> None:
    """dask's preload hook, called as the worker starts (before it registers)."""
    prepare()
