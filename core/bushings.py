"""Bushings: stiff six-axis spring-dampers holding A and B together until released (both engines).

Law: ``f_A = P_t - (K_t gap_A + C_t d(gap_A)/dt)``, ``m_A = P_r - (K_r theta + C_r w_rel_A)``,
preload, stiffness and damping in the stack axes fixed in A. The translational deflection ``gap_A`` is the offset of B's
copy of the bushing point from A's, the rotational one ``theta`` the rotation vector of
``q_A^-1 q_B``; both are zero at t = 0. The force acts at B's copy of the point (on B, minus on A)
and the couple on B (minus on A). Power ``f_A . d(gap_A)/dt + m_A . w_rel_A``. A bushing releases at
its time or when its force or moment reaches its limit (events), and with ``on_tension`` where its
force along its translational preload turns tensile (a separation impulse device: released there,
at its free length, it has given the bodies its stored energy). Its load per axis on B is
``(f_A, m_A)``, A's stack axes (SPEC 13's ``joint_load_*``).
"""

from __future__ import annotations

import numpy as np

from core import quaternion as quat
from core import vector
from core.bodies import Kinematics, points
from core.fused import header
from core.fused.cache import njit
from core.fused.kin import W_R, W_T, W_WW, pair_load, point
from core.fused.power import add_power
from core.fused.vec import SMALL, add_to, at, cross, dot, mul, mul_t, norm, relative_rotation_vector, store, sub
from core.limits import fused_limit, limit
from core.loads import Loads, pair_loads

N_BUSHING = header.count("bushings", "N_BUSHING", lambda model, d: d.U)
P_BU_LOC = header.param("bushings", "bushing_location", ("U", 3), "m")
P_BU_K = header.param("bushings", "bushing_stiffness", ("U", 6), "N/m, N m/rad")
P_BU_C = header.param("bushings", "bushing_damping", ("U", 6), "N s/m, N m s/rad")
P_BU_PRE = header.param("bushings", "bushing_preload", ("U", 6), "N, N m")
P_BU_TENSION = header.param("bushings", "bushing_on_tension", ("U",), "bool")
P_BU_ON = header.param("bushings", "bushing_enabled", ("U",), "bool")
P_BU_RELEASE = header.param("bushings", "bushing_release_at", ("U",), "s")
P_BU_FLIM = header.param("bushings", "bushing_force_limit", ("U",), "N")
P_BU_MLIM = header.param("bushings", "bushing_moment_limit", ("U",), "N m")
S_BU_A = header.topology("bushings", "bushing_body_a")
S_BU_B = header.topology("bushings", "bushing_body_b")
M_BU_ENGAGED = header.block("bushings", "m", "bushing_engaged", lambda d: d.U)
A_BF = header.block("bushings", "a", "bushing_force", lambda d: d.U)
A_BM = header.block("bushings", "a", "bushing_moment", lambda d: d.U)
A_BG = header.block("bushings", "a", "bushing_gap", lambda d: d.U)
A_BR = header.block("bushings", "a", "bushing_turn", lambda d: d.U)
A_BL = header.block("bushings", "a", "bushing_load", lambda d: 6 * d.U)   # (f_A, m_A) on B, A's stack axes
E_BU_FORCE = header.events("bushings", "bushing_force", lambda d: d.U)
E_BU_MOMENT = header.events("bushings", "bushing_moment", lambda d: d.U)
E_BU_TENSION = header.events("bushings", "bushing_tension", lambda d: d.U)


def loads(kin: Kinematics, t: np.ndarray, model, params: dict, mode) -> Loads:
    """Bushing loads under the engaged mask ``mode.bushing_engaged (B, U)``; aux: the force and
    moment magnitudes, and the deflections (zero once released or when disabled: the bodies'
    separation then is not a drift)."""
    B, U = mode.bushing_engaged.shape
    if not (U and mode.bushing_engaged.any()):
        zero = np.zeros((B, U))
        return Loads(None, None, None, dict(bushing_force=zero, bushing_moment=zero, bushing_gap=zero,
                                            bushing_turn=zero, bushing_load=np.zeros((B, U, 6))))
    a, b = model.bushing_body_a, model.bushing_body_b
    loc = params["bushing_location"]
    pa = points(kin, a, loc, params["body_cg"])
    pb = points(kin, b, loc, params["body_cg"])
    R_A = kin.R_WB[:, a]                                            # (B, U, 3, 3)
    to_A = lambda v: np.einsum("buji,buj->bui", R_A, v)           # noqa: E731
    w_A = kin.w_W[:, a]
    gap_A = to_A(pb.p_W - pa.p_W)
    # rate of the deflection seen in A's frame (A rotates under it)
    gapdot_A = to_A(pb.v_W - pa.v_W - vector.cross(w_A, pb.p_W - pa.p_W))
    theta = quat.rotation_vector(quat.multiply(quat.conjugate(kin.q_WB[:, a]), kin.q_WB[:, b]))
    w_rel_A = to_A(kin.w_W[:, b] - w_A)
    K, C, P0 = params["bushing_stiffness"], params["bushing_damping"], params["bushing_preload"]
    on = (mode.bushing_engaged & params["bushing_enabled"])[..., None]
    f_A = (P0[..., :3] - (K[..., :3] * gap_A + C[..., :3] * gapdot_A)) * on
    m_A = (P0[..., 3:] - (K[..., 3:] * theta + C[..., 3:] * w_rel_A)) * on
    F, T = pair_loads(kin, a, b, pb.p_W, np.einsum("buij,buj->bui", R_A, f_A), np.einsum("buij,buj->bui", R_A, m_A))
    aux = dict(bushing_force=np.linalg.norm(f_A, axis=-1), bushing_moment=np.linalg.norm(m_A, axis=-1),
               bushing_gap=np.linalg.norm(gap_A, axis=-1) * on[..., 0],
               bushing_turn=np.linalg.norm(theta, axis=-1) * on[..., 0],
               bushing_load=np.concatenate((f_A, m_A), axis=-1))
    return Loads(F, T, np.sum(f_A * gapdot_A, axis=-1) + np.sum(m_A * w_rel_A, axis=-1), aux)


