"""Aerodynamic loads (SPEC 6): free-body coefficients plus interaction increments, per body.

Flight state per body: the air-relative CG velocity in body axes ``(u, v, w)`` (a still,
non-rotating atmosphere: the inertial velocity), ``alpha = atan2(w, u)``, ``beta = asin(v / |V|)``,
Mach and dynamic pressure from the atmosphere at the CG's geometric altitude. Force in body axes
``q S (-CA, CY, -CN)`` at the moment point, moment ``q S L (Cl, Cm, Cn)`` about it; interaction
increments (delta C against the ``relative_to`` body's flight state and this body's pose relative
to it, zero at t = 0) add to the free coefficients. Missing coefficients are zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core import atmosphere
from core import quaternion as quat
from core.atmosphere import Tabulated
from core.bodies import Kinematics
from core.loads import Loads
from core.tables import grid_interp
from core.vector import cross

COEFFICIENTS = ("CA", "CY", "CN", "Cl", "Cm", "Cn")
FLIGHT_AXES = ("mach", "alpha_deg", "beta_deg")
POSE_AXES = ("dx", "dy", "dz", "dphi_deg", "dtheta_deg", "dpsi_deg")


@dataclass(frozen=True)
class Table:
    axes: tuple[str, ...]              # names, in the order of ``values``' leading axes
    grids: tuple[np.ndarray, ...]
    values: np.ndarray                 # (n_1, ..., n_k, 6) coefficients in COEFFICIENTS order


@dataclass(frozen=True)
class AeroModel:
    """Static aerodynamic data of a scenario."""

    bodies: np.ndarray                 # (A,) body index of each aero body
    free: tuple[Table | None, ...]     # (A,)
    interaction: tuple[Table | None, ...]
    relative_to: np.ndarray            # (A,) body index, -1 without interaction
    atmosphere: str                    # us1976 | constant | nrlmsise00 | none
    radial: bool                       # altitude from |r| (point_mass, j2) or along ``up``
    table: Tabulated | None = None     # nrlmsise00's density and sound against altitude


class FlightState(dict):
    """``(B, N)`` arrays: mach, alpha_deg, beta_deg, q, and ``v_B (B, N, 3)``."""


def altitude(kin: Kinematics, model: AeroModel, params) -> np.ndarray:
    """``(B, N)`` geometric altitude of each CG."""
    if model.radial:
        return np.linalg.norm(kin.r_W, axis=-1) - params["aero_earth_radius"][:, None]
    return params["origin_altitude"][:, None] + np.einsum("bni,bi->bn", kin.r_W, params["aero_up"])


def flight_state(kin: Kinematics, model: AeroModel, params) -> FlightState:
    v_B = np.einsum("bnji,bnj->bni", kin.R_WB, kin.v_W)          # R^T v
    speed = np.linalg.norm(v_B, axis=-1)
    if model.atmosphere == "us1976":
        _, _, rho, a = atmosphere.us1976(altitude(kin, model, params))
    elif model.table is not None:
        rho, a = atmosphere.tabulated(altitude(kin, model, params), model.table)
    else:
        rho = np.broadcast_to(params["atm_density"][:, None], speed.shape)
        a = np.broadcast_to(params["atm_sound"][:, None], speed.shape)
    alpha = np.degrees(np.arctan2(v_B[..., 2], v_B[..., 0]))
    beta = np.degrees(np.arcsin(np.clip(v_B[..., 1] / np.where(speed > 0, speed, 1.0), -1.0, 1.0)))
    return FlightState(mach=speed / a, alpha_deg=alpha, beta_deg=beta, q=0.5 * rho * speed ** 2, v_B=v_B)


def relative_pose(kin: Kinematics, params, this: int, other: int) -> dict[str, np.ndarray]:
    """``(B,)`` pose of body ``this`` in body ``other``'s frame minus its t = 0 value (m, deg)."""
    d_W = kin.r_W[:, this] - kin.r_W[:, other]
    d = np.einsum("bji,bj->bi", kin.R_WB[:, other], d_W) - (params["body_cg"][:, this] - params["body_cg"][:, other])
    ang = np.degrees(quat.to_euler321(quat.multiply(quat.conjugate(kin.q_WB[:, other]), kin.q_WB[:, this])))
    return dict(zip(POSE_AXES, (d[:, 0], d[:, 1], d[:, 2], ang[:, 0], ang[:, 1], ang[:, 2]), strict=True))


def coefficients(kin: Kinematics, model: AeroModel, params, fs: FlightState) -> np.ndarray:
    """``(B, A, 6)`` total coefficients of every aero body, scale multipliers applied."""
    B, A = kin.r_W.shape[0], len(model.bodies)
    C = np.zeros((B, A, 6))
    for k, n in enumerate(model.bodies):
        if (t := model.free[k]) is not None:
            x = np.stack([fs[a][:, n] for a in t.axes], axis=-1)
            C[:, k] += params["aero_free_scale"][:, k, None] * params["aero_coef_scale"][:, k] * grid_interp(t.grids, t.values, x)
        if (t := model.interaction[k]) is not None:
            other = model.relative_to[k]
            pose = relative_pose(kin, params, n, other)
            x = np.stack([fs[a][:, other] if a in FLIGHT_AXES else pose[a] for a in t.axes], axis=-1)
            C[:, k] += params["aero_inter_scale"][:, k, None] * grid_interp(t.grids, t.values, x)
    return C


def body_loads(kin: Kinematics, model: AeroModel, params,
               fs: FlightState | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Inertial force at the CG and torque about the CG of every body, ``(B, N, 3)`` each;
    ``fs`` the flight state when ``kin`` is not inertial (``loads``)."""
    B, N = kin.r_W.shape[:2]
    fs = flight_state(kin, model, params) if fs is None else fs
    C = coefficients(kin, model, params, fs)
    n = model.bodies
    qS = fs["q"][:, n] * params["aero_area"]                                  # (B, A)
    f_B = qS[..., None] * np.stack((-C[..., 0], C[..., 1], -C[..., 2]), axis=-1)
    m_B = (qS * params["aero_length"])[..., None] * C[..., 3:6]
    arm_B = params["aero_point"] - params["body_cg"][:, n]                   # moment point from the CG
    R = kin.R_WB[:, n]
    F = np.zeros((B, N, 3))
    T = np.zeros((B, N, 3))
    F[:, n] = np.einsum("baij,baj->bai", R, f_B)
    T[:, n] = np.einsum("baij,baj->bai", R, m_B + cross(arm_B, f_B))
    return F, T


def loads(kin: Kinematics, t: np.ndarray, model, params, mode) -> Loads:
    """The element contract (``core.loads.Loads``): ``body_loads`` of ``model.aero``, and each
    body's power ``F . v + T . w`` ``(B, N)`` in the balance's frame; nothing without aero."""
    if model.aero is None:
        return Loads(None, None, None, {})
    v0 = params["stack_velocity"][:, None]
    origin = mode.frame[:, None] + v0 * t[:, None, None]      # core.bodies.inertial
    # airspeed and altitude from the inertial state; the bodies' relative pose from the engines'
    # positions themselves (a difference of two ECI positions would round to 1e-9 m)
    fs = flight_state(kin._replace(r_W=kin.r_W + origin, v_W=kin.v_W + v0), model.aero, params)
    F, T = body_loads(kin, model.aero, params, fs)
    return Loads(F, T, np.sum(F * kin.v_W, axis=-1) + np.sum(T * kin.w_W, axis=-1), {})


# the kernel's form, ``fused_loads``, is in core.fused.aero (it reads this module's table axes)
from core.fused.aero import fused_loads  # noqa: E402, F401
