"""The compiled right-hand side of one sample: kinematics, gravity, springs, pushers, bushings,
thrusters, aerodynamics (``core.fused.aero``), Newton-Euler and the constraint solve (``core.fused.constraints``).

It is ``core.dynamics.rhs`` for one sample, term by term (the reference); the torque and
gyroscopic terms are formed in body axes, ``dw_B = I^-1 (R^T T_W - w_B x I w_B)``, which is the
numpy path's ``R^T I_W^-1 (T_W + R gyro_B)`` without its two extra rotations. Buffers and
addresses: ``core.fused.layout``.
"""

from __future__ import annotations

import math

from numba import njit

from core.fused import aero, constraints
from core.fused.kin import point
from core.fused.layout import (
    A_BF,
    A_BG,
    A_BM,
    A_BR,
    A_POW,
    A_PU_S,
    A_SP_LAW,
    A_SP_S,
    GRAV,
    K_PUSHER,
    K_THRUSTER,
    M_BU_ENGAGED,
    M_PU_CONTACT,
    M_SP_CONTACT,
    M_T_ON,
    M_T_START,
    N_AERO,
    N_BODY,
    N_BUSHING,
    N_PUSHER,
    N_SPRING,
    N_THRUSTER,
    P_BU_C,
    P_BU_K,
    P_BU_LOC,
    P_BU_ON,
    P_G_J2,
    P_G_MU,
    P_G_RADIUS,
    P_G_VECTOR,
    P_INERTIA,
    P_INV_INERTIA,
    P_MASS,
    P_PU_ATTACH,
    P_PU_DIR,
    P_PU_F,
    P_PU_ON,
    P_PU_X,
    P_SP_ATTACH,
    P_SP_C,
    P_SP_DIR,
    P_SP_K,
    P_SP_ON,
    P_SP_PRELOAD,
    P_T_DIR,
    P_T_F,
    P_T_ON,
    P_T_POINT,
    P_T_TIME,
    S_BU_A,
    S_BU_B,
    S_PU_A,
    S_PU_B,
    S_PU_BYTIME,
    S_SP_A,
    S_SP_B,
    S_T_BODY,
    W_DU,
    W_F,
    W_PB,
    W_R,
    W_T,
    W_WW,
)
from core.fused.power import add_power, point_velocity, rate_power, velocity
from core.fused.vec import (
    JIT,
    SMALL,
    add_to,
    at,
    cross,
    dot,
    interp,
    mul,
    mul_t,
    norm,
    quat_to_matrix,
    relative_rotation_vector,
    scale,
    store,
    sub,
)


@njit(**SMALL)
def kinematics(y, st, w):
    """Rotation matrices and inertial rates of every body into ``w``."""
    for n in range(st[N_BODY]):
        r = st[W_R] + 9 * n
        quat_to_matrix(y, n, w, r)
        store(w, st[W_WW] + 3 * n, mul(w, r, (y[n, 10], y[n, 11], y[n, 12])))


@njit(**SMALL)
def gravity(p, st, r):
    """``core.gravity.acceleration`` at one CG position ``r``."""
    code = st[GRAV]
    if code == 0:
        return (0.0, 0.0, 0.0)
    if code == 1:
        return at(p, st[P_G_VECTOR])
    r2 = dot(r, r)
    a = scale(-p[st[P_G_MU]] / (r2 * math.sqrt(r2)), r)
    if code == 2:
        return a
    re = p[st[P_G_RADIUS]]
    k = 1.5 * p[st[P_G_J2]] * re * re / r2
    zr2 = r[2] * r[2] / r2
    fxy = 1.0 - k * (5.0 * zr2 - 1.0)
    return (a[0] * fxy, a[1] * fxy, a[2] * (1.0 - k * (5.0 * zr2 - 3.0)))


