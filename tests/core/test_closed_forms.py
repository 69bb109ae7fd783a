"""SPEC 1-10 behaviours against closed forms, each on both engines (the ``engine`` fixture).

Where a case needs a fixed body, A weighs 1e9 kg (1e12 kg m^2): B's loads then move A by
m_B / m_A = 4e-7 of B's motion, so those cases are checked to 1e-5. Free-body and orbit cases
have no such error: RK4 at these steps is exact for polynomial motion and below 1e-10 relative
on the orbits, so they are checked to 1e-9 (1e-7 on a quantity that is a difference of two
numbers 1e3 times larger).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from campaign.columns import sample_columns
from core import quaternion as quat
from tests.helpers import body, history_states, run, two_bodies

MU, J2, RE = 3.986004418e14, 1.08262668e-3, 6.378137e6
WELD = {"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "weld"}
HEAVY = body("a", 1.0e9, [-1.0, 0.0, 0.0], [1.0e12, 1.0e12, 1.0e12, 0, 0, 0])


def columns(res, model) -> dict:
    """The ``samples.parquet`` columns of a result (SPEC 9's names and units)."""
    return sample_columns(res, model, np.arange(len(res.status)), 0.0)[0]


def grounded(joints=(), forces=(), **extra) -> dict:
    """``two_bodies`` with A so heavy that it stays put (to 4e-7 of B's motion)."""
    doc = two_bodies(joints, forces, **extra)
    doc["bodies"][0] = HEAVY
    return doc


def thrust(name, point, direction, times, forces, on="b", start=0.0):
    return {"name": name, "type": "thruster", "body": on, "point": point, "direction": direction,
            "thrust": {"time": times, "force": forces}, "start": {"at": start}}


# gravity

def test_free_fall_under_uniform_gravity(engine):
    """x(t) = x0 + v0 t + g t^2 / 2 for every body; the rates do not change (RK4 is exact here)."""
    g, v0 = np.array([0.3, -0.2, -9.81]), np.array([10.0, 0.0, 5.0])
    doc = two_bodies(t_end=0.5, stack={"position": [5.0, 6.0, 7.0], "velocity": v0.tolist(),
                                       "angular_velocity": [0.0, 0.0, 0.2]},
                     environment={"gravity": {"model": "uniform", "vector": g.tolist()}})
    res, model, params = run(doc, history=(), engine=engine)
    R0 = np.eye(3)
    for n in range(2):
        r0 = np.array([5.0, 6.0, 7.0]) + R0 @ params["body_cg"][0, n]
        v = v0 + np.cross([0.0, 0.0, 0.2], R0 @ params["body_cg"][0, n])
        np.testing.assert_allclose(res.y_end[0, n, 0:3], r0 + v * 0.5 + 0.5 * g * 0.25, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(res.y_end[0, n, 10:13], [0.0, 0.0, 0.2], atol=1e-13)


def test_circular_kepler_orbit_keeps_its_period_and_energy(engine):
    """Body a starts on a circular orbit of radius r: after t it is at angle n t (n = sqrt(mu/r^3),
    the period 2 pi / n), at radius r; body b, on a slightly eccentric orbit, keeps its specific
    energy v^2/2 - mu/r and angular momentum r x v."""
    r, t = 6.9e6, 600.0
    v = np.sqrt(MU / r)
    doc = two_bodies(t_end=t, dt=1.0, stack={"position": [r + 1.0, 0.0, 0.0], "velocity": [0.0, v, 0.0]},
                     environment={"gravity": {"model": "point_mass", "mu": MU}})
    res, model, params = run(doc, history=(), engine=engine)
    n = np.sqrt(MU / r ** 3)
    np.testing.assert_allclose(res.y_end[0, 0, 0:3], r * np.array([np.cos(n * t), np.sin(n * t), 0.0]),
                               rtol=0, atol=1e-9 * r)
    y0 = np.array([r + 1.0 + 1.2, 0.1, -0.05]), np.array([0.0, v, 0.0])
    y1 = res.y_end[0, 1, 0:3], res.y_end[0, 1, 3:6]
    energy = [0.5 * vv @ vv - MU / np.linalg.norm(rr) for rr, vv in (y0, y1)]
    h = [np.cross(rr, vv) for rr, vv in (y0, y1)]
    assert energy[1] == pytest.approx(energy[0], rel=1e-10)
    np.testing.assert_allclose(h[1], h[0], rtol=0, atol=1e-10 * np.linalg.norm(h[0]))


def j2_acceleration(r: np.ndarray) -> np.ndarray:
    """The J2 field as Vallado writes it (Fundamentals of Astrodynamics, eq. 8-30), typed here
    independently of ``core.gravity``."""
    x, y, z = r
    rn = np.linalg.norm(r)
    k = 1.5 * J2 * (RE / rn) ** 2
    s = 5.0 * z * z / (rn * rn)
    return -MU / rn ** 3 * np.array([x * (1 - k * (s - 1)), y * (1 - k * (s - 1)), z * (1 - k * (s - 3))])


def test_j2_orbit_follows_an_independent_integration(engine):
    """An orbit inclined 51.6 deg under J2 against solve_ivp (DOP853, rtol 1e-12) of Vallado's field:
    the engines' positions to 1e-9 of the radius after 600 s (the node has moved by J2's secular
    rate -3/2 n J2 (Re/p)^2 cos i = -1.4e-6 rad/s plus its short-period term, which such a short
    arc cannot separate, hence the independent solver rather than the averaged rate)."""
    r, inc, t = 6.9e6, np.radians(51.6), 600.0
    v = np.sqrt(MU / r) * np.array([0.0, np.cos(inc), np.sin(inc)])
    doc = two_bodies(t_end=t, dt=1.0, stack={"position": [r + 1.0, 0.0, 0.0], "velocity": v.tolist()},
                     environment={"gravity": {"model": "j2", "mu": MU, "j2": J2, "radius": RE}})
    res, model, params = run(doc, history=(), engine=engine)
    sol = solve_ivp(lambda _, s: np.concatenate((s[3:], j2_acceleration(s[:3]))), (0.0, t),
                    np.concatenate(([r, 0.0, 0.0], v)), method="DOP853", rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(res.y_end[0, 0, 0:3], sol.y[:3, -1], rtol=0, atol=1e-9 * r)
    np.testing.assert_allclose(res.y_end[0, 0, 3:6], sol.y[3:, -1], rtol=0, atol=1e-9 * np.linalg.norm(v))


# bodies and the stack

def test_products_of_inertia_as_six_entries_and_as_a_matrix(engine):
    """A torque-free tumbling body with products of inertia: the inertial angular momentum
    R I w_B, with I built by hand from SPEC 1's [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (the tensor's own
    entries), is conserved, and so is 0.5 w.I w; the 3x3 form of the same tensor gives the same run."""
    six = [150.0, 300.0, 350.0, 40.0, -25.0, 30.0]
    inertia = np.array([[150.0, 40.0, -25.0], [40.0, 300.0, 30.0], [-25.0, 30.0, 350.0]])
    results = []
    for form in (six, inertia.tolist()):
        doc = two_bodies(t_end=0.4, stack={"angular_velocity": [0.6, -0.4, 0.9]})
        doc["bodies"][1]["inertia"] = form
        results.append(run(doc, history=(), engine=engine)[0])
    np.testing.assert_array_equal(results[0].y_end, results[1].y_end)
    w0 = np.array([0.6, -0.4, 0.9])
    y = results[0].y_end[0, 1]
    R = quat.to_matrix(y[6:10])
    h0 = inertia @ w0
    np.testing.assert_allclose(R @ inertia @ y[10:13], h0, rtol=0, atol=1e-10 * np.linalg.norm(h0))
    assert 0.5 * y[10:13] @ inertia @ y[10:13] == pytest.approx(0.5 * w0 @ inertia @ w0, rel=1e-10)
    assert np.linalg.norm(y[10:13] - w0) > 0.05       # it does tumble


def test_stack_state_is_mapped_onto_each_body():
    """At t = 0 each body is at p + R cg, moves at v + (R w) x (R cg), has the stack's attitude
    and rates w in its own axes (SPEC 1); R from scipy's Rotation of the 3-2-1 angles."""
    att = {"roll_deg": 10.0, "pitch_deg": 20.0, "yaw_deg": 30.0}
    p, v, w = np.array([1.0, 2.0, 3.0]), np.array([100.0, -5.0, 2.0]), np.array([0.1, -0.2, 0.3])
    doc = two_bodies(t_end=0.002, stack={"position": p.tolist(), "velocity": v.tolist(), "attitude": att,
                                         "angular_velocity": w.tolist()})
    res, model, params = run(doc)
    t, y, _, _ = history_states(res)
    R = Rotation.from_euler("ZYX", [30.0, 20.0, 10.0], degrees=True).as_matrix()
    assert t[0] == 0.0
    for n, cg in enumerate(params["body_cg"][0]):
        np.testing.assert_allclose(y[0, n, 0:3], p + R @ cg, rtol=1e-15, atol=1e-13)
        np.testing.assert_allclose(y[0, n, 3:6], v + np.cross(R @ w, R @ cg), rtol=1e-15, atol=1e-13)
        np.testing.assert_allclose(quat.to_matrix(y[0, n, 6:10]), R, atol=1e-15)
        np.testing.assert_allclose(y[0, n, 10:13], w, rtol=1e-15)


def test_separation_metrics_and_end_rates_by_hand(engine):
    """A weld released at 0 on a stack spinning about z: each body flies straight on at its
    initial velocity and turns at w. The joint's two points, p_i = r_i + R(t)(J - cg_i), give the
    separation distance and its rate by hand; both bodies turn alike, so the relative angle is 0;
    p_end, q_end, r_end are the body rates (0, 0, w)."""
    w, t = 0.5, 0.4
    J = np.array([0.3, -0.2, 0.1])
    weld = {**WELD, "location": J.tolist(), "release": {"at": 0.0}}
    doc = two_bodies([weld], t_end=t, stack={"angular_velocity": [0.0, 0.0, w]})
    res, model, params = run(doc, history=(), engine=engine)
    Rz = Rotation.from_rotvec([0.0, 0.0, w * t]).as_matrix()
    pts, vel = [], []
    for cg in params["body_cg"][0]:
        v0 = np.cross([0.0, 0.0, w], cg)
        arm = Rz @ (J - cg)
        pts.append(cg + v0 * t + arm)
        vel.append(v0 + np.cross([0.0, 0.0, w], arm))
    d = pts[1] - pts[0]
    assert res.separation_distance_end[0, 0] == pytest.approx(np.linalg.norm(d), rel=1e-10)
    assert res.separation_velocity_end[0, 0] == pytest.approx(d @ (vel[1] - vel[0]) / np.linalg.norm(d), rel=1e-9)
    cols = columns(res, model)
    assert abs(cols["relative_angle_end.j"][0]) < 1e-6
    for name in ("a", "b"):
        assert (cols[f"p_end.{name}"][0], cols[f"q_end.{name}"][0]) == (pytest.approx(0.0, abs=1e-14),) * 2
        assert cols[f"r_end.{name}"][0] == pytest.approx(w, rel=1e-14)


# joints and their releases

def hinge_case(limit_deg, t_end):
    """B hinged about x at J on the fixed A, turned by a body-fixed thrust at its tip: a constant
    torque tau about the axis, so theta = tau t^2 / (2 I_axis), I_axis = I_xx + m (y^2 + z^2)."""
    J = [1.0, 0.0, 0.0]
    hinge = {"name": "j", "bodies": ["a", "b"], "location": J, "type": "hinge", "axis": [1.0, 0.0, 0.0]}
    if limit_deg is not None:
        hinge["release"] = {"angle_limit_deg": limit_deg}
    push = thrust("t", [1.2, 1.1, -0.05], [0.0, 0.0, 1.0], [0.0, 10.0], [2000.0, 2000.0])
    doc = grounded([hinge], [push], t_end=t_end)
    cg = np.array([1.2, 0.1, -0.05])
    tau = np.cross(np.array([1.2, 1.1, -0.05]) - J, [0.0, 0.0, 2000.0])[0]
    i_axis = 150.0 + 400.0 * ((cg[1] - J[1]) ** 2 + (cg[2] - J[2]) ** 2)
    return doc, tau / i_axis


def test_hinge_angle_in_degrees_and_its_angle_limit_release(engine):
    """Before the limit, relative_angle_end is the closed-form angle in degrees; a 30 deg
    angle_limit releases the hinge at t = sqrt(2 theta / alpha)."""
    doc, alpha = hinge_case(None, 0.2)
    res, model, _ = run(doc, history=(), engine=engine)
    deg = columns(res, model)["relative_angle_end.j"][0]
    assert deg == pytest.approx(np.degrees(0.5 * alpha * 0.2 ** 2), rel=1e-5)
    doc, alpha = hinge_case(30.0, 0.3)
    res = run(doc, history=(), engine=engine)[0]
    assert res.joint_release_time[0, 0] == pytest.approx(np.sqrt(2.0 * np.radians(30.0) / alpha), rel=1e-5)


def moment_case(release):
    """B welded to the fixed A; a thrust along z at (1.2, 1.1, -0.05) ramps 0 -> 5000 N in 1 s: the
    weld's moment about J = 0 is |r x F| = 5000 t |r x z|, its force 5000 t."""
    push = thrust("t", [1.2, 1.1, -0.05], [0.0, 0.0, 1.0], [0.0, 1.0], [0.0, 5000.0])
    return grounded([{**WELD, "release": release}], [push], t_end=0.1)


def test_weld_moment_limit_and_a_combined_release_first_trigger_wins(engine):
    arm = np.linalg.norm(np.cross([1.2, 1.1, -0.05], [0.0, 0.0, 1.0]))
    t_moment = 500.0 / (5000.0 * arm)                      # moment limit 500 N m: 0.061 s
    res = run(moment_case({"moment_limit": 500.0}), history=(), engine=engine)[0]
    assert res.joint_release_time[0, 0] == pytest.approx(t_moment, rel=1e-5)
    # combined: a time before the moment's trigger wins, and a later one loses to the moment
    res = run(moment_case({"moment_limit": 500.0, "at": 0.03}), history=(), engine=engine)[0]
    assert res.joint_release_time[0, 0] == pytest.approx(0.03, abs=1e-12)
    res = run(moment_case({"moment_limit": 500.0, "at": 0.09, "force_limit": 1.0e6}), history=(), engine=engine)[0]
    assert res.joint_release_time[0, 0] == pytest.approx(t_moment, rel=1e-5)
    assert res.joint_moment_max[0, 0] == pytest.approx(500.0, rel=1e-5)


def test_cylindrical_travel_limit(engine):
    """A cylindrical joint along x, B pushed along it through its CG by 400 N: s = a t^2 / 2 with
    a = 1 m/s^2; a travel limit of 0.02 m releases it at t = 0.2 s."""
    cyl = {"name": "j", "bodies": ["a", "b"], "location": [1.2, 0.1, -0.05], "type": "cylindrical",
           "axis": [1.0, 0.0, 0.0], "release": {"travel_limit": 0.02}}
    push = thrust("t", [1.2, 0.1, -0.05], [1.0, 0.0, 0.0], [0.0, 10.0], [400.0, 400.0])
    res = run(grounded([cyl], [push], t_end=0.25), history=(), engine=engine)[0]
    assert res.joint_release_time[0, 0] == pytest.approx(0.2, rel=1e-5)


# force elements

def test_damped_spring_law_and_its_zero_force_clamp(engine):
    """B on a damped spring along its CG line (A fixed): m s'' = P - k s - c s' while that is
    positive. The law reaches zero (at the speed's maximum, before the 1 m stroke) and the spring
    lets go: B leaves at s'(t1), with t1 the root of the law on the damped oscillator's solution."""
    P, k, c, m = 2000.0, 4.0e4, 800.0, 400.0
    spring = {"name": "s", "type": "spring", "bodies": ["a", "b"], "attach": [1.2, 0.1, -0.05],
              "direction": [1.0, 0.0, 0.0], "preload": P, "stiffness": k, "damping": c, "stroke": 1.0}
    res = run(grounded([], [spring], t_end=0.2), history=(), engine=engine)[0]
    w0, z = np.sqrt(k / m), c / (2.0 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1.0 - z * z)

    def s(t):
        return P / k * (1.0 - np.exp(-z * w0 * t) * (np.cos(wd * t) + z * w0 / wd * np.sin(wd * t)))

    def sdot(t):
        return P / k * np.exp(-z * w0 * t) * (w0 ** 2 / wd) * np.sin(wd * t)

    t1 = brentq(lambda t: P - k * s(t) - c * sdot(t), 1e-4, np.pi / wd)
    assert s(t1) < 1.0                                           # the clamp, not the stroke, ends it
    assert res.y_end[0, 1, 3] == pytest.approx(sdot(t1), rel=1e-5)


def test_pusher_table_in_closed_form(engine):
    """Force falling linearly from F0 to 0 over the stroke S, on two free bodies along their CG
    line: its work F0 S / 2 = mu v^2 / 2 gives the separation velocity; momentum stays zero."""
    F0, S = 3000.0, 0.1
    pusher = {"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0.0, 0.0, 0.0],
              "direction": [1.0, 0.0, 0.0], "stroke": S,
              "force_vs_extension": {"extension": [0.0, S], "force": [F0, 0.0]}}
    doc = two_bodies([], [pusher], t_end=0.3)
    doc["bodies"][1]["cg"] = [1.2, 0.0, 0.0]
    res, model, params = run(doc, history=(), engine=engine)
    m = params["body_mass"][0]
    mu = m[0] * m[1] / m.sum()
    v = res.y_end[0, :, 3]
    assert v[1] - v[0] == pytest.approx(np.sqrt(F0 * S / mu), rel=1e-9)
    assert abs(m @ v) < 1e-9 * m[1] * abs(v[1])


def test_thruster_started_late_with_a_varying_table(engine):
    """Thrust through B's CG along x from t = 0.05 s: 0 -> 1000 N in 0.1 s, then to 500 N at 0.2 s.
    Before the start nothing moves; after, B's velocity is the table's impulse over its mass."""
    push = thrust("t", [1.2, 0.1, -0.05], [1.0, 0.0, 0.0], [0.0, 0.1, 0.2], [0.0, 1000.0, 500.0], start=0.05)
    early = run(two_bodies([], [push], t_end=0.05), history=(), engine=engine)[0]
    assert np.abs(early.y_end[0, :, 3:6]).max() == 0.0
    late = run(two_bodies([], [push], t_end=0.3), history=(), engine=engine)[0]
    impulse = 0.5 * 0.1 * 1000.0 + 0.5 * (1000.0 + 500.0) * 0.1 + 500.0 * 0.05    # the table holds its last value
    assert late.y_end[0, 1, 3] == pytest.approx(impulse / 400.0, rel=1e-12)


def test_bushing_rotational_stiffness_and_damping(engine):
    """B held at its CG by a bushing to the fixed A, turned about x by a pure couple tau (two
    opposite thrusts): theta(t) = tau/K (1 - e^{-z w t} (cos wd t + z w / wd sin wd t)),
    w = sqrt(K / I_xx); relative_angle_end is theta in degrees."""
    K, C, i_xx, tau = 3.0e4, 600.0, 150.0, 300.0
    cg = [1.2, 0.1, -0.05]
    bushing = {"name": "u", "type": "bushing", "bodies": ["a", "b"], "location": cg,
               "stiffness": [1e8, 1e8, 1e8, K, 1e8, 1e8], "damping": [0.0, 0.0, 0.0, C, 0.0, 0.0]}
    couple = [thrust("t1", [1.2, 1.1, -0.05], [0.0, 0.0, 1.0], [0.0, 10.0], [150.0, 150.0]),
              thrust("t2", [1.2, -0.9, -0.05], [0.0, 0.0, -1.0], [0.0, 10.0], [150.0, 150.0])]
    t = 0.25
    res, model, _ = run(grounded([], [bushing, *couple], t_end=t, dt=5e-4), history=(), engine=engine)
    w0, z = np.sqrt(K / i_xx), C / (2.0 * np.sqrt(K * i_xx))
    wd = w0 * np.sqrt(1.0 - z * z)
    theta = tau / K * (1.0 - np.exp(-z * w0 * t) * (np.cos(wd * t) + z * w0 / wd * np.sin(wd * t)))
    assert columns(res, model)["relative_angle_end.u"][0] == pytest.approx(np.degrees(theta), rel=1e-5)


def test_a_spring_that_regains_contact_pushes_again(engine):
    """A constant-force spring (P, k = 0, stroke S) kicks B off the fixed A against a constant
    pull G < P back towards A. Out of the stroke B comes back; re-entering, the spring pushes
    again and B turns round inside the stroke (without it B would hit A at 0.8 s): motion
    symmetric in time, B is at s = 0 with zero speed at t = 2 (t1 + t2), t1 = sqrt(2 S / a1) and
    t2 = v1 m / G the flight out and back over the stroke's end."""
    P, G, S, m = 2000.0, 500.0, 0.05, 400.0
    spring = {"name": "s", "type": "spring", "bodies": ["a", "b"], "attach": [1.2, 0.1, -0.05],
              "direction": [1.0, 0.0, 0.0], "preload": P, "stiffness": 0.0, "stroke": S}
    pull = thrust("g", [1.2, 0.1, -0.05], [-1.0, 0.0, 0.0], [0.0, 10.0], [G, G])
    a1 = (P - G) / m
    t1 = np.sqrt(2.0 * S / a1)
    t2 = 2.0 * a1 * t1 / (G / m)
    half = t1 + t2 + 0.5 * t1          # back in contact, half way down: s = S - (v1 tau - a1 tau^2 / 2)
    res = run(grounded([], [spring, pull], t_end=half, dt=5e-3), history=(), engine=engine)[0]
    tau = 0.5 * t1
    s = S - (a1 * t1 * tau - 0.5 * a1 * tau ** 2)
    y = res.y_end[0]
    assert (y[1, 0] - y[0, 0]) - 2.2 == pytest.approx(s, rel=1e-5)          # B from A along x
    assert y[1, 3] - y[0, 3] == pytest.approx(-(a1 * t1 - a1 * tau), rel=1e-5)
