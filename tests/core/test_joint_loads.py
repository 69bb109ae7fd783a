"""Joint loads per axis (SPEC 13), contacts that only push and the ground (SPEC 12): the load a
joint exerts on B, in the joint frame fixed in A, moments about B's copy of the joint point,
against Newton-Euler of B by hand, on both engines.

Tolerances: at t = 0 the bodies are at rest, so the loads are those of one constraint solve
(1e-9 relative leaves room for its Jacobi-scaled, regularised solve); in pure translation the
loads are constant, so their extremes over the run equal the hand values to the same 1e-9.
"""

from __future__ import annotations

import numpy as np
import pytest

from campaign.columns import LOAD_AXES, history_columns, sample_columns
from tests.helpers import history_states, run, two_bodies

ENGINES = ("numpy", "numba")
AXIS, AXIS2 = np.array([0.6, 0.8, 0.0]), np.array([0.0, 0.3, 1.0])


def frame():
    """The weld's frame in stack axes (SPEC 3: x = axis, y = axis2 made perpendicular, z = x x y)."""
    x = AXIS / np.linalg.norm(AXIS)
    y = AXIS2 - AXIS2 @ x * x
    y /= np.linalg.norm(y)
    return np.stack((x, y, np.cross(x, y)))


def pair(point, direction, thrust=1000.0, t_end=0.05):
    """Bodies a and b of ``two_bodies`` welded at (0.1, -0.2, 0.05) in the frame above, at rest,
    with a constant thrust on a; no gravity."""
    doc = two_bodies([{"name": "j", "bodies": ["a", "b"], "location": [0.1, -0.2, 0.05], "type": "weld",
                       "axis": AXIS.tolist(), "axis2": AXIS2.tolist()}],
                     [{"name": "motor", "type": "thruster", "body": "a", "point": list(point),
                       "direction": list(direction), "thrust": {"time": [0.0, 10.0], "force": [thrust, thrust]}}],
                     t_end=t_end, dt=1e-3, history_every=10)
    doc["stack"] = {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0],
                    "attitude": {"quaternion": [1.0, 0.0, 0.0, 0.0]}, "angular_velocity": [0.0, 0.0, 0.0]}
    return doc


def by_hand(doc):
    """Newton-Euler of the rigid pair at rest, then of B alone: the force f on B at its joint point
    and the couple t about it, ``t = I_B alpha - (P - c_B) x f``; in the joint frame."""
    a, b = doc["bodies"]
    m = np.array([a["mass"], b["mass"]])
    c = np.array([a["cg"], b["cg"]], float)
    inertia = [np.diag(x["inertia"][:3]).astype(float) for x in (a, b)]
    th = doc["forces"][0]
    F = th["thrust"]["force"][0] * np.asarray(th["direction"], float) / np.linalg.norm(th["direction"])
    G = (m[:, None] * c).sum(0) / m.sum()
    I_tot = sum(inertia[i] + m[i] * ((c[i] - G) @ (c[i] - G) * np.eye(3) - np.outer(c[i] - G, c[i] - G)) for i in (0, 1))
    alpha = np.linalg.solve(I_tot, np.cross(np.asarray(th["point"], float) - G, F))
    a_B = F / m.sum() + np.cross(alpha, c[1] - G)
    f = m[1] * a_B
    P = np.asarray(doc["joints"][0]["location"], float)
    t = inertia[1] @ alpha - np.cross(P - c[1], f)
    E = frame()
    return np.concatenate((E @ f, E @ t))


