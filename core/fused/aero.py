"""Compiled aerodynamic loads of one sample (``core.aero``, ``core.atmosphere``, ``core.tables``).

The tables sit in the work buffer (``layout.work``), described by ints in ``st``: per table its
axis count and values offset, then per axis its code (``layout.AXES``), length and grid offset.
"""

from __future__ import annotations

import math

import numpy as np

from core.aero import FLIGHT_AXES, POSE_AXES
from core.atmosphere import _H, _L, _P, _T, G0, GAMMA, R0, R_AIR
from core.fused import header
from core.fused.cache import njit
from core.fused.kin import N_BODY, P_CG, W_F, W_R, W_T, W_WW
from core.fused.power import add_power, inertial_position, inertial_velocity, velocity
from core.fused.vec import JIT, SMALL, add_to, at, cross, dot, mul, mul_t, norm, relative_quaternion, sub

DEG = 180.0 / math.pi
AXES = FLIGHT_AXES + POSE_AXES        # a table axis' code is its position here
ATMOSPHERE = {"constant": 1, "us1976": 2, "nrlmsise00": 3}


def tables(model) -> tuple[list, list, np.ndarray]:
    """The aero tables of ``model``: per aero body its free and interaction table number (-1:
    none), the descriptor of each table (axis count, values offset, then code, length and grid
    offset per axis; offsets into the table block) and the table block: a tabulated atmosphere's
    log densities and speeds of sound first, then the tables' grids and C-order values."""
    ids: list[list[int]] = []
    desc: list[list[int]] = []
    atm = model.aero.table if model.aero else None
    block: list[np.ndarray] = [] if atm is None else [atm.log_density, atm.sound]
    size = 0 if atm is None else 2 * len(atm.sound)
    for group in (model.aero.free, model.aero.interaction) if model.aero else ():
        col = []
        for t in group:
            if t is None:
                col.append(-1)
                continue
            d = [len(t.axes), 0]
            for name, grid in zip(t.axes, t.grids, strict=True):
                d += [AXES.index(name), len(grid), size]
                block.append(grid)
                size += len(grid)
            d[1] = size
            block.append(t.values.ravel())
            size += t.values.size
            col.append(len(desc))
            desc.append(d)
        ids.append(col)
    return ids, desc, np.concatenate(block) if block else np.zeros(0)


def _descriptors(model, d, address):
    """Per table the address of its descriptor, then the descriptors (they follow the addresses)."""
    desc = tables(model)[1]
    starts = np.cumsum([0] + [len(x) for x in desc])[:-1]
    return list(address + len(desc) + starts) + [v for x in desc for v in x]


def _ids(k):
    return lambda model, d, at: tables(model)[0][k] if model.aero else []


_A = lambda d: d.A  # noqa: E731
N_AERO = header.count("aero", "N_AERO", lambda model, d: d.A)
ATM = header.count("aero", "ATMOSPHERE", lambda model, d: ATMOSPHERE.get(model.aero.atmosphere, 0) if model.aero else 0)
RADIAL = header.count("aero", "RADIAL", lambda model, d: int(bool(model.aero and model.aero.radial)))
ATM_POINTS = header.count("aero", "ATM_POINTS",
                          lambda model, d: len(model.aero.table.sound) if model.aero and model.aero.table else 0)
ATM_STEP = header.count("aero", "ATM_STEP", lambda model, d: model.aero.table.step if model.aero and model.aero.table else 0)
P_AE_AREA = header.param("aero", "aero_area", ("A",), "m2", optional=True)
P_AE_LEN = header.param("aero", "aero_length", ("A",), "m", optional=True)
P_AE_POINT = header.param("aero", "aero_point", ("A", 3), "m", optional=True)
P_AE_FSCALE = header.param("aero", "aero_free_scale", ("A",), "-", optional=True)
P_AE_CSCALE = header.param("aero", "aero_coef_scale", ("A", 6), "-", optional=True)
P_AE_ISCALE = header.param("aero", "aero_inter_scale", ("A",), "-", optional=True)
P_AE_ALT0 = header.param("aero", "origin_altitude", (), "m", optional=True)
P_AE_UP = header.param("aero", "aero_up", (3,), "-", optional=True)
P_AE_RE = header.param("aero", "aero_earth_radius", (), "m", optional=True)
P_ATM_RHO = header.param("aero", "atm_density", (), "kg/m3", optional=True)
P_ATM_A = header.param("aero", "atm_sound", (), "m/s", optional=True)
S_AE_BODY = header.topology("aero", "aero_body", get=lambda model, d, at: model.aero.bodies if model.aero else [])
S_AE_REL = header.topology("aero", "aero_relative_to",
                           get=lambda model, d, at: model.aero.relative_to if model.aero else [])
