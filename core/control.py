"""Error control of an embedded pair (``core.tableau.DOPRI5``): the local error's norm, the next step
size and the dense output, the numpy form and the kernel's (``fused_*``) side by side.

The norm is the largest ratio over the state's components of the error estimate to
``atol + rtol * max(|y0|, |y1|)`` (SPEC 14: every component within its tolerance; scipy's RK45,
whose controller this is, takes the root mean square instead). A step is accepted when the norm is
below 1; the next step is ``h`` times ``min(MAX_FACTOR, SAFETY * norm^(-1/5))`` (at most 1 after a
rejection of the same step), or ``max(MIN_FACTOR, SAFETY * norm^(-1/5))`` after a rejection.
Landing on a scheduled time shortens a step without the error asking for it; the proposal the
shortened step interrupted is kept when that step's error would let the step grow.
"""

from __future__ import annotations

import math

import numpy as np

from core.fused.cache import njit
from core.fused.vec import JIT
from core.tableau import DOPRI5, MAX_FACTOR, MIN_FACTOR, SAFETY

EXPONENT = -1.0 / (DOPRI5.order)       # the embedded estimate is of order 4: error ~ h^5
# a proposal below this many dt (or 10 ulp of t) fails the sample: no separation is resolved by it
MIN_STEP = 1e-12
ULPS = 10.0 * np.finfo(float).eps
_E, _P = DOPRI5.e, DOPRI5.dense


def error_norm(h: np.ndarray, y0: np.ndarray, y1: np.ndarray, ks: list[np.ndarray], k1: np.ndarray,
               rtol: float, atol: float) -> np.ndarray:
    """``(B,)`` norm of the local error of steps ``h (B,)`` from ``y0`` to ``y1 (B, N, 13)``, with stage
    derivatives ``ks`` (s of ``(B, N, 13)``) and the end derivative ``k1``; inf when non-finite."""
    err = _E[0] * ks[0]
    for e, k in zip(_E[1:], ks[1:] + [k1], strict=True):
        if e != 0.0:
            err = err + e * k
    err = h[:, None, None] * err
    scale = atol + rtol * np.maximum(np.abs(y0), np.abs(y1))
    n = np.abs(err / scale).max(axis=(1, 2))
    return np.where(np.isfinite(n), n, np.inf)


def next_step(h: np.ndarray, proposed: np.ndarray, norm: np.ndarray, rejected: np.ndarray) -> np.ndarray:
    """``(B,)`` next proposal after a step of ``h`` (shortened from ``proposed`` or not) whose error is
    ``norm``; ``rejected`` says whether this step was rejected before (then it may not grow)."""
    with np.errstate(divide="ignore"):
        grow = np.where(norm == 0.0, MAX_FACTOR, np.minimum(MAX_FACTOR, SAFETY * norm ** EXPONENT))
        shrink = np.maximum(MIN_FACTOR, SAFETY * np.where(np.isfinite(norm), norm, 1e300) ** EXPONENT)
    grow = np.where(rejected, np.minimum(1.0, grow), grow)
    accepted = np.where(grow >= 1.0, np.maximum(h * grow, proposed), h * grow)
    return np.where(norm < 1.0, accepted, h * shrink)


def past_root(hi: np.ndarray, lo: np.ndarray, ev0: np.ndarray, ev_cut: np.ndarray, ev_end: np.ndarray,
              sign0: np.ndarray, live: np.ndarray) -> np.ndarray:
    """``(B,)`` fractions of the step to retake a cut step to once more, 0 where it need not be.

    A step cut at an event is retaken from its start to the end ``hi (B,)`` of the bracket
    ``[lo, hi]`` that the dense output found (``core.simulate._locate``). The retaken end differs
    from the dense output by the step's error, so where no live column has crossed at it
    (``ev_end (B, E)``, ``sign0`` and ``live`` as ``core.events.live`` gives them), the columns
    that had crossed on the dense output (``ev_cut``) stop short of their roots. They would fire at
    the start of the next step, after a full step, a bracket and a retaken step a few ulps long: 19
    evaluations, four times in a kick-off at rtol 1e-8. So the step is retaken once more, past
    each of those roots by twice the distance that the column's secant through the step's start
    (``ev0``) and the dense output at ``hi`` puts it at, plus the bracket's width; at most to the
    whole step, whose end had crossed.
    """
    g0, g_cut, g_end = sign0 * ev0, sign0 * ev_cut, sign0 * ev_end
    short = live & (g_cut < 0.0) & (g_end >= 0.0)
    dist = np.where(short, g_end / (np.where(short, g0, 1.0) - np.where(short, g_cut, 0.0)), 0.0).max(axis=1, initial=0.0)
    ahead = np.minimum(hi + 2.0 * dist * hi + (hi - lo), 1.0)
    return np.where((live & (g_end < 0.0)).any(axis=1), 0.0, ahead)


