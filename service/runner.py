"""The runner: feeds queued campaigns to dask, records their chunks, finalises or fails them.

A dispatcher thread starts queued campaigns (up to ``max_concurrent`` at once) in a thread pool;
each runs :func:`campaign.driver.run` into ``<data dir>/campaigns/<id>`` on the shared dask
client. On start, campaigns left ``running`` by a stopped or killed service are requeued; their
chunks on disk are kept and only the missing ones are computed. Stopping the runner leaves
running campaigns ``running`` in the database, so the next start resumes them.
"""

from __future__ import annotations

import logging
import shutil
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from campaign import driver
from scenario.validation import validate
from service.lifecycle import Action, Compute, Event, InvalidTransition, Release, Status
from service.settings import Settings
from service.store import Store
from workers.cluster import Executor

log = logging.getLogger("jettison.runner")


def campaign_dir(settings: Settings, cid: str) -> Path:
    return Path(settings.data_dir) / "campaigns" / cid


class Runner:
    def __init__(self, store: Store, settings: Settings, client):
        self.store, self.settings, self.client = store, settings, client
        self._pool = ThreadPoolExecutor(settings.max_concurrent, thread_name_prefix="campaign")
        self._active: dict[str, Executor] = {}    # the campaigns holding a slot, and their chunks
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="dispatcher", daemon=True)

    def start(self) -> None:
        for c in self.store.with_status(Status.running):
            self.apply(c.id, Event.requeue)
            log.info("requeued campaign %s left running", c.id)
        self._thread.start()

    def stop(self) -> None:
        """Stop at once (SIGTERM): running campaigns drop their outstanding chunks and stay
        ``running`` in the database with their finished chunks on disk, so the next start resumes
        them; nothing waits for a chunk in flight."""
        self._stopping.set()
        self._wake.set()
        with self._lock:
            executors = list(self._active.values())
        for executor in executors:
            executor.cancel()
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
                    executor.cancel()
                self._wake.set()
            case _:
                raise TypeError(f"the runner has no handler for action {action!r}")

    def _loop(self) -> None:
        while not self._stopping.is_set():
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
            self._wake.wait(0.5)
            self._wake.clear()

    def _should_stop(self, cid: str) -> bool:
        return self._stopping.is_set() or self.store.get(cid, deleted=True).cancel_requested

    def _run(self, cid: str) -> None:
        event, fields = Event.succeed, {}
        try:
            c = self.store.get(cid, deleted=True)
            sc = validate(c.request, **self.settings.limits())
            fields["headline"] = driver.run(
                sc, campaign_dir(self.settings, cid), self._active[cid], chunk_size=self.settings.chunk_size,
                campaign_id=cid, should_stop=lambda: self._should_stop(cid),
                on_progress=lambda p: self.store.progress(cid, p.done, p.failed, p.total),
                on_chunk=lambda a, b, n_ok, n_failed: self.store.chunk_done(cid, a, b, n_ok, n_failed))
        except driver.Cancelled:
            event = Event.cancel
        except Exception as exc:                   # noqa: BLE001 - recorded on the campaign, not raised
            log.exception("campaign %s failed", cid)
            event, fields = Event.fail, {"error": f"{type(exc).__name__}: {exc}"}
        if self._stopping.is_set():                # left running: the next start resumes it
            return
        try:
            self.apply(cid, event, **fields)
        except Exception:
            log.exception("campaign %s: recording %s failed", cid, event)
            self.dispatch(cid, Release())

    def _remove(self, cid: str) -> None:
        with self._lock:
            if cid in self._active:
                return
        shutil.rmtree(campaign_dir(self.settings, cid), ignore_errors=True)
        self.store.purge(cid)
