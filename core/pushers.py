"""Pushers: axial elements (``core.springs.axial``) with a tabulated force (both engines).

The force is ``force_vs_extension`` interpolated at the extension s, or ``force_vs_time`` at t, never
below zero, along ``+d_A`` on B's push point and opposite on A; it acts while in contact (s <
stroke, a mode). Power ``f ds/dt``. The extension table's breakpoints are kink events (a step ends
on them); the time table's are scheduled times.
"""

from __future__ import annotations

import math

import numpy as np

from core.bodies import Kinematics
from core.fused import header
from core.fused.cache import njit
from core.fused.kin import pair_load
from core.fused.power import add_power
from core.fused.vec import SMALL, at, interp, scale
from core.loads import Loads
from core.springs import axial, axial_loads, fused_axial
from core.tables import interp as table

INF = math.inf
N_PUSHER = header.count("pushers", "N_PUSHER", lambda model, d: d.P)
K_PUSHER = header.count("pushers", "K_PUSHER", lambda model, d: d.K)
P_PU_ATTACH = header.param("pushers", "pusher_attach", ("P", 3), "m")
P_PU_DIR = header.param("pushers", "pusher_direction", ("P", 3), "-")
P_PU_STROKE = header.param("pushers", "pusher_stroke", ("P",), "m")
P_PU_ON = header.param("pushers", "pusher_enabled", ("P",), "bool")
P_PU_X = header.param("pushers", "pusher_x", ("P", "K"), "m or s")
P_PU_F = header.param("pushers", "pusher_force", ("P", "K"), "N")
P_PU_KINK = header.param("pushers", "pusher_kinks", ("P", "K"), "m, inf where none")
P_PU_TKINK = header.param("pushers", "pusher_time_kinks", ("P", "K"), "s, inf where none")
S_PU_A = header.topology("pushers", "pusher_body_a")
S_PU_B = header.topology("pushers", "pusher_body_b")
S_PU_BYTIME = header.topology("pushers", "pusher_by_time")
M_PU_CONTACT = header.block("pushers", "m", "pusher_contact", lambda d: d.P)
A_PU_S = header.block("pushers", "a", "pusher_s", lambda d: d.P)
E_PU_CONTACT = header.events("pushers", "pusher_contact", lambda d: d.P)
E_PU_KINK = header.events("pushers", "pusher_kink", lambda d: d.P * d.K, kink=True)


def loads(kin: Kinematics, t: np.ndarray, model, params: dict, mode) -> Loads:
    """The pushers' loads under the contact mode ``mode.pusher_contact (B, P)``."""
    ax = axial(kin, model.pusher_body_a, model.pusher_body_b, params["pusher_attach"],
               params["pusher_direction"], params["body_cg"])
    aux = {"pusher_s": ax.s}
    on = mode.pusher_contact & params["pusher_enabled"]
    if not on.any():
        return Loads(None, None, None, aux)
    x = np.where(model.pusher_by_time, t[:, None], ax.s)
    force = np.where(on, np.maximum(table(x, params["pusher_x"], params["pusher_force"]), 0.0), 0.0)
    return Loads(*axial_loads(kin, model.pusher_body_a, model.pusher_body_b, ax, force), force * ax.sdot, aux)


@njit(**SMALL)
def fused_loads(t, y, p, st, w, m, aux):
    """``loads`` of one sample into ``w``'s body forces and torques, its aux and its power."""
    K = st[K_PUSHER]
    for e in range(st[N_PUSHER]):
        a, b = st[st[S_PU_A] + e], st[st[S_PU_B] + e]
        s, sdot, pt, d = fused_axial(y, p, st, w, a, b, at(p, st[P_PU_ATTACH] + 3 * e), at(p, st[P_PU_DIR] + 3 * e))
        aux[st[A_PU_S] + e] = s
        if m[st[M_PU_CONTACT] + e] != 0.0 and p[st[P_PU_ON] + e] != 0.0:
            x = t if st[st[S_PU_BYTIME] + e] else s
            f = max(interp(x, p, st[P_PU_X] + K * e, st[P_PU_F] + K * e, K), 0.0)
            pair_load(y, st, w, a, b, pt, scale(f, d))
            add_power(st, aux, f * sdot)


def events(aux, mode, params: dict, model) -> dict[str, np.ndarray]:
    """The contact column ``(B, P)`` (stroke margin, signed by the mode) and the kink columns
    ``(B, P K)`` (extension past each breakpoint of an extension table, over the stroke)."""
    stroke = params["pusher_stroke"]
    margin = (stroke - aux.pusher_s) / stroke
    contact = np.where(params["pusher_enabled"], np.where(mode.pusher_contact, margin, -margin), INF)
    x = params["pusher_kinks"]                       # (B, P, K), inf where not a kink
    kink = np.where(np.isfinite(x), (aux.pusher_s[..., None] - x) / stroke[..., None], INF)
    return {"pusher_contact": contact, "pusher_kink": kink.reshape(len(stroke), -1)}


@njit(**SMALL)
def fused_events(p, st, m, a, ev):
    """``events`` of one sample, at the groups' columns."""
    c, ck, K = st[E_PU_CONTACT], st[E_PU_KINK], st[K_PUSHER]
    for e in range(st[N_PUSHER]):
        stroke = p[st[P_PU_STROKE] + e]
        pm = (stroke - a[st[A_PU_S] + e]) / stroke
        ev[c + e] = (pm if m[st[M_PU_CONTACT] + e] != 0.0 else -pm) if p[st[P_PU_ON] + e] != 0.0 else INF
        for k in range(K):
            x = p[st[P_PU_KINK] + K * e + k]
            ev[ck + e * K + k] = (a[st[A_PU_S] + e] - x) / stroke if math.isfinite(x) else INF
