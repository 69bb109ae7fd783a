"""Integrate a batch of separations: the stepping loop, its events and the per-sample metrics.

Step rule: with ``rk4``, a sample steps at the scenario's ``dt`` while any joint or bushing is
engaged or any spring, pusher or thruster acts on it, and at ``Model.free_flight_dt`` (the history
interval, at most 20 dt) once nothing does. With ``dopri5`` those are the largest steps (in free
flight the history interval), and the error controller of ``core.control`` chooses the step below
them; a rejected step leaves its sample where it was, and the clearance minimum is also looked for
between step ends, on the step's dense output (``core.closest``). Every step is shortened to land
on the sample's next scheduled event, and cut at the root of any state event (see
``core.events``), so mode changes happen exactly between steps. A sample whose state turns
non-finite is frozen and marked failed; the rest of the batch goes on.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from core import clearance, closest, control, events, fused, integrator, misalignment, propellant, thrusters
from core import quaternion as quat
from core.bodies import QUAT, inertial, initial_state, kinematics, recentre
from core.dynamics import Aux, Mode, point_separation, rhs
from core.model import Model, Params
from core.power import QUADRATURES, kinetic_energy
from core.tableau import ATTEMPTS_PER_DT, TABLEAUX

OK, FAILED = 0, 1
ROUNDING = 8.0 * np.finfo(float).eps     # relative rounding of a kinetic energy, floor of its scale
ENGINES = ("auto", "numba", "numpy")


class Stopped(Exception):
    """``should_stop`` answered True: the batch was abandoned unfinished (a cancelled campaign)."""


@dataclass
class History:
    """Recorded points of the chosen samples: while running, one list entry per recording; in a
    :class:`Result`, one entry per field, in (sample, t) order."""

    sample: list = field(default_factory=list)    # (k,) sample indices
    t: list = field(default_factory=list)         # (k,)
    y: list = field(default_factory=list)         # (k, N, 13)
    joint_force: list = field(default_factory=list)   # (k, L + U)
    joint_moment: list = field(default_factory=list)
    joint_load: list = field(default_factory=list)    # (k, L + U, 6) per axis (Result.joint_load_max)
    clearance: list = field(default_factory=list)     # (k, P)
    mass: list = field(default_factory=list)          # (k, N) kg, in a Result only


@dataclass
class Result:
    """Per-sample outcome of a batch; arrays have the batch axis first.

    Joint columns list the model's joints, then its bushings (``Result.joint_names``).
    """

    joint_names: tuple[str, ...]
    status: np.ndarray            # (B,) OK | FAILED
    error: list                   # (B,) None or message
    warnings: list                # (B,) list of messages
    clearance_min: np.ndarray     # (B, P) m
    clearance_min_time: np.ndarray  # (B, P) s
    joint_force_max: np.ndarray   # (B, J) N
    joint_moment_max: np.ndarray  # (B, J) N m
    joint_load_max: np.ndarray    # (B, J, 6) N, N m: Fx, Fy, Fz, Mx, My, Mz on B, the joint frame fixed in A
    joint_load_min: np.ndarray    # (B, J, 6)
    joint_release_time: np.ndarray  # (B, J) s, nan if never
    joint_drift_max: np.ndarray   # (B, J) m
    joint_rotation_drift_max: np.ndarray  # (B, J) rad
    separation_distance_end: np.ndarray   # (B, J) m
    separation_velocity_end: np.ndarray   # (B, J) m/s
    relative_angle_end: np.ndarray        # (B, J) rad
    y_end: np.ndarray             # (B, N, 13)
    t_end: np.ndarray             # (B,)
    steps: np.ndarray             # (B,) accepted steps
    energy_error: np.ndarray      # (B,) J, kinetic-energy change minus the loads' work
    energy_error_rel: np.ndarray  # (B,) the same over the integral of the absolute powers
    history: History
    mass_end: np.ndarray          # (B, N) kg
    propellant_end: np.ndarray    # (B, N) kg


class _Run:
    """Mutable working set of one batch run (kept off the model and the parameters)."""

    def __init__(self, model: Model, params: Params, history_samples: np.ndarray):
        self.model, self.params = model, params
        B = params.batch
        self.B = B
        self.lay = events.layout(model, params)
        self.tol = 1e-9 * model.dt
        self.tableau = TABLEAUX[model.integrator]
        self.adaptive = model.integrator == "dopri5"
        self.h_next = np.full(B, np.inf)        # dopri5: the controller's proposal (inf: the largest step)
        self.rejected = np.zeros(B, bool)       # dopri5: the step under way was rejected before
        self.attempts = np.zeros(B, int)        # steps tried, accepted or rejected (Model.max_attempts)
        self.t = np.zeros(B)
        # the engines' frame moves with the stack's initial velocity (core.bodies.inertial)
        self.y = initial_state(params["body_cg"], np.zeros((B, 3)), np.zeros((B, 3)),
                               params["stack_quaternion"], params["stack_rate"],
                               misalignment.poses(model, params) if model.joint_moves.any() else None)
        # relative attitudes are reported from their t = 0 values (a misaligned joint's is not 1)
        self.q0 = self.y[..., QUAT].copy()
        L, U = model.n_joint, len(model.bushing_names)
        law0 = params["spring_preload"]
        self.mode = Mode(
            joint_engaged=np.ones((B, L), bool),
            spring_contact=params["spring_enabled"] & (law0 > 0.0),
            pusher_contact=params["pusher_enabled"].copy(),
            bushing_engaged=params["bushing_enabled"].copy(),
            thruster_start=np.where(model.thruster_after_joint < 0, params["thruster_start_at"], np.inf),
            thruster_on=np.zeros((B, len(model.thruster_names)), bool),
            frame=params["stack_position"].copy(),
            propellant_out=np.zeros((B, model.n_body), bool),
        )
        self.frame = self.mode.frame         # the kernel's running copy of it (core.fused.RUNNING)
        self.status = np.full(B, OK)
        self.error: list = [None] * B
        self.redundant = np.zeros(B, bool)
        self.steps = np.zeros(B, int)
        self.release = np.full((B, L + U), np.nan)
        P = model.clearance.n_pair
        self.cl_min = np.full((B, P), np.inf)
        self.cl_time = np.zeros((B, P))
        self.cl_now = np.zeros((B, P))          # at the current state: a step's start for core.closest
        self.cl_rate = np.zeros((B, P))         # dopri5: the clearance rates there
        self.row_now = np.zeros((B, model.clearance.n_row))    # dopri5: each row's distance and rate there
        self.row_rate = np.zeros((B, model.clearance.n_row))
        self.f_max = np.zeros((B, L + U))
        self.m_max = np.zeros((B, L + U))
        self.load_max = np.full((B, L + U, 6), -np.inf)     # signed extremes per axis (SPEC 13)
        self.load_min = np.full((B, L + U, 6), np.inf)
        self.drift = np.zeros((B, L + U))
        self.drift_rot = np.zeros((B, L + U))
        self.work = np.zeros((B, QUADRATURES))
        self.ke0 = kinetic_energy(self.y, params["body_mass"], params["body_inertia"])
        self.next_hist = np.zeros(B)
        self.hist_mask = np.zeros(B, bool)
        self.hist_mask[history_samples] = True
        self.history = History()

    # -- evaluation on a subset ------------------------------------------------------------
    def f(self, mode, params):
        return lambda t, y: rhs(t, y, mode, self.model, params, want_aux=False)[:2]

    def params_of(self, idx: np.ndarray) -> Params:
        """The parameter block of the sorted sample indices ``idx``, uncopied for the whole batch."""
        return self.params if len(idx) == self.B else self.params.take(idx)

    def absorb(self, rows: np.ndarray, sub: _Run) -> None:
        """Take the outcome of ``sub``, a run of the samples ``rows`` of this batch."""
        for name in fused.RUNNING + ("status", "redundant"):
            getattr(self, name)[rows] = getattr(sub, name)
        for i, r in enumerate(rows):
            self.error[r] = sub.error[i]
        h = sub.history
        self.history.sample.extend(rows[s] for s in h.sample)
        for name in ("t", "y", "joint_force", "joint_moment", "joint_load", "clearance"):
            getattr(self.history, name).extend(getattr(h, name))

    def end_eval(self, t, y, mode, params):
        k, _, aux = rhs(t, y, mode, self.model, params)
        return k, aux, events.values(aux, mode, params, self.model, self.lay)


def _identity(a: np.ndarray) -> np.ndarray:
    return a


def _rows(idx: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """Selects the batch rows ``idx`` of an array (the samples still running)."""
    return lambda a: a[idx]


def simulate(model: Model, params: Params, history_samples: np.ndarray | Sequence[int] = (),
             engine: str = "auto", should_stop: Callable[[], bool] | None = None) -> Result:
    """Integrate every sample of ``params`` from 0 to ``model.t_end``.

    Parameters
    ----------
    model : the static model.
    params : the parameter block, batch ``B`` (see ``scenario.compile`` for its keys).
    history_samples : batch positions whose history points are recorded.
    engine : ``numpy`` (the reference loop below), or ``numba`` (the compiled kernel of
        ``core.fused``); ``auto``, the default, is the kernel today (the name leaves the choice to
        the library). The kernel records the history samples' points as the numpy path does;
        the samples it hands back run on the numpy path, histories included.
    should_stop : asked between steps (numpy) and between blocks of samples (the kernel, a
        fraction of a second each); when it answers True, :class:`Stopped` is raised. It is
        called often: a probe that costs more than a microsecond should throttle itself.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, not {engine!r}")
    hist = np.unique(np.asarray(history_samples, int))
    run = _Run(model, params, hist)
    if engine == "numpy":
        _integrate(run, should_stop)
        return _result(run)
    every = np.arange(run.B)
    arrays = {name: getattr(run, name) for name in fused.RUNNING}
    deferred, points = fused.integrate(model, params, every, arrays, _stop_check(should_stop), run.hist_mask)
    _kernel_history(run, points)
    redo = every[deferred]
    if len(redo):
        sub = _Run(model, params.take(redo), np.flatnonzero(np.isin(redo, hist)))
        _integrate(sub, should_stop)
        run.absorb(redo, sub)
    return _result(run)


