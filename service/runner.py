"""The runner: feeds queued campaigns to dask, records their chunks, finalises or fails them.

A dispatcher thread starts queued campaigns (up to ``max_concurrent`` at once) in a thread pool;
each runs :func:`campaign.driver.run` into ``<data dir>/campaigns/<id>`` on the shared dask
client. On start, campaigns left ``running`` by a stopped or killed service are requeued; their
chunks on disk are kept and only the missing ones are computed. Stopping the runner leaves
running campaigns ``running`` in the database, so the next start resumes them. A cancel or a
delete reaches the dispatcher at once (the route pokes it), which stops the campaign's chunks in
flight through :meth:`workers.cluster.Executor.stop`.
"""

from __future__ import annotations

import errno
import logging
import shutil
import sqlite3
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from campaign import driver
from scenario.validation import validate
from service.lifecycle import Action, Compute, Event, InvalidTransition, Release, Status
from service.offload import Offload, OffloadError
from service.settings import Settings
from service.store import NotFound, Store
from workers.cluster import Executor

log = logging.getLogger("jettison.runner")


# faults of the machine, not of the scenario: the campaign fails with the reason, and is retried
# at the next start (its chunks on disk are kept and verified)
FAULTS = {
    "out of disk space": (frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG}), "No space left on device"),
    "out of resources (files, processes or memory)": (frozenset({errno.EMFILE, errno.ENFILE, errno.EAGAIN,
                                                                  errno.ENOMEM}), "Too many open files"),
    "the data folder is not writable": (frozenset({errno.EROFS, errno.EACCES, errno.EPERM}), "Read-only file system"),
}
# how often a finished campaign's tables are drawn again when the child process drawing them dies
OFFLOAD_TRIES = 3


def machine_fault(exc: BaseException | None) -> str | None:
    """Which fault of the machine ``exc`` (or what caused it) is, as the OS, pyarrow or SQLite
    report it, or None for a fault of the campaign itself."""
    while exc is not None:
        if isinstance(exc, MemoryError):
            return "out of resources (files, processes or memory)"
        if isinstance(exc, OffloadError):
            return "its statistics process died"
        if isinstance(exc, sqlite3.Error) and getattr(exc, "sqlite_errorcode", None) == sqlite3.SQLITE_FULL:
            return "out of disk space"
        for what, (numbers, text) in FAULTS.items():
            if isinstance(exc, OSError) and (exc.errno in numbers or text in str(exc)):
                return what
        exc = exc.__cause__ or exc.__context__
    return None


def out_of_space(exc: BaseException | None) -> bool:
    """Whether ``exc`` (or what caused it) is a full disk, quota or file-size limit."""
    return machine_fault(exc) == "out of disk space"


def campaign_dir(settings: Settings, cid: str) -> Path:
    return Path(settings.data_dir) / "campaigns" / cid


