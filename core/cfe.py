"""Constraint-force solve of the CFE method, by the Schur complement.

With generalised accelerations ``du = M^-1 (Q + J^T lam)`` and the constraint rows
``J du = c`` (``c = -dJ/dt u - 2 eta gdot - eta^2 g``, Baumgarte when eta > 0), the constraint
multipliers solve the small system ``(J M^-1 J^T) lam = c - J M^-1 Q`` of one row per blocked
axis, instead of the full (6N + rows) system. Released joints and free axes keep the static
shape: their rows are zero with a unit diagonal, so their multiplier is exactly zero.

Redundant constraints (a closed loop, two welds in parallel) make the Schur matrix singular.
It is Jacobi-scaled and regularised by ``EPS`` with one refinement step, which never fails; the
samples whose inverse shows a near-null direction are flagged as redundant and re-solved by the
pseudo-inverse, so their motion is exact and their multipliers are the minimum-norm split (in
the Jacobi-scaled rows: identical joints in parallel share equally).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core.vector import cross

EPS = 1e-12
REDUNDANT = 1e8      # a scaled inverse entry this large marks a (near-)null direction


class Solution(NamedTuple):
    lam: np.ndarray          # (B, K) multipliers, K = 6 L
    du: np.ndarray           # (B, N, 6) acceleration correction [a_W, alpha_W]
    redundant: np.ndarray    # (B,) bool


def solve(
    J: np.ndarray, inv_mass: np.ndarray, inv_inertia_W: np.ndarray, du0: np.ndarray,
    c: np.ndarray, mask: np.ndarray, offset: np.ndarray | None = None,
) -> Solution:
    """Solve for the constraint multipliers.

    Parameters
    ----------
    J : (B, K, N, 6) constraint rows over each body's ``[v_W, w_W]``.
    inv_mass : (B, N) 1/m.
    inv_inertia_W : (B, N, 3, 3) inverse inertia tensor about the CG, inertial frame.
    du0 : (B, N, 6) unconstrained accelerations ``M^-1 Q``.
    c : (B, K) right-hand side ``J du = c``.
    mask : (B, K) bool, active rows.
    offset : (B, N, 3) or None, each body's cg from the point whose velocity ``J`` and ``du0``
        use (``core.propellant``): the rows are moved to the cgs, ``J_c = [J_v, J_w + J_v x d]``,
        where the mass matrix is block-diagonal, and the correction is moved back,
        ``da = da_c + d x dalpha``. None: the point is the cg.
    """
    B, K, N, _ = J.shape
    J = J * mask[:, :, None, None]
    rhs = np.where(mask, c - np.einsum("bkj,bj->bk", J.reshape(B, K, 6 * N), du0.reshape(B, 6 * N)), 0.0)
    if offset is not None:
        J = J.copy()
        J[..., 3:] += cross(J[..., :3], offset[:, None])
    JM = np.empty_like(J)
    JM[..., :3] = J[..., :3] * inv_mass[:, None, :, None]
    JM[..., 3:] = np.einsum("bkni,bnij->bknj", J[..., 3:], inv_inertia_W)
    Jf = J.reshape(B, K, 6 * N)
    JMf = JM.reshape(B, K, 6 * N)
    A = JMf @ np.swapaxes(Jf, 1, 2)
    idx = np.arange(K)
    A[:, idx, idx] += ~mask
    s = 1.0 / np.sqrt(A[:, idx, idx])
    As = A * s[:, :, None] * s[:, None, :]
    bs = rhs * s
    Ar = As.copy()
    Ar[:, idx, idx] += EPS
    bad = ~np.isfinite(Ar).all(axis=(1, 2))
    Ar[bad] = np.eye(K)     # a non-finite sample fails on its own, never the whole batch
    inv = np.linalg.inv(Ar)
    x = np.einsum("bkl,bl->bk", inv, bs)
    x += np.einsum("bkl,bl->bk", inv, bs - np.einsum("bkl,bl->bk", As, x))
    redundant = np.max(np.abs(inv[:, idx, idx]), axis=1) > REDUNDANT
    if redundant.any():
        # the minimum-norm split, by the pseudo-inverse, for the (rare) redundant samples only
        r = np.flatnonzero(redundant)
        x[r] = np.einsum("bkl,bl->bk", np.linalg.pinv(As[r], rcond=1e-9, hermitian=True), bs[r])
    lam = x * s
    lam[bad] = np.nan
    du = np.einsum("bknj,bk->bnj", JM, lam)
    if offset is not None:
        du[..., :3] += cross(offset, du[..., 3:])
    return Solution(lam, du, redundant)