def _kernel_history(run: _Run, points: dict[str, np.ndarray]) -> None:
    """The kernel's recorded points as ``run.history`` holds them (inertial, as ``_record``)."""
    if len(points["t"]):
        h, rows = run.history, points["sample"]
        h.sample.append(rows)
        h.t.append(points["t"])
        h.y.append(inertial(points["y"], points["t"], points["frame"], run.params["stack_velocity"][rows]))
        h.joint_force.append(points["force"])
        h.joint_moment.append(points["moment"])
        h.joint_load.append(points["load"])
        h.clearance.append(points["clearance"])


def _stop_check(should_stop: Callable[[], bool] | None) -> Callable[[], None] | None:
    """``should_stop`` as a check that raises :class:`Stopped`, or None without one."""
    if should_stop is None:
        return None

    def check() -> None:
        if should_stop():
            raise Stopped("the run was asked to stop")
    return check


def _recentre(run: _Run, idx: np.ndarray) -> None:
    """``core.bodies.recentre`` for the samples ``idx`` after a quiet step (no event fired, no
    action ran). After an event the next step starts from the located state itself: a translation
    changes its positions by rounding, and an event column left at 1e-16 by the root finder would
    change sign and fire again."""
    if len(idx):
        y, frame = run.y[idx], run.mode.frame[idx]
        recentre(y, frame, run.params["body_mass"][idx])
        run.y[idx], run.mode.frame[idx] = y, frame


