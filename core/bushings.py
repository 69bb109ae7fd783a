"""Bushings: stiff six-axis spring-dampers holding A and B together until released.

Stiffness and damping act in the stack axes fixed in A. The translational deflection is the
offset of B's copy of the bushing point from A's, the rotational one the rotation vector of
``q_A^-1 q_B``; both are zero at t = 0.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core import quaternion as quat
from core.bodies import Kinematics, points
from core.loads import pair_loads
from core.model import Model


class BushingLoads(NamedTuple):
    force: np.ndarray      # (B, N, 3) body forces
    torque: np.ndarray     # (B, N, 3) body torques about CGs
    f_mag: np.ndarray      # (B, U) |force on B|
    m_mag: np.ndarray      # (B, U) |couple on B| about the bushing point
    p_A: np.ndarray        # (B, U, 3) bushing point fixed in A
    p_B: np.ndarray        # (B, U, 3) bushing point fixed in B
    gap: np.ndarray        # (B, U) m, |translational deflection|
    power: np.ndarray      # (B, U) W, f . d(gap)/dt + m . w_rel in A's axes
    turn: np.ndarray       # (B, U) rad, |rotational deflection|


def loads(kin: Kinematics, model: Model, params: dict, engaged: np.ndarray) -> BushingLoads:
    """Bushing loads for the engaged mask ``engaged (B, U)``."""
    a, b = model.bushing_body_a, model.bushing_body_b
    loc = params["bushing_location"]
    pa = points(kin, a, loc, params["body_cg"])
    pb = points(kin, b, loc, params["body_cg"])
    R_A = kin.R_WB[:, a]                                            # (B, U, 3, 3)
    to_A = lambda v: np.einsum("buji,buj->bui", R_A, v)           # noqa: E731
    w_A = kin.w_W[:, a]
    gap_A = to_A(pb.p_W - pa.p_W)
    # rate of the deflection seen in A's frame (A rotates under it)
    gapdot_A = to_A(pb.v_W - pa.v_W - np.cross(w_A, pb.p_W - pa.p_W))
    q_rel = quat.multiply(quat.conjugate(kin.q_WB[:, a]), kin.q_WB[:, b])
    theta = quat.rotation_vector(q_rel)
    w_rel_A = to_A(kin.w_W[:, b] - w_A)
    K, C = params["bushing_stiffness"], params["bushing_damping"]
    on = (engaged & params["bushing_enabled"])[..., None]
    f_A = -(K[..., :3] * gap_A + C[..., :3] * gapdot_A) * on
    m_A = -(K[..., 3:] * theta + C[..., 3:] * w_rel_A) * on
    f_W = np.einsum("buij,buj->bui", R_A, f_A)
    m_W = np.einsum("buij,buj->bui", R_A, m_A)
    F, T = pair_loads(kin, a, b, pb.p_W, f_W, m_W)
    # the deflection of a released or disabled bushing is the bodies' separation, not a drift
    return BushingLoads(F, T, np.linalg.norm(f_A, axis=-1), np.linalg.norm(m_A, axis=-1),
                        pa.p_W, pb.p_W, np.linalg.norm(gap_A, axis=-1) * on[..., 0],
                        np.sum(f_A * gapdot_A, axis=-1) + np.sum(m_A * w_rel_A, axis=-1),
                        np.linalg.norm(theta, axis=-1) * on[..., 0])
