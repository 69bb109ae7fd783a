"""dopri5 (SPEC 14): the tableau, the controller against scipy's RK45, the clearance minimum between
step ends, accuracy against an independent solver, and the two engines' step sequences.

References and tolerances:
- the tableau's order conditions are exact rational identities, met to rounding (1e-15);
- scipy's ``RK45`` with its norm set to the largest component (SPEC 14's norm) takes the steps our
  controller must take: on a torque-free flight (no events, so nothing but the controller sets the
  steps) the step counts are equal and the end states agree to 1e-9 of their scale, while a step
  sequence off by one step moves them by the tolerance itself (1e-6 here);
- a flyby of two spinning bodies has a closed-form clearance; its minimum falls inside a step, and
  the dense-output search must find it to the integration's accuracy (1e-7 m at rtol 1e-8), where
  rk4 reading step ends misses it by 7.7e-6 m at the same dt;
- against scipy's DOP853 at rtol 1e-12 (``bench/engine.py``'s event-by-event driver), dopri5 at rtol
  1e-10 gives the stage_skirt kick-off's separation velocity and tip-off rate to 1e-8.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate._ivp.rk as scipy_rk
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from campaign.sampling import Design
from core import closest, control, events
from core.dynamics import Mode, rhs
from core.simulate import simulate
from core.tableau import DOPRI5
from jettison import examples
from scenario.compile import compile_scenario
from scenario.problems import ScenarioError
from scenario.validation import load, validate
from tests.helpers import two_bodies

ENGINES = ("numpy", "numba")


def test_tableau_order_conditions():
    """Fifth order for b, fourth for the embedded weights b - e, and a dense output that ends on y1."""
    c, a, b = np.array(DOPRI5.c + (1.0,)), np.zeros((7, 7)), np.array(DOPRI5.b + (0.0,))
    a[:6, :6] = DOPRI5.a
    a[6, :6] = DOPRI5.b                       # first same as last: stage 7 is the end
    np.testing.assert_allclose(a.sum(axis=1), c, atol=1e-15)
    conditions = [(lambda w: w.sum(), 1.0), (lambda w: w @ c, 1 / 2), (lambda w: w @ c**2, 1 / 3),
                  (lambda w: w @ (a @ c), 1 / 6), (lambda w: w @ c**3, 1 / 4), (lambda w: w @ (c * (a @ c)), 1 / 8),
                  (lambda w: w @ (a @ c**2), 1 / 12), (lambda w: w @ (a @ a @ c), 1 / 24)]
    fifth = [(lambda w: w @ c**4, 1 / 5), (lambda w: w @ (c**2 * (a @ c)), 1 / 10), (lambda w: w @ (a @ c**3), 1 / 20),
             (lambda w: w @ (a @ a @ a @ c), 1 / 120), (lambda w: w @ ((a @ c) ** 2), 1 / 20)]
    embedded = b - np.array(DOPRI5.e)
    for f, value in conditions:
        assert f(b) == pytest.approx(value, abs=1e-15)
        assert f(embedded) == pytest.approx(value, abs=1e-15)
    for f, value in fifth:
        assert f(b) == pytest.approx(value, abs=1e-15)
    assert abs(embedded @ c**4 - 1 / 5) > 1e-4      # the estimate is of order 4 only
    np.testing.assert_allclose(np.array(DOPRI5.dense).sum(axis=1), b, atol=1e-15)


def test_kernel_forms_of_the_controller_and_dense_output_match_the_numpy_forms():
    """Term by term on random states: the error norm, the next step, the dense output and the
    event bracket's trial."""
    rng = np.random.default_rng(3)
    B, N = 5, 3
    y0, y1, k1 = rng.normal(size=(3, B, N, 13))
    ks = list(rng.normal(size=(6, B, N, 13)))
    h, theta = rng.uniform(1e-4, 1e-1, B), rng.uniform(0.0, 1.0, B)
    norm = control.error_norm(h, y0, y1, ks, k1, 1e-6, 1e-9)
    dense = control.dense(y0, h, ks, k1, theta)
    for i in range(B):
        S = np.stack([np.zeros((N, 13))] + [k[i] for k in ks[1:]])
        assert control.fused_error_norm(h[i], y0[i], y1[i], ks[0][i], S, k1[i], 1e-6, 1e-9) == pytest.approx(
            norm[i], rel=1e-14)
        out = np.zeros((N, 13))
        control.fused_dense(y0[i], h[i], ks[0][i], S, k1[i], theta[i], out)
        np.testing.assert_allclose(out, dense[i], rtol=1e-13, atol=1e-15)
    for n, rejected in [(0.0, False), (0.3, False), (0.3, True), (1.7, False), (np.inf, True)]:
        ours = control.next_step(np.array([0.01]), np.array([0.02]), np.array([n]), np.array([rejected]))[0]
        assert control.fused_next_step(0.01, 0.02, n, rejected) == pytest.approx(ours, rel=1e-15)
    # the event bracket's next trial (core.events), on random brackets and tolerances
    lo = rng.uniform(0.0, 0.5, 50)
    hi = lo + 10.0 ** rng.uniform(-12, -0.5, 50)
    f_lo, f_hi, tol = rng.uniform(0.0, 1.0, 50), -rng.uniform(1e-9, 1.0, 50), 10.0 ** rng.uniform(-13, -10, 50)
    trials = events.trial(lo, hi, f_lo, f_hi, tol)
    for i in range(50):
        assert events.fused_trial(lo[i], hi[i], f_lo[i], f_hi[i], tol[i]) == trials[i]
    # a shortened step that could grow keeps the proposal it interrupted; one that must shrink does
    assert control.next_step(np.array([0.01]), np.array([0.5]), np.array([0.01]), np.array([False]))[0] == 0.5
    assert control.next_step(np.array([0.01]), np.array([0.5]), np.array([2.0]), np.array([False]))[0] < 0.01