def _integrate(run: _Run, should_stop: Callable[[], bool] | None = None) -> None:
    """The numpy stepping loop: every sample of ``run`` in lock-step, masked as they finish."""
    check = _stop_check(should_stop)
    model, params = run.model, run.params
    B = run.B
    all_idx = np.arange(B)
    _scheduled_actions(run, all_idx)
    k, aux, ev = run.end_eval(run.t, run.y, run.mode, params)
    k, aux, ev = _settle(run, all_idx, k, aux, ev)
    q = aux.power.copy()
    rows = _metrics(run, all_idx, aux)
    if run.adaptive and model.clearance.n_pair:
        run.cl_rate, run.row_rate = _clearance_rate(run, all_idx, k, rows)
        run.row_now = rows
    _record(run, all_idx, aux)
    active = np.ones(B, bool)
    while active.any():
        if check is not None:
            check()
        idx = np.flatnonzero(active)
        run.attempts[idx] += 1
        over = run.attempts[idx] > model.max_attempts
        if over.any():
            _fail(run, idx[over], run.t[idx[over]],
                  lambda t: f"more than {model.max_attempts:.0f} dopri5 steps at t = {t:.6g} s ({ATTEMPTS_PER_DT}"
                            f" per dt of t_end, the work bound of SPEC 16): rtol {model.rtol:g} needs steps far"
                            f" below dt = {model.dt:g} s")
            active[idx[over]] = False
            continue
        full = len(idx) == B
        sub = _identity if full else _rows(idx)
        p = run.params_of(idx)
        mode = run.mode if full else run.mode.take(idx)
        t0, y0, k0, q0, ev0 = sub(run.t), sub(run.y), sub(k), sub(q), sub(ev)
        h, h0 = _step_size(run, idx, t0, mode, p)
        t1 = t0 + h
        nxt = _next_times(run, idx, t0, mode, p)
        t1 = np.where(np.abs(t1 - nxt) <= run.tol, nxt, t1)
        f = run.f(mode, p)
        # a dopri5 trial too long for the dynamics may overflow: it is rejected, not a fault
        with np.errstate(over="ignore", invalid="ignore") if run.adaptive else contextlib.nullcontext():
            y1, dq, ks, qs = integrator.stages(f, t0, y0, h, k0, q0, run.tableau)
            k1, aux1, ev1 = run.end_eval(t1, y1, mode, p)
            accepted = _control(run, idx, t0, y0, y1, h, h0, ks, k1) if run.adaptive else np.ones(len(idx), bool)
        k_end = k1
        sign0, live = events.live(ev0, run.lay.kink)
        crossing = live & (sign0 * ev1 < 0.0)
        crossed = crossing.any(axis=1) & accepted
        if crossed.any():
            c = np.flatnonzero(crossed)
            y1, k1, aux1, ev1, t1, dq = _locate(run, c, (t0, y0, k0, q0, ev0, h), sign0, live, crossing, mode, p,
                                                (y1, k1, aux1, ev1, t1, dq), (ks, qs))
        fired = live & (sign0 * ev1 < 0.0)
        bad = ~(np.isfinite(y1).all(axis=(1, 2)) & np.isfinite(k1).all(axis=(1, 2))) & accepted
        _fail(run, idx[bad], t0[bad], lambda t: f"non-finite state at t = {t:.6g} s (singular or diverging dynamics)")
        good = ~bad & accepted
        gi = idx[good]
        if run.adaptive and model.clearance.n_pair:     # before t0 and y0 (views of the run's arrays) move
            g = np.flatnonzero(good)
            span = ((t0[g], y0[g], h[g], [x[g] for x in ks], k_end[g]), (t1[g] - t0[g]) / h[g])
        run.t[gi], run.y[gi] = t1[good], y1[good]
        run.steps[gi] += 1
        run.work[gi] += dq[good]
        aux_g = _take_aux(aux1, good)
        cl_start = run.cl_now[gi].copy()
        rows = _metrics(run, gi, aux_g)
        if run.adaptive and model.clearance.n_pair:
            _between(run, gi, *span, cl_start, k1[good], rows)
        # actions: state events, then the scheduled releases at the new time
        mode_g = run.mode.take(gi)
        released_j, released_b = events.apply(fired[good], mode_g, run.lay)
        run.mode.put(gi, mode_g)
        _mark_released(run, gi, released_j, released_b)
        changed = fired[good].any(axis=1) | _scheduled_actions(run, gi)
        kg, evg = k1[good], ev1[good]
        if changed.any():
            ci = gi[changed]
            kc, auxc, evc = run.end_eval(run.t[ci], run.y[ci], run.mode.take(ci), params.take(ci))
            kc, auxc, evc = _settle(run, ci, kc, auxc, evc)
            kg[changed], evg[changed] = kc, evc
            aux_g = _put_aux(aux_g, changed, auxc)
        k[gi], ev[gi], q[gi] = kg, evg, aux_g.power
        _recentre(run, gi[~changed])
        _record(run, gi, aux_g)
        active[idx[run.status[idx] == FAILED]] = False      # non-finite (bad) or below the smallest step
        active[gi] = run.t[gi] < model.t_end - run.tol


