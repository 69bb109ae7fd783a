"""Aerodynamics against references: the 1976 standard's table, closed-form loads, linear pitch
oscillation, exact multilinear interpolation, hand-computed flight state, interaction tables."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core import aero
from core.atmosphere import us1976
from core.bodies import inertial, initial_state, kinematics
from core.dynamics import Mode, rhs
from core.tables import grid_interp
from scenario.compile import compile_scenario
from scenario.validation import ScenarioError, validate
from tests.helpers import history_states, one_body, run

# U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), geometric altitude: T (K), p (Pa), rho (kg/m^3), a (m/s)
STANDARD = [
    (0.0, 288.150, 1.01325e5, 1.2250, 340.29),
    (5000.0, 255.676, 5.4048e4, 7.3643e-1, 320.55),
    (10000.0, 223.252, 2.6500e4, 4.1351e-1, 299.53),
    (20000.0, 216.650, 5.5293e3, 8.8910e-2, 295.07),
    (30000.0, 226.509, 1.1970e3, 1.8410e-2, 301.71),
    (50000.0, 270.650, 7.9779e1, 1.0269e-3, 329.80),
    (80000.0, 198.639, 1.0524e0, 1.8458e-5, 282.54),
    (86000.0, 186.946, 3.7338e-1, 6.958e-6, 274.10),
]


@pytest.mark.parametrize("z, T, p, rho, a", STANDARD)
def test_us1976_matches_the_published_table_to_its_digits(z, T, p, rho, a):
    t, pp, r, s = us1976(np.array([z]))
    assert t[0] == pytest.approx(T, abs=6e-4)
    assert pp[0] == pytest.approx(p, rel=1e-4)       # five printed digits
    assert r[0] == pytest.approx(rho, rel=1e-4 if z < 86000 else 2e-4)
    assert s[0] == pytest.approx(a, abs=6e-3)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=8, max_size=8), st.integers(0, 2**31))
def test_grid_interp_is_exact_on_multilinear_fields_and_clamps(c, seed):
    rng = np.random.default_rng(seed)
    grids = (np.array([0.0, 1.0, 2.5, 4.0]), np.array([-5.0, 0.0, 5.0]), np.array([0.1, 0.7]))

    def f(x, y, z):
        return c[0] + c[1] * x + c[2] * y + c[3] * z + c[4] * x * y + c[5] * x * z + c[6] * y * z + c[7] * x * y * z

    X, Y, Z = np.meshgrid(*grids, indexing="ij")
    values = np.stack((f(X, Y, Z), 2 * f(X, Y, Z)), axis=-1)
    q = np.column_stack([rng.uniform(g[0], g[-1], 40) for g in grids])
    got = grid_interp(grids, values, q)
    want = f(*q.T)
    np.testing.assert_allclose(got[:, 0], want, atol=1e-9)
    np.testing.assert_allclose(got[:, 1], 2 * want, atol=1e-9)
    out = q + np.array([10.0, -20.0, 3.0])
    clamped = np.column_stack([np.clip(out[:, d], g[0], g[-1]) for d, g in enumerate(grids)])
    np.testing.assert_allclose(grid_interp(grids, values, out), grid_interp(grids, values, clamped), atol=1e-12)


def model_state(doc):
    model, params = compile_scenario(validate(doc), None, 1)
    y = initial_state(params["body_cg"], params["stack_position"], params["stack_velocity"],
                      params["stack_quaternion"], params["stack_rate"])
    return model, params, y


def mode_of(model, params):
    """The discrete state at t = 0 of a scenario without joints or force elements."""
    B = params.batch
    empty = np.zeros((B, 0), bool)
    return Mode(np.ones((B, model.n_joint), bool), params["spring_enabled"].copy(), params["pusher_enabled"].copy(),
                params["bushing_enabled"].copy(), np.full((B, 0), np.inf), empty, params["stack_position"].copy(),
                np.zeros((B, model.n_body), bool))


def test_flight_state_against_hand_computation():
    doc = one_body(free={"axes": {"mach": [0.0, 5.0]}, "coefficients": {"CA": [0.0, 0.0]}}, velocity=(100.0, 10.0, 20.0))
    model, params, y = model_state(doc)
    fs = aero.flight_state(kinematics(y), model.aero, params)
    V = np.sqrt(100**2 + 10**2 + 20**2)
    assert fs["mach"][0, 0] == pytest.approx(V / 300.0, rel=1e-12)
    assert fs["alpha_deg"][0, 0] == pytest.approx(np.degrees(np.arctan2(20.0, 100.0)), rel=1e-12)
    assert fs["beta_deg"][0, 0] == pytest.approx(np.degrees(np.arcsin(10.0 / V)), rel=1e-12)
    assert fs["q"][0, 0] == pytest.approx(0.5 * 0.05 * V**2, rel=1e-12)
    # nose 7 deg up, flying level along x: the air comes from below, alpha = +7 deg
    pitched = one_body(free=doc["bodies"][0]["aero"]["free"], velocity=(200.0, 0.0, 0.0),
                       attitude={"roll_deg": 0, "pitch_deg": 7.0, "yaw_deg": 0})
    model, params, y = model_state(pitched)
    fs = aero.flight_state(kinematics(y), model.aero, params)
    assert fs["alpha_deg"][0, 0] == pytest.approx(7.0, abs=1e-12) and abs(fs["beta_deg"][0, 0]) < 1e-12


def test_constant_coefficients_give_the_closed_form_force_and_moment():
    """F_B = q S (-CA, CY, -CN) at the moment point; M = q S L (Cl, Cm, Cn) + (p_mp - cg) x F_B."""
    coefs = {"CA": 0.3, "CY": -0.05, "CN": 0.8, "Cl": 0.01, "Cm": -0.12, "Cn": 0.02}
    doc = one_body(free={"axes": {"mach": [2.0]}, "coefficients": {k: [v] for k, v in coefs.items()}},
                   velocity=(600.0, 0.0, 0.0))
    model, params, y = model_state(doc)
    frame = inertial(y, np.zeros(1), -params["stack_position"], -params["stack_velocity"])   # the engines' frame
    dy, _, _ = rhs(np.zeros(1), frame, mode_of(model, params), model, params, want_aux=False)
    q, S, L = 0.5 * 0.05 * 600.0**2, 1.5, 2.0
    F = q * S * np.array([-coefs["CA"], coefs["CY"], -coefs["CN"]])
    arm = np.array([1.5, 0.0, 0.0]) - np.array([1.2, 0.1, -0.05])
    M = q * S * L * np.array([coefs["Cl"], coefs["Cm"], coefs["Cn"]]) + np.cross(arm, F)
    inertia = np.diag([150.0, 300.0, 350.0])
    np.testing.assert_allclose(dy[0, 0, 3:6], F / 400.0, rtol=1e-12)
    np.testing.assert_allclose(dy[0, 0, 10:13], np.linalg.solve(inertia, M), rtol=1e-12)


def test_statically_stable_body_oscillates_at_the_linear_theory_frequency():
    """Cm = Cm_alpha alpha and no force: the CG keeps its velocity, the body pitches about it with
    alpha = theta, so I theta'' = q S L Cm_alpha theta exactly: theta = theta0 cos(w t),
    w^2 = -Cm_alpha q S L / I (linear theory), checked to the integrator's accuracy."""
    cm_alpha = -0.02                                     # per degree
    doc = one_body(free={"axes": {"alpha_deg": [-20.0, 20.0]}, "coefficients": {"Cm": [-20 * cm_alpha, 20 * cm_alpha]}},
                   velocity=(400.0, 0.0, 0.0), attitude={"roll_deg": 0, "pitch_deg": 2.0, "yaw_deg": 0},
                   t_end=3.0, history_every=10)
    doc["simulation"]["dt"] = 1e-3
    res, model, params = run(doc)
    t, y, _, _ = history_states(res)
    q, S, L, Iyy = 0.5 * 0.05 * 400.0**2, 1.5, 2.0, 300.0
    w = np.sqrt(-np.degrees(cm_alpha) * q * S * L / Iyy)          # Cm_alpha per radian
    theta = np.degrees(np.arcsin(2 * (y[:, 0, 6] * y[:, 0, 8] - y[:, 0, 9] * y[:, 0, 7])))
    assert w * 3.0 > 2 * np.pi                                     # more than one period
    # RK4 at the 10 ms free-flight step: phase error about n (w h)^5 / 120 = 4e-6 of the amplitude
    # after 300 steps; a 0.1 % error in w would already be 0.1 % * w t = 2e-2 of it
    np.testing.assert_allclose(theta, 2.0 * np.cos(w * t), atol=2e-5)


