"""Gravitational acceleration at the CGs (no gravity-gradient torque)."""

from __future__ import annotations

import numpy as np


def acceleration(model: str, r_W: np.ndarray, params: dict) -> np.ndarray:
    """Acceleration ``(B, N, 3)`` at CG positions ``r_W (B, N, 3)``.

    ``none``: zero. ``uniform``: ``gravity_vector (B, 3)``. ``point_mass``: ``-mu r / |r|^3``
    with ``gravity_mu (B,)``. ``j2``: point mass plus the J2 zonal term about the inertial z
    axis, with ``gravity_j2`` and ``gravity_radius (B,)``.
    """
    if model == "none":
        return np.zeros_like(r_W)
    if model == "uniform":
        return np.broadcast_to(params["gravity_vector"][:, None, :], r_W.shape).copy()
    mu = params["gravity_mu"][:, None]
    r2 = np.einsum("bni,bni->bn", r_W, r_W)
    r = np.sqrt(r2)
    a = -(mu / (r2 * r))[..., None] * r_W
    if model == "point_mass":
        return a
    j2 = params["gravity_j2"][:, None]
    re = params["gravity_radius"][:, None]
    k = 1.5 * j2 * re * re / r2
    zr2 = r_W[..., 2] ** 2 / r2
    factor = np.stack((1.0 - k * (5.0 * zr2 - 1.0),) * 2 + (1.0 - k * (5.0 * zr2 - 3.0),), axis=-1)
    return a * factor
