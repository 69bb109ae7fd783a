"""The dispersed inputs of any sample of a campaign (SPEC 7).

The inputs of sample ``i`` depend only on the scenario, the seed, the method and ``i`` (for
``lhs`` also on the sample count), never on which chunk or worker computes them:

1. a point ``u`` of the unit cube ``(0, 1)^D``, one coordinate per dispersion, in the order the
   scenario lists them:
   - ``random``: ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,))).random(D)``,
     computed for a block of indices at once (``campaign.streams``, the same bits);
   - ``sobol``: point ``i - 1`` of a scrambled Sobol' sequence (``scipy.stats.qmc.Sobol``,
     scrambling seeded by ``SeedSequence(seed, spawn_key=(SOBOL_KEY,))``), reached by
     ``fast_forward``, so the first ``2^m`` dispersed samples are a balanced set;
   - ``lhs``: samples ``1 .. n - 1`` are a Latin hypercube of ``n - 1`` strata: coordinate ``d``
     of sample ``i`` is ``(perm_d(i - 1) + v) / (n - 1)`` with one permutation per dimension and
     ``v`` the sample's ``random`` draw. ``perm_d`` is a keyed bijection of ``0 .. n - 2`` (a
     six-round Feistel network on the smallest even number of bits that holds them, walked
     until it lands in range; round keys from ``SeedSequence(seed, spawn_key=(LHS_KEY, d))``),
     evaluated at the chunk's indices only: a table of ``D x n`` strata would cost every
     worker 640 MB at 16 dispersions and 10^7 samples. Extending an lhs campaign changes its
     strata, hence its inputs.
   - ``subset``: level 0 of subset simulation is samples ``1 .. n``, drawn as ``random`` draws
     them; the later levels' samples come from Markov chains in the standard normal space of the
     inputs (``campaign.subset``), mapped to values by :meth:`Design.from_normal`;
   - ``saltelli`` (the design of ``sensitivity: {method: sobol}``, not a ``sampling.method``): row
     ``i = j (D + 2) + k`` of Saltelli's design of ``N`` base rows, in SALib's order: ``k = 0`` is
     row ``j`` of A, ``k = 1 .. D`` row ``j`` of A with column ``k - 1`` from B, ``k = D + 1`` row
     ``j`` of B; A and B are the two halves of point ``j`` of a scrambled ``2D``-dimensional
     Sobol' sequence seeded by ``SeedSequence(seed, spawn_key=(SALTELLI_KEY,))``. No nominal row.
2. correlations: ``z = Phi^-1(u)`` is multiplied by the Cholesky factor of the correlation
   matrix and mapped back with ``Phi`` (a Gaussian copula; marginals are kept exactly);
3. each coordinate through its distribution's inverse CDF gives the offset; the value is
   ``nominal + offset`` (``relative``: ``nominal * (1 + offset)``). A bernoulli target takes
   the opposite of its nominal when ``u < p``. ``lognormal`` offsets are ``exp(mu + sigma z)``
   (positive, e.g. a delay); ``choice`` picks one of its ``values`` as the offset.

Sample 0 is the nominal scenario (but in the saltelli design).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.special import ndtr, ndtri

from campaign.streams import uniforms
from scenario.paths import correlation_matrix, scalars
from scenario.schema import Bernoulli, Choice, Dispersion, Lognormal, Normal, Scenario, Triangular, Uniform

if TYPE_CHECKING:
    from scipy.stats import qmc

SOBOL_KEY = 2**32 - 1
LHS_KEY = 2**32 - 2
SALTELLI_KEY = 2**32 - 3
_EDGE = 2.0**-54   # keeps u inside (0, 1) so that Phi^-1(u) stays finite


@dataclass(frozen=True)
class Design:
    """What sampling needs of a campaign: the dispersions, their nominals and the plan."""

    dispersions: tuple[Dispersion, ...]
    nominal: tuple[float | bool, ...]
    chol: np.ndarray | None       # (D, D) lower Cholesky factor, None without correlations
    method: str
    seed: int
    samples: int

    @classmethod
    def of(cls, sc: Scenario) -> Design:
        known = scalars(sc)
        chol = np.linalg.cholesky(correlation_matrix(sc)) if sc.correlations else None
        return cls(tuple(sc.dispersions), tuple(known[d.target] for d in sc.dispersions), chol,
                   sc.sampling.method, sc.sampling.seed, sc.sampling.samples)

    @classmethod
    def saltelli(cls, sc: Scenario) -> Design:
        """Saltelli's design of ``sc.sensitivity.samples`` base rows (``rows`` = N (D + 2))."""
        if sc.sensitivity is None:
            raise ValueError(f"scenario {sc.name!r} asks for no sensitivity design")
        d = cls.of(sc)
        return cls(d.dispersions, d.nominal, d.chol, "saltelli", sc.sampling.seed, sc.sensitivity.samples)

    @property
    def targets(self) -> list[str]:
        return [d.target for d in self.dispersions]

    @property
    def rows(self) -> int:
        """How many sample indices the design has: ``0 .. rows - 1``."""
        if self.method == "subset":
            return self.samples + 1                       # the nominal and level 0
        if self.method == "saltelli":
            return self.samples * (len(self.dispersions) + 2)
        return self.samples

    def unit_points(self, samples: np.ndarray) -> np.ndarray:
        """``(k, D)`` points of the unit cube of the sample indices ``samples (k,)`` (all >= 1,
        but in the saltelli design)."""
        D = len(self.dispersions)
        if self.method == "sobol":
            return _sobol(self.seed, D, samples - 1, SOBOL_KEY)
        if self.method == "saltelli":
            j, k = np.divmod(samples, D + 2)
            base = _sobol(self.seed, 2 * D, j, SALTELLI_KEY)
            u = base[:, :D].copy()
            u[k == D + 1] = base[k == D + 1, D:]
            mixed = np.flatnonzero((k >= 1) & (k <= D))
            u[mixed, k[mixed] - 1] = base[mixed, D + k[mixed] - 1]
            return u
        u = uniforms(self.seed, samples, D)
        if self.method == "lhs":
            n = self.samples - 1
            strata = (np.stack([permute(samples - 1, n, self.seed, d) for d in range(D)], axis=1) if D
                      else np.zeros((len(samples), 0)))
            u = (strata + u) / n
        return u

    def inputs(self, samples: np.ndarray) -> dict[str, np.ndarray]:
        """Value of every dispersion target for the sample indices ``samples (k,)``.

        Returns target path -> ``(k,)`` array (float64, bool for bernoulli targets).
        """
        samples = np.asarray(samples, np.int64)
        if np.any(samples < 0) or np.any(samples >= self.rows):
            raise ValueError(f"sample indices must lie in [0, {self.rows})")
        dispersed = samples > 0 if self.method != "saltelli" else np.ones(len(samples), bool)
        u = np.full((len(samples), len(self.dispersions)), 0.5)
        u[dispersed] = np.clip(self.unit_points(samples[dispersed]), _EDGE, 1.0 - _EDGE)
        return self._values(u, dispersed)

    def normal_scores(self, samples: np.ndarray) -> np.ndarray:
        """``(k, D)`` independent standard normal scores of the dispersed ``samples (k,)``, the
        point :meth:`from_normal` maps to the same inputs (before the copula)."""
        return ndtri(np.clip(self.unit_points(np.asarray(samples, np.int64)), _EDGE, 1.0 - _EDGE))

    def from_normal(self, xi: np.ndarray) -> dict[str, np.ndarray]:
        """Inputs of the points ``xi (k, D)`` of the independent standard normal space (the
        space of subset simulation's chains); correlations enter through the same copula."""
        xi = np.atleast_2d(np.asarray(xi, float))
        return self._values(np.clip(ndtr(xi), _EDGE, 1.0 - _EDGE), np.ones(len(xi), bool))

    def _values(self, u: np.ndarray, dispersed: np.ndarray) -> dict[str, np.ndarray]:
        """Target path -> ``(k,)`` values of the unit points ``u (k, D)``; rows not ``dispersed``
        take the nominal values."""
        if self.chol is not None:
            u[dispersed] = np.clip(ndtr(ndtri(u[dispersed]) @ self.chol.T), _EDGE, 1.0 - _EDGE)
        out = {}
        for k, (d, nominal) in enumerate(zip(self.dispersions, self.nominal, strict=True)):
            if isinstance(d, Bernoulli):
                out[d.target] = np.where(dispersed & (u[:, k] < d.p), not nominal, bool(nominal))
                continue
            offset = np.where(dispersed, offset_of(d, u[:, k]), 0.0)
            out[d.target] = nominal * (1.0 + offset) if d.relative else nominal + offset
        return out