def test_a_kickoff_costs_few_rejections():
    """The stage_skirt kick-off at rtol 1e-8: its springs are relaxed exactly at the end of their
    stroke, and a law clipped at zero there put a kink inside the steps over it (14 rejected steps
    of 50); continued smoothly up to the event's root, 3 of 32."""
    import core.simulate as simulate_module
    sc = load(examples.path("stage_skirt.yaml"))
    doc = sc.model_dump(mode="json", exclude_none=True)
    doc["simulation"].update(integrator="dopri5", rtol=1e-8, atol=1e-11, dt=0.05)
    model, params = compile_scenario(validate(doc))
    tries = []
    real = simulate_module._control

    def counting(run, idx, *args):
        accepted = real(run, idx, *args)
        tries.append(bool(accepted[0]))
        return accepted

    simulate_module._control = counting
    try:
        res = simulate(model, params, engine="numpy")
    finally:
        simulate_module._control = real
    assert res.steps[0] == sum(tries)
    assert len(tries) - sum(tries) <= 5, tries


def dispersed_kickoff(n: int, rtol: float):
    """``n`` dispersed stage_skirt samples with dopri5 (their four springs leave at four times)."""
    sc = load(examples.path("stage_skirt.yaml"))
    doc = sc.model_dump(mode="json", exclude_none=True)
    doc["simulation"].update(integrator="dopri5", rtol=rtol, atol=1e-3 * rtol, dt=0.05)
    sc = validate(doc)
    return compile_scenario(sc, Design.of(sc).inputs(np.arange(1, n + 1)), n)


@pytest.mark.parametrize("rtol", [1e-6, 1e-8, 1e-10])
def test_a_step_cut_at_an_event_fires_it(rtol):
    """A cut step is retaken to the bracket's end from the dense output, and the retaken end,
    differing from the dense output by the step's error, stopped short of the root at every
    spring's end of stroke: the event then fired at the start of the next step, after a full step,
    a bracket and a retaken step of a few ulps (349 evaluations a sample at rtol 1e-8, 257 now).
    Every cut now ends past a root: some live column fires (``control.past_root``)."""
    import core.simulate as simulate_module
    model, params = dispersed_kickoff(8, rtol)
    real, cuts = simulate_module._locate, []

    def spy(run, c, start, sign0, live, *args):
        out = real(run, c, start, sign0, live, *args)
        ev1 = out[3]
        cuts.extend((live[c] & (sign0[c] * ev1[c] < 0.0)).any(axis=1).tolist())
        return out

    simulate_module._locate = spy
    try:
        simulate(model, params, engine="numpy")
    finally:
        simulate_module._locate = real
    assert len(cuts) >= 4 * 8 and all(cuts), (len(cuts), cuts.count(False))