S_AE_FREE = header.topology("aero", "aero_free_table", get=_ids(0))
S_AE_INTER = header.topology("aero", "aero_interaction_table", get=_ids(1))
S_TB = header.topology("aero", "aero_table_descriptors", get=_descriptors)
W_TAB = header.block("aero", "w", "tables", lambda d: d.TAB)      # read-only, put in place by layout.work
W_FS = header.block("aero", "w", "flight_state", lambda d: 4 * d.N)
W_IX = header.block("aero", "w", "table_index", lambda d: d.X)
W_IW = header.block("aero", "w", "table_weight", lambda d: d.X)
W_AC = header.block("aero", "w", "coefficients", lambda d: 12)


@njit(**SMALL)
def us1976(z):
    """Density and speed of sound at geometric altitude z (``core.atmosphere.us1976``)."""
    H = R0 * z / (R0 + z)
    k = 0
    for i in range(1, _H.shape[0]):
        if _H[i] <= H:
            k = i
    dH = H - _H[k]
    T = _T[k] + _L[k] * dH
    if _L[k] == 0.0:
        p = _P[k] * math.exp(-G0 * dH / (R_AIR * _T[k]))
    else:
        p = _P[k] * (_T[k] / (_T[k] + _L[k] * dH)) ** (G0 / (R_AIR * _L[k]))
    return p / (R_AIR * T), math.sqrt(GAMMA * R_AIR * T)


@njit(**SMALL)
def tabulated(z, st, w):
    """Density and speed of sound at geometric altitude z (``core.atmosphere.tabulated``), from
    the table at the head of the tables block."""
    G, base = st[ATM_POINTS], st[W_TAB]
    x = min(max(z / st[ATM_STEP], 0.0), G - 1.0)
    i = min(int(math.floor(x)), G - 2)
    f = x - i
    lr = w[base + i] + f * (w[base + i + 1] - w[base + i])
    return math.exp(lr), w[base + G + i] + f * (w[base + G + i + 1] - w[base + G + i])


@njit(**SMALL)
def flight_state(t, y, p, st, w, m, n):
    """Mach, alpha and beta (deg) and dynamic pressure of body n into ``w[W_FS + 4 n]``."""
    v_B = mul_t(w, st[W_R] + 9 * n, inertial_velocity(y, p, st, n))
    speed = norm(v_B)
    if st[ATM] >= 2:
        r = inertial_position(y, p, st, m, n, t)
        alt = norm(r) - p[st[P_AE_RE]] if st[RADIAL] else p[st[P_AE_ALT0]] + dot(r, at(p, st[P_AE_UP]))
        rho, a = us1976(alt) if st[ATM] == 2 else tabulated(alt, st, w)
    else:
        rho, a = p[st[P_ATM_RHO]], p[st[P_ATM_A]]
    o = st[W_FS] + 4 * n
    w[o] = speed / a
    w[o + 1] = DEG * math.atan2(v_B[2], v_B[0])
    w[o + 2] = DEG * math.asin(min(max(v_B[1] / (speed if speed > 0.0 else 1.0), -1.0), 1.0))
    w[o + 3] = 0.5 * rho * speed * speed


@njit(**SMALL)
def relative_pose(y, p, st, w, this, other):
    """Pose of body ``this`` in ``other``'s frame minus its t = 0 value: dx, dy, dz (m) and the
    3-2-1 angles (deg) of ``q_other^-1 q_this``."""
    d = mul_t(w, st[W_R] + 9 * other, (y[this, 0] - y[other, 0], y[this, 1] - y[other, 1], y[this, 2] - y[other, 2]))
    d = sub(d, sub(at(p, st[P_CG] + 3 * this), at(p, st[P_CG] + 3 * other)))
    qw, qx, qy, qz = relative_quaternion(y, other, this)
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    pitch = math.asin(min(max(2.0 * (qw * qy - qz * qx), -1.0), 1.0))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return (d[0], d[1], d[2], DEG * roll, DEG * pitch, DEG * yaw)