def test_interaction_increment_follows_its_table_and_vanishes_where_it_says():
    inter = {"relative_to": "a", "axes": {"dx": [0.0, 1.0, 2.0]}, "coefficients": {"CN": [0.3, 0.1, 0.0]}}
    doc = one_body(free={"axes": {"mach": [2.0]}, "coefficients": {"CN": [0.05]}}, interaction=inter,
                   velocity=(600.0, 0.0, 0.0), second=True)
    model, params, y = model_state(doc)
    qS = 0.5 * 0.05 * 600.0**2 * 1.5
    for dx, cn in ((0.0, 0.35), (0.5, 0.25), (1.0, 0.15), (2.0, 0.05), (3.5, 0.05)):
        moved = y.copy()
        moved[:, 1, 0] += dx
        F, _ = aero.body_loads(kinematics(moved), model.aero, params)
        assert F[0, 1, 2] == pytest.approx(-qS * cn, rel=1e-12), dx
        assert np.all(F[0, 0] == 0.0)                               # the carrier has no tables
    overrides = {"bodies.b.aero.interaction.scale": np.array([0.0, 2.0]), "bodies.b.aero.free.CN.scale": np.array([1.0, 0.0])}
    model, params = compile_scenario(validate(doc), overrides, 2)
    y2 = np.repeat(y, 2, axis=0)
    F, _ = aero.body_loads(kinematics(y2), model.aero, params)
    np.testing.assert_allclose(F[:, 1, 2], [-qS * 0.05, -qS * 0.6], rtol=1e-12)


