"""Kick-off springs: axial elements guided by body A, pushing body B (both engines).

With ``s = d_A . (P_B - P_A)`` the extension along the direction ``d_A`` fixed in A of B's push
point from A's seat (both at ``attach`` at t = 0), the spring pushes B along ``+d_A`` at P_B and A
along ``-d_A`` through the same point with ``preload - k s - c ds/dt`` while in contact. Contact
(``s < stroke`` and a positive law) is a mode decided by the integrator's events, never a pointwise
cut-off inside a step: within a step the law continues smoothly past its zero, and the event ends
the contact at the root (a law clipped at zero put a kink inside the step that dopri5's error
estimate saw: a spring relaxed exactly at its stroke cost four rejected retrials). Power: ``f ds/dt``.
``axial`` serves the pushers too.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from core import vector
from core.bodies import Kinematics, body_axes, points
from core.fused import header
from core.fused.cache import njit
from core.fused.kin import W_R, W_WW, pair_load, point
from core.fused.power import add_power
from core.fused.vec import SMALL, at, cross, dot, mul, scale, sub
from core.loads import Loads, pair_loads

INF = math.inf
N_SPRING = header.count("springs", "N_SPRING", lambda model, d: d.S)
P_SP_ATTACH = header.param("springs", "spring_attach", ("S", 3), "m")
P_SP_DIR = header.param("springs", "spring_direction", ("S", 3), "-")
P_SP_PRELOAD = header.param("springs", "spring_preload", ("S",), "N")
P_SP_K = header.param("springs", "spring_stiffness", ("S",), "N/m")
P_SP_C = header.param("springs", "spring_damping", ("S",), "N s/m")
P_SP_STROKE = header.param("springs", "spring_stroke", ("S",), "m")
P_SP_ON = header.param("springs", "spring_enabled", ("S",), "bool")
S_SP_A = header.topology("springs", "spring_body_a")
S_SP_B = header.topology("springs", "spring_body_b")
M_SP_CONTACT = header.block("springs", "m", "spring_contact", lambda d: d.S)
A_SP_S = header.block("springs", "a", "spring_s", lambda d: d.S)
A_SP_LAW = header.block("springs", "a", "spring_law", lambda d: d.S)
E_SP_CONTACT = header.events("springs", "spring_contact", lambda d: d.S)


class Axial(NamedTuple):
    s: np.ndarray        # (B, E) extension
    sdot: np.ndarray     # (B, E)
    p_W: np.ndarray      # (B, E, 3) B's push point
    d_W: np.ndarray      # (B, E, 3) line of action, fixed in A


def axial(kin: Kinematics, body_a: np.ndarray, body_b: np.ndarray, attach: np.ndarray,
          direction: np.ndarray, cg: np.ndarray) -> Axial:
    """Extension and rate of axial elements; ``attach``, ``direction`` (B, E, 3) stack axes."""
    pa = points(kin, body_a, attach, cg)
    pb = points(kin, body_b, attach, cg)
    d_W = body_axes(kin, body_a, direction)
    gap = pb.p_W - pa.p_W
    s = np.sum(d_W * gap, axis=-1)
    sdot = (np.sum(vector.cross(kin.w_W[:, body_a], d_W) * gap, axis=-1)
            + np.sum(d_W * (pb.v_W - pa.v_W), axis=-1))
    return Axial(s, sdot, pb.p_W, d_W)


@njit(**SMALL)
def fused_axial(y, p, st, w, a, b, attach, direction):
    """``axial`` of one element: extension, its rate, B's push point and the line of action."""
    pa, va, _ = point(y, p, st, w, a, attach)
    pb, vb, _ = point(y, p, st, w, b, attach)
    d = mul(w, st[W_R] + 9 * a, direction)
    gap = sub(pb, pa)
    return dot(d, gap), dot(cross(at(w, st[W_WW] + 3 * a), d), gap) + dot(d, sub(vb, va)), pb, d


def axial_loads(kin: Kinematics, body_a: np.ndarray, body_b: np.ndarray, ax: Axial,
                force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body forces and torques (B, N, 3) of axial elements pushing with ``force (B, E)``."""
    return pair_loads(kin, body_a, body_b, ax.p_W, force[..., None] * ax.d_W)


def loads(kin: Kinematics, t: np.ndarray, model, params: dict, mode) -> Loads:
    """The springs' loads under the contact mode ``mode.spring_contact (B, S)``."""
    ax = axial(kin, model.spring_body_a, model.spring_body_b, params["spring_attach"],
               params["spring_direction"], params["body_cg"])
    law = params["spring_preload"] - params["spring_stiffness"] * ax.s - params["spring_damping"] * ax.sdot
    aux = {"spring_s": ax.s, "spring_law": law}
    on = mode.spring_contact & params["spring_enabled"]
    if not on.any():
        return Loads(None, None, None, aux)
    force = np.where(on, law, 0.0)
    return Loads(*axial_loads(kin, model.spring_body_a, model.spring_body_b, ax, force), force * ax.sdot, aux)


@njit(**SMALL)
def fused_loads(t, y, p, st, w, m, aux):
    """``loads`` of one sample into ``w``'s body forces and torques, its aux and its power."""
    for e in range(st[N_SPRING]):
        a, b = st[st[S_SP_A] + e], st[st[S_SP_B] + e]
        s, sdot, pt, d = fused_axial(y, p, st, w, a, b, at(p, st[P_SP_ATTACH] + 3 * e), at(p, st[P_SP_DIR] + 3 * e))
        law = p[st[P_SP_PRELOAD] + e] - p[st[P_SP_K] + e] * s - p[st[P_SP_C] + e] * sdot
        aux[st[A_SP_S] + e], aux[st[A_SP_LAW] + e] = s, law
        if m[st[M_SP_CONTACT] + e] != 0.0 and p[st[P_SP_ON] + e] != 0.0:
            pair_load(y, st, w, a, b, pt, scale(law, d))
            add_power(st, aux, law * sdot)


def events(aux, mode, params: dict, model) -> dict[str, np.ndarray]:
    """The contact column ``(B, S)``: the lesser of the stroke margin and the law over its scale,
    plus while in contact and minus while not (``core.events``); inf for a disabled spring."""
    stroke = params["spring_stroke"]
    scale_ = np.maximum(np.maximum(params["spring_preload"], params["spring_stiffness"] * stroke), 1e-9)
    margin = np.minimum((stroke - aux.spring_s) / stroke, aux.spring_law / scale_)
    agree = np.where(mode.spring_contact, margin, -margin)
    return {"spring_contact": np.where(params["spring_enabled"], agree, INF)}


@njit(**SMALL)
def fused_events(p, st, m, a, ev):
    """``events`` of one sample, at the group's columns ``st[E_SP_CONTACT]``."""
    c = st[E_SP_CONTACT]
    for e in range(st[N_SPRING]):
        stroke = p[st[P_SP_STROKE] + e]
        sc = max(max(p[st[P_SP_PRELOAD] + e], p[st[P_SP_K] + e] * stroke), 1e-9)
        margin = min((stroke - a[st[A_SP_S] + e]) / stroke, a[st[A_SP_LAW] + e] / sc)
        on = m[st[M_SP_CONTACT] + e] != 0.0
        ev[c + e] = (margin if on else -margin) if p[st[P_SP_ON] + e] != 0.0 else INF
