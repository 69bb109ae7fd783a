"""The kernel's work-balance terms of one sample (``core.power``, term by term)."""

from __future__ import annotations

from core.fused import header
from core.fused.cache import njit
from core.fused.kin import N_BODY, P_MASS, W_INERTIA_NOW, W_MASS_NOW
from core.fused.vec import SMALL, dot, mul
from core.power import QUADRATURES

# the engines' frame: positions and velocities relative to a reference that leaves the stack's
# initial position at its initial velocity (core.bodies.inertial); it is the balance's frame too
P_X0 = header.param("power", "stack_position", (3,), "m")
P_V0 = header.param("power", "stack_velocity", (3,), "m/s")
M_FRAME = header.block("power", "m", "frame", lambda d: 3)        # the origin at t = 0, moved by recentre
A_POW = header.block("power", "a", "power", lambda d: QUADRATURES)    # (P, |P|) of one evaluation
W_PB = header.block("power", "w", "rate_power_before", lambda d: d.N)  # per body, before the solve


@njit(**SMALL)
def add_power(st, aux, power):
    """One load's power into the evaluation's ``(P, |P|)`` (``core.power.Ledger.add``)."""
    aux[st[A_POW]] += power
    aux[st[A_POW] + 1] += abs(power)


@njit(**SMALL)
def velocity(y, n):
    """Body n's CG velocity in the engines' (and the balance's) frame."""
    return (y[n, 3], y[n, 4], y[n, 5])


@njit(**SMALL)
def inertial_position(y, p, st, m, n, t):
    """Body n's CG position in the inertial frame at t (``core.bodies.inertial``)."""
    x0, v0 = st[M_FRAME], st[P_V0]
    return (y[n, 0] + (m[x0] + p[v0] * t), y[n, 1] + (m[x0 + 1] + p[v0 + 1] * t), y[n, 2] + (m[x0 + 2] + p[v0 + 2] * t))


@njit(**SMALL)
def recentre(y, p, st, m):
    """``core.bodies.recentre`` of one sample."""
    N, mass = st[N_BODY], st[P_MASS]
    total, X0, X1, X2 = 0.0, 0.0, 0.0, 0.0
    for n in range(N):
        total += p[mass + n]
        X0 += p[mass + n] * y[n, 0]
        X1 += p[mass + n] * y[n, 1]
        X2 += p[mass + n] * y[n, 2]
    X = (X0 / total, X1 / total, X2 / total)
    for i in range(3):
        m[st[M_FRAME] + i] += X[i]
        for n in range(N):
            y[n, i] -= X[i]


@njit(**SMALL)
def inertial_velocity(y, p, st, n):
    """Body n's CG velocity in the inertial frame."""
    v0 = st[P_V0]
    return (y[n, 3] + p[v0], y[n, 4] + p[v0 + 1], y[n, 5] + p[v0 + 2])


@njit(**SMALL)
def rate_power(y, st, w, n, acc, dw_B):
    """Rate of body n's kinetic energy under ``acc`` (inertial) and ``dw_B`` (``core.power.rate_power``),
    with its current mass properties."""
    w_B = (y[n, 10], y[n, 11], y[n, 12])
    return w[st[W_MASS_NOW] + n] * dot(acc, velocity(y, n)) + dot(dw_B, mul(w, st[W_INERTIA_NOW] + 9 * n, w_B))
