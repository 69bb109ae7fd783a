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
    x0, x1, f0, f1, _ = _segment(x, xp, fp)
    w = np.clip((x - x0) / (x1 - x0), 0.0, 1.0)
    return f0 + w * (f1 - f0)


def _segment(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> tuple[np.ndarray, ...]:
    """``interp``'s segment of each query: ``x0, x1, f0, f1`` and its index ``(B, E, 1)``."""
    i = np.sum(xp[..., 1:-1] <= x[..., None], axis=-1)[..., None]
    pick = lambda a, k: np.take_along_axis(a, k, axis=-1)[..., 0]  # noqa: E731
    return pick(xp, i), pick(xp, i + 1), pick(fp, i), pick(fp, i + 1), i


def cumulative(xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """``(B, E, K)`` integral of the table from x = 0 to each breakpoint (``profile``'s ``cum``;
    held values beyond either end, so the first entry is ``-fp[0] xp[0]``)."""
    seg = 0.5 * (fp[..., 1:] + fp[..., :-1]) * np.diff(xp, axis=-1)
    return np.concatenate((-(fp[..., :1] * xp[..., :1]), -(fp[..., :1] * xp[..., :1]) + np.cumsum(seg, axis=-1)), axis=-1)


def profile(x: np.ndarray, xp: np.ndarray, fp: np.ndarray, cum: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``interp`` at ``x (B, E)``, its rate ``d/dx`` (the slope of its segment, the one to the
    right at a breakpoint, zero where the table is held) and its integral from 0 to x, with
    ``cum = cumulative(xp, fp)``: one segment search for the three."""
    x0, x1, f0, f1, i = _segment(x, xp, fp)
    k = (f1 - f0) / (x1 - x0)
    s = np.clip(x, x0, x1) - x0
    c = np.take_along_axis(cum, i, axis=-1)[..., 0]
    integral = c + s * (f0 + 0.5 * k * s) + f1 * np.maximum(x - x1, 0.0) + f0 * np.minimum(x - x0, 0.0)
    return f0 + k * s, np.where((x >= x0) & (x < x1), k, 0.0), integral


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