def weights(theta: np.ndarray) -> list[np.ndarray]:
    """The dense output's weights of the 7 derivatives, each ``(B,)``, at fractions ``theta (B,)``."""
    return [(((row[3] * theta + row[2]) * theta + row[1]) * theta + row[0]) * theta for row in _P]


def dense(y0: np.ndarray, h: np.ndarray, ks: list[np.ndarray], k1: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``(B, N, 13)`` state at ``t0 + theta h`` (``theta (B,)`` in [0, 1]) on the continuous extension of
    the steps; quaternions normalised."""
    y = y0 + h[:, None, None] * _combine(weights(theta), ks + [k1])
    q = y[..., 6:10]
    y[..., 6:10] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return y


def dense_increment(h: np.ndarray, qs: list[np.ndarray], q1: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``(B, Q)`` increments of the quadratures over ``[t0, t0 + theta h]`` on the same extension, from
    their stage rates ``qs`` (s of ``(B, Q)``) and the end rate ``q1``."""
    return h[:, None] * _combine(weights(theta), qs + [q1])


def _combine(w: list[np.ndarray], ks: list[np.ndarray]) -> np.ndarray:
    acc = np.zeros_like(ks[0])
    shape = (-1,) + (1,) * (ks[0].ndim - 1)
    for row, wj, k in zip(_P, w, ks, strict=True):
        if any(row):
            acc = acc + wj.reshape(shape) * k
    return acc


@njit(**JIT)
def fused_weight(j, theta):
    """``weights``' entry j at ``theta``."""
    r = _P[j]
    return (((r[3] * theta + r[2]) * theta + r[1]) * theta + r[0]) * theta


@njit(**JIT)
def fused_error_norm(h, y0, y1, k0, S, k1, rtol, atol):
    """``error_norm`` of one sample: ``S[i]`` holds the stage derivatives after ``k0``."""
    n = 0.0
    for b in range(y0.shape[0]):
        for c in range(13):
            err = _E[0] * k0[b, c]
            for i in range(1, 6):
                if _E[i] != 0.0:
                    err += _E[i] * S[i][b, c]
            err += _E[6] * k1[b, c]
            r = abs(h * err) / (atol + rtol * max(abs(y0[b, c]), abs(y1[b, c])))
            if not r <= n:        # a nan counts as the largest
                n = r
    return n if math.isfinite(n) else math.inf


@njit(**JIT)
def fused_next_step(h, proposed, norm, rejected):
    """``next_step`` of one sample."""
    if norm < 1.0:
        grow = MAX_FACTOR if norm == 0.0 else min(MAX_FACTOR, SAFETY * norm ** EXPONENT)
        if rejected:
            grow = min(1.0, grow)
        return max(h * grow, proposed) if grow >= 1.0 else h * grow
    return h * max(MIN_FACTOR, SAFETY * (norm if math.isfinite(norm) else 1e300) ** EXPONENT)


@njit(**JIT)
def fused_dense(y0, h, k0, S, k1, theta, out):
    """``dense`` of one sample into ``out (N, 13)``."""
    for b in range(y0.shape[0]):
        for c in range(13):
            acc = 0.0
            for j in range(7):
                r = _P[j]
                if r[0] != 0.0 or r[1] != 0.0 or r[2] != 0.0 or r[3] != 0.0:
                    k = k0[b, c] if j == 0 else (k1[b, c] if j == 6 else S[j][b, c])
                    acc += fused_weight(j, theta) * k
            out[b, c] = y0[b, c] + h * acc
        q = math.sqrt(out[b, 6] ** 2 + out[b, 7] ** 2 + out[b, 8] ** 2 + out[b, 9] ** 2)
        for c in range(6, 10):
            out[b, c] /= q


@njit(**JIT)
def fused_dense_increment(h, qs, theta, i):
    """``dense_increment`` of quadrature i of one sample; ``qs (7, Q)`` holds its stage rates, the end's
    last."""
    acc = 0.0
    for j in range(7):
        r = _P[j]
        if r[0] != 0.0 or r[1] != 0.0 or r[2] != 0.0 or r[3] != 0.0:
            acc += fused_weight(j, theta) * qs[j, i]
    return h * acc


@njit(**JIT)
def fused_past_root(hi, lo, ev0, ev_cut, ev_end, sign0, live):
    """``past_root`` of one sample: ``ev0``, ``ev_cut``, ``ev_end``, ``sign0``, ``live`` are ``(E,)``."""
    dist = 0.0
    for e in range(ev0.shape[0]):
        if not live[e]:
            continue
        g_end = sign0[e] * ev_end[e]
        if g_end < 0.0:
            return 0.0
        g_cut = sign0[e] * ev_cut[e]
        if g_cut < 0.0:
            dist = max(dist, g_end / (sign0[e] * ev0[e] - g_cut))
    return min(hi + 2.0 * dist * hi + (hi - lo), 1.0)
