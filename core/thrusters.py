"""Thrusters: a tabulated thrust along a body-fixed direction at a body-fixed point (both engines).

The thrust ``F(t - t_start)`` (table in time since its start, linear between breakpoints) acts
along the direction fixed in the body, at the point fixed in it. It starts at ``start.at`` or a
delay after a joint's release (a mode: ``thruster_start`` is inf until known, ``thruster_on`` set when
the start is reached), so a step that ends at the start instant integrates no thrust. Power ``f . v``
at its point, in the balance's frame (``core.power``). The table's breakpoints are scheduled times.
A thruster with ``isp`` burns its body's propellant (``core.propellant``) and stops, thrust zero,
when that is exhausted.
"""

from __future__ import annotations

import numpy as np

from core.bodies import Kinematics, body_axes, points
from core.fused import header
from core.fused.cache import njit
from core.fused.kin import M_OUT, W_R, body_load, point
from core.fused.power import add_power
from core.fused.vec import SMALL, at, dot, interp, mul, scale
from core.loads import Loads, body_loads
from core.tables import interp as table

N_THRUSTER = header.count("thrusters", "N_THRUSTER", lambda model, d: d.T)
K_THRUSTER = header.count("thrusters", "K_THRUSTER", lambda model, d: d.KT)
P_T_POINT = header.param("thrusters", "thruster_point", ("T", 3), "m")
P_T_DIR = header.param("thrusters", "thruster_direction", ("T", 3), "-")
P_T_ON = header.param("thrusters", "thruster_enabled", ("T",), "bool")
P_T_START = header.param("thrusters", "thruster_start_at", ("T",), "s")
P_T_DELAY = header.param("thrusters", "thruster_delay", ("T",), "s")
P_T_TIME = header.param("thrusters", "thruster_time", ("T", "KT"), "s")
P_T_F = header.param("thrusters", "thruster_force", ("T", "KT"), "N")
P_T_KINK = header.param("thrusters", "thruster_kinks", ("T", "KT"), "s, inf where none")
P_T_LAST = header.param("thrusters", "thruster_t_last", ("T",), "s")
P_T_FLOW = header.param("thrusters", "thruster_flow", ("T",), "kg/(N s): 1/(isp g0), 0 without isp")
S_T_BODY = header.topology("thrusters", "thruster_body")
S_T_AFTER = header.topology("thrusters", "thruster_after_joint")
M_T_START = header.block("thrusters", "m", "thruster_start", lambda d: d.T)
M_T_ON = header.block("thrusters", "m", "thruster_on", lambda d: d.T)


def loads(kin: Kinematics, t: np.ndarray, model, params: dict, mode) -> Loads:
    """Body forces and torques (B, N, 3) of the thrusters ``mode.thruster_on (B, T)`` started at
    ``mode.thruster_start``, and each thruster's power ``(B, T)``."""
    if not (len(model.thruster_names) and mode.thruster_on.any()):
        return Loads(None, None, None, {})
    body = model.thruster_body
    on = mode.thruster_on & params["thruster_enabled"] & ~exhausted(model, params, mode.propellant_out)
    tau = np.where(on, np.maximum(t[:, None] - mode.thruster_start, 0.0), 0.0)
    thrust = np.where(on, table(tau, params["thruster_time"], params["thruster_force"]), 0.0)
    p = points(kin, body, params["thruster_point"], params["body_cg"])
    f_W = thrust[..., None] * body_axes(kin, body, params["thruster_direction"])
    return Loads(*body_loads(kin, body, p.p_W, f_W), np.sum(f_W * p.v_W, axis=-1), {})


@njit(**SMALL)
def fused_loads(t, y, p, st, w, m, aux):
    """``loads`` of one sample into ``w``'s body forces and torques, and its power."""
    KT = st[K_THRUSTER]
    for e in range(st[N_THRUSTER]):
        n = st[st[S_T_BODY] + e]
        if m[st[M_T_ON] + e] != 0.0 and p[st[P_T_ON] + e] != 0.0 and not fused_exhausted(p, st, m, e, n):
            tau = max(t - m[st[M_T_START] + e], 0.0)
            f = scale(interp(tau, p, st[P_T_TIME] + KT * e, st[P_T_F] + KT * e, KT),
                      mul(w, st[W_R] + 9 * n, at(p, st[P_T_DIR] + 3 * e)))
            _, v, arm = point(y, p, st, w, n, at(p, st[P_T_POINT] + 3 * e))
            body_load(y, st, w, n, arm, f)
            add_power(st, aux, dot(f, v))


def exhausted(model, params: dict, out: np.ndarray) -> np.ndarray:
    """``(B, T)`` bool: a thruster with ``isp`` whose body's propellant is exhausted (``out (B, N)``)."""
    return (params["thruster_flow"] > 0.0) & out[:, model.thruster_body]


@njit(**SMALL)
def fused_exhausted(p, st, m, e, n):
    """``exhausted`` for thruster e on body n."""
    return p[st[P_T_FLOW] + e] > 0.0 and m[st[M_OUT] + n] != 0.0


def burning(t: np.ndarray, model, params: dict, mode) -> np.ndarray:
    """``(B, T)`` bool: started, not exhausted and not yet at a zero tail beyond its table."""
    tau = t[:, None] - mode.thruster_start
    tail = params["thruster_force"][..., -1] != 0.0
    within = tau < params["thruster_t_last"]
    live = ~exhausted(model, params, mode.propellant_out)
    return params["thruster_enabled"] & mode.thruster_on & live & (within | tail)