@njit(**SMALL)
def fused_loads(t, y, p, st, w, m, aux):
    """``loads`` of one sample into ``w``'s body forces and torques, its aux and its power."""
    for u in range(st[N_BUSHING]):
        _one(y, p, st, w, m, aux, u)


@njit(**SMALL)
def _one(y, p, st, w, m, aux, u):
    fa, ma, ga, ta = st[A_BF] + u, st[A_BM] + u, st[A_BG] + u, st[A_BR] + u
    aux[fa], aux[ma], aux[ga], aux[ta] = 0.0, 0.0, 0.0, 0.0
    load = st[A_BL] + 6 * u
    for i in range(6):
        aux[load + i] = 0.0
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
    k, c, q = st[P_BU_K] + 6 * u, st[P_BU_C] + 6 * u, st[P_BU_PRE] + 6 * u
    f_A = (p[q] - (p[k] * gap[0] + p[c] * gapdot[0]), p[q + 1] - (p[k + 1] * gap[1] + p[c + 1] * gapdot[1]),
           p[q + 2] - (p[k + 2] * gap[2] + p[c + 2] * gapdot[2]))
    m_A = (p[q + 3] - (p[k + 3] * theta[0] + p[c + 3] * w_rel[0]), p[q + 4] - (p[k + 4] * theta[1] + p[c + 4] * w_rel[1]),
           p[q + 5] - (p[k + 5] * theta[2] + p[c + 5] * w_rel[2]))
    pair_load(y, st, w, a, b, pb, mul(w, ra, f_A))
    m_W = mul(w, ra, m_A)
    add_to(w, st[W_T] + 3 * b, m_W)
    add_to(w, st[W_T] + 3 * a, m_W, -1.0)
    aux[fa], aux[ma], aux[ga], aux[ta] = norm(f_A), norm(m_A), norm(gap), norm(theta)
    store(aux, load, f_A)
    store(aux, load + 3, m_A)
    add_power(st, aux, dot(f_A, gapdot) + dot(m_A, w_rel))


def events(aux, mode, params: dict, model) -> dict[str, np.ndarray]:
    """The force- and moment-limit columns ``(B, U)``, and the tension columns of the bushings
    released on tension: the force on B along the translational preload's direction, over 1 N
    (it turns negative where the bushing would start to pull: at its free length)."""
    eng = mode.bushing_engaged
    pre = params["bushing_preload"][..., :3]
    size = np.linalg.norm(pre, axis=-1)
    live = eng & params["bushing_on_tension"] & (size > 0.0)
    along = np.sum(aux.bushing_load[..., :3] * pre, axis=-1) / np.where(size > 0.0, size, 1.0)
    return {"bushing_force": limit(aux.bushing_force, params["bushing_force_limit"], eng),
            "bushing_moment": limit(aux.bushing_moment, params["bushing_moment_limit"], eng),
            "bushing_tension": np.where(live, along, 1.0)}


@njit(**SMALL)
def fused_events(p, st, m, a, ev):
    """``events`` of one sample, at the groups' columns."""
    cf, cm = st[E_BU_FORCE], st[E_BU_MOMENT]
    for u in range(st[N_BUSHING]):
        eng = m[st[M_BU_ENGAGED] + u] != 0.0
        ev[cf + u] = fused_limit(a[st[A_BF] + u], p[st[P_BU_FLIM] + u], eng)
        ev[cm + u] = fused_limit(a[st[A_BM] + u], p[st[P_BU_MLIM] + u], eng)
        pre = at(p, st[P_BU_PRE] + 6 * u)
        size = norm(pre)
        live = eng and p[st[P_BU_TENSION] + u] != 0.0 and size > 0.0
        ev[st[E_BU_TENSION] + u] = dot(at(a, st[A_BL] + 6 * u), pre) / size if live else 1.0