@njit(**SMALL)
def axial(y, p, st, w, a, b, attach, direction):
    """Extension, its rate, B's push point and the line of action (``core.springs.axial``)."""
    pa, va, _ = point(y, p, st, w, a, attach)
    pb, vb, _ = point(y, p, st, w, b, attach)
    d = mul(w, st[W_R] + 9 * a, direction)
    gap = sub(pb, pa)
    return dot(d, gap), dot(cross(at(w, st[W_WW] + 3 * a), d), gap) + dot(d, sub(vb, va)), pb, d


@njit(**SMALL)
def pair_load(y, st, w, a, b, pt, f):
    """Force ``f`` on body b at ``pt``, minus it on body a at the same point (``core.loads``)."""
    add_to(w, st[W_F] + 3 * b, f)
    add_to(w, st[W_F] + 3 * a, f, -1.0)
    add_to(w, st[W_T] + 3 * b, cross((pt[0] - y[b, 0], pt[1] - y[b, 1], pt[2] - y[b, 2]), f))
    add_to(w, st[W_T] + 3 * a, cross((pt[0] - y[a, 0], pt[1] - y[a, 1], pt[2] - y[a, 2]), f), -1.0)


@njit(**SMALL)
def bushing(y, p, st, w, m, aux, u):
    """Bushing u's loads while engaged and enabled, and its aux (``core.bushings.loads``): the
    deflection and its rate in A's axes, the relative rotation vector."""
    fa, ma, ga, ta = st[A_BF] + u, st[A_BM] + u, st[A_BG] + u, st[A_BR] + u
    aux[fa], aux[ma], aux[ga], aux[ta] = 0.0, 0.0, 0.0, 0.0
    if m[st[M_BU_ENGAGED] + u] == 0.0 or p[st[P_BU_ON] + u] == 0.0:
        return
    a, b = st[st[S_BU_A] + u], st[st[S_BU_B] + u]
    loc = at(p, st[P_BU_LOC] + 3 * u)
    pa, va, _ = point(y, p, st, w, a, loc)
    pb, vb, _ = point(y, p, st, w, b, loc)
    ra, wA = st[W_R] + 9 * a, at(w, st[W_WW] + 3 * a)
    d = sub(pb, pa)
    gap = mul_t(w, ra, d)
    gapdot = mul_t(w, ra, sub(sub(vb, va), cross(wA, d)))
    theta = relative_rotation_vector(y, a, b)
    w_rel = mul_t(w, ra, sub(at(w, st[W_WW] + 3 * b), wA))
    k, c = st[P_BU_K] + 6 * u, st[P_BU_C] + 6 * u
    f_A = (-(p[k] * gap[0] + p[c] * gapdot[0]), -(p[k + 1] * gap[1] + p[c + 1] * gapdot[1]),
           -(p[k + 2] * gap[2] + p[c + 2] * gapdot[2]))
    m_A = (-(p[k + 3] * theta[0] + p[c + 3] * w_rel[0]), -(p[k + 4] * theta[1] + p[c + 4] * w_rel[1]),
           -(p[k + 5] * theta[2] + p[c + 5] * w_rel[2]))
    pair_load(y, st, w, a, b, pb, mul(w, ra, f_A))
    m_W = mul(w, ra, m_A)
    add_to(w, st[W_T] + 3 * b, m_W)
    add_to(w, st[W_T] + 3 * a, m_W, -1.0)
    aux[fa], aux[ma], aux[ga], aux[ta] = norm(f_A), norm(m_A), norm(gap), norm(theta)
    add_power(st, aux, dot(f_A, gapdot) + dot(m_A, w_rel))


