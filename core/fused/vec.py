"""3-vector algebra on tuples and on flat buffers, for the compiled kernel.

Tuples of floats stay in registers inside numba functions, so the kernel's inner loops allocate
nothing and create no array views. ``at(a, i)`` reads the 3-vector at address i of a flat
array; a 3x3 matrix at address i is row-major.
"""

from __future__ import annotations

import math
from typing import Any

from core.fused.cache import njit

# No reference counting inside the kernel (``_nrt=False``): its functions only read and write
# buffers that ``stepper.run`` allocates and holds, and the atomic counter updates on every array
# passed were measured at more than half of the kernel's time. Fused multiply-adds (LLVM's
# ``contract``, the only fast-math flag: NaN and infinity tests and the order of sums stay IEEE's)
# made the rk4 kernel 7-8 % faster and change results by rounding only (a few 1e-13 relative on
# dispersed kick-offs); reassociation and reciprocals added nothing more.
JIT: dict[str, Any] = dict(cache=True, nogil=True, error_model="numpy", _nrt=False, fastmath={"contract"})
ALLOCATING: dict[str, Any] = dict(cache=True, nogil=True, error_model="numpy")
SMALL = dict(JIT, inline="always")


@njit(**SMALL)
def at(a, i):
    return (a[i], a[i + 1], a[i + 2])


@njit(**SMALL)
def store(a, i, v):
    a[i], a[i + 1], a[i + 2] = v[0], v[1], v[2]


@njit(**SMALL)
def add_to(a, i, v, s=1.0):
    a[i] += s * v[0]
    a[i + 1] += s * v[1]
    a[i + 2] += s * v[2]


@njit(**SMALL)
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**SMALL)
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**SMALL)
def scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


@njit(**SMALL)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**SMALL)
def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit(**SMALL)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**SMALL)
def mul(M, i, v):
    """``R @ v`` for the row-major 3x3 ``R`` at address i of ``M``."""
    return (M[i] * v[0] + M[i + 1] * v[1] + M[i + 2] * v[2],
            M[i + 3] * v[0] + M[i + 4] * v[1] + M[i + 5] * v[2],
            M[i + 6] * v[0] + M[i + 7] * v[1] + M[i + 8] * v[2])


@njit(**SMALL)
def mul_t(M, i, v):
    """``R.T @ v`` for the row-major 3x3 ``R`` at address i of ``M``."""
    return (M[i] * v[0] + M[i + 3] * v[1] + M[i + 6] * v[2],
            M[i + 1] * v[0] + M[i + 4] * v[1] + M[i + 7] * v[2],
            M[i + 2] * v[0] + M[i + 5] * v[1] + M[i + 8] * v[2])


@njit(**SMALL)
def quat_to_matrix(y, n, M, i):
    """Rotation matrix of body n's quaternion in the state ``y (N, 13)``, written row-major at
    address i of ``M`` (the formula of ``core.quaternion.to_matrix``)."""
    w, x, yy_, z = y[n, 6], y[n, 7], y[n, 8], y[n, 9]
    xx, yy, zz = x * x, yy_ * yy_, z * z
    xy, xz, yz = x * yy_, x * z, yy_ * z
    wx, wy, wz = w * x, w * yy_, w * z
    M[i], M[i + 1], M[i + 2] = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)
    M[i + 3], M[i + 4], M[i + 5] = 2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)
    M[i + 6], M[i + 7], M[i + 8] = 2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)


@njit(**SMALL)
def segment(x, a, i, K):
    """Index of ``core.tables.interp``'s segment of ``x`` in the breakpoints ``a[i:i+K]``."""
    k0 = 0
    for k in range(1, K - 1):
        if a[i + k] <= x:
            k0 += 1
    return k0


@njit(**SMALL)
def interp(x, a, i, j, K):
    """``core.tables.interp`` for one element: breakpoints ``a[i:i+K]``, values ``a[j:j+K]``."""
    k0 = segment(x, a, i, K)
    x0, x1 = a[i + k0], a[i + k0 + 1]
    w = min(max((x - x0) / (x1 - x0), 0.0), 1.0)
    return a[j + k0] + w * (a[j + k0 + 1] - a[j + k0])


@njit(**SMALL)
def profile(x, a, i, j, c, K):
    """``core.tables.profile`` for one element: value, rate and integral from 0, the breakpoints
    at ``a[i:i+K]``, the values at ``a[j:j+K]``, their ``cumulative`` at ``a[c:c+K]``."""
    k0 = segment(x, a, i, K)
    x0, x1 = a[i + k0], a[i + k0 + 1]
    f0, f1 = a[j + k0], a[j + k0 + 1]
    k = (f1 - f0) / (x1 - x0)
    s = min(max(x, x0), x1) - x0
    integral = a[c + k0] + s * (f0 + 0.5 * k * s) + f1 * max(x - x1, 0.0) + f0 * min(x - x0, 0.0)
    return f0 + k * s, (k if x0 <= x < x1 else 0.0), integral


@njit(**SMALL)
def relative_quaternion(y, a, b):
    """``q_a^-1 q_b`` for bodies a, b of the state ``y (N, 13)`` (``core.quaternion.multiply``
    of ``conjugate(q_a)`` and ``q_b``), as (w, x, y, z)."""
    pw, px, py, pz = y[a, 6], -y[a, 7], -y[a, 8], -y[a, 9]
    qw, qx, qy, qz = y[b, 6], y[b, 7], y[b, 8], y[b, 9]
    return (pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw)


@njit(**SMALL)
def relative_rotation_vector(y, a, b):
    """Rotation vector of ``q_a^-1 q_b`` (``core.quaternion.rotation_vector``)."""
    w, vx, vy, vz = relative_quaternion(y, a, b)
    v = (vx, vy, vz)
    if w < 0.0:
        w, v = -w, scale(-1.0, v)
    s = norm(v)
    ang = 2.0 * math.atan2(s, w)
    return scale(ang / s if s > 1e-8 else 2.0 + s * s / 3.0, v)
