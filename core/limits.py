"""Load-limit event columns, shared by joints and bushings (both engines)."""

from __future__ import annotations

import math

import numpy as np

from core.fused.cache import njit
from core.fused.vec import SMALL


def limit(value: np.ndarray, limit: np.ndarray, engaged: np.ndarray) -> np.ndarray:
    """A load-limit column: ``(limit - |value|) / limit`` while engaged with a finite limit, else
    inf."""
    finite = np.isfinite(limit)
    return np.where(engaged & finite, (limit - np.abs(value)) / np.where(finite, limit, 1.0), math.inf)


@njit(**SMALL)
def fused_limit(value, limit, engaged):
    if engaged and math.isfinite(limit):
        return (limit - abs(value)) / limit
    return math.inf
