"""The right-hand side: Newton-Euler for every body plus the CFE constraint solve."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core import aero, bushings, cfe, gravity, springs, thrusters
from core import quaternion as quat
from core.bodies import POS, QUAT, RATE, VEL, Kinematics, kinematics, points
from core.joints import rows as joint_rows
from core.joints import static_row_mask
from core.model import Model
from core.power import Ledger, body_power, rate_power


class Mode(NamedTuple):
    """Discrete per-sample state, changed only at located events."""

    joint_engaged: np.ndarray     # (B, L) bool
    spring_contact: np.ndarray    # (B, S) bool
    pusher_contact: np.ndarray    # (B, P) bool
    bushing_engaged: np.ndarray   # (B, U) bool
    thruster_start: np.ndarray    # (B, T) s, inf while unknown
    thruster_on: np.ndarray       # (B, T) bool, set when the start time is reached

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
    spring_s: np.ndarray          # (B, S)
    spring_law: np.ndarray        # (B, S) N, spring law before contact
    pusher_s: np.ndarray          # (B, P)
    bushing_force: np.ndarray     # (B, U)
    bushing_moment: np.ndarray    # (B, U)
    bushing_gap: np.ndarray       # (B, U) m, |translational deflection|
    bushing_turn: np.ndarray      # (B, U) rad, |rotational deflection|
    redundant: np.ndarray         # (B,) bool
    power: np.ndarray             # (B, 2) W, the loads' power and absolute power (core.power)


def rhs(t: np.ndarray, y: np.ndarray, mode: Mode, model: Model, params: dict,
        want_aux: bool = True) -> tuple[np.ndarray, np.ndarray, Aux | None]:
    """State derivative ``(B, N, 13)`` at times ``t (B,)`` and state ``y (B, N, 13)``, the loads'
    power rates ``(B, 2)`` (``core.power``) and, with ``want_aux``, the evaluation's aux."""
    kin = kinematics(y)
    B, N = y.shape[:2]
    mass = params["body_mass"]
    F = mass[..., None] * gravity.acceleration(model.gravity, kin.r_W, params)
    T = np.zeros_like(F)
    ledger = Ledger(B)
    v_rel = kin.v_W - params["stack_velocity"][:, None]      # the balance's frame (core.power)
    ledger.add(body_power(v_rel, kin.w_W, F, T))

    sp_ax = springs.axial(kin, model.spring_body_a, model.spring_body_b,
                          params["spring_attach"], params["spring_direction"], params["body_cg"])
    sp_law = springs.spring_force(sp_ax, params)
    sp_on = mode.spring_contact & params["spring_enabled"]
    if sp_on.any():
        force = np.where(sp_on, np.maximum(sp_law, 0.0), 0.0)
        f, tq = springs.loads(kin, model.spring_body_a, model.spring_body_b, sp_ax, force)
        F += f
        T += tq
        ledger.add(force * sp_ax.sdot)

    pu_ax = springs.axial(kin, model.pusher_body_a, model.pusher_body_b,
                          params["pusher_attach"], params["pusher_direction"], params["body_cg"])
    pu_on = mode.pusher_contact & params["pusher_enabled"]
    if pu_on.any():
        force = np.where(pu_on, np.maximum(springs.pusher_force(pu_ax, t, params, model.pusher_by_time), 0.0), 0.0)
        f, tq = springs.loads(kin, model.pusher_body_a, model.pusher_body_b, pu_ax, force)
        F += f
        T += tq
        ledger.add(force * pu_ax.sdot)

    U = len(model.bushing_names)
    bu_f = bu_m = bu_g = bu_r = np.zeros((B, U))
    if U and mode.bushing_engaged.any():
        bl = bushings.loads(kin, model, params, mode.bushing_engaged)
        F += bl.force
        T += bl.torque
        ledger.add(bl.power)
        bu_f, bu_m, bu_g, bu_r = bl.f_mag, bl.m_mag, bl.gap, bl.turn

    if len(model.thruster_names) and mode.thruster_on.any():
        f, tq, pw = thrusters.loads(kin, t, model, params, mode.thruster_start, mode.thruster_on,
                                    params["stack_velocity"])
        F += f
        T += tq
        ledger.add(pw)

    if model.aero is not None:
        f, tq = aero.loads(kin, model.aero, params)
        F += f
        T += tq
        ledger.add(body_power(v_rel, kin.w_W, f, tq))

    # Newton-Euler, inertial frame; the gyroscopic torque w x I w is formed in body axes
    R = kin.R_WB
    inv_I_W = R @ params["body_inv_inertia"] @ np.swapaxes(R, -1, -2)
    gyro_B = -np.cross(kin.w_B, np.einsum("bnij,bnj->bni", params["body_inertia"], kin.w_B))
    gyro = np.einsum("bnij,bnj->bni", R, gyro_B)
    du = np.empty((B, N, 6))
    du[..., :3] = F / mass[..., None]
    du[..., 3:] = np.einsum("bnij,bnj->bni", inv_I_W, T + gyro)

    engaged = model.n_joint > 0 and bool(mode.joint_engaged.any())
    if engaged:     # the accelerations' power before the solve adds the constraint loads'
        inertia = params["body_inertia"]
        before = rate_power(v_rel, kin.w_B, du[..., :3], np.einsum("bnji,bnj->bni", R, du[..., 3:]), mass, inertia)
    aux_joint, redundant = _constraints(kin, model, params, mode, du, inv_I_W, want_aux)

    dy = np.empty_like(y)
    dy[..., POS] = kin.v_W
    dy[..., VEL] = du[..., :3]
    dy[..., QUAT] = quat.derivative(kin.q_WB, kin.w_B)
    dy[..., RATE] = np.einsum("bnji,bnj->bni", R, du[..., 3:])
    if engaged:     # the constraint loads' power: that of the accelerations the solve added, body by body
        ledger.add(rate_power(v_rel, kin.w_B, dy[..., VEL], dy[..., RATE], mass, inertia) - before)
    if not want_aux:
        return dy, ledger.rates, None
    # aux_joint holds Aux's leading joint fields, in order
    aux = Aux(*aux_joint, sp_ax.s, sp_law, pu_ax.s, bu_f, bu_m, bu_g, bu_r, redundant, ledger.rates)  # type: ignore[call-arg]
    return dy, ledger.rates, aux


