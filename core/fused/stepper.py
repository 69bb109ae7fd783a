"""The compiled stepping loop: ``core.simulate.simulate`` for one sample at a time.

Same step rule (contact step ``dt``, free-flight step once nothing acts, shortened to the next
scheduled event), same event columns and actions (``core.events``), same Illinois root location,
same metrics; a sample runs from 0 to ``t_end`` on its own instead of in lock-step with the
batch. A sample that turns non-finite or whose constraint set needs the pseudo-inverse is marked
``DEFER`` and rerun by the numpy path, so failure messages and redundant load splits keep one
implementation.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from core import bushings, propellant, pushers, springs
from core.bushings import (
    A_BF,
    A_BG,
    A_BL,
    A_BM,
    A_BR,
    E_BU_FORCE,
    E_BU_MOMENT,
    E_BU_TENSION,
    M_BU_ENGAGED,
    N_BUSHING,
    P_BU_ON,
    P_BU_RELEASE,
)
from core.clearance import MIN_TIME_TIE
from core.closest import GRID, RATE_STEP, fused_between
from core.control import (
    MIN_STEP,
    ULPS,
    fused_dense,
    fused_dense_increment,
    fused_error_norm,
    fused_next_step,
    fused_past_root,
)
from core.events import MAX_ROOT_ITER, ROOT_ATOL, ROOT_RTOL, fused_trial
from core.fused import constraints, distance, forces, kin
from core.fused.cache import njit
from core.fused.constraints import (
    A_JD,
    A_JDR,
    A_JF,
    A_JL,
    A_JM,
    E_J_ANGLE,
    E_J_FORCE,
    E_J_MOMENT,
    E_J_TENSION,
    E_J_TRAVEL,
    M_ENGAGED,
    N_JOINT,
    P_J_RELEASE,
)
from core.fused.distance import N_CL_ROW, N_PAIR
from core.fused.kin import M_OUT, N_BODY
from core.fused.layout import (
    C_ADAPTIVE,
    C_ATOL,
    C_DT,
    C_FREE_DT,
    C_HISTORY_DT,
    C_MAX_ATTEMPTS,
    C_RTOL,
    C_T_END,
    C_TOL,
    N_A,
    N_EVENT,
    N_M,
    P_CONST,
    S_KINK,
)
from core.fused.power import A_POW, M_FRAME, P_X0, recentre
from core.fused.vec import ALLOCATING, JIT, SMALL
from core.propellant import E_PROP
from core.pushers import E_PU_CONTACT, K_PUSHER, M_PU_CONTACT, N_PUSHER, P_PU_ON, P_PU_TKINK
from core.springs import E_SP_CONTACT, M_SP_CONTACT, N_SPRING, P_SP_ON, P_SP_PRELOAD
from core.tableau import DOPRI5, RK4
from core.thrusters import (
    K_THRUSTER,
    M_T_ON,
    M_T_START,
    N_THRUSTER,
    P_T_DELAY,
    P_T_F,
    P_T_KINK,
    P_T_LAST,
    P_T_ON,
    P_T_START,
    S_T_AFTER,
    S_T_BODY,
    fused_exhausted,
)

Out = namedtuple("Out", ["t", "y", "status", "steps", "release", "cl_min", "cl_time", "f_max", "m_max", "drift",
                         "drift_rot", "work", "frame", "load_max", "load_min"])

# the recorded history points of the history samples (``on (B,)``), appended as they are recorded:
# ``n (1,)`` rows so far, ``sample (H,)``, ``t (H,)``, ``y (H, N, 13)`` and ``frame (H, 3)`` in the
# engines' frame, ``force``/``moment (H, L + U)`` joints then bushings, ``load (H, L + U, 6)`` per axis,
# ``clearance (H, P)``
Hist = namedtuple("Hist", ["on", "n", "sample", "t", "y", "frame", "force", "moment", "load", "clearance"])

DONE, DEFER = 0, 2
INF = math.inf
# the tableaux as the kernel's stepper takes them: (c, a, b), each a uniform tuple
_RK4 = (RK4.c, RK4.a, RK4.b)
_DOPRI5 = (DOPRI5.c, DOPRI5.a, DOPRI5.b)


@njit(**JIT)
def const(p, st, k):
    """Setting k (``C_*``) of the parameter row."""
    return p[st[P_CONST] + k]


@njit(**JIT)
def is_kink(st, e):
    """Event column e fires on a sign change, not on turning negative (``header.events``)."""
    return st[st[S_KINK] + e] != 0


@njit(**JIT)
def events(p, st, m, a, ev):
    """Event columns of one state (``core.events.values``): each element's groups at their columns."""
    springs.fused_events(p, st, m, a, ev)
    pushers.fused_events(p, st, m, a, ev)
    constraints.fused_events(p, st, m, a, ev)
    bushings.fused_events(p, st, m, a, ev)
    propellant.fused_events(p, st, m, a, ev)


