"""CFE engine against closed-form answers and conservation laws.

Tolerances: RK4 at dt = 1 ms on these smooth, slow motions has a global error far below 1e-9
relative; events are located to 1e-12 s. The bounds below leave a margin of 10-100 above what
was measured and fail for any modelling error (a wrong arm, a missing term, a smeared event).
"""

import numpy as np
import pytest

from core import quaternion as quat
from tests.helpers import FREEDOM_CASES, WELD, bushing, energy, history_states, momenta, run, thruster, two_bodies


def test_welded_pair_under_offset_thrust_matches_composite_rigid_body():
    """Joint force and moment at t = 0 from the composite body's accelerations:
    f_B = m_B (a_c + alpha x (cg_B - c)),  tau_B = I_B alpha - (J - cg_B) x f_B."""
    p, d = np.array([-2.0, 0.5, 0.3]), np.array([1.0, 0.2, 0.0])
    doc = two_bodies([WELD], [thruster("t", p.tolist(), d.tolist(), 1000.0, on="a")], t_end=0.01)
    res, model, params = run(doc)
    m = params["body_mass"][0]
    cg = params["body_cg"][0]
    inertia = params["body_inertia"][0]
    M = m.sum()
    c = (m[:, None] * cg).sum(0) / M
    Ic = sum(inertia[i] + m[i] * (np.dot(cg[i] - c, cg[i] - c) * np.eye(3) - np.outer(cg[i] - c, cg[i] - c))
             for i in range(2))
    F = 1000.0 * d / np.linalg.norm(d)
    alpha = np.linalg.solve(Ic, np.cross(p - c, F))
    f_b = m[1] * (F / M + np.cross(alpha, cg[1] - c))
    tau_b = inertia[1] @ alpha - np.cross(np.zeros(3) - cg[1], f_b)
    t, _, jf, jm = history_states(res)
    assert t[0] == 0.0
    assert jf[0, 0] == pytest.approx(np.linalg.norm(f_b), rel=1e-9)
    assert jm[0, 0] == pytest.approx(np.linalg.norm(tau_b), rel=1e-9)


def test_spring_separation_velocity_from_energy_and_momentum(engine):
    """One spring on the line of the CGs: v_rel = sqrt(2 E / mu), E = P s - k s^2 / 2, and the
    total momentum is unchanged. The force drops from 1000 N to 0 at the stroke end (an event)."""
    P, k, s = 2000.0, 5000.0, 0.2
    spring = {"name": "s", "type": "spring", "bodies": ["a", "b"], "attach": [0.0, 0.0, 0.0],
              "direction": [1.0, 0.0, 0.0], "preload": P, "stiffness": k, "stroke": s}
    doc = two_bodies([], [spring], t_end=1.0, stack={"velocity": [100.0, 0.0, 0.0]})
    doc["bodies"][1]["cg"] = [1.2, 0.0, 0.0]
    res, model, params = run(doc, history=(), engine=engine)
    m = params["body_mass"][0]
    mu = m[0] * m[1] / m.sum()
    E = P * s - 0.5 * k * s * s
    v = res.y_end[0, :, 3:6]
    assert v[1, 0] - v[0, 0] == pytest.approx(np.sqrt(2.0 * E / mu), rel=1e-10)
    np.testing.assert_allclose((m[:, None] * v).sum(0), [m.sum() * 100.0, 0.0, 0.0], rtol=1e-13)
    np.testing.assert_allclose(v[:, 1:], 0.0, atol=1e-12)


def test_momenta_conserved_through_release_and_kickoff():
    """Welded pair tumbling, weld released at 0.05 s, three unequal off-axis springs: the total
    linear and angular momentum (about the origin) and, after the springs, the energy hold."""
    springs = [{"name": f"s{i}", "type": "spring", "bodies": ["a", "b"], "attach": att, "direction": [1, 0, 0],
                "preload": pre, "stiffness": 1.0e4, "stroke": 0.1, "damping": 0.0}
               for i, (att, pre) in enumerate((([0, 0.8, 0], 900.0), ([0, -0.4, 0.7], 1000.0), ([0, -0.4, -0.7], 1100.0)))]
    weld = dict(WELD, release={"at": 0.05})
    doc = two_bodies([weld], springs, t_end=0.6, stack={"angular_velocity": [0.02, -0.03, 0.05],
                                                        "velocity": [3.0, -1.0, 0.5]})
    doc["bodies"][1]["inertia"] = [150.0, 300.0, 350.0, 12.0, -8.0, 5.0]
    res, model, params = run(doc)
    t, y, jf, _ = history_states(res)
    m, inertia = params["body_mass"][0], params["body_inertia"][0]
    lin, ang = momenta(y, m, inertia)
    np.testing.assert_allclose(lin, np.broadcast_to(lin[0], lin.shape), rtol=0, atol=1e-10 * np.abs(lin[0]).max())
    np.testing.assert_allclose(ang, np.broadcast_to(ang[0], ang.shape), rtol=0, atol=1e-9 * np.abs(ang[0]).max())
    assert res.joint_release_time[0, 0] == pytest.approx(0.05, abs=1e-12)
    assert np.all(jf[t > 0.05 + 1e-9, 0] == 0.0)
    # all springs have left contact by 0.6 s: the energy is constant from then on
    e = energy(y, m, inertia)
    late = t > 0.45
    assert np.ptp(e[late]) < 1e-9 * e[late].max()


