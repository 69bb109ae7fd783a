"""The clearance minimum between step ends (SPEC 14), on an error-controlled step's dense output.

A dopri5 step may be long (a free flight of tenths of a second), and two bodies can pass closest
inside it. After every accepted step each pair's clearance rate is taken at the new state (a
forward difference along the state's derivative); a pair whose clearance fell at the step's start
and rises at its end has a minimum inside, and that minimum is searched for on the step's dense
output (``core.control.dense``): first on a grid of ``GRID`` points (a pair's clearance is the
least over its rows, so it has kinks and can have several local minima where the nearest point
changes), then by Brent's method between the grid points either side of the lowest: parabolic
steps where the parabola through the bracket and the best point is convex with its vertex well
inside, golden-section steps otherwise, until the bracket is the events' time tolerance.

Every value taken is the clearance of a state of the interpolated trajectory, so the search
lowers a minimum only to a value the trajectory reaches (within the dense output's tolerance).
What it can miss: a dip inside a step whose rate does not change sign at the ends (falling,
rising, falling again), and of two dips less than a grid interval apart, the deeper one. The
numpy form (``between``) and the kernel's (``fused_between``) take the same trials.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from core.clearance import MIN_TIME_TIE
from core.control import fused_dense
from core.fused import distance, kin
from core.fused.cache import njit
from core.fused.distance import N_PAIR
from core.fused.vec import JIT

GRID = 8            # interior points of the first look
ITER = 60           # trials per pair and step at most (golden section alone: 1e-12 of the step)
GOLD = 0.5 * (3.0 - 5.0 ** 0.5)
RATE_STEP = 1e-6    # of dt: the forward difference of the clearance rate


def _vertex(a, fa, x, fx, b, fb, tol):
    """The vertex of the parabola through three points ``a < x < b`` and whether it is a minimum
    inside ``(a, b)`` more than ``tol`` from the three points; arrays or floats."""
    r = (x - a) * (fx - fb)
    s = (x - b) * (fx - fa)
    den = 2.0 * (r - s)
    convex = (fb - fx) / (b - x) - (fx - fa) / (x - a) > 0.0
    u = x - ((x - a) * r - (x - b) * s) / np.where(den != 0.0, den, 1.0)
    return u, convex & (den != 0.0) & (u - a > tol) & (b - u > tol) & (np.abs(u - x) > tol)


def between(at: Callable[[np.ndarray, np.ndarray], np.ndarray], cl0: np.ndarray, cl1: np.ndarray,
            theta_end: np.ndarray, search: np.ndarray, tol: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lowest clearance found inside the steps, and where.

    ``at(rows, theta)`` is the clearance ``(len(rows), P)`` of the steps ``rows`` at the fractions
    ``theta (len(rows),)`` of their steps; ``cl0``/``cl1 (R, P)`` are the clearances at the steps'
    ends, ``theta_end (R,)`` the fraction of the step kept (1 unless an event cut it), ``search
    (R, P)`` the pairs to search, ``tol (R,)`` the bracket to reach, in fractions of the step.
    Returns the minima ``(R, P)`` (inf where not searched) and their fractions.
    """
    R, P = cl0.shape
    best, best_at = np.full((R, P), np.inf), np.zeros((R, P))
    for q in range(P):
        rows = np.flatnonzero(search[:, q])
        n = len(rows)
        grid = np.empty((n, GRID + 2))
        grid[:, 0], grid[:, -1] = cl0[rows, q], cl1[rows, q]
        for i in range(1, GRID + 1):
            grid[:, i] = at(rows, theta_end[rows] * (i / (GRID + 1)))[:, q]
        i = np.clip(np.argmin(grid, axis=1), 1, GRID)
        span = theta_end[rows] / (GRID + 1)
        x, fx = i * span, grid[np.arange(n), i]
        a, fa, b, fb = x - span, grid[np.arange(n), i - 1], x + span, grid[np.arange(n), i + 1]
        eps = tol[rows]
        for _ in range(ITER):
            go = b - a > eps
            if not go.any():
                break
            rows, a, fa, b, fb, x, fx, eps = (v[go] for v in (rows, a, fa, b, fb, x, fx, eps))
            u, parabolic = _vertex(a, fa, x, fx, b, fb, 0.5 * eps)
            golden = np.where(x >= 0.5 * (a + b), x + GOLD * (a - x), x + GOLD * (b - x))
            u = np.where(parabolic, u, golden)
            fu = at(rows, u)[:, q]
            down, right = fu <= fx, u >= x
            a, fa = np.where(down & right, x, np.where(~down & ~right, u, a)), \
                np.where(down & right, fx, np.where(~down & ~right, fu, fa))
            b, fb = np.where(down & ~right, x, np.where(~down & right, u, b)), \
                np.where(down & ~right, fx, np.where(~down & right, fu, fb))
            x, fx = np.where(down, u, x), np.where(down, fu, fx)
            best[rows, q], best_at[rows, q] = fx, x
    return best, best_at


