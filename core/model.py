"""The static model and the batched parameter block.

As MuJoCo splits ``mjModel`` from ``mjData``: :class:`Model` holds what every sample shares
(topology, element kinds, names, time settings), :class:`Params` holds the dispersed numbers,
every array with the batch axis ``B`` first. Nothing writes onto either during a run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from core.tableau import max_attempts

if TYPE_CHECKING:
    from core.aero import AeroModel

AXES = "xyz"

# Rotation rows of a joint as (axis fixed in A, axis fixed in B) pairs: the row's position
# constraint is  a_A . b_B = 0,  exact for any motion the joint allows.
_WELD_ROWS = ((2, 1), (0, 2), (1, 0))


def rotation_rows(free_rotation: tuple[int, ...]) -> tuple[tuple[int, int], ...]:
    """Blocked-rotation rows for a set of free joint-frame rotation axes.

    No free axis: the three cyclic rows of a weld. One free axis k: B's axis k stays
    perpendicular to A's two other axes (a hinge). Two free axes i < j: A's axis i stays
    perpendicular to B's axis j (a universal joint, first axis in A, second in B). Three: none.
    """
    free = tuple(sorted(set(free_rotation)))
    if len(free) == 0:
        return _WELD_ROWS
    if len(free) == 1:
        k = free[0]
        return tuple((m, k) for m in range(3) if m != k)
    if len(free) == 2:
        return ((free[0], free[1]),)
    return ()


JOINT_FREEDOMS: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {
    # type: (free translation axes, free rotation axes) of the joint frame
    "weld": ((), ()),
    "ball": ((), (0, 1, 2)),
    "hinge": ((), (0,)),
    "slider": ((0,), ()),
    "cylindrical": ((0,), (0,)),
    "universal": ((), (0, 1)),
}


@dataclass(frozen=True)
class Model:
    """Static structure of a compiled scenario (shared by every sample)."""

    body_names: tuple[str, ...]
    # joints (L): body indices, blocked translation axes, rotation rows
    joint_names: tuple[str, ...]
    joint_body_a: np.ndarray          # (L,) int
    joint_body_b: np.ndarray          # (L,) int
    joint_trans_blocked: np.ndarray   # (L, 3) bool, joint-frame axes
    joint_rot_rows: np.ndarray        # (L, 3, 2) int, (axis in A, axis in B) per row
    joint_rot_used: np.ndarray        # (L, 3) bool
    joint_has_travel: np.ndarray      # (L,) bool, slider / cylindrical
    joint_has_angle: np.ndarray       # (L,) bool, hinge
    joint_travel_axis: np.ndarray     # (L,) int, the joint-frame axis of the travel (x but for custom joints)
    # springs (S) and pushers (P): elements between two bodies along a direction fixed in A
    spring_names: tuple[str, ...]
    spring_body_a: np.ndarray
    spring_body_b: np.ndarray
    pusher_names: tuple[str, ...]
    pusher_body_a: np.ndarray
    pusher_body_b: np.ndarray
    pusher_by_time: np.ndarray        # (P,) bool: force_vs_time instead of force_vs_extension
    # bushings (U)
    bushing_names: tuple[str, ...]
    bushing_body_a: np.ndarray
    bushing_body_b: np.ndarray
    # thrusters (T)
    thruster_names: tuple[str, ...]
    thruster_body: np.ndarray
    thruster_after_joint: np.ndarray  # (T,) int, -1 when started at a fixed time
    # environment
    gravity: str                      # none | uniform | point_mass | j2
    # clearance
    clearance: ClearanceModel
    # time
    t_end: float
    dt: float
    history_every: int
    integrator: str = "rk4"           # rk4 (fixed dt) | dopri5 (error-controlled, core.control)
    rtol: float = 1e-8
    atol: float = 1e-9
    aero: AeroModel | None = None     # tables of core.aero (None: no aerodynamic loads)
    # (N,) bool: the body has propellant (core.propellant)
    propellant_body: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    # (N,) bool: the body is the ground (SPEC 12), held still by both engines
    body_fixed: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    # (L, N) bool: the bodies each misaligned joint moves at t = 0 (core.misalignment)
    joint_moves: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))

    @property
    def n_body(self) -> int:
        return len(self.body_names)

    @property
    def n_joint(self) -> int:
        return len(self.joint_names)

    @property
    def history_dt(self) -> float:
        return self.history_every * self.dt

    @property
    def max_attempts(self) -> float:
        """Steps a sample may try, accepted or rejected: with dopri5 ``core.tableau.max_attempts``,
        with rk4 no bound (its steps are dt or longer)."""
        if self.integrator == "dopri5":
            return float(max_attempts(self.t_end, self.dt))
        return float("inf")

    @property
    def free_flight_dt(self) -> float:
        """Step once nothing is in contact: with rk4 up to the history interval, at most 20 dt; with
        dopri5 the largest step there, the history interval (the error sets the step)."""
        if self.integrator == "dopri5":
            return self.history_dt
        return self.dt * max(1, min(self.history_every, 20))


@dataclass(frozen=True)
class ClearanceModel:
    """Clearance pairs expanded into primitive rows, grouped by kind.

    Kinds: ``ps`` point/sphere vs sphere, ``pc`` point/sphere vs capsule, ``pt`` point/sphere
    vs tube, ``cc`` capsule vs capsule. ``rows[kind]`` maps each row to its pair;
    ``bodies[kind]`` gives the (first, second) body of each row; ``cols[kind]`` places the rows
    in one pair-sorted buffer whose pair minima start at ``starts``.
    """

    pair_names: tuple[str, ...]
    rows: dict[str, np.ndarray] = field(default_factory=dict)      # kind -> (R,) pair index
    bodies: dict[str, np.ndarray] = field(default_factory=dict)    # kind -> (R, 2) body index
    cols: dict[str, np.ndarray] = field(default_factory=dict)      # kind -> (R,) column, by pair
    starts: np.ndarray = field(default_factory=lambda: np.zeros(0, int))   # (P,) first column

    @property
    def n_pair(self) -> int:
        return len(self.pair_names)

    @property
    def n_row(self) -> int:
        return sum(len(v) for v in self.rows.values())


class Params(dict):
    """Named arrays, each with the batch axis first: ``params["body_mass"]`` is ``(B, N)``."""

    @property
    def batch(self) -> int:
        return int(next(iter(self.values())).shape[0])

    def take(self, idx: np.ndarray) -> Params:
        """The parameter block of the samples ``idx`` (a batch of ``len(idx)``)."""
        return Params({k: v[idx] for k, v in self.items()})
