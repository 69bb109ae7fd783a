"""Variable mass (SPEC 11, after Eke, NASA CR-1998-208246): propellant, mass flow and the mass
properties of a burning body, on both engines.

A body with propellant is a dry part (constant mass, cg and inertia) plus its propellant, whose cg
``c_p`` is fixed in the body and whose inertia about ``c_p`` scales with its remaining mass. A
thruster with ``isp`` burns ``mdot = thrust / (isp g0)`` of its body's propellant, so the
propellant spent by t is ``sum_i flow_i * integral of thrust_i`` (``flow = 1 / (isp g0)``): a
function of time and of the thrusters' starts, not a state. Exhaustion is a mode event (the
``propellant`` column, remaining over initial mass); from then on the body's ``isp`` thrusters
give nothing (``core.thrusters``) and its mass is its dry mass.

Reference point. The state of every body is the motion of the point O that was its cg at t = 0
(``body_cg``), fixed in the body: every element, joint and clearance point keeps its arm from O, so
their kinematics are those of a rigid body. The cg c moves in the body by ``d = c - O`` (body axes)
with ``u = dd/dt`` and ``s = d2d/dt2``, all functions of the burnt mass ``b``, the flow ``mu`` and
its rate (``mass_properties``). ``core.dynamics`` solves ``m a_c = F`` and, about c,
``I w' + w x I w + (dI/dt) w = tau_c + tau_jet`` (SPEC 11), then
``a_O = a_c - alpha x d - w x (w x d) - 2 w x u - s``; the constraint solve runs on c's
coordinates (``core.cfe.solve``'s ``offset``). A body without propellant has ``d = u = s = 0``
and its constant mass properties, so its equations are those of the rigid body exactly.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core.bodies import incidence, scatter
from core.fused import header
from core.fused.cache import njit
from core.fused.kin import (
    M_OUT,
    N_BODY,
    P_CG,
    P_INERTIA,
    P_INV_INERTIA,
    P_MASS,
    W_INERTIA_NOW,
    W_INV_INERTIA_NOW,
    W_MASS_NOW,
    W_OFFSET_W,
    W_R,
)
from core.fused.vec import SMALL, add, at, cross, mul, scale, store, sub
from core.fused.vec import profile as fused_profile
from core.quaternion import to_matrix
from core.tables import profile
from core.thrusters import (
    K_THRUSTER,
    M_T_ON,
    M_T_START,
    N_THRUSTER,
    P_T_F,
    P_T_FLOW,
    P_T_ON,
    P_T_POINT,
    P_T_TIME,
    S_T_BODY,
)
from core.vector import cross as bcross

G0 = 9.80665      # m/s^2, the standard gravity of the definition of isp

N_PROP_BODY = header.count("propellant", "N_PROP_BODY", lambda model, d: int(np.sum(model.propellant_body)))
P_P_MASS = header.param("propellant", "propellant_mass", ("N",), "kg")
P_P_CG = header.param("propellant", "propellant_cg", ("N", 3), "m")
P_P_INERTIA = header.param("propellant", "propellant_inertia", ("N", 3, 3), "kg m2")
P_T_IMPULSE = header.param("propellant", "thruster_impulse", ("T", "KT"), "N s, from 0 to each breakpoint")
S_PROP_BODY = header.topology("propellant", "propellant_body")
A_PROP = header.block("propellant", "a", "propellant", lambda d: d.N)
E_PROP = header.events("propellant", "propellant", lambda d: d.N)
W_D = header.block("propellant", "w", "cg_offset", lambda d: 3 * d.N)          # d, body axes
W_U = header.block("propellant", "w", "cg_drift", lambda d: 3 * d.N)           # u = dd/dt
W_S = header.block("propellant", "w", "cg_drift_rate", lambda d: 3 * d.N)      # s = du/dt
W_IDOT = header.block("propellant", "w", "inertia_rate", lambda d: 9 * d.N)    # dI/dt about c, body axes
W_FLOW = header.block("propellant", "w", "mass_flow", lambda d: d.T)           # mdot of each thruster


class MassProps(NamedTuple):
    """Mass properties of every body at one instant, ``(B, N, ...)``; body axes."""

    mass: np.ndarray          # (B, N) kg
    offset: np.ndarray        # (B, N, 3) m, d = c - O
    drift: np.ndarray         # (B, N, 3) m/s, dd/dt
    drift_rate: np.ndarray    # (B, N, 3) m/s^2
    inertia: np.ndarray       # (B, N, 3, 3) about c
    inv_inertia: np.ndarray   # (B, N, 3, 3)
    inertia_rate: np.ndarray  # (B, N, 3, 3)
    flow: np.ndarray          # (B, T) kg/s, mdot of each thruster (0 without isp)
    remaining: np.ndarray     # (B, N) kg, propellant not yet spent, unclamped (the event's value)


def parallel(v: np.ndarray) -> np.ndarray:
    """``|v|^2 E - v v^T`` ``(..., 3, 3)`` of vectors ``v (..., 3)``: the parallel-axis term per unit mass."""
    out = -v[..., :, None] * v[..., None, :]
    r2 = np.sum(v * v, axis=-1)
    for i in range(3):
        out[..., i, i] += r2
    return out


def dry_part(mass: np.ndarray, cg: np.ndarray, inertia: np.ndarray, p_mass: np.ndarray, p_cg: np.ndarray,
             p_inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The dry part of a body ``(mass (...), cg (..., 3), inertia (..., 3, 3))`` with propellant
    ``(p_mass, p_cg, p_inertia)``: its mass, cg and inertia about its own cg (validation)."""
    dry = mass - p_mass
    r_p = p_cg - cg
    r_d = -(p_mass / dry)[..., None] * r_p
    I_d = inertia - p_inertia - p_mass[..., None, None] * parallel(r_p) - dry[..., None, None] * parallel(r_d)
    return dry, cg + r_d, I_d


