"""The compiled right-hand side of one sample: kinematics, gravity, springs, pushers, bushings,
thrusters, aerodynamics (``core.fused.aero``), Newton-Euler and the constraint solve (``core.fused.constraints``).

It is ``core.dynamics.rhs`` for one sample, term by term (the reference); the torque and
gyroscopic terms are formed in body axes, ``dw_B = I^-1 (R^T T_W - w_B x I w_B)``, which is the
numpy path's form. Buffers and addresses: ``core.fused.layout``.
"""

from __future__ import annotations

from core import bushings, gravity, propellant, pushers, springs, thrusters
from core.fused import aero, constraints
from core.fused.cache import njit
from core.fused.constraints import W_DU
from core.fused.kin import (
    N_BODY,
    S_FIXED,
    W_F,
    W_INERTIA_NOW,
    W_INV_INERTIA_NOW,
    W_MASS_NOW,
    W_OFFSET_W,
    W_R,
    W_T,
    kinematics,
)
from core.fused.power import A_POW, W_PB, add_power, rate_power
from core.fused.vec import JIT, add, at, cross, dot, mul, mul_t, scale, store, sub


@njit(**JIT)
def applied(t, y, p, st, w, m, aux):
    """Gravity and the force elements into the body forces and torques ``w[W_F]``, ``w[W_T]``."""
    aux[st[A_POW]], aux[st[A_POW] + 1] = 0.0, 0.0
    for i in range(3 * st[N_BODY]):
        w[st[W_F] + i] = 0.0
        w[st[W_T] + i] = 0.0
    gravity.fused_loads(t, y, p, st, w, m, aux)
    springs.fused_loads(t, y, p, st, w, m, aux)
    pushers.fused_loads(t, y, p, st, w, m, aux)
    bushings.fused_loads(t, y, p, st, w, m, aux)
    thrusters.fused_loads(t, y, p, st, w, m, aux)
    aero.fused_loads(t, y, p, st, w, m, aux)


@njit(**JIT)
def rhs(t, y, dy, p, st, w, m, aux):
    """Derivative ``dy (N, 13)`` of the state ``y (N, 13)`` at t; fills ``aux``.

    Returns False when the constraint solve needs the reference path (a redundant or
    ill-conditioned constraint set).
    """
    kinematics(y, st, w)
    propellant.fused_mass(t, y, p, st, w, m, aux)
    applied(t, y, p, st, w, m, aux)
    joints = constraints.any_engaged(st, m)
    variable = st[propellant.N_PROP_BODY] != 0
    for n in range(st[N_BODY]):
        r = st[W_R] + 9 * n
        w_B = (y[n, 10], y[n, 11], y[n, 12])
        f = at(w, st[W_F] + 3 * n)
        torque = sub(at(w, st[W_T] + 3 * n), cross(at(w, st[W_OFFSET_W] + 3 * n), f))
        torque_B = sub(mul_t(w, r, torque), cross(w_B, mul(w, st[W_INERTIA_NOW] + 9 * n, w_B)))
        acc = scale(1.0 / w[st[W_MASS_NOW] + n], f)
        if variable:
            jet = propellant.fused_jet(y, p, st, w, n)
            add_power(st, aux, dot(jet, w_B))
            torque_B = add(sub(torque_B, mul(w, st[propellant.W_IDOT] + 9 * n, w_B)), jet)
        dw_B = mul(w, st[W_INV_INERTIA_NOW] + 9 * n, torque_B)
        if variable:    # the reference point's acceleration from the cg's (core.dynamics.rhs)
            d = at(w, st[propellant.W_D] + 3 * n)
            rel = add(add(cross(dw_B, d), cross(w_B, cross(w_B, d))),
                      add(scale(2.0, cross(w_B, at(w, st[propellant.W_U] + 3 * n))), at(w, st[propellant.W_S] + 3 * n)))
            acc = sub(acc, mul(w, r, rel))
        if st[st[S_FIXED] + n] != 0:     # the ground: held still (core.dynamics.rhs)
            acc, dw_B = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        qw, qx, qy, qz = y[n, 6], y[n, 7], y[n, 8], y[n, 9]
        dy[n, 0], dy[n, 1], dy[n, 2] = y[n, 3], y[n, 4], y[n, 5]
        dy[n, 3], dy[n, 4], dy[n, 5] = acc[0], acc[1], acc[2]
        dy[n, 6] = 0.5 * (-qx * w_B[0] - qy * w_B[1] - qz * w_B[2])
        dy[n, 7] = 0.5 * (qw * w_B[0] + qy * w_B[2] - qz * w_B[1])
        dy[n, 8] = 0.5 * (qw * w_B[1] - qx * w_B[2] + qz * w_B[0])
        dy[n, 9] = 0.5 * (qw * w_B[2] + qx * w_B[1] - qy * w_B[0])
        dy[n, 10], dy[n, 11], dy[n, 12] = dw_B[0], dw_B[1], dw_B[2]
        if joints:      # the constraint solve works on [a_W, alpha_W]
            store(w, st[W_DU] + 6 * n, acc)
            store(w, st[W_DU] + 6 * n + 3, mul(w, r, dw_B))
            w[st[W_PB] + n] = rate_power(y, st, w, n, acc, dw_B)
    constraints.clear(st, aux)
    if not joints:
        return True
    ok = constraints.apply(y, p, st, w, m, aux)
    for n in range(st[N_BODY]):
        du = st[W_DU] + 6 * n
        acc = (w[du], w[du + 1], w[du + 2])
        dw = mul_t(w, st[W_R] + 9 * n, at(w, du + 3))
        dy[n, 3], dy[n, 4], dy[n, 5] = acc[0], acc[1], acc[2]
        dy[n, 10], dy[n, 11], dy[n, 12] = dw[0], dw[1], dw[2]
        # the constraint loads' power: that of the accelerations the solve added
        add_power(st, aux, rate_power(y, st, w, n, acc, dw) - w[st[W_PB] + n])
    return ok
