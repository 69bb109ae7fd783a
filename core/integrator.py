"""One explicit Runge-Kutta step per sample, with a step size per sample (``core.tableau``).

The stepping contract: ``step(f, t, y, h, k1, q1) -> (y1, dq)`` for times ``t (B,)``, states
``y (B, N, 13)``, step sizes ``h (B,)`` and the derivative ``k1`` and quadrature rates ``q1 (B, Q)``
already known at ``(t, y)`` (the end-of-step evaluation of the previous step). ``f(t, y)`` returns
the derivative and the rates ``(B, Q)``; the rates (the loads' power, for the work balance) are
integrated with the state's own weights, as extra state components would be, and ``dq (B, Q)``
is their increment over the step. Quaternions are projected back onto the unit sphere after the
step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from core.bodies import QUAT
from core.tableau import RK4, Tableau

Rhs = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def step(f: Rhs, t: np.ndarray, y: np.ndarray, h: np.ndarray, k1: np.ndarray, q1: np.ndarray,
         tableau: Tableau = RK4) -> tuple[np.ndarray, np.ndarray]:
    """One step of sizes ``h (B,)`` from ``(t, y)``: the new states and the quadratures' increments."""
    y1, dq, _, _ = stages(f, t, y, h, k1, q1, tableau)
    return y1, dq


def stages(f: Rhs, t: np.ndarray, y: np.ndarray, h: np.ndarray, k1: np.ndarray, q1: np.ndarray,
           tableau: Tableau = RK4) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """``step``, and the stage derivatives (s of ``(B, N, 13)``, ``k1`` first) and quadrature rates
    (s of ``(B, Q)``, ``q1`` first) that an embedded pair's error estimate and dense output read
    (``core.control``)."""
    hb = h[:, None, None]
    ks, qs = [k1], [q1]
    for i in range(1, len(tableau.c)):
        yi = y
        for j in range(i):
            if tableau.a[i][j] != 0.0:
                yi = yi + (tableau.a[i][j] * hb) * ks[j]
        k, q = f(t + tableau.c[i] * h, yi)
        ks.append(k)
        qs.append(q)
    acc, qacc = tableau.b[0] * k1, tableau.b[0] * q1
    for b, k, q in zip(tableau.b[1:], ks[1:], qs[1:], strict=True):
        acc = acc + b * k
        qacc = qacc + b * q
    y1 = y + hb * acc
    q = y1[..., QUAT]
    y1[..., QUAT] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return y1, h[:, None] * qacc, ks, qs
