"""Joint misalignment at t = 0: B's copy of a joint displaced from A's.

A misalignment is the pose of B's copy of the joint frame relative to A's copy at t = 0: an offset
``delta`` (m) and a rotation vector ``theta`` (rad), both in the joint frame ``F`` about the joint
point ``P``. It is a rigid map of nominal stack coordinates,

    M(x) = P + F delta + R_M (x - P),      R_M = F Rot(theta) F^T,

applied to the bodies the joint moves (:func:`moved`): B and what is joined to B beyond this joint.
Each body's t = 0 pose is then ``T_b``, the composition of the maps of the joints that move it,
outermost first, and a body's own coordinates stay its nominal stack coordinates, so its cg,
attachments and geometry move with it. Every joint's copy fixed in B is the point and axes that
coincide with A's copy at t = 0,

    P_B = T_B^-1 T_A (P),      F_B = R_B^T R_A F,

which is ``P`` and ``F`` for a joint whose two bodies move together, and ``M^-1`` of them for the
misaligned joint: every joint holds the relative pose it has at t = 0, its drift, travel and angle
start at zero, and the element contract (``core.joints``, ``core.fused.constraints``) reads the two
copies and nothing else of this module. Force elements have no second copy: a spring or bushing
across the joint sees the misalignment as the deflection it is.
"""

from __future__ import annotations

import numpy as np

from core import quaternion as quat
from core.model import Model, Params


def moved(n_body: int, body_a: np.ndarray, body_b: np.ndarray, fixed: np.ndarray,
          misaligned: np.ndarray) -> np.ndarray:
    """``(L, N)`` bool: the bodies each misaligned joint moves.

    B and every body joined to B by the other joints, unless those lead back to A (a closed
    loop) or reach the ground: then B alone, and the loop's other joints hold the relative pose
    this gives them. A joint without misalignment moves nothing."""
    L = len(body_a)
    out = np.zeros((L, n_body), bool)
    for j in np.flatnonzero(misaligned):
        seen, todo = {int(body_b[j])}, [int(body_b[j])]
        while todo:
            n = todo.pop()
            for k in range(L):
                if k != j and n in (body_a[k], body_b[k]):
                    other = int(body_b[k] if body_a[k] == n else body_a[k])
                    if other not in seen:
                        seen.add(other)
                        todo.append(other)
        if int(body_a[j]) in seen or any(fixed[n] for n in seen):
            seen = {int(body_b[j])}
        out[j, sorted(seen)] = True
    return out


def unnested(moves: np.ndarray) -> list[tuple[int, int]]:
    """Pairs of joints whose moved sets overlap without one holding the other: their order of
    composition would change the relative poses (two misalignments pointing at each other)."""
    out = []
    for i in range(len(moves)):
        for k in range(i + 1, len(moves)):
            both = moves[i] & moves[k]
            if both.any() and not (np.array_equal(both, moves[i]) or np.array_equal(both, moves[k])):
                out.append((i, k))
    return out


def poses(model: Model, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """Each body's t = 0 map ``T_b(x) = R_b x + t_b`` of nominal stack coordinates: the
    rotations as quaternions ``(B, N, 4)`` and the translations ``(B, N, 3)``."""
    B, N = params["body_mass"].shape
    q = np.zeros((B, N, 4))
    q[..., 0] = 1.0
    t = np.zeros((B, N, 3))
    moves = model.joint_moves
    for j in np.argsort(-moves.sum(axis=1), kind="stable"):      # outermost first
        if not moves[j].any():
            continue
        F = params["joint_frame"][:, j]                                          # (B, 3, 3)
        P = params["joint_location"][:, j]
        q_M = quat.from_rotation_vector(np.einsum("bij,bj->bi", F, params["joint_misalignment_rotation"][:, j]))
        t_M = P + np.einsum("bij,bj->bi", F, params["joint_misalignment_offset"][:, j]) - quat.rotate(q_M, P)
        n = moves[j]
        t[:, n] += quat.rotate(q[:, n], np.broadcast_to(t_M[:, None], t[:, n].shape))  # T <- T o M
        q[:, n] = quat.multiply(q[:, n], np.broadcast_to(q_M[:, None], q[:, n].shape))
    return q, t


def copies(model: Model, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """Every joint's copy fixed in B: its point ``(B, L, 3)`` and frame ``(B, L, 3, 3)``
    (columns the axes), in B's coordinates (module docstring)."""
    q, t = poses(model, params)
    a, b = model.joint_body_a, model.joint_body_b
    world = quat.rotate(q[:, a], params["joint_location"]) + t[:, a]           # T_A(P)
    q_BA = quat.multiply(quat.conjugate(q[:, b]), q[:, a])                      # R_B^T R_A
    loc_b = quat.rotate(quat.conjugate(q[:, b]), world - t[:, b])
    frame_b = quat.to_matrix(q_BA) @ params["joint_frame"]
    return loc_b, frame_b
