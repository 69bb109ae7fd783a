"""The work balance: kinetic energy against the work of the loads, on both engines.

Two references. (1) Closed form: in free space with springs only, the final kinetic energy is
the springs' work  sum_e  P s_e - k s_e^2 / 2  (s_e the stroke, or P / k where the law reaches zero
first), whatever the step rule does. (2) The engine's own quadrature (``energy_error``, SPEC 13):
the integral of every load's power, carried with the state, must match the kinetic-energy
change to the integration accuracy.

Tolerances: RK4 at these step sizes integrates the springs' oscillation (omega dt <= 0.03) to
about 1e-8 relative; 1e-6 leaves room and still fails for a force applied beyond its stroke
(0.18 % and 4.8 % were seen), a missed or smeared event, or a load whose power is wrong.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.bodies import initial_state
from core.power import kinetic_energy
from core.simulate import simulate
from scenario.compile import compile_scenario
from scenario.validation import validate
from tests.helpers import mixed, two_bodies

ENGINES = ("numpy", "numba")
WELD = {"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "weld"}


def spring_work(springs: list[dict]) -> float:
    """Closed-form work of springs that run to the end of their stroke (or of their law)."""
    total = 0.0
    for s in springs:
        P, k, stroke = s["preload"], s["stiffness"], s["stroke"]
        x = min(stroke, P / k) if k > 0 else stroke
        total += P * x - 0.5 * k * x * x
    return total


def final_energy(doc: dict, engine: str):
    model, params = compile_scenario(validate(doc), None, 1)
    res = simulate(model, params, engine=engine)
    assert res.status[0] == 0, res.error[0]
    return kinetic_energy(res.y_end, params["body_mass"], params["body_inertia"])[0], res


# a case once missed: the fourth spring's located end-of-stroke state has an extension equal to
# its stroke to the last bit, so its margin is exactly 0.0 and the toggled column -0.0
TIE_SPRINGS = [
    {"preload": 1030.9600419095839, "stiffness": 52679.04055998419, "stroke": 0.06861261348732782,
     "attach": [0.07462423025016673, 0.5222848541250824, 0.23070246058070015],
     "direction": [1.0, -0.0907923323052307, 0.08487896901562206]},
    {"preload": 2048.3128782042595, "stiffness": 25179.505679367143, "stroke": 0.05905618585333852,
     "attach": [-0.0037655945939283897, 0.2439538679939245, 0.4583397021979793],
     "direction": [1.0, -0.016792318319350824, 0.07852856998801061]},
    {"preload": 1126.0197243503346, "stiffness": 72963.39402648715, "stroke": 0.01904585047143223,
     "attach": [-0.07094390991951927, -0.11911323110824447, 0.2855725032414915],
     "direction": [1.0, -0.05145271594807843, 0.018057869171323376]},
    {"preload": 1288.4615269169017, "stiffness": 22459.00242579696, "stroke": 0.046410866405479805,
     "attach": [-0.1723966912096013, -0.09906190198898115, -0.3652856455443833],
     "direction": [1.0, -0.04890149727865678, 0.07648738422348098]},
]


def kickoff(springs: list[dict], release: float, dt: float, history_every: int, cg_b: list[float],
            t_end: float) -> dict:
    forces = [{"name": f"s{i}", "type": "spring", "bodies": ["a", "b"], **s} for i, s in enumerate(springs)]
    doc = two_bodies([{**WELD, "release": {"at": release}}], forces, t_end=t_end, dt=dt, history_every=history_every)
    doc["bodies"][1]["cg"] = cg_b
    return doc


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("history_every", [1, 3, 5, 20])
def test_springs_give_their_closed_form_work_at_every_history_interval(engine, history_every):
    # the last spring leaves at 0.0928 s; with the bug it pushed on, 4 % of the work by 0.1 s
    doc = kickoff(TIE_SPRINGS, 0.0, 1e-4, history_every, [1.2, 0.045754823268174705, 0.46640850046706606], 0.1)
    ke, res = final_energy(doc, engine)
    work = spring_work(TIE_SPRINGS)
    assert ke == pytest.approx(work, rel=1e-9)
    assert abs(res.energy_error_rel[0]) < 1e-9


spring_st = st.fixed_dictionaries({
    "preload": st.floats(300.0, 3000.0),
    "stiffness": st.floats(0.0, 8.0e4),
    "stroke": st.floats(0.01, 0.08),
    "attach": st.tuples(st.floats(-0.2, 0.2), st.floats(-0.8, 0.8), st.floats(-0.8, 0.8)).map(list),
    "direction": st.tuples(st.just(1.0), st.floats(-0.1, 0.1), st.floats(-0.1, 0.1)).map(list),
})
springs_st = st.lists(spring_st, min_size=1, max_size=4)
small = st.floats(-1.0, 1.0)
# B's copy of the weld up to 1 cm and 2 degrees off A's (core.misalignment)
misalignment_st = st.fixed_dictionaries({
    "offset": st.tuples(small, small, small).map(lambda v: [0.01 * x for x in v]),
    "rotation_deg": st.tuples(small, small, small).map(lambda v: [2.0 * x for x in v]),
})


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(springs=springs_st, release=st.sampled_from([0.0, 0.013, 0.05]), dt=st.sampled_from([2.5e-4, 5e-4, 1e-3]),
       history_every=st.sampled_from([1, 2, 3, 5, 10, 20]),
       cg=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)), rtol=st.sampled_from([None, 1e-6, 1e-8, 1e-10]))
def test_kickoff_energy_is_the_springs_work(springs, release, dt, history_every, cg, rtol):
    """Random free-space kick-offs, both engines, rk4 or dopri5: the closed-form work, and the
    engine's own balance."""
    # 0.5 s: the weakest spring drawn (300 N, no stiffness, 8 cm) ends its stroke at 0.39 s
    doc = with_rtol(kickoff(springs, release, dt, history_every, [1.2, cg[0], cg[1]], 0.5), rtol)
    bound = 1e-6 if rtol is None else max(1e-6, 100.0 * rtol)
    work = spring_work(springs)
    for engine in ENGINES:
        ke, res = final_energy(doc, engine)
        # a spring tilted by up to 0.1 rad may touch again as B tips off: then it does more work
        # than its stroke's, which the closed form cannot know; the engine's balance still holds
        assert ke >= work * (1.0 - bound)
        assert abs(res.energy_error_rel[0]) < bound, engine


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spring=st.none() | spring_st, pusher=st.sampled_from([None, "extension", "time"]),
       bushing=st.booleans(), thruster=st.sampled_from([None, "at", "after"]), aero=st.booleans(),
       gravity=st.booleans(), dt=st.sampled_from([2.5e-4, 5e-4, 1e-3]), history_every=st.sampled_from([1, 3, 10, 20]),
       release=st.sampled_from([0.0, 0.02, 0.05]), misalignment=st.none() | misalignment_st,
       rtol=st.sampled_from([None, 1e-6, 1e-8, 1e-10]))
