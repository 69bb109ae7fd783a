"""Compiled clearance of one sample (``core.clearance.evaluate``), the same formulas row by row."""

from __future__ import annotations

import math

from numba import njit

from core.fused.kin import position
from core.fused.layout import N_CL_ROW, P_CL_POINTS, P_CL_RADII, P_CL_SIDE, S_CL_B1, S_CL_B2, S_CL_KIND, S_CL_PAIR
from core.fused.vec import JIT, add, at, dot, norm, scale, sub


@njit(**JIT)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@njit(**JIT)
def point_segment(p, a, b):
    ab = sub(b, a)
    t = _clip(dot(sub(p, a), ab) / max(dot(ab, ab), 1e-300), 0.0, 1.0)
    return norm(sub(sub(p, a), scale(t, ab)))


@njit(**JIT)
def segment_segment(p1, q1, p2, q2):
    """Ericson 5.1.9, with the branches of ``core.clearance.segment_segment``."""
    d1, d2, r = sub(q1, p1), sub(q2, p2), sub(p1, p2)
    a, e, f = dot(d1, d1), dot(d2, d2), dot(d2, r)
    c, b = dot(d1, r), dot(d1, d2)
    tiny = 1e-300
    denom = a * e - b * b
    s = _clip((b * f - c * e) / max(denom, tiny), 0.0, 1.0) if denom > 1e-12 * a * e else 0.0
    t = (b * s + f) / max(e, tiny)
    if t < 0.0:
        s = _clip(-c / max(a, tiny), 0.0, 1.0)
    elif t > 1.0:
        s = _clip((b - c) / max(a, tiny), 0.0, 1.0)
    t = _clip(t, 0.0, 1.0)
    point1, point2 = a <= 1e-24, e <= 1e-24
    if point1:
        s = 0.0
    elif point2:
        s = _clip(-c / max(a, tiny), 0.0, 1.0)
    if point2:
        t = 0.0
    elif point1:
        t = _clip(f / max(e, tiny), 0.0, 1.0)
    return norm(sub(add(p1, scale(s, d1)), add(p2, scale(t, d2))))


@njit(**JIT)
def point_tube(p, a, b, radius, side):
    ab = sub(b, a)
    length = norm(ab)
    u = scale(1.0 / length, ab)
    xi = dot(sub(p, a), u)
    rho = norm(sub(sub(p, a), scale(xi, u)))
    if 0.0 <= xi <= length:
        return side * (radius - rho)
    return math.hypot(xi - _clip(xi, 0.0, length), rho - radius)


@njit(**JIT)
def evaluate(y, p, st, w, out):
    """Clearance of every pair into ``out (P,)``; needs the rotation matrices of ``w``."""
    for i in range(out.shape[0]):
        out[i] = math.inf
    for i in range(st[N_CL_ROW]):
        kind, n1, n2 = st[st[S_CL_KIND] + i], st[st[S_CL_B1] + i], st[st[S_CL_B2] + i]
        q = st[P_CL_POINTS] + 12 * i
        r1, r2 = p[st[P_CL_RADII] + 2 * i], p[st[P_CL_RADII] + 2 * i + 1]
        if kind == 3:
            d = segment_segment(position(y, p, st, w, n1, at(p, q))[0], position(y, p, st, w, n1, at(p, q + 3))[0],
                                position(y, p, st, w, n2, at(p, q + 6))[0], position(y, p, st, w, n2, at(p, q + 9))[0])
            d -= r1 + r2
        else:
            pt = position(y, p, st, w, n1, at(p, q))[0]
            a = position(y, p, st, w, n2, at(p, q + 3))[0]
            if kind == 0:
                d = norm(sub(pt, a)) - r1 - r2
            elif kind == 1:
                d = point_segment(pt, a, position(y, p, st, w, n2, at(p, q + 6))[0]) - r1 - r2
            else:
                d = point_tube(pt, a, position(y, p, st, w, n2, at(p, q + 6))[0], r1, p[st[P_CL_SIDE] + i]) - r2
        pair = st[st[S_CL_PAIR] + i]
        if d < out[pair]:
            out[pair] = d
