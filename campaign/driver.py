"""Run a campaign into a directory: chunks on the executor, chunk files as they finish, final tables.

Directory layout::

    DIR/chunks/<design key>/inputs-<start>-<stop>.parquet    one pair per finished chunk
    DIR/chunks/<design key>/samples-<start>-<stop>.parquet
    DIR/chunks/<design key>/states-<start>-<stop>.parquet    subset simulation: the chains' states
    DIR/chunks/<design key>-sobol/...                        the Saltelli design of ``sensitivity``
    DIR/{inputs,samples,summary,probabilities,sensitivity,histories}.parquet
    DIR/sobol.parquet                                        with ``sensitivity: {method: sobol}``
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
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from campaign import assemble, levels, parquet, sobol
from campaign.chunk import Plan, run_histories
from campaign.compute import Cancelled, ChunkRunner, InProcess, Watch, _Tally, compute, ranges
from campaign.folder import chunk_dir, chunk_files
from campaign.progress import Progress
from campaign.statistics import clopper_pearson
from scenario.limits import CHUNK_MEMORY, HISTORY_PIECE_BYTES, chunk_rows, sample_history_bytes
from scenario.schema import Scenario

__all__ = ["Cancelled", "ChunkRunner", "InProcess", "finish", "history_samples", "planned", "ranges", "run"]

WORST_HISTORIES = 5
Offload = Callable[..., Any]     # offload(fn, *args) -> fn(*args), run somewhere else


def run(sc: Scenario, out: str | Path, runner: ChunkRunner, chunk_size: int = 1024,
        campaign_id: str | None = None, ci_width: float | None = None,
        on_progress: Callable[[Progress], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
        on_chunk: Callable[[int, int, int, int], None] | None = None,
        offload: Offload | None = None, chunk_memory: float = CHUNK_MEMORY) -> dict[str, Any]:
    """Run (or resume) the campaign of ``sc`` into ``out`` and return its headline statistics.

    ``on_chunk(start, stop, n_ok, n_failed)`` is called for every chunk on disk, found or new.
    ``should_stop`` is polled after each chunk: when it answers True the campaign stops at once
    and :class:`Cancelled` is raised, leaving the finished chunks on disk. ``offload`` runs the
    assembly and statistics (:func:`finish`). Chunks hold at most ``chunk_size`` samples and
    about ``chunk_memory`` bytes (``scenario.limits.chunk_rows``).
    """
    out = Path(out)
    chunk_size = chunk_rows(sc, chunk_size, chunk_memory)
    plan = Plan.of(sc, campaign_id)
    watch = Watch(plan, runner, Progress(planned(sc)), on_progress, should_stop, on_chunk)
    for _ in range(3):
        estimate, used, design = _compute_all(plan, out, chunk_size, ci_width, watch)
        # assembly trusts only chunk files that still match their recorded digests: a damaged one
        # (bytes flipped, truncated, removed since) is computed again by the next pass
        parts = [(plan.design_key, used)] + ([(sobol.plan_of(plan).design_key, design)] if design else [])
        if all(parquet.intact(f) for key, spans in parts for a, b in spans for f in chunk_files(chunk_dir(out, key), a, b)):
            break
        watch.progress = Progress(planned(sc))
    else:
        raise RuntimeError(f"campaign {plan.campaign_id}: chunk files keep changing on disk after they are written")
    return finish(sc, out, plan, used, runner, estimate, design, offload)


def _compute_all(plan: Plan, out: Path, chunk_size: int, ci_width: float | None, watch: Watch):
    """Every chunk of the campaign on disk: its samples (Monte Carlo or subset levels) and the
    Sobol' design; returns the subset estimate (or None), the sample spans and the design's."""
    sc = plan.scenario
    estimate = None
    if sc.sampling.method == "subset":
        estimate, used = levels.run(plan, out, chunk_size, watch)
    else:
        stop_at: list[int] = []

        def enough(tallies: dict[int, _Tally]) -> bool:
            end = _prefix_end(tallies, chunk_size, ci_width)
            if end is not None:
                stop_at.append(end)
            return end is not None

        compute(plan, chunk_dir(out, plan.design_key), ranges(sc.sampling.samples, chunk_size), watch, enough)
        used = [(a, b) for a, b in ranges(sc.sampling.samples, chunk_size) if not stop_at or b <= stop_at[0]]
    design = sobol.run(plan, out, chunk_size, watch) if sc.sensitivity is not None else None
    return estimate, used, design


def planned(sc: Scenario) -> int:
    """Simulations a campaign plans from the start (subset simulation adds its levels' as it goes)."""
    main = levels.planned(sc) if sc.sampling.method == "subset" else sc.sampling.samples
    return main + sobol.simulations(sc)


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


def finish(sc: Scenario, out: Path, plan: Plan, used: Iterable[tuple[int, int]], runner: ChunkRunner,
           estimate: levels.Estimate | None = None, sobol_spans: list[tuple[int, int]] | None = None,
           offload: Offload | None = None) -> dict[str, Any]:
    """Assemble the final tables from the chunk files of ``used`` (and of the Sobol' design's
    ``sobol_spans``) and run the histories. ``offload(fn, *args)``, when given, runs the assembly
    and statistics (file work that grows with the metrics, minutes for hundreds of bodies) where
    it cannot hold the caller's GIL or memory: the service runs it in a child process."""
    used = list(used)
    worst, drawn = (offload or _here)(tabulate, sc, out, plan, used, estimate, sobol_spans)
    parquet.write_pieces(out / "histories.parquet", _histories(plan, sorted(set(worst)), drawn, runner))
    head = assemble.headline(sc, out)
    (out / "headline.json").write_text(json.dumps(head, indent=1, default=float))
    return head


def _histories(plan: Plan, ids: list[int], drawn: dict | None, runner: ChunkRunner,
               piece_bytes: float | None = None) -> Iterator[Any]:
    """The histories of samples ``ids`` (sorted), run as pieces of about ``piece_bytes``
    (``scenario.limits.HISTORY_PIECE_BYTES``) each: a piece's table is written before the next is
    run, so a long history is never held whole (one piece for the usual few hundred points)."""
    per = max(1, int((piece_bytes or HISTORY_PIECE_BYTES) // max(sample_history_bytes(plan.scenario), 1.0)))
    for k in range(0, len(ids), per):
        group = ids[k:k + per]
        part = None if drawn is None else {name: np.asarray(v)[k:k + per] for name, v in drawn.items()}
        yield runner.call(run_histories, plan, group, part)


def _here(fn: Callable, *args: Any) -> Any:
    return fn(*args)


def tabulate(sc: Scenario, out: Path, plan: Plan, used: list[tuple[int, int]], estimate: levels.Estimate | None,
             sobol_spans: list[tuple[int, int]] | None) -> tuple[list[int], dict | None]:
    """The final tables but the histories; returns the samples whose histories are recorded and,
    for subset simulation, their inputs (the chains' samples cannot be redrawn from their index)."""
    folder = chunk_dir(out, plan.design_key)
    meta = dict(plan.meta)
    if estimate is None and used[-1][1] != sc.sampling.samples:   # early stop: the files say how many they hold
        meta["samples_planned"] = str(sc.sampling.samples)
    _, samples = assemble.concatenate_all([([chunk_files(folder, a, b)[k] for a, b in used], out / f"{name}.parquet")
                                           for k, name in enumerate(("inputs", "samples"))], meta)
    # subset simulation: statistics of the unconditional samples only (the nominal and level 0)
    scope = None if estimate is None else sc.sampling.samples + 1
    assemble.write_statistics(sc, out, meta, scope, estimate)
    if sobol_spans is not None:
        sobol.write(sc, out, plan, sobol_spans, meta)
    worst = history_samples(samples)
    drawn = None if estimate is None else levels.inputs_of(out / "inputs.parquet", sorted(set(worst)))
    return worst, drawn


def history_samples(samples: Path, worst: int = WORST_HISTORIES) -> list[int]:
    """Sample 0 and the ``worst`` ok samples of smallest clearance."""
    t = pq.read_table(samples, columns=["sample", "status", "clearance_min"])
    ids = t.column("sample").to_numpy()
    c = t.column("clearance_min").to_numpy(zero_copy_only=False).astype(float)
    ok = assemble.status_ok(t.column("status")) & np.isfinite(c)
    order = ids[ok][np.argsort(c[ok], kind="stable")]
    return [0] + [int(i) for i in order if i != 0][:worst]
