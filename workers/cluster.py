"""dask as a thin layer: connect to a cluster, ship a plan once, map chunks with stable keys.

The only module of Jettison that imports dask. Task keys are functions of the campaign and the
sample range (``jettison-chunk-<campaign>-<start>-<stop>``), so a chunk recomputed after a
worker loss has the same key and yields the same rows, never a duplicate.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from distributed import Client, LocalCluster, as_completed
from distributed.security import Security

from campaign.chunk import Chunk, Plan, run_chunk

SCHEDULER_ENV = "JETTISON_SCHEDULER"


@contextmanager
def connect(scheduler: str | None = None, n_workers: int | None = None,
            tls: tuple[str | Path, str | Path, str | Path] | None = None) -> Iterator[Client]:
    """A client of ``scheduler`` (or ``$JETTISON_SCHEDULER``), else of an in-process local cluster.

    The local cluster runs one single-threaded worker process per core (the core holds the GIL
    between kernels, so processes, not threads, give parallel speed). It listens on the loopback
    interface only, its dashboard too (on a free port): a dask client runs any code on the workers, so a
    scheduler reachable from elsewhere would be code execution without the API's token. An
    external cluster is reached with mutual TLS when ``tls`` names the CA, certificate and key
    files (``JETTISON_DASK_TLS_*``); its scheduler must then listen on ``tls://``.
    """
    address = scheduler or os.environ.get(SCHEDULER_ENV)
    if address:
        security = None if tls is None else Security(
            tls_ca_file=str(tls[0]), tls_client_cert=str(tls[1]), tls_client_key=str(tls[2]), require_encryption=True)
        with Client(address, timeout="30s", security=security) as client:
            yield client
        return
    n = n_workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


class Executor:
    """Runs the chunks of one campaign on a dask client."""

    def __init__(self, client: Client, retries: int = 3):
        self.client = client
        self.retries = retries
        self._futures: list = []
        self._shipped: dict[str, Any] = {}    # design key -> the plan's future, kept for the campaign

    def chunks(self, plan: Plan, ranges: Sequence[tuple[int, int]]) -> Iterator[Chunk]:
        """Yield the chunks of ``ranges`` as they finish (in no particular order)."""
        return self.map(run_chunk, plan, list(ranges), [chunk_key(plan, a, b) for a, b in ranges])

    def map(self, fn: Callable, plan: Plan, tasks: Sequence[tuple], keys: Sequence[str]) -> Iterator[Any]:
        """Yield ``fn(plan, *task)`` for every task as it finishes, each under its key."""
        if not tasks:
            return
        # one scatter per plan for the whole campaign: subset simulation maps once per level, and a
        # plan scattered again under the same (hashed) key while the last one is being released
        # loses its tasks' dependency
        shipped = self._shipped.get(plan.design_key)
        if shipped is None:
            shipped = self._shipped[plan.design_key] = self.client.scatter(plan, broadcast=True, hash=True)
        self._futures = [self.client.submit(fn, shipped, *args, key=key, retries=self.retries, pure=False)
                         for args, key in zip(tasks, keys, strict=True)]
        try:
            for fut in as_completed(self._futures):
                result = fut.result()
                fut.release()
                yield result
        finally:
            self.cancel()

    def cancel(self) -> None:
        """Drop the chunks not yet gathered (an early stop or a cancelled campaign)."""
        if self._futures:
            self.client.cancel(self._futures)
            self._futures = []

    def call(self, fn, *args):
        """Run one function on the cluster (the history re-runs) and return its value."""
        return self.client.submit(fn, *args, pure=False).result()


def chunk_key(plan: Plan, start: int, stop: int) -> str:
    return f"jettison-chunk-{plan.campaign_id}-{start}-{stop}"