def offset_of(d: Dispersion, u: np.ndarray) -> np.ndarray:
    """Inverse CDF of a (non-bernoulli) dispersion at ``u (k,)`` in (0, 1)."""
    if isinstance(d, Normal):
        if d.truncate is None:
            return d.mean + d.sigma * ndtri(u)
        lo, hi = ndtr(-d.truncate), ndtr(d.truncate)
        return d.mean + d.sigma * ndtri(lo + u * (hi - lo))
    if isinstance(d, Uniform):
        return d.low + u * (d.high - d.low)
    if isinstance(d, Triangular):
        span = d.high - d.low
        c = (d.mode - d.low) / span
        left = d.low + np.sqrt(u * span * (d.mode - d.low))
        right = d.high - np.sqrt((1.0 - u) * span * (d.high - d.mode))
        return np.where(u < c, left, right)
    if isinstance(d, Lognormal):
        return np.exp(d.mu + d.sigma * ndtri(u))
    if isinstance(d, Choice):
        w = np.ones(len(d.values)) if d.weights is None else np.asarray(d.weights, float)
        cum = np.cumsum(w) / w.sum()
        pick = np.minimum(np.searchsorted(cum, u, side="right"), len(d.values) - 1)
        return np.asarray(d.values, float)[pick]
    raise TypeError(f"no inverse CDF for {type(d).__name__}")