@njit(**JIT)
def table(st, w, t, body, pose, out):
    """Multilinear value of table t (``core.tables.grid_interp``, clamped at its edges): its 6
    coefficients at address ``out`` of w. Flight axes come from body's flight state, pose axes
    from ``pose``."""
    d = st[st[S_TB] + t]
    k, base = st[d], st[W_TAB]
    lo, wt = st[W_IX], st[W_IW]
    for j in range(k):
        code, n, g = st[d + 2 + 3 * j], st[d + 3 + 3 * j], base + st[d + 4 + 3 * j]
        x = w[st[W_FS] + 4 * body + code] if code < 3 else pose[code - 3]
        if n == 1:
            w[lo + j], w[wt + j] = 0.0, 0.0
            continue
        x = min(max(x, w[g]), w[g + n - 1])
        i = 0
        for m in range(1, n - 1):
            if w[g + m] <= x:
                i = m
        w[lo + j], w[wt + j] = i, (x - w[g + i]) / (w[g + i + 1] - w[g + i])
    for c in range(6):
        w[out + c] = 0.0
    vals = base + st[d + 1]
    for corner in range(1 << k):
        weight, flat, skip = 1.0, 0, False
        for j in range(k):
            n = st[d + 3 + 3 * j]
            bit = (corner >> (k - 1 - j)) & 1
            if bit and n == 1:
                skip = True
                break
            flat = flat * n + int(w[lo + j]) + bit
            weight *= w[wt + j] if bit else 1.0 - w[wt + j]
        if skip:
            continue
        for c in range(6):
            w[out + c] += weight * w[vals + 6 * flat + c]


@njit(**JIT)
def loads(t, y, p, st, w, m, aux):
    """Aerodynamic forces and torques of every aero body into ``w[W_F]``, ``w[W_T]``
    (``core.aero.loads``), and each body's power ``F . v + T . w`` into ``aux``."""
    C, tmp = st[W_AC], st[W_AC] + 6
    for n in range(st[N_BODY]):
        flight_state(t, y, p, st, w, m, n)
    nopose = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(st[N_AERO]):
        n = st[st[S_AE_BODY] + k]
        for c in range(6):
            w[C + c] = 0.0
        ft = st[st[S_AE_FREE] + k]
        if ft >= 0:
            table(st, w, ft, n, nopose, tmp)
            s = p[st[P_AE_FSCALE] + k]
            for c in range(6):
                w[C + c] += s * p[st[P_AE_CSCALE] + 6 * k + c] * w[tmp + c]
        it = st[st[S_AE_INTER] + k]
        if it >= 0:
            other = st[st[S_AE_REL] + k]
            table(st, w, it, other, relative_pose(y, p, st, w, n, other), tmp)
            s = p[st[P_AE_ISCALE] + k]
            for c in range(6):
                w[C + c] += s * w[tmp + c]
        qS = w[st[W_FS] + 4 * n + 3] * p[st[P_AE_AREA] + k]
        f_B = (-qS * w[C], qS * w[C + 1], -qS * w[C + 2])
        qSL = qS * p[st[P_AE_LEN] + k]
        arm = sub(at(p, st[P_AE_POINT] + 3 * k), at(p, st[P_CG] + 3 * n))
        m_B = cross(arm, f_B)
        r = st[W_R] + 9 * n
        f_W = mul(w, r, f_B)
        t_W = mul(w, r, (qSL * w[C + 3] + m_B[0], qSL * w[C + 4] + m_B[1], qSL * w[C + 5] + m_B[2]))
        add_to(w, st[W_F] + 3 * n, f_W)
        add_to(w, st[W_T] + 3 * n, t_W)
        add_power(st, aux, dot(f_W, velocity(y, n)) + dot(t_W, at(w, st[W_WW] + 3 * n)))


@njit(**SMALL)
def fused_loads(t, y, p, st, w, m, aux):
    """The element contract's kernel form (``core.aero.loads``)."""
    if st[N_AERO]:
        loads(t, y, p, st, w, m, aux)