class Runner:
    def __init__(self, store: Store, settings: Settings, client):
        self.store, self.settings, self.client = store, settings, client
        self._pool = ThreadPoolExecutor(settings.max_concurrent, thread_name_prefix="campaign")
        self.offload = Offload(settings.offload_jobs)   # statistics and reports, out of this process
        self._active: dict[str, Executor] = {}    # the campaigns holding a slot, and their chunks
        self._unrecorded: dict[str, tuple[Event, dict]] = {}   # outcomes the database refused, retried
        self.recovered: list[str] = []            # campaigns registered again from their folders at start
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="dispatcher", daemon=True)

    def start(self) -> None:
        self.recovered = self.store.adopt()         # folders whose campaigns the database lost
        for cid in self.recovered:
            log.warning("campaign %s recovered from its folder: the database did not have it", cid)
        for c in self.store.with_status(Status.running):
            self.apply(c.id, Event.requeue)
            log.info("requeued campaign %s left running", c.id)
        for c in self.store.to_retry():
            log.info("requeued campaign %s, failed on a fault of the machine (%s)", c.id, c.error)
            self.apply(c.id, Event.retry, error=None, finished_at=None, retry_on_start=0)
        self._thread.start()

    def problem(self) -> str | None:
        """Why the runner is not sound, or None: outcomes it could not record (``/healthz``)."""
        with self._lock:
            pending = dict(self._unrecorded)
        if not pending:
            return None
        cid, (event, fields) = next(iter(pending.items()))
        return (f"the outcome of {len(pending)} campaign(s) could not be recorded, e.g. {cid} ({event}"
                + (f": {fields['error']}" if fields.get("error") else "") + "); retrying")

    def stop(self) -> None:
        """Stop at once (SIGTERM): running campaigns drop their outstanding chunks and stay
        ``running`` in the database with their finished chunks on disk, so the next start resumes
        them; nothing waits for a chunk in flight."""
        self._stopping.set()
        self._wake.set()
        with self._lock:
            executors = list(self._active.values())
        for executor in executors:
            executor.stop()
        self.offload.stop()
        self._thread.join()
        self._pool.shutdown(wait=True)

    def poke(self) -> None:
        """Look for work now (a campaign was submitted or cancelled)."""
        self._wake.set()

    def apply(self, cid: str, event: Event, **fields) -> None:
        """Commit a lifecycle event of campaign ``cid``, then carry out the actions it returns."""
        _, actions = self.store.apply(cid, event, **fields)
        for action in actions:
            self.dispatch(cid, action)

    def dispatch(self, cid: str, action: Action) -> None:
        match action:
            case Compute():
                with self._lock:
                    self._active[cid] = Executor(self.client)
                self._pool.submit(self._run, cid)
            case Release():
                with self._lock:
                    executor = self._active.pop(cid, None)
                if executor is not None:
                    executor.stop()
                self._wake.set()
            case _:
                raise TypeError(f"the runner has no handler for action {action!r}")

    def _loop(self) -> None:
        while not self._stopping.is_set():
            try:
                self._pass()
            except Exception:                      # noqa: BLE001 - the database may be failing; try again
                log.exception("dispatcher pass failed")
            self._wake.wait(0.5)
            self._wake.clear()

    def _pass(self) -> None:
        self._record_pending()
        self._stop_cancelled()
        for cid in self.store.deleted():
            self._remove(cid)
        while len(self._active) < self.settings.max_concurrent and not self._stopping.is_set():
            c = self.store.next_queued()
            if c is None:
                break
            try:
                self.apply(c.id, Event.start)
            except InvalidTransition:          # cancelled in between
                continue

    def _record_pending(self) -> None:
        with self._lock:
            pending = list(self._unrecorded.items())
        for cid, (event, fields) in pending:
            try:
                self.store.apply(cid, event, **fields)    # its Release was carried out when it was refused
            except (InvalidTransition, NotFound):      # moved on or purged since: nothing left to record
                pass
            except Exception:                  # noqa: BLE001 - still refused: kept for the next pass
                continue
            with self._lock:
                self._unrecorded.pop(cid, None)
            log.info("campaign %s: %s recorded at last", cid, event)

    def _stop_cancelled(self) -> None:
        """Stop the work of running campaigns asked to cancel or deleted (their chunks in flight
        too), so that they end within a second, not at their next chunk."""
        with self._lock:
            active = list(self._active.items())
        for cid, executor in active:
            if self.store.get(cid, deleted=True).cancel_requested:
                executor.stop()

    def _should_stop(self, cid: str) -> bool:
        return self._stopping.is_set() or self.store.get(cid, deleted=True).cancel_requested

    def _run(self, cid: str) -> None:
        event, fields = Event.succeed, {}
        try:
            c = self.store.get(cid, deleted=True)
            sc = validate(c.request, **self.settings.limits())
            fields["headline"] = driver.run(
                sc, campaign_dir(self.settings, cid), self._active[cid], chunk_size=self.settings.chunk_size,
                chunk_memory=self.settings.chunk_memory,
                campaign_id=cid, should_stop=lambda: self._should_stop(cid), offload=self._offload_retried,
                on_progress=lambda p: self.store.progress(cid, p.done, p.failed, p.total),
                on_chunk=lambda a, b, n_ok, n_failed: self.store.chunk_done(cid, a, b, n_ok, n_failed))
        except driver.Cancelled:
            event = Event.cancel
        except Exception as exc:                   # noqa: BLE001 - recorded on the campaign, not raised
            log.exception("campaign %s failed", cid)
            event, fields = Event.fail, {"error": f"{type(exc).__name__}: {exc}"}
            if (fault := machine_fault(exc)) is not None:
                fields["error"] += f" ({fault}: retried when the service restarts)"
                fields["retry_on_start"] = 1
        if self._stopping.is_set():                # left running: the next start resumes it
            return
        try:
            self.apply(cid, event, **fields)
        except Exception:                          # noqa: BLE001 - e.g. the disk is full for SQLite too
            log.exception("campaign %s: recording %s failed; retried until it is recorded", cid, event)
            with self._lock:
                self._unrecorded[cid] = (event, fields)
            self.dispatch(cid, Release())

    def _offload_retried(self, fn, *args):
        """The offloaded job (a finished campaign's tables), again when its process dies (the OOM
        killer, an operator's kill), up to ``OFFLOAD_TRIES`` times: its inputs are on disk."""
        for attempt in range(1, OFFLOAD_TRIES + 1):
            try:
                return self.offload(fn, *args)
            except OffloadError:
                if attempt == OFFLOAD_TRIES or self._stopping.is_set():
                    raise
                log.warning("%s died in its process; running it again (%d of %d)", getattr(fn, "__name__", fn),
                            attempt + 1, OFFLOAD_TRIES)

    def _remove(self, cid: str) -> None:
        with self._lock:
            if cid in self._active:
                return
        shutil.rmtree(campaign_dir(self.settings, cid), ignore_errors=True)
        self.store.purge(cid)
