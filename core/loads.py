"""Equal-and-opposite loads of force elements, scattered onto bodies."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core.bodies import Kinematics, incidence, scatter
from core.vector import cross


class Loads(NamedTuple):
    """One element kind's contribution to a right-hand side (numpy engine)."""

    force: np.ndarray | None     # (B, N, 3) body forces, None when nothing acts
    torque: np.ndarray | None    # (B, N, 3) body torques about the CGs
    power: np.ndarray | None     # (B, E) or (B,) W, in the balance's frame (core.power)
    aux: dict[str, np.ndarray]   # aux fields by name (core.dynamics.Aux)


def pair_loads(
    kin: Kinematics, body_a: np.ndarray, body_b: np.ndarray, p_W: np.ndarray, f_W: np.ndarray,
    m_W: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Force ``f_W (B, E, 3)`` and couple ``m_W`` on B at ``p_W (B, E, 3)``, minus both on A.

    Both act at the same point, so the pair conserves linear and angular momentum. Returns the
    body forces and torques about each CG, ``(B, N, 3)`` each, inertial frame.
    """
    n = kin.r_W.shape[1]
    ta = cross(p_W - kin.r_W[:, body_a], f_W)
    tb = cross(p_W - kin.r_W[:, body_b], f_W)
    if m_W is not None:
        ta = ta + m_W
        tb = tb + m_W
    inc_a, inc_b = incidence(body_a, n), incidence(body_b, n)
    return scatter(inc_b, f_W) - scatter(inc_a, f_W), scatter(inc_b, tb) - scatter(inc_a, ta)


def body_loads(
    kin: Kinematics, body: np.ndarray, p_W: np.ndarray, f_W: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Force ``f_W (B, E, 3)`` at ``p_W`` on one body each: body forces and CG torques."""
    inc = incidence(body, kin.r_W.shape[1])
    return scatter(inc, f_W), scatter(inc, cross(p_W - kin.r_W[:, body], f_W))