def _step_size(run: _Run, idx, t, mode: Mode, p) -> tuple[np.ndarray, np.ndarray]:
    """The step, shortened to the next scheduled event, and the step before that shortening: the
    contact step ``dt`` or the free-flight step (with dopri5, no more than the controller's proposal)."""
    busy = (mode.joint_engaged.any(axis=1) | mode.bushing_engaged.any(axis=1)
            | (mode.spring_contact & p["spring_enabled"]).any(axis=1)
            | (mode.pusher_contact & p["pusher_enabled"]).any(axis=1)
            | thrusters.burning(t, run.model, p, mode).any(axis=1))
    h = np.where(busy, run.model.dt, run.model.free_flight_dt)
    if run.adaptive:
        h = np.minimum(h, run.h_next[idx])
    return np.minimum(h, _next_times(run, idx, t, mode, p) - t), h


def _control(run: _Run, idx, t0, y0, y1, h, h0, ks, k1) -> np.ndarray:
    """dopri5: accept or reject the steps (``core.control``), set the next proposals; a sample whose
    step would fall below ``MIN_STEP`` dt (or about 10 ulp of t) fails."""
    m = run.model
    norm = control.error_norm(h, y0, y1, ks, k1, m.rtol, m.atol)
    accepted = norm < 1.0
    run.h_next[idx] = control.next_step(h, h0, norm, run.rejected[idx])
    run.rejected[idx] = ~accepted
    small = ~accepted & (run.h_next[idx] < np.maximum(control.MIN_STEP * m.dt, control.ULPS * np.abs(t0)))
    _fail(run, idx[small], t0[small], lambda t: f"step size below {control.MIN_STEP:g} dt at t = {t:.6g} s for rtol"
                                                f" {m.rtol:g}, atol {m.atol:g} (singular or diverging dynamics)")
    return accepted


def _fail(run: _Run, rows: np.ndarray, t: np.ndarray, why: Callable[[float], str]) -> None:
    """Mark the samples ``rows (k,)`` failed, each with ``why`` of its time ``t (k,)``."""
    run.status[rows] = FAILED
    for i, ti in zip(rows, t, strict=True):
        run.error[i] = why(float(ti))


