"""Kick-off springs and pushers: axial elements guided by body A, pushing body B.

With ``s = d_A . (P_B - P_A)`` the extension along the direction ``d_A`` fixed in A of B's push
point from A's seat (both at ``attach`` at t = 0), the element pushes B along ``+d_A`` at P_B and
A along ``-d_A`` through the same point. Contact (``s < stroke`` and a positive force) is a mode
decided by the integrator's events, never a pointwise cut-off inside a step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core.bodies import Kinematics, body_axes, points
from core.loads import pair_loads
from core.tables import interp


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
    sdot = (np.sum(np.cross(kin.w_W[:, body_a], d_W) * gap, axis=-1)
            + np.sum(d_W * (pb.v_W - pa.v_W), axis=-1))
    return Axial(s, sdot, pb.p_W, d_W)


def spring_force(ax: Axial, params: dict) -> np.ndarray:
    """Spring law ``preload - k s - c ds/dt`` (B, S), before the contact mode is applied."""
    return params["spring_preload"] - params["spring_stiffness"] * ax.s - params["spring_damping"] * ax.sdot


def pusher_force(ax: Axial, t: np.ndarray, params: dict, by_time: np.ndarray) -> np.ndarray:
    """Tabulated pusher force (B, P) against extension, or against time for ``by_time``."""
    x = np.where(by_time, t[:, None], ax.s)
    return interp(x, params["pusher_x"], params["pusher_force"])


def loads(kin: Kinematics, body_a: np.ndarray, body_b: np.ndarray, ax: Axial,
          force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body forces and torques (B, N, 3) of axial elements pushing with ``force (B, E)``."""
    return pair_loads(kin, body_a, body_b, ax.p_W, force[..., None] * ax.d_W)
