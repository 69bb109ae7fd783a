"""Each force element, both engines, term by term (as MJX's passive_test compares qfrc_passive).

For every element of ``core.dynamics.ELEMENTS`` the numpy ``loads`` and the kernel's
``fused_loads`` run on the same random states and modes; the body forces, torques, the power and
every aux field the element declares are compared by name, to 1e-12 of the field's scale (both
evaluate the same formulas in a different order: a few rounding units). A closed form checks
each element's law on the numpy side, so the pair is tied to physics, not only to each other.
"""

from __future__ import annotations

import numpy as np
import pytest

from core import bushings, gravity, propellant, pushers, springs, thrusters
from core.bodies import initial_state, kinematics
from core.dynamics import ELEMENTS, Mode
from core.fused import header, layout
from core.fused.kin import N_BODY, W_F, W_T
from core.fused.kin import kinematics as fused_kinematics
from core.fused.power import A_POW
from core.power import QUADRATURES
from scenario.compile import compile_scenario
from scenario.validation import validate
from tests.helpers import mixed

B = 6
RTOL = 1e-12


def model_with_everything():
    """The LEA bodies with a spring, a pusher, a bushing, a thruster, aero and gravity."""
    spring = {"preload": 2.0e3, "stiffness": 3.0e4, "damping": 150.0, "stroke": 0.05,
              "attach": [0.0, 0.3, -0.2], "direction": [1.0, 0.05, -0.02]}
    doc = mixed(spring, "extension", True, "at", True, True, 5e-4, 1, 0.02)
    burner = next(b for b in doc["bodies"] if b["name"] == "interstage")     # the thruster's body
    burner["propellant"] = {"mass": 0.2 * burner["mass"], "cg": [burner["cg"][0] - 0.4, 0.1, -0.05],
                            "inertia": [3.0, 5.0, 6.0, 0.2, 0.0, 0.1]}
    doc["forces"][-1]["isp"] = 0.5      # s: a flow large enough to move the cg within the random times
    return compile_scenario(validate(doc), None, B)


def random_states(model, params, rng):
    """States ``(B, N, 13)`` near the stack's, in the engines' frame (``core.bodies.inertial``): the
    bodies moved by centimetres and turned by a few degrees, random rates; random modes (the
    thrusters started at random past times)."""
    zero = np.zeros((B, 3))
    y = initial_state(params["body_cg"], zero, zero, params["stack_quaternion"], params["stack_rate"])
    N = y.shape[1]
    y[:, :, 0:3] += rng.normal(0.0, 0.02, (B, N, 3))
    y[:, :, 3:6] += rng.normal(0.0, 2.0, (B, N, 3))
    q = y[:, :, 6:10] + rng.normal(0.0, 0.03, (B, N, 4))
    y[:, :, 6:10] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    y[:, :, 10:13] = rng.normal(0.0, 0.5, (B, N, 3))
    L, S, P = model.n_joint, len(model.spring_names), len(model.pusher_names)
    U, T = len(model.bushing_names), len(model.thruster_names)
    mode = Mode(joint_engaged=rng.random((B, L)) < 0.5, spring_contact=rng.random((B, S)) < 0.7,
                pusher_contact=rng.random((B, P)) < 0.7, bushing_engaged=rng.random((B, U)) < 0.7,
                thruster_start=rng.uniform(0.0, 0.05, (B, T)), thruster_on=rng.random((B, T)) < 0.7,
                frame=params["stack_position"] + rng.normal(0.0, 1.0, (B, 3)),
                propellant_out=rng.random((B, N)) < 0.3)
    return y, mode


