"""The pure entry point a worker runs: a range of sample indices in, its tables out.

No dask here: :func:`run_chunk` is an ordinary function of a :class:`Plan` and two integers, so a
retry after a worker loss recomputes exactly the same rows, and tests can call it directly.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa

from campaign import parquet, subset
from campaign.columns import history_columns, sample_columns, scenario_meta
from campaign.sampling import Design
from core.simulate import Stopped, simulate
from scenario.compile import compile_scenario
from scenario.paths import scalars, unit_of
from scenario.schema import Scenario
from scenario.screening import sample_errors

SAMPLE_TYPES = {"sample": pa.int64(), "status": pa.string(), "error": pa.string(),
                "warnings": pa.list_(pa.string()), "recontact": pa.bool_()}


# the stop probe of the task running in this thread (a worker sets it around every task it runs)
_STOP: ContextVar[Callable[[], bool] | None] = ContextVar("jettison_stop", default=None)


@contextmanager
def stopping(probe: Callable[[], bool]) -> Iterator[None]:
    """Within this block, every simulation asks ``probe()`` between its steps (or blocks of
    samples) and raises :class:`core.simulate.Stopped` when it answers True: a cancelled
    campaign's running chunks end within a fraction of a second, not when they finish."""
    token = _STOP.set(probe)
    try:
        yield
    finally:
        _STOP.reset(token)


@dataclass(frozen=True)
class Plan:
    """Everything a worker needs, shipped once per worker: the scenario and its sampling design."""

    scenario: Scenario
    design: Design
    campaign_id: str
    design_key: str
    meta: dict[str, str]              # file metadata of every table (SPEC 8)

    @classmethod
    def of(cls, sc: Scenario, campaign_id: str | None = None) -> Plan:
        key = design_key(sc)
        cid = campaign_id or f"{key}-{sc.sampling.samples}"
        return cls(sc, Design.of(sc), cid, key, scenario_meta(sc, cid))


def design_key(sc: Scenario) -> str:
    """Names the rows a scenario's campaign produces: its sha256 with the sampling that shapes them."""
    s = sc.sampling
    basis = scenario_meta(sc.model_copy(update={"sampling": s.model_copy(update={"samples": 1})}), "")["scenario_sha256"]
    size = f"-{s.samples}" if s.method == "lhs" else ""
    return hashlib.sha256(f"{basis}-{s.method}-{s.seed}{size}".encode()).hexdigest()[:16]


@dataclass
class Chunk:
    """The rows of samples ``start .. stop - 1``."""

    start: int
    stop: int
    inputs: pa.Table
    samples: pa.Table

    @classmethod
    def joined(cls, parts: list[Chunk]) -> Chunk:
        """One chunk of consecutive ``parts`` (a span run as several tasks)."""
        if len(parts) == 1:
            return parts[0]
        return cls(parts[0].start, parts[-1].stop, pa.concat_tables([p.inputs for p in parts]),
                   pa.concat_tables([p.samples for p in parts]))


def run_chunk(plan: Plan, start: int, stop: int) -> Chunk:
    """Sample, screen and simulate the samples ``start .. stop - 1`` of a campaign."""
    ids = np.arange(start, stop, dtype=np.int64)
    drawn = plan.design.inputs(ids)
    cols, units = simulate_samples(plan.scenario, drawn, ids)
    in_cols: dict[str, Any] = {"sample": ids, **drawn}
    in_units = {"sample": "", **{t: unit_of(t) for t in drawn}}
    return Chunk(start, stop, parquet.table(in_cols, in_units, plan.meta),
                 parquet.table(cols, units, plan.meta, SAMPLE_TYPES))


def run_histories(plan: Plan, samples: list[int], drawn: dict[str, np.ndarray] | None = None) -> pa.Table:
    """The ``histories`` table of the given samples (the nominal and the worst ones), with their
    inputs ``drawn`` (target -> ``(k,)``, in sorted sample order) where the design cannot redraw
    them from their index (subset simulation's chain samples)."""
    ids = np.asarray(sorted(set(samples)), np.int64)
    cols, units = simulate_samples(plan.scenario, plan.design.inputs(ids) if drawn is None else drawn, ids, history=True)
    return parquet.table(cols, units, plan.meta, {"sample": pa.int64(), "body": pa.string()})


