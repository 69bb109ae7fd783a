"""Chunks of samples on disk: found ones kept, missing ones computed on a chunk runner.

Every part of a campaign (the Monte-Carlo samples, subset simulation's level 0, the Saltelli
design of the Sobol' indices) runs its chunks through :func:`compute`, so resuming, progress and
cancellation work the same for all of them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from campaign import parquet
from campaign.assemble import status_ok
from campaign.chunk import Chunk, Plan, run_chunk
from campaign.folder import chunk_files
from campaign.progress import Progress


class ChunkRunner(Protocol):
    def chunks(self, plan: Plan, ranges: list[tuple[int, int]]) -> Iterator[Chunk]: ...
    def map(self, fn: Callable, plan: Plan, tasks: list[tuple], keys: list[str]) -> Iterator[Any]: ...
    def cancel(self) -> None: ...
    def call(self, fn: Callable, *args: Any) -> Any: ...


class InProcess:
    """A chunk runner in this process, one task after the other (tests, small studies)."""

    def chunks(self, plan: Plan, ranges: list[tuple[int, int]]) -> Iterator[Chunk]:
        return self.map(run_chunk, plan, list(ranges), [f"{a}-{b}" for a, b in ranges])

    def map(self, fn: Callable, plan: Plan, tasks: list[tuple], keys: list[str]) -> Iterator[Any]:
        for args in tasks:
            yield fn(plan, *args)

    def cancel(self) -> None:
        pass

    def call(self, fn: Callable, *args: Any) -> Any:
        return fn(*args)


@dataclass
class _Tally:
    """What early stopping needs of one chunk."""

    n_ok: int
    k: int
    failed: int


def ranges(samples: int, chunk_size: int, start: int = 0) -> list[tuple[int, int]]:
    return [(a, min(a + chunk_size, samples)) for a in range(start, samples, chunk_size)]


# a tail piece holds at least this many samples, and a sixteenth of the largest span: a task's own
# costs (its parameter block, its tables, the round trip: about 20 ms) must stay small against
# its simulation (64 samples of stage_skirt take 50 ms with rk4)
SMALLEST_PIECE = 64


def tail_pieces(spans: list[tuple[int, int]], workers: int) -> list[list[tuple[int, int]]]:
    """The tasks of ``spans``: each span whole, but those near the end cut into pieces that shrink
    as the work left does (guided self-scheduling: a piece is ``1 / (2 workers)`` of the samples
    left, at least ``SMALLEST_PIECE`` and a sixteenth of the largest span).

    With whole spans, a campaign of 3 chunks on 2 workers ran its last chunk on one worker while
    the other idled (0.33 s of a 1.5 s run); the last pieces are small, so the workers finish
    together (within 0.08 s). The spans stay what is written to disk (the resume keys): the pieces of a span are
    joined before its files are written, and the rows are the same, every sample being a function
    of its index.
    """
    if workers <= 1:            # one worker idles at no point
        return [[span] for span in spans]
    smallest = max(SMALLEST_PIECE, -(-max(b - a for a, b in spans) // 16))
    left = sum(b - a for a, b in spans)
    out = []
    for a, b in spans:
        parts = []
        while a < b:
            size = max(smallest, -(-left // (2 * workers)))
            end = b if b - (a + size) < smallest else a + size
            parts.append((a, end))
            left -= end - a
            a = end
        out.append(parts)
    return out


def _tally(samples: pa.Table, min_clearance: float) -> _Tally:
    ok = status_ok(samples.column("status"))
    cmin = samples.column("clearance_min").to_numpy(zero_copy_only=False)
    return _Tally(int(ok.sum()), int(np.sum(ok & (cmin < min_clearance))), int((~ok).sum()))


@dataclass
class Watch:
    """Progress, cancellation and chunk bookkeeping shared by every part of a campaign."""

    plan: Plan
    runner: ChunkRunner
    progress: Progress
    on_progress: Callable[[Progress], None] | None = None
    should_stop: Callable[[], bool] | None = None
    on_chunk: Callable[[int, int, int, int], None] | None = None

    def counted(self, start: int, stop: int, samples: pa.Table, found: bool = False) -> _Tally:
        t = _tally(samples, self.plan.scenario.criteria.min_clearance)
        if self.on_chunk:
            self.on_chunk(start, stop, t.n_ok, t.failed)
        self.progress.done += t.n_ok + t.failed
        self.progress.found += (t.n_ok + t.failed) if found else 0
        self.progress.failed += t.failed
        return t

    def report(self) -> None:
        if self.on_progress:
            self.on_progress(self.progress)

    def check(self) -> None:
        if self.should_stop is not None and self.should_stop():
            self.runner.cancel()
            raise Cancelled(f"campaign {self.plan.campaign_id} cancelled after {self.progress.done} samples")


def compute(plan: Plan, folder: Path, spans: list[tuple[int, int]], watch: Watch,
            enough: Callable[[dict[int, _Tally]], bool] | None = None) -> dict[int, _Tally]:
    """The chunks ``spans`` of ``plan`` on disk in ``folder``: those found are kept, the others
    computed; ``enough(tallies)``, asked after each, ends the computation early when True."""
    folder.mkdir(parents=True, exist_ok=True)
    todo, tallies = [], {}
    for a, b in spans:
        fi, fs = chunk_files(folder, a, b)
        if parquet.intact(fi) and parquet.intact(fs):       # else missing or damaged: computed again
            tallies[a] = watch.counted(a, b, pq.read_table(fs, columns=["status", "clearance_min"]), found=True)
        else:
            todo.append((a, b))
    watch.report()
    watch.check()
    if todo and not (enough and enough(tallies)):
        for chunk in watch.runner.chunks(plan, todo):
            fi, fs = chunk_files(folder, chunk.start, chunk.stop)
            parquet.write_sealed(fi, chunk.inputs)
            parquet.write_sealed(fs, chunk.samples)
            tallies[chunk.start] = watch.counted(chunk.start, chunk.stop, chunk.samples)
            watch.report()
            watch.check()
            if enough and enough(tallies):
                watch.runner.cancel()
                break
    return tallies


class Cancelled(Exception):
    """The campaign was asked to stop; its finished chunks stay on disk."""
