"""Variance-based sensitivity (SPEC 15): first-order and total Sobol' indices of every numeric
metric to every dispersed input, from Saltelli's design with Jansen's estimators.

The design (``campaign.sampling.Design.saltelli``) has ``N (D + 2)`` rows in SALib's order, so
for each base row ``j`` the metric gives ``f(A_j)``, ``f(AB^i_j)`` for ``i = 1 .. D`` and
``f(B_j)``. With ``V`` the variance (ddof 0) of all ``f(A)`` and ``f(B)`` (Saltelli et al. 2010,
Table 2, estimators (b) and (f), both Jansen 1999):

    S1_i = (V - mean((f(B) - f(AB^i))^2) / 2) / V
    ST_i = mean((f(A) - f(AB^i))^2) / 2 / V

A base row with any non-finite value of the metric (a failed sample, a joint that never
released) is left out of that metric's indices. The 95 % intervals are percentiles of the
indices over ``BOOTSTRAP`` resamplings of the base rows, drawn from a generator seeded by the
campaign seed, so the table is reproducible. With correlations the design is made in the
independent normal scores and mapped through the campaign's copula: the indices then refer to
those scores, not to the correlated inputs themselves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from campaign import parquet
from campaign.assemble import metric_names
from campaign.chunk import Plan
from campaign.compute import Watch, compute, ranges
from campaign.folder import chunk_dir, chunk_files
from campaign.sampling import SALTELLI_KEY, Design
from scenario.schema import Scenario

BOOTSTRAP = 1000
COLUMNS = ("metric", "input", "S1", "S1_ci_low", "S1_ci_high", "ST", "ST_ci_low", "ST_ci_high")


def simulations(sc: Scenario) -> int:
    """How many simulations the Sobol' design of ``sc`` adds to its campaign (0 without one)."""
    return 0 if sc.sensitivity is None else sc.sensitivity.samples * (len(sc.dispersions) + 2)


def plan_of(plan: Plan) -> Plan:
    """The campaign's plan with Saltelli's design in place of its sampling."""
    return Plan(plan.scenario, Design.saltelli(plan.scenario), f"{plan.campaign_id}-sobol",
                f"{plan.design_key}-sobol", plan.meta)


def run(plan: Plan, out: Path, chunk_size: int, watch: Watch) -> list[tuple[int, int]]:
    """Compute (or resume) the chunks of the design; returns their spans."""
    sp = plan_of(plan)
    spans = ranges(sp.design.rows, chunk_size)
    compute(sp, chunk_dir(out, sp.design_key), spans, watch)
    return spans


def jansen(fA: np.ndarray, fB: np.ndarray, fAB: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``S1 (..., D)`` and ``ST (..., D)`` from ``fA (..., N)``, ``fB (..., N)``, ``fAB (..., N, D)``."""
    V = np.var(np.concatenate([fA, fB], axis=-1), axis=-1)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        S1 = (V - 0.5 * np.mean((fB[..., None] - fAB) ** 2, axis=-2)) / V
        ST = 0.5 * np.mean((fA[..., None] - fAB) ** 2, axis=-2) / V
    return S1, ST


def of_design(y: np.ndarray, D: int, rng: np.random.Generator, bootstrap: int = BOOTSTRAP) -> dict[str, np.ndarray]:
    """Indices ``(D,)`` and their 95 % bootstrap intervals from the design's values ``y (N (D + 2),)``."""
    Y = y.reshape(-1, D + 2)
    Y = Y[np.isfinite(Y).all(axis=1)]
    nan = np.full(D, np.nan)
    fA, fAB, fB = Y[:, 0], Y[:, 1:D + 1], Y[:, D + 1]
    if len(Y) < 2 or np.ptp(np.concatenate([fA, fB])) == 0.0:    # no variance to share out
        return {c: nan for c in COLUMNS[2:]}
    S1, ST = jansen(fA, fB, fAB)
    boot_s1, boot_st = [], []
    for lo in range(0, bootstrap, 100):         # blocks keep the resampled arrays small
        r = rng.integers(0, len(Y), (min(100, bootstrap - lo), len(Y)))
        s1, st = jansen(fA[r], fB[r], fAB[r])
        boot_s1.append(s1)
        boot_st.append(st)
    q = lambda b: np.nanpercentile(np.concatenate(b), [2.5, 97.5], axis=0)  # noqa: E731
    (s1_lo, s1_hi), (st_lo, st_hi) = q(boot_s1), q(boot_st)
    return {"S1": S1, "S1_ci_low": s1_lo, "S1_ci_high": s1_hi, "ST": ST, "ST_ci_low": st_lo, "ST_ci_high": st_hi}


def write(sc: Scenario, out: Path, plan: Plan, spans: list[tuple[int, int]], meta: dict[str, str]) -> Path:
    """``sobol.parquet``: a row per numeric metric and dispersed input, from the chunks ``spans``."""
    sp = plan_of(plan)
    folder = chunk_dir(out, sp.design_key)
    parts = [chunk_files(folder, a, b)[1] for a, b in spans]
    samples = pa.concat_tables([pq.read_table(p) for p in parts])
    ok = np.asarray([s == "ok" for s in samples.column("status").to_pylist()])
    targets = sp.design.targets
    rows: dict[str, list] = {c: [] for c in COLUMNS}
    rng = np.random.default_rng(np.random.SeedSequence(sc.sampling.seed, spawn_key=(SALTELLI_KEY, 1)))
    for m in metric_names(parts[0]):
        y = np.where(ok, samples.column(m).to_numpy(zero_copy_only=False).astype(float), np.nan)
        got = of_design(y, len(targets), rng)
        for i, t in enumerate(targets):
            rows["metric"].append(m)
            rows["input"].append(t)
            for c in COLUMNS[2:]:
                rows[c].append(float(got[c][i]))
    return parquet.write(out / "sobol.parquet", parquet.table(rows, {c: "" for c in COLUMNS}, meta,
                                                             {"metric": pa.string(), "input": pa.string()}))