@njit(**JIT)
def end_eval(t, y, k, p, st, w, m, a, ev):
    ok = forces.rhs(t, y, k, p, st, w, m, a)
    events(p, st, m, a, ev)
    return ok


@njit(**JIT)
def _copy(dst, src):
    """``dst[:] = src`` for 1-D arrays (a slice assignment may allocate)."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@njit(**JIT)
def _copy2(dst, src):
    """``dst[:] = src`` for 2-D arrays."""
    for i in range(dst.shape[0]):
        for j in range(dst.shape[1]):
            dst[i, j] = src[i, j]


@njit(**JIT)
def _axpy(out, y, c, x):
    """``out = y + c x`` for ``(N, 13)`` arrays, without a temporary."""
    for n in range(y.shape[0]):
        for i in range(13):
            out[n, i] = y[n, i] + c * x[n, i]


@njit(**SMALL)
def _stage(k1, S, j):
    """Stage derivative j: ``k1`` (the known one) or ``S[j]``."""
    return k1 if j == 0 else S[j]


@njit(**JIT)
def step(tab, t, y, h, k1, q1, p, st, w, m, scratch, S, y1, qs):
    """``core.integrator.stages`` for one sample on the tableau ``tab`` (``_RK4``, ``_DOPRI5``);
    ``S (s, N, 13)`` holds the stage state (``S[0]``) and the stage derivatives after k1 (``S[i]``,
    stage i), ``qs (s + 1, 2)`` the stage rates of the two quadratures. ``q1`` is k1's aux (its
    ``(P, |P|)``); returns (solver ok, the increments of the two quadratures)."""
    C, A, B = tab
    s = len(C)
    N = y.shape[0]
    ys = S[0]
    ok = True
    qs[0, 0], qs[0, 1] = q1[st[A_POW]], q1[st[A_POW] + 1]
    q0, qa = B[0] * q1[st[A_POW]], B[0] * q1[st[A_POW] + 1]
    for i in range(1, s):
        first = True
        for j in range(i):
            if A[i][j] != 0.0:
                _axpy(ys, y if first else ys, A[i][j] * h, _stage(k1, S, j))
                first = False
        ok &= forces.rhs(t + C[i] * h, ys, S[i], p, st, w, m, scratch)
        qs[i, 0], qs[i, 1] = scratch[st[A_POW]], scratch[st[A_POW] + 1]
        q0 += B[i] * scratch[st[A_POW]]
        qa += B[i] * scratch[st[A_POW] + 1]
    for n in range(N):
        for c in range(13):
            acc = B[0] * k1[n, c]
            for i in range(1, s):
                acc += B[i] * S[i][n, c]
            y1[n, c] = y[n, c] + h * acc
        q = math.sqrt(y1[n, 6] ** 2 + y1[n, 7] ** 2 + y1[n, 8] ** 2 + y1[n, 9] ** 2)
        for c in range(6, 10):
            y1[n, c] /= q
    return ok, h * q0, h * qa


@njit(**JIT)
def take_step(adaptive, t, y, h, k1, q1, p, st, w, m, scratch, S, y1, qs):
    """``step`` on the run's tableau."""
    if adaptive:
        return step(_DOPRI5, t, y, h, k1, q1, p, st, w, m, scratch, S, y1, qs)
    return step(_RK4, t, y, h, k1, q1, p, st, w, m, scratch, S, y1, qs)


