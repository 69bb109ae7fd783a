"""Gravity: the acceleration at every CG (no gravity-gradient torque), on both engines.

Law: ``none`` zero; ``uniform`` ``gravity_vector``; ``point_mass`` ``-mu r / |r|^3``; ``j2`` the point
mass plus the J2 zonal term about the inertial z axis. Acts at each CG, inertial frame; its power is
``m g . v`` per body (``core.power``).
"""

from __future__ import annotations

import math

import numpy as np

from core.bodies import Kinematics
from core.fused import header
from core.fused.cache import njit
from core.fused.kin import N_BODY, W_F, W_MASS_NOW, W_OFFSET_W, W_T, W_WW
from core.fused.power import add_power, inertial_position, velocity
from core.fused.vec import SMALL, add, add_to, at, cross, dot, scale
from core.loads import Loads
from core.vector import cross as vcross

MODELS = {"none": 0, "uniform": 1, "point_mass": 2, "j2": 3}

GRAV = header.count("gravity", "GRAVITY", lambda model, d: MODELS[model.gravity])
P_G_VECTOR = header.param("gravity", "gravity_vector", (3,), "m/s2", optional=True)
P_G_MU = header.param("gravity", "gravity_mu", (), "m3/s2", optional=True)
P_G_J2 = header.param("gravity", "gravity_j2", (), "-", optional=True)
P_G_RADIUS = header.param("gravity", "gravity_radius", (), "m", optional=True)


def acceleration(model: str, r_W: np.ndarray, params: dict) -> np.ndarray:
    """Acceleration ``(B, N, 3)`` at CG positions ``r_W (B, N, 3)``, with ``gravity_vector (B, 3)``,
    ``gravity_mu``, ``gravity_j2`` and ``gravity_radius (B,)``."""
    if model == "none":
        return np.zeros_like(r_W)
    if model == "uniform":
        return np.broadcast_to(params["gravity_vector"][:, None, :], r_W.shape).copy()
    mu = params["gravity_mu"][:, None]
    r2 = np.einsum("bni,bni->bn", r_W, r_W)
    r = np.sqrt(r2)
    a = -(mu / (r2 * r))[..., None] * r_W
    if model == "point_mass":
        return a
    j2 = params["gravity_j2"][:, None]
    re = params["gravity_radius"][:, None]
    k = 1.5 * j2 * re * re / r2
    zr2 = r_W[..., 2] ** 2 / r2
    factor = np.stack((1.0 - k * (5.0 * zr2 - 1.0),) * 2 + (1.0 - k * (5.0 * zr2 - 3.0),), axis=-1)
    return a * factor


@njit(**SMALL)
def fused_acceleration(p, st, r):
    """``acceleration`` at one CG position ``r``."""
    code = st[GRAV]
    if code == 0:
        return (0.0, 0.0, 0.0)
    if code == 1:
        return at(p, st[P_G_VECTOR])
    r2 = dot(r, r)
    a = scale(-p[st[P_G_MU]] / (r2 * math.sqrt(r2)), r)
    if code == 2:
        return a
    re = p[st[P_G_RADIUS]]
    k = 1.5 * p[st[P_G_J2]] * re * re / r2
    zr2 = r[2] * r[2] / r2
    fxy = 1.0 - k * (5.0 * zr2 - 1.0)
    return (a[0] * fxy, a[1] * fxy, a[2] * (1.0 - k * (5.0 * zr2 - 3.0)))


def loads(kin: Kinematics, t: np.ndarray, model, params: dict, mode) -> Loads:
    """Every body's weight at its CG ``(B, N, 3)``, its torque about the reference point (zero
    unless the cg has moved, ``params["body_cg_offset"]``, ``core.propellant``), and its power
    ``(B, N)``."""
    origin = mode.frame + params["stack_velocity"] * t[:, None]      # core.bodies.inertial
    offset = params.get("body_cg_offset")
    r = kin.r_W if offset is None else kin.r_W + offset
    F = params["body_mass"][..., None] * acceleration(model.gravity, r + origin[:, None], params)
    if offset is None:
        return Loads(F, np.zeros_like(F), np.sum(F * kin.v_W, axis=-1), {})
    T = vcross(offset, F)
    return Loads(F, T, np.sum(F * kin.v_W, axis=-1) + np.sum(T * kin.w_W, axis=-1), {})


@njit(**SMALL)
def fused_loads(t, y, p, st, w, m, aux):
    """Every body's weight into ``w[W_F]``, its torque into ``w[W_T]``, and its power."""
    for n in range(st[N_BODY]):
        d = at(w, st[W_OFFSET_W] + 3 * n)
        f = scale(w[st[W_MASS_NOW] + n], fused_acceleration(p, st, add(inertial_position(y, p, st, m, n, t), d)))
        torque = cross(d, f)
        add_to(w, st[W_F] + 3 * n, f)
        add_to(w, st[W_T] + 3 * n, torque)
        add_power(st, aux, dot(f, velocity(y, n)) + dot(torque, at(w, st[W_WW] + 3 * n)))