def test_no_atmosphere_means_no_aero_loads():
    doc = one_body(free={"axes": {"mach": [2.0]}, "coefficients": {"CN": [1.0]}}, velocity=(600.0, 0.0, 0.0),
                   atmosphere={"model": "none"})
    model, _, _ = model_state(doc)
    assert model.aero is None


@pytest.mark.parametrize("table, path, text", [
    ({"axes": {"mach": [1.0, 0.5]}, "coefficients": {"CN": [0, 0]}}, "bodies[0].aero.free.axes.mach", "strictly increasing"),
    ({"axes": {"mach": [0.5, 1.0]}, "coefficients": {"CN": [0, 0, 0]}}, "bodies[0].aero.free.coefficients.CN", "shape"),
    ({"axes": {"height": [0.5, 1.0]}, "coefficients": {"CN": [0, 0]}}, "bodies[0].aero.free.axes.height", "unknown axis"),
    ({"axes": {"mach": [0.5, 1.0]}, "coefficients": {"CZ": [0, 0]}}, "bodies[0].aero.free.coefficients.CZ", "unknown"),
    ({"file": "free.csv"}, "bodies[0].aero.free.file", "inline"),
])
def test_bad_tables_name_their_field(table, path, text):
    with pytest.raises(ScenarioError) as err:
        validate(one_body(free=table))
    assert any(p.path == path and text in p.message for p in err.value.problems), err.value.problems


# pymsis's own test of NRLMSISE-00 (SWxTREC/pymsis tests/test_msis.py, ``expected_output00``):
# 2010-01-01T12:00 UTC, 0 N 0 E, 200 km, F10.7 = F10.7a = 150, Ap = 3 gives a mass density of
# 2.790941e-10 kg/m^3 and a temperature of 983.8066 K (float32 digits, hence rel 1e-5)
MSIS00 = {"model": "nrlmsise00", "f107": 150.0, "f107a": 150.0, "ap": 3.0, "date": "2010-01-01T12:00:00"}
MSIS00_RHO, MSIS00_T = 2.790941e-10, 983.8066


def msis_table(**atm):
    from scenario.compile_aero import nrlmsise00
    from scenario.schema import AtmosphereNRLMSISE00
    return nrlmsise00(AtmosphereNRLMSISE00(**{**MSIS00, **atm}))


def test_nrlmsise00_gives_pymsis_published_values_at_its_nodes():
    from core.atmosphere import GAMMA, R_AIR, tabulated
    rho, a = tabulated(np.array([200e3]), msis_table())
    assert rho[0] == pytest.approx(MSIS00_RHO, rel=1e-5)
    assert a[0] == pytest.approx(np.sqrt(GAMMA * R_AIR * MSIS00_T), rel=1e-5)
    same, _ = tabulated(np.array([200e3]), msis_table(date="2010-01-01T13:00:00+01:00"))   # the same instant
    assert same[0] == rho[0]


