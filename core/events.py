"""Events: where the integrator must end a step exactly.

State events are columns of one ``(B, E)`` array of event functions, scaled to be
dimensionless. A *mode* column is non-negative while the sample's discrete mode agrees with its
state (a spring in contact with positive extension margin, an engaged joint below its force
limit); when it turns strictly negative inside a step, the step is cut at its root and the
action runs (``live``).
A *kink* column (a table breakpoint) only ends a step where it changes sign.
Scheduled events (release times, thrust-table breakpoints, history points, t_end) are met by
shortening the step to land on them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from core import bushings, propellant, pushers, springs
from core.dynamics import Aux, Mode
from core.fused import header
from core.fused import layout as fused_layout
from core.fused.cache import njit
from core.fused.vec import SMALL
from core.limits import limit
from core.model import Model, Params

INF = np.inf
# root location of state events: at most this many regula-falsi iterations, to a bracket of
# ROOT_ATOL + ROOT_RTOL |t| seconds
MAX_ROOT_ITER = 12
ROOT_ATOL, ROOT_RTOL = 1e-13, 1e-12


def trial(lo: np.ndarray, hi: np.ndarray, f_lo: np.ndarray, f_hi: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """``(B,)`` next trial of the Illinois iteration on the brackets ``[lo, hi] (B,)`` (fractions of the
    step) with values ``f_lo >= 0 > f_hi`` (Illinois halves the end that stays), to a bracket of
    ``tol (B,)``: the secant's root, kept half the tolerance inside the bracket. That is Dekker's
    least step: once the secant has the root to within it, one trial lands on each side and the
    bracket is closed. The trials used to be kept a thousandth of the bracket inside it, which
    let the bracket shrink by only a thousand a trial when the secant was right: a linear
    column took four or five trials instead of two, a spring's end of stroke on the kick-off
    eight to twelve instead of five."""
    theta = hi - f_hi * (hi - lo) / (f_hi - f_lo)
    return np.minimum(np.maximum(theta, lo + 0.5 * tol), hi - 0.5 * tol)


@njit(**SMALL)
def fused_trial(lo, hi, f_lo, f_hi, tol):
    """``trial`` of one sample."""
    theta = hi - f_hi * (hi - lo) / (f_hi - f_lo)
    return min(max(theta, lo + 0.5 * tol), hi - 0.5 * tol)


class Layout(NamedTuple):
    """The event columns of a model: each declared group's columns (``core.fused.header.events``,
    the kernel's layout) and which columns are kinks."""

    groups: dict[str, slice]
    n: int
    kink: np.ndarray          # (E,) bool


def layout(model: Model, params: Params) -> Layout:
    """Column layout of ``model`` with the table lengths of ``params``."""
    groups, kink = header.event_groups(fused_layout.dims(model, params))
    return Layout(groups, len(kink), kink)


def values(aux: Aux, mode: Mode, params: dict, model: Model, lay: Layout) -> np.ndarray:
    """Event functions ``(B, E)`` of one state (its ``aux``) under its ``mode``: every element's
    groups (``events`` of its module) at their columns."""
    out = np.empty((aux.redundant.shape[0], lay.n))
    for element in (springs, pushers, bushings, propellant):
        for key, cols in element.events(aux, mode, params, model).items():
            out[:, lay.groups[key]] = cols
    eng = mode.joint_engaged
    for key, value, lim, on in (("joint_force", aux.joint_force, "joint_force_limit", eng),
                                ("joint_moment", aux.joint_moment, "joint_moment_limit", eng),
                                ("joint_travel", aux.joint_travel, "joint_travel_limit", eng & model.joint_has_travel),
                                ("joint_angle", aux.joint_angle, "joint_angle_limit", eng & model.joint_has_angle)):
        out[:, lay.groups[key]] = limit(value, params[lim], on)
    out[:, lay.groups["joint_tension"]] = tension(aux, mode, params)
    return out


def tension(aux: Aux, mode: Mode, params: dict) -> np.ndarray:
    """The contacts' columns ``(B, L)`` (SPEC 12, ``release.on_tension``): the force an engaged
    contact exerts on B along the joint's x axis fixed in A, over 1 N; it turns negative when A
    would have to pull B. 1 for the other joints."""
    live = mode.joint_engaged & params["joint_on_tension"]
    return np.where(live, aux.joint_load[..., 0], 1.0)


def live(ev0: np.ndarray, kink: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orientation ``sign0 (B, E)`` and liveness of the event columns ``ev0`` at a step's start.

    A mode column agrees with its state while it is >= 0 and fires when it turns strictly
    negative; a kink column fires when it changes sign. The strict inequality matters: the
    state just past a located root can sit at exactly zero (an extension equal to the stroke
    to the last bit), and the toggled mode's column is then -0.0; read as "due", it toggled the
    mode straight back and a spring pushed on past its stroke.
    """
    sign0 = np.where(kink, np.sign(ev0), 1.0)
    return sign0, np.where(kink, sign0 * ev0 > 0.0, ev0 >= 0.0)


def apply(fired: np.ndarray, mode: Mode, lay: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Run the actions of fired columns ``fired (B, E)`` on ``mode`` in place: a contact column
    toggles its contact, a limit column releases its joint or bushing, a propellant column marks its
    body exhausted.

    Returns the joints ``(B, L)`` and bushings ``(B, U)`` released by these events.
    """
    g = lay.groups
    mode.spring_contact[:] ^= fired[:, g["spring_contact"]]
    mode.pusher_contact[:] ^= fired[:, g["pusher_contact"]]
    joints = (fired[:, g["joint_force"]] | fired[:, g["joint_moment"]] | fired[:, g["joint_travel"]]
              | fired[:, g["joint_angle"]] | fired[:, g["joint_tension"]]) & mode.joint_engaged
    bush = (fired[:, g["bushing_force"]] | fired[:, g["bushing_moment"]] | fired[:, g["bushing_tension"]]) \
        & mode.bushing_engaged
    mode.joint_engaged[:] &= ~joints
    mode.bushing_engaged[:] &= ~bush
    propellant.apply(fired[:, g["propellant"]], mode)
    return joints, bush


def next_scheduled(t: np.ndarray, mode: Mode, params: dict, tol: float,
                   extra: list[np.ndarray]) -> np.ndarray:
    """Earliest scheduled event time after ``t (B,)``: releases, thrust and pusher-time
    breakpoints, and the ``extra`` times (B,) such as the next history point and t_end."""
    cands = [np.where(mode.joint_engaged, params["joint_release_at"], INF),
             np.where(mode.bushing_engaged, params["bushing_release_at"], INF),
             (mode.thruster_start[..., None] + params["thruster_kinks"]).reshape(len(t), -1),
             params["pusher_time_kinks"].reshape(len(t), -1)]
    cands += [e[:, None] for e in extra]
    times = np.concatenate(cands, axis=1)
    times = np.where(times > t[:, None] + tol, times, INF)
    return times.min(axis=1)