def _constraints(kin: Kinematics, model: Model, params: dict, mode: Mode, du: np.ndarray,
                 inv_I_W: np.ndarray, want_aux: bool) -> tuple[tuple, np.ndarray]:
    """Add the constraint accelerations to ``du`` in place; joint quantities for the metrics."""
    B, N = du.shape[:2]
    L = model.n_joint
    zeros = np.zeros((B, L))
    if L == 0 or not mode.joint_engaged.any():
        return (zeros,) * 6, np.zeros(B, bool)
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
        sol = cfe.solve(J.reshape(B, 6 * L, N, 6), 1.0 / params["body_mass"], inv_I_W, du, c, mask)
        du += sol.du
        lam, redundant = sol.lam, sol.redundant
    lam = lam.reshape(B, L, 6)
    force = np.linalg.norm(np.einsum("blk,blki->bli", lam[..., :3], jr.axes[:, :, :3]), axis=-1)
    moment = np.linalg.norm(np.einsum("blk,blki->bli", lam[..., 3:], jr.axes[:, :, 3:]), axis=-1)
    blocked = static_row_mask(model)[None] & mode.joint_engaged[:, :, None]
    drift = np.linalg.norm(np.where(blocked[..., :3], jr.g[..., :3], 0.0), axis=-1)
    drift_rot = np.linalg.norm(np.where(blocked[..., 3:], jr.g[..., 3:], 0.0), axis=-1)
    return (force, moment, drift, drift_rot, jr.travel, jr.angle), redundant


def point_separation(y: np.ndarray, body_a: np.ndarray, body_b: np.ndarray, loc: np.ndarray,
                     cg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance between the copies fixed in A and in B of points ``loc (B, E, 3)`` and its
    rate, ``(B, E)`` each (joint and bushing separation)."""
    kin = kinematics(y)
    pa, pb = points(kin, body_a, loc, cg), points(kin, body_b, loc, cg)
    gap = pb.p_W - pa.p_W
    sep = np.linalg.norm(gap, axis=-1)
    rate = np.sum(gap * (pb.v_W - pa.v_W), axis=-1) / np.where(sep > 0.0, sep, 1.0)
    return sep, rate