def _next_times(run: _Run, idx, t, mode: Mode, p) -> np.ndarray:
    return events.next_scheduled(t, mode, p, run.tol, [run.next_hist[idx], np.full(len(t), run.model.t_end)])


def _locate(run: _Run, c, start, sign0, live, crossing, mode: Mode, p, end, stages):
    """Cut the steps of samples ``c`` at the first root of their live event columns.

    Illinois-modified regula falsi on ``phi(theta) = min_e sign0_e * ev_e(t0 + theta h)`` over the
    live columns that have crossed at the step's end (``crossing``, a row per step of the loop; a
    column that has just fired starts the next step a hair above zero, and in the minimum over
    all live columns it bent the secant towards the step's start: 12 trials instead of 8). The step ends just past the root (the
    ``hi`` end of the bracket), where the fired columns are the live columns that have turned
    negative (``core.events.live`` gives the convention). The
    trial states are shorter steps of the same method from the step's start with rk4. With dopri5
    they are the step's dense output (``stages``: the step's stage derivatives and rates), one
    evaluation a trial instead of six, and the step is then retaken from its start to the
    bracket's end: the cut state is a fifth-order step's, not the fourth-order extension's (ten
    times less accurate: the kick-off's separation velocity was 1.6e-5 off at rtol 1e-6). Its
    columns decide what fires. The retaken step differs from the dense output by the step's error
    and may stop short of the root: it is then retaken once more, past it (``control.past_root``);
    a column still short fires at the start of the next step.
    """
    t0, y0, k0, q0, ev0, h = (a[c] for a in start)
    y1, k1, aux1, ev1, t1, dq = end
    pc, mc = p.take(c), mode.take(c)
    s0, lv, crossing = sign0[c], live[c], crossing[c]
    if run.adaptive:
        ks, qs = ([x[c] for x in group] for group in stages)
        k_end, q_end = k1[c], aux1.power[c]

    def phi(ev):
        return np.where(crossing, s0 * ev, np.inf).min(axis=1)

    lo, hi = np.zeros(len(c)), np.ones(len(c))
    f_lo, f_hi = phi(ev0), phi(ev1[c])
    best = (y1[c], k1[c], _take_aux(aux1, c), ev1[c], t1[c], dq[c])
    side = np.zeros(len(c), int)
    f = run.f(mc, pc)
    tol = (events.ROOT_ATOL + events.ROOT_RTOL * np.abs(t0)) / h
    for _ in range(events.MAX_ROOT_ITER):
        done = hi - lo <= tol
        if done.all():
            break
        theta = events.trial(lo, hi, f_lo, f_hi, tol)
        hh = theta * h
        if run.adaptive:
            yt, dqt = control.dense(y0, h, ks, k_end, theta), control.dense_increment(h, qs, q_end, theta)
        else:
            yt, dqt = integrator.step(f, t0, y0, hh, k0, q0, run.tableau)
        tt = t0 + hh
        kt, auxt, evt = run.end_eval(tt, yt, mc, pc)
        ft = phi(evt)
        neg = (ft < 0.0) & ~done
        pos = (ft >= 0.0) & ~done
        # Illinois: halve the retained end's value when the same end moves twice in a row
        f_lo = np.where(neg & (side == -1), 0.5 * f_lo, f_lo)
        f_hi = np.where(pos & (side == 1), 0.5 * f_hi, f_hi)
        hi, f_hi = np.where(neg, theta, hi), np.where(neg, ft, f_hi)
        lo, f_lo = np.where(pos, theta, lo), np.where(pos, ft, f_lo)
        side = np.where(neg, -1, np.where(pos, 1, side))
        best = _merge(best, neg, (yt, kt, auxt, evt, tt, dqt))
    if run.adaptive:
        # retaken to the bracket's end, and once more where that stops short of the root
        theta, ev_cut = np.where(hi < 1.0, hi, 0.0), best[3]
        for again in range(2):
            cut = theta > 0.0
            if not cut.any():
                break
            pcut, mcut = pc.take(np.flatnonzero(cut)), mc.take(np.flatnonzero(cut))
            tt = t0[cut] + theta[cut] * h[cut]
            yt, dqt = integrator.step(run.f(mcut, pcut), t0[cut], y0[cut], theta[cut] * h[cut], k0[cut], q0[cut],
                                      run.tableau)
            kt, auxt, evt = run.end_eval(tt, yt, mcut, pcut)
            best = _merge(best, cut, tuple(_spread(x, cut) for x in (yt, kt, auxt, evt, tt, dqt)))
            theta[cut] = 0.0 if again else control.past_root(hi[cut], lo[cut], ev0[cut], ev_cut[cut], evt, s0[cut],
                                                             lv[cut])
    y1, k1, ev1, t1, dq = y1.copy(), k1.copy(), ev1.copy(), t1.copy(), dq.copy()
    yb, kb, auxb, evb, tb, dqb = best
    y1[c], k1[c], ev1[c], t1[c], dq[c] = yb, kb, evb, tb, dqb
    mask = np.zeros(len(t1), bool)
    mask[c] = True
    return y1, k1, _put_aux(aux1, mask, auxb), ev1, t1, dq


