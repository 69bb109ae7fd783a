"""The compiled CFE constraint solve of one sample (``core.joints`` + ``core.cfe``).

Only the engaged, blocked rows are assembled, so the Schur matrix ``J M^-1 J^T`` is the ``m x m``
matrix of the active rows; it is Jacobi-scaled and regularised exactly as in ``core.cfe`` and
solved by Cholesky with the same refinement step. A sample whose scaled inverse has a diagonal
entry above ``core.cfe.REDUNDANT`` (a closed loop, welds in parallel), or that is not positive
definite, is handed back (``apply`` returns False) to the reference path, which splits redundant
loads by the pseudo-inverse and warns. A row is 12 numbers: 6 on body a's ``[v_W, w_W]``, 6 on
body b's. One weld alone (six rows, one joint) is solved by the same code with its sizes as
constants, which LLVM unrolls: the same arithmetic, results bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from core.cfe import EPS, REDUNDANT
from core.fused import header
from core.fused.cache import njit
from core.fused.kin import N_BODY, S_FIXED, W_INV_INERTIA_NOW, W_MASS_NOW, W_OFFSET_W, W_R, W_WW, point
from core.fused.vec import JIT, SMALL, add, add_to, at, cross, dot, mul, norm, scale, store, sub
from core.joints import static_row_mask
from core.limits import fused_limit
from core.propellant import N_PROP_BODY

N_JOINT = header.count("joints", "N_JOINT", lambda model, d: d.L)
P_ETA = header.param("joints", "baumgarte_eta", (), "1/s")
P_J_LOC = header.param("joints", "joint_location", ("L", 3), "m")
# the frames transposed: row k of each 3x3 block is joint axis k (stack axes)
P_J_FRAME = header.param("joints", "joint_frame", ("L", 3, 3), "-",
                         get=lambda model, params, d: np.swapaxes(params["joint_frame"], -1, -2))
# B's copies (core.misalignment: A's unless the joint is misaligned), stored as A's
P_J_LOC_B = header.param("joints", "joint_location_b", ("L", 3), "m")
P_J_FRAME_B = header.param("joints", "joint_frame_b", ("L", 3, 3), "-",
                           get=lambda model, params, d: np.swapaxes(params["joint_frame_b"], -1, -2))
P_J_RELEASE = header.param("joints", "joint_release_at", ("L",), "s")
P_J_FLIM = header.param("joints", "joint_force_limit", ("L",), "N")
P_J_MLIM = header.param("joints", "joint_moment_limit", ("L",), "N m")
P_J_TLIM = header.param("joints", "joint_travel_limit", ("L",), "m")
P_J_ALIM = header.param("joints", "joint_angle_limit", ("L",), "rad")
P_J_TENSION = header.param("joints", "joint_on_tension", ("L",), "bool")
S_J_A = header.topology("joints", "joint_body_a")
S_J_B = header.topology("joints", "joint_body_b")
S_J_BLOCKED = header.topology("joints", "joint_blocked", get=lambda model, d, at: static_row_mask(model))
S_J_ROT = header.topology("joints", "joint_rot_rows", get=lambda model, d, at: np.asarray(model.joint_rot_rows, int))
S_J_TRAVEL = header.topology("joints", "joint_has_travel")
S_J_ANGLE = header.topology("joints", "joint_has_angle")
S_J_TRAVEL_AXIS = header.topology("joints", "joint_travel_axis")
M_ENGAGED = header.block("joints", "m", "joint_engaged", lambda d: d.L)
A_JF = header.block("joints", "a", "joint_force", lambda d: d.L)
A_JM = header.block("joints", "a", "joint_moment", lambda d: d.L)
A_JD = header.block("joints", "a", "joint_drift", lambda d: d.L)
A_JTRAVEL = header.block("joints", "a", "joint_travel", lambda d: d.L)
A_JANGLE = header.block("joints", "a", "joint_angle", lambda d: d.L)
A_JDR = header.block("joints", "a", "joint_drift_rot", lambda d: d.L)
A_JL = header.block("joints", "a", "joint_load", lambda d: 6 * d.L)      # on B, joint frame fixed in A
E_J_FORCE = header.events("joints", "joint_force", lambda d: d.L)
E_J_MOMENT = header.events("joints", "joint_moment", lambda d: d.L)
E_J_TRAVEL = header.events("joints", "joint_travel", lambda d: d.L)
E_J_ANGLE = header.events("joints", "joint_angle", lambda d: d.L)
E_J_TENSION = header.events("joints", "joint_tension", lambda d: d.L)
# scratch of the solve: K = 6 L candidate rows
_K = lambda d: 6 * d.L  # noqa: E731
W_DU = header.block("solve", "w", "accelerations", lambda d: 6 * d.N)
W_INV_I = header.block("solve", "w", "inv_inertia_inertial", lambda d: 9 * d.N)
W_EA = header.block("solve", "w", "frame_a", lambda d: 9)
W_EB = header.block("solve", "w", "frame_b", lambda d: 9)
W_J = header.block("solve", "w", "jacobian", lambda d: 12 * _K(d))
W_JM = header.block("solve", "w", "jacobian_times_inv_mass", lambda d: 12 * _K(d))
W_C = header.block("solve", "w", "rhs_bias", _K)
W_AXES = header.block("solve", "w", "row_axes", lambda d: 3 * _K(d))
W_A = header.block("solve", "w", "schur", lambda d: _K(d) ** 2)
W_CH = header.block("solve", "w", "cholesky", lambda d: _K(d) ** 2)
W_CHINV = header.block("solve", "w", "cholesky_inverse", lambda d: _K(d) ** 2)
W_RHS = header.block("solve", "w", "rhs", _K)
W_X = header.block("solve", "w", "lambda", _K)
W_RES = header.block("solve", "w", "residual", _K)
W_DX = header.block("solve", "w", "refinement", _K)
W_S = header.block("solve", "w", "jacobi_scale", _K)
W_BODY = header.block("solve", "w", "row_bodies", lambda d: 2 * _K(d))
W_KIND = header.block("solve", "w", "row_kind", _K)
W_JOINT = header.block("solve", "w", "row_joint", _K)
W_INV_M = header.block("solve", "w", "inv_mass", lambda d: d.N)
W_CHD = header.block("solve", "w", "cholesky_diagonal", _K)


@njit(**SMALL)
def _row(st, w, m, a, b, j, kind, lin_b, ang_a, ang_b, c, axis):
    """Row m: ``-lin_b`` and ``ang_a`` on body a, ``lin_b`` and ``ang_b`` on body b."""
    r = st[W_J] + 12 * m
    for i in range(3):
        w[r + i], w[r + 6 + i] = -lin_b[i], lin_b[i]
        w[r + 3 + i], w[r + 9 + i] = ang_a[i], ang_b[i]
    w[st[W_BODY] + 2 * m], w[st[W_BODY] + 2 * m + 1] = a, b
    w[st[W_KIND] + m], w[st[W_JOINT] + m] = kind, j
    w[st[W_C] + m] = c
    store(w, st[W_AXES] + 3 * m, axis)


@njit(**JIT)
def assemble(y, p, st, w, mode, aux):
    """Rows of every engaged joint's blocked axes; returns their count. Fills the joint aux."""
    eta = p[st[P_ETA]]
    m = 0
    for j in range(st[N_JOINT]):
        if mode[st[M_ENGAGED] + j] == 0.0:
            continue
        a, b = st[st[S_J_A] + j], st[st[S_J_B] + j]
        loc = at(p, st[P_J_LOC] + 3 * j)
        pa, va, arm_a = point(y, p, st, w, a, loc)
        pb, vb, arm_b = point(y, p, st, w, b, at(p, st[P_J_LOC_B] + 3 * j))
        for k in range(3):
            store(w, st[W_EA] + 3 * k, mul(w, st[W_R] + 9 * a, at(p, st[P_J_FRAME] + 9 * j + 3 * k)))
            store(w, st[W_EB] + 3 * k, mul(w, st[W_R] + 9 * b, at(p, st[P_J_FRAME_B] + 9 * j + 3 * k)))
        wA, wB = at(w, st[W_WW] + 3 * a), at(w, st[W_WW] + 3 * b)
        d, delta = sub(pb, pa), sub(vb, va)
        rhoA_d = add(arm_a, d)
        centripetal = sub(cross(wB, cross(wB, arm_b)), cross(wA, cross(wA, arm_a)))
        ea, eb = st[W_EA], st[W_EB]
        aux[st[A_JTRAVEL] + j] = dot(at(w, ea + 3 * st[st[S_J_TRAVEL_AXIS] + j]), d)
        aux[st[A_JANGLE] + j] = math.atan2(dot(at(w, ea + 6), at(w, eb + 3)), dot(at(w, ea + 3), at(w, eb + 3)))
        drift2 = 0.0
        for k in range(3):
            if not st[st[S_J_BLOCKED] + 6 * j + k]:
                continue
            e = at(w, ea + 3 * k)
            wA_e = cross(wA, e)
            g = dot(e, d)
            gdot = dot(e, delta) + dot(wA_e, d)
            bias = 2.0 * dot(wA_e, delta) + dot(e, centripetal) + dot(cross(wA, wA_e), d)
            drift2 += g * g
            _row(st, w, m, a, b, j, 0, e, scale(-1.0, cross(rhoA_d, e)), cross(arm_b, e),
                 -(bias + 2.0 * eta * gdot + eta * eta * g), e)
            m += 1
        aux[st[A_JD] + j] = math.sqrt(drift2)
        w_rel = sub(wB, wA)
        drift2 = 0.0
        for r in range(3):
            if not st[st[S_J_BLOCKED] + 6 * j + 3 + r]:
                continue
            ai = at(w, ea + 3 * st[st[S_J_ROT] + 6 * j + 2 * r])
            bj = at(w, eb + 3 * st[st[S_J_ROT] + 6 * j + 2 * r + 1])
            n = cross(bj, ai)
            g = dot(ai, bj)
            drift2 += g * g
            gdot = dot(w_rel, n)
            bias = dot(w_rel, add(cross(cross(wB, bj), ai), cross(bj, cross(wA, ai))))
            _row(st, w, m, a, b, j, 1, (0.0, 0.0, 0.0), scale(-1.0, n), n, -(bias + 2.0 * eta * gdot + eta * eta * g), n)
            m += 1
        aux[st[A_JDR] + j] = math.sqrt(drift2)
    return m


