"""The clearance minimum between step ends (SPEC 14), on an error-controlled step's dense output.

A dopri5 step may be long (a free flight of tenths of a second), and two bodies can pass closest
inside it. After every accepted step each pair's clearance rate, and each of its rows' rates, are
taken at the new state (a forward difference along the state's derivative). A pair whose
clearance fell at the step's start and rises at its end has a minimum inside. So may a pair
rising at the start whose next row falls (a ring rolling in a tube, the next point taking over):
a pair with a row falling at the start and rising at the end, whose distance carried on at its
start rate over the step would pass below both of the pair's ends (``reaching``), is searched
too, when a point of the grid below is lower than both ends. The minimum is searched for on the
step's dense output (``core.control.dense``): first on a grid of ``GRID`` points (a pair's clearance is the
least over its rows, so it has kinks and can have several local minima where the nearest point
changes), then by Brent's method (Brent 1973, as in Numerical Recipes' ``brent``) in the
bracket of the grid points either side of the lowest: a parabolic step through the best three
points when it falls inside the bracket and is less than half the step before last, a
golden-section step otherwise, until the best point is within ``FLAT`` of the step (plus the
events' time tolerance) of both ends of the bracket. A minimum is flat: within sqrt(machine
epsilon) of the step of its place the clearance changes by less than its rounding, so no trial
tells those places apart.

Brent's method finds a local minimum, and the pair's least can dip twice in one bracket: on a
dispersed stage_skirt, one ring point's smooth dip to 0.13381 m, then another point's fall to
0.13355 m where it passes the skirt's end, 0.085 s apart in a 1 s step; the search on the least
stopped in the first. So after the search on the least, the rows nearest at the bracket's
middle, left and right points (usually one row, two where the nearest changes) are each searched
on their own from the same bracket, and the lowest of all the minima is kept. The rows alone are
not enough: a ring rolling along a tube changes its nearest point again and again inside one
bracket, and the least follows those points where no one row's search does (on 2,000 dispersed
stage_skirt samples the rows alone left 7 minima 8e-6 to 4e-4 m above rk4's at dt 1e-5). A
search whose neighbours are within 16 ulps of its middle value is on a plateau (a ring coaxial in
a tube, whose rates at the ends differ in sign by rounding): that value is its minimum, unsearched.

An earlier search took every parabolic step it could and went on to the events' 1e-12 s
bracket: about 50 trials a search (a kinked clearance had the parabola's vertex creep a
thousandth of the bracket a trial, a flat one never ended), 0.08 of the dopri5 kick-off's
kernel time. The half-the-step-before-last rule is Brent's guard against that creep.

Every value taken is the distance of a row at a state of the interpolated trajectory, so the
search lowers a minimum only to a value the trajectory reaches (within the dense output's
tolerance). What it can miss: a dip of a row whose own rates do not change sign at the step's
ends (falling, rising, falling again), or that falls too slowly at the start to be flagged and
faster later, or that the grid steps over; a deeper dip outside the bracket, between grid points
both higher than the lowest; and a second dip in the bracket of a row nearest at none of its
three points. The row rule caught the one sample of the 2,000 above left over by the rest (its
1 s step began rising and dipped 1.4e-4 m below its ends), at 4-5 % of the dopri5 kernel's
time. The numpy form (``between``) and the kernel's (``fused_between``) take the same trials.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from core.clearance import MIN_TIME_TIE, least
from core.control import fused_dense
from core.fused import distance, kin
from core.fused.cache import njit
from core.fused.distance import N_CL_ROW, N_PAIR, S_CL_PAIR
from core.fused.vec import JIT

GRID = 8            # interior points of the first look
ITER = 60           # trials per pair and step at most (golden section alone would reach 1e-12 of the step)
GOLD = 0.5 * (3.0 - 5.0 ** 0.5)
RATE_STEP = 1e-6    # of dt: the forward difference of the clearance rate
FLAT = float(np.sqrt(np.finfo(float).eps))   # of the step: the place of a minimum to this, no closer
ULPS = 16.0 * float(np.finfo(float).eps)      # neighbours this close (relative) to the lowest: a plateau


def _step(a, b, x, w, v, fx, fw, fv, d, e, tol1):
    """Brent's next trial ``u`` and his ``d``, ``e`` (the last step and the one before it) for the
    bracket ``(a, b)`` with the best point ``x``, the second best ``w`` and the one before ``v``;
    arrays (``brent``'s rows)."""
    xm = 0.5 * (a + b)
    r = (x - w) * (fx - fv)
    q = (x - v) * (fx - fw)
    p = (x - v) * q - (x - w) * r
    q = 2.0 * (q - r)
    p = np.where(q > 0.0, -p, p)
    q = np.abs(q)
    golden = np.where(x >= xm, a - x, b - x)
    parabolic = (np.abs(e) > tol1) & (np.abs(p) < np.abs(0.5 * q * e)) & (p > q * (a - x)) & (p < q * (b - x))
    dp = p / np.where(parabolic, q, 1.0)
    dp = np.where((x + dp - a < 2.0 * tol1) | (b - x - dp < 2.0 * tol1), np.copysign(tol1, xm - x), dp)
    e = np.where(parabolic, d, golden)
    d = np.where(parabolic, dp, GOLD * golden)
    return np.where(np.abs(d) >= tol1, x + d, x + np.copysign(tol1, d)), d, e


def _search(f: Callable[[np.ndarray, np.ndarray], np.ndarray], rows: np.ndarray, x: np.ndarray,
            span: np.ndarray, fa: np.ndarray, fx: np.ndarray, fb: np.ndarray,
            tol1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Brent's minima of ``f(rows, theta) (len(rows),)`` in the brackets ``x -/+ span (n,)`` whose
    values at ``x - span, x, x + span`` are ``fa, fx, fb``: ``(x, f(x))``, both ``(n,)``."""
    a, b = x - span, x + span
    left = fa <= fb         # the better neighbour is w, the other v: the first step may be parabolic
    w, fw, v, fv = np.where(left, a, b), np.where(left, fa, fb), np.where(left, b, a), np.where(left, fb, fa)
    d, e = span.copy(), span.copy()
    plateau = (np.abs(fa - fx) <= ULPS * np.abs(fx)) & (np.abs(fb - fx) <= ULPS * np.abs(fx))
    out_x, out_f, live = x.copy(), fx.copy(), np.arange(len(rows))
    for _ in range(ITER):
        go = (np.abs(x - 0.5 * (a + b)) > 2.0 * tol1 - 0.5 * (b - a)) & ~plateau
        if not go.any():
            break
        rows, live, a, b, x, w, v, fx, fw, fv, d, e, tol1, plateau = (
            z[go] for z in (rows, live, a, b, x, w, v, fx, fw, fv, d, e, tol1, plateau))
        u, d, e = _step(a, b, x, w, v, fx, fw, fv, d, e, tol1)
        fu = f(rows, u)
        down, right = fu <= fx, u >= x
        a = np.where(down, np.where(right, x, a), np.where(right, a, u))
        b = np.where(down, np.where(right, b, x), np.where(right, u, b))
        second = ~down & ((fu <= fw) | (w == x))
        third = ~down & ~second & ((fu <= fv) | (v == x) | (v == w))
        v, fv = np.where(down | second, w, np.where(third, u, v)), np.where(down | second, fw, np.where(third, fu, fv))
        w, fw = np.where(down, x, np.where(second, u, w)), np.where(down, fx, np.where(second, fu, fw))
        x, fx = np.where(down, u, x), np.where(down, fu, fx)
        out_x[live], out_f[live] = x, fx
    return out_x, out_f


def _column(at: Callable[[np.ndarray, np.ndarray], np.ndarray], rows: np.ndarray,
            cols: np.ndarray) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``f(idx, theta)``: the distance of row ``cols[idx]`` of the steps ``rows[idx]``."""
    return lambda idx, theta: at(rows[idx], theta)[np.arange(len(idx)), cols[idx]]


def reaching(d0: np.ndarray, r0: np.ndarray, r1: np.ndarray, length: np.ndarray, low: np.ndarray,
             starts: np.ndarray) -> np.ndarray:
    """``(R, P)``: the pairs with a row falling at the step's start and rising at its end whose
    distance, carried on at its start rate over the step's ``length (R,)``, would pass below
    ``low (R, P)`` (the lower of the pair's clearances at the ends). ``d0``/``r0``/``r1 (R, C)``
    are the rows' distances and rates at the start and their rates at the end (``between``'s
    columns); the pair's own rates need not change sign for such a row to dip below both ends."""
    pair = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, d0.shape[1])))
    row = (r0 < 0.0) & (r1 > 0.0) & (d0 + r0 * length[:, None] < low[:, pair])
    return np.logical_or.reduceat(row, starts, axis=1)


