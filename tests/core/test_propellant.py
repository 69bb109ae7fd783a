"""Variable mass and propulsion (SPEC 11, ``core.propellant``) against closed forms and an
independent integration of SPEC 11's equations, on both engines.

Tolerances: the engines integrate by RK4 at ``dt`` = 2 ms on smooth thrust, a local error of
order (dt/tau)^5 for the burn's time scales tau of tenths of a second, so states agree with the
closed forms to 1e-9 relative; the exhaustion instant is located to the events' 1e-12 s bracket.
The independent solutions are scipy's DOP853 at rtol 1e-12 in the cg's coordinates (the engines
follow a body-fixed reference point instead, so the two formulations share no code).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from core import events, propellant
from core.bodies import initial_state
from core.dynamics import Mode, rhs
from core.fused import forces as fused_forces
from core.fused import header, layout, stepper
from core.fused.kin import M_OUT, N_BODY, W_INERTIA_NOW, W_INV_INERTIA_NOW, W_MASS_NOW, W_OFFSET_W
from core.fused.kin import kinematics as fused_kinematics
from core.fused.power import A_POW
from core.propellant import G0
from core.simulate import simulate
from scenario.compile import compile_scenario
from scenario.problems import ScenarioError
from scenario.screening import sample_errors
from scenario.validation import validate
from tests.helpers import WELD, history_states, run, two_bodies

ENGINES = ("numpy", "numba")
ISP = 250.0
VE = ISP * G0


def burner(mass=1000.0, p_mass=300.0, p_cg=(-1.0, 0.0, 0.0), thrust=2.0e4, point=(-3.0, 0.0, 0.0),
           direction=(1.0, 0.0, 0.0), rate=(0.0, 0.0, 0.0), joints=(), t_end=1.0, p_inertia=(30.0, 40.0, 40.0, 0, 0, 0),
           isp=ISP):
    """Body a (cg at (-1, 0, 0), with propellant) and body b; a thruster with isp on a, constant
    thrust ``thrust`` from t = 0, through ``point`` along ``direction``; RK4 at 2 ms."""
    doc = two_bodies(list(joints), [{"name": "motor", "type": "thruster", "body": "a", "point": list(point),
                                     "direction": list(direction), "isp": isp,
                                     "thrust": {"time": [0.0, 100.0], "force": [thrust, thrust]}}],
                     t_end=t_end, dt=2e-3, history_every=10)
    doc["bodies"][0].update(mass=mass, propellant={"mass": p_mass, "cg": list(p_cg), "inertia": list(p_inertia)})
    doc["stack"] = {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0],
                    "attitude": {"quaternion": [1.0, 0.0, 0.0, 0.0]}, "angular_velocity": list(rate)}
    return doc


@pytest.mark.parametrize("engine", ENGINES)
def test_rocket_equation_and_exhaustion_time(engine):
    """Propellant at the cg, thrust through it: v = ve ln(m0/m), x = ve (t + (m/mdot) ln(m/m0)),
    exhaustion at m_p / mdot, then coasting at ve ln(m0/m_dry) (Tsiolkovsky)."""
    m0, mp, F = 1000.0, 15.0, 2.0e4
    doc = burner(m0, mp, (-1.0, 0.0, 0.0), F, (-3.0, 0.0, 0.0), t_end=2.0)
    res, model, params = run(doc, engine=engine)
    mdot = F / VE
    t_burn = mp / mdot                       # 1.84 s
    t, y, _, _ = history_states(res)
    m = np.maximum(m0 - mdot * t, m0 - mp)
    burning = t < t_burn
    v = np.where(burning, VE * np.log(m0 / m), VE * np.log(m0 / (m0 - mp)))
    tb = np.minimum(t, t_burn)
    mb = m0 - mdot * tb
    x = VE * (tb + mb / mdot * np.log(mb / m0)) + np.where(burning, 0.0, (t - t_burn) * v)
    a = 0
    np.testing.assert_allclose(y[:, a, 3], v, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(y[:, a, 0] - (-1.0), x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(y[:, a, 4:6], 0.0, atol=1e-12)
    np.testing.assert_allclose(res.history.mass[0][:, a], m, rtol=1e-12)
    assert res.mass_end[0, a] == pytest.approx(m0 - mp, rel=1e-12)
    assert res.propellant_end[0, a] == 0.0
    assert res.mass_end[0, 1] == 400.0 and res.propellant_end[0, 1] == 0.0
    assert np.isnan(res.energy_error_rel[0]) and np.isnan(res.energy_error[0])
    # exhaustion is located in the step: the coasting speed is ve ln(m0 / m_dry) to 1e-11, which a
    # step-end exhaustion (up to 2 ms late) misses by up to 4e-2 m/s
    assert res.y_end[0, a, 3] == pytest.approx(VE * np.log(m0 / (m0 - mp)), rel=1e-11)


@pytest.mark.parametrize("engine", ENGINES)
def test_weld_load_of_a_stack_accelerated_by_a_burning_motor(engine):
    """Both cgs and the thrust on the x axis: the weld carries m_B T / m(t) to B, largest at
    exhaustion, m_B T / (m0 - m_p)."""
    m0, mp, F, mb = 1000.0, 15.0, 2.0e4, 400.0
    doc = burner(m0, mp, thrust=F, joints=[WELD], t_end=2.0)
    doc["bodies"][1]["cg"] = [1.2, 0.0, 0.0]
    res, _, _ = run(doc, engine=engine)
    t, _, force, _ = history_states(res)
    mdot = F / VE
    m = np.maximum(m0 - mdot * t, m0 - mp) + mb
    np.testing.assert_allclose(force[:, 0], np.where(t < mp / mdot, mb * F / m, 0.0), rtol=1e-9, atol=1e-6)
    assert res.joint_force_max[0, 0] == pytest.approx(mb * F / (m0 - mp + mb), rel=1e-9)


def _principal(doc_inertia):
    ixx, iyy, izz, ixy, ixz, iyz = doc_inertia
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], float)


def _reference(doc, t_eval, jet=True):
    """SPEC 11 in the cg's coordinates for body a (no gravity, one thruster of constant thrust):
    state (c, v_c, q, w_B), with m(t), c_B(t), I_c(t) and dI/dt from the burnt mass."""
    a = doc["bodies"][0]
    th = doc["forces"][0]
    m0, o, I0 = a["mass"], np.array(a["cg"], float), _principal(a["inertia"])
    mp0, cp, Ip = a["propellant"]["mass"], np.array(a["propellant"]["cg"], float), _principal(a["propellant"]["inertia"])
    F = th["thrust"]["force"][0]
    e = np.array(th["direction"], float) / np.linalg.norm(th["direction"])
    pe = np.array(th["point"], float)
    mdot = F / (th["isp"] * G0)
    md, cd = m0 - mp0, (m0 * o - mp0 * cp) / (m0 - mp0)
    Pm = lambda v: np.dot(v, v) * np.eye(3) - np.outer(v, v)  # noqa: E731
    Id = I0 - Ip - mp0 * Pm(cp - o) - md * Pm(cd - o)        # the dry part about its own cg

    def props(t):
        mp = max(mp0 - mdot * t, 0.0)
        m = md + mp
        c = (md * cd + mp * cp) / m
        inertia = Id + md * Pm(cd - c) + (mp / mp0) * Ip + mp * Pm(cp - c)
        flow = mdot if mp > 0.0 else 0.0
        return m, c, inertia, flow

    def f(t, s):
        m, c, inertia, flow = props(t)
        q, w = s[6:10], s[10:13]
        R = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
        thrust = F if flow > 0.0 else 0.0
        arm = pe - c
        torque = np.cross(arm, thrust * e) - (flow if jet else 0.0) * np.cross(arm, np.cross(w, arm))
        Idot = -flow * (Ip / mp0 + Pm(cp - c))
        dw = np.linalg.solve(inertia, torque - np.cross(w, inertia @ w) - Idot @ w)
        qw, qx, qy, qz = q
        dq = 0.5 * np.array([-qx * w[0] - qy * w[1] - qz * w[2], qw * w[0] + qy * w[2] - qz * w[1],
                             qw * w[1] - qx * w[2] + qz * w[0], qw * w[2] + qx * w[1] - qy * w[0]])
        return np.concatenate((s[3:6], R @ (thrust * e) / m, dq, dw))

    # the body's structure moves on smoothly at ignition: its cg, already moving in it at
    # u = mdot (c_p - c) / m, starts at the structure's velocity there plus u
    w0 = np.array(doc["stack"]["angular_velocity"], float)
    s0 = np.concatenate((o, np.cross(w0, o) - mdot * (cp - o) / m0, [1.0, 0.0, 0.0, 0.0], w0))
    t_out = mp0 / mdot
    sol = solve_ivp(f, (0.0, t_eval[-1]), s0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t_eval,
                    first_step=1e-4, max_step=0.01, events=None) if t_eval[-1] < t_out else None
    assert sol is not None and sol.success
    return sol.y.T


@pytest.mark.parametrize("engine", ENGINES)
def test_jet_damping_against_an_independent_integration(engine):
    """Propellant and thrust on the axis through the cg, a transverse rate: no thrust moment, and
    the rates follow I w' + w x I w + (dI/dt) w = -mdot a x (w x a) (SPEC 11, integrated by scipy)."""
    doc = burner(1000.0, 300.0, (-1.0, 0.0, 0.0), 2.0e4, (-3.0, 0.0, 0.0), rate=(0.05, 0.4, -0.3), t_end=1.0,
                 isp=80.0)
    res, _, _ = run(doc, engine=engine)
    t, y, _, _ = history_states(res)
    ref = _reference(doc, t)
    np.testing.assert_allclose(y[:, 0, 10:13], ref[:, 10:13], rtol=1e-8, atol=1e-10)
    # the term is there to see: without it the rates part from these by orders of magnitude more
    assert np.max(np.abs(_reference(doc, t, jet=False)[:, 10:13] - ref[:, 10:13])) > 1e-3