def sobol_engine(seed: int, D: int, key: int) -> qmc.Sobol:
    """The scrambled Sobol' sequence of a design (SALib builds Saltelli's design from the same)."""
    # imported here: scipy.stats took 0.56 s of every worker's start, and only Sobol' designs need it
    from scipy.stats import qmc
    return qmc.Sobol(D, scramble=True, seed=np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key,))))


def _sobol(seed: int, D: int, points: np.ndarray, key: int) -> np.ndarray:
    """Sobol' points ``points (k,)`` (0-based, repeats allowed), read in runs of consecutive indices."""
    out = np.empty((len(points), D))
    if D == 0 or len(points) == 0:
        return out
    order = np.argsort(points, kind="stable")
    s = points[order]
    breaks = np.flatnonzero(np.diff(s) > 1) + 1
    for run in np.split(np.arange(len(s)), breaks):
        engine = sobol_engine(seed, D, key)
        if s[run[0]] > 0:          # scipy's fast_forward(0) underflows
            engine.fast_forward(int(s[run[0]]))
        with warnings.catch_warnings():
            # balance holds for the whole campaign, not for one chunk of it
            warnings.simplefilter("ignore", UserWarning)
            drawn = engine.random(int(s[run[-1]] - s[run[0]]) + 1)
        out[order[run]] = drawn[s[run] - s[run[0]]]
    return out


FEISTEL_ROUNDS = 6
_MIX = (np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB))


def _round(x: np.ndarray, key: np.uint64, mask: np.uint64) -> np.ndarray:
    """A Feistel round function: splitmix64's finaliser of ``x ^ key``, cut to ``mask``."""
    z = x ^ key
    z = (z ^ (z >> np.uint64(30))) * _MIX[0]
    z = (z ^ (z >> np.uint64(27))) * _MIX[1]
    return (z ^ (z >> np.uint64(31))) & mask


def permute(i: np.ndarray, n: int, seed: int, d: int) -> np.ndarray:
    """``perm_d(i)`` for ``i (k,)`` in ``0 .. n - 1``: a pseudo-random permutation of ``0 .. n - 1``
    keyed by ``(seed, d)``, in O(k) memory. Cycle-walking keeps it a bijection of the range:
    a value the network maps out of ``0 .. n - 1`` is mapped again until it lands inside
    (fewer than four times on average, as the network's domain is under ``4 n``)."""
    i = np.asarray(i, np.uint64)
    half = max(1, (max(n - 1, 1).bit_length() + 1) // 2)
    mask = np.uint64((1 << half) - 1)
    keys = np.random.SeedSequence(seed, spawn_key=(LHS_KEY, d)).generate_state(FEISTEL_ROUNDS, np.uint64)
    x = i.copy()
    todo = np.arange(len(x))
    while len(todo):
        left, right = x[todo] >> np.uint64(half), x[todo] & mask
        for key in keys:
            left, right = right, left ^ _round(right, key, mask)
        x[todo] = (left << np.uint64(half)) | right
        todo = todo[x[todo] >= np.uint64(n)]
    return x.astype(np.int64)