@njit(**SMALL)
def _cholesky(w, A, C, D, K, m, eps):
    """Lower factor at ``C`` of ``A[:m, :m] + eps I`` (row stride K) and the reciprocals of its
    diagonal at ``D`` (the solves then multiply: a division's latency is several multiplies');
    False unless positive definite."""
    for i in range(m):
        for k in range(i + 1):
            s = w[A + K * i + k] + (eps if i == k else 0.0)
            for c in range(k):
                s -= w[C + K * i + c] * w[C + K * k + c]
            if i == k:
                if not s > 0.0:
                    return False
                w[D + i] = 1.0 / math.sqrt(s)
            else:
                w[C + K * i + k] = s * w[D + k]
    return True


@njit(**SMALL)
def _solve(w, C, D, K, m, rhs, out):
    """``out = (C C^T)^-1 rhs`` for the factor at C; ``rhs`` and ``out`` are addresses."""
    for i in range(m):
        s = w[rhs + i]
        for c in range(i):
            s -= w[C + K * i + c] * w[out + c]
        w[out + i] = s * w[D + i]
    for i in range(m - 1, -1, -1):
        s = w[out + i]
        for c in range(i + 1, m):
            s -= w[C + K * c + i] * w[out + c]
        w[out + i] = s * w[D + i]


