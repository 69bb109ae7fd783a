"""The kernel's work-balance terms of one sample (``core.power``, term by term)."""

from __future__ import annotations

from core.fused import header
from core.fused.cache import njit
from core.fused.kin import P_INERTIA, P_MASS
from core.fused.vec import SMALL, dot, mul, sub
from core.power import QUADRATURES

P_V0 = header.param("power", "stack_velocity", (3,), "m/s")      # the balance's frame moves at it
A_POW = header.block("power", "a", "power", lambda d: QUADRATURES)    # (P, |P|) of one evaluation
W_PB = header.block("power", "w", "rate_power_before", lambda d: d.N)  # per body, before the solve


@njit(**SMALL)
def add_power(st, aux, power):
    """One load's power into the evaluation's ``(P, |P|)`` (``core.power.Ledger.add``)."""
    aux[st[A_POW]] += power
    aux[st[A_POW] + 1] += abs(power)


@njit(**SMALL)
def point_velocity(p, st, v):
    """A point's inertial velocity ``v`` in the balance's frame, moving at the stack's initial velocity."""
    return sub(v, (p[st[P_V0]], p[st[P_V0] + 1], p[st[P_V0] + 2]))


@njit(**SMALL)
def velocity(y, p, st, n):
    """Body n's CG velocity in the balance's frame."""
    return point_velocity(p, st, (y[n, 3], y[n, 4], y[n, 5]))


@njit(**SMALL)
def rate_power(y, p, st, n, acc, dw_B):
    """Rate of body n's kinetic energy under ``acc`` (inertial) and ``dw_B`` (``core.power.rate_power``)."""
    w_B = (y[n, 10], y[n, 11], y[n, 12])
    return p[st[P_MASS] + n] * dot(acc, velocity(y, p, st, n)) + dot(dw_B, mul(p, st[P_INERTIA] + 9 * n, w_B))