def _spread(x, mask: np.ndarray):
    """Rows of ``x`` (one per True of ``mask``) placed at the True rows of a ``len(mask)`` array."""
    if isinstance(x, Aux):
        return Aux(*(_spread(a, mask) for a in x))
    out = np.zeros((len(mask),) + x.shape[1:], x.dtype)
    out[mask] = x
    return out


def _take_aux(aux: Aux, sel) -> Aux:
    return Aux(*(a[sel] for a in aux))


def _put_aux(aux: Aux, mask: np.ndarray, new: Aux) -> Aux:
    """``aux`` with the rows under ``mask`` replaced by ``new`` (one row per True)."""
    out = []
    for a, b in zip(aux, new, strict=True):
        a = a.copy()
        a[mask] = b
        out.append(a)
    return Aux(*out)


def _merge(best: tuple, mask: np.ndarray, new: tuple) -> tuple:
    out = []
    for a, b in zip(best, new, strict=True):
        if isinstance(a, Aux):
            out.append(Aux(*(np.where(mask.reshape((-1,) + (1,) * (x.ndim - 1)), y, x)
                             for x, y in zip(a, b, strict=True))))
        else:
            out.append(np.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), b, a))
    return tuple(out)


def _scheduled_actions(run: _Run, gi: np.ndarray) -> np.ndarray:
    """Release the joints and bushings, and start the thrusters, whose time has come."""
    t = run.t[gi][:, None] + run.tol
    mode = run.mode
    rj = mode.joint_engaged[gi] & (run.params["joint_release_at"][gi] <= t)
    rb = mode.bushing_engaged[gi] & (run.params["bushing_release_at"][gi] <= t)
    mode.joint_engaged[gi] &= ~rj
    mode.bushing_engaged[gi] &= ~rb
    _mark_released(run, gi, rj, rb)
    # thrusters whose start has come (a release just now may have set a zero-delay start)
    ignite = ~mode.thruster_on[gi] & (mode.thruster_start[gi] <= t)
    mode.thruster_on[gi] |= ignite
    return rj.any(axis=1) | rb.any(axis=1) | ignite.any(axis=1)


def _mark_released(run: _Run, gi: np.ndarray, rj: np.ndarray, rb: np.ndarray) -> None:
    """Record release instants and start the thrusters waiting for these releases."""
    L = run.model.n_joint
    t = run.t[gi]
    rel = np.concatenate((rj, rb), axis=1)
    run.release[gi] = np.where(rel, t[:, None], run.release[gi])
    after = run.model.thruster_after_joint
    if len(after) and (after >= 0).any() and L:
        waiting = after >= 0
        trig = np.zeros((len(gi), len(after)), bool)
        trig[:, waiting] = rj[:, after[waiting]]
        start = t[:, None] + run.params["thruster_delay"][gi]
        run.mode.thruster_start[gi] = np.where(trig, start, run.mode.thruster_start[gi])


def _settle(run: _Run, gi: np.ndarray, k, aux: Aux, ev):
    """Apply mode events already due at the current instant (a force above its limit at t = 0
    or right after another release), until the mode agrees with the state."""
    not_kink = ~run.lay.kink
    for _ in range(4 * run.lay.n + 1):
        due = (ev < 0.0) & not_kink
        rows = due.any(axis=1)
        if not rows.any():
            break
        ci = gi[rows]
        mode_c = run.mode.take(ci)
        rj, rb = events.apply(due[rows], mode_c, run.lay)
        run.mode.put(ci, mode_c)
        _mark_released(run, ci, rj, rb)
        _scheduled_actions(run, ci)
        kc, auxc, evc = run.end_eval(run.t[ci], run.y[ci], mode_c, run.params.take(ci))
        k, ev = k.copy(), ev.copy()
        k[rows], ev[rows] = kc, evc
        aux = _put_aux(aux, rows, auxc)
    return k, aux, ev


