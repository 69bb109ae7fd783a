"""dask as a thin layer: connect to a cluster, ship a plan once, map chunks with stable keys.

The only module of Jettison that imports dask. Task keys are functions of the campaign and the
sample range (``jettison-chunk-<campaign>-<start>-<stop>``), so a chunk recomputed after a
worker loss has the same key and yields the same rows, never a duplicate.
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import dask.config
from distributed import Client, Event, LocalCluster, WorkerPlugin, as_completed, get_client
from distributed.security import Security

from campaign.chunk import Chunk, Plan, run_chunk, stopping
from campaign.compute import Cancelled, tail_pieces
from workers import preload

SCHEDULER_ENV = "JETTISON_SCHEDULER"

# dask's periodic housekeeping, quieted on the local cluster: with the defaults an idle cluster of
# two workers took 11 % of a core (the worker's profiler sampling its threads every 10 ms, the
# event loops' tick every 20 ms, the system monitor every 0.5 s, the memory monitor every 0.1 s),
# which a busy one takes from the kernel; with these 1.5 %. They feed the dashboard and the
# unresponsive-loop warnings; the memory limit is still enforced, checked every second.
# docker-compose.yml sets the same for its scheduler and workers (DASK_* variables).
QUIET = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
         "distributed.admin.system-monitor.interval": "5s", "distributed.worker.memory.monitor-interval": "1s"}


@contextmanager
def connect(scheduler: str | None = None, n_workers: int | None = None,
            tls: tuple[str | Path, str | Path, str | Path] | None = None,
            log_file: Path | None = None) -> Iterator[Client]:
    """A client of ``scheduler`` (or ``$JETTISON_SCHEDULER``), else of an in-process local cluster.

    The local cluster runs one single-threaded worker process per core (the core holds the GIL
    between kernels, so processes, not threads, give parallel speed). It listens on the loopback
    interface only, its dashboard too (on a free port): a dask client runs any code on the workers, so a
    scheduler reachable from elsewhere would be code execution without the API's token. It speaks
    mutual TLS with a CA and certificate made in memory for it (``Security.temporary``), so a local
    process without them (another user's) cannot connect either. An
    external cluster is reached with mutual TLS when ``tls`` names the CA, certificate and key
    files (``JETTISON_DASK_TLS_*``); its scheduler must then listen on ``tls://``.

    ``log_file``: dask's messages (a heartbeat that failed and recovered, a worker restarted) go
    to that file instead of the terminal, from this process and from the local workers.
    """
    address = scheduler or os.environ.get(SCHEDULER_ENV)
    with _logging_to(log_file) as quiet:
        yield from _connected(address, n_workers, tls, quiet)


@contextmanager
def _logging_to(log_file: Path | None) -> Iterator[int]:
    """dask's messages to ``log_file`` for the block (and the level its terminal output is cut to)."""
    if log_file is None:
        yield logging.ERROR
        return
    path = Path(log_file).resolve()
    saved = os.environ.get(preload.LOG_ENV)
    os.environ[preload.LOG_ENV] = str(path)           # the local workers, started in the block, inherit it
    handler = preload.log_to(path)
    try:
        yield logging.CRITICAL + 1
    finally:
        logging.getLogger("distributed").removeHandler(handler)
        if saved is None:
            os.environ.pop(preload.LOG_ENV, None)
        else:
            os.environ[preload.LOG_ENV] = saved


def _connected(address: str | None, n_workers: int | None, tls: tuple[str | Path, str | Path, str | Path] | None,
               quiet: int) -> Iterator[Client]:
    if address:
        security = None if tls is None else Security(
            tls_ca_file=str(tls[0]), tls_client_cert=str(tls[1]), tls_client_key=str(tls[2]), require_encryption=True)
        with Client(address, timeout="30s", security=security) as client:
            client.register_plugin(Warm())
            yield client
        return
    n = n_workers or os.cpu_count() or 1
    # loopback keeps other machines out; TLS with a certificate made for this cluster alone keeps
    # out the other users of this one, who could otherwise run code as the service's user
    security = Security.temporary()
    with dask.config.set(QUIET), LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                              protocol="tls://", security=security,
                                              dashboard_address="127.0.0.1:0", preload=[preload.__name__],
                                              silence_logs=quiet) as cluster, Client(cluster, security=security) as client:
        client.register_plugin(Warm())
        yield client