@njit(**JIT)
def next_scheduled(t, p, st, m, next_hist):
    """``core.events.next_scheduled`` for one sample."""
    tol = const(p, st, C_TOL)
    best = INF
    for j in range(st[N_JOINT]):
        x = p[st[P_J_RELEASE] + j]
        if m[st[M_ENGAGED] + j] != 0.0 and t + tol < x < best:
            best = x
    for u in range(st[N_BUSHING]):
        x = p[st[P_BU_RELEASE] + u]
        if m[st[M_BU_ENGAGED] + u] != 0.0 and t + tol < x < best:
            best = x
    KT, K = st[K_THRUSTER], st[K_PUSHER]
    for e in range(st[N_THRUSTER]):
        for k in range(KT):
            x = m[st[M_T_START] + e] + p[st[P_T_KINK] + KT * e + k]
            if t + tol < x < best:
                best = x
    for e in range(st[N_PUSHER]):
        for k in range(K):
            x = p[st[P_PU_TKINK] + K * e + k]
            if t + tol < x < best:
                best = x
    for x in (next_hist, const(p, st, C_T_END)):
        if t + tol < x < best:
            best = x
    return best


@njit(**JIT)
def busy(t, p, st, m):
    """Anything acting on the sample: the contact step applies (``core.simulate._step_size``)."""
    for j in range(st[N_JOINT]):
        if m[st[M_ENGAGED] + j] != 0.0:
            return True
    for u in range(st[N_BUSHING]):
        if m[st[M_BU_ENGAGED] + u] != 0.0:
            return True
    for e in range(st[N_SPRING]):
        if m[st[M_SP_CONTACT] + e] != 0.0 and p[st[P_SP_ON] + e] != 0.0:
            return True
    for e in range(st[N_PUSHER]):
        if m[st[M_PU_CONTACT] + e] != 0.0 and p[st[P_PU_ON] + e] != 0.0:
            return True
    KT = st[K_THRUSTER]
    for e in range(st[N_THRUSTER]):
        if p[st[P_T_ON] + e] != 0.0 and m[st[M_T_ON] + e] != 0.0 and not fused_exhausted(p, st, m, e, st[st[S_T_BODY] + e]):
            tau = t - m[st[M_T_START] + e]
            if tau < p[st[P_T_LAST] + e] or p[st[P_T_F] + KT * e + KT - 1] != 0.0:
                return True
    return False


@njit(**JIT)
def release(t, j, p, st, m, release_times):
    """Release joint j at t: record it and start the thrusters waiting for it."""
    m[st[M_ENGAGED] + j] = 0.0
    release_times[j] = t
    for e in range(st[N_THRUSTER]):
        if st[st[S_T_AFTER] + e] == j:
            m[st[M_T_START] + e] = t + p[st[P_T_DELAY] + e]


@njit(**JIT)
def release_bushing(t, u, st, m, release_times):
    """Release bushing u at t (its release column follows the joints')."""
    m[st[M_BU_ENGAGED] + u] = 0.0
    release_times[st[N_JOINT] + u] = t


@njit(**JIT)
def scheduled_actions(t, p, st, m, release_times):
    """Joint and bushing releases whose time has come, then ignitions
    (``core.simulate._scheduled_actions``)."""
    tol = const(p, st, C_TOL)
    changed = False
    for j in range(st[N_JOINT]):
        if m[st[M_ENGAGED] + j] != 0.0 and p[st[P_J_RELEASE] + j] <= t + tol:
            release(t, j, p, st, m, release_times)
            changed = True
    for u in range(st[N_BUSHING]):
        if m[st[M_BU_ENGAGED] + u] != 0.0 and p[st[P_BU_RELEASE] + u] <= t + tol:
            release_bushing(t, u, st, m, release_times)
            changed = True
    for e in range(st[N_THRUSTER]):
        if m[st[M_T_ON] + e] == 0.0 and m[st[M_T_START] + e] <= t + tol:
            m[st[M_T_ON] + e] = 1.0
            changed = True
    return changed