@dataclass(frozen=True)
class ChainTask:
    """Chains ``chains (C,)`` of a subset level, from their seeds to their ``lengths (C,)``.

    ``xi (C, D)`` are the seeds' standard normal points, ``g (C,)`` their minimum clearances,
    ``source (C,)`` their sample indices; ``first`` is the sample index of the first new state
    of ``chains[0]`` (the chains' new states take consecutive indices, chain by chain).
    """

    level: int
    threshold: float
    chains: np.ndarray
    xi: np.ndarray
    g: np.ndarray
    source: np.ndarray
    lengths: np.ndarray
    first: int

    @property
    def stop(self) -> int:
        return self.first + int(np.sum(self.lengths - 1))


@dataclass
class ChainChunk(Chunk):
    """The simulated rows of a chain task, and the chains' states step by step (``chain, step,
    sample`` whose point the state holds, ``g``, ``xi.<k>``)."""

    states: pa.Table


def run_chains(plan: Plan, task: ChainTask) -> ChainChunk:
    """Advance the chains of ``task`` by the modified Metropolis algorithm (``campaign.subset``)."""
    xi, g, src = task.xi.copy(), task.g.astype(float).copy(), task.source.astype(np.int64).copy()
    index = task.first + np.concatenate(([0], np.cumsum(task.lengths - 1)[:-1]))   # each chain's first new index
    states = [_states(task.chains, 0, src, g, xi)]
    inputs: list[dict[str, Any]] = []
    samples: list[dict[str, Any]] = []
    units = in_units = {}
    for step in range(1, int(task.lengths.max(initial=1))):
        live = np.flatnonzero(task.lengths > step)
        cand = subset.propose(xi[live], plan.design.seed, task.level, task.chains[live], step)
        changed = np.any(cand != xi[live], axis=1)
        moved, cand = live[changed], cand[changed]
        if len(moved):
            ids = (index[moved] + step - 1).astype(np.int64)
            drawn = plan.design.from_normal(cand)
            cols, units = simulate_samples(plan.scenario, drawn, ids)
            inputs.append({"sample": ids, **drawn})
            in_units = {"sample": "", **{t: unit_of(t) for t in drawn}}
            samples.append(cols)
            gc = np.asarray(cols["clearance_min"], float)
            take = gc <= task.threshold                   # nan (a failed simulation) is rejected
            xi[moved[take]] = cand[take]
            g[moved[take]] = gc[take]
            src[moved[take]] = ids[take]
        states.append(_states(task.chains[live], step, src[live], g[live], xi[live]))
    if not samples:       # no chain moved: the tables keep their columns (the nominal's, no rows)
        zero = np.zeros(1, np.int64)
        drawn = plan.design.inputs(zero)
        cols, units = simulate_samples(plan.scenario, drawn, zero)
        inputs.append({"sample": zero[:0], **{t: v[:0] for t, v in drawn.items()}})
        in_units = {"sample": "", **{t: unit_of(t) for t in drawn}}
        samples.append({c: v[:0] for c, v in cols.items()})
    merged_in = {c: _concat([p[c] for p in inputs]) for c in inputs[0]}
    merged = {c: _concat([p[c] for p in samples]) for c in samples[0]}
    st = {c: _concat([p[c] for p in states]) for c in states[0]}
    # rows in sample order (steps were simulated step by step across the chains)
    return ChainChunk(task.first, task.stop, parquet.table(merged_in, in_units, plan.meta).sort_by("sample"),
                      parquet.table(merged, units, plan.meta, SAMPLE_TYPES).sort_by("sample"),
                      parquet.table(st, {c: "m" if c == "g" else "" for c in st}, plan.meta, {"sample": pa.int64()}))