def test_hinge_matches_closed_form_pendulum(engine):
    """B hinged about z at the origin to a (practically) immovable A, pushed by a body-fixed
    side force: theta = tau t^2 / (2 I_J), I_J = I_zz + m r^2."""
    doc = two_bodies([{"name": "j", "bodies": ["a", "b"], "location": [0, 0, 0], "type": "hinge",
                       "axis": [0, 0, 1]}],
                     [thruster("t", [2.0, 0.0, 0.0], [0.0, 1.0, 0.0], 100.0)], t_end=0.8)
    doc["bodies"][0].update(mass=1e12, inertia=[1e14, 1e14, 1e14, 0, 0, 0])
    doc["bodies"][1]["cg"] = [1.0, 0.0, 0.0]
    res, _, _ = run(doc, history=(), engine=engine)
    I_J = 350.0 + 400.0 * 1.0
    tau = 2.0 * 100.0
    theta = tau * 0.8 ** 2 / (2 * I_J)
    assert np.degrees(theta) == pytest.approx(
        np.degrees(quat.angle(quat.multiply(quat.conjugate(res.y_end[0, 0, 6:10]), res.y_end[0, 1, 6:10]))),
        rel=1e-8)
    assert res.y_end[0, 1, 12] == pytest.approx(tau / I_J * 0.8, rel=1e-8)





@pytest.mark.parametrize("jtype", sorted(FREEDOM_CASES))
def test_each_joint_type_frees_exactly_its_axes(jtype, engine):
    """A load on B along and about every axis moves the joint only along its free axes."""
    extra, free_t, free_r = FREEDOM_CASES[jtype]
    joint = {"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": jtype, **extra}
    loads = [thruster("tx", [1.2, 0.6, 0.4], [1, 0, 0], 300.0), thruster("ty", [1.5, 0.1, 0.5], [0, 1, 0], 250.0),
             thruster("tz", [1.1, 0.7, -0.05], [0, 0, 1], 200.0)]
    res, model, params = run(two_bodies([joint], loads, t_end=0.2), history=(), engine=engine)
    y = res.y_end[0]
    R_A = quat.to_matrix(y[0, 6:10])
    q_rel = quat.multiply(quat.conjugate(y[0, 6:10]), y[1, 6:10])
    rot = quat.rotation_vector(q_rel)
    cg = params["body_cg"][0]
    P_A = y[0, 0:3] + R_A @ (np.zeros(3) - cg[0])
    P_B = y[1, 0:3] + quat.to_matrix(y[1, 6:10]) @ (np.zeros(3) - cg[1])
    trans = R_A.T @ (P_B - P_A)
    for k in range(3):
        (np.testing.assert_array_less(1e-5, abs(trans[k])) if k in free_t
         else np.testing.assert_array_less(abs(trans[k]), 1e-9))
        (np.testing.assert_array_less(1e-5, abs(rot[k])) if k in free_r
         else np.testing.assert_array_less(abs(rot[k]), 1e-9))


def test_universal_joint_keeps_its_cross_axes_perpendicular(engine):
    """Universal: free about x (in A) and y (in B); x_A . y_B stays 0 while both angles grow."""
    joint = {"name": "j", "bodies": ["a", "b"], "location": [0, 0, 0], "type": "universal",
             "axis": [1, 0, 0], "axis2": [0, 1, 0]}
    loads = [thruster("ty", [1.5, 0.1, 0.5], [0, 1, 0], 250.0), thruster("tz", [1.1, 0.7, -0.05], [0, 0, 1], 200.0)]
    res, _, params = run(two_bodies([joint], loads, t_end=0.3), history=(), engine=engine)
    y = res.y_end[0]
    R_A, R_B = quat.to_matrix(y[0, 6:10]), quat.to_matrix(y[1, 6:10])
    assert abs(R_A[:, 0] @ R_B[:, 1]) < 1e-9
    rel = R_A.T @ R_B
    assert abs(np.arctan2(rel[2, 1], rel[1, 1])) > 1e-3       # about x
    assert abs(np.arctan2(rel[0, 2], rel[0, 0])) > 1e-3       # about y


