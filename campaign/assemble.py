"""The final tables of a campaign, built from its chunk files (SPEC 8).

``inputs`` and ``samples`` are streamed from the chunk files into one file each, in sample order;
``summary``, ``probabilities`` and ``sensitivity`` then read those files a few columns at a time,
so memory grows with the columns of one metric, not with the whole table.

Statistics are over the samples with status ``ok`` (sample 0, the nominal, included): ``n``
counts those with a finite value of the metric, ``n_failed`` the failed samples. In a subset
simulation campaign they are over the unconditional samples only (the nominal and level 0, the
first ``scope`` rows: the chain levels' samples are conditional on small clearances), and the
``recontact`` row of ``probabilities`` is the subset estimate (``campaign.subset``).
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from campaign import parquet
from campaign.statistics import SUMMARY_COLUMNS, abs_ranks, clopper_pearson, describe, ranked, ranks, standardised
from campaign.subset import Estimate
from scenario.schema import Scenario

PROBABILITY_COLUMNS = ("event", "k", "n", "p", "ci_low", "ci_high", "method", "levels", "converged")
# the statistics read their columns in groups of at most this many bytes: one read per column
# cost 0.4 s of a 10^4-sample campaign's 0.65 s of tables (opening the file is most of a read),
# and all of them at once would be 8 GB at 10^7 samples and 100 metrics
READ_BYTES = 256 * 2**20
# the final inputs and samples files are written in row groups of about this many bytes, not one
# per chunk: the samples file of 10^5 samples took 0.20 s to assemble from 25 chunks so, 0.17 s
# in one group (each group has its own pages, statistics and column metadata), and readers
# prefer large groups
GROUP_BYTES = 64 * 2**20
# concurrently: the final tables are built in threads, the inputs' and the samples' file at once,
# then the statistics tables (summary and sensitivity in one pass, probabilities beside it).
# Parquet's reads and writes and numpy's sorts release the GIL, and the workers have left the
# cores idle by then: the tables of a 10^5-sample campaign took 1.22-1.25 s one after the other,
# 1.03-1.13 s so (the rest holds the GIL); 0.50-0.60 s with the one pass and its threads


def concatenate_all(jobs: Sequence[tuple[Sequence[Path], Path]], meta: dict[str, str]) -> list[Path]:
    """:func:`concatenate` of every ``(parts, target)`` of ``jobs``, at once (see ``concurrently``)."""
    with ThreadPoolExecutor(len(jobs)) as pool:
        done = [pool.submit(concatenate, parts, target, meta) for parts, target in jobs]
    return [d.result() for d in done]


def concatenate(parts: Sequence[Path], target: Path, meta: dict[str, str], budget: int = GROUP_BYTES) -> Path:
    """Stream the chunk files ``parts`` (in order) into ``target``, their schema with ``meta`` added,
    in row groups of about ``budget`` bytes (consecutive chunks joined)."""
    schema = pq.read_schema(parts[0])
    schema = schema.with_metadata({**schema.metadata, **{k.encode(): v.encode() for k, v in meta.items()}})
    tmp = target.with_name(f".{target.name}.tmp")
    with pq.ParquetWriter(tmp, schema, use_dictionary=parquet.dictionary_columns(schema)) as writer:
        held: list[pa.Table] = []
        size = 0
        for p in parts:
            held.append(pq.read_table(p).cast(schema))
            size += held[-1].nbytes
            if size >= budget:
                writer.write_table(pa.concat_tables(held))
                held, size = [], 0
        if held:
            writer.write_table(pa.concat_tables(held))
    tmp.replace(target)
    return target


def units_of(path: Path) -> dict[str, str]:
    return json.loads(pq.read_schema(path).metadata[b"units"])


def metric_names(samples: Path) -> list[str]:
    """The numeric metric columns of a samples file."""
    schema = pq.read_schema(samples)
    return [f.name for f in schema if f.name != "sample" and pa.types.is_floating(f.type)]


def _ok(samples: Path, scope: int | None = None) -> np.ndarray:
    """``(n,)`` True for the ok rows within the first ``scope`` rows (all rows when None)."""
    ok = status_ok(pq.read_table(samples, columns=["status"]).column(0))
    if scope is not None:
        ok[scope:] = False
    return ok


def status_ok(status: pa.ChunkedArray) -> np.ndarray:
    """``(n,)`` True where a samples table's ``status`` column says ``ok``."""
    return pc.equal(status, "ok").to_numpy(zero_copy_only=False)


def _column(path: Path, name: str) -> np.ndarray:
    return pq.read_table(path, columns=[name]).column(0).to_numpy(zero_copy_only=False).astype(float)


