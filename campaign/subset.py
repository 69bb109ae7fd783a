"""Subset simulation (Au and Beck 2001) of a small failure probability: the pure parts.

The failure is ``g(xi) < target`` with ``g`` the minimum clearance and ``xi`` the point of the
independent standard normal space of the inputs (``campaign.sampling.Design.from_normal``). Level
0 is ``N`` plain Monte-Carlo samples. Each level keeps its ``Nc = round(p0 N)`` samples of
smallest ``g`` as seeds and sets its threshold ``b`` to the largest of them; the next level's
``N`` samples are the states of ``Nc`` Markov chains started at the seeds (the seed is a chain's
first state), each moved by the modified Metropolis algorithm: a component-wise random walk
whose components are accepted with probability ``min(1, phi(xi'_d) / phi(xi_d))``, the candidate
then kept only if ``g(candidate) <= b`` (else the chain repeats its state). The levels stop at
the first whose ``Nc``-th smallest ``g`` is below ``target``; then

    P = p0^m * P_m,   P_m = #{g < target} / N at that level m,

with the conditional probabilities of the intermediate levels exactly ``Nc / N``. Its
coefficient of variation follows Au and Beck (2001), eqs. (27)-(29): level 0 is binomial,
``delta_0^2 = (1 - P_0) / (N P_0)``, and a chain level adds the correlation of the chains'
indicator sequences, ``delta_j^2 = (1 - P_j) / (N P_j) (1 + gamma_j)``, ``gamma_j = 2 sum_k
(N_k / N) rho_j(k)``. The levels are combined by the bound Au and Beck give for fully correlated
levels, ``delta = sum_j delta_j``: the seeds of a level are states of the previous level's
chains, and the sum of squares (uncorrelated levels) was measured to understate the spread of
the estimate over repeated seeds by 1.6x (a linear limit state, N = 1000, p0 = 0.1: measured
coefficient of variation 0.42 at p = 1e-3, 0.94 at 1e-5; this bound gives 0.52 and 0.93; the
sum of squares 0.28 and 0.41). The 95 % interval is lognormal, ``P exp(+-1.96 s)`` with ``s^2 =
ln(1 + delta^2)``: the estimate is positive and skewed.

Randomness: the proposal of chain ``c`` at step ``l`` of level ``j`` comes from
``SeedSequence(seed, spawn_key=(SUBSET_KEY, j, c, l))``, and the seeds are ranked by ``(g,
sample)``, so a campaign's rows depend on the seed and the samples per level only, never on
how chains are grouped into tasks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from campaign.statistics import clopper_pearson

SUBSET_KEY = 2**32 - 4
MAX_LEVELS = 30          # P = p0^30 (1e-30 at p0 = 0.1) is far below any requirement
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Levels:
    """How a level of ``samples`` is split: ``seeds`` chains of the given ``lengths (seeds,)``."""

    samples: int
    p0: float

    @property
    def seeds(self) -> int:
        return int(round(self.p0 * self.samples))

    @property
    def lengths(self) -> np.ndarray:
        """States per chain, its seed included: as equal as ``samples`` allows."""
        n, c = divmod(self.samples, self.seeds)
        return np.array([n + (i < c) for i in range(self.seeds)], np.int64)

    @property
    def new_per_level(self) -> int:
        """Sample indices a chain level reserves (one per state but the seeds)."""
        return self.samples - self.seeds

    def first_index(self, level: int) -> int:
        """The first sample index of chain level ``level >= 1`` (0 is the nominal, level 0 is 1 .. N)."""
        return 1 + self.samples + (level - 1) * self.new_per_level

    def offsets(self) -> np.ndarray:
        """``(seeds + 1,)`` offsets of each chain's new states within a level's indices."""
        return np.concatenate(([0], np.cumsum(self.lengths - 1)))


def rank(g: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """Order of a level's states by ``(g, sample)``; a failed simulation (nan) ranks last."""
    key = np.where(np.isnan(g), np.inf, g)
    return np.lexsort((samples, key))


def threshold(g: np.ndarray, samples: np.ndarray, levels: Levels, target: float) -> tuple[float, np.ndarray] | None:
    """The next threshold and the seeds' positions ``(Nc,)`` in rank order, or None when this
    level already reaches ``target`` (its ``Nc``-th smallest ``g`` is below it)."""
    order = rank(g, samples)
    b = g[order[levels.seeds - 1]]
    if not b >= target:          # below target, or nan (fewer ok samples than seeds): the last level
        return None
    return float(b), order[: levels.seeds]