@njit(**JIT)
def apply(t, fired, p, st, m, release_times):
    """Actions of the fired columns (``core.events.apply``); True when any column fired."""
    cs, cp = st[E_SP_CONTACT], st[E_PU_CONTACT]
    for e in range(st[N_SPRING]):
        if fired[cs + e]:
            m[st[M_SP_CONTACT] + e] = 1.0 - m[st[M_SP_CONTACT] + e]
    for e in range(st[N_PUSHER]):
        if fired[cp + e]:
            m[st[M_PU_CONTACT] + e] = 1.0 - m[st[M_PU_CONTACT] + e]
    cf, cm, ct, ca = st[E_J_FORCE], st[E_J_MOMENT], st[E_J_TRAVEL], st[E_J_ANGLE]
    for j in range(st[N_JOINT]):
        hit = fired[cf + j] or fired[cm + j] or fired[ct + j] or fired[ca + j] or fired[st[E_J_TENSION] + j]
        if hit and m[st[M_ENGAGED] + j] != 0.0:
            release(t, j, p, st, m, release_times)
    bf, bm, bt = st[E_BU_FORCE], st[E_BU_MOMENT], st[E_BU_TENSION]
    for u in range(st[N_BUSHING]):
        if (fired[bf + u] or fired[bm + u] or fired[bt + u]) and m[st[M_BU_ENGAGED] + u] != 0.0:
            release_bushing(t, u, st, m, release_times)
    for n in range(st[N_BODY]):
        if fired[st[E_PROP] + n]:
            m[st[M_OUT] + n] = 1.0
    for e in range(fired.shape[0]):
        if fired[e]:
            return True
    return False


@njit(**JIT)
def settle(t, y, k, p, st, w, m, a, ev, fired, release_times):
    """Mode events already due at this instant (``core.simulate._settle``)."""
    ok = True
    n = ev.shape[0]
    for _ in range(4 * n + 1):
        due = False
        for e in range(n):
            fired[e] = ev[e] < 0.0 and not is_kink(st, e)
            due |= fired[e]
        if not due:
            break
        apply(t, fired, p, st, m, release_times)
        scheduled_actions(t, p, st, m, release_times)
        ok &= end_eval(t, y, k, p, st, w, m, a, ev)
    return ok


@njit(**JIT)
def metrics(t, y, p, st, w, a, cl, rows, tally):
    """Fold an accepted state into the running maxima and clearance minima ``tally`` (see ``one``);
    the clearances into ``cl (P,)``, each row's distance into ``rows (R,)`` unless it is empty."""
    f_max, m_max, drift, drift_rot, cl_min, cl_time, load_max, load_min = tally
    for j in range(st[N_JOINT]):
        f_max[j] = max(f_max[j], a[st[A_JF] + j])
        m_max[j] = max(m_max[j], a[st[A_JM] + j])
        drift[j] = max(drift[j], a[st[A_JD] + j])
        drift_rot[j] = max(drift_rot[j], a[st[A_JDR] + j])
        for i in range(6):
            load_max[j, i] = max(load_max[j, i], a[st[A_JL] + 6 * j + i])
            load_min[j, i] = min(load_min[j, i], a[st[A_JL] + 6 * j + i])
    L = st[N_JOINT]
    for u in range(st[N_BUSHING]):
        f_max[L + u] = max(f_max[L + u], a[st[A_BF] + u])
        m_max[L + u] = max(m_max[L + u], a[st[A_BM] + u])
        drift[L + u] = max(drift[L + u], a[st[A_BG] + u])
        drift_rot[L + u] = max(drift_rot[L + u], a[st[A_BR] + u])
        for i in range(6):
            load_max[L + u, i] = max(load_max[L + u, i], a[st[A_BL] + 6 * u + i])
            load_min[L + u, i] = min(load_min[L + u, i], a[st[A_BL] + 6 * u + i])
    if st[N_PAIR]:
        kin.kinematics(y, st, w)
        distance.evaluate(y, p, st, w, cl, rows)
        for q in range(st[N_PAIR]):
            if cl[q] < cl_min[q] - MIN_TIME_TIE:
                cl_time[q] = t
            cl_min[q] = min(cl_min[q], cl[q])