def _columns(path: Path, names: Sequence[str], budget: int = READ_BYTES) -> Iterator[tuple[str, np.ndarray]]:
    """``(name, values)`` of the columns ``names`` in their order, as floats, read a group of
    about ``budget`` bytes at a time."""
    for group in _groups(path, names, budget):
        yield from group


def _groups(path: Path, names: Sequence[str], budget: int = READ_BYTES) -> Iterator[list[tuple[str, np.ndarray]]]:
    """:func:`_columns` a group at a time."""
    rows = max(pq.read_metadata(path).num_rows, 1)
    size = max(1, budget // (8 * rows))
    for k in range(0, len(names), size):
        table = pq.read_table(path, columns=list(names[k:k + size]))
        yield [(name, col.to_numpy(zero_copy_only=False).astype(float, copy=False))
               for name, col in zip(names[k:k + size], table.columns, strict=True)]


def events(sc: Scenario, samples: Path, scope: int | None = None) -> dict[str, np.ndarray]:
    """Event name -> ``(n_ok,)`` bool occurrence over the ok samples (of the first ``scope`` rows)."""
    ok = _ok(samples, scope)
    names = pq.read_schema(samples).names
    limit = sc.criteria.min_clearance
    out = {"recontact": _column(samples, "clearance_min")[ok] < limit}
    for n in names:
        if n.startswith("clearance_min.") and n != "clearance_min":
            out[f"recontact.{n.split('.', 1)[1]}"] = _column(samples, n)[ok] < limit
    for joint, force in sc.criteria.joint_force_limit.items():
        col = f"joint_force_max.{joint}"
        if col in names:
            out[f"overload.{joint}"] = _column(samples, col)[ok] > force
    return out


def probabilities(sc: Scenario, samples: Path, scope: int | None = None,
                  estimate: Estimate | None = None) -> tuple[dict[str, list], dict[str, str]]:
    """A row per event: Clopper-Pearson over the (unconditional) samples, method ``mc``, one
    level; ``recontact`` from ``estimate`` when the campaign ran subset simulation."""
    rows: dict[str, list] = {c: [] for c in PROBABILITY_COLUMNS}
    for name, hit in events(sc, samples, scope).items():
        k, n = int(hit.sum()), len(hit)
        lo, hi = clopper_pearson(k, n)
        values = (name, k, n, k / n if n else np.nan, float(lo), float(hi), "mc", 1, True)
        if name == "recontact" and estimate is not None:
            e = estimate
            values = (name, e.hits, e.simulations, e.p, e.ci_low, e.ci_high, "subset", e.levels, e.converged)
        for c, v in zip(rows, values, strict=True):
            rows[c].append(v)
    return rows, {c: "" for c in rows}


def summary_and_sensitivity(inputs: Path, samples: Path, scope: int | None = None) -> tuple[dict[str, list], dict[str, list]]:
    """The rows of ``summary`` and of ``sensitivity`` (Spearman's rho of every metric with every
    input), in one pass over the metric columns: each column is sorted once, for its ranks and its
    quantiles (a pass for each read every column twice and partitioned for the quantiles what the
    ranks had sorted: the statistics of 10^5 samples took 0.55 s so, 0.23-0.28 s now)."""
    ok = _ok(samples, scope)
    failed = int((~_ok(samples)[:scope]).sum())
    units = units_of(samples)
    targets = [n for n in pq.read_schema(inputs).names if n != "sample"]
    x = {t: v[ok] for t, v in _columns(inputs, targets)}
    partial: dict[bytes, np.ndarray] = {}

    def inputs_ranked(keep: np.ndarray) -> np.ndarray:
        """``(D, k)`` the inputs' standardised ranks over the rows ``keep``: metrics nan on the
        same rows (a joint never released) share them."""
        key = b"" if keep.all() else np.packbits(keep).tobytes()
        if key not in partial:
            partial[key] = np.array(list(pool.map(lambda v: standardised(ranks(v[keep])), x.values())))
        return partial[key].reshape(len(x), int(keep.sum()))

    def one(column: tuple[str, np.ndarray]) -> tuple[dict, np.ndarray | None, np.ndarray]:
        m, values = column
        y = values[ok]
        keep = np.isfinite(y)
        ry, ordered = ranked(y[keep])
        stats = {"metric": m, "unit": units.get(m, ""), "n_failed": failed, **describe(y, ordered)}
        return stats, (standardised(ry) if keep.sum() >= 3 else None), keep

    summ: dict[str, list] = {c: [] for c in SUMMARY_COLUMNS}
    sens: dict[str, list] = {c: [] for c in ("metric", "input", "spearman", "abs_rank")}
    # the sorts release the GIL: at 10^5 samples two threads took 0.23-0.28 s, one 0.41 s. Two
    # columns at a time, so that no more than two metrics' ranks wait in memory
    threads = 2
    with ThreadPoolExecutor(threads) as pool:
        columns = (c for group in _groups(samples, metric_names(samples)) for c in group)
        while batch := list(itertools.islice(columns, threads)):
            for stats, ry, keep in pool.map(one, batch):
                for c in SUMMARY_COLUMNS:
                    summ[c].append(stats[c])
                rho = np.full(len(targets), np.nan) if ry is None else inputs_ranked(keep) @ ry
                for t, r, k in zip(targets, rho, abs_ranks(rho), strict=True):
                    sens["metric"].append(stats["metric"])
                    sens["input"].append(t)
                    sens["spearman"].append(float(r))
                    sens["abs_rank"].append(int(k))
    return summ, sens


def _event(row: dict) -> dict[str, Any]:
    return {k: row.get(k) for k in ("k", "n", "p", "ci_low", "ci_high", "method", "levels", "converged")}


def headline(sc: Scenario, out: Path) -> dict[str, Any]:
    """The figures a user asks first, read from the finished tables."""
    summ = pq.read_table(out / "summary.parquet").to_pylist()
    probs = {r["event"]: r for r in pq.read_table(out / "probabilities.parquet").to_pylist()}
    sens = pq.read_table(out / "sensitivity.parquet").to_pylist()
    by_metric = {r["metric"]: r for r in summ}
    cmin = by_metric.get("clearance_min", {})
    loads = {}
    for r in summ:
        for k in ("joint_force_max", "joint_moment_max"):
            if r["metric"].startswith(k + "."):
                loads.setdefault(r["metric"].split(".", 1)[1], {})[k.replace("_max", "_p99_865")] = r["p99_865"]
    top = sorted((r for r in sens if r["metric"] == "clearance_min" and r["spearman"] == r["spearman"]),
                 key=lambda r: r["abs_rank"])[:5]
    n_total = pq.read_metadata(out / "samples.parquet").num_rows
    sobol = []
    if (out / "sobol.parquet").exists():
        rows = [r for r in pq.read_table(out / "sobol.parquet").to_pylist()
                if r["metric"] == "clearance_min" and r["ST"] == r["ST"]]
        sobol = [{k: r[k] for k in ("input", "S1", "ST")} for r in sorted(rows, key=lambda r: -r["ST"])[:5]]
    return {
        "samples": n_total,
        "failed": int(cmin.get("n_failed", 0) or 0),
        "clearance_pairs": len(sc.clearance),
        "min_clearance": sc.criteria.min_clearance,
        "recontact": _event(probs.get("recontact", {})),
        "clearance_min": {"p0_135": cmin.get("p0_135"), "p50": cmin.get("p50"), "min": cmin.get("min")},
        "joint_loads_3sigma": loads,
        "overload": {e.split(".", 1)[1]: _event(r) for e, r in probs.items() if e.startswith("overload.")},
        "sensitivity": [{"input": r["input"], "spearman": r["spearman"]} for r in top],
        "sobol": sobol,
    }


def write_statistics(sc: Scenario, out: Path, meta: dict[str, str], scope: int | None = None,
                     estimate: Estimate | None = None) -> None:
    """``summary``, ``probabilities`` and ``sensitivity`` from ``inputs`` and ``samples`` (their
    first ``scope`` rows), with the subset ``estimate`` of P(recontact) when there is one."""
    inputs, samples = out / "inputs.parquet", out / "samples.parquet"
    with ThreadPoolExecutor(2) as pool:      # see ``concurrently``
        both = pool.submit(summary_and_sensitivity, inputs, samples, scope)
        probs = pool.submit(probabilities, sc, samples, scope, estimate)
    (summ, sens), (prob, _) = both.result(), probs.result()
    types = {"n": pa.int64(), "n_failed": pa.int64(), "k": pa.int64(), "abs_rank": pa.int64(),
             "metric": pa.string(), "unit": pa.string(), "event": pa.string(), "input": pa.string(),
             "method": pa.string(), "levels": pa.int64(), "converged": pa.bool_()}
    for name, cols in (("summary", summ), ("probabilities", prob), ("sensitivity", sens)):
        parquet.write(out / f"{name}.parquet", parquet.table(cols, {c: "" for c in cols}, meta,
                                                             {c: t for c, t in types.items() if c in cols}))
