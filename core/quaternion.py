"""Batched unit quaternions.

Order: scalar first, ``q = [w, x, y, z]``, shape ``(..., 4)``. A quaternion ``q_WB`` rotates
body-frame components into inertial components: ``v_W = rotate(q_WB, v_B)``. Every function
broadcasts over the leading axes, so one sample and a million look the same.
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def multiply(p: Array, q: Array) -> Array:
    """Hamilton product ``p * q``, shapes ``(..., 4)``."""
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        (
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ),
        axis=-1,
    )


def conjugate(q: Array) -> Array:
    """Inverse of a unit quaternion, ``(..., 4)``."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def normalize(q: Array) -> Array:
    """Project onto the unit sphere, ``(..., 4)``."""
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def to_matrix(q: Array) -> Array:
    """Rotation matrices ``R`` with ``v_W = R @ v_B``, ``(..., 4) -> (..., 3, 3)``."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.stack(
        (
            1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
            2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
            2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy),
        ),
        axis=-1,
    )
    return m.reshape(q.shape[:-1] + (3, 3))


def rotate(q: Array, v: Array) -> Array:
    """Rotate body components into the inertial frame, ``(..., 4), (..., 3) -> (..., 3)``."""
    return np.einsum("...ij,...j->...i", to_matrix(q), v)


def derivative(q: Array, w_B: Array) -> Array:
    """Kinematic rate ``dq/dt = q * [0, w_B] / 2`` for body-frame rates ``w_B (..., 3)``."""
    zero = np.zeros(w_B.shape[:-1] + (1,))
    return 0.5 * multiply(q, np.concatenate((zero, w_B), axis=-1))


def from_euler321(roll: Array, pitch: Array, yaw: Array) -> Array:
    """Quaternion of the 3-2-1 sequence (yaw about z, pitch about y, roll about x), radians."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.stack(
        (
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ),
        axis=-1,
    )


def to_euler321(q: Array) -> Array:
    """3-2-1 angles ``[roll, pitch, yaw]`` in radians, ``(..., 4) -> (..., 3)``."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack((roll, pitch, yaw), axis=-1)


def angle(q: Array) -> Array:
    """Rotation angle in ``[0, pi]`` radians, ``(..., 4) -> (...)``."""
    vec = np.linalg.norm(q[..., 1:], axis=-1)
    return 2.0 * np.arctan2(vec, np.abs(q[..., 0]))


def rotation_vector(q: Array) -> Array:
    """Axis times angle (shortest rotation), ``(..., 4) -> (..., 3)``."""
    q = np.where(q[..., :1] < 0.0, -q, q)
    vec = q[..., 1:]
    s = np.linalg.norm(vec, axis=-1)
    ang = 2.0 * np.arctan2(s, q[..., 0])
    # ang / s -> 2 as s -> 0; the series keeps small rotations exact to rounding.
    scale = np.where(s > 1e-8, ang / np.where(s > 1e-8, s, 1.0), 2.0 + s * s / 3.0)
    return vec * scale[..., None]


def from_rotation_vector(v: Array) -> Array:
    """The rotation of axis ``v / |v|`` by ``|v|`` radians, ``(..., 3) -> (..., 4)``; the inverse
    of :func:`rotation_vector`."""
    ang = np.linalg.norm(v, axis=-1)
    # sin(a/2)/a -> 1/2 as a -> 0: the series keeps small rotations exact to rounding
    s = np.where(ang > 1e-8, np.sin(0.5 * ang) / np.where(ang > 1e-8, ang, 1.0), 0.5 - ang * ang / 48.0)
    return np.concatenate((np.cos(0.5 * ang)[..., None], v * s[..., None]), axis=-1)
