"""Batched 3-vector products for the numpy engine.

``np.cross`` normalises its axes and moves them on every call (``moveaxis``, ``normalize_axis_tuple``):
on the numpy engine's small batches that was 40 % of a right-hand side (profile of one
payload_kickoff sample: 28,800 calls, 3.3 s of 7.8 s). This is the same product, component by
component, for arrays whose last axis is 3 (broadcast as numpy broadcasts).
"""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` for ``(..., 3)`` arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), np.result_type(a, b))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out