def test_past_root_retakes_past_the_root_of_a_column_whose_slope_is_off_by_up_to_half():
    """``past_root`` extends by twice the secant's distance, plus the bracket: on a retaken
    trajectory whose column is linear with a slope of ``kappa`` times the secant's, the new end is
    past the root for every kappa above 1/2, and never past the whole step."""
    rng = np.random.default_rng(11)
    n = 2000
    hi, g0, g_cut = rng.uniform(1e-3, 1.0, n), rng.uniform(1e-4, 1.0, n), -rng.uniform(1e-12, 1e-1, n)
    lo = hi - rng.uniform(0.0, 1e-9, n) * hi
    g_end = rng.uniform(0.0, 1e-6, n) * (g0 - g_cut)
    kappa = rng.uniform(0.501, 10.0, n)
    one, live = np.ones((n, 1)), np.ones((n, 1), bool)
    theta = control.past_root(hi, lo, g0[:, None], g_cut[:, None], g_end[:, None], one, live)
    slope = -kappa * (g0 - g_cut) / hi
    inside = theta < 1.0
    assert inside.mean() > 0.9 and (theta <= 1.0).all() and (theta > hi).all()
    assert (g_end + slope * (theta - hi))[inside].max() < 0.0
    # a retaken end that has crossed fires now: no second retake
    assert (control.past_root(hi, lo, g0[:, None], g_cut[:, None], -g_end[:, None] - 1e-12, one, live) == 0.0).all()
    for i in range(20):
        assert control.fused_past_root(hi[i], lo[i], g0[i:i + 1], g_cut[i:i + 1], g_end[i:i + 1], one[i],
                                       live[i]) == pytest.approx(theta[i], rel=1e-15)


def free_flight(rtol: float) -> dict:
    doc = two_bodies([], [], t_end=4.0, dt=0.5, history_every=100)
    doc["bodies"][1]["inertia"] = [150.0, 300.0, 350.0, 20.0, -10.0, 5.0]     # a tumbling, not a spinning, body
    doc["stack"] = {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": {"quaternion": [1, 0, 0, 0]},
                    "angular_velocity": [0.3, -0.5, 0.8]}
    doc["environment"] = {"gravity": {"model": "none"}}
    doc["simulation"].update(integrator="dopri5", rtol=rtol, atol=rtol * 1e-3)
    return doc


@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_the_controller_takes_scipys_rk45_steps(monkeypatch, rtol):
    model, params = compile_scenario(validate(free_flight(rtol)))
    results = {e: simulate(model, params, engine=e) for e in ENGINES}
    from core.bodies import initial_state
    y0 = initial_state(params["body_cg"], np.zeros((1, 3)), np.zeros((1, 3)), params["stack_quaternion"],
                       params["stack_rate"])[0]
    mode = Mode(np.zeros((1, 0), bool), np.zeros((1, 0), bool), np.zeros((1, 0), bool), np.zeros((1, 0), bool),
                np.full((1, 0), np.inf), np.zeros((1, 0), bool), params["stack_position"].copy(), np.zeros((1, 2), bool))

    def f(t, y):
        return rhs(np.array([t]), y.reshape(1, 2, 13), mode, model, params, want_aux=False)[0].ravel()

    monkeypatch.setattr(scipy_rk, "norm", lambda x: np.abs(x).max())
    sol = solve_ivp(f, (0.0, model.t_end), y0.ravel(), method="RK45", rtol=rtol, atol=rtol * 1e-3,
                    first_step=model.t_end, max_step=model.history_dt)
    end = sol.y[:, -1].reshape(2, 13)
    for engine, res in results.items():
        assert res.steps[0] == len(sol.t) - 1, engine
        # the engines' frame: positions relative to the stack's initial motion (zero here)
        np.testing.assert_allclose(res.y_end[0][:, 3:6], end[:, 3:6], rtol=0, atol=1e-9 * np.abs(end[:, 3:6]).max())
        np.testing.assert_allclose(res.y_end[0][:, 10:13], end[:, 10:13], rtol=0, atol=1e-9)
    assert len(sol.t) > 6       # the controller, not the largest step, set the steps