@pytest.mark.parametrize("engine", ENGINES)
def test_moving_cg_against_an_independent_integration(engine):
    """Propellant off the cg, thrust through the initial cg: as the cg moves, the thrust gains a
    moment; the cg's motion is m a_c = T (the momentum the exhaust carries is the thrust) and the
    rates Euler's equation about the moving cg, against scipy in the cg's coordinates."""
    doc = burner(1000.0, 300.0, (-1.5, 0.4, -0.2), 2.0e4, (-3.0, 0.0, 0.0), rate=(0.02, 0.0, 0.0),
                 t_end=1.0, p_inertia=(30.0, 40.0, 50.0, 2.0, 0.0, -1.0), isp=80.0)
    doc["forces"][0]["direction"] = [1.0, 0.0, 0.0]
    res, _, _ = run(doc, engine=engine)
    t, y, _, _ = history_states(res)
    ref = _reference(doc, t)
    scale = np.max(np.abs(ref[:, 0:3] - ref[0, 0:3]))
    np.testing.assert_allclose(y[:, 0, 0:3], ref[:, 0:3], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(y[:, 0, 3:6], ref[:, 3:6], rtol=0, atol=1e-9 * np.max(np.abs(ref[:, 3:6])))
    np.testing.assert_allclose(y[:, 0, 6:10], ref[:, 6:10], rtol=0, atol=1e-9)
    np.testing.assert_allclose(y[:, 0, 10:13], ref[:, 10:13], rtol=0, atol=1e-9 * np.max(np.abs(ref[:, 10:13])))
    assert np.max(np.abs(ref[:, 11:13])) > 1e-3          # the moment appeared (rates in y and z from 0)


# -- the two engines' terms, and the mass properties' closed form -------------------------------

def _random_case(seed, B=5, joint="hinge"):
    """A hinged (or welded) pair, body a burning a ramped thrust off its axis, in uniform gravity:
    random states near the stack's, random times and starts, the joint engaged, sample
    ``seed % B``'s body a exhausted."""
    kind = dict(WELD, type="hinge", axis=[0.0, 1.0, 0.0]) if joint == "hinge" else WELD
    doc = burner(1000.0, 300.0, (-1.5, 0.4, -0.2), 2.0e4, (-3.0, 0.3, 0.1), rate=(0.1, -0.2, 0.3),
                 joints=[kind], p_inertia=(30.0, 40.0, 50.0, 2.0, 0.0, -1.0))
    doc["forces"][0]["thrust"] = {"time": [0.0, 0.5, 2.0, 2.5], "force": [0.0, 5e4, 3e4, 0.0]}
    doc["environment"] = {"gravity": {"model": "uniform", "vector": [0.0, 0.0, -9.81]}}
    model, params = compile_scenario(validate(doc), None, B)
    rng = np.random.default_rng(seed)
    zero = np.zeros((B, 3))
    y = initial_state(params["body_cg"], zero, zero, params["stack_quaternion"], params["stack_rate"])
    y[..., 0:3] += rng.normal(0.0, 0.02, (B, 2, 3))
    y[..., 3:6] += rng.normal(0.0, 2.0, (B, 2, 3))
    q = y[..., 6:10] + rng.normal(0.0, 0.05, (B, 2, 4))
    y[..., 6:10] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    y[..., 10:13] = rng.normal(0.0, 0.5, (B, 2, 3))
    out = np.zeros((B, 2), bool)
    out[seed % B, 0] = True
    mode = Mode(joint_engaged=np.ones((B, 1), bool), spring_contact=np.zeros((B, 0), bool),
                pusher_contact=np.zeros((B, 0), bool), bushing_engaged=np.zeros((B, 0), bool),
                thruster_start=rng.uniform(0.0, 0.3, (B, 1)), thruster_on=np.ones((B, 1), bool),
                frame=params["stack_position"].copy(), propellant_out=out)
    t = rng.uniform(0.0, 2.7, B)
    return model, params, y, mode, t


@pytest.mark.parametrize("seed", [0, 1])
def test_mass_properties_are_the_parts_summed_about_the_moving_cg(seed):
    """m, c and I about c from the dry part and the remaining propellant, by the parallel-axis
    theorem directly (``dry_part`` and a sum over the parts: a different route from the
    engines' update of the t = 0 composite)."""
    model, params, y, mode, t = _random_case(seed)
    mode.propellant_out[:] = False
    mp = propellant.mass_properties(t, model, params, mode.thruster_start, mode.thruster_on, mode.propellant_out)
    a = 0
    md, cd, Id = propellant.dry_part(params["body_mass"][:, a], params["body_cg"][:, a], params["body_inertia"][:, a],
                                     params["propellant_mass"][:, a], params["propellant_cg"][:, a],
                                     params["propellant_inertia"][:, a])
    rem = np.maximum(mp.remaining[:, a], 0.0)
    assert (rem > 0.0).any() and (rem < 300.0).any()
    m = md + rem
    c = (md[:, None] * cd + rem[:, None] * params["propellant_cg"][:, a]) / m[:, None]
    own = (rem / 300.0)[:, None, None] * params["propellant_inertia"][:, a]
    inertia = (Id + md[:, None, None] * propellant.parallel(cd - c) + own
               + rem[:, None, None] * propellant.parallel(params["propellant_cg"][:, a] - c))
    np.testing.assert_allclose(mp.mass[:, a], m, rtol=1e-13)
    np.testing.assert_allclose(mp.offset[:, a], c - params["body_cg"][:, a], atol=1e-13)
    np.testing.assert_allclose(mp.inertia[:, a], inertia, rtol=1e-11, atol=1e-9)
    # the rates are the derivatives in time (central differences of the properties)
    h = 1e-6
    up = propellant.mass_properties(t + h, model, params, mode.thruster_start, mode.thruster_on, mode.propellant_out)
    dn = propellant.mass_properties(t - h, model, params, mode.thruster_start, mode.thruster_on, mode.propellant_out)
    live = (rem > 0.0) & (t - h > mode.thruster_start[:, 0])      # burning on both sides of t
    np.testing.assert_allclose(((up.offset - dn.offset) / (2 * h))[live, a], mp.drift[live, a], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(((up.drift - dn.drift) / (2 * h))[live, a], mp.drift_rate[live, a], rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(((up.inertia - dn.inertia) / (2 * h))[live, a], mp.inertia_rate[live, a], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(mp.mass[:, 1], params["body_mass"][:, 1])
    np.testing.assert_array_equal(mp.offset[:, 1], 0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("joint", ["hinge", "weld"])
def test_kernel_mass_properties_and_derivative_are_the_numpy_ones(seed, joint):
    """On random states, times and starts, with the joint engaged: the kernel's mass properties
    and its whole right-hand side (loads, jet damping, the constraint solve moved to the cgs)
    equal the numpy path's to 1e-12 of their scale. The weld's six rows take the kernel's solve
    with literal sizes (``core.fused.constraints.apply``), the hinge's five the general one."""
    model, params, y, mode, t = _random_case(seed, joint=joint)
    mp = propellant.mass_properties(t, model, params, mode.thruster_start, mode.thruster_on, mode.propellant_out)
    dy, power, aux = rhs(t, y, mode, model, params)
    p, st = layout.build(model, params)
    w = layout.work(model, st)
    lay = events.layout(model, params)
    ref_ev = events.values(aux, mode, params, model, lay)
    for b in range(len(t)):
        m = np.zeros(st[layout.N_M])
        for s in header.slots("m"):
            value = np.asarray(getattr(mode, s.key)[b], float).ravel()
            m[st[s.index]:st[s.index] + len(value)] = value
        a = np.zeros(st[layout.N_A])
        yb = np.ascontiguousarray(y[b])
        fused_kinematics(yb, st, w)
        propellant.fused_constant(p[b], st, w)
        propellant.fused_mass(t[b], yb, p[b], st, w, m, a)
        N = st[N_BODY]
        assert np.allclose(w[st[W_MASS_NOW]:st[W_MASS_NOW] + N], mp.mass[b], rtol=1e-13)
        np.testing.assert_allclose(w[st[W_INERTIA_NOW]:st[W_INERTIA_NOW] + 9 * N].reshape(N, 3, 3), mp.inertia[b], rtol=1e-12)
        np.testing.assert_allclose(w[st[W_INV_INERTIA_NOW]:st[W_INV_INERTIA_NOW] + 9 * N].reshape(N, 3, 3),
                                   mp.inv_inertia[b], rtol=1e-11)
        R = Rotation.from_quat(y[b, :, [7, 8, 9, 6]].T).as_matrix()
        np.testing.assert_allclose(w[st[W_OFFSET_W]:st[W_OFFSET_W] + 3 * N].reshape(N, 3),
                                   np.einsum("nij,nj->ni", R, mp.offset[b]), atol=1e-13)
        for key, block, width in (("drift", propellant.W_U, 3), ("drift_rate", propellant.W_S, 3),
                                  ("inertia_rate", propellant.W_IDOT, 9)):
            got = w[st[block]:st[block] + width * N]
            np.testing.assert_allclose(got, getattr(mp, key)[b].ravel(), rtol=1e-11, atol=1e-12, err_msg=key)
        k = np.zeros_like(yb)
        ok = fused_forces.rhs(t[b], yb, k, p[b], st, w, m, a)
        assert ok
        np.testing.assert_allclose(k, dy[b], rtol=1e-10, atol=1e-12 * np.abs(dy[b]).max())
        np.testing.assert_allclose(a[st[A_POW]:st[A_POW] + 2], power[b], rtol=1e-10)
        np.testing.assert_allclose(a[st[propellant.A_PROP]:st[propellant.A_PROP] + N], aux.propellant[b], rtol=1e-13)
        ev = np.zeros(lay.n)
        stepper.events(p[b], st, m, a, ev)
        np.testing.assert_allclose(ev, ref_ev[b], rtol=1e-12, atol=1e-12)
        assert m[st[M_OUT]] == float(mode.propellant_out[b, 0])


# -- bad input ---------------------------------------------------------------------------------

@pytest.mark.parametrize("change, field", [
    (lambda d: d["bodies"][0]["propellant"].update(mass=1000.0), "bodies[0].propellant.mass"),
    (lambda d: d["bodies"][0]["propellant"].update(mass=-1.0), "bodies[0].propellant.mass"),
    (lambda d: d["bodies"][0]["propellant"].update(inertia=[1.0, 1.0, 5.0, 0, 0, 0]), "bodies[0].propellant.inertia"),
    (lambda d: d["bodies"][0]["propellant"].update(cg=[40.0, 0.0, 0.0]), "bodies[0].propellant"),
    (lambda d: d["forces"][0].update(isp=0.0), "forces[0].isp"),
    (lambda d: d["bodies"][0].pop("propellant"), "forces[0].isp"),
    (lambda d: d["forces"][0]["thrust"].update(force=[-5.0, 1.0]), "forces[0].thrust.force"),
])
def test_bad_propellant_inputs_name_their_field(change, field):
    doc = burner()
    change(doc)
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    assert field in [p.path for p in err.value.problems], err.value


def test_dispersed_propellant_mass_and_isp_move_the_end_mass():
    """Propellant mass and isp are dispersion targets: each sample's end mass is its own dry mass
    while it burns out, and a drawn propellant heavier than the body fails that sample only."""
    doc = burner(t_end=1.0)
    sc = validate(doc)
    inputs = {"bodies.a.propellant.mass": np.array([2.0, 5.0, 1200.0]), "forces.motor.isp": np.array([200.0, 300.0, 250.0])}
    errors = sample_errors(sc, inputs, 3)
    assert errors[:2] == [None, None] and "bodies.a.propellant.mass" in errors[2]
    model, params = compile_scenario(sc, {k: v[:2] for k, v in inputs.items()}, 2)
    res = simulate(model, params, engine="numpy")
    np.testing.assert_allclose(res.mass_end[:, 0], 1000.0 - np.array([2.0, 5.0]), rtol=1e-12)
    np.testing.assert_array_equal(res.propellant_end[:, 0], 0.0)
    np.testing.assert_allclose(params["thruster_flow"][:, 0], 1.0 / (np.array([200.0, 300.0]) * G0))


# -- balance laws over many configurations -------------------------------------------------------

JOINTS = {"weld": {}, "hinge": {"axis": [0.0, 0.0, 1.0]}, "ball": {}, "slider": {"axis": [1.0, 0.0, 0.0]}}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(jtype=st.sampled_from(sorted(JOINTS)), fraction=st.floats(0.05, 0.3),
       p_cg=st.tuples(*(st.floats(-1.0, 1.0),) * 3), point=st.tuples(*(st.floats(-3.0, 1.0),) * 3),
       direction=st.tuples(st.floats(0.2, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
       rate=st.tuples(*(st.floats(-0.5, 0.5),) * 3), t=st.floats(0.0, 2.4), seed=st.integers(0, 2 ** 16))
def test_momentum_balances_of_a_jointed_burning_pair(jtype, fraction, p_cg, point, direction, rate, t, seed):
    """Random burning pairs with a joint engaged, at random states: the constraint loads are
    internal, so over both bodies  sum m a_c = sum thrust  and, about the inertial origin,
    sum [R (I w' + w x I w + (dI/dt) w) + c x m a_c] = sum (r_e x thrust + R tau_jet)  (SPEC 11's
    equations summed: a wrong row shift in the solve, a wrong cg acceleration or a constraint
    torque about the wrong point breaks them)."""
    doc = burner(1000.0, 1000.0 * fraction, p_cg, 2.0e4, point, direction, rate=rate,
                 joints=[dict(WELD, type=jtype, **JOINTS[jtype])], p_inertia=(20.0, 30.0, 35.0, 1.0, -0.5, 0.0))
    doc["forces"][0]["thrust"] = {"time": [0.0, 0.5, 2.0, 2.5], "force": [0.0, 5e4, 3e4, 0.0]}
    doc["forces"][0]["isp"] = 60.0      # a flow fast enough to move the cg by centimetres
    # a rigid dry part for any draw: at most 2600 kg m2 leaves an axis with the propellant
    doc["bodies"][0]["inertia"] = [7000.0, 7500.0, 8000.0, 0.0, 0.0, 0.0]
    model, params = compile_scenario(validate(doc), None, 1)
    rng = np.random.default_rng(seed)
    y = initial_state(params["body_cg"], np.zeros((1, 3)), np.zeros((1, 3)), params["stack_quaternion"],
                      params["stack_rate"])
    y[..., 3:6] += rng.normal(0.0, 1.0, (1, 2, 3))
    q = y[..., 6:10] + rng.normal(0.0, 0.02, (1, 2, 4))
    y[..., 6:10] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    y[..., 10:13] += rng.normal(0.0, 0.2, (1, 2, 3))
    mode = Mode(np.ones((1, 1), bool), np.zeros((1, 0), bool), np.zeros((1, 0), bool), np.zeros((1, 0), bool),
                np.zeros((1, 1)), np.ones((1, 1), bool), params["stack_position"].copy(), np.zeros((1, 2), bool))
    tt = np.array([t])
    dy, _, aux = rhs(tt, y, mode, model, params)
    mp = propellant.mass_properties(tt, model, params, mode.thruster_start, mode.thruster_on, mode.propellant_out)
    R = Rotation.from_quat(y[0, :, [7, 8, 9, 6]].T).as_matrix()             # (2, 3, 3)
    w, dw = y[0, :, 10:13], dy[0, :, 10:13]
    d, u, s = mp.offset[0], mp.drift[0], mp.drift_rate[0]
    a_c = dy[0, :, 3:6] + np.einsum("nij,nj->ni", R, np.cross(dw, d) + np.cross(w, np.cross(w, d)) + 2 * np.cross(w, u) + s)
    c = y[0, :, 0:3] + np.einsum("nij,nj->ni", R, d)
    thrust, _, _ = propellant.burn(tt, params, mode.thruster_start, mode.thruster_on)
    e = params["thruster_direction"][0, 0] / np.linalg.norm(params["thruster_direction"][0, 0])
    F = thrust[0, 0] * R[0] @ e
    r_e = y[0, 0, 0:3] + R[0] @ (params["thruster_point"][0, 0] - params["body_cg"][0, 0])
    m = mp.mass[0]
    scale_f = abs(thrust[0, 0]) + np.abs(m[:, None] * a_c).max() + 1.0
    np.testing.assert_allclose((m[:, None] * a_c).sum(0), F, rtol=0, atol=1e-10 * scale_f)
    inertia, Idot = mp.inertia[0], mp.inertia_rate[0]
    spin = (np.einsum("nij,nj->ni", inertia, dw) + np.cross(w, np.einsum("nij,nj->ni", inertia, w))
            + np.einsum("nij,nj->ni", Idot, w))
    lhs = np.einsum("nij,nj->i", R, spin) + np.cross(c, m[:, None] * a_c).sum(0)
    jet = propellant.jet_torque(model, params, mp, y[:, :, 10:13])[0]
    rhs_ = np.cross(r_e, F) + np.einsum("nij,nj->i", R, jet)
    scale_m = np.abs(np.einsum("nij,nj->ni", R, spin)).max() + np.abs(np.cross(c, m[:, None] * a_c)).max() + 1.0
    np.testing.assert_allclose(lhs, rhs_, rtol=0, atol=1e-10 * scale_m)
    assert aux.joint_force[0, 0] > 0.0           # the joint carries load: the balance is not trivial
