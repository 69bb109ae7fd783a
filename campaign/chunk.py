"""The pure entry point a worker runs: a range of sample indices in, its tables out.

No dask here: :func:`run_chunk` is an ordinary function of a :class:`Plan` and two integers, so a
retry after a worker loss recomputes exactly the same rows, and tests can call it directly.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa

from campaign import parquet
from campaign.columns import history_columns, sample_columns, scenario_meta
from campaign.sampling import Design
from core.simulate import simulate
from scenario.compile import compile_scenario
from scenario.paths import scalars, unit_of
from scenario.schema import Scenario
from scenario.screening import sample_errors

SAMPLE_TYPES = {"sample": pa.int64(), "status": pa.string(), "error": pa.string(),
                "warnings": pa.list_(pa.string()), "recontact": pa.bool_()}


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


def run_chunk(plan: Plan, start: int, stop: int) -> Chunk:
    """Sample, screen and simulate the samples ``start .. stop - 1`` of a campaign."""
    ids = np.arange(start, stop, dtype=np.int64)
    drawn = plan.design.inputs(ids)
    cols, units = simulate_samples(plan.scenario, drawn, ids)
    in_cols: dict[str, Any] = {"sample": ids, **drawn}
    in_units = {"sample": "", **{t: unit_of(t) for t in drawn}}
    return Chunk(start, stop, parquet.table(in_cols, in_units, plan.meta),
                 parquet.table(cols, units, plan.meta, SAMPLE_TYPES))


def run_histories(plan: Plan, samples: list[int]) -> pa.Table:
    """The ``histories`` table of the given samples (the nominal and the worst ones)."""
    ids = np.asarray(sorted(set(samples)), np.int64)
    cols, units = simulate_samples(plan.scenario, plan.design.inputs(ids), ids, history=True)
    return parquet.table(cols, units, plan.meta, {"sample": pa.int64(), "body": pa.string()})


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
    except Exception:                      # noqa: BLE001 - one sample's fault must not stop a chunk
        if len(ids) == 1:
            raise
        parts = []
        for i in range(len(ids)):
            one = {t: v[i:i + 1] for t, v in drawn.items()}
            try:
                parts.append(_simulate(sc, one, ids[i:i + 1], history))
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
    res = simulate(model, params, history_samples=np.arange(len(ids)) if history else [])
    if history:
        return history_columns(res, model, ids)
    return sample_columns(res, model, ids, sc.criteria.min_clearance)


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