@njit(**JIT)
def applied(t, y, p, st, w, m, aux):
    """Gravity and the force elements into the body forces and torques ``w[W_F]``, ``w[W_T]``."""
    aux[st[A_POW]], aux[st[A_POW] + 1] = 0.0, 0.0
    for n in range(st[N_BODY]):
        f = scale(p[st[P_MASS] + n], gravity(p, st, (y[n, 0], y[n, 1], y[n, 2])))
        store(w, st[W_F] + 3 * n, f)
        store(w, st[W_T] + 3 * n, (0.0, 0.0, 0.0))
        add_power(st, aux, dot(f, velocity(y, p, st, n)))
    for e in range(st[N_SPRING]):
        a, b = st[st[S_SP_A] + e], st[st[S_SP_B] + e]
        s, sdot, pt, d = axial(y, p, st, w, a, b, at(p, st[P_SP_ATTACH] + 3 * e), at(p, st[P_SP_DIR] + 3 * e))
        law = p[st[P_SP_PRELOAD] + e] - p[st[P_SP_K] + e] * s - p[st[P_SP_C] + e] * sdot
        aux[st[A_SP_S] + e], aux[st[A_SP_LAW] + e] = s, law
        if m[st[M_SP_CONTACT] + e] != 0.0 and p[st[P_SP_ON] + e] != 0.0:
            pair_load(y, st, w, a, b, pt, scale(max(law, 0.0), d))
            add_power(st, aux, max(law, 0.0) * sdot)
    K = st[K_PUSHER]
    for e in range(st[N_PUSHER]):
        a, b = st[st[S_PU_A] + e], st[st[S_PU_B] + e]
        s, sdot, pt, d = axial(y, p, st, w, a, b, at(p, st[P_PU_ATTACH] + 3 * e), at(p, st[P_PU_DIR] + 3 * e))
        aux[st[A_PU_S] + e] = s
        if m[st[M_PU_CONTACT] + e] != 0.0 and p[st[P_PU_ON] + e] != 0.0:
            x = t if st[st[S_PU_BYTIME] + e] else s
            f = interp(x, p, st[P_PU_X] + K * e, st[P_PU_F] + K * e, K)
            pair_load(y, st, w, a, b, pt, scale(max(f, 0.0), d))
            add_power(st, aux, max(f, 0.0) * sdot)
    for u in range(st[N_BUSHING]):
        bushing(y, p, st, w, m, aux, u)
    KT = st[K_THRUSTER]
    for e in range(st[N_THRUSTER]):
        if m[st[M_T_ON] + e] != 0.0 and p[st[P_T_ON] + e] != 0.0:
            n = st[st[S_T_BODY] + e]
            tau = max(t - m[st[M_T_START] + e], 0.0)
            f = scale(interp(tau, p, st[P_T_TIME] + KT * e, st[P_T_F] + KT * e, KT),
                      mul(w, st[W_R] + 9 * n, at(p, st[P_T_DIR] + 3 * e)))
            _, v, arm = point(y, p, st, w, n, at(p, st[P_T_POINT] + 3 * e))
            add_to(w, st[W_F] + 3 * n, f)
            add_to(w, st[W_T] + 3 * n, cross(arm, f))
            add_power(st, aux, dot(f, point_velocity(p, st, v)))
    if st[N_AERO]:
        aero.loads(y, p, st, w, aux)


@njit(**JIT)
def rhs(t, y, dy, p, st, w, m, aux):
    """Derivative ``dy (N, 13)`` of the state ``y (N, 13)`` at t; fills ``aux``.

    Returns False when the constraint solve needs the reference path (a redundant or
    ill-conditioned constraint set).
    """
    kinematics(y, st, w)
    applied(t, y, p, st, w, m, aux)
    joints = constraints.any_engaged(st, m)
    for n in range(st[N_BODY]):
        r = st[W_R] + 9 * n
        w_B = (y[n, 10], y[n, 11], y[n, 12])
        torque_B = sub(mul_t(w, r, at(w, st[W_T] + 3 * n)), cross(w_B, mul(p, st[P_INERTIA] + 9 * n, w_B)))
        acc = scale(1.0 / p[st[P_MASS] + n], at(w, st[W_F] + 3 * n))
        dw_B = mul(p, st[P_INV_INERTIA] + 9 * n, torque_B)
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
            w[st[W_PB] + n] = rate_power(y, p, st, n, acc, dw_B)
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
        add_power(st, aux, rate_power(y, p, st, n, acc, dw) - w[st[W_PB] + n])
    return ok