@njit(**SMALL)
def _inverse_diagonal_max(w, C, D, Ci, K, m):
    """max_k of ``((C C^T)^-1)_kk`` from the inverse factor, written at Ci."""
    worst = 0.0
    for k in range(m):
        w[Ci + K * k + k] = w[D + k]
        for i in range(k + 1, m):
            s = 0.0
            for c in range(k, i):
                s -= w[C + K * i + c] * w[Ci + K * c + k]
            w[Ci + K * i + k] = s * w[D + i]
    for k in range(m):
        s = 0.0
        for i in range(k, m):
            s += w[Ci + K * i + k] ** 2
        worst = max(worst, s)
    return worst


@njit(**SMALL)
def _part(w, i, j, lin):
    """Dot of the 6-number halves of two rows at i and j; the angular half only unless ``lin``
    (a rotation row's linear half is zero)."""
    s = w[i + 3] * w[j + 3] + w[i + 4] * w[j + 4] + w[i + 5] * w[j + 5]
    if lin:
        s += w[i] * w[j] + w[i + 1] * w[j + 1] + w[i + 2] * w[j + 2]
    return s


@njit(**SMALL)
def _entry(w, J, JM, body, KIND, q, r):
    """Unscaled Schur entry ``(J M^-1 J^T)_qr``: the halves of rows q and r on a common body."""
    q0, q1, r0, r1 = w[body + 2 * q], w[body + 2 * q + 1], w[body + 2 * r], w[body + 2 * r + 1]
    lin = w[KIND + q] == 0.0 and w[KIND + r] == 0.0
    s = 0.0
    if q0 == r0:
        s += _part(w, JM + 12 * q, J + 12 * r, lin)
    if q0 == r1:
        s += _part(w, JM + 12 * q, J + 12 * r + 6, lin)
    if q1 == r0:
        s += _part(w, JM + 12 * q + 6, J + 12 * r, lin)
    if q1 == r1:
        s += _part(w, JM + 12 * q + 6, J + 12 * r + 6, lin)
    return s