def _metrics(run: _Run, gi: np.ndarray, aux: Aux) -> np.ndarray:
    """Fold the state at the end of an accepted step (or at t = 0) into the running metrics;
    returns the clearance rows' distances there ``(len(gi), C)``."""
    run.redundant[gi] |= aux.redundant
    force = np.concatenate((aux.joint_force, aux.bushing_force), axis=1)
    moment = np.concatenate((aux.joint_moment, aux.bushing_moment), axis=1)
    drift = np.concatenate((aux.joint_drift, aux.bushing_gap), axis=1)
    drift_rot = np.concatenate((aux.joint_drift_rot, aux.bushing_turn), axis=1)
    run.f_max[gi] = np.maximum(run.f_max[gi], force)
    run.m_max[gi] = np.maximum(run.m_max[gi], moment)
    load = np.concatenate((aux.joint_load, aux.bushing_load), axis=1)
    run.load_max[gi] = np.maximum(run.load_max[gi], load)
    run.load_min[gi] = np.minimum(run.load_min[gi], load)
    run.drift[gi] = np.maximum(run.drift[gi], drift)
    run.drift_rot[gi] = np.maximum(run.drift_rot[gi], drift_rot)
    if not run.model.clearance.n_pair:
        return np.zeros((len(gi), 0))
    rows = clearance.rows(kinematics(run.y[gi]), run.model.clearance, run.params_of(gi))
    cl = clearance.least(rows, run.model.clearance.starts)
    better = cl < run.cl_min[gi] - clearance.MIN_TIME_TIE
    run.cl_time[gi] = np.where(better, run.t[gi][:, None], run.cl_time[gi])
    run.cl_min[gi] = np.minimum(run.cl_min[gi], cl)
    run.cl_now[gi] = cl
    return rows


