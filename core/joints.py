"""Joint constraint rows of the CFE method.

Every joint has six candidate rows, three translational and three rotational, of which its type
blocks some (static mask) while it is engaged (per-sample mask). For a joint between bodies A
and B with joint frame axes ``e_k`` fixed in A (and B's copy of them fixed in B), and the joint
point fixed in A (``P_A``) and B's copy fixed in B (``P_B``), ``d = P_B - P_A`` (the copies
coincide at t = 0; they differ in B's coordinates for a misaligned joint, ``core.misalignment``):

- translational row k:  g = e_k . d
  Its Jacobian puts the constraint force on B at P_B and its reaction on A at P_B too, so the
  pair conserves linear and angular momentum.
- rotational row (i, j): g = a_i . b_j  (A's axis i, B's axis j), Jacobian ``n = b_j x a_i``
  on the inertial angular velocities.

Generalised velocities are ``u = [v_W, w_W]`` per body; ``bias`` is ``dJ/dt u``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core.bodies import Kinematics, points
from core.model import Model
from core.vector import cross


class Rows(NamedTuple):
    """Constraint rows of all joints, row axis ``6`` = 3 translational + 3 rotational."""

    J_A: np.ndarray        # (B, L, 6, 6)  d(gdot)/d(u_A), u = [v_W, w_W]
    J_B: np.ndarray        # (B, L, 6, 6)
    bias: np.ndarray       # (B, L, 6)     dJ/dt u
    g: np.ndarray          # (B, L, 6)     position-level violation
    gdot: np.ndarray       # (B, L, 6)
    axes: np.ndarray       # (B, L, 6, 3)  direction of each row's force (0:3) or torque (3:6)
    travel: np.ndarray     # (B, L) m, along joint x fixed in A (a custom joint's first free translation)
    angle: np.ndarray      # (B, L) rad, about joint x (hinge)
    P_B: np.ndarray        # (B, L, 3) joint point fixed in B
    P_A: np.ndarray        # (B, L, 3) joint point fixed in A


def static_row_mask(model: Model) -> np.ndarray:
    """``(L, 6)`` bool: rows blocked by each joint's type."""
    return np.concatenate((model.joint_trans_blocked, model.joint_rot_used), axis=1)


def rows(kin: Kinematics, model: Model, params: dict) -> Rows:
    """Constraint rows of every joint for the state ``kin`` (see module docstring)."""
    a, b = model.joint_body_a, model.joint_body_b
    loc = params["joint_location"]                     # (B, L, 3)
    frame = params["joint_frame"]                      # (B, L, 3, 3), columns = axes
    cg = params["body_cg"]
    pa = points(kin, a, loc, cg)
    # B's copies of the point and the axes (core.misalignment: A's unless misaligned)
    pb = points(kin, b, params["joint_location_b"], cg)
    # Row k of E_A is joint axis k fixed in A, in the inertial frame: (B, L, 3, 3).
    E_A = np.einsum("blij,bljk->blki", kin.R_WB[:, a], frame)
    E_B = np.einsum("blij,bljk->blki", kin.R_WB[:, b], params["joint_frame_b"])
    wA = kin.w_W[:, a][:, :, None, :]                  # (B, L, 1, 3)
    wB = kin.w_W[:, b][:, :, None, :]
    d = (pb.p_W - pa.p_W)[:, :, None, :]
    delta = (pb.v_W - pa.v_W)[:, :, None, :]
    rhoB = pb.arm_W[:, :, None, :]
    rhoA_d = pa.arm_W[:, :, None, :] + d               # from A's CG to P_B

    # translational rows, e = E_A
    e = E_A
    wA_e = cross(wA, e)
    g_t = np.sum(e * d, axis=-1)
    gdot_t = np.sum(e * delta, axis=-1) + np.sum(wA_e * d, axis=-1)
    centripetal = cross(wB, cross(wB, rhoB)) - cross(wA, cross(wA, pa.arm_W[:, :, None, :]))
    bias_t = (2.0 * np.sum(wA_e * delta, axis=-1) + np.sum(e * centripetal, axis=-1)
              + np.sum(cross(wA, wA_e) * d, axis=-1))

    # rotational rows, a_i fixed in A and b_j fixed in B
    ia = model.joint_rot_rows[None, :, :, 0, None]
    ib = model.joint_rot_rows[None, :, :, 1, None]
    ai = np.take_along_axis(E_A, ia, axis=2)
    bj = np.take_along_axis(E_B, ib, axis=2)
    n = cross(bj, ai)
    g_r = np.sum(ai * bj, axis=-1)
    w_rel = wB - wA
    gdot_r = np.sum(w_rel * n, axis=-1)
    ndot = cross(cross(wB, bj), ai) + cross(bj, cross(wA, ai))
    bias_r = np.sum(w_rel * ndot, axis=-1)

    B, L = loc.shape[:2]
    J_A = np.zeros((B, L, 6, 6))
    J_B = np.zeros((B, L, 6, 6))
    J_B[:, :, :3, :3] = e
    J_B[:, :, :3, 3:] = cross(rhoB, e)
    J_A[:, :, :3, :3] = -e
    J_A[:, :, :3, 3:] = -cross(rhoA_d, e)
    J_B[:, :, 3:, 3:] = n
    J_A[:, :, 3:, 3:] = -n

    # along joint x, or a custom joint's first free translation (Model.joint_travel_axis)
    axis = np.take_along_axis(E_A, model.joint_travel_axis[None, :, None, None], axis=2)[:, :, 0]
    travel = np.sum(axis * d[:, :, 0], axis=-1)
    # hinge angle: B's y axis seen in A's (y, z) plane, right-handed about x
    angle = np.arctan2(np.sum(E_A[:, :, 2] * E_B[:, :, 1], axis=-1),
                       np.sum(E_A[:, :, 1] * E_B[:, :, 1], axis=-1))
    return Rows(
        J_A, J_B,
        np.concatenate((bias_t, bias_r), axis=-1),
        np.concatenate((g_t, g_r), axis=-1),
        np.concatenate((gdot_t, gdot_r), axis=-1),
        np.concatenate((e, n), axis=2),
        travel, angle, pb.p_W, pa.p_W,
    )