@pytest.mark.parametrize("engine", ENGINES)
def test_loads_per_axis_of_a_welded_pair_with_an_offset_thrust(engine):
    """Thrust off the pair's cg: at t = 0 the six components on B are Newton-Euler's of B (its
    share of the pair's acceleration and angular acceleration), their magnitudes the
    ``joint_force``/``joint_moment`` of the same instant."""
    doc = pair([-2.0, 0.5, 0.3], [1.0, 0.2, -0.1])
    res, model, _ = run(doc, engine=engine)
    want = by_hand(doc)
    t, _, force, moment = history_states(res)
    load = res.history.joint_load[0][np.concatenate(res.history.sample) == 0][:, 0]      # (k, 6), joint j
    assert t[0] == 0.0
    np.testing.assert_allclose(load[0], want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    np.testing.assert_allclose(np.linalg.norm(load[:, :3], axis=-1), force[:, 0], rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(load[:, 3:], axis=-1), moment[:, 0], rtol=1e-12)
    assert np.all(res.joint_load_max[0, 0] >= load.max(axis=0)) and np.all(res.joint_load_min[0, 0] <= load.min(axis=0))
    assert np.all(np.abs(want) > 1.0)       # every component is exercised


@pytest.mark.parametrize("engine", ENGINES)
def test_loads_per_axis_in_pure_translation_are_constant_and_signed(engine):
    """Thrust through the pair's cg: no rotation, the load on B is m_B F / M at its joint point and
    the couple -(P - c_B) x f, constant, so each component's max and min over the run are that
    value with its sign; the tables carry them as ``joint_load_max/min.<joint>.<axis>``."""
    doc0 = pair([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    a, b = doc0["bodies"]
    G = (a["mass"] * np.array(a["cg"]) + b["mass"] * np.array(b["cg"])) / (a["mass"] + b["mass"])
    doc = pair((G + [-1.0, 0.0, 0.0]).tolist(), [1.0, 0.0, 0.0], t_end=0.2)
    res, model, params = run(doc, engine=engine)
    want = by_hand(doc)
    f_B = b["mass"] * 1000.0 / (a["mass"] + b["mass"]) * np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(want[3:], frame() @ -np.cross(np.array([0.1, -0.2, 0.05]) - b["cg"], f_B))
    scale = np.abs(want).max()
    np.testing.assert_allclose(res.joint_load_max[0, 0], want, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(res.joint_load_min[0, 0], want, rtol=1e-9, atol=1e-9 * scale)
    cols, units = sample_columns(res, model, np.array([0]), 0.0)
    for k, axis in enumerate(LOAD_AXES):
        assert cols[f"joint_load_max.j.{axis}"][0] == res.joint_load_max[0, 0, k]
        assert cols[f"joint_load_min.j.{axis}"][0] == res.joint_load_min[0, 0, k]
        assert units[f"joint_load_max.j.{axis}"] == ("N" if k < 3 else "N m")
    hcols, _ = history_columns(res, model, np.array([0]))
    np.testing.assert_allclose(hcols["joint_load.j.Fy"], want[1], rtol=1e-9, atol=1e-9 * scale)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_contact_that_only_pushes_opens_when_it_would_pull(engine):
    """A pushed by F_A through its cg, B ahead of it on the x axis pulled forward by a ramp
    k t through its cg, held by a weld with ``on_tension``: the contact force on B along x is
    (m_B F_A - m_A k t) / M, so B lifts off at t* = m_B F_A / (m_A k) exactly; then each flies
    under its own thrust: v_B(T) = (F_A t* + k t*^2 / 2) / M + k (T^2 - t*^2) / (2 m_B)."""
    mA, mB, FA, k, T = 1000.0, 400.0, 1000.0, 2000.0, 0.5
    doc = two_bodies([{"name": "cradle", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "weld",
                       "release": {"on_tension": True}}],
                     [{"name": "push", "type": "thruster", "body": "a", "point": [-1.0, 0.0, 0.0], "direction": [1, 0, 0],
                       "thrust": {"time": [0.0, 10.0], "force": [FA, FA]}},
                      {"name": "pull", "type": "thruster", "body": "b", "point": [1.2, 0.0, 0.0], "direction": [1, 0, 0],
                       "thrust": {"time": [0.0, 10.0], "force": [0.0, 10.0 * k]}}],
                     t_end=T, dt=1e-3, history_every=10)
    doc["bodies"][1]["cg"] = [1.2, 0.0, 0.0]
    doc["stack"] = {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0],
                    "attitude": {"quaternion": [1.0, 0.0, 0.0, 0.0]}, "angular_velocity": [0.0, 0.0, 0.0]}
    res, _, _ = run(doc, engine=engine)
    t_star = mB * FA / (mA * k)
    assert res.joint_release_time[0, 0] == pytest.approx(t_star, abs=1e-10)
    M = mA + mB
    v_B = (FA * t_star + 0.5 * k * t_star ** 2) / M + k * (T ** 2 - t_star ** 2) / (2 * mB)
    assert res.y_end[0, 1, 3] == pytest.approx(v_B, rel=1e-9)
    assert res.joint_load_min[0, 0, 0] == pytest.approx(0.0, abs=1e-6)      # never pulled
    assert res.joint_load_max[0, 0, 0] == pytest.approx(mB * FA / M, rel=1e-9)   # at t = 0


def test_on_tension_is_a_release_rule_of_the_schema():
    """``on_tension`` is a boolean of ``release``; anything else is refused with its field."""
    from scenario.problems import ScenarioError
    from scenario.validation import validate
    doc = pair([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    doc["joints"][0]["release"] = {"on_tension": "sometimes"}
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    assert "joints[0].release.on_tension" in [p.path for p in err.value.problems]


# -- the ground (SPEC 12) --------------------------------------------------------------------

G, THETA = 9.81, np.radians(30.0)


def rail(F=5000.0, m=200.0, L=1.0, stroke=0.5, t_end=0.6):
    """A sled on a rail fixed to the ground (a slider along x released at travel L), pushed by a
    jack between the ground and the sled over ``stroke`` with force F, under gravity tilted 30
    degrees from the rail's axis towards -z; the sled's cg is off the rail's line."""
    return {
        "name": "rail",
        "stack": {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0],
                  "attitude": {"quaternion": [1.0, 0.0, 0.0, 0.0]}, "angular_velocity": [0.0, 0.0, 0.0]},
        "environment": {"gravity": {"model": "uniform", "vector": [-G * np.cos(THETA), 0.0, -G * np.sin(THETA)]}},
        "bodies": [{"name": "ground", "fixed": True},
                   {"name": "sled", "mass": m, "cg": [0.5, 0.0, 0.2], "inertia": [20.0, 30.0, 40.0, 0, 0, 0]}],
        "joints": [{"name": "rail", "bodies": ["ground", "sled"], "location": [0.0, 0.0, 0.0], "type": "slider",
                    "axis": [1.0, 0.0, 0.0], "release": {"travel_limit": L}}],
        "forces": [{"name": "jack", "type": "pusher", "bodies": ["ground", "sled"], "attach": [0.0, 0.0, 0.1],
                    "direction": [1.0, 0.0, 0.0], "stroke": stroke,
                    "force_vs_extension": {"extension": [0.0, stroke], "force": [F, F]}}],
        "simulation": {"t_end": t_end, "dt": 1e-3, "history_every": 5},
    }


@pytest.mark.parametrize("engine", ENGINES)
def test_a_sled_on_a_rail_fixed_to_the_ground(engine):
    """Piecewise-constant accelerations, so RK4 is exact: the jack drives the sled at
    F/m - g cos(theta) over its stroke, the sled coasts at -g cos(theta) to the rail's end, where it
    is released at t_r; the rail's lateral reaction on the sled is m g sin(theta) (Fz, joint frame
    fixed in the ground), its moment about the sled's joint point  -(P - c) x f - (p_jack - c) x F
    (My = 9.5 N m while jacked, -490.5 after); then a ballistic flight; the ground never moves."""
    F, m, L, stroke, T = 5000.0, 200.0, 1.0, 0.5, 0.6
    res, model, params = run(rail(F, m, L, stroke, T), engine=engine)
    gx, gz = G * np.cos(THETA), G * np.sin(THETA)
    a1 = F / m - gx
    t1 = np.sqrt(2 * stroke / a1)
    v1 = a1 * t1
    v_r = np.sqrt(v1 ** 2 - 2 * gx * (L - stroke))
    t_r = t1 + (v1 - v_r) / gx
    assert res.joint_release_time[0, 0] == pytest.approx(t_r, abs=1e-9)
    tau = T - t_r
    cg = np.array([0.5 + L + v_r * tau - 0.5 * gx * tau ** 2, 0.0, 0.2 - 0.5 * gz * tau ** 2])
    np.testing.assert_allclose(res.y_end[0, 1, 0:3], cg, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.y_end[0, 1, 3:6], [v_r - gx * tau, 0.0, -gz * tau], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.y_end[0, 1, 10:13], 0.0, atol=1e-9)
    np.testing.assert_array_equal(res.y_end[0, 0, 0:6], 0.0)             # the ground stays put
    np.testing.assert_array_equal(res.y_end[0, 0, 6:13], [1.0, 0, 0, 0, 0, 0, 0])
    t, _, _, _ = history_states(res)
    load = res.history.joint_load[0][:, 0]
    rail_on = t < t_r - 1e-6
    jacked = t < t1 - 1e-6
    np.testing.assert_allclose(load[rail_on, 2], m * gz, rtol=1e-9)          # the lateral reaction
    np.testing.assert_allclose(load[rail_on, 0:2], 0.0, atol=1e-9 * m * gz)   # free along x, nothing along y
    # about the sled's joint point: P - c = (-0.5, 0, -0.2) and p_jack - c = (-0.5, 0, -0.1), so
    # My = -0.5 m g sin(theta) + 0.1 F while jacked and -0.5 m g sin(theta) after
    np.testing.assert_allclose(load[jacked, 4], -0.5 * m * gz + 0.1 * F, rtol=1e-9)
    np.testing.assert_allclose(load[rail_on & ~jacked & (t > t1 + 1e-6), 4], -0.5 * m * gz, rtol=1e-9)
    np.testing.assert_allclose(load[~rail_on & (t > t_r + 1e-6)], 0.0, atol=0.0)
    assert res.joint_load_max[0, 0, 4] == pytest.approx(-0.5 * m * gz + 0.1 * F, rel=1e-9)     # 9.5 N m
    assert res.joint_load_min[0, 0, 4] == pytest.approx(-0.5 * m * gz, rel=1e-9)               # -490.5 N m
    assert np.isnan(res.mass_end[0, 0]) and res.mass_end[0, 1] == m


@pytest.mark.parametrize("change, field", [
    (lambda d: d["bodies"][0].update(mass=5.0), "bodies[0].mass"),
    (lambda d: d["bodies"][1].pop("inertia"), "bodies[1].inertia"),
    (lambda d: d["stack"].update(velocity=[1.0, 0.0, 0.0]), "stack.velocity"),
    (lambda d: d["bodies"][1].update(fixed=True, mass=None, cg=None, inertia=None), "bodies"),
    (lambda d: d.update(dispersions=[{"target": "bodies.ground.fixed", "distribution": "bernoulli", "p": 0.1}]),
     "dispersions[0].target"),
])
def test_bad_grounds_name_their_field(change, field):
    from scenario.problems import ScenarioError
    from scenario.validation import validate
    doc = rail()
    change(doc)
    doc["bodies"] = [{k: v for k, v in b.items() if v is not None} for b in doc["bodies"]]
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    assert field in [p.path for p in err.value.problems], err.value


@pytest.mark.parametrize("engine", ENGINES)
def test_travel_limit_of_a_custom_joint_along_its_free_translation(engine):
    """A custom joint free along y only, B pushed along y through its cg: nothing loads the joint,
    B travels F t^2 / (2 m_B) along the joint's y and is released at t = sqrt(2 L m_B / F)."""
    F, mB, L = 800.0, 400.0, 0.05
    doc = two_bodies([{"name": "guide", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "custom",
                       "free": {"translation": ["y"]}, "release": {"travel_limit": L}}],
                     [{"name": "push", "type": "thruster", "body": "b", "point": [1.2, 0.0, 0.0], "direction": [0, 1, 0],
                       "thrust": {"time": [0.0, 10.0], "force": [F, F]}}], t_end=0.6, dt=1e-3, history_every=10)
    doc["bodies"][1]["cg"] = [1.2, 0.0, 0.0]
    doc["stack"] = {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0],
                    "attitude": {"quaternion": [1.0, 0.0, 0.0, 0.0]}, "angular_velocity": [0.0, 0.0, 0.0]}
    res, _, _ = run(doc, engine=engine)
    assert res.joint_release_time[0, 0] == pytest.approx(np.sqrt(2 * L * mB / F), abs=1e-9)
    np.testing.assert_allclose(res.joint_load_max[0, 0], 0.0, atol=1e-6)


@pytest.mark.parametrize("joint", [{"type": "weld"}, {"type": "custom", "free": {"rotation": ["x"]}}])
def test_travel_limit_needs_a_free_translation(joint):
    from scenario.problems import ScenarioError
    from scenario.validation import validate
    doc = two_bodies([{"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], **joint,
                       "release": {"travel_limit": 0.1}}])
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    assert "joints[0].release.travel_limit" in [p.path for p in err.value.problems], err.value


@pytest.mark.parametrize("engine", ENGINES)
def test_a_preloaded_bushing_gives_the_bodies_its_stored_energy(engine):
    """A separation impulse device: a bushing preloaded by P along x, held by a bolt (a weld, which
    carries P until it is cut at 20 ms), then alone: the relative motion is
    x = (P/K)(1 - cos(w t)), w = sqrt(K / mu), and the bushing lets go at its free length x = P/K
    (``on_tension``), a quarter period after the cut, with the relative speed P / sqrt(K mu): the
    bodies have its stored energy P^2 / (2 K)."""
    P, K, ma, mb, cut = 2.0e3, 2.0e5, 1000.0, 400.0, 0.02
    doc = two_bodies([{"name": "bolt", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "weld",
                       "release": {"at": cut}}],
                     [{"name": "device", "type": "bushing", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0],
                       "stiffness": [K, 1e7, 1e7, 1e6, 1e6, 1e6], "preload": [P, 0.0, 0.0, 0.0, 0.0, 0.0],
                       "release": {"on_tension": True}}], t_end=0.2, dt=1e-4, history_every=10)
    doc["bodies"][1]["cg"] = [1.2, 0.0, 0.0]
    doc["stack"] = {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0],
                    "attitude": {"quaternion": [1.0, 0.0, 0.0, 0.0]}, "angular_velocity": [0.0, 0.0, 0.0]}
    res, _, _ = run(doc, engine=engine)
    mu = ma * mb / (ma + mb)
    omega = np.sqrt(K / mu)
    t, _, force, _ = history_states(res)
    assert force[0, 0] == pytest.approx(P, rel=1e-9)                 # the bolt holds the preload
    assert res.joint_release_time[0, 1] == pytest.approx(cut + np.pi / (2 * omega), abs=1e-9)
    v_rel = res.y_end[0, 1, 3] - res.y_end[0, 0, 3]
    assert v_rel == pytest.approx(P / np.sqrt(K * mu), rel=1e-8)
    ke = 0.5 * (ma * res.y_end[0, 0, 3] ** 2 + mb * res.y_end[0, 1, 3] ** 2)
    assert ke == pytest.approx(P ** 2 / (2 * K), rel=1e-8)
    assert abs(res.energy_error_rel[0]) < 1e-8
