"""Signed surface-to-surface distances between body-fixed geometry, vectorised.

Every pair of geometry items is expanded into primitive rows of one kind (``ps`` point or
sphere against sphere, ``pc`` against capsule, ``pt`` against tube, ``cc`` capsule against
capsule); a pair's clearance is the minimum over its rows. Rings are their points (spheres of
radius 0). A tube is a thin open cylinder wall: the distance is signed positive on the side
where the point was at t = 0 while the point is within the tube's length, and is the distance
to the nearer rim circle once the point is past an end.
"""

from __future__ import annotations

import numpy as np

from core.bodies import Kinematics, rotate_fixed
from core.model import ClearanceModel

# The time of a pair's minimum clearance is the first instant the running minimum drops by more
# than this: a plateau (a rigid phase, a point riding along a wall) then has the time where it
# starts, not the step where rounding happens to be lowest, so both engines report the same time.
MIN_TIME_TIE = 1e-9     # m


def to_world(kin: Kinematics, body: np.ndarray, p_stack: np.ndarray, cg: np.ndarray) -> np.ndarray:
    """Body-fixed points ``p_stack (B, R, 3)`` on bodies ``body (R,)``: inertial ``(B, R, 3)``."""
    arm = p_stack - cg[:, body]
    return kin.r_W[:, body] + rotate_fixed(kin.R_WB, body, arm)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", u, v)


def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to segments ``[a, b]``, all ``(..., 3)`` -> ``(...)``."""
    ab = b - a
    t = np.clip(_dot(p - a, ab) / np.maximum(_dot(ab, ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - a - t[..., None] * ab, axis=-1)


def segment_segment(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance between segments ``[p1, q1]`` and ``[p2, q2]`` (Ericson, Real-Time Collision
    Detection, 5.1.9), ``(..., 3)`` -> ``(...)``."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    tiny = 1e-300
    denom = a * e - b * b
    s = np.where(denom > 1e-12 * a * e, np.clip((b * f - c * e) / np.maximum(denom, tiny), 0.0, 1.0), 0.0)
    t = (b * s + f) / np.maximum(e, tiny)
    # t outside [0, 1]: clamp it and recompute s for that end
    s = np.where(t < 0.0, np.clip(-c / np.maximum(a, tiny), 0.0, 1.0),
                 np.where(t > 1.0, np.clip((b - c) / np.maximum(a, tiny), 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments (points)
    point1, point2 = a <= 1e-24, e <= 1e-24
    s = np.where(point1, 0.0, np.where(point2, np.clip(-c / np.maximum(a, tiny), 0.0, 1.0), s))
    t = np.where(point2, 0.0, np.where(point1, np.clip(f / np.maximum(e, tiny), 0.0, 1.0), t))
    d = np.linalg.norm(p1 + s[..., None] * d1 - p2 - t[..., None] * d2, axis=-1)
    # nearly parallel (the branch above takes s = 0): a pair at an end may be closer. Segments
    # meeting end to end at 2e-9 rad came out 3e-9 m apart (up to length x 1e-6 at the branch's
    # limit); every endpoint's distance is a distance the pair attains, so the minimum is exact
    # where the closest pair has an end, and never below the true distance.
    parallel = ~(denom > 1e-12 * a * e)
    if np.any(parallel):
        ends = np.minimum(np.minimum(point_segment(p1, p2, q2), point_segment(q1, p2, q2)),
                          np.minimum(point_segment(p2, p1, q1), point_segment(q2, p1, q1)))
        d = np.where(parallel, np.minimum(d, ends), d)
    return d


def tube_radial(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Axial coordinate, tube length and radial distance of ``p`` about the tube axis ``a -> b``."""
    ab = b - a
    length = np.linalg.norm(ab, axis=-1)
    u = ab / length[..., None]
    xi = _dot(p - a, u)
    rho = np.linalg.norm(p - a - xi[..., None] * u, axis=-1)
    return xi, length, rho


def tube_side(p: np.ndarray, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """+1 for points inside the tube's radius (or on it), -1 outside: the t = 0 side."""
    _, _, rho = tube_radial(p, a, b)
    return np.where(rho <= radius, 1.0, -1.0)


def point_tube(p: np.ndarray, a: np.ndarray, b: np.ndarray, radius: np.ndarray,
               side: np.ndarray) -> np.ndarray:
    """Signed distance from points to thin tube walls (see module docstring)."""
    xi, length, rho = tube_radial(p, a, b)
    within = (xi >= 0.0) & (xi <= length)
    axial = xi - np.clip(xi, 0.0, length)
    rim = np.hypot(axial, rho - radius)
    return np.where(within, side * (radius - rho), rim)


def evaluate(kin: Kinematics, cm: ClearanceModel, params: dict) -> np.ndarray:
    """Clearance of every pair, ``(B, P)`` m: the least of its rows (``rows``)."""
    if cm.n_pair == 0:
        return np.zeros((kin.r_W.shape[0], 0))
    return least(rows(kin, cm, params), cm.starts)


def least(rows: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``(B, P)`` each pair's clearance, the least of its rows' distances ``rows (B, C)``, pair q's
    rows being the columns from ``starts[q]`` to the next start (``ClearanceModel.starts``)."""
    return np.minimum.reduceat(rows, starts, axis=1)


def rows(kin: Kinematics, cm: ClearanceModel, params: dict) -> np.ndarray:
    """Distance of every primitive row, ``(B, C)`` m, pair by pair: pair q's rows are the columns
    from ``cm.starts[q]`` to the next start."""
    B = kin.r_W.shape[0]
    buf = np.empty((B, cm.n_row))
    cg = params["body_cg"]
    for kind, bodies in cm.bodies.items():
        if len(bodies) == 0:
            continue
        b1, b2 = bodies[:, 0], bodies[:, 1]
        pre = f"cl_{kind}_"
        if kind == "cc":
            d = segment_segment(
                to_world(kin, b1, params[pre + "a1"], cg), to_world(kin, b1, params[pre + "b1"], cg),
                to_world(kin, b2, params[pre + "a2"], cg), to_world(kin, b2, params[pre + "b2"], cg),
            ) - params[pre + "r1"] - params[pre + "r2"]
        else:
            p = to_world(kin, b1, params[pre + "p"], cg)
            if kind == "ps":
                d = np.linalg.norm(p - to_world(kin, b2, params[pre + "a"], cg), axis=-1) - params[pre + "r"]
            else:
                a = to_world(kin, b2, params[pre + "a"], cg)
                b = to_world(kin, b2, params[pre + "b"], cg)
                if kind == "pc":
                    d = point_segment(p, a, b) - params[pre + "r"]
                else:
                    d = point_tube(p, a, b, params[pre + "r"], params[pre + "side"])
            d = d - params[pre + "pr"]
        buf[:, cm.cols[kind]] = d
    return buf
