"""The bodies in the kernel: their header fields, their kinematics and their body-fixed points
(``core.bodies``), one sample at a time."""

from __future__ import annotations

from core.fused import header
from core.fused.cache import njit
from core.fused.vec import SMALL, add, add_to, at, cross, mul, quat_to_matrix, store, sub

N_BODY = header.count("bodies", "N_BODY", lambda model, d: d.N)
P_MASS = header.param("bodies", "body_mass", ("N",), "kg")
P_CG = header.param("bodies", "body_cg", ("N", 3), "m")
P_INERTIA = header.param("bodies", "body_inertia", ("N", 3, 3), "kg m2")
P_INV_INERTIA = header.param("bodies", "body_inv_inertia", ("N", 3, 3), "1/(kg m2)")
S_FIXED = header.topology("bodies", "body_fixed")                       # the ground (SPEC 12)
W_R = header.block("bodies", "w", "rotation", lambda d: 9 * d.N)        # R_WB, row-major
W_WW = header.block("bodies", "w", "rate_inertial", lambda d: 3 * d.N)  # w_W
W_F = header.block("bodies", "w", "force", lambda d: 3 * d.N)           # applied forces, inertial
W_T = header.block("bodies", "w", "torque", lambda d: 3 * d.N)          # applied torques about the CGs
# the mass properties of the evaluation's instant (core.propellant.fused_mass): those of the
# parameters for a body without propellant; the offset is the cg's from the reference point
# (the cg at t = 0), inertial axes
W_MASS_NOW = header.block("bodies", "w", "mass_now", lambda d: d.N)
W_INERTIA_NOW = header.block("bodies", "w", "inertia_now", lambda d: 9 * d.N)
W_INV_INERTIA_NOW = header.block("bodies", "w", "inv_inertia_now", lambda d: 9 * d.N)
W_OFFSET_W = header.block("bodies", "w", "cg_offset_inertial", lambda d: 3 * d.N)
M_OUT = header.block("bodies", "m", "propellant_out", lambda d: d.N)     # propellant exhausted


@njit(**SMALL)
def kinematics(y, st, w):
    """Rotation matrices and inertial rates of every body into ``w``."""
    for n in range(st[N_BODY]):
        r = st[W_R] + 9 * n
        quat_to_matrix(y, n, w, r)
        store(w, st[W_WW] + 3 * n, mul(w, r, (y[n, 10], y[n, 11], y[n, 12])))


@njit(**SMALL)
def position(y, p, st, w, n, p_stack):
    """Position of the point ``p_stack`` (stack axes at t = 0) fixed in body n, and its arm
    from n's CG; needs the rotation matrices of ``w`` (``kinematics``)."""
    arm = mul(w, st[W_R] + 9 * n, sub(p_stack, at(p, st[P_CG] + 3 * n)))
    return (y[n, 0] + arm[0], y[n, 1] + arm[1], y[n, 2] + arm[2]), arm


@njit(**SMALL)
def point(y, p, st, w, n, p_stack):
    """Position, velocity and arm of a point fixed in body n, 3-tuples each."""
    pos, arm = position(y, p, st, w, n, p_stack)
    return pos, add((y[n, 3], y[n, 4], y[n, 5]), cross(at(w, st[W_WW] + 3 * n), arm)), arm


@njit(**SMALL)
def pair_load(y, st, w, a, b, pt, f):
    """Force ``f`` on body b at ``pt``, minus it on body a at the same point (``core.loads.pair_loads``)."""
    add_to(w, st[W_F] + 3 * b, f)
    add_to(w, st[W_F] + 3 * a, f, -1.0)
    add_to(w, st[W_T] + 3 * b, cross((pt[0] - y[b, 0], pt[1] - y[b, 1], pt[2] - y[b, 2]), f))
    add_to(w, st[W_T] + 3 * a, cross((pt[0] - y[a, 0], pt[1] - y[a, 1], pt[2] - y[a, 2]), f), -1.0)


@njit(**SMALL)
def body_load(y, st, w, n, arm, f):
    """Force ``f`` on body n at the point ``arm`` from its CG (``core.loads.body_loads``)."""
    add_to(w, st[W_F] + 3 * n, f)
    add_to(w, st[W_T] + 3 * n, cross(arm, f))
