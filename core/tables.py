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


def pad(xs: list[list[float]], fs: list[list[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Stack ragged tables into ``(E, K)`` arrays, K >= 2, extending each past its end.

    The extension repeats the last value, which the clamped interpolation would return anyway.
    """
    k = max([2] + [len(x) for x in xs])
    X = np.empty((len(xs), k))
    F = np.empty((len(xs), k))
    for e, (x, f) in enumerate(zip(xs, fs)):
        n = len(x)
        X[e, :n], F[e, :n] = x, f
        X[e, n:] = x[-1] + np.arange(1, k - n + 1)
        F[e, n:] = f[-1]
    return X, F