def _clearance_rate(run: _Run, gi: np.ndarray, k: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(len(gi), P)`` clearance rates of the current states of samples ``gi`` (derivatives ``k``),
    forward-differenced over ``closest.RATE_STEP`` dt (``cl_now`` holds the clearances), and
    ``(len(gi), C)`` each row's rate (``rows`` their distances, from ``_metrics``)."""
    eps = closest.RATE_STEP * run.model.dt
    cm = run.model.clearance
    moved = clearance.rows(kinematics(run.y[gi] + eps * k), cm, run.params_of(gi))
    return (clearance.least(moved, cm.starts) - run.cl_now[gi]) / eps, (moved - rows) / eps


def _between(run: _Run, gi: np.ndarray, step: tuple, theta_end: np.ndarray, cl_start: np.ndarray,
             k_now: np.ndarray, rows_now: np.ndarray) -> None:
    """Fold the clearance minima inside the accepted dopri5 steps of samples ``gi`` (``core.closest``)
    into the running minima; ``step`` is (t0, y0, h, the stage derivatives, the end derivative),
    ``k_now`` the derivatives at the steps' (possibly cut) ends, ``rows_now`` the rows' distances there."""
    t0, y0, h, ks, k1 = step
    p = run.params_of(gi)
    cm = run.model.clearance
    rate, row_rate = _clearance_rate(run, gi, k_now, rows_now)
    search = (run.cl_rate[gi] < 0.0) & (rate > 0.0)
    rows_start = run.row_now[gi]
    reach = closest.reaching(rows_start, run.row_rate[gi], row_rate, theta_end * h,
                             np.minimum(cl_start, run.cl_now[gi]), cm.starts) & ~search
    run.cl_rate[gi], run.row_now[gi], run.row_rate[gi] = rate, rows_now, row_rate
    if not (search | reach).any():
        return

    def at(rows, theta):
        y = control.dense(y0[rows], h[rows], [k[rows] for k in ks], k1[rows], theta)
        return clearance.rows(kinematics(y), cm, p.take(rows))

    tol = (events.ROOT_ATOL + events.ROOT_RTOL * np.abs(t0)) / h
    best, where = closest.between(at, rows_start, rows_now, theta_end, search | reach, tol, cm.starts, reach)
    better = best < run.cl_min[gi] - clearance.MIN_TIME_TIE
    run.cl_time[gi] = np.where(better, (t0 + where.T * h).T, run.cl_time[gi])
    run.cl_min[gi] = np.minimum(run.cl_min[gi], best)


def _record(run: _Run, gi: np.ndarray, aux: Aux) -> None:
    """History points of the chosen samples that have reached their next history time."""
    t = run.t[gi]
    due = t >= run.next_hist[gi] - run.tol
    run.next_hist[gi] = np.where(due, np.minimum(
        (np.floor(t / run.model.history_dt + 0.5) + 1.0) * run.model.history_dt, run.model.t_end),
        run.next_hist[gi])
    sel = due & run.hist_mask[gi]
    if not sel.any():
        return
    h = run.history
    rows = gi[sel]
    h.sample.append(rows)
    h.t.append(t[sel])
    h.y.append(inertial(run.y[rows], t[sel], run.mode.frame[rows], run.params["stack_velocity"][rows]))
    h.joint_force.append(np.concatenate((aux.joint_force, aux.bushing_force), axis=1)[sel])
    h.joint_moment.append(np.concatenate((aux.joint_moment, aux.bushing_moment), axis=1)[sel])
    h.joint_load.append(np.concatenate((aux.joint_load, aux.bushing_load), axis=1)[sel])
    if run.model.clearance.n_pair:
        h.clearance.append(clearance.evaluate(kinematics(run.y[rows]), run.model.clearance,
                                              run.params.take(rows)))
    else:
        h.clearance.append(np.zeros((len(rows), 0)))


def _in_order(h: History) -> History:
    """``h`` as one entry per field in (sample, t) order, whichever engine recorded it (the numpy
    path records batch-wise, step by step; the kernel sample by sample)."""
    if not h.t:
        return h
    by = np.lexsort((np.concatenate(h.t), np.concatenate(h.sample)))
    return History(**{name: [np.concatenate(getattr(h, name))[by]]
                      for name in ("sample", "t", "y", "joint_force", "joint_moment", "joint_load", "clearance")})


def _cg_history(run: _Run, h: History) -> History:
    """The history's states as the bodies' cgs, and their masses (``core.propellant``)."""
    if not h.t:
        return h
    rows, t = h.sample[0], h.t[0]
    fixed = run.model.body_fixed
    if not run.model.propellant_body.any():
        h.mass = [np.where(fixed, np.nan, run.params["body_mass"][rows])]
        return h
    p = run.params.take(rows)
    mp = propellant.after_run(t, run.model, p, run.release[rows])
    h.y = [propellant.cg_state(h.y[0], mp)]
    h.mass = [np.where(fixed, np.nan, mp.mass)]
    return h


def _result(run: _Run) -> Result:
    model, params = run.model, run.params
    end = propellant.after_run(run.t, model, params, run.release)
    q = run.y[..., QUAT]
    a = np.concatenate((model.joint_body_a, model.bushing_body_a)).astype(int)
    b = np.concatenate((model.joint_body_b, model.bushing_body_b)).astype(int)
    loc = np.concatenate((params["joint_location"], params["bushing_location"]), axis=1)
    loc_b = np.concatenate((params["joint_location_b"], params["bushing_location"]), axis=1)
    sep, rate = point_separation(run.y, a, b, loc, params["body_cg"], loc_b)
    rel0 = quat.multiply(quat.conjugate(run.q0[:, a]), run.q0[:, b])
    rel = quat.angle(quat.multiply(quat.conjugate(rel0), quat.multiply(quat.conjugate(q[:, a]), q[:, b])))
    warnings = [["redundant constraints: joint loads are the minimum-norm split"] if r else []
                for r in run.redundant]
    failed = run.status == FAILED
    ke = kinetic_energy(run.y, params["body_mass"], params["body_inertia"])
    error = ke - run.ke0 - run.work[:, 0]
    # below the rounding of the kinetic energy itself no change can be measured: a sample on
    # which nothing works (a stack at 1.8 km/s, the bodies held still) is not a 0/0
    scale = np.maximum(run.work[:, 1], ROUNDING * np.maximum(ke, run.ke0))
    error_rel = np.where(scale > 0.0, error / np.where(scale > 0.0, scale, 1.0), 0.0)
    # mass leaves a burning body: the balance of kinetic energy and work does not hold (SPEC 13)
    variable = (params["propellant_mass"] > 0.0).any(axis=1)
    error, error_rel = np.where(variable, np.nan, error), np.where(variable, np.nan, error_rel)
    nan_if_failed = lambda x: np.where(failed.reshape((-1,) + (1,) * (x.ndim - 1)), np.nan, x)  # noqa: E731
    return Result(
        joint_names=tuple(model.joint_names) + tuple(model.bushing_names),
        status=run.status, error=run.error, warnings=warnings,
        clearance_min=nan_if_failed(run.cl_min), clearance_min_time=nan_if_failed(run.cl_time),
        joint_force_max=nan_if_failed(run.f_max), joint_moment_max=nan_if_failed(run.m_max),
        joint_load_max=nan_if_failed(run.load_max), joint_load_min=nan_if_failed(run.load_min),
        joint_release_time=run.release, joint_drift_max=nan_if_failed(run.drift),
        joint_rotation_drift_max=nan_if_failed(run.drift_rot),
        separation_distance_end=nan_if_failed(sep), separation_velocity_end=nan_if_failed(rate),
        relative_angle_end=nan_if_failed(rel),
        y_end=propellant.cg_state(inertial(run.y, run.t, run.mode.frame, params["stack_velocity"]), end),
        t_end=run.t, steps=run.steps,
        energy_error=nan_if_failed(error), energy_error_rel=nan_if_failed(error_rel),
        history=_cg_history(run, _in_order(run.history)),
        mass_end=nan_if_failed(np.where(model.body_fixed, np.nan, end.mass)),     # the ground has none
        propellant_end=nan_if_failed(np.where(model.body_fixed, np.nan, np.maximum(end.remaining, 0.0))),
    )