@contextmanager
def early(scheduler: str | None = None, n_workers: int | None = None,
          tls: tuple[str | Path, str | Path, str | Path] | None = None,
          log_file: Path | None = None) -> Iterator[Callable[[], Client]]:
    """:func:`connect` begun in a thread, so that the caller's own start (its imports, its plan)
    runs while the workers start; yields a function that waits for the client and returns it (or
    raises what connecting raised). The cluster closes when the block ends, in that thread."""
    ready: Future[Client] = Future()
    done = threading.Event()

    def hold() -> None:
        try:
            with connect(scheduler, n_workers, tls, log_file) as client:
                ready.set_result(client)
                done.wait()
        except BaseException as error:     # noqa: BLE001 - handed to the caller's thread
            if not ready.done():
                ready.set_exception(error)

    thread = threading.Thread(target=hold, name="jettison-cluster", daemon=True)
    thread.start()
    try:
        yield ready.result
    finally:
        done.set()
        thread.join()


class Warm(WorkerPlugin):
    """Prepares every worker as it joins (those that replace lost ones too): glibc keeps what a
    chunk frees for the next, and the kernel loads in a thread beside its first tasks
    (``workers.preload.prepare``; on the local cluster the preload has begun it already)."""

    name = "jettison-warm-up"

    def setup(self, worker: Any) -> None:
        preload.prepare()


