"""Joint misalignment at t = 0 (core.misalignment): B's copy of a joint displaced from
A's by an offset and a rotation in the joint frame, on both engines.

References: scipy's ``Rotation.from_rotvec`` for the maps (an implementation independent of
core.quaternion); Newton-Euler of a body on a rail fixed to the ground, whose accelerations are
constant, so RK4 integrates them exactly and the tolerances are rounding's (1e-9 relative on
loads that come out of one constraint solve, 1e-12 on poses).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core import misalignment
from scenario.compile import compile_scenario, joint_frame
from scenario.problems import ScenarioError
from scenario.validation import validate
from tests.helpers import body, run, two_bodies

ENGINES = ("numpy", "numba")
AXIS = np.array([1.0, 0.2, 0.1])
P = np.array([0.2, 0.05, -0.1])
OFFSET = np.array([0.003, 0.01, -0.02])          # m, joint frame
ROTATION_DEG = np.array([1.0, 2.0, -3.0])        # deg, joint frame
STILL = {"position": [0.0, 0.0, 0.0], "velocity": [0.0, 0.0, 0.0],
         "attitude": {"quaternion": [1.0, 0.0, 0.0, 0.0]}, "angular_velocity": [0.0, 0.0, 0.0]}
NOTHING = {"gravity": {"model": "none"}, "atmosphere": {"model": "none"}}


def frame() -> np.ndarray:
    """The joint frame of ``AXIS`` (columns x, y, z in stack axes), as SPEC 3 builds it."""
    return joint_frame(AXIS[None], None, 1)[0]


def the_map(offset=OFFSET, rotation_deg=ROTATION_DEG, point=P):
    """``x -> P + F delta + R_M (x - P)`` with ``R_M = F Rot(theta) F^T``, by scipy."""
    F = frame()
    R = Rotation.from_rotvec(F @ np.radians(rotation_deg))
    return (lambda x: point + F @ offset + R.apply(np.asarray(x, float) - point)), R


def misaligned(joint: dict, offset=OFFSET, rotation_deg=ROTATION_DEG) -> dict:
    return dict(joint, misalignment={"offset": list(offset), "rotation_deg": list(rotation_deg)})


def sled(thrust=800.0, direction=(1.0, -0.3, 0.4), t_end=0.3):
    """Body b on a rail (a slider along ``AXIS`` at ``P``) fixed to the ground, misaligned; a
    thruster through b's cg along a direction fixed in b; no gravity."""
    doc = two_bodies([misaligned({"name": "rail", "bodies": ["a", "b"], "location": P.tolist(), "type": "slider",
                                  "axis": AXIS.tolist()})],
                     [{"name": "motor", "type": "thruster", "body": "b", "point": [1.2, 0.1, -0.05],
                       "direction": list(direction), "thrust": {"time": [0.0, 10.0], "force": [thrust, thrust]}}],
                     t_end=t_end, dt=1e-3, history_every=10)
    doc["bodies"][0] = {"name": "a", "fixed": True}
    doc["stack"], doc["environment"] = STILL, NOTHING
    return doc


