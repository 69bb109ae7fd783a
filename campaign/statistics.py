"""Campaign statistics as pure functions of arrays (SPEC 8: summary, probabilities, sensitivity).

Conventions: quantiles interpolate linearly between order statistics (numpy's default, Hyndman and
Fan type 7); ``std`` is the sample standard deviation (ddof = 1); probabilities carry the exact
Clopper-Pearson interval; Spearman's rho is the Pearson correlation of average ranks, nan where
either column is constant.
"""

from __future__ import annotations

import numpy as np
from scipy.special import betaincinv

QUANTILES = {"p0_135": 0.00135, "p1": 0.01, "p5": 0.05, "p50": 0.5, "p95": 0.95, "p99": 0.99,
             "p99_865": 0.99865}
SUMMARY_COLUMNS = ("metric", "unit", "n", "n_failed", "mean", "std", "min", *QUANTILES, "max")


def describe(values: np.ndarray, ordered: np.ndarray | None = None) -> dict[str, float]:
    """Mean, std, min, the SPEC quantiles and max of the finite entries of ``values (n,)``;
    ``ordered``, when the caller has it, is those entries sorted (quantiles of a sorted array cost a
    fifth of an unsorted one's: 0.5 against 2.5 ms at 10^5)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return {"n": 0, "mean": np.nan, "std": np.nan, "min": np.nan,
                **{k: np.nan for k in QUANTILES}, "max": np.nan}
    qs = np.quantile(v if ordered is None else ordered, list(QUANTILES.values()))
    return {"n": len(v), "mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else np.nan,
            "min": float(v.min()), **dict(zip(QUANTILES, qs.tolist(), strict=True)), "max": float(v.max())}


def clopper_pearson(k: np.ndarray | int, n: np.ndarray | int, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Exact two-sided binomial interval of ``k`` events in ``n`` trials (0 and 1 at the ends)."""
    k, n = np.asarray(k, float), np.asarray(n, float)
    alpha = 1.0 - level
    with np.errstate(invalid="ignore", divide="ignore"):
        low = np.where(k > 0, betaincinv(k, n - k + 1, alpha / 2), 0.0)
        high = np.where(k < n, betaincinv(k + 1, n - k, 1 - alpha / 2), 1.0)
    return np.where(n > 0, low, np.nan), np.where(n > 0, high, np.nan)


def ranks(x: np.ndarray) -> np.ndarray:
    """Average ranks of ``x (n,)`` from 1 (ties share their mean rank; all nan if any is nan), as
    ``scipy.stats.rankdata``. An unstable sort is enough, since tied values get one rank whatever
    their order: at 10^6 samples rankdata's stable sort took 12.7 s of a campaign's 36 s finish."""
    return ranked(x)[0]


def ranked(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``ranks(x)`` and ``x (n,)`` sorted, from the one sort (nan last)."""
    x = np.asarray(x, float)
    order = np.argsort(x, kind="quicksort")
    xs = x[order]
    if len(x) and np.isnan(xs[-1]):
        return np.full(len(x), np.nan), xs
    first = np.empty(len(x), bool)
    first[:1] = True
    np.not_equal(xs[1:], xs[:-1], out=first[1:])
    out = np.empty(len(x))
    if first.all():     # no ties (a continuous metric): half the time of the general case
        out[order] = np.arange(1.0, len(x) + 1.0)
        return out, xs
    group = np.cumsum(first) - 1
    start = np.flatnonzero(first)
    count = np.diff(np.append(start, len(x)))
    out[order] = (start + 0.5 * (count - 1) + 1.0)[group]
    return out, xs


def standardised(rank: np.ndarray) -> np.ndarray:
    """``rank (n,)`` centred and scaled to unit length (nan where all are tied): Spearman's rho of two
    such vectors is their dot product, so a campaign's inputs are standardised once for all its
    metrics (at 10^6 samples the per-pair means and norms took 9.6 s of a 39 s finish)."""
    a = rank - rank.mean()
    # einsum, not BLAS: the summary's threads call this at once, and OpenBLAS's own threads under
    # two callers made two threads no faster than one
    norm = np.sqrt(np.einsum("i,i", a, a))
    return a / norm if norm > 0 else np.full(len(a), np.nan)


def abs_ranks(rho: np.ndarray) -> np.ndarray:
    """1 for the input with the largest |rho|, 2 for the next, ...; nan entries come last."""
    key = np.where(np.isnan(rho), -1.0, np.abs(rho))
    order = np.argsort(-key, kind="stable")
    out = np.empty(len(rho), np.int64)
    out[order] = np.arange(1, len(rho) + 1)
    return out
