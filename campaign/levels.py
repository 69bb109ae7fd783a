"""A subset-simulation campaign, level by level (SPEC 15; the estimator is ``campaign.subset``).

Sample indices: 0 is the nominal (run and reported, not part of the estimator), level 0 is
samples ``1 .. N`` (plain chunks, drawn as ``random`` draws them), and chain level ``j >= 1``
reserves the ``N - Nc`` indices from ``Levels.first_index(j)``, chain by chain, one per new
state; a state whose candidate is the chain's current point (every component rejected) needs no
simulation, so some indices stay unused. Each chain task writes its ``inputs``/``samples`` files
like any chunk, plus its ``states`` file (the chains' states step by step), so a resumed
campaign rebuilds every finished level from its files and computes only what is missing, and
the same seed gives the same rows whatever the chunk size.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from campaign import parquet, subset
from campaign.chunk import ChainTask, Plan, run_chains
from campaign.compute import Watch, compute, ranges
from campaign.folder import chunk_dir, chunk_files
from campaign.subset import Estimate, Levels
from scenario.schema import Scenario

__all__ = ["Estimate", "inputs_of", "planned", "run"]


def planned(sc: Scenario) -> int:
    """Simulations known before the run: the nominal and level 0 (chain levels add theirs)."""
    return sc.sampling.samples + 1


def states_file(folder: Path, start: int, stop: int) -> Path:
    return folder / f"states-{start:09d}-{stop:09d}.parquet"


def run(plan: Plan, out: Path, chunk_size: int, watch: Watch) -> tuple[Estimate, list[tuple[int, int]]]:
    """Run (or resume) every level; returns the estimate and the chunk spans of all the samples."""
    sc = plan.scenario
    lv = Levels(sc.sampling.samples, sc.sampling.seed_fraction)
    target = sc.criteria.min_clearance
    folder = chunk_dir(out, plan.design_key)
    watch.progress.level = 0
    used = ranges(lv.samples + 1, chunk_size)
    compute(plan, folder, used, watch)
    level0 = pa.concat_tables([pq.read_table(chunk_files(folder, a, b)[1], columns=["sample", "status", "clearance_min"])
                               for a, b in used])
    ids = level0.column("sample").to_numpy()[1:]
    g = _clearance(level0)[1:]
    xi = plan.design.normal_scores(ids)
    covs: list[float] = []
    hits: np.ndarray = g < target
    level0_hits = int(np.sum(hits))
    lengths: np.ndarray | None = None
    simulations = lv.samples
    for level in range(1, subset.MAX_LEVELS + 1):
        nxt = subset.threshold(g, ids, lv, target)
        if nxt is None:
            break
        if level == subset.MAX_LEVELS:          # a further level is needed, and none is allowed
            watch.progress.level = watch.progress.threshold = None
            return subset.unconverged(level0_hits, lv, level, simulations), used
        b, seeds = nxt
        covs.append(subset.level0_cov(lv) if lengths is None else subset.level_cov(_per_chain(g <= b, lengths), lengths))
        watch.progress.level, watch.progress.threshold = level, b
        watch.progress.total += lv.new_per_level
        tasks = _tasks(level, b, xi[seeds], g[seeds], ids[seeds], lv, chunk_size)
        states, n_sim = _chains(plan, folder, tasks, watch)
        simulations += n_sim
        watch.progress.total -= lv.new_per_level - n_sim      # states that repeated their chain's point
        watch.report()
        used += [(t.first, t.stop) for t in tasks]
        lengths = lv.lengths
        ids, g = states["sample"], states["g"]
        xi = states["xi"]
        hits = _per_chain(g < target, lengths)
    watch.progress.level = watch.progress.threshold = None
    return subset.estimate(covs, lv, hits, lengths, simulations), used


def _clearance(samples: pa.Table) -> np.ndarray:
    """``clearance_min`` of each row, nan where the simulation failed."""
    ok = pc.equal(samples.column("status"), "ok").to_numpy(zero_copy_only=False)
    return np.where(ok, samples.column("clearance_min").to_numpy(zero_copy_only=False).astype(float), np.nan)


def _per_chain(flat: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """``(C, L)`` indicator sequences from a level's states in (chain, step) order."""
    out = np.zeros((len(lengths), int(lengths.max())), bool)
    out[np.arange(out.shape[1])[None, :] < lengths[:, None]] = flat
    return out


def _tasks(level: int, b: float, xi: np.ndarray, g: np.ndarray, src: np.ndarray, lv: Levels,
           chunk_size: int) -> list[ChainTask]:
    """The chains of a level in tasks of about ``chunk_size`` new states each."""
    lengths, offsets = lv.lengths, lv.offsets()
    per = max(1, chunk_size // max(1, int(lengths.max()) - 1))
    first = lv.first_index(level)
    return [ChainTask(level, b, np.arange(c0, min(c0 + per, lv.seeds)), xi[c0:c0 + per], g[c0:c0 + per],
                      src[c0:c0 + per], lengths[c0:c0 + per], first + int(offsets[c0]))
            for c0 in range(0, lv.seeds, per)]


def _chains(plan: Plan, folder: Path, tasks: list[ChainTask], watch: Watch) -> tuple[dict[str, np.ndarray], int]:
    """Every task's files on disk (found or computed); the level's states in (chain, step) order."""
    todo = []
    for t in tasks:
        if all(parquet.intact(p) for p in (*chunk_files(folder, t.first, t.stop), states_file(folder, t.first, t.stop))):
            watch.counted(t.first, t.stop, pq.read_table(chunk_files(folder, t.first, t.stop)[1],
                                                         columns=["status", "clearance_min"]), found=True)
        else:
            todo.append(t)
    watch.report()
    watch.check()
    keys = [f"jettison-chains-{plan.campaign_id}-{t.level}-{t.first}-{t.stop}" for t in todo]
    for chunk in watch.runner.map(run_chains, plan, [(t,) for t in todo], keys):
        fi, fs = chunk_files(folder, chunk.start, chunk.stop)
        parquet.write_sealed(fi, chunk.inputs)
        parquet.write_sealed(fs, chunk.samples)
        parquet.write_sealed(states_file(folder, chunk.start, chunk.stop), chunk.states)
        watch.counted(chunk.start, chunk.stop, chunk.samples)
        watch.report()
        watch.check()
    st = pa.concat_tables([pq.read_table(states_file(folder, t.first, t.stop)) for t in tasks])
    st = st.sort_by([("chain", "ascending"), ("step", "ascending")])
    D = len(plan.design.dispersions)
    n_sim = sum(pq.read_metadata(chunk_files(folder, t.first, t.stop)[1]).num_rows for t in tasks)
    return {"sample": st.column("sample").to_numpy(), "g": st.column("g").to_numpy(zero_copy_only=False).astype(float),
            "xi": np.stack([st.column(f"xi.{k}").to_numpy() for k in range(D)], axis=1)}, n_sim


def inputs_of(inputs: Path, samples: list[int]) -> dict[str, np.ndarray]:
    """Target -> ``(k,)`` values of the rows ``samples`` (sorted) of an ``inputs`` table."""
    t = pq.read_table(inputs)
    rows = t.filter(pc.is_in(t.column("sample"), pa.array(samples, pa.int64()))).sort_by("sample")
    return {name: rows.column(name).to_numpy(zero_copy_only=False) for name in t.column_names if name != "sample"}