def test_nrlmsise00_between_its_nodes_follows_the_model_and_clamps_outside():
    """Log-linear density and linear sound speed on the 250 m grid, against pymsis itself at
    altitudes off the grid: within 1e-4 up to 150 km (the error goes as the step squared over the
    curvature of log-density, largest at the tropopause's kink: 1.1e-3 on a 1 km grid)."""
    import pymsis

    from core.atmosphere import GAMMA, R_AIR, tabulated
    z = np.arange(617.0, 150e3, 7919.0)
    out = np.asarray(pymsis.calculate(np.datetime64("2010-01-01T12:00"), 0.0, 0.0, z / 1e3, f107s=150.0, f107as=150.0,
                                      aps=[[3.0] * 7], version=0)).reshape(len(z), -1)
    rho, a = tabulated(z, msis_table())
    np.testing.assert_allclose(rho, out[:, pymsis.Variable.MASS_DENSITY], rtol=1e-4)
    np.testing.assert_allclose(a, np.sqrt(GAMMA * R_AIR * out[:, pymsis.Variable.TEMPERATURE]), rtol=1e-4)
    low, _ = tabulated(np.array([-500.0, 0.0, 2e6, 1e6]), msis_table())
    assert low[0] == low[1] and low[2] == low[3]


def test_flight_state_in_nrlmsise00():
    from core.atmosphere import GAMMA, R_AIR
    doc = one_body(free={"axes": {"mach": [0.0, 30.0]}, "coefficients": {"CA": [0.0, 0.0]}},
                   velocity=(7000.0, 0.0, 0.0), atmosphere=MSIS00)
    doc["environment"]["origin_altitude"] = 200e3 + 1.2 * 0.0       # the CG's altitude: z of the CG is 0.05 m up
    model, params, y = model_state(doc)
    fs = aero.flight_state(kinematics(y), model.aero, params)
    z = 200e3 + float(np.einsum("i,i", kinematics(y).r_W[0, 0], params["aero_up"][0]))
    assert abs(z - 200e3) < 1.0
    assert fs["q"][0, 0] == pytest.approx(0.5 * MSIS00_RHO * 7000.0**2, rel=1e-4)
    assert fs["mach"][0, 0] == pytest.approx(7000.0 / np.sqrt(GAMMA * R_AIR * MSIS00_T), rel=1e-4)


def test_both_engines_fly_the_same_in_nrlmsise00():
    """lea_hypersonic in NRLMSISE-00: the kernel reads the same table the numpy path does."""
    from core.simulate import simulate
    from jettison import examples
    from scenario.validation import load_document
    doc = load_document(examples.path("lea_hypersonic.yaml"))
    doc["environment"]["atmosphere"] = MSIS00
    model, params = compile_scenario(validate(doc), None, 3)
    ref, fast = simulate(model, params, engine="numpy"), simulate(model, params, engine="numba")
    np.testing.assert_allclose(fast.y_end, ref.y_end, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.separation_velocity_end, ref.separation_velocity_end, rtol=1e-9)
    doc["environment"]["atmosphere"] = {"model": "us1976"}
    model, params = compile_scenario(validate(doc), None, 3)
    other = simulate(model, params, engine="numba")           # a different atmosphere flies differently
    assert np.abs(other.separation_velocity_end - fast.separation_velocity_end).max() > 1e-3


@pytest.mark.parametrize("atm, field, text", [
    ({**MSIS00, "date": "yesterday"}, "environment.atmosphere.date", "ISO 8601"),
    ({**MSIS00, "f107": -1.0}, "environment.atmosphere.f107", "greater than or equal"),
    ({**MSIS00, "latitude": 91.0}, "environment.atmosphere.latitude", "less than or equal"),
    ({k: v for k, v in MSIS00.items() if k != "ap"}, "environment.atmosphere.ap", "required"),
])
def test_bad_nrlmsise00_inputs_name_their_field(atm, field, text):
    doc = one_body(free={"axes": {"mach": [0.0, 5.0]}, "coefficients": {"CA": [0.0, 0.0]}}, atmosphere=atm)
    with pytest.raises(ScenarioError) as info:
        validate(doc)
    assert any(p.path == field and text in p.message for p in info.value.problems), info.value.problems


def test_nrlmsise00_inputs_cannot_be_dispersed_and_yaml_timestamps_are_dates(tmp_path):
    from scenario.validation import load
    doc = one_body(free={"axes": {"mach": [0.0, 5.0]}, "coefficients": {"CA": [0.0, 0.0]}}, atmosphere=MSIS00)
    doc["dispersions"] = [{"target": "environment.atmosphere.f107", "distribution": "normal", "sigma": 10.0}]
    with pytest.raises(ScenarioError, match="NRLMSISE-00 is tabulated once"):
        validate(doc)
    import yaml
    del doc["dispersions"]
    text = yaml.safe_dump(doc).replace("'2010-01-01T12:00:00'", "2010-01-01T12:00:00")
    assert "date: 2010-01-01T12:00:00\n" in text
    (tmp_path / "s.yaml").write_text(text)
    assert load(tmp_path / "s.yaml").environment.atmosphere.date == "2010-01-01T12:00:00"