def kernel_loads(element, model, params, y, t, mode):
    """The kernel's loads of one element, sample by sample: forces and torques ``(B, N, 3)``,
    power ``(B, 2)`` and the declared aux blocks by key."""
    p, st = layout.build(model, params)
    w = layout.work(model, st)
    N = st[N_BODY]
    F, T = np.zeros((B, N, 3)), np.zeros((B, N, 3))
    power = np.zeros((B, QUADRATURES))
    aux_slots = [s for s in header.slots("a") if s.owner == element.__name__.split(".")[-1]]
    aux = {s.key: np.zeros((B, s.size(layout.dims(model, params)))) for s in aux_slots}
    for b in range(B):
        m = np.zeros(st[layout.N_M])
        for s in header.slots("m"):
            value = np.asarray(getattr(mode, s.key)[b], float).ravel()
            m[st[s.index]:st[s.index] + len(value)] = value
        a = np.zeros(st[layout.N_A])
        w[st[W_F]:st[W_F] + 3 * N] = 0.0
        w[st[W_T]:st[W_T] + 3 * N] = 0.0
        yb = np.ascontiguousarray(y[b])
        fused_kinematics(yb, st, w)
        propellant.fused_constant(p[b], st, w)
        propellant.fused_mass(t[b], yb, p[b], st, w, m, a)
        a[st[A_POW]:st[A_POW] + QUADRATURES] = 0.0
        element.fused_loads(t[b], yb, p[b], st, w, m, a)
        F[b] = w[st[W_F]:st[W_F] + 3 * N].reshape(N, 3)
        T[b] = w[st[W_T]:st[W_T] + 3 * N].reshape(N, 3)
        power[b] = a[st[A_POW]:st[A_POW] + QUADRATURES]
        for s in aux_slots:
            aux[s.key][b] = a[st[s.index]:st[s.index] + aux[s.key].shape[1]]
    return F, T, power, aux


def numpy_loads(element, model, params, y, t, mode):
    kin = kinematics(y)
    mp = propellant.mass_properties(t, model, params, mode.thruster_start, mode.thruster_on, mode.propellant_out)
    out = element.loads(kin, t, model, propellant.seen_by_elements(params, model, mp, kin.R_WB)[0], mode)
    N = y.shape[1]
    zero = np.zeros((B, N, 3))
    power = np.zeros((B, QUADRATURES))
    if out.power is not None:
        pw = out.power.reshape(B, -1)
        power = np.stack((pw.sum(-1), np.abs(pw).sum(-1)), axis=-1)
    return (zero if out.force is None else out.force, zero if out.torque is None else out.torque, power, out.aux)


def agree(name: str, kernel: np.ndarray, reference: np.ndarray) -> None:
    scale = max(float(np.max(np.abs(reference), initial=0.0)), 1e-300)
    err = float(np.max(np.abs(kernel - reference), initial=0.0))
    assert err <= RTOL * scale, f"{name}: kernel and numpy differ by {err:.3e} (scale {scale:.3e})"


@pytest.mark.parametrize("element", ELEMENTS, ids=lambda e: e.__name__.split(".")[-1])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_loads_are_the_numpy_loads_field_by_field(element, seed):
    model, params = model_with_everything()
    rng = np.random.default_rng(seed)
    y, mode = random_states(model, params, rng)
    t = rng.uniform(0.0, 0.08, B)
    ref = numpy_loads(element, model, params, y, t, mode)
    got = kernel_loads(element, model, params, y, t, mode)
    label = element.__name__.split(".")[-1]
    for field, k, r in zip(("force", "torque", "power"), got[:3], ref[:3], strict=True):
        agree(f"{label}.{field}", k, r)
    assert set(got[3]) == set(ref[3]), f"{label}: declared aux {sorted(got[3])} vs numpy aux {sorted(ref[3])}"
    for key in ref[3]:
        agree(f"{label}.aux.{key}", got[3][key], ref[3][key].reshape(got[3][key].shape))
    assert np.abs(ref[0]).max() > 0.0 or element is thrusters   # the states exercise the element


# closed forms, numpy side (the test above ties the kernel to it)

