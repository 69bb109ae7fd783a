"""Thrusters: a tabulated thrust along a body-fixed direction at a body-fixed point."""

from __future__ import annotations

import numpy as np

from core.bodies import Kinematics, body_axes, points
from core.loads import body_loads
from core.model import Model
from core.tables import interp


def loads(kin: Kinematics, t: np.ndarray, model: Model, params: dict, start: np.ndarray,
          started: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body forces and torques (B, N, 3) of the thrusters ``started (B, T)`` at ``start``.

    Starting is a mode switched between steps, so a step that ends at the start instant
    integrates no thrust, whatever its last stage evaluates.
    """
    body = model.thruster_body
    on = started & params["thruster_enabled"]
    tau = np.where(on, np.maximum(t[:, None] - start, 0.0), 0.0)
    thrust = np.where(on, interp(tau, params["thruster_time"], params["thruster_force"]), 0.0)
    p = points(kin, body, params["thruster_point"], params["body_cg"])
    d_W = body_axes(kin, body, params["thruster_direction"])
    return body_loads(kin, body, p.p_W, thrust[..., None] * d_W)


def burning(t: np.ndarray, params: dict, start: np.ndarray, started: np.ndarray) -> np.ndarray:
    """``(B, T)`` bool: started and not yet at a zero tail beyond its table."""
    tau = t[:, None] - start
    tail = params["thruster_force"][..., -1] != 0.0
    within = tau < params["thruster_t_last"]
    return params["thruster_enabled"] & started & (within | tail)