W = 1.0     # rad/s about z, a principal axis of both bodies: steady spin, straight cg lines
CENTRES = [[-0.39, -1.4, 0.27], [0.32, 1.22, -0.05]]
CG = [[-1.0, 0.0, 0.0], [1.2, 0.1, -0.05]]


def flyby(integrator: str, dt: float) -> dict:
    doc = two_bodies([], [], t_end=3.0, dt=dt, history_every=1000)
    doc["stack"] = {"position": [0, 0, 0], "velocity": [0, 0, 0], "attitude": {"quaternion": [1, 0, 0, 0]},
                    "angular_velocity": [0, 0, W]}
    for body, centre, radius in zip(doc["bodies"], CENTRES, (0.3, 0.2), strict=True):
        body["geometry"] = [{"name": "s", "type": "sphere", "center": centre, "radius": radius}]
    doc["clearance"] = [{"name": "gap", "between": ["a.s", "b.s"]}]
    doc["environment"] = {"gravity": {"model": "none"}}
    doc["simulation"]["integrator"] = integrator
    return doc


def flyby_clearance(t: float) -> float:
    """Closed form: each cg moves at w x r from its stack position, each body spins at w about z."""
    c, s = np.cos(W * t), np.sin(W * t)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    omega = np.array([0.0, 0.0, W])
    pts = [np.array(g) + np.cross(omega, g) * t + Rz @ (np.array(x) - g) for g, x in zip(CG, CENTRES, strict=True)]
    return float(np.linalg.norm(pts[1] - pts[0]) - 0.5)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_clearance_minimum_inside_a_step_is_found(engine):
    ref = minimize_scalar(flyby_clearance, bracket=(1.5, 1.8, 2.1), tol=1e-12)
    assert 1.7 < ref.x < 1.9
    res = simulate(*compile_scenario(validate(flyby("dopri5", 0.1))), engine=engine)
    assert res.steps[0] < 30        # long free-flight steps: the minimum is inside one
    assert res.clearance_min[0, 0] == pytest.approx(ref.fun, abs=1e-7)
    assert res.clearance_min_time[0, 0] == pytest.approx(ref.x, abs=1e-5)
    # rk4 at a tenth of that step reads its step ends only, and is 7.7e-6 m off
    coarse = simulate(*compile_scenario(validate(flyby("rk4", 0.01))), engine=engine)
    assert coarse.clearance_min[0, 0] - ref.fun > 1e-6


def test_the_search_keeps_the_lowest_of_several_local_minima():
    """A clearance with two dips in one step (a min over rows): the grid finds the deeper."""
    f = lambda th: np.minimum(0.3 + (th - 0.15) ** 2, 0.1 + 4.0 * (th - 0.7) ** 2)   # noqa: E731
    at = lambda rows, th: f(th)[:, None]                                                 # noqa: E731
    one = np.ones(1)
    best, where = closest.between(at, f(0 * one)[:, None], f(one)[:, None], one, np.ones((1, 1), bool), 1e-12 * one)
    assert best[0, 0] == pytest.approx(0.1, abs=1e-12)
    assert where[0, 0] == pytest.approx(0.7, abs=1e-6)