def _least(at: Callable[[np.ndarray, np.ndarray], np.ndarray], rows: np.ndarray,
           cols: slice) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``f(idx, theta)``: the least of the columns ``cols`` (a pair's clearance) of the steps ``rows[idx]``."""
    return lambda idx, theta: at(rows[idx], theta)[:, cols].min(axis=1)


def _rows_at(rows: np.ndarray, cols: slice, inner: np.ndarray, rows0: np.ndarray, rows1: np.ndarray,
             point: np.ndarray) -> np.ndarray:
    """``(n, width)`` the pair's rows at the grid points ``point (n,)`` of the steps ``rows``: those of
    the interior points from ``inner (n, GRID, width)``, of the steps' ends from ``rows0``/``rows1``."""
    out = inner[np.arange(len(rows)), np.clip(point - 1, 0, GRID - 1)]
    for end, known in ((0, rows0), (GRID + 1, rows1)):
        at_end = point == end
        out[at_end] = known[rows[at_end], cols]
    return out


def between(at: Callable[[np.ndarray, np.ndarray], np.ndarray], rows0: np.ndarray, rows1: np.ndarray,
            theta_end: np.ndarray, search: np.ndarray, tol: np.ndarray,
            starts: np.ndarray | None = None, grid_only: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The lowest clearance found inside the steps, and where.

    ``at(rows, theta)`` is the distance ``(len(rows), C)`` of every row (column) of the steps
    ``rows`` at the fractions ``theta (len(rows),)`` of their steps, pair ``q``'s rows being the
    columns ``starts[q]`` up to the next start (``starts (P,)``, default one column per pair);
    ``rows0``/``rows1 (R, C)`` are the rows' distances at the steps' ends (the states there, which
    the caller has), ``theta_end (R,)`` the fraction of
    the step kept (1 unless an event cut it), ``search (R, P)`` the pairs to search, ``tol (R,)``
    the events' time tolerance in fractions of the step (the bracket to reach is that plus
    ``FLAT`` of the step kept). The pairs of ``grid_only (R, P)`` (flagged by ``reaching``, not by
    their own rates) are searched only when a grid point is below both ends.
    Returns the minima ``(R, P)`` (inf where not searched) and their fractions.
    """
    starts = np.arange(rows0.shape[1]) if starts is None else np.asarray(starts)
    cl0, cl1 = least(rows0, starts), least(rows1, starts)
    R, P = cl0.shape
    best, best_at = np.full((R, P), np.inf), np.zeros((R, P))
    for q in range(P):
        rows = np.flatnonzero(search[:, q])
        n, cols = len(rows), slice(starts[q], starts[q + 1] if q + 1 < P else None)
        grid = np.empty((n, GRID + 2))
        grid[:, 0], grid[:, -1] = cl0[rows, q], cl1[rows, q]
        # the pair's rows at the interior points, for the rows' own searches below
        inner = np.stack([at(rows, theta_end[rows] * (i / (GRID + 1)))[:, cols] for i in range(1, GRID + 1)], axis=1)
        grid[:, 1:-1], width = inner.min(axis=2), inner.shape[2]
        if grid_only is not None:
            keep = ~grid_only[rows, q] | (grid[:, 1:-1].min(axis=1) < np.minimum(grid[:, 0], grid[:, -1]))
            rows, grid, inner = rows[keep], grid[keep], inner[keep]
            n = len(rows)
        i = np.clip(np.argmin(grid, axis=1), 1, GRID)
        span = theta_end[rows] / (GRID + 1)
        tol1 = 0.5 * (tol[rows] + FLAT * theta_end[rows])
        here = np.arange(n)
        best_at[rows, q], best[rows, q] = _search(_least(at, rows, cols), here, i * span, span, grid[here, i - 1],
                                                  grid[here, i], grid[here, i + 1], tol1)
        if width == 1:          # the pair's one row: searched already
            continue
        # then each row nearest at the bracket's middle, left or right point on its own
        at3 = [_rows_at(rows, cols, inner, rows0, rows1, i + j) for j in (0, -1, 1)]
        near = np.stack([np.argmin(v, axis=1) for v in at3], axis=1)      # (n, 3) column in the pair
        for k in range(3):      # the middle point's nearest row first, then the left's, the right's
            sel = np.flatnonzero(np.all(near[:, :k] != near[:, k:k + 1], axis=1))
            c, r = near[sel, k], rows[sel]
            x, fx = _search(_column(at, r, starts[q] + c), np.arange(len(sel)), (i * span)[sel], span[sel],
                            at3[1][sel, c], at3[0][sel, c], at3[2][sel, c], tol1[sel])
            lower = fx < best[r, q]
            best[r[lower], q], best_at[r[lower], q] = fx[lower], x[lower]
    return best, best_at


@njit(**JIT)
def _fused_step(a, b, x, w, v, fx, fw, fv, d, e, tol1):
    """``_step`` of one sample."""
    xm = 0.5 * (a + b)
    r = (x - w) * (fx - fv)
    q = (x - v) * (fx - fw)
    p = (x - v) * q - (x - w) * r
    q = 2.0 * (q - r)
    if q > 0.0:
        p = -p
    q = abs(q)
    golden = a - x if x >= xm else b - x
    if abs(e) > tol1 and abs(p) < abs(0.5 * q * e) and p > q * (a - x) and p < q * (b - x):
        e, d = d, p / q
        if x + d - a < 2.0 * tol1 or b - x - d < 2.0 * tol1:
            d = math.copysign(tol1, xm - x)
    else:
        e, d = golden, GOLD * golden
    return (x + d if abs(d) >= tol1 else x + math.copysign(tol1, d)), d, e


@njit(**JIT)
def _fused_at(theta, y0, h, k0, S, k1, p, st, w, yd, cl, rows):
    """The pairs' clearances at theta into ``cl (P,)``, the rows' distances into ``rows`` unless empty."""
    fused_dense(y0, h, k0, S, k1, theta, yd)
    kin.kinematics(yd, st, w)
    distance.evaluate(yd, p, st, w, cl, rows)


@njit(**JIT)
def _fused_row(theta, y0, h, k0, S, k1, p, st, w, yd, r):
    fused_dense(y0, h, k0, S, k1, theta, yd)
    kin.kinematics(yd, st, w)
    return distance.row(yd, p, st, w, r)


@njit(**JIT)
def _fused_value(theta, y0, h, k0, S, k1, p, st, w, yd, cl, q, r):
    """Row r's distance at theta, or for r < 0 pair q's clearance (the least of its rows)."""
    if r < 0:
        _fused_at(theta, y0, h, k0, S, k1, p, st, w, yd, cl, cl[:0])
        return cl[q]
    return _fused_row(theta, y0, h, k0, S, k1, p, st, w, yd, r)


@njit(**JIT)
def _fused_search(x, span, fa, fx, fb, tol1, q, r, y0, h, k0, S, k1, p, st, work, yd, cl):
    """``_search`` of one sample, on row r (r < 0: on pair q's clearance)."""
    a, b = x - span, x + span
    w, fw, v, fv = (a, fa, b, fb) if fa <= fb else (b, fb, a, fa)
    d = e = span
    plateau = abs(fa - fx) <= ULPS * abs(fx) and abs(fb - fx) <= ULPS * abs(fx)
    for _ in range(0 if plateau else ITER):
        if not abs(x - 0.5 * (a + b)) > 2.0 * tol1 - 0.5 * (b - a):
            break
        u, d, e = _fused_step(a, b, x, w, v, fx, fw, fv, d, e, tol1)
        fu = _fused_value(u, y0, h, k0, S, k1, p, st, work, yd, cl, q, r)
        if fu <= fx:
            if u >= x:
                a = x
            else:
                b = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu
    return x, fx


@njit(**JIT)
def _fused_reaching(st, q, d0, r0, r1, length, low):
    """``reaching`` for pair q of one sample."""
    for i in range(st[N_CL_ROW]):
        if st[st[S_CL_PAIR] + i] == q and r0[i] < 0.0 and r1[i] > 0.0 and d0[i] + r0[i] * length < low:
            return True
    return False


@njit(**JIT)
def fused_between(t0, y0, h, k0, S, k1, theta_end, tol, p, st, work, yd, cl, g, cl0, cl1, rate0, rate1,
                  row0, row1, row_rate0, row_rate1, cl_min, cl_time):
    """``between`` for one sample, folded into its running minima ``cl_min``/``cl_time (P,)``: the
    pairs whose rate goes from ``rate0`` < 0 to ``rate1`` > 0, and those ``reaching`` flags (from
    the rows' distances ``row0`` and rates ``row_rate0`` at the start, ``row_rate1`` at the end, all
    ``(R,)``) when a grid point is below both ends; ``cl (P,)``, ``g ((GRID + 2) (1 + R),)`` and
    ``yd (N, 13)`` are scratch, ``cl0``/``cl1`` the clearances at the ends and ``row0``/``row1`` the
    rows' distances there, ``work`` the work buffer."""
    tol1 = 0.5 * (tol + FLAT * theta_end)
    R = st[N_CL_ROW]
    vals = g[GRID + 2:]         # (GRID + 2, R): the rows at the grid's points, for their own searches
    for i in range(R):
        vals[i], vals[(GRID + 1) * R + i] = row0[i], row1[i]
    for q in range(st[N_PAIR]):
        own = rate0[q] < 0.0 < rate1[q]
        ends = min(cl0[q], cl1[q])
        if not (own or _fused_reaching(st, q, row0, row_rate0, row_rate1, theta_end * h, ends)):
            continue
        span = theta_end / (GRID + 1)
        g[0], g[GRID + 1] = cl0[q], cl1[q]
        inside = math.inf
        for i in range(1, GRID + 1):
            _fused_at(theta_end * (i / (GRID + 1)), y0, h, k0, S, k1, p, st, work, yd, cl, vals[i * R:(i + 1) * R])
            g[i] = cl[q]
            inside = min(inside, g[i])
        if not (own or inside < ends):
            continue
        low = 0
        for i in range(1, GRID + 2):
            if g[i] < g[low]:
                low = i
        low = min(max(low, 1), GRID)
        best_x, best = _fused_search(low * span, span, g[low - 1], g[low], g[low + 1], tol1, q, -1, y0, h, k0, S,
                                     k1, p, st, work, yd, cl)
        width = 0
        for i in range(R):
            width += st[st[S_CL_PAIR] + i] == q
        c0, c1 = -1, -1
        for j in range(3 if width > 1 else 0):
            at_j = (low + (0 if j == 0 else (-1 if j == 1 else 1))) * R       # the middle, left, right point
            r = -1
            for i in range(R):
                if st[st[S_CL_PAIR] + i] == q and (r < 0 or vals[at_j + i] < vals[at_j + r]):
                    r = i
            if r == c0 or r == c1:
                continue
            if j == 0:
                c0 = r
            else:
                c1 = r
            x, fx = _fused_search(low * span, span, vals[(low - 1) * R + r], vals[low * R + r], vals[(low + 1) * R + r],
                                  tol1, q, r, y0, h, k0, S, k1, p, st, work, yd, cl)
            if fx < best:
                best, best_x = fx, x
        if best < cl_min[q] - MIN_TIME_TIE:
            cl_time[q] = t0 + best_x * h
        cl_min[q] = min(cl_min[q], best)