def _states(chains: np.ndarray, step: int, src: np.ndarray, g: np.ndarray, xi: np.ndarray) -> dict[str, Any]:
    return {"chain": chains.astype(np.int64), "step": np.full(len(chains), step, np.int64),
            "sample": src.astype(np.int64), "g": g.astype(float), **{f"xi.{k}": xi[:, k] for k in range(xi.shape[1])}}


def simulate_samples(sc: Scenario, drawn: dict[str, np.ndarray], ids: np.ndarray,
                     history: bool = False) -> tuple[dict[str, Any], dict[str, str]]:
    """``samples`` columns (with ``history``: ``histories`` columns) of the drawn inputs ``(k,)``.

    A sample whose drawn values break a scenario rule is not simulated and fails with that
    rule's message; if the batch raises, its samples are run one by one so that only the
    culprit fails.
    """
    errors = sample_errors(sc, drawn, len(ids))
    bad = np.array([e is not None for e in errors], bool)
    if bad.any():       # screened samples ride along at nominal values, so the batch stays well posed
        nominal = scalars(sc)
        drawn = {t: np.where(bad, nominal[t], v) for t, v in drawn.items()}
    try:
        cols, units = _simulate(sc, drawn, ids, history)
    except Stopped:
        raise
    except Exception:                      # noqa: BLE001 - one sample's fault must not stop a chunk
        if len(ids) == 1:
            raise
        parts = []
        for i in range(len(ids)):
            one = {t: v[i:i + 1] for t, v in drawn.items()}
            try:
                parts.append(_simulate(sc, one, ids[i:i + 1], history))
            except Stopped:
                raise
            except Exception as exc:       # noqa: BLE001
                bad[i], errors[i] = True, f"{type(exc).__name__}: {exc}"
                parts.append(_simulate(sc, {}, ids[i:i + 1], history))
        cols = {c: _concat([p[0][c] for p in parts]) for c in parts[0][0]}
        units = parts[0][1]
    if not history and bad.any():
        _fail(cols, bad, errors)
    return cols, units


def _simulate(sc: Scenario, drawn: dict[str, np.ndarray], ids: np.ndarray, history: bool):
    model, params = compile_scenario(sc, drawn, len(ids))
    res = simulate(model, params, history_samples=np.arange(len(ids)) if history else [], should_stop=_STOP.get())
    if history:
        return history_columns(res, model, ids)
    return sample_columns(res, model, ids, sc.criteria.min_clearance)


# the smallest scenario that runs the kernel: two bodies, a weld released after one step
_WARM = {"name": "warm-up", "bodies": [
    {"name": name, "mass": 1.0, "cg": [x, 0.0, 0.0], "inertia": [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]}
    for name, x in (("a", -1.0), ("b", 1.0))],
    "joints": [{"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "weld", "release": {"at": 0.001}}],
    "simulation": {"t_end": 0.002, "dt": 0.001}}


def warm_up() -> None:
    """Import what a chunk needs and load the compiled kernel from its cache, by running a chunk
    of a tiny scenario: a worker's first chunk of ``stage_skirt`` took 2.4 s against 1.0 s for the
    next ones (imports and cache load), and 0.37 s of what was left was pandas, which pyarrow
    imports on its first conversion of a Python list (the status and error columns)."""
    from scenario.validation import validate
    run_chunk(Plan.of(validate(_WARM)), 0, 1)


def _fail(cols: dict[str, Any], bad: np.ndarray, errors: list) -> None:
    """Mark samples failed in place: status, error, and no metrics."""
    for name, v in cols.items():
        if name == "status":
            cols[name] = ["failed" if b else s for s, b in zip(v, bad, strict=True)]
        elif name == "error":
            cols[name] = [e if b else old for old, e, b in zip(v, errors, bad, strict=True)]
        elif name == "recontact":
            cols[name] = [None if b else r for r, b in zip(v, bad, strict=True)]
        elif isinstance(v, np.ndarray) and v.dtype.kind == "f":
            cols[name] = np.where(bad, np.nan, v)


def _concat(values: list) -> Any:
    return np.concatenate(values) if isinstance(values[0], np.ndarray) else [x for v in values for x in v]
