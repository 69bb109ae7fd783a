"""The work balance of a sample: kinetic energy, and the power of loads as a quadrature rate.

Every load reports its power from its own kinematics (an axial element ``f ds/dt``, a bushing
``f . d(gap)/dt + m . w_rel``, a thruster ``f . v`` at its point, gravity and aero ``F . v + T . w``
on each body), and the constraint loads the power of the accelerations they add. The integrator
carries ``(P, |P|)`` (``core.integrator``); ``energy_error`` is the kinetic-energy change minus
the integral of P, ``energy_error_rel`` divides it by the integral of |P|, summed load by load.

Velocities in the balance are taken relative to the stack's initial velocity ``v0``: the balance
holds in any frame in uniform translation (the two differ by ``v0 . (change of momentum - impulse)``,
zero), and in this one the kinetic energy of a stack at 1.8 km/s is not the difference of two
numbers of 2e9 J whose rounding (1e-6 J a step, 5e-5 J over a run) would swamp a 20 J kick.
"""

from __future__ import annotations

import numpy as np

QUADRATURES = 2     # (power, absolute power) rates carried with the state


def kinetic_energy(y: np.ndarray, mass: np.ndarray, inertia: np.ndarray, v0: np.ndarray | None = None) -> np.ndarray:
    """``(B,)`` kinetic energy of states ``y (B, N, 13)``, seen from a frame moving at ``v0 (B, 3)``
    (default at rest); ``mass (B, N)``, ``inertia (B, N, 3, 3)`` in body axes like the rates ``w_B``."""
    v, w = y[..., 3:6], y[..., 10:13]
    if v0 is not None:
        v = v - v0[:, None]
    return 0.5 * (mass * np.sum(v * v, axis=-1)).sum(-1) + 0.5 * np.einsum("bni,bnij,bnj->b", w, inertia, w)


def body_power(v_W: np.ndarray, w_W: np.ndarray, force: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """``(B, N)`` power of body forces and CG torques ``(B, N, 3)`` on bodies moving at ``v_W, w_W``."""
    return np.sum(force * v_W, axis=-1) + np.sum(torque * w_W, axis=-1)


def rate_power(v_W: np.ndarray, w_B: np.ndarray, acc: np.ndarray, dw_B: np.ndarray, mass: np.ndarray,
               inertia: np.ndarray) -> np.ndarray:
    """``(B, N)`` rate of kinetic energy of accelerations ``acc (B, N, 3)`` (inertial) and ``dw_B``
    (body axes): ``m a . v + dw_B . I w_B`` (the gyroscopic term does no work)."""
    spin = np.einsum("bnij,bnj->bni", inertia, w_B)
    return mass * np.sum(acc * v_W, axis=-1) + np.sum(dw_B * spin, axis=-1)


class Ledger:
    """Running ``(P, |P|)`` of one evaluation, one load (or one body of a body load) at a time."""

    def __init__(self, batch: int):
        self.rates = np.zeros((batch, QUADRATURES))

    def add(self, power: np.ndarray) -> None:
        """Power ``(B, E)`` of E loads."""
        self.rates[:, 0] += power.sum(axis=-1)
        self.rates[:, 1] += np.abs(power).sum(axis=-1)