@pytest.mark.parametrize("fall", [0.02, 0.002])
def test_the_search_finds_a_kinked_minimum(fall):
    """A clearance falling slowly and rising steeply past a kink (the nearest of a ring's points
    changes), its minimum 0.1 at 0.1397 of the step: Brent's method finds it to the flatness of a
    minimum (FLAT of the step). A search that took every parabolic step it could crept a
    thousandth of the bracket a trial and stopped 1.4e-4 and 5.5e-5 above it after 60 trials;
    on dispersed kick-offs it left minima up to 3e-5 m above rk4's at dt 1e-5."""
    f = lambda th: 0.1 + np.maximum(-fall * (th - 0.1397), 2.0 * (th - 0.1397))      # noqa: E731
    trials = []

    def at(rows, th):
        trials.append(len(rows))
        return f(th)[:, None]
    one = np.ones(1)
    best, where = closest.between(at, f(0 * one)[:, None], f(one)[:, None], one, np.ones((1, 1), bool), 1e-12 * one)
    assert best[0, 0] == pytest.approx(0.1, abs=2.0 * closest.FLAT * 2.0)
    assert where[0, 0] == pytest.approx(0.1397, abs=2.0 * closest.FLAT)
    assert len(trials) < 50


def two_rows(th: np.ndarray) -> np.ndarray:
    """Two rows of one pair ``(n, 2)``: a shallow smooth dip to 0.2 at 0.118 of the step, by the
    grid's lowest point (1/9), and a slow fall to a kink 0.3 mm deeper at 0.203 (a ring's point
    leaving a tube's end), in the same bracket of the grid."""
    return np.stack([0.2 + (th - 0.118) ** 2, 0.1997 + np.maximum(0.03 * (0.203 - th), 5.0 * (th - 0.203))], axis=1)


def test_each_nearest_row_is_searched_on_its_own():
    """Brent's method is local: on the pair's clearance (the least of its rows) it stops in the first
    dip. Each row nearest at the bracket's points is searched on its own, and the second row's kink
    is found, to the flatness of a minimum in time and 5 times that in value (its steeper slope)."""
    one = np.ones(1)
    least = lambda th: two_rows(th).min(axis=1)                                           # noqa: E731
    best, where = closest.between(lambda rows, th: two_rows(th), two_rows(0 * one), two_rows(one), one,
                                  np.ones((1, 1), bool), 1e-12 * one, np.array([0]))
    assert where[0, 0] == pytest.approx(0.203, abs=2.0 * closest.FLAT)
    assert best[0, 0] == pytest.approx(0.1997, abs=10.0 * closest.FLAT)
    # the premise: the least searched as one function from the same bracket stops at 0.2
    span = one / (closest.GRID + 1)
    _, fx = closest._search(lambda idx, u: least(u), np.arange(1), span, span, least(0 * span), least(span),
                            least(2 * span), 0.5 * (1e-12 + closest.FLAT) * one)
    assert fx[0] == pytest.approx(0.2, abs=1e-9)


def test_a_row_can_flag_a_pair_whose_own_rates_do_not():
    """``reaching``: a pair rising at both ends of a 1 s step, with a second row 0.05 mm above its
    nearest and falling at 0.5 mm/s at the start (a ring rolling in a tube: the next point takes
    over): carried on for the step it would pass 0.45 mm below the ends, so the pair is flagged; a
    row that does not fall at the start, or does not rise at the end, or would not get below the
    ends at its start rate, does not flag it."""
    starts = np.array([0])
    low = np.array([[0.14854]])
    one = np.ones(1)
    flag = lambda d0, r0, r1: closest.reaching(np.array([[0.14854, d0]]), np.array([[0.002, r0]]),   # noqa: E731
                                               np.array([[1.46, r1]]), one, low, starts)[0, 0]
    assert flag(0.14859, -0.0005, 1.46)
    assert not flag(0.14859, +0.0005, 1.46)
    assert not flag(0.14859, -0.0005, -0.1)
    assert not flag(0.14859, -0.00004, 1.46)       # 0.14855 at the end of its line: above the ends