def ramped_weld(force_limit: float) -> dict:
    """Two bodies welded, breaking at ``force_limit``, under a thrust ramp of 1e4 N/s through both CGs."""
    weld = dict(WELD, release={"force_limit": force_limit})
    th = {"name": "t", "type": "thruster", "body": "b", "point": [1.2, 0, 0], "direction": [1, 0, 0],
          "thrust": {"time": [0.0, 1.0], "force": [0.0, 1.0e4]}}
    doc = two_bodies([weld], [th], t_end=0.3)
    doc["bodies"][1]["cg"] = [1.2, 0.0, 0.0]
    return doc


def test_force_limit_release_is_located_in_the_step(engine):
    """A thrust ramp F = 1e4 t through both CGs loads the weld with m_A F / M; it breaks at
    1000 N, so t* = 1000 M / (m_A 1e4) = 0.14 s, found to 1e-10 s (not rounded to a 1 ms step)."""
    res, _, _ = run(ramped_weld(1000.0), history=(), engine=engine)
    assert res.joint_release_time[0, 0] == pytest.approx(0.14, abs=1e-10)
    assert res.joint_force_max[0, 0] == pytest.approx(1000.0, rel=1e-8)


@pytest.mark.parametrize("force_limit", [777.7, 1234.5])
def test_a_linear_event_column_is_bracketed_in_two_trials(monkeypatch, force_limit):
    """The ramp's force-limit column is linear in time, so the first secant trial is its root to
    rounding, t* = limit M / (m_A 1e4), off the 1 ms grid; with Dekker's least step of half the
    tolerance (``core.events.trial``) the second closes the bracket to 1e-12 s, where regula
    falsi kept a thousandth of the bracket from its ends and took four or five."""
    from core import events
    real, trials = events.trial, []

    def counting(*args):
        trials.append(1)
        return real(*args)

    monkeypatch.setattr(events, "trial", counting)
    res, _, params = run(ramped_weld(force_limit), history=(), engine="numpy")
    m = params["body_mass"][0]
    assert res.joint_release_time[0, 0] == pytest.approx(force_limit * m.sum() / (m[0] * 1.0e4), abs=1e-12)
    assert len(trials) == 2


def test_travel_limit_releases_slider_and_starts_thruster_after_release(engine):
    """A slider pushed by a constant 400 N: travel = F t^2 / (2 mu); released at 0.05 m, a
    thruster waiting for the release starts 10 ms later."""
    joint = {"name": "j", "bodies": ["a", "b"], "location": [0, 0, 0], "type": "slider", "axis": [1, 0, 0],
             "release": {"travel_limit": 0.05}}
    push = {"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0, 0, 0], "direction": [1, 0, 0],
            "force_vs_time": {"time": [0.0, 5.0], "force": [400.0, 400.0]}, "stroke": 10.0}
    after = {"name": "t", "type": "thruster", "body": "b", "point": [1.2, 0, 0], "direction": [1, 0, 0],
             "thrust": {"time": [0.0, 1.0], "force": [50.0, 50.0]},
             "start": {"after_release_of": "j", "delay": 0.01}}
    doc = two_bodies([joint], [push, after], t_end=0.6)
    doc["bodies"][1]["cg"] = [1.2, 0.0, 0.0]
    res, _, params = run(doc, history=(), engine=engine)
    m = params["body_mass"][0]
    mu = m[0] * m[1] / m.sum()
    t_star = np.sqrt(2 * 0.05 * mu / 400.0)
    assert res.joint_release_time[0, 0] == pytest.approx(t_star, abs=1e-10)
    v = res.y_end[0, :, 3]
    # momentum balance: only the thruster is external, 50 N for 0.6 - t* - 0.01 s
    assert (m * v).sum() == pytest.approx(50.0 * (0.6 - t_star - 0.01), rel=1e-9)