def burn(t: np.ndarray, params: dict, start: np.ndarray, on: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thrust ``(B, T)``, its rate and the impulse since each start, of the thrusters ``on`` at ``t (B,)``."""
    on = on & params["thruster_enabled"]
    tau = np.where(on, np.maximum(t[:, None] - start, 0.0), 0.0)
    thrust, rate, impulse = profile(tau, params["thruster_time"], params["thruster_force"], params["thruster_impulse"])
    return np.where(on, thrust, 0.0), np.where(on, rate, 0.0), np.where(on, impulse, 0.0)


def _per_body(model, x: np.ndarray) -> np.ndarray:
    """Thruster values ``x (B, T)`` summed onto their bodies, ``(B, N)``."""
    return x @ incidence(model.thruster_body, model.n_body)


def mass_properties(t: np.ndarray, model, params: dict, start: np.ndarray, on: np.ndarray,
                    out: np.ndarray) -> MassProps:
    """Every body's mass properties at ``t (B,)`` with thruster starts ``start (B, T)``, started
    thrusters ``on (B, T)`` and exhausted bodies ``out (B, N)``."""
    B, N = params["body_mass"].shape
    vb = np.flatnonzero(model.propellant_body)
    zero3 = np.zeros((B, N, 3))
    flow = np.zeros((B, len(model.thruster_names)))
    remaining = np.zeros((B, N))
    if not len(vb):     # the parameters' own arrays: nothing to copy in the common case
        return MassProps(params["body_mass"], zero3, zero3, zero3, params["body_inertia"], params["body_inv_inertia"],
                         np.zeros((B, N, 3, 3)), flow, remaining)
    mass = params["body_mass"].copy()
    inertia, inv = params["body_inertia"].copy(), params["body_inv_inertia"].copy()
    d, u, s, idot = zero3.copy(), zero3.copy(), zero3.copy(), np.zeros((B, N, 3, 3))
    thrust, rate, impulse = burn(t, params, start, on)
    k = params["thruster_flow"]
    live = ~out[:, model.thruster_body] if len(model.thruster_names) else np.zeros((B, 0), bool)
    flow = np.where(live, k * thrust, 0.0)
    m0, mp0 = params["body_mass"][:, vb], params["propellant_mass"][:, vb]
    remaining[:, vb] = mp0 - _per_body(model, k * impulse)[:, vb]
    mp = np.where(out[:, vb], 0.0, np.maximum(remaining[:, vb], 0.0))
    mu = _per_body(model, flow)[:, vb]
    dmu = _per_body(model, np.where(live, k * rate, 0.0))[:, vb]
    burnt = mp0 - mp
    m = m0 - burnt
    r_p = params["propellant_cg"][:, vb] - params["body_cg"][:, vb]
    own = params["propellant_inertia"][:, vb] / mp0[..., None, None] + parallel(r_p)
    d_v = -(burnt / m)[..., None] * r_p
    I_c = params["body_inertia"][:, vb] - burnt[..., None, None] * own - m[..., None, None] * parallel(d_v)
    mass[:, vb], d[:, vb], inertia[:, vb] = m, d_v, I_c
    inv[:, vb] = np.linalg.inv(I_c)
    u[:, vb] = -(mu * m0 / m ** 2)[..., None] * r_p
    s[:, vb] = -(m0 * (dmu / m ** 2 + 2.0 * mu ** 2 / m ** 3))[..., None] * r_p
    own_c = params["propellant_inertia"][:, vb] / mp0[..., None, None] + parallel(r_p - d_v)
    idot[:, vb] = -mu[..., None, None] * own_c
    return MassProps(mass, d, u, s, inertia, inv, idot, flow, remaining)


def seen_by_elements(params: dict, model, mp: MassProps, R_WB: np.ndarray) -> tuple[dict, np.ndarray | None]:
    """The parameter block the force elements see at one instant (the current masses, and the cgs'
    offsets ``(B, N, 3)`` in inertial axes, where gravity acts), and those offsets; ``params``
    itself and None when no body has propellant."""
    if not model.propellant_body.any():
        return params, None
    offset_W = np.einsum("bnij,bnj->bni", R_WB, mp.offset)
    return {**params, "body_mass": mp.mass, "body_cg_offset": offset_W}, offset_W


def starts(model, params: dict, release: np.ndarray) -> np.ndarray:
    """``(B, T)`` start times of the thrusters from the joints' release times ``release (B, >= L)``
    (nan: never released), as the runs set them (inf: never started)."""
    start = params["thruster_start_at"].copy()
    for i, j in enumerate(model.thruster_after_joint):
        if j >= 0:
            start[:, i] = np.where(np.isnan(release[:, j]), np.inf, release[:, j] + params["thruster_delay"][:, i])
    return start


def after_run(t: np.ndarray, model, params: dict, release: np.ndarray) -> MassProps:
    """``mass_properties`` at times ``t (B,)`` of finished runs, from their release times: the
    propellant spent depends on the thrusters' starts only, and a body is exhausted where none
    remains."""
    start = starts(model, params, release)
    on = start <= t[:, None] + 1e-9 * max(model.dt, 1e-300)
    none = np.zeros(params["body_mass"].shape, bool)
    first = mass_properties(t, model, params, start, on, none)
    return mass_properties(t, model, params, start, on, model.propellant_body[None] & (first.remaining <= 0.0))


def cg_state(y: np.ndarray, mp: MassProps) -> np.ndarray:
    """States ``y (B, N, 13)`` of the reference points as the states of the cgs: ``c = O + R d``,
    ``v_c = v_O + R (w x d + u)``."""
    out = y.copy()
    R = to_matrix(y[..., 6:10])
    out[..., 0:3] += np.einsum("bnij,bnj->bni", R, mp.offset)
    out[..., 3:6] += np.einsum("bnij,bnj->bni", R, bcross(y[..., 10:13], mp.offset) + mp.drift)
    return out


def jet_torque(model, params: dict, mp: MassProps, w_B: np.ndarray) -> np.ndarray:
    """Jet damping ``(B, N, 3)``, body axes: ``-sum_i mdot_i a_i x (w x a_i)`` with ``a_i`` the
    arm from the current cg to thruster i's nozzle exit (SPEC 11)."""
    if not (len(model.thruster_names) and model.propellant_body.any()):
        return np.zeros_like(w_B)
    body = model.thruster_body
    arm = params["thruster_point"] - params["body_cg"][:, body] - mp.offset[:, body]
    tau = -mp.flow[..., None] * bcross(arm, bcross(w_B[:, body], arm))
    return scatter(incidence(body, model.n_body), tau)


def events(aux, mode, params: dict, model) -> dict[str, np.ndarray]:
    """The ``propellant`` columns ``(B, N)``: remaining over initial propellant while a body with
    propellant is not yet exhausted (it fires at zero), 1 otherwise."""
    live = model.propellant_body[None] & ~mode.propellant_out
    mp0 = np.where(live, params["propellant_mass"], 1.0)
    return {"propellant": np.where(live, aux.propellant / mp0, 1.0)}


def apply(fired: np.ndarray, mode) -> None:
    """Mark the bodies of fired columns ``fired (B, N)`` exhausted, in place."""
    mode.propellant_out[:] |= fired


# -- the kernel ---------------------------------------------------------------------------------

@njit(**SMALL)
def _parallel(v, M, i, c):
    """``M[i:i+9] += c (|v|^2 E - v v^T)``."""
    r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    for a in range(3):
        for b in range(3):
            M[i + 3 * a + b] += c * ((r2 if a == b else 0.0) - v[a] * v[b])


@njit(**SMALL)
def _inverse(M, i, out, o):
    """The inverse of the 3x3 matrix at ``M[i]`` into ``out[o]`` (adjugate over determinant)."""
    a, b, c = M[i], M[i + 1], M[i + 2]
    d, e, f = M[i + 3], M[i + 4], M[i + 5]
    g, h, k = M[i + 6], M[i + 7], M[i + 8]
    A, B_, C = e * k - f * h, f * g - d * k, d * h - e * g
    inv_det = 1.0 / (a * A + b * B_ + c * C)
    out[o], out[o + 1], out[o + 2] = A * inv_det, (c * h - b * k) * inv_det, (b * f - c * e) * inv_det
    out[o + 3], out[o + 4], out[o + 5] = B_ * inv_det, (a * k - c * g) * inv_det, (c * d - a * f) * inv_det
    out[o + 6], out[o + 7], out[o + 8] = C * inv_det, (b * g - a * h) * inv_det, (a * e - b * d) * inv_det


@njit(**SMALL)
def fused_constant(p, st, w):
    """The current-mass blocks of ``w`` (``core.fused.kin``) and this module's as for a body
    without propellant, every body: once per sample, before its first evaluation (they do not
    change for the bodies without propellant, and ``fused_mass`` updates the others)."""
    for n in range(st[N_BODY]):
        w[st[W_MASS_NOW] + n] = p[st[P_MASS] + n]
        for i in range(9):
            w[st[W_INERTIA_NOW] + 9 * n + i] = p[st[P_INERTIA] + 9 * n + i]
            w[st[W_INV_INERTIA_NOW] + 9 * n + i] = p[st[P_INV_INERTIA] + 9 * n + i]
            w[st[W_IDOT] + 9 * n + i] = 0.0
        for i in range(3):
            w[st[W_D] + 3 * n + i] = 0.0
            w[st[W_U] + 3 * n + i] = 0.0
            w[st[W_S] + 3 * n + i] = 0.0
            w[st[W_OFFSET_W] + 3 * n + i] = 0.0
    for e in range(st[N_THRUSTER]):
        w[st[W_FLOW] + e] = 0.0


@njit(**SMALL)
def fused_mass(t, y, p, st, w, m, aux):
    """``mass_properties`` of the bodies with propellant of one sample, into the blocks that
    ``fused_constant`` filled; needs the rotation matrices (``kin.kinematics``)."""
    if st[N_PROP_BODY] == 0:
        return
    T, KT = st[N_THRUSTER], st[K_THRUSTER]
    for n in range(st[N_BODY]):
        if st[st[S_PROP_BODY] + n] == 0:
            continue
        out = m[st[M_OUT] + n] != 0.0
        spent, mu, dmu = 0.0, 0.0, 0.0
        for e in range(T):
            if st[st[S_T_BODY] + e] != n:
                continue
            w[st[W_FLOW] + e] = 0.0
            k = p[st[P_T_FLOW] + e]
            if k == 0.0 or m[st[M_T_ON] + e] == 0.0 or p[st[P_T_ON] + e] == 0.0:
                continue
            tau = max(t - m[st[M_T_START] + e], 0.0)
            thrust, rate, impulse = fused_profile(tau, p, st[P_T_TIME] + KT * e, st[P_T_F] + KT * e,
                                            st[P_T_IMPULSE] + KT * e, KT)
            spent += k * impulse
            if not out:
                w[st[W_FLOW] + e] = k * thrust
                mu += k * thrust
                dmu += k * rate
        mp0 = p[st[P_P_MASS] + n]
        m0 = p[st[P_MASS] + n]
        rem = mp0 - spent
        aux[st[A_PROP] + n] = rem
        mp = 0.0 if out else max(rem, 0.0)
        burnt = mp0 - mp
        mass = m0 - burnt
        r_p = sub(at(p, st[P_P_CG] + 3 * n), at(p, st[P_CG] + 3 * n))
        d = scale(-burnt / mass, r_p)
        ic, ii = st[W_INERTIA_NOW] + 9 * n, st[P_P_INERTIA] + 9 * n
        for i in range(9):
            w[ic + i] = p[st[P_INERTIA] + 9 * n + i] - burnt * p[ii + i] / mp0
        _parallel(r_p, w, ic, -burnt)
        _parallel(d, w, ic, -mass)
        _inverse(w, ic, w, st[W_INV_INERTIA_NOW] + 9 * n)
        w[st[W_MASS_NOW] + n] = mass
        store(w, st[W_D] + 3 * n, d)
        store(w, st[W_OFFSET_W] + 3 * n, mul(w, st[W_R] + 9 * n, d))
        store(w, st[W_U] + 3 * n, scale(-mu * m0 / (mass * mass), r_p))
        store(w, st[W_S] + 3 * n, scale(-m0 * (dmu / (mass * mass) + 2.0 * mu * mu / (mass * mass * mass)), r_p))
        D = st[W_IDOT] + 9 * n
        for i in range(9):
            w[D + i] = -mu * p[ii + i] / mp0
        _parallel(sub(r_p, d), w, D, -mu)


@njit(**SMALL)
def fused_jet(y, p, st, w, n):
    """``jet_torque`` of body n, body axes (zero without propellant)."""
    tau = (0.0, 0.0, 0.0)
    if st[N_PROP_BODY] == 0 or st[st[S_PROP_BODY] + n] == 0:
        return tau
    w_B = (y[n, 10], y[n, 11], y[n, 12])
    c = add(at(p, st[P_CG] + 3 * n), at(w, st[W_D] + 3 * n))
    for e in range(st[N_THRUSTER]):
        f = w[st[W_FLOW] + e]
        if st[st[S_T_BODY] + e] == n and f != 0.0:
            arm = sub(at(p, st[P_T_POINT] + 3 * e), c)
            tau = sub(tau, scale(f, cross(arm, cross(w_B, arm))))
    return tau


@njit(**SMALL)
def fused_events(p, st, m, a, ev):
    """``events`` of one sample."""
    for n in range(st[N_BODY]):
        live = st[N_PROP_BODY] != 0 and st[st[S_PROP_BODY] + n] != 0 and m[st[M_OUT] + n] == 0.0
        ev[st[E_PROP] + n] = a[st[A_PROP] + n] / p[st[P_P_MASS] + n] if live else 1.0