@njit(**JIT)
def record(b, t, y, p, st, w, m, a, cl, hist):
    """``core.simulate._record`` for sample b at a history time: its state, loads and clearances."""
    if not hist.on[b] or hist.n[0] >= hist.t.shape[0]:
        return
    r = hist.n[0]
    hist.n[0] = r + 1
    hist.sample[r] = b
    hist.t[r] = t
    _copy2(hist.y[r], y)
    for i in range(3):
        hist.frame[r, i] = m[st[M_FRAME] + i]
    L = st[N_JOINT]
    for j in range(L):
        hist.force[r, j] = a[st[A_JF] + j]
        hist.moment[r, j] = a[st[A_JM] + j]
    for j in range(L):
        for i in range(6):
            hist.load[r, j, i] = a[st[A_JL] + 6 * j + i]
    for u in range(st[N_BUSHING]):
        hist.force[r, L + u] = a[st[A_BF] + u]
        hist.moment[r, L + u] = a[st[A_BM] + u]
        for i in range(6):
            hist.load[r, L + u, i] = a[st[A_BL] + 6 * u + i]
    if st[N_PAIR]:
        kin.kinematics(y, st, w)
        distance.evaluate(y, p, st, w, cl, cl[:0])
        for q in range(st[N_PAIR]):
            hist.clearance[r, q] = cl[q]


@njit(**JIT)
def next_history(t, next_hist, p, st):
    if t >= next_hist - const(p, st, C_TOL):
        hdt = const(p, st, C_HISTORY_DT)
        return min((math.floor(t / hdt + 0.5) + 1.0) * hdt, const(p, st, C_T_END))
    return next_hist


@njit(**JIT)
def _phi(ev, sign0, live):
    f = INF
    for e in range(ev.shape[0]):
        if live[e]:
            f = min(f, sign0[e] * ev[e])
    return f


@njit(**JIT)
def _finite(a):
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


