"""The right-hand side: Newton-Euler for every body plus the CFE constraint solve."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core import aero, bushings, cfe, gravity, propellant, pushers, springs, thrusters
from core import quaternion as quat
from core.bodies import POS, QUAT, RATE, VEL, Kinematics, kinematics, points
from core.joints import rows as joint_rows
from core.joints import static_row_mask
from core.model import Model
from core.power import Ledger, rate_power
from core.vector import cross

# the force elements, each a module with ``loads`` and the kernel's ``fused_loads`` (README, "The
# element contract"); core.fused.forces.applied calls the kernel's in the same order
ELEMENTS = (gravity, springs, pushers, bushings, thrusters, aero)


class Mode(NamedTuple):
    """Discrete per-sample state, changed only at located events."""

    joint_engaged: np.ndarray     # (B, L) bool
    spring_contact: np.ndarray    # (B, S) bool
    pusher_contact: np.ndarray    # (B, P) bool
    bushing_engaged: np.ndarray   # (B, U) bool
    thruster_start: np.ndarray    # (B, T) s, inf while unknown
    thruster_on: np.ndarray       # (B, T) bool, set when the start time is reached
    frame: np.ndarray             # (B, 3) m, origin of the engines' positions at t = 0 (core.bodies.inertial)
    propellant_out: np.ndarray    # (B, N) bool, the body's propellant is exhausted (core.propellant)

    def take(self, idx: np.ndarray) -> Mode:
        return Mode(*(m[idx] for m in self))

    def put(self, idx: np.ndarray, other: Mode) -> None:
        for mine, theirs in zip(self, other, strict=True):
            mine[idx] = theirs


class Aux(NamedTuple):
    """Quantities of one evaluation that metrics and events read."""

    joint_force: np.ndarray       # (B, L) N, |constraint force|
    joint_moment: np.ndarray      # (B, L) N m, |constraint torque| about the joint point
    joint_drift: np.ndarray       # (B, L) m, |translational violation|
    joint_drift_rot: np.ndarray   # (B, L) rad-like, |rotational violation|
    joint_travel: np.ndarray      # (B, L) m
    joint_angle: np.ndarray       # (B, L) rad
    joint_load: np.ndarray        # (B, L, 6) N, N m: the load on B in the joint frame fixed in A (Fx..Mz)
    spring_s: np.ndarray          # (B, S)
    spring_law: np.ndarray        # (B, S) N, spring law before contact
    pusher_s: np.ndarray          # (B, P)
    bushing_force: np.ndarray     # (B, U)
    bushing_moment: np.ndarray    # (B, U)
    bushing_gap: np.ndarray       # (B, U) m, |translational deflection|
    bushing_turn: np.ndarray      # (B, U) rad, |rotational deflection|
    bushing_load: np.ndarray      # (B, U, 6) N, N m: (f_A, m_A) on B, A's stack axes
    propellant: np.ndarray        # (B, N) kg, propellant not yet spent, unclamped (core.propellant)
    redundant: np.ndarray         # (B,) bool
    power: np.ndarray             # (B, 2) W, the loads' power and absolute power (core.power)


def rhs(t: np.ndarray, y: np.ndarray, mode: Mode, model: Model, params: dict,
        want_aux: bool = True) -> tuple[np.ndarray, np.ndarray, Aux | None]:
    """State derivative ``(B, N, 13)`` at times ``t (B,)`` and state ``y (B, N, 13)``, the loads'
    power rates ``(B, 2)`` (``core.power``) and, with ``want_aux``, the evaluation's aux.

    Positions and velocities are those of each body's reference point, its cg at t = 0; a body
    with propellant follows the equations of ``core.propellant`` about its moving cg."""
    kin = kinematics(y)
    B, N = y.shape[:2]
    R = kin.R_WB
    mp = propellant.mass_properties(t, model, params, mode.thruster_start, mode.thruster_on, mode.propellant_out)
    variable = bool(model.propellant_body.any())
    now, offset_W = propellant.seen_by_elements(params, model, mp, R)
    mass, inertia = mp.mass, mp.inertia
    F = np.zeros((B, N, 3))
    T = np.zeros((B, N, 3))
    ledger = Ledger(B)

    elements = {}
    for element in ELEMENTS:
        out = element.loads(kin, t, model, now, mode)
        elements.update(out.aux)
        if out.force is not None:
            F += out.force
            T += out.torque
            ledger.add(out.power)

    # Newton-Euler about each cg, the torque and gyroscopic terms in body axes
    w_B = kin.w_B
    torque_B = (np.einsum("bnji,bnj->bni", R, T if offset_W is None else T - cross(offset_W, F))
                - cross(w_B, np.einsum("bnij,bnj->bni", inertia, w_B)))
    acc = F / mass[..., None]
    if variable:
        jet = propellant.jet_torque(model, params, mp, w_B)
        ledger.add(np.sum(jet * w_B, axis=-1))
        torque_B = torque_B - np.einsum("bnij,bnj->bni", mp.inertia_rate, w_B) + jet
    dw_B = np.einsum("bnij,bnj->bni", mp.inv_inertia, torque_B)
    if variable:    # the reference point's acceleration from the cg's
        d = mp.offset
        rel = cross(dw_B, d) + cross(w_B, cross(w_B, d)) + 2.0 * cross(w_B, mp.drift) + mp.drift_rate
        acc = acc - np.einsum("bnij,bnj->bni", R, rel)
    fixed = model.body_fixed
    if fixed.any():     # the ground: held still, whatever acts on it (SPEC 12)
        acc, dw_B = acc.copy(), dw_B.copy()
        acc[:, fixed], dw_B[:, fixed] = 0.0, 0.0
    du = np.empty((B, N, 6))
    du[..., :3] = acc
    du[..., 3:] = np.einsum("bnij,bnj->bni", R, dw_B)

    engaged = model.n_joint > 0 and bool(mode.joint_engaged.any())
    if engaged:     # the accelerations' power before the solve adds the constraint loads'
        v_rel = kin.v_W      # the engines' frame is the balance's (core.power)
        before = rate_power(v_rel, w_B, du[..., :3], dw_B, mass, inertia)
        inv_I_W = R @ mp.inv_inertia @ np.swapaxes(R, -1, -2)
        inv_mass = 1.0 / mass
        if fixed.any():     # infinite mass: the constraint loads move only the other body
            inv_I_W[:, fixed], inv_mass = 0.0, np.where(fixed, 0.0, inv_mass)
    else:
        inv_I_W, inv_mass = None, None
    aux_joint, redundant = _constraints(kin, model, params, mode, du, inv_I_W, inv_mass, offset_W, want_aux)

    dy = np.empty_like(y)
    dy[..., POS] = kin.v_W
    dy[..., VEL] = du[..., :3]
    dy[..., QUAT] = quat.derivative(kin.q_WB, w_B)
    dy[..., RATE] = np.einsum("bnji,bnj->bni", R, du[..., 3:]) if engaged else dw_B
    if engaged:     # the constraint loads' power: that of the accelerations the solve added, body by body
        ledger.add(rate_power(v_rel, w_B, dy[..., VEL], dy[..., RATE], mass, inertia) - before)
    if not want_aux:
        return dy, ledger.rates, None
    # aux_joint holds Aux's leading joint fields, in order
    aux = Aux(*aux_joint, **elements, propellant=mp.remaining, redundant=redundant,  # type: ignore[call-arg, misc]
              power=ledger.rates)
    return dy, ledger.rates, aux


def _constraints(kin: Kinematics, model: Model, params: dict, mode: Mode, du: np.ndarray,
                 inv_I_W: np.ndarray | None, inv_mass: np.ndarray | None, offset_W: np.ndarray | None,
                 want_aux: bool) -> tuple[tuple, np.ndarray]:
    """Add the constraint accelerations to ``du`` in place; joint quantities for the metrics."""
    B, N = du.shape[:2]
    L = model.n_joint
    zeros = np.zeros((B, L))
    if L == 0 or not mode.joint_engaged.any():
        return (zeros,) * 6 + (np.zeros((B, L, 6)),), np.zeros(B, bool)
    assert inv_I_W is not None and inv_mass is not None     # formed by rhs whenever a joint is engaged
    jr = joint_rows(kin, model, params)
    mask = (mode.joint_engaged[:, :, None] & static_row_mask(model)[None]).reshape(B, 6 * L)
    lam: np.ndarray = np.zeros((B, 6 * L))
    redundant = np.zeros(B, bool)
    if mask.any():
        J = np.zeros((B, L, 6, N, 6))
        for j in range(L):
            J[:, j, :, model.joint_body_a[j]] += jr.J_A[:, j]
            J[:, j, :, model.joint_body_b[j]] += jr.J_B[:, j]
        eta = params["baumgarte_eta"][:, None]
        c = -(jr.bias + 2.0 * eta[..., None] * jr.gdot + (eta ** 2)[..., None] * jr.g).reshape(B, 6 * L)
        sol = cfe.solve(J.reshape(B, 6 * L, N, 6), inv_mass, inv_I_W, du, c, mask, offset_W)
        du += sol.du
        lam, redundant = sol.lam, sol.redundant
    lam = lam.reshape(B, L, 6)
    f_W = np.einsum("blk,blki->bli", lam[..., :3], jr.axes[:, :, :3])     # on B, at B's joint point
    t_W = np.einsum("blk,blki->bli", lam[..., 3:], jr.axes[:, :, 3:])     # the couple on B
    force, moment = np.linalg.norm(f_W, axis=-1), np.linalg.norm(t_W, axis=-1)
    # per axis in the joint frame fixed in A: its axes (columns of joint_frame) seen in W
    e_W = kin.R_WB[:, model.joint_body_a] @ params["joint_frame"]         # (B, L, 3, 3), columns
    load = np.concatenate((np.einsum("blik,bli->blk", e_W, f_W), np.einsum("blik,bli->blk", e_W, t_W)), axis=-1)
    blocked = static_row_mask(model)[None] & mode.joint_engaged[:, :, None]
    drift = np.linalg.norm(np.where(blocked[..., :3], jr.g[..., :3], 0.0), axis=-1)
    drift_rot = np.linalg.norm(np.where(blocked[..., 3:], jr.g[..., 3:], 0.0), axis=-1)
    return (force, moment, drift, drift_rot, jr.travel, jr.angle, load), redundant


def point_separation(y: np.ndarray, body_a: np.ndarray, body_b: np.ndarray, loc: np.ndarray,
                     cg: np.ndarray, loc_b: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Distance between the copies fixed in A and in B of points ``loc (B, E, 3)`` (B's at
    ``loc_b`` when it has its own, ``core.misalignment``) and its rate, ``(B, E)`` each (joint and
    bushing separation)."""
    kin = kinematics(y)
    pa, pb = points(kin, body_a, loc, cg), points(kin, body_b, loc if loc_b is None else loc_b, cg)
    gap = pb.p_W - pa.p_W
    sep = np.linalg.norm(gap, axis=-1)
    rate = np.sum(gap * (pb.v_W - pa.v_W), axis=-1) / np.where(sep > 0.0, sep, 1.0)
    return sep, rate