def rest(model, params):
    """The stack at rest in the engines' frame, its axes along the inertial ones (so stack-axis
    directions are inertial directions in the closed forms)."""
    level = np.tile([1.0, 0.0, 0.0, 0.0], (B, 1))
    return initial_state(params["body_cg"], np.zeros((B, 3)), np.zeros((B, 3)), level, np.zeros((B, 3)))


def all_on(model, params):
    L, S, P = model.n_joint, len(model.spring_names), len(model.pusher_names)
    U, T = len(model.bushing_names), len(model.thruster_names)
    return Mode(np.ones((B, L), bool), np.ones((B, S), bool), np.ones((B, P), bool), np.ones((B, U), bool),
                np.zeros((B, T)), np.ones((B, T), bool), params["stack_position"].copy(),
                np.zeros((B, model.n_body), bool))


def test_gravity_closed_forms():
    """Uniform: m g. J2 at the equator: mu/r^2 (1 + 3/2 J2 (Re/r)^2) inward; at the pole
    mu/r^2 (1 - 3 J2 (Re/r)^2) (Vallado, eq. 8-20 at z = 0 and z = r)."""
    mu, j2, re, r = 3.986004418e14, 1.08262668e-3, 6.378137e6, 6.9e6
    params = {"gravity_mu": np.full(2, mu), "gravity_j2": np.full(2, j2), "gravity_radius": np.full(2, re),
              "gravity_vector": np.tile([0.0, 0.0, -9.81], (2, 1))}
    pos = np.array([[[r, 0.0, 0.0]], [[0.0, 0.0, r]]])
    a = gravity.acceleration("j2", pos, params)
    k = (re / r) ** 2
    assert a[0, 0, 0] == pytest.approx(-mu / r ** 2 * (1 + 1.5 * j2 * k), rel=1e-14)
    assert a[1, 0, 2] == pytest.approx(-mu / r ** 2 * (1 - 3.0 * j2 * k), rel=1e-14)
    assert abs(a[0, 0, 1]) + abs(a[0, 0, 2]) + abs(a[1, 0, 0]) + abs(a[1, 0, 1]) == 0.0
    np.testing.assert_array_equal(gravity.acceleration("uniform", pos, params), [[[0, 0, -9.81]]] * 2)


def test_spring_at_rest_pushes_its_preload_at_its_point():
    """At t = 0, s = 0 and ds/dt = 0: B gets the preload along d at the attach point, A the opposite,
    and the torque on B about its CG is (attach - cg_B) x f."""
    model, params = model_with_everything()
    y = rest(model, params)
    out = springs.loads(kinematics(y), np.zeros(B), model, params, all_on(model, params))
    a, b = model.spring_body_a[0], model.spring_body_b[0]
    d = params["spring_direction"][:, 0] / np.linalg.norm(params["spring_direction"][:, 0], axis=-1, keepdims=True)
    f = params["spring_preload"][:, 0, None] * d
    np.testing.assert_allclose(out.aux["spring_s"], 0.0, atol=1e-12)
    np.testing.assert_allclose(out.force[:, b], f, rtol=1e-12)
    np.testing.assert_allclose(out.force[:, a], -f, rtol=1e-12)
    arm = params["spring_attach"][:, 0] - params["body_cg"][:, b]
    np.testing.assert_allclose(out.torque[:, b], np.cross(arm, f), rtol=1e-10, atol=1e-9)


def test_pusher_force_is_its_table_at_the_extension():
    """B moved by x along the pusher's line: the force is the table interpolated at x."""
    model, params = model_with_everything()
    y = rest(model, params)
    d = params["pusher_direction"][:, 0] / np.linalg.norm(params["pusher_direction"][:, 0], axis=-1, keepdims=True)
    x = np.linspace(0.001, 0.9 * params["pusher_stroke"][0, 0], B)
    b = model.pusher_body_b[0]
    y[:, b, 0:3] += x[:, None] * d
    out = pushers.loads(kinematics(y), np.zeros(B), model, params, all_on(model, params))
    np.testing.assert_allclose(out.aux["pusher_s"][:, 0], x, rtol=1e-9)
    want = np.interp(x, params["pusher_x"][0, 0], params["pusher_force"][0, 0])
    np.testing.assert_allclose(np.linalg.norm(out.force[:, b], axis=-1), want, rtol=1e-9)