def test_every_load_is_in_the_work_balance(spring, pusher, bushing, thruster, aero, gravity, dt, history_every,
                                           release, misalignment, rtol):
    """Springs, pushers (by extension, by time), bushings, thrusters (fixed start, after a release),
    aero with interaction tables, gravity and the weld's constraint loads, the weld aligned or
    misaligned: the kinetic-energy change equals the integral of the loads' power on both engines,
    and the engines agree. With rk4 (``rtol`` None) at the drawn dt; with dopri5 at the drawn rtol,
    dt its largest step: the balance is its local error's sum, a few rtol (bound 100 rtol, or
    the rk4 bound where that is larger)."""
    doc = with_rtol(mixed(spring, pusher, bushing, thruster, aero, gravity, dt, history_every, release, misalignment),
                    rtol)
    model, params = compile_scenario(validate(doc), None, 1)
    out = {engine: simulate(model, params, engine=engine) for engine in ENGINES}
    bound = 1e-6 if rtol is None else max(1e-6, 100.0 * rtol)
    for engine, res in out.items():
        assert res.status[0] == 0, res.error[0]
        err = abs(res.energy_error_rel[0])
        if err >= bound and bushing and misalignment is not None and rtol is None:
            # a bushing across a misaligned weld starts deflected (2 degrees are 7 kN m on its
            # 2e5 N m/rad) and rings once the weld lets go: RK4's truncation, 16 times smaller at
            # half the step (measured 2.2e-6, 1.3e-7, 7.9e-9 at 1, 0.5, 0.25 ms); a load missing
            # from the balance would leave an error that does not shrink with the step
            half = mixed(spring, pusher, bushing, thruster, aero, gravity, dt / 2, history_every, release, misalignment)
            finer = simulate(*compile_scenario(validate(half), None, 1), engine=engine)
            assert abs(finer.energy_error_rel[0]) < err / 10, (engine, err, doc)
        else:
            assert err < bound, (engine, res.energy_error[0], doc)
    np.testing.assert_allclose(out["numba"].y_end[..., 3:6], out["numpy"].y_end[..., 3:6], rtol=1e-9, atol=1e-9)


def with_rtol(doc: dict, rtol: float | None) -> dict:
    """``doc`` on dopri5 at ``rtol`` (atol 1e-3 rtol), or as it is (rk4) for None."""
    if rtol is not None:
        doc["simulation"].update(integrator="dopri5", rtol=rtol, atol=1e-3 * rtol)
    return doc


def test_the_balance_sees_a_load_whose_power_is_missing(monkeypatch):
    """The balance is not the integrator's echo: a thruster whose power is left out of the ledger
    (its force still applied) makes energy_error the thrust's work, which is far from zero."""
    import core.dynamics as dynamics

    real = dynamics.thrusters.loads

    def unmetered(*args, **kwargs):
        out = real(*args, **kwargs)
        return out._replace(power=None if out.power is None else 0.0 * out.power)

    doc = mixed(None, None, False, "at", False, False, 5e-4, 1, 0.0)
    model, params = compile_scenario(validate(doc), None, 1)
    honest = simulate(model, params, engine="numpy")
    monkeypatch.setattr(dynamics.thrusters, "loads", unmetered)
    blind = simulate(model, params, engine="numpy")
    start = initial_state(params["body_cg"], params["stack_position"], params["stack_velocity"],
                          params["stack_quaternion"], params["stack_rate"])
    v0 = params["stack_velocity"]       # the balance's frame
    gain = (kinetic_energy(blind.y_end, params["body_mass"], params["body_inertia"], v0)
            - kinetic_energy(start, params["body_mass"], params["body_inertia"], v0))[0]
    assert abs(honest.energy_error_rel[0]) < 1e-8
    assert abs(gain) > 10.0        # the retro's 2e4 N for about 0.04 s on the 320 kg interstage
    assert blind.energy_error[0] == pytest.approx(gain, rel=1e-12)