# dispersed stage_skirt samples (their index in its design) whose last dopri5 step is 1 s of free
# flight with the clearance minimum inside; the value the search on the pair's least reported
RING_CASES = {1289: (0.13381, "one ring point dips to 0.13381 m, then another falls to 0.13355 m where it passes"
                              " the skirt's end: two dips in one bracket of the grid"),
              1206: (0.14811, "the clearance rises at the step's start while the next ring point, 0.05 mm"
                              " farther, falls: the ring rolls and dips to 0.14797 m inside")}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("index", sorted(RING_CASES))
def test_a_ring_in_the_skirt_inside_a_long_step(index, engine):
    """The reference is rk4 at dt 1e-5 reading its step ends (off by at most the clearance rate, 0.2
    m/s, times dt: 2e-6 m; its time is the first step end within ``MIN_TIME_TIE`` of its least,
    up to 1e-4 s before the bottom of a smooth dip); the search before this reported the minima
    of ``RING_CASES``, 1.4e-4 and 2.7e-4 m high."""
    sc = load(examples.path("stage_skirt.yaml"))
    doc = sc.model_dump(mode="json", exclude_none=True)
    doc["sampling"]["samples"] = index + 1
    drawn = Design.of(validate(doc)).inputs(np.array([index]))
    fine = dict(doc, simulation={**doc["simulation"], "dt": 1e-5})
    ref = simulate(*compile_scenario(validate(fine), drawn, 1), engine="numba")
    doc["simulation"].update(integrator="dopri5", rtol=1e-8, atol=1e-11, dt=0.05)
    res = simulate(*compile_scenario(validate(doc), drawn, 1), engine=engine)
    assert res.steps[0] < 40
    assert ref.clearance_min[0, 0] < RING_CASES[index][0] - 1e-4
    assert res.clearance_min[0, 0] == pytest.approx(ref.clearance_min[0, 0], abs=2e-6)
    assert res.clearance_min_time[0, 0] == pytest.approx(ref.clearance_min_time[0, 0], abs=2e-4)


def test_a_plateau_is_its_own_minimum():
    """A ring coaxial in a tube keeps its clearance to the last bits, and its rates at a step's
    ends can differ in sign by rounding: the grid's lowest point is the minimum, with no search."""
    trials = []

    def at(rows, th):
        trials.append(len(rows))
        return np.full((len(rows), 1), 0.15) * (1.0 + 1e-16 * th[:, None])
    one = np.ones(1)
    best, where = closest.between(at, 0.15 * one[:, None], 0.15 * one[:, None], one, np.ones((1, 1), bool),
                                  1e-12 * one)
    assert best[0, 0] == pytest.approx(0.15, rel=1e-15) and 0.0 < where[0, 0] < 1.0
    assert len(trials) == closest.GRID


def test_dopri5_against_dop853_on_the_kickoff():
    from bench.engine import metrics, solve_ivp_run
    sc = load(examples.path("stage_skirt.yaml"))
    doc = sc.model_dump(mode="json", exclude_none=True)
    doc["simulation"].update(integrator="dopri5", rtol=1e-10, atol=1e-12, dt=0.05)
    model, params = compile_scenario(validate(doc))
    ref_model, ref_params = compile_scenario(sc)
    ref = solve_ivp_run(ref_model, ref_params, 1e-12)
    v_ref, q_ref = metrics(ref_model, ref_params, ref)
    for engine in ENGINES:
        res = simulate(model, params, engine=engine)
        v, _ = metrics(model, params, res.y_end)
        assert res.separation_velocity_end[0, 0] == pytest.approx(v_ref[0], abs=1e-8)
        assert res.y_end[0, 1, 11] == pytest.approx(q_ref[0], abs=1e-8)
        assert res.steps[0] < 100      # rk4 takes 349 steps of 1 ms to 1.2e-11 (bench/engine.py)