def test_bushing_law_is_minus_stiffness_times_deflection():
    """B turned by theta about z about the bushing point, which then moves by g along y: on B
    f = -K_y g along y at that point, and the couple -K_rz theta about z (no rates: no damping)."""
    model, params = model_with_everything()
    y = rest(model, params)
    b = model.bushing_body_b[0]
    g, theta = 1e-3, 2e-3
    c, s_ = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
    loc, cg = params["bushing_location"][:, 0], params["body_cg"][:, b]
    y[:, b, 0:3] = loc + [0.0, g, 0.0] - (loc - cg) @ R.T
    y[:, b, 6:10] = [np.cos(theta / 2), 0.0, 0.0, np.sin(theta / 2)]
    out = bushings.loads(kinematics(y), np.zeros(B), model, params, all_on(model, params))
    K = params["bushing_stiffness"][:, 0]
    np.testing.assert_allclose(out.aux["bushing_gap"][:, 0], g, rtol=1e-9)
    np.testing.assert_allclose(out.aux["bushing_turn"][:, 0], theta, rtol=1e-9)
    np.testing.assert_allclose(out.aux["bushing_force"][:, 0], K[:, 1] * g, rtol=1e-9)
    np.testing.assert_allclose(out.aux["bushing_moment"][:, 0], K[:, 5] * theta, rtol=1e-9)
    np.testing.assert_allclose(out.force[:, b], np.stack((0 * g * K[:, 1], -K[:, 1] * g, 0 * K[:, 1]), -1),
                               atol=1e-9 * K[:, 1].max() * g)
    arm = loc + [0.0, g, 0.0] - y[:, b, 0:3]
    torque = np.cross(arm, out.force[:, b]) + np.stack((0 * K[:, 5], 0 * K[:, 5], -K[:, 5] * theta), -1)
    np.testing.assert_allclose(out.torque[:, b], torque, rtol=1e-9, atol=1e-9 * K[:, 5].max() * theta)


def test_thruster_pushes_its_table_along_its_direction():
    """Started at 0.02 s: at t the force is F(t - 0.02) along the direction, on its body only."""
    model, params = model_with_everything()
    y = rest(model, params)
    mode = all_on(model, params)._replace(thruster_start=np.full((B, 1), 0.02))
    t = np.linspace(0.021, 0.07, B)
    out = thrusters.loads(kinematics(y), t, model, params, mode)
    want = np.interp(t - 0.02, params["thruster_time"][0, 0], params["thruster_force"][0, 0])
    n = model.thruster_body[0]
    d = params["thruster_direction"][:, 0] / np.linalg.norm(params["thruster_direction"][:, 0], axis=-1, keepdims=True)
    np.testing.assert_allclose(out.force[:, n], want[:, None] * d, rtol=1e-12, atol=1e-9)
    assert np.abs(np.delete(out.force, n, axis=1)).max() == 0.0


def test_params_are_checked_against_the_declarations():
    """The engine entry names a field whose shape is not the declared one."""
    model, params = model_with_everything()
    bad = type(params)(params)
    bad["spring_stiffness"] = params["spring_stiffness"][:, :0]
    with pytest.raises(ValueError, match=r"params\['spring_stiffness'\] has shape \(6, 0\).*\(6, 1\)"):
        layout.build(model, bad)
    del bad["spring_stiffness"]
    with pytest.raises(ValueError, match=r"params\['spring_stiffness'\] is missing"):
        layout.build(model, bad)