@njit(**JIT)
def locate(adaptive, t0, y0, k0, a0, ev0, h, dq, p, st, w, m, S, T, ev1, evt, a1, at, sign0, live, crossing,
           dense):
    """Cut the step at the first root of the columns ``crossing`` at its end (``core.simulate._locate``).

    ``T (4, N, 13)`` holds y1, k1 (the step's end, replaced by the state just past the root) and
    the trial yt, kt; ``S`` the trials' stages (not the step's: the dense output reads those);
    ``a0`` is the aux of the step's start, ``dq`` the quadratures' increments of the full step.
    With dopri5 the trials are the step's dense output: ``dense`` is (its stages ``S``, its end
    derivative, its stage rates ``qs``, the trials' rates), one evaluation a trial; then the step
    is retaken to the bracket's end, and past the root where that stops short of it
    (``core.simulate._locate``).
    Returns (end time, solver ok, the increments of the step as cut).
    """
    y1, k1, yt, kt = T[0], T[1], T[2], T[3]
    lo, hi = 0.0, 1.0
    f_lo, f_hi = _phi(ev0, sign0, crossing), _phi(ev1, sign0, crossing)
    side = 0
    t1 = t0 + h
    ok = True
    tol = (ROOT_ATOL + ROOT_RTOL * abs(t0)) / h
    for _ in range(MAX_ROOT_ITER):
        if hi - lo <= tol:
            break
        theta = fused_trial(lo, hi, f_lo, f_hi, tol)
        if adaptive:
            S_step, k_end, qs, _ = dense
            fused_dense(y0, h, k0, S_step, k_end, theta, yt)
            dq0, dqa = fused_dense_increment(h, qs, theta, 0), fused_dense_increment(h, qs, theta, 1)
        else:
            ok_t, dq0, dqa = take_step(adaptive, t0, y0, theta * h, k0, a0, p, st, w, m, at, S, yt, dense[3])
            ok &= ok_t
        tt = t0 + theta * h
        ok &= end_eval(tt, yt, kt, p, st, w, m, at, evt)
        ft = _phi(evt, sign0, crossing)
        if ft < 0.0:
            if side == -1:
                f_lo *= 0.5
            hi, f_hi, side, t1 = theta, ft, -1, tt
            dq = (dq0, dqa)
            _copy2(y1, yt)
            _copy2(k1, kt)
            _copy(ev1, evt)
            _copy(a1, at)
        elif ft >= 0.0:
            if side == 1:
                f_hi *= 0.5
            lo, f_lo, side = theta, ft, 1
    if adaptive and hi < 1.0:
        theta = hi
        for again in range(2):
            ok_t, dq0, dqa = take_step(adaptive, t0, y0, theta * h, k0, a0, p, st, w, m, at, S, y1, dense[3])
            ok &= ok_t
            t1 = t0 + theta * h
            ok &= end_eval(t1, y1, k1, p, st, w, m, a1, evt)
            dq = (dq0, dqa)
            theta = 0.0 if again else fused_past_root(hi, lo, ev0, ev1, evt, sign0, live)
            _copy(ev1, evt)
            if theta == 0.0:
                break
    return t1, ok, dq


@njit(**JIT)
def initial_mode(p, st, m):
    """The mode at t = 0 (``core.simulate._Run``)."""
    for i in range(m.shape[0]):
        m[i] = 0.0
    for j in range(st[N_JOINT]):
        m[st[M_ENGAGED] + j] = 1.0
    for e in range(st[N_SPRING]):
        m[st[M_SP_CONTACT] + e] = 1.0 if p[st[P_SP_ON] + e] != 0.0 and p[st[P_SP_PRELOAD] + e] > 0.0 else 0.0
    for e in range(st[N_PUSHER]):
        m[st[M_PU_CONTACT] + e] = p[st[P_PU_ON] + e]
    for u in range(st[N_BUSHING]):
        m[st[M_BU_ENGAGED] + u] = p[st[P_BU_ON] + u]
    for e in range(st[N_THRUSTER]):
        m[st[M_T_START] + e] = p[st[P_T_START] + e] if st[st[S_T_AFTER] + e] < 0 else INF
    for i in range(3):
        m[st[M_FRAME] + i] = p[st[P_X0] + i]


@njit(**JIT)
def clearance_rate(y, k, p, st, w, cl, yd, clt, rate, rows, row_rate, moved):
    """``core.simulate._clearance_rate``: ``rate (P,)`` of the state ``y`` (derivative ``k``, clearances
    ``cl``, rows' distances ``rows (R,)``, both from ``metrics``), and each row's rate ``row_rate (R,)``
    (``moved (R,)`` scratch)."""
    eps = RATE_STEP * const(p, st, C_DT)
    _axpy(yd, y, eps, k)
    kin.kinematics(yd, st, w)
    distance.evaluate(yd, p, st, w, clt, moved)
    for q in range(st[N_PAIR]):
        rate[q] = (clt[q] - cl[q]) / eps
    for i in range(st[N_CL_ROW]):
        row_rate[i] = (moved[i] - rows[i]) / eps