@pytest.mark.parametrize("name", ["stage_skirt", "lea_pusher", "payload_kickoff", "lea_hypersonic"])
def test_both_engines_take_the_same_dopri5_steps(name):
    """Same step counts and results to rounding. Where the right-hand side has kinks that are not
    events (lea_hypersonic's aero tables and atmosphere layers, inside steps), the error estimate
    jumps there, and the two engines' rounding (their aero in other orders) can tip one accept or
    reject the other way: from then on the engines agree to the tolerance, not to rounding
    (1.4e-7 relative was seen at rtol 1e-8, one step apart in 77)."""
    from tests.core.test_fused import both
    sc = load(examples.path(f"{name}.yaml"))
    doc = sc.model_dump(mode="json", exclude_none=True)
    doc["simulation"].update(integrator="dopri5", dt=20 * doc["simulation"]["dt"],
                             t_end=min(doc["simulation"]["t_end"], 1.5))
    if name == "payload_kickoff":
        doc["joints"][0]["release"] = {"at": 0.5}
    model, params = compile_scenario(validate(doc), None, 4)
    fast, ref = both(model, params)
    kinked = model.aero is not None and doc["environment"].get("atmosphere") is not None
    if kinked:
        assert np.abs(fast.steps - ref.steps).max() <= 2
    else:
        np.testing.assert_array_equal(fast.steps, ref.steps)
    tol = 1e-9 if not kinked else 100.0 * model.rtol
    for field in ("y_end", "clearance_min", "joint_force_max", "joint_release_time", "separation_velocity_end"):
        np.testing.assert_allclose(getattr(fast, field), getattr(ref, field), rtol=tol, atol=tol, err_msg=field)
    # a minimum inside a step is flat: its time is set to the square root of rounding
    np.testing.assert_allclose(fast.clearance_min_time, ref.clearance_min_time, rtol=0, atol=1e-6)


@pytest.mark.parametrize("rtol", [1e-6, 1e-10])
def test_both_engines_take_the_same_dopri5_steps_on_dispersed_samples(rtol):
    """The same on eight dispersed kick-offs, whose springs leave one at a time: four located
    events a sample, each retaken once more past its root."""
    from tests.core.test_fused import FIELDS, both
    fast, ref = both(*dispersed_kickoff(8, rtol))
    assert fast.status.tolist() == ref.status.tolist()
    np.testing.assert_array_equal(fast.steps, ref.steps)
    for field in FIELDS:
        # a minimum inside a step is flat: its time is set to the square root of rounding
        tol = 1e-6 if field == "clearance_min_time" else 1e-9
        np.testing.assert_allclose(getattr(fast, field), getattr(ref, field), rtol=tol, atol=tol, equal_nan=True,
                                   err_msg=field)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_sample_that_needs_too_many_steps_fails_by_the_work_bound(engine):
    """SPEC 16 bounds the work by t_end / dt steps; dopri5's are the error's, so a sample may try
    ``max_attempts`` (10 per dt, plus 1000) and then fails with the reason. A bushing of 1e9 N/m
    loaded by a thruster rings at 1.6 kHz for the whole second: at rtol 1e-12 it needs steps of a
    fraction of its period."""
    from tests.helpers import bushing, thruster
    doc = two_bodies([], [bushing(stiffness=(1e9,) * 6), thruster("t", [1.2, 0.6, 0.4], [1, 0, 0], 1e4)],
                     t_end=1.0, dt=1.0, history_every=1)
    doc["simulation"].update(integrator="dopri5", rtol=1e-12, atol=1e-15)
    model, params = compile_scenario(validate(doc))
    assert model.max_attempts == 1010
    res = simulate(model, params, engine=engine)
    assert res.status[0] == 1
    assert "more than 1010 dopri5 steps" in res.error[0] and "SPEC 16" in res.error[0]
    assert res.steps[0] < 1010
    from scenario.limits import work
    # the default 1000 samples, 1010 steps each at most, two bodies and two forces (not t_end / dt = 1)
    assert work(validate(doc)) == 1000 * 1010 * (2 + 2)


@pytest.mark.parametrize("field, value", [("rtol", 0.0), ("rtol", 1e-16), ("atol", -1.0), ("integrator", "rk45")])
def test_bad_tolerances_are_refused_by_name(field, value):
    doc = free_flight(1e-8)
    doc["simulation"][field] = value
    with pytest.raises(ScenarioError, match=f"simulation.{field}"):
        validate(doc)