class Executor:
    """Runs the chunks of one campaign on a dask client.

    :meth:`stop` ends the campaign's work on the cluster: the chunks not started are dropped, and
    the running ones, which poll a dask :class:`~distributed.Event` named after the campaign
    between their steps, raise and free their worker within a fraction of a second (dask cannot
    interrupt a task; a task can only return early).
    """

    def __init__(self, client: Client | Callable[[], Client], retries: int = 3):
        self._client = client
        self.retries = retries
        self._futures: list = []
        self._shipped: dict[str, Any] = {}    # design key -> the plan's future, kept for the campaign
        self._events: set[str] = set()       # the stop events of the campaigns this executor ran
        self._stopped = False

    @property
    def client(self) -> Client:
        """The client; given a function (:func:`early`), the one it returns, asked for at the first use."""
        if callable(self._client) and not isinstance(self._client, Client):
            self._client = self._client()
        return self._client

    def chunks(self, plan: Plan, ranges: Sequence[tuple[int, int]]) -> Iterator[Chunk]:
        """Yield the chunks of ``ranges`` as they finish (in no particular order); the last ones
        run as several smaller tasks (``campaign.compute.tail_pieces``), so that the workers
        finish together."""
        cut = tail_pieces(list(ranges), sum(self.client.nthreads().values()))
        owner = {piece: i for i, parts in enumerate(cut) for piece in parts}
        tasks = [piece for parts in cut for piece in parts]
        done: dict[int, dict[int, Chunk]] = {}
        for chunk in self.map(run_chunk, plan, tasks, [chunk_key(plan, a, b) for a, b in tasks]):
            i = owner[(chunk.start, chunk.stop)]
            got = done.setdefault(i, {})
            got[chunk.start] = chunk
            if len(got) == len(cut[i]):
                yield Chunk.joined([got[a] for a, _ in cut[i]])
                del done[i]

    def map(self, fn: Callable, plan: Plan, tasks: Sequence[tuple], keys: Sequence[str]) -> Iterator[Any]:
        """Yield ``fn(plan, *task)`` for every task as it finishes, each under its key; raises
        :class:`~campaign.compute.Cancelled` once :meth:`stop` was called."""
        if not tasks:
            return
        self._raise_if_stopped()
        event = self._event(plan.campaign_id)
        # one scatter per plan for the whole campaign: subset simulation maps once per level, and a
        # plan scattered again under the same (hashed) key while the last one is being released
        # loses its tasks' dependency
        shipped = self._shipped.get(plan.design_key)
        if shipped is None:
            shipped = self._shipped[plan.design_key] = self.client.scatter(plan, broadcast=True, hash=True)
        self._futures = [self.client.submit(stoppable, event, fn, shipped, *args, key=key, retries=self.retries,
                                            pure=False) for args, key in zip(tasks, keys, strict=True)]
        try:
            for fut in as_completed(self._futures):
                self._raise_if_stopped()
                result = fut.result()
                fut.release()
                yield result
        finally:
            self.cancel()
        self._raise_if_stopped()

    def cancel(self) -> None:
        """Drop the chunks not yet gathered (an early stop or a cancelled campaign)."""
        if self._futures:
            self.client.cancel(self._futures)
            self._futures = []

    def stop(self) -> None:
        """Stop the campaign's work now, running chunks included (cancel, delete, shutdown); the
        iterators of :meth:`map` and :meth:`call` then raise :class:`~campaign.compute.Cancelled`."""
        self._stopped = True
        busy = bool(self._futures)
        self.cancel()
        for name in self._events if busy else ():     # a finished campaign leaves no event behind
            Event(name, client=self.client).set()

    def call(self, fn, *args):
        """Run one function on the cluster (the history re-runs) and return its value."""
        self._raise_if_stopped()
        event = self._event(args[0].campaign_id) if args and isinstance(args[0], Plan) else None
        fut = self.client.submit(stoppable, event, fn, *args, pure=False)
        self._futures = [fut]
        try:
            return fut.result()
        except Exception:
            self._raise_if_stopped()
            raise
        finally:
            self._futures = []

    def _event(self, campaign_id: str) -> str:
        """The name of the campaign's stop event, cleared when the executor first uses it (a
        campaign resumed on an external cluster must not find the event its last run set)."""
        name = f"jettison-stop-{campaign_id}"
        if name not in self._events:
            self._events.add(name)
            Event(name, client=self.client).clear()
        return name

    def _raise_if_stopped(self) -> None:
        if self._stopped:
            raise Cancelled("the campaign was stopped")


class _Probe:
    """Whether a stop event is set, asked of the scheduler every ``every`` seconds by a thread of
    its own: a probe that asked from the task's thread held the kernel for each round trip to
    the busy driver process. (Not a long-poll ``Event.wait``: the waits still pending when a
    cluster shuts down are logged as errors by its scheduler.)"""

    def __init__(self, name: str, every: float = 0.25):
        # the task's client, found here: the watching thread is not a task and would find none
        self.event, self.every = Event(name, client=get_client()), every
        self._set = False
        self._closed = threading.Event()
        threading.Thread(target=self._watch, name="jettison-stop-probe", daemon=True).start()

    def _watch(self) -> None:
        while not self._closed.wait(self.every):
            try:
                if self.event.is_set():
                    self._set = True
                    return
            except Exception:                  # noqa: BLE001 - a scheduler gone away: the task's
                return                         # own result cannot be delivered either

    def __call__(self) -> bool:
        return self._set

    def close(self) -> None:
        self._closed.set()


def stoppable(event: str | None, fn: Callable, *args: Any) -> Any:
    """``fn(*args)`` on a worker, its simulations polling the stop event ``event``."""
    if event is None:
        return fn(*args)
    probe = _Probe(event)
    try:
        with stopping(probe):
            return fn(*args)
    finally:
        probe.close()


def chunk_key(plan: Plan, start: int, stop: int) -> str:
    return f"jettison-chunk-{plan.campaign_id}-{start}-{stop}"