@njit(**JIT)
def one(b, p, st, out, w, m, A, E, Y, fired, sign0, live, cl, C, CR, g, Q, hist):
    """Integrate sample b (parameter row ``p``) from ``out.y[b]`` to t_end; DONE or DEFER.

    ``A (3, n_a)``: aux of the current state, the step's end and the trials; ``E (3, n_ev)``:
    their event columns; ``Y (22, N, 13)``: y, k, the stage buffers of ``step`` (6) and ``locate``
    (4 + 6), the dense state, the step's end derivative and its start (y, k); ``C (4, P)``: the
    clearances at the step's start, trial clearances and the clearance rates at the step's ends;
    ``CR (5, R)``: the rows' distances and rates at the step's start, then at its end, and scratch;
    ``g ((GRID + 2) (1 + R),)`` scratch of ``core.closest``; ``Q (2, 7, 2)`` the step's and the trials' stage
    rates of the quadratures.
    """
    a, a1, at = A[0], A[1], A[2]
    ev, ev1, evt = E[0], E[1], E[2]
    y, k, S, T, S2 = Y[0], Y[1], Y[2:8], Y[8:12], Y[12:18]
    yd, k_end, y_start, k_start = Y[18], Y[19], Y[20], Y[21]
    cl_start, clt, rate0, rate1 = C[0], C[1], C[2], C[3]
    row0, row_rate0, row1, row_rate1, moved = CR[0], CR[1], CR[2], CR[3], CR[4]
    y1, k1 = T[0], T[1]
    rel, work = out.release[b], out.work[b]
    tally = (out.f_max[b], out.m_max[b], out.drift[b], out.drift_rot[b], out.cl_min[b], out.cl_time[b],
             out.load_max[b], out.load_min[b])
    t_end, tol = const(p, st, C_T_END), const(p, st, C_TOL)
    dt, free_dt = const(p, st, C_DT), const(p, st, C_FREE_DT)
    adaptive = const(p, st, C_ADAPTIVE) != 0.0
    rtol, atol = const(p, st, C_RTOL), const(p, st, C_ATOL)
    between = adaptive and st[N_PAIR] > 0
    _copy2(y, out.y[b])
    initial_mode(p, st, m)
    propellant.fused_constant(p, st, w)
    t = 0.0
    scheduled_actions(t, p, st, m, rel)
    ok = end_eval(t, y, k, p, st, w, m, a, ev)
    ok &= settle(t, y, k, p, st, w, m, a, ev, fired, rel)
    metrics(t, y, p, st, w, a, cl, row0 if between else row0[:0], tally)
    if between:
        clearance_rate(y, k, p, st, w, cl, yd, clt, rate0, row0, row_rate0, moved)
    record(b, t, y, p, st, w, m, a, cl, hist)
    next_hist = next_history(t, 0.0, p, st)
    steps = 0
    n = ev.shape[0]
    h_next, rejected = INF, False
    attempts, most = 0, const(p, st, C_MAX_ATTEMPTS)
    while ok and t < t_end - tol:
        attempts += 1
        if attempts > most:
            ok = False      # the numpy path reports it
            break
        nxt = next_scheduled(t, p, st, m, next_hist)
        h0 = dt if busy(t, p, st, m) else free_dt
        if adaptive:
            h0 = min(h0, h_next)
        h = min(h0, nxt - t)
        t1 = nxt if abs(t + h - nxt) <= tol else t + h
        ok_s, dq0, dqa = take_step(adaptive, t, y, h, k, a, p, st, w, m, at, S, y1, Q[0])
        ok &= ok_s
        dq = (dq0, dqa)
        ok &= end_eval(t1, y1, k1, p, st, w, m, a1, ev1)
        if adaptive:
            norm = fused_error_norm(h, y, y1, k, S, k1, rtol, atol)
            h_next = fused_next_step(h, h0, norm, rejected)
            rejected = not norm < 1.0
            if rejected:
                if h_next < max(MIN_STEP * dt, ULPS * abs(t)):
                    ok = False      # the numpy path reports it
                continue
            _copy2(k_end, k1)
            Q[0, 6, 0], Q[0, 6, 1] = a1[st[A_POW]], a1[st[A_POW] + 1]
            if between:
                _copy2(y_start, y)
                _copy2(k_start, k)
                _copy(cl_start, cl)
        crossed = False
        for e in range(n):
            if is_kink(st, e):
                s0 = 1.0 if ev[e] > 0.0 else (-1.0 if ev[e] < 0.0 else 0.0)
                live[e] = s0 * ev[e] > 0.0
            else:
                s0 = 1.0
                live[e] = ev[e] >= 0.0
            sign0[e] = s0
            fired[e] = live[e] and s0 * ev1[e] < 0.0      # crossing at the step's end: locate's columns
            crossed |= fired[e]
        if crossed:
            t1, ok_root, dq = locate(adaptive, t, y, k, a, ev, h, dq, p, st, w, m, S2, T, ev1, evt, a1, at, sign0,
                                     live, fired, (S, k_end, Q[0], Q[1]))
            ok &= ok_root
        if not (ok and _finite(y1) and _finite(k1)):
            ok = False
            break
        for e in range(n):
            fired[e] = live[e] and sign0[e] * ev1[e] < 0.0
        t0, t = t, t1
        _copy2(y, y1)
        _copy2(k, k1)
        _copy(ev, ev1)
        _copy(a, a1)
        steps += 1
        work[0] += dq[0]
        work[1] += dq[1]
        metrics(t, y, p, st, w, a, cl, row1 if between else row1[:0], tally)
        if between:
            clearance_rate(y, k, p, st, w, cl, yd, clt, rate1, row1, row_rate1, moved)
            fused_between(t0, y_start, h, k_start, S, k_end, (t - t0) / h, (ROOT_ATOL + ROOT_RTOL * abs(t0)) / h,
                          p, st, w, yd, clt, g, cl_start, cl, rate0, rate1, row0, row1, row_rate0, row_rate1,
                          tally[4], tally[5])
            _copy(rate0, rate1)
            _copy(row0, row1)
            _copy(row_rate0, row_rate1)
        changed = apply(t, fired, p, st, m, rel)
        changed |= scheduled_actions(t, p, st, m, rel)
        if changed:
            ok &= end_eval(t, y, k, p, st, w, m, a, ev)
            ok &= settle(t, y, k, p, st, w, m, a, ev, fired, rel)
        else:       # after a quiet step only (core.simulate._recentre)
            recentre(y, p, st, m)
        if t >= next_hist - tol:
            record(b, t, y, p, st, w, m, a, cl, hist)
        next_hist = next_history(t, next_hist, p, st)
    out.t[b] = t
    _copy2(out.y[b], y)
    for i in range(3):
        out.frame[b, i] = m[st[M_FRAME] + i]
    out.steps[b] = steps
    return DONE if ok else DEFER


@njit(**ALLOCATING)
def run(idx, P, st, w, out, hist):
    """Sample ``idx[i]`` of ``out`` from parameter row ``P[i]``, for every i, with the work buffer
    ``w`` (``layout.work``); ``out.status`` gets DONE or DEFER per sample, and the samples of
    ``hist.on`` their history points in ``hist``."""
    N, n = st[N_BODY], st[N_EVENT]
    m = np.zeros(st[N_M])
    A, E = np.zeros((3, st[N_A])), np.zeros((3, n))
    Y = np.zeros((22, N, 13))
    fired, live = np.zeros(n, np.bool_), np.zeros(n, np.bool_)
    sign0, cl = np.zeros(n), np.zeros(st[N_PAIR])
    C, g, Q = np.zeros((4, st[N_PAIR])), np.zeros((GRID + 2) * (1 + st[N_CL_ROW])), np.zeros((2, 7, 2))
    CR = np.zeros((5, st[N_CL_ROW]))
    for i in range(idx.shape[0]):
        b = idx[i]
        out.status[b] = one(b, P[i], st, out, w, m, A, E, Y, fired, sign0, live, cl, C, CR, g, Q, hist)
