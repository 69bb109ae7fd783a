"""Thrusters: a tabulated thrust along a body-fixed direction at a body-fixed point."""

from __future__ import annotations

import numpy as np

from core.bodies import Kinematics, body_axes, points
from core.loads import body_loads
from core.model import Model
from core.tables import interp


def loads(kin: Kinematics, t: np.ndarray, model: Model, params: dict, start: np.ndarray,
          started: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body forces and torques (B, N, 3) of the thrusters ``started (B, T)`` at ``start``, and
    each thruster's power ``(B, T)``: its force on the velocity of its point relative to ``v0 (B, 3)``
    (the work balance's frame, ``core.power``).

    Starting is a mode switched between steps, so a step that ends at the start instant
    integrates no thrust, whatever its last stage evaluates.
    """
    body = model.thruster_body
    on = started & params["thruster_enabled"]
    tau = np.where(on, np.maximum(t[:, None] - start, 0.0), 0.0)
    thrust = np.where(on, interp(tau, params["thruster_time"], params["thruster_force"]), 0.0)
    p = points(kin, body, params["thruster_point"], params["body_cg"])
    d_W = body_axes(kin, body, params["thruster_direction"])
    f_W = thrust[..., None] * d_W
    return (*body_loads(kin, body, p.p_W, f_W), np.sum(f_W * (p.v_W - v0[:, None]), axis=-1))


def burning(t: np.ndarray, params: dict, start: np.ndarray, started: np.ndarray) -> np.ndarray:
    """``(B, T)`` bool: started and not yet at a zero tail beyond its table."""
    tau = t[:, None] - start
    tail = params["thruster_force"][..., -1] != 0.0
    within = tau < params["thruster_t_last"]
    return params["thruster_enabled"] & started & (within | tail)