@njit(**JIT)
def _schur(p, st, w, m, K):
    """Jacobi-scaled Schur matrix at ``W_A`` and right-hand side at ``W_RHS`` of the m active
    rows, the scales at ``W_S``.

    Needs the inverse masses and inertias of ``W_INV_M`` and ``W_INV_I``.
    """
    A, J, JM, body, S, RHS, KIND = st[W_A], st[W_J], st[W_JM], st[W_BODY], st[W_S], st[W_RHS], st[W_KIND]
    INV_M, INV_I, DU = st[W_INV_M], st[W_INV_I], st[W_DU]
    shift = st[N_PROP_BODY] != 0
    for q in range(m):
        lin = w[KIND + q] == 0.0
        a0, a1 = int(w[body + 2 * q]), int(w[body + 2 * q + 1])
        w[RHS + q] = w[st[W_C] + q] - _part(w, J + 12 * q, DU + 6 * a0, lin) - _part(w, J + 12 * q + 6, DU + 6 * a1, lin)
        for i in range(2):
            n = int(w[body + 2 * q + i])
            r, o = J + 12 * q + 6 * i, JM + 12 * q + 6 * i
            if shift and lin:       # the row moved to the cg (core.cfe.solve's offset)
                store(w, r + 3, add(at(w, r + 3), cross(at(w, r), at(w, st[W_OFFSET_W] + 3 * n))))
            inv_m = w[INV_M + n] if lin else 0.0
            w[o], w[o + 1], w[o + 2] = w[r] * inv_m, w[r + 1] * inv_m, w[r + 2] * inv_m
            store(w, o + 3, mul(w, INV_I + 9 * n, at(w, r + 3)))
        diag = _entry(w, J, JM, body, KIND, q, q)
        sq = 1.0 / math.sqrt(diag)
        w[S + q] = sq
        w[RHS + q] *= sq
        w[A + K * q + q] = diag * sq * sq
    for q in range(m):
        sq = w[S + q]
        for r in range(q):
            w[A + K * q + r] = w[A + K * r + q] = _entry(w, J, JM, body, KIND, q, r) * sq * w[S + r]


@njit(**SMALL)
def any_engaged(st, mode):
    for j in range(st[N_JOINT]):
        if mode[st[M_ENGAGED] + j] != 0.0:
            return True
    return False


@njit(**SMALL)
def clear(st, aux):
    """Zero the joint aux: the values of a joint that is not engaged (``core.dynamics``)."""
    for j in range(st[N_JOINT]):
        for key in (A_JF, A_JM, A_JD, A_JDR, A_JTRAVEL, A_JANGLE):
            aux[st[key] + j] = 0.0
        for i in range(6):
            aux[st[A_JL] + 6 * j + i] = 0.0


@njit(**JIT)
def apply(y, p, st, w, mode, aux):
    """Add the constraint accelerations to ``w[W_DU]`` (``[a_W, alpha_W]`` per body, filled by
    ``forces.rhs``); the joint aux of the engaged joints into ``aux``, cleared beforehand.

    Returns False when the sample needs the reference path (see module docstring).
    """
    m = assemble(y, p, st, w, mode, aux)
    if m == 0:
        return True
    L = st[N_JOINT]
    # One weld, the commonest stack: with literal sizes LLVM unrolls the solve's loops, the same
    # arithmetic in the same order (results bit for bit), the welded phase about 18 % faster for
    # about 9 s more of the kernel's compilation
    if m == 6 and L == 1:
        return _solve_rows(y, p, st, w, aux, 6, 1)
    return _solve_rows(y, p, st, w, aux, m, L)


