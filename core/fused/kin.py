"""Body-fixed points of one sample in the inertial frame (``core.bodies.points``)."""

from __future__ import annotations

from numba import njit

from core.fused.layout import P_CG, W_R, W_WW
from core.fused.vec import SMALL, add, at, cross, mul, sub


@njit(**SMALL)
def position(y, p, st, w, n, p_stack):
    """Position of the point ``p_stack`` (stack axes at t = 0) fixed in body n, and its arm
    from n's CG; needs the rotation matrices of ``w`` (``forces.kinematics``)."""
    arm = mul(w, st[W_R] + 9 * n, sub(p_stack, at(p, st[P_CG] + 3 * n)))
    return (y[n, 0] + arm[0], y[n, 1] + arm[1], y[n, 2] + arm[2]), arm


@njit(**SMALL)
def point(y, p, st, w, n, p_stack):
    """Position, velocity and arm of a point fixed in body n, 3-tuples each."""
    pos, arm = position(y, p, st, w, n, p_stack)
    return pos, add((y[n, 3], y[n, 4], y[n, 5]), cross(at(w, st[W_WW] + 3 * n), arm)), arm