@pytest.mark.parametrize("engine", ENGINES)
def test_a_misaligned_sled_on_a_rail_by_newton_euler(engine):
    """b starts at M(c) with attitude R_M; it translates along the rail at (T d_W . x) / m with
    d_W = R_M d, the rail takes the thrust's lateral part, f = -(T d_W - (T d_W . x) x), and its
    couple balances f's moment about b's cg, t = (c_B - P) x f (b's copy of the joint point is
    A's, P, at t = 0 and slides along x); the joint copies coincide at t = 0, so the drift and the
    relative angle stay at rounding."""
    T, d, t_end, m = 800.0, np.array([1.0, -0.3, 0.4]), 0.3, 400.0
    res, model, params = run(sled(T, tuple(d), t_end), engine=engine, history=(0,) if engine == "numpy" else ())
    M, R = the_map()
    F = frame()
    x = F[:, 0]
    c0 = M([1.2, 0.1, -0.05])
    force = T * R.apply(d / np.linalg.norm(d))
    a = force @ x / m
    f = -(force - (force @ x) * x)
    t = np.cross(c0 - P, f)
    want = np.concatenate((F.T @ f, F.T @ t))
    assert res.status[0] == 0, res.error[0]
    np.testing.assert_allclose(res.joint_load_max[0, 0], want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    np.testing.assert_allclose(res.joint_load_min[0, 0], want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    end = res.y_end[0, 1]
    np.testing.assert_allclose(end[0:3], c0 + 0.5 * a * t_end ** 2 * x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(end[3:6], a * t_end * x, rtol=0, atol=1e-12)
    q = R.as_quat()                                   # scipy: x, y, z, w
    np.testing.assert_allclose(end[6:10] * np.sign(end[6]), np.r_[q[3], q[:3]] * np.sign(q[3]), atol=1e-12)
    assert res.separation_distance_end[0, 0] == pytest.approx(0.5 * a * t_end ** 2, rel=1e-12)
    assert res.separation_velocity_end[0, 0] == pytest.approx(a * t_end, rel=1e-12)
    assert res.relative_angle_end[0, 0] < 1e-12 and res.joint_drift_max[0, 0] < 1e-12
    assert res.joint_rotation_drift_max[0, 0] < 1e-12
    assert np.all(np.abs(want[1:]) > 1.0)             # every blocked component is exercised
    if engine == "numpy":
        y0 = res.history.y[0][0]                      # the first history point is t = 0
        assert res.history.t[0][0] == 0.0
        np.testing.assert_allclose(y0[1, 0:3], c0, atol=1e-15)


def test_without_misalignment_the_sled_is_the_nominal():
    """A zero misalignment is the nominal scenario, bit for bit."""
    doc = sled()
    nominal = sled()
    del nominal["joints"][0]["misalignment"]
    doc["joints"][0]["misalignment"] = {"offset": [0.0] * 3, "rotation_deg": [0.0] * 3}
    a, b = run(doc, engine="numpy")[0], run(nominal, engine="numpy")[0]
    np.testing.assert_array_equal(a.y_end, b.y_end)
    np.testing.assert_array_equal(a.joint_load_max, b.joint_load_max)


def chain(*, loop: bool = False, second: bool = False) -> dict:
    """a -j1- b -j2- c welded, j1 misaligned (and j2 when ``second``); with ``loop`` a third weld
    a -j3- c closes the chain. A thruster on c off the stack's cg spins the stack up."""
    joints = [misaligned({"name": "j1", "bodies": ["a", "b"], "location": P.tolist(), "type": "weld",
                          "axis": AXIS.tolist()}),
              {"name": "j2", "bodies": ["b", "c"], "location": [2.0, 0.0, 0.1], "type": "weld"}]
    if second:
        joints[1] = misaligned(joints[1], [0.0, -0.004, 0.002], [0.5, 0.0, 1.5])
    if loop:
        joints.append({"name": "j3", "bodies": ["a", "c"], "location": [1.0, 0.5, 0.0], "type": "weld"})
    doc = two_bodies(joints, [{"name": "motor", "type": "thruster", "body": "c", "point": [2.5, 0.3, 0.2],
                               "direction": [1.0, 0.1, 0.0], "thrust": {"time": [0.0, 10.0], "force": [500.0, 500.0]}}],
                     t_end=0.2, dt=1e-3, history_every=10)
    doc["bodies"].append(body("c", 150.0, [2.4, 0.0, 0.1], [40.0, 60.0, 70.0, 0, 0, 0]))
    doc["stack"], doc["environment"] = STILL, NOTHING
    return doc


def poses_of(doc: dict):
    model, params = compile_scenario(validate(doc), None, 1)
    return model, params, misalignment.poses(model, params)


def test_a_misalignment_moves_what_is_mounted_beyond_it():
    """j1 moves b and c (c rides on b); j2's copies stay the nominal, as its two bodies move
    together, while j1's copy in b is M^-1 of A's."""
    model, params, (q, t) = poses_of(chain())
    np.testing.assert_array_equal(model.joint_moves, [[False, True, True], [False, False, False]])
    M, R = the_map()
    for n, cg in ((1, [1.2, 0.1, -0.05]), (2, [2.4, 0.0, 0.1])):
        np.testing.assert_allclose(Rotation.from_quat(np.r_[q[0, n, 1:], q[0, n, 0]]).apply(cg) + t[0, n], M(cg),
                                   atol=1e-15)
    np.testing.assert_allclose(params["joint_location_b"][0, 1], [2.0, 0.0, 0.1], atol=1e-15)
    np.testing.assert_allclose(params["joint_frame_b"][0, 1], np.eye(3), atol=1e-15)
    # b's copy of j1, carried by b's map, lands on A's: M(P_B) = P, R_M F_B = F
    np.testing.assert_allclose(M(params["joint_location_b"][0, 0]), P, atol=1e-15)
    np.testing.assert_allclose(R.as_matrix() @ params["joint_frame_b"][0, 0], frame(), atol=1e-15)


def test_nested_misalignments_compose_from_the_outermost():
    """j1 and j2 both misaligned: c's pose relative to b's is j2's map, b's relative to a's j1's."""
    _, _, (q, t) = poses_of(chain(second=True))
    M1, _ = the_map()
    # j2's joint frame is the stack axes (the_map's is AXIS's)
    R2 = Rotation.from_rotvec(np.radians([0.5, 0.0, 1.5]))
    M2 = lambda x: np.array([2.0, 0.0, 0.1]) + np.array([0.0, -0.004, 0.002]) + R2.apply(np.asarray(x) - [2.0, 0.0, 0.1])  # noqa: E731
    x = np.array([2.4, 0.0, 0.1])
    np.testing.assert_allclose(Rotation.from_quat(np.r_[q[0, 2, 1:], q[0, 2, 0]]).apply(x) + t[0, 2], M1(M2(x)),
                               atol=1e-15)


def test_in_a_closed_loop_the_misalignment_moves_b_alone():
    """a-b-c-a: the rest of the stack leads back to a, so j1 moves b only, and j2 (b to c) holds
    the relative pose this gives it: its copy in c is M(P_2), where b's copy of it went."""
    model, params, _ = poses_of(chain(loop=True))
    np.testing.assert_array_equal(model.joint_moves[0], [False, True, False])
    M, _ = the_map()
    np.testing.assert_allclose(params["joint_location_b"][0, 1], M([2.0, 0.0, 0.1]), atol=1e-15)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("loop", [False, True])
def test_misaligned_stacks_hold_their_initial_relative_poses(engine, loop):
    """Welded chains spun up by an off-axis thruster: every weld keeps the relative pose of t = 0
    (drifts at rounding, relative angles zero), and the work balance holds: the constraint loads,
    acting on copies that coincide, do no work."""
    res = run(chain(loop=loop), engine=engine, history=())[0]
    assert res.status[0] == 0, res.error[0]
    assert np.all(res.joint_drift_max[0] < 1e-9) and np.all(res.joint_rotation_drift_max[0] < 1e-9)
    assert np.all(res.relative_angle_end[0] < 1e-9)
    assert abs(res.energy_error_rel[0]) < 1e-9
    assert res.warnings[0] == (["redundant constraints: joint loads are the minimum-norm split"] if loop else [])


def test_a_dispersed_misalignment_moves_each_sample_its_own_way():
    """``joints.rail.misalignment.offset[1]`` is a dispersable scalar: sample 0 at 0 is the
    nominal pose, sample 1 at 1 cm is offset along the joint's y axis."""
    doc = sled()
    doc["joints"][0]["misalignment"] = {"offset": [0.0, 0.0, 0.0]}
    doc["dispersions"] = [{"target": "joints.rail.misalignment.offset[1]", "distribution": "normal", "sigma": 0.01}]
    sc = validate(doc)
    model, params = compile_scenario(sc, {"joints.rail.misalignment.offset[1]": np.array([0.0, 0.01])}, 2)
    q, t = misalignment.poses(model, params)
    np.testing.assert_allclose(t[0, 1], 0.0, atol=1e-15)
    np.testing.assert_allclose(t[1, 1], 0.01 * frame()[:, 1], atol=1e-15)


def test_misalignments_that_cannot_hold_are_refused_by_field():
    """Moving the ground, and two misalignments oriented against each other (no order composes
    them into the poses they ask for)."""
    doc = sled()
    doc["joints"][0]["bodies"] = ["b", "a"]
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    assert any(p.path == "joints[0].misalignment" and "fixed" in p.message for p in err.value.problems)
    doc = chain(second=True)
    doc["joints"][1]["bodies"] = ["c", "b"]
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    assert [p.path for p in err.value.problems] == ["joints[1].misalignment"]