@njit(**SMALL)
def _solve_rows(y, p, st, w, aux, m, L):
    """The solve of ``apply`` for its m assembled rows of L joints' 6 L candidates."""
    K = 6 * L
    for n in range(st[N_BODY]):
        # R I^-1 R^T, the inverse inertia in inertial axes, one column of I^-1 R^T at a time
        r, ii, out = st[W_R] + 9 * n, st[W_INV_INERTIA_NOW] + 9 * n, st[W_INV_I] + 9 * n
        if st[st[S_FIXED] + n] != 0:     # the ground: infinite mass (core.dynamics.rhs)
            w[st[W_INV_M] + n] = 0.0
            for i in range(9):
                w[out + i] = 0.0
            continue
        w[st[W_INV_M] + n] = 1.0 / w[st[W_MASS_NOW] + n]
        for k in range(3):
            col = mul(w, r, mul(w, ii, (w[r + 3 * k], w[r + 3 * k + 1], w[r + 3 * k + 2])))
            w[out + k], w[out + 3 + k], w[out + 6 + k] = col[0], col[1], col[2]
    _schur(p, st, w, m, K)
    A, C, D = st[W_A], st[W_CH], st[W_CHD]
    if not _cholesky(w, A, C, D, K, m, EPS):
        return False
    if not _inverse_diagonal_max(w, C, D, st[W_CHINV], K, m) <= REDUNDANT:
        return False
    x, res, dx = st[W_X], st[W_RES], st[W_DX]
    _solve(w, C, D, K, m, st[W_RHS], x)
    # one refinement step against the unregularised scaled matrix, as core.cfe does
    for q in range(m):
        s = w[st[W_RHS] + q]
        for r in range(m):
            s -= w[A + K * q + r] * w[x + r]
        w[res + q] = s
    _solve(w, C, D, K, m, res, dx)
    shift = st[N_PROP_BODY] != 0
    for q in range(m):
        lam = (w[x + q] + w[dx + q]) * w[st[W_S] + q]
        w[x + q] = lam
        for i in range(2):
            n = int(w[st[W_BODY] + 2 * q + i])
            o = st[W_JM] + 12 * q + 6 * i
            for k in range(6):
                w[st[W_DU] + 6 * n + k] += w[o + k] * lam
            if shift:       # back to the reference point: da = da_c + d x dalpha
                add_to(w, st[W_DU] + 6 * n, cross(at(w, st[W_OFFSET_W] + 3 * n), at(w, o + 3)), lam)
    for j in range(L):
        f = (0.0, 0.0, 0.0)
        t = (0.0, 0.0, 0.0)
        for q in range(m):
            if w[st[W_JOINT] + q] == j:
                v = scale(w[x + q], at(w, st[W_AXES] + 3 * q))
                if w[st[W_KIND] + q] == 0.0:
                    f = add(f, v)
                else:
                    t = add(t, v)
        aux[st[A_JF] + j] = norm(f)
        aux[st[A_JM] + j] = norm(t)
        ra = st[W_R] + 9 * st[st[S_J_A] + j]
        for k in range(3):
            e = mul(w, ra, at(p, st[P_J_FRAME] + 9 * j + 3 * k))
            aux[st[A_JL] + 6 * j + k] = dot(e, f)
            aux[st[A_JL] + 6 * j + 3 + k] = dot(e, t)
    return True


@njit(**SMALL)
def fused_events(p, st, m, a, ev):
    """The joints' limit columns of one sample (``core.events.values``): force, moment, and the
    travel of sliders and cylindricals and the angle of hinges, each over its limit; and a
    contact's tension column (``core.events.tension``)."""
    cf, cm, ct, ca = st[E_J_FORCE], st[E_J_MOMENT], st[E_J_TRAVEL], st[E_J_ANGLE]
    for j in range(st[N_JOINT]):
        eng = m[st[M_ENGAGED] + j] != 0.0
        ev[cf + j] = fused_limit(a[st[A_JF] + j], p[st[P_J_FLIM] + j], eng)
        ev[cm + j] = fused_limit(a[st[A_JM] + j], p[st[P_J_MLIM] + j], eng)
        ev[ct + j] = fused_limit(a[st[A_JTRAVEL] + j], p[st[P_J_TLIM] + j], eng and st[st[S_J_TRAVEL] + j] != 0)
        ev[ca + j] = fused_limit(a[st[A_JANGLE] + j], p[st[P_J_ALIM] + j], eng and st[st[S_J_ANGLE] + j] != 0)
        ev[st[E_J_TENSION] + j] = a[st[A_JL] + 6 * j] if eng and p[st[P_J_TENSION] + j] != 0.0 else 1.0
