"""Compiled clearance of one sample (``core.clearance.evaluate``), the same formulas row by row."""

from __future__ import annotations

import math

import numpy as np

from core.fused import header
from core.fused.cache import njit
from core.fused.kin import P_CG, W_R
from core.fused.vec import JIT, SMALL, add, at, dot, mul_t, norm, scale, sub

KINDS = ("ps", "pc", "pt", "cc")
_POINTS = {"ps": ("p", "a"), "pc": ("p", "a", "b"), "pt": ("p", "a", "b"), "cc": ("a1", "b1", "a2", "b2")}
_RADII = {"ps": ("r", "pr"), "pc": ("r", "pr"), "pt": ("r", "pr"), "cc": ("r1", "r2")}


def _present(model):
    cm = model.clearance
    return [(ki, name, cm.rows[name]) for ki, name in enumerate(KINDS) if len(cm.rows.get(name, ()))]


def _points(model, params, d):
    """Per row four points ``(B, R, 4, 3)``: a tube's unit axis in its free fourth slot (no root
    per point and step), zeros in unused slots. When the geometry is one sample's broadcast
    (not dispersed), so is this: 16 ms of a 4096-sample chunk's parameter rows otherwise."""
    arrays = [params[f"cl_{name}_{n}"] for _, name, _ in _present(model) for n in _POINTS[name]]
    B = len(params["body_mass"])
    if B > 1 and arrays and all(a.strides[0] == 0 for a in arrays):
        one = _points(model, params.take(np.zeros(1, int)), d)
        return np.broadcast_to(one, (B,) + one.shape[1:])
    out = []
    for _, name, _ in _present(model):
        p4 = np.stack([params[f"cl_{name}_{n}"] for n in _POINTS[name]], axis=2)
        if name == "pt":
            ab = p4[:, :, 2] - p4[:, :, 1]
            p4 = np.concatenate((p4, (ab / np.linalg.norm(ab, axis=-1, keepdims=True))[:, :, None]), axis=2)
        out.append(np.concatenate((p4, np.zeros(p4.shape[:2] + (4 - p4.shape[2], 3))), axis=2))
    return np.concatenate(out, axis=1) if out else np.zeros((len(params["body_mass"]), 0))


def _radii(model, params, d):
    out = [np.stack([params[f"cl_{name}_{n}"] for n in _RADII[name]], axis=2) for _, name, _ in _present(model)]
    return np.concatenate(out, axis=1) if out else np.zeros((len(params["body_mass"]), 0))


def _side(model, params, d):
    B = len(params["body_mass"])
    out = [params[f"cl_{name}_side"] if name == "pt" else np.ones((B, len(rows))) for _, name, rows in _present(model)]
    return np.concatenate(out, axis=1) if out else np.zeros((B, 0))


def _rows(column):
    def get(model, d, at):
        out = []
        for ki, name, rows in _present(model):
            bodies = model.clearance.bodies[name]
            out += {"kind": [ki] * len(rows), "pair": list(rows), "b1": list(bodies[:, 0]),
                    "b2": list(bodies[:, 1])}[column]
        return out
    return get


N_PAIR = header.count("clearance", "N_PAIR", lambda model, d: d.C)
N_CL_ROW = header.count("clearance", "N_CL_ROW", lambda model, d: d.R)
P_CL_POINTS = header.param("clearance", "clearance_points", ("R", 4, 3), "m", get=_points)
P_CL_RADII = header.param("clearance", "clearance_radii", ("R", 2), "m", get=_radii)
P_CL_SIDE = header.param("clearance", "clearance_side", ("R",), "+-1", get=_side)
S_CL_KIND = header.topology("clearance", "clearance_kind", get=_rows("kind"))
S_CL_PAIR = header.topology("clearance", "clearance_pair", get=_rows("pair"))
S_CL_B1 = header.topology("clearance", "clearance_body_1", get=_rows("b1"))
S_CL_B2 = header.topology("clearance", "clearance_body_2", get=_rows("b2"))


@njit(**SMALL)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@njit(**SMALL)
def point_segment(p, a, b):
    ab = sub(b, a)
    t = _clip(dot(sub(p, a), ab) / max(dot(ab, ab), 1e-300), 0.0, 1.0)
    return norm(sub(sub(p, a), scale(t, ab)))


@njit(**SMALL)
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
    d = norm(sub(add(p1, scale(s, d1)), add(p2, scale(t, d2))))
    if not denom > 1e-12 * a * e:      # nearly parallel: the ends too (core.clearance.segment_segment)
        d = min(d, point_segment(p1, p2, q2), point_segment(q1, p2, q2),
                point_segment(p2, p1, q1), point_segment(q2, p1, q1))
    return d


