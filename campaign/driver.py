"""Run a campaign into a directory: chunks on the executor, chunk files as they finish, final tables.

Directory layout::

    DIR/chunks/<design key>/inputs-<start>-<stop>.parquet    one pair per finished chunk
    DIR/chunks/<design key>/samples-<start>-<stop>.parquet
    DIR/{inputs,samples,summary,probabilities,sensitivity,histories}.parquet
    DIR/headline.json

A chunk file is written under a temporary name and renamed, so what is on disk is finished work.
Running the same campaign into the same directory again resumes it: chunks already on disk are
kept, the others computed. The design key names the rows a scenario and its sampling produce
(``campaign.chunk.design_key``), so extending a campaign to more samples reuses the chunks whose
ranges it shares.

Early stop (``ci_width``): after each chunk, the longest run of finished chunks from sample 0 is
tested; once its Clopper-Pearson interval on P(recontact) is narrower than ``ci_width``, the
campaign ends with exactly that prefix (the same rows whatever the order chunks finish in).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from campaign import assemble, parquet
from campaign.chunk import Chunk, Plan, run_histories
from campaign.folder import chunk_dir, chunk_files
from campaign.progress import Progress
from campaign.statistics import clopper_pearson
from scenario.schema import Scenario

WORST_HISTORIES = 5


class ChunkRunner(Protocol):
    def chunks(self, plan: Plan, ranges: list[tuple[int, int]]) -> Iterator[Chunk]: ...
    def cancel(self) -> None: ...
    def call(self, fn: Callable, *args: Any) -> Any: ...


@dataclass
class _Tally:
    """What early stopping needs of one chunk."""

    n_ok: int
    k: int
    failed: int


def ranges(samples: int, chunk_size: int) -> list[tuple[int, int]]:
    return [(a, min(a + chunk_size, samples)) for a in range(0, samples, chunk_size)]


def _tally(samples: pa.Table, min_clearance: float) -> _Tally:
    ok = assemble.status_ok(samples.column("status"))
    cmin = samples.column("clearance_min").to_numpy(zero_copy_only=False)
    return _Tally(int(ok.sum()), int(np.sum(ok & (cmin < min_clearance))), int((~ok).sum()))


def run(sc: Scenario, out: str | Path, runner: ChunkRunner, chunk_size: int = 1024,
        campaign_id: str | None = None, ci_width: float | None = None,
        on_progress: Callable[[Progress], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
        on_chunk: Callable[[int, int, int, int], None] | None = None) -> dict[str, Any]:
    """Run (or resume) the campaign of ``sc`` into ``out`` and return its headline statistics.

    ``on_chunk(start, stop, n_ok, n_failed)`` is called for every chunk on disk, found or new.
    ``should_stop`` is polled after each chunk: when it answers True the campaign stops at once
    and :class:`Cancelled` is raised, leaving the finished chunks on disk.
    """
    out = Path(out)
    plan = Plan.of(sc, campaign_id)
    folder = chunk_dir(out, plan.design_key)
    folder.mkdir(parents=True, exist_ok=True)
    todo, tallies = [], {}
    for a, b in ranges(sc.sampling.samples, chunk_size):
        fi, fs = chunk_files(folder, a, b)
        if fi.exists() and fs.exists():
            tallies[a] = t = _tally(pq.read_table(fs, columns=["status", "clearance_min"]), sc.criteria.min_clearance)
            if on_chunk:
                on_chunk(a, b, t.n_ok, t.failed)
        else:
            todo.append((a, b))
    prog = Progress(sc.sampling.samples, done=sum(t.n_ok + t.failed for t in tallies.values()),
                    failed=sum(t.failed for t in tallies.values()))
    if on_progress:
        on_progress(prog)
    stop_at = _prefix_end(tallies, chunk_size, ci_width)
    if should_stop is not None and should_stop():
        raise Cancelled(f"campaign {plan.campaign_id} cancelled before it started")
    if stop_at is None and todo:
        for chunk in runner.chunks(plan, todo):
            fi, fs = chunk_files(folder, chunk.start, chunk.stop)
            parquet.write(fi, chunk.inputs)
            parquet.write(fs, chunk.samples)
            t = _tally(chunk.samples, sc.criteria.min_clearance)
            tallies[chunk.start] = t
            if on_chunk:
                on_chunk(chunk.start, chunk.stop, t.n_ok, t.failed)
            prog.done += t.n_ok + t.failed
            prog.failed += t.failed
            if on_progress:
                on_progress(prog)
            if should_stop is not None and should_stop():
                runner.cancel()
                raise Cancelled(f"campaign {plan.campaign_id} cancelled after {prog.done} samples")
            stop_at = _prefix_end(tallies, chunk_size, ci_width)
            if stop_at is not None:
                runner.cancel()
                break
    used = [(a, b) for a, b in ranges(sc.sampling.samples, chunk_size) if stop_at is None or b <= stop_at]
    return finish(sc, out, plan, used, runner)


class Cancelled(Exception):
    """The campaign was asked to stop; its finished chunks stay on disk."""


def _prefix_end(tallies: dict[int, _Tally], chunk_size: int, ci_width: float | None) -> int | None:
    """End of the shortest finished prefix whose P(recontact) interval is narrower than ``ci_width``."""
    if ci_width is None:
        return None
    n = k = 0
    a = 0
    while a in tallies:
        n += tallies[a].n_ok
        k += tallies[a].k
        a += chunk_size
        lo, hi = clopper_pearson(k, n)
        if n and float(hi - lo) < ci_width:
            return a
    return None


def finish(sc: Scenario, out: Path, plan: Plan, used: Iterable[tuple[int, int]], runner: ChunkRunner) -> dict[str, Any]:
    """Assemble the final tables from the chunk files of ``used`` and run the histories."""
    folder = chunk_dir(out, plan.design_key)
    used = list(used)
    meta = dict(plan.meta)
    if used[-1][1] != sc.sampling.samples:     # early stop: the files say how many samples they hold
        meta["samples_planned"] = str(sc.sampling.samples)
    assemble.concatenate([chunk_files(folder, a, b)[0] for a, b in used], out / "inputs.parquet", meta)
    samples = assemble.concatenate([chunk_files(folder, a, b)[1] for a, b in used], out / "samples.parquet", meta)
    assemble.write_statistics(sc, out, meta)
    parquet.write(out / "histories.parquet", runner.call(run_histories, plan, history_samples(samples)))
    head = assemble.headline(sc, out)
    (out / "headline.json").write_text(json.dumps(head, indent=1, default=float))
    return head


def history_samples(samples: Path, worst: int = WORST_HISTORIES) -> list[int]:
    """Sample 0 and the ``worst`` ok samples of smallest clearance."""
    t = pq.read_table(samples, columns=["sample", "status", "clearance_min"])
    ids = t.column("sample").to_numpy()
    c = t.column("clearance_min").to_numpy(zero_copy_only=False).astype(float)
    ok = assemble.status_ok(t.column("status")) & np.isfinite(c)
    order = ids[ok][np.argsort(c[ok], kind="stable")]
    return [0] + [int(i) for i in order if i != 0][:worst]