def test_batch_equals_loop_of_single_runs(engine):
    """Dispersed masses, preloads and release times: one batch of 5 equals 5 single runs."""
    doc = validate_doc = two_bodies([dict(WELD, release={"at": 0.02})],
                                    [{"name": "s", "type": "spring", "bodies": ["a", "b"], "attach": [0, 0.5, 0],
                                      "direction": [1, 0, 0], "preload": 800.0, "stiffness": 4000.0,
                                      "stroke": 0.1}], t_end=0.4)
    rng = np.random.default_rng(3)
    over = {"bodies.b.mass": 400.0 + rng.normal(0, 20, 5), "forces.s.preload": 800.0 + rng.normal(0, 50, 5),
            "joints.j.release.at": 0.02 + rng.uniform(-0.004, 0.004, 5)}
    batch, _, _ = run(validate_doc, over, batch=5, history=(), engine=engine)
    for i in range(5):
        one, _, _ = run(doc, {k: v[i:i + 1] for k, v in over.items()}, batch=1, history=(), engine=engine)
        np.testing.assert_allclose(batch.y_end[i], one.y_end[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(batch.joint_release_time[i], one.joint_release_time[0], rtol=1e-12)
        np.testing.assert_allclose(batch.separation_velocity_end[i], one.separation_velocity_end[0], rtol=1e-12)


def test_bad_sample_fails_alone(engine):
    """A sample with a non-finite input is frozen and marked failed; the others finish."""
    doc = two_bodies([dict(WELD, release={"at": 0.01})], [], t_end=0.05)
    res, _, _ = run(doc, {"bodies.b.mass": np.array([400.0, np.nan, 410.0])}, batch=3, history=(), engine=engine)
    assert res.status.tolist() == [0, 1, 0]
    assert "non-finite" in res.error[1]
    assert np.all(res.t_end[[0, 2]] == pytest.approx(0.05))


def test_redundant_welds_share_the_load_and_warn(engine):
    """Two identical welds in parallel: the same motion as one weld, each carrying half."""
    w2 = dict(WELD, name="j2")
    th = [thruster("t", [1.5, 0.3, 0.2], [0.3, 1.0, 0.2], 500.0)]
    one, _, _ = run(two_bodies([WELD], th, t_end=0.1), history=(), engine=engine)
    two, _, _ = run(two_bodies([WELD, w2], th, t_end=0.1), history=(), engine=engine)
    np.testing.assert_allclose(two.y_end, one.y_end, rtol=0, atol=1e-9)
    np.testing.assert_allclose(two.joint_force_max[0], [one.joint_force_max[0, 0] / 2] * 2, rtol=1e-6)
    assert two.warnings[0] and "redundant" in two.warnings[0][0]
    assert not one.warnings[0]


def on_axis(forces, t_end):
    """Two bodies with their CGs on x either side of the bushing point, pushed along x at b's CG:
    no torque anywhere, the relative motion is one undamped oscillator."""
    doc = two_bodies([], [*forces, thruster("t", [1.0, 0.0, 0.0], [1, 0, 0], 200.0)], t_end=t_end)
    doc["bodies"][0]["cg"], doc["bodies"][1]["cg"] = [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]
    return doc


def test_bushing_under_a_step_load_is_an_oscillator(engine):
    """A step force F on b: the deflection is x = A (1 - cos w t) with w^2 = k / mu and
    A = F mu / (m_b k), so over half a period the largest deflection is 2A and the largest
    bushing force 2 F mu / m_b. Sampled at the 1 ms steps, a peak is missed by at most
    (w dt)^2 / 8 relative (4e-5 here); momentum grows as F t."""
    m_a, m_b, F, k = 1000.0, 400.0, 200.0, 1.0e5
    mu = m_a * m_b / (m_a + m_b)
    res, _, _ = run(on_axis([bushing()], t_end=0.3), history=(), engine=engine)
    A = F * mu / (m_b * k)
    assert res.joint_names == ("bu",)
    assert res.joint_drift_max[0, 0] == pytest.approx(2 * A, rel=1e-4)
    assert res.joint_force_max[0, 0] == pytest.approx(2 * F * mu / m_b, rel=1e-4)
    assert res.joint_moment_max[0, 0] == pytest.approx(0.0, abs=1e-9)
    assert (np.array([m_a, m_b]) * res.y_end[0, :, 3]).sum() == pytest.approx(F * 0.3, rel=1e-9)


def test_released_bushing_stops_counting_whatever_the_batch(engine):
    """Released at 0.05 s and at 0.25 s in one batch: each sample's deflection maximum is its
    own, A (1 - cos w t_r) for the early release (the deflection still grows when it lets go),
    not the separation that follows while the other sample is still held."""
    m_a, m_b, F, k = 1000.0, 400.0, 200.0, 1.0e5
    mu = m_a * m_b / (m_a + m_b)
    w, A = np.sqrt(k / mu), F * mu / (m_b * k)
    doc = on_axis([bushing({"at": 0.05})], t_end=0.3)
    over = {"forces.bu.release.at": np.array([0.05, 0.25])}
    batch, _, _ = run(doc, over, batch=2, history=(), engine=engine)
    assert batch.joint_release_time[:, 0].tolist() == [0.05, 0.25]
    assert batch.joint_drift_max[0, 0] == pytest.approx(A * (1 - np.cos(w * 0.05)), rel=1e-7)
    assert batch.joint_drift_max[1, 0] == pytest.approx(2 * A, rel=1e-4)
    for i in range(2):
        one, _, _ = run(doc, {"forces.bu.release.at": over["forces.bu.release.at"][i:i + 1]}, history=(), engine=engine)
        np.testing.assert_allclose(batch.joint_drift_max[i], one.joint_drift_max[0], rtol=1e-12)
        np.testing.assert_allclose(batch.y_end[i], one.y_end[0], rtol=1e-12, atol=1e-12)
