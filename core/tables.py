"""Batched piecewise-linear tables, held constant outside their range."""

from __future__ import annotations

import numpy as np


def interp(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Interpolate ``fp(xp)`` at ``x``.

    Parameters
    ----------
    x : (B, E) query per sample and element.
    xp : (B, E, K) strictly increasing breakpoints, K >= 2.
    fp : (B, E, K) values.
    """
    i = np.sum(xp[..., 1:-1] <= x[..., None], axis=-1)[..., None]
    x0 = np.take_along_axis(xp, i, axis=-1)[..., 0]
    x1 = np.take_along_axis(xp, i + 1, axis=-1)[..., 0]
    f0 = np.take_along_axis(fp, i, axis=-1)[..., 0]
    f1 = np.take_along_axis(fp, i + 1, axis=-1)[..., 0]
    w = np.clip((x - x0) / (x1 - x0), 0.0, 1.0)
    return f0 + w * (f1 - f0)