def propose(xi: np.ndarray, seed: int, level: int, chains: np.ndarray, step: int,
            scale: np.ndarray | float = 1.0) -> np.ndarray:
    """Modified Metropolis candidates ``(C, D)`` for chains ``chains (C,)`` at ``xi (C, D)``.

    Each component takes a normal step of ``scale`` (a scalar or ``(D,)``) and keeps it with
    probability ``min(1, phi(new) / phi(old))`` (the target is the standard normal density).
    """
    out = xi.copy()
    for r, c in enumerate(chains):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(SUBSET_KEY, level, int(c), step)))
        cand = xi[r] + scale * rng.standard_normal(xi.shape[1])
        keep = np.log(rng.random(xi.shape[1])) < 0.5 * (xi[r] ** 2 - cand ** 2)
        out[r, keep] = cand[keep]
    return out


def level_cov(hits: np.ndarray, lengths: np.ndarray) -> float:
    """Coefficient of variation of a chain level's conditional probability estimate.

    ``hits (C, L)`` are the indicator sequences of the ``C`` chains (padded past each chain's
    ``lengths (C,)``), Au and Beck (2001) eqs. (27)-(29).
    """
    C, L = hits.shape
    valid = np.arange(L)[None, :] < lengths[:, None]
    h = np.where(valid, hits, 0.0).astype(float)
    N = int(lengths.sum())
    p = h.sum() / N
    if p <= 0.0 or p >= 1.0:
        return 0.0 if p >= 1.0 else np.inf
    r0 = p * (1.0 - p)
    gamma = 0.0
    for k in range(1, L):
        pairs = valid[:, k:] & valid[:, :-k]
        n_k = int(pairs.sum())
        if n_k == 0:
            break
        r_k = (h[:, k:] * h[:, :-k])[pairs].sum() / n_k - p * p
        gamma += 2.0 * (n_k / N) * r_k / r0
    return float(np.sqrt((1.0 - p) / (N * p) * (1.0 + gamma)))


@dataclass(frozen=True)
class Estimate:
    """The subset estimate of P(g < target), its coefficient of variation and 95 % interval."""

    p: float
    cov: float
    ci_low: float
    ci_high: float
    levels: int          # sampling levels, level 0 included
    simulations: int
    hits: int            # samples below the target at the last level
    converged: bool = True


def unconverged(level0_hits: int, levels: Levels, n_levels: int, simulations: int) -> Estimate:
    """``MAX_LEVELS`` levels without reaching the target: the product of the levels' fractions is
    no estimate then (chains that no longer move go on halving it at p0 = 0.5), so P is unknown
    (nan) and its interval is the Clopper-Pearson one of level 0, the plain Monte Carlo the
    levels started from: the precision the campaign has, not one it lacks."""
    lo, hi = clopper_pearson(level0_hits, levels.samples)
    return Estimate(float("nan"), float("inf"), float(lo), float(hi), n_levels, simulations, level0_hits, False)


def estimate(level_covs: list[float], levels: Levels, last_hits: np.ndarray, last_lengths: np.ndarray | None,
             simulations: int) -> Estimate:
    """Combine the levels: ``level_covs`` of the intermediate levels (0 first), and the
    indicator sequences ``last_hits`` of the last level (``(N,)`` for level 0, ``(C, L)`` with
    ``last_lengths`` for a chain level)."""
    m = len(level_covs)
    N = levels.samples
    k = int(np.sum(last_hits if last_lengths is None else
                   np.where(np.arange(last_hits.shape[1])[None, :] < last_lengths[:, None], last_hits, 0)))
    p_last = k / N
    p = (levels.seeds / N) ** m * p_last
    if last_lengths is None:
        last = np.sqrt((1.0 - p_last) / (N * p_last)) if p_last > 0 else np.inf
    else:
        last = level_cov(last_hits, last_lengths)
    delta2 = float((np.sum(level_covs) + last) ** 2)
    if p > 0 and np.isfinite(delta2):
        s = np.sqrt(np.log1p(delta2))
        lo, hi = p * np.exp(-Z95 * s), p * np.exp(Z95 * s)
    else:   # nothing below the target at the last level: the rule of three on that level
        lo, hi = 0.0, (levels.seeds / N) ** m * min(1.0, 3.0 / N)
    return Estimate(p, float(np.sqrt(delta2)), float(lo), float(hi), m + 1, simulations, k)


def level0_cov(levels: Levels) -> float:
    """Level 0 is plain Monte Carlo: its conditional probability is ``Nc / N`` by construction."""
    p = levels.seeds / levels.samples
    return float(np.sqrt((1.0 - p) / (levels.samples * p)))
