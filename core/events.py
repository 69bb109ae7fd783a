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

from core.dynamics import Aux, Mode
from core.model import Model

INF = np.inf
# root location of state events: at most this many regula-falsi iterations, to a bracket of
# ROOT_ATOL + ROOT_RTOL |t| seconds
MAX_ROOT_ITER = 12
ROOT_ATOL, ROOT_RTOL = 1e-13, 1e-12


class Layout(NamedTuple):
    spring: slice
    pusher: slice
    pusher_kink: slice        # P * K columns, by-extension pushers
    joint_force: slice
    joint_moment: slice
    joint_travel: slice
    joint_angle: slice
    bushing_force: slice
    bushing_moment: slice
    n: int
    kink: np.ndarray          # (E,) bool


def layout(model: Model, n_kink: int) -> Layout:
    """Column layout for a model whose pusher tables have ``n_kink`` breakpoints."""
    sizes = [len(model.spring_names), len(model.pusher_names), len(model.pusher_names) * n_kink]
    sizes += [model.n_joint] * 4 + [len(model.bushing_names)] * 2
    edges = np.concatenate(([0], np.cumsum(sizes)))
    sl = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    kink = np.zeros(int(edges[-1]), bool)
    kink[sl[2]] = True
    return Layout(*sl, int(edges[-1]), kink)  # type: ignore[call-arg, arg-type]  # one slice per group


def _agree(active: np.ndarray, margin: np.ndarray) -> np.ndarray:
    """Mode column: the margin while active, minus it while inactive."""
    return np.where(active, margin, -margin)


def _limit(value: np.ndarray, limit: np.ndarray, engaged: np.ndarray) -> np.ndarray:
    finite = np.isfinite(limit)
    return np.where(engaged & finite, (limit - np.abs(value)) / np.where(finite, limit, 1.0), INF)


def values(aux: Aux, mode: Mode, params: dict, model: Model, lay: Layout) -> np.ndarray:
    """Event functions ``(B, E)`` of one state (its ``aux``) under its ``mode``."""
    B = aux.redundant.shape[0]
    out = np.empty((B, lay.n))
    stroke = params["spring_stroke"]
    scale = np.maximum(np.maximum(params["spring_preload"], params["spring_stiffness"] * stroke), 1e-9)
    margin = np.minimum((stroke - aux.spring_s) / stroke, aux.spring_law / scale)
    out[:, lay.spring] = np.where(params["spring_enabled"], _agree(mode.spring_contact, margin), INF)
    pstroke = params["pusher_stroke"]
    pm = (pstroke - aux.pusher_s) / pstroke
    out[:, lay.pusher] = np.where(params["pusher_enabled"], _agree(mode.pusher_contact, pm), INF)
    if lay.pusher_kink.stop > lay.pusher_kink.start:
        x = params["pusher_kinks"]                       # (B, P, K), inf where not a kink
        kink = np.where(np.isfinite(x), (aux.pusher_s[..., None] - x) / pstroke[..., None], INF)
        out[:, lay.pusher_kink] = kink.reshape(B, -1)
    eng = mode.joint_engaged
    out[:, lay.joint_force] = _limit(aux.joint_force, params["joint_force_limit"], eng)
    out[:, lay.joint_moment] = _limit(aux.joint_moment, params["joint_moment_limit"], eng)
    out[:, lay.joint_travel] = _limit(aux.joint_travel, params["joint_travel_limit"], eng & model.joint_has_travel)
    out[:, lay.joint_angle] = _limit(aux.joint_angle, params["joint_angle_limit"], eng & model.joint_has_angle)
    beng = mode.bushing_engaged
    out[:, lay.bushing_force] = _limit(aux.bushing_force, params["bushing_force_limit"], beng)
    out[:, lay.bushing_moment] = _limit(aux.bushing_moment, params["bushing_moment_limit"], beng)
    return out


def live(ev0: np.ndarray, kink: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orientation ``sign0 (B, E)`` and liveness of the event columns ``ev0`` at a step's start.

    A mode column agrees with its state while it is >= 0 and fires when it turns strictly
    negative; a kink column fires when it changes sign. The strict inequality matters: the
    state just past a located root can sit at exactly zero (an extension equal to the stroke
    to the last bit), and the toggled mode's column is then -0.0; read as "due", it toggled the
    mode straight back and a spring pushed on past its stroke (issue 12).
    """
    sign0 = np.where(kink, np.sign(ev0), 1.0)
    return sign0, np.where(kink, sign0 * ev0 > 0.0, ev0 >= 0.0)


def apply(fired: np.ndarray, mode: Mode, lay: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Run the actions of fired columns ``fired (B, E)`` on ``mode`` in place.

    Returns the joints ``(B, L)`` and bushings ``(B, U)`` released by these events.
    """
    mode.spring_contact[:] ^= fired[:, lay.spring]
    mode.pusher_contact[:] ^= fired[:, lay.pusher]
    joints = (fired[:, lay.joint_force] | fired[:, lay.joint_moment]
              | fired[:, lay.joint_travel] | fired[:, lay.joint_angle]) & mode.joint_engaged
    bush = (fired[:, lay.bushing_force] | fired[:, lay.bushing_moment]) & mode.bushing_engaged
    mode.joint_engaged[:] &= ~joints
    mode.bushing_engaged[:] &= ~bush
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