@njit(**JIT)
def _fused_vertex(a, fa, x, fx, b, fb, tol):
    r = (x - a) * (fx - fb)
    s = (x - b) * (fx - fa)
    den = 2.0 * (r - s)
    convex = (fb - fx) / (b - x) - (fx - fa) / (x - a) > 0.0
    u = x - ((x - a) * r - (x - b) * s) / (den if den != 0.0 else 1.0)
    return u, convex and den != 0.0 and u - a > tol and b - u > tol and abs(u - x) > tol


@njit(**JIT)
def _fused_at(theta, y0, h, k0, S, k1, p, st, w, yd, cl):
    fused_dense(y0, h, k0, S, k1, theta, yd)
    kin.kinematics(yd, st, w)
    distance.evaluate(yd, p, st, w, cl)


@njit(**JIT)
def fused_between(t0, y0, h, k0, S, k1, theta_end, tol, p, st, w, yd, cl, g, cl0, cl1, rate0, rate1,
                  cl_min, cl_time):
    """``between`` for one sample, folded into its running minima ``cl_min``/``cl_time (P,)``: the
    pairs whose rate goes from ``rate0`` < 0 to ``rate1`` > 0; ``cl (P,)``, ``g (GRID + 2,)`` and ``yd (N, 13)``
    are scratch, ``cl0``/``cl1`` the clearances at the ends."""
    for q in range(st[N_PAIR]):
        if not (rate0[q] < 0.0 < rate1[q]):
            continue
        span = theta_end / (GRID + 1)
        g[0], g[GRID + 1] = cl0[q], cl1[q]
        for i in range(1, GRID + 1):
            _fused_at(theta_end * (i / (GRID + 1)), y0, h, k0, S, k1, p, st, w, yd, cl)
            g[i] = cl[q]
        low = 0
        for i in range(1, GRID + 2):
            if g[i] < g[low]:
                low = i
        low = min(max(low, 1), GRID)
        x, fx = low * span, g[low]
        a, fa, b, fb = x - span, g[low - 1], x + span, g[low + 1]
        for _ in range(ITER):
            if not b - a > tol:
                break
            u, parabolic = _fused_vertex(a, fa, x, fx, b, fb, 0.5 * tol)
            if not parabolic:
                u = x + GOLD * (a - x) if x >= 0.5 * (a + b) else x + GOLD * (b - x)
            _fused_at(u, y0, h, k0, S, k1, p, st, w, yd, cl)
            fu = cl[q]
            if fu <= fx:
                if u >= x:
                    a, fa = x, fx
                else:
                    b, fb = x, fx
                x, fx = u, fu
            elif u < x:
                a, fa = u, fu
            else:
                b, fb = u, fu
        if fx < cl_min[q] - MIN_TIME_TIE:
            cl_time[q] = t0 + x * h
        cl_min[q] = min(cl_min[q], fx)
