"""Classic fourth-order Runge-Kutta with a step size per sample.

The stepping contract: ``step(f, t, y, h, k1) -> y1`` for times ``t (B,)``, states
``y (B, N, 13)``, step sizes ``h (B,)`` and the derivative ``k1`` already known at ``(t, y)``
(the end-of-step derivative of the previous step). Quaternions are projected back onto the
unit sphere after the step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from core.bodies import QUAT

Rhs = Callable[[np.ndarray, np.ndarray], np.ndarray]

# Butcher tableau of RK4
C = (0.0, 0.5, 0.5, 1.0)
WEIGHTS = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)


def step(f: Rhs, t: np.ndarray, y: np.ndarray, h: np.ndarray, k1: np.ndarray) -> np.ndarray:
    """One RK4 step of sizes ``h (B,)`` from ``(t, y)``."""
    hb = h[:, None, None]
    k2 = f(t + 0.5 * h, y + (0.5 * hb) * k1)
    k3 = f(t + 0.5 * h, y + (0.5 * hb) * k2)
    k4 = f(t + h, y + hb * k3)
    y1 = y + (hb / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    q = y1[..., QUAT]
    y1[..., QUAT] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return y1
