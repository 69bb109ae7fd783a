"""Body kinematics shared by every force element and constraint in one derivative evaluation.

State layout, ``y (B, N, 13)``: CG position ``r_W`` (0:3) and velocity ``v_W`` (3:6) in the
inertial frame, attitude quaternion ``q_WB`` (6:10, scalar first), body rates ``w_B`` (10:13).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core import quaternion as quat
from core.vector import cross

POS, VEL, QUAT, RATE = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13)
STATE_SIZE = 13


class Kinematics(NamedTuple):
    """Per-body quantities of one state, all ``(B, N, ...)``."""

    r_W: np.ndarray      # (B, N, 3) CG positions
    v_W: np.ndarray      # (B, N, 3) CG velocities
    q_WB: np.ndarray     # (B, N, 4)
    R_WB: np.ndarray     # (B, N, 3, 3)
    w_B: np.ndarray      # (B, N, 3) body rates, body frame
    w_W: np.ndarray      # (B, N, 3) body rates, inertial frame


def kinematics(y: np.ndarray) -> Kinematics:
    """Unpack a state ``y (B, N, 13)``."""
    q = y[..., QUAT]
    R = quat.to_matrix(q)
    w_B = y[..., RATE]
    w_W = np.einsum("bnij,bnj->bni", R, w_B)
    return Kinematics(y[..., POS], y[..., VEL], q, R, w_B, w_W)


class Points(NamedTuple):
    """Body-fixed points seen in the inertial frame, all ``(B, E, 3)``."""

    p_W: np.ndarray      # positions
    v_W: np.ndarray      # velocities
    arm_W: np.ndarray    # from the body's CG to the point


def rotate_fixed(R_WB: np.ndarray, body: np.ndarray, v_B: np.ndarray) -> np.ndarray:
    """Body-frame vectors ``v_B (B, E, 3)`` of elements on bodies ``body (E,)``, inertial ``(B, E, 3)``.

    One stacked matmul per body rather than an einsum over a gathered ``(B, E, 3, 3)``: the
    gather and einsum's small-matrix loop cost 2-3x more.
    """
    out = np.empty_like(v_B)
    for n in np.unique(body):
        rows = np.flatnonzero(body == n)
        out[:, rows] = v_B[:, rows] @ np.swapaxes(R_WB[:, n], -1, -2)
    return out


def points(kin: Kinematics, body: np.ndarray, p_stack: np.ndarray, cg: np.ndarray) -> Points:
    """Inertial position and velocity of body-fixed points.

    Parameters
    ----------
    kin : kinematics of the state.
    body : (E,) int, the body each point is fixed in.
    p_stack : (B, E, 3), the points in stack coordinates at t = 0 (= body coordinates).
    cg : (B, N, 3), the CGs in stack coordinates.
    """
    arm_B = p_stack - cg[:, body]
    arm_W = rotate_fixed(kin.R_WB, body, arm_B)
    p_W = kin.r_W[:, body] + arm_W
    v_W = kin.v_W[:, body] + cross(kin.w_W[:, body], arm_W)
    return Points(p_W, v_W, arm_W)


def body_axes(kin: Kinematics, body: np.ndarray, axes_stack: np.ndarray) -> np.ndarray:
    """Body-fixed directions ``axes_stack (B, E, 3[, K])`` in the inertial frame."""
    return np.einsum("beij,bej...->bei...", kin.R_WB[:, body], axes_stack)


def incidence(body: np.ndarray, n_body: int) -> np.ndarray:
    """``(E, N)`` matrix with a 1 where element e acts on body n."""
    inc = np.zeros((len(body), n_body))
    inc[np.arange(len(body)), body] = 1.0
    return inc


def scatter(inc: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Sum per-element vectors ``x (B, E, 3)`` onto bodies: ``(B, N, 3)``."""
    return np.matmul(inc.T, x)


def inertial(y: np.ndarray, t: np.ndarray, origin: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """States ``(B, N, 13)`` of the engines' frame made inertial.

    The engines integrate positions relative to a point ``origin (B, 3) + velocity (B, 3) t`` and
    velocities relative to ``velocity``, the stack's initial velocity; after every step the origin
    moves to the bodies' centre of mass (``recentre``). In orbit an absolute position of 1e7 m
    rounds to 2e-9 m, and a weld's drift was that rounding; relative to the stack the
    positions stay metres. The rounding of the origin itself is common to every body: it moves
    no body relative to another, and gravity and aerodynamics, evaluated at the absolute
    position, vary over it by 1e-15 of themselves."""
    out = y.copy()
    out[..., POS] += (origin + velocity * t[:, None])[:, None]
    out[..., VEL] += velocity[:, None]
    return out


def recentre(y: np.ndarray, origin: np.ndarray, mass: np.ndarray) -> None:
    """Move the origin ``(B, 3)`` of states ``y (B, N, 13)`` to their centre of mass, in place: a
    translation of the positions only, which changes no derivative, load or event."""
    X = np.einsum("bn,bni->bi", mass, y[..., POS]) / mass.sum(axis=-1, keepdims=True)
    origin += X
    y[..., POS] -= X[:, None]


def initial_state(
    cg: np.ndarray, position: np.ndarray, velocity: np.ndarray, q_stack: np.ndarray,
    w_stack: np.ndarray, pose: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """State ``(B, N, 13)`` of a stack moving rigidly at t = 0.

    ``cg (B, N, 3)`` stack coordinates; ``position``, ``velocity`` (B, 3) inertial, of the stack
    origin; ``q_stack (B, 4)``; ``w_stack (B, 3)`` stack-frame rates. ``pose``, the bodies' maps
    of nominal stack coordinates (``core.misalignment.poses``: quaternions ``(B, N, 4)``,
    translations ``(B, N, 3)``), places misaligned bodies; by default every body is where its
    coordinates say.
    """
    B, N, _ = cg.shape
    R = quat.to_matrix(q_stack)                              # (B, 3, 3)
    q_b, t_b = pose if pose is not None else (np.tile([1.0, 0.0, 0.0, 0.0], (B, N, 1)), np.zeros((B, N, 3)))
    arm_W = np.einsum("bij,bnj->bni", R, quat.rotate(q_b, cg) + t_b)
    w_W = np.einsum("bij,bj->bi", R, w_stack)
    y = np.empty((B, N, STATE_SIZE))
    y[..., POS] = position[:, None, :] + arm_W
    y[..., VEL] = velocity[:, None, :] + cross(w_W[:, None, :], arm_W)
    y[..., QUAT] = quat.multiply(q_stack[:, None, :], q_b)
    # the same inertial rate in each body's axes
    y[..., RATE] = quat.rotate(quat.conjugate(q_b), np.broadcast_to(w_stack[:, None, :], (B, N, 3)))
    return y
