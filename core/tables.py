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


def grid_interp(grids: tuple[np.ndarray, ...], values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Multilinear interpolation on a rectilinear grid, clamped at its edges.

    Parameters
    ----------
    grids : k strictly increasing breakpoint vectors, ``(n_1,), ..., (n_k,)``; a single-point
        axis is constant along it.
    values : ``(n_1, ..., n_k, C)`` table of C quantities.
    x : ``(B, k)`` query points.

    Returns ``(B, C)``. Exact for fields that are multilinear in the axes.
    """
    B = x.shape[0]
    lo, w = [], []
    for d, g in enumerate(grids):
        if len(g) == 1:
            lo.append(np.zeros(B, int))
            w.append(np.zeros(B))
            continue
        xd = np.clip(x[:, d], g[0], g[-1])
        i = np.clip(np.searchsorted(g, xd, side="right") - 1, 0, len(g) - 2)
        lo.append(i)
        w.append((xd - g[i]) / (g[i + 1] - g[i]))
    out = np.zeros((B, values.shape[-1]))
    for corner in np.ndindex(*(2 if len(g) > 1 else 1 for g in grids)):
        idx = tuple(lo[d] + c for d, c in enumerate(corner))
        weight = np.ones(B)
        for d, c in enumerate(corner):
            weight = weight * (w[d] if c else 1.0 - w[d])
        out += weight[:, None] * values[idx]
    return out