@njit(**SMALL)
def point_tube(p, a, b, u, radius, side):
    """The tube from a to b with the unit axis u."""
    length = dot(sub(b, a), u)
    xi = dot(sub(p, a), u)
    rho = norm(sub(sub(p, a), scale(xi, u)))
    if 0.0 <= xi <= length:
        return side * (radius - rho)
    return math.hypot(xi - _clip(xi, 0.0, length), rho - radius)


@njit(**SMALL)
def relative(y, p, st, w, n1, n2):
    """``(R, t)`` taking body n1's stack coordinates to body n2's: ``x2 = R x1 + t``, R row-major."""
    r1, r2 = st[W_R] + 9 * n1, st[W_R] + 9 * n2
    R = (w[r2] * w[r1] + w[r2 + 3] * w[r1 + 3] + w[r2 + 6] * w[r1 + 6],
         w[r2] * w[r1 + 1] + w[r2 + 3] * w[r1 + 4] + w[r2 + 6] * w[r1 + 7],
         w[r2] * w[r1 + 2] + w[r2 + 3] * w[r1 + 5] + w[r2 + 6] * w[r1 + 8],
         w[r2 + 1] * w[r1] + w[r2 + 4] * w[r1 + 3] + w[r2 + 7] * w[r1 + 6],
         w[r2 + 1] * w[r1 + 1] + w[r2 + 4] * w[r1 + 4] + w[r2 + 7] * w[r1 + 7],
         w[r2 + 1] * w[r1 + 2] + w[r2 + 4] * w[r1 + 5] + w[r2 + 7] * w[r1 + 8],
         w[r2 + 2] * w[r1] + w[r2 + 5] * w[r1 + 3] + w[r2 + 8] * w[r1 + 6],
         w[r2 + 2] * w[r1 + 1] + w[r2 + 5] * w[r1 + 4] + w[r2 + 8] * w[r1 + 7],
         w[r2 + 2] * w[r1 + 2] + w[r2 + 5] * w[r1 + 5] + w[r2 + 8] * w[r1 + 8])
    d = mul_t(w, r2, (y[n1, 0] - y[n2, 0], y[n1, 1] - y[n2, 1], y[n1, 2] - y[n2, 2]))
    c1, c2 = at(p, st[P_CG] + 3 * n1), at(p, st[P_CG] + 3 * n2)
    Rc1 = _apply(R, c1)
    return R, (d[0] - Rc1[0] + c2[0], d[1] - Rc1[1] + c2[1], d[2] - Rc1[2] + c2[2])


@njit(**SMALL)
def _apply(R, v):
    return (R[0] * v[0] + R[1] * v[1] + R[2] * v[2], R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
            R[6] * v[0] + R[7] * v[1] + R[8] * v[2])


@njit(**SMALL)
def _row(p, st, i, R, t):
    """Distance of row i, with ``(R, t)`` its bodies' ``relative`` transform."""
    kind = st[st[S_CL_KIND] + i]
    q = st[P_CL_POINTS] + 12 * i
    r1, r2 = p[st[P_CL_RADII] + 2 * i], p[st[P_CL_RADII] + 2 * i + 1]
    pt = add(_apply(R, at(p, q)), t)
    if kind == 3:
        return segment_segment(pt, add(_apply(R, at(p, q + 3)), t), at(p, q + 6), at(p, q + 9)) - r1 - r2
    if kind == 0:
        return norm(sub(pt, at(p, q + 3))) - r1 - r2
    if kind == 1:
        return point_segment(pt, at(p, q + 3), at(p, q + 6)) - r1 - r2
    return point_tube(pt, at(p, q + 3), at(p, q + 6), at(p, q + 9), r1, p[st[P_CL_SIDE] + i]) - r2


@njit(**JIT)
def evaluate(y, p, st, w, out, rows):
    """Clearance of every pair into ``out (P,)``, and each row's distance into ``rows (R,)`` unless
    it is empty; needs the rotation matrices of ``w``.

    Distances are frame-invariant, so each row is evaluated in the second body's stack
    coordinates, where that body's points are the constants of the scenario: one transform per
    point of the first body, with the relative transform formed once per run of rows of the
    same two bodies.
    """
    for i in range(out.shape[0]):
        out[i] = math.inf
    prev1, prev2 = -1, -1
    R, t = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    for i in range(st[N_CL_ROW]):
        n1, n2 = st[st[S_CL_B1] + i], st[st[S_CL_B2] + i]
        if n1 != prev1 or n2 != prev2:
            R, t = relative(y, p, st, w, n1, n2)
            prev1, prev2 = n1, n2
        d = _row(p, st, i, R, t)
        if rows.shape[0]:
            rows[i] = d
        pair = st[st[S_CL_PAIR] + i]
        if d < out[pair]:
            out[pair] = d


@njit(**JIT)
def row(y, p, st, w, i):
    """Distance of row i."""
    R, t = relative(y, p, st, w, st[st[S_CL_B1] + i], st[st[S_CL_B2] + i])
    return _row(p, st, i, R, t)
