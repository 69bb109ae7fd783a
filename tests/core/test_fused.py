"""The compiled kernel (``core.fused``) against the numpy reference path, case by case.

Both paths evaluate the same formulas, the kernel in another order (torque terms in body axes,
the Schur system by Cholesky instead of LU), so they differ by rounding only: states and metrics
agree to 1e-9 relative (with 1e-9 absolute for quantities that are zero), events are located to
the same 1e-12 s bracket, so release times and step counts agree exactly or to 1e-10 s. A
physics error in either path (a wrong arm, a missed event, a mode switched one step late) moves
these by orders of magnitude more. The physics itself is checked on the numpy path
(``test_physics``, ``test_drift``): agreement here carries it over to the kernel.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from campaign.sampling import Design
from core.bodies import inertial
from core.simulate import simulate
from jettison import examples
from scenario.compile import compile_scenario
from scenario.validation import load, validate
from tests.helpers import FREEDOM_CASES, WELD, bushing, thruster, two_bodies

FIELDS = ("y_end", "t_end", "clearance_min", "clearance_min_time", "joint_force_max", "joint_moment_max",
          "joint_release_time", "joint_drift_max", "separation_distance_end", "separation_velocity_end",
          "relative_angle_end", "joint_rotation_drift_max", "energy_error_rel", "joint_load_max", "joint_load_min",
          "mass_end", "propellant_end")


def both(model, params, history=(), handed_back=()):
    """Both engines' results; the kernel must hand back exactly the samples ``handed_back`` (a
    kernel error that turns a sample non-finite would otherwise pass, rerun by the reference)."""
    import core.fused
    real, seen = core.fused.integrate, []

    def spy(model, params, idx, out, check=None, history=None):
        deferred, points = real(model, params, idx, out, check, history)
        seen.extend(idx[deferred].tolist())
        return deferred, points

    core.fused.integrate = spy
    try:
        fast = simulate(model, params, history, engine="numba")
    finally:
        core.fused.integrate = real
    assert sorted(seen) == sorted(handed_back)
    return fast, simulate(model, params, history, engine="numpy")


def assert_same(fast, ref):
    """Same statuses, messages and step counts, and every field to 1e-9 (the per-axis loads to
    1e-9 of the batch's largest load: an axis loaded only by rounding, zero but for it, carries
    the rounding of the loads it is a difference of, 1.5e-9 N of 2,500 N with fused multiply-adds)."""
    assert fast.status.tolist() == ref.status.tolist()
    assert fast.error == ref.error
    assert fast.warnings == ref.warnings
    np.testing.assert_array_equal(fast.steps, ref.steps)
    loads = np.concatenate([np.abs(getattr(ref, n)).ravel() for n in ("joint_load_max", "joint_load_min")])
    load_scale = max(1.0, float(np.nanmax(loads, initial=0.0)))
    for name in FIELDS:
        a, b = getattr(fast, name), getattr(ref, name)
        atol = 1e-9 * (load_scale if name.startswith("joint_load_") else 1.0)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=atol, equal_nan=True, err_msg=name)


# example: (samples, t_end override, release override). payload_kickoff's weld holds for 10 s of
# 1 ms steps, which the numpy path takes a minute over at this batch size, so it is released
# at 0.5 s here; composite_orbit's 2000 s belong to the drift test.
EXAMPLES = {"stage_skirt": (24, None, {}), "lea_pusher": (24, None, {}), "lea_hypersonic": (24, None, {}),
            "payload_kickoff": (8, 1.5, {"joints.interface_ring.release.at": 0.5}), "composite_orbit": (10, 200.0, {}),
            "launcher_separation": (4, 1.2, {})}


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_examples_with_their_dispersions(name):
    """Dispersed samples of every bundled example."""
    sc = load(examples.path(f"{name}.yaml"))
    n, t_end, release = EXAMPLES[name]
    if t_end is not None:
        sc = validate({**sc.model_dump(mode="json", exclude_none=True),
                       "simulation": {**sc.simulation.model_dump(mode="json", exclude_none=True), "t_end": t_end}})
    drawn = {**Design.of(sc).inputs(np.arange(n)), **{k: np.full(n, v) for k, v in release.items()}}
    model, params = compile_scenario(sc, drawn, n)
    # composite_orbit's positions are kept relative to a reference moving with the stack
    # (core.bodies.inertial): in ECI, one rounding unit at 1.1e7 m was 1.9e-9 m, and the weld's
    # drift was the rounding of the engines' operation orders; now every
    # metric agrees to 1e-9, the drift included
    assert_same(*both(model, params))


def two(joints, forces, **kw):
    sc = validate(two_bodies(joints, forces, **kw))
    return compile_scenario(sc, None, 3)


LOADS = [thruster("tx", [1.2, 0.6, 0.4], [1, 0, 0], 300.0), thruster("ty", [1.5, 0.1, 0.5], [0, 1, 0], 250.0),
         thruster("tz", [1.1, 0.7, -0.05], [0, 0, 1], 200.0)]


@pytest.mark.parametrize("misaligned", [False, True])
@pytest.mark.parametrize("jtype", sorted(FREEDOM_CASES) + ["universal"])
def test_every_joint_type(jtype, misaligned):
    """Every joint type, aligned and with B's copy offset and turned (core.misalignment)."""
    extra = ({"axis": [1, 0, 0], "axis2": [0, 1, 0]} if jtype == "universal" else FREEDOM_CASES[jtype][0])
    joint = {"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": jtype, **extra,
             "release": {"at": 0.07}}
    if misaligned:
        joint["misalignment"] = {"offset": [0.002, -0.01, 0.005], "rotation_deg": [2.0, -1.0, 3.0]}
    assert_same(*both(*two([joint], LOADS, t_end=0.2)))


def test_releases_by_force_and_travel_pushers_and_delayed_thrusters():
    """A weld breaking at its force limit (a located state event) and a slider released at its
    travel limit by a time-table pusher, starting a thruster 10 ms later."""
    ramp = {"name": "t", "type": "thruster", "body": "b", "point": [1.2, 0, 0], "direction": [1, 0, 0],
            "thrust": {"time": [0.0, 1.0], "force": [0.0, 1.0e4]}}
    assert_same(*both(*two([dict(WELD, release={"force_limit": 1000.0})], [ramp], t_end=0.3)))
    slider = {"name": "j", "bodies": ["a", "b"], "location": [0, 0, 0], "type": "slider", "axis": [1, 0, 0],
              "release": {"travel_limit": 0.05}}
    push = {"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0, 0, 0], "direction": [1, 0, 0],
            "force_vs_time": {"time": [0.0, 0.1, 5.0], "force": [400.0, 300.0, 300.0]}, "stroke": 10.0}
    after = {"name": "t", "type": "thruster", "body": "b", "point": [1.2, 0.1, 0], "direction": [1, 0, 0.1],
             "thrust": {"time": [0.0, 0.05, 1.0], "force": [50.0, 80.0, 0.0]},
             "start": {"after_release_of": "j", "delay": 0.01}}
    assert_same(*both(*two([slider], [push, after], t_end=0.6)))


@pytest.mark.parametrize("gravity", [{"model": "uniform", "vector": [0.0, 0.0, -9.81]},
                                     {"model": "j2", "mu": 3.986004418e14, "j2": 1.08263e-3, "radius": 6378137.0}])
def test_gravity_springs_and_every_clearance_kind(gravity):
    """Extension pusher with breakpoints (kink events), a damped spring, and sphere, point (a
    sphere of radius 0), capsule and tube geometry in every pairing the model expands."""
    doc = two_bodies([dict(WELD, release={"at": 0.02})], [
        {"name": "s", "type": "spring", "bodies": ["a", "b"], "attach": [0, 0.5, 0], "direction": [1, 0, 0],
         "preload": 800.0, "stiffness": 4000.0, "damping": 30.0, "stroke": 0.1},
        {"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0, -0.4, 0.1], "direction": [1, 0, 0],
         "force_vs_extension": {"extension": [0.0, 0.02, 0.05], "force": [300.0, 500.0, 100.0]}, "stroke": 0.05}],
        t_end=0.4, environment={"gravity": gravity})
    if gravity["model"] == "j2":
        doc["stack"] = {"position": [6.9e6, 0, 0], "velocity": [0, 7600.0, 0], "attitude": {"quaternion": [1, 0, 0, 0]},
                        "angular_velocity": [0.01, -0.02, 0.005]}
    doc["bodies"][0]["geometry"] = [{"name": "cap", "type": "capsule", "a": [-1, 0, 0], "b": [0, 0, 0], "radius": 0.3},
                                    {"name": "ball", "type": "sphere", "center": [0, 0.8, 0], "radius": 0.1},
                                    {"name": "tube", "type": "tube", "a": [-1, 0, 0], "b": [0, 0, 0], "radius": 0.9}]
    doc["bodies"][1]["geometry"] = [{"name": "nose", "type": "capsule", "a": [0.3, 0, 0], "b": [2, 0, 0], "radius": 0.2},
                                    {"name": "tip", "type": "sphere", "center": [0.2, 0.8, 0], "radius": 0.0},
                                    {"name": "ring", "type": "ring", "center": [0.1, 0, 0], "axis": [1, 0, 0],
                                     "radius": 0.5, "count": 8}]
    doc["clearance"] = [{"name": n, "between": [f"b.{x}", f"a.{y}"]} for n, x, y in
                        (("cc", "nose", "cap"), ("ps", "tip", "ball"), ("pc", "tip", "cap"), ("pt", "ring", "tube"),
                         ("ring_ball", "ring", "ball"))]
    sc = validate(doc)
    drawn = {"bodies.b.mass": np.array([400.0, 380.0, 420.0]), "forces.s.preload": np.array([800.0, 700.0, 900.0])}
    assert_same(*both(*compile_scenario(sc, drawn, 3)))


def test_samples_handed_back_keep_the_reference_semantics():
    """Redundant welds (the pseudo-inverse split and its warning) and a non-finite sample (failed
    with its message) are rerun by the numpy path; their neighbours stay on the kernel."""
    th = [thruster("t", [1.5, 0.3, 0.2], [0.3, 1.0, 0.2], 500.0)]
    fast, ref = both(*two([WELD, dict(WELD, name="j2")], th, t_end=0.1), handed_back=[0, 1, 2])
    assert_same(fast, ref)
    assert all("redundant" in w[0] for w in fast.warnings)
    sc = validate(two_bodies([dict(WELD, release={"at": 0.01})], [], t_end=0.05))
    fast, ref = both(*compile_scenario(sc, {"bodies.b.mass": np.array([400.0, np.nan, 410.0])}, 3), handed_back=[1])
    assert_same(fast, ref)
    assert fast.status.tolist() == [0, 1, 0] and "non-finite" in fast.error[1]


def _points(h):
    """A history's points in (sample, t) order (the engines record them in different orders)."""
    order = np.lexsort((np.concatenate(h.t), np.concatenate(h.sample)))
    return {name: np.concatenate(getattr(h, name))[order]
            for name in ("sample", "t", "y", "joint_force", "joint_moment", "joint_load", "clearance")}


@pytest.mark.parametrize("name", ["stage_skirt.yaml", "lea_pusher.yaml", "lea_hypersonic.yaml"])
def test_the_kernel_records_the_histories_of_the_numpy_path(name):
    """History points recorded by the kernel: the same instants (to 1e-12 s), states, joint loads
    and clearances as the numpy path's to 1e-9, for the samples asked and no other; the samples'
    results are those of a run that records nothing."""
    sc = load(examples.path(name))
    model, params = compile_scenario(sc, Design.of(sc).inputs(np.arange(6)), 6)
    fast, ref = both(model, params, history=[4, 1])
    assert_same(fast, ref)
    assert_same(simulate(model, params, engine="numba"), ref)
    got, want = _points(fast.history), _points(ref.history)
    np.testing.assert_array_equal(got["sample"], want["sample"])
    assert set(got["sample"].tolist()) == {1, 4} and len(got["t"]) > 20
    np.testing.assert_allclose(got["t"], want["t"], rtol=0, atol=1e-12)
    for field in ("y", "joint_force", "joint_moment", "joint_load", "clearance"):
        scale = max(1.0, float(np.abs(want[field]).max(initial=0.0)))
        np.testing.assert_allclose(got[field], want[field], rtol=1e-9, atol=1e-9 * scale, err_msg=field)


@pytest.mark.parametrize("chunk, check", [(2, None), (3, "blocks of one")])
def test_chunks_of_the_parameter_block_map_to_their_samples(monkeypatch, chunk, check):
    """Parameter rows are built chunk by chunk for the samples the kernel runs (here four of
    seven, in chunks of 2 or 3; with a stop check, run in blocks of one sample inside the chunks
    of rows): each sample gets its own row, whatever its chunk, and none is handed back (a wrong
    row is garbage, which the hand-back would otherwise hide)."""
    import core.fused
    from core.simulate import _Run
    sc = load(examples.path("stage_skirt.yaml"))
    model, params = compile_scenario(sc, Design.of(sc).inputs(np.arange(7)), 7)
    ref = simulate(model, params, engine="numpy")
    monkeypatch.setattr(core.fused, "CHUNK", chunk)
    monkeypatch.setattr(core.fused, "STOP_SECONDS", 1e-12)       # every block one sample
    rows = np.array([0, 2, 3, 6])
    run = _Run(model, params, np.zeros(0, int))
    deferred, _ = core.fused.integrate(model, params, rows, {name: getattr(run, name) for name in core.fused.RUNNING},
                                       None if check is None else (lambda: None))
    assert deferred.tolist() == []
    np.testing.assert_array_equal(run.steps[rows], ref.steps[rows])
    y = inertial(run.y[rows], run.t[rows], run.frame[rows], params["stack_velocity"][rows])   # the engines' frame
    np.testing.assert_allclose(y, ref.y_end[rows], rtol=1e-9, atol=1e-9)
    assert (run.steps[[1, 4, 5]] == 0).all()          # samples not asked for are untouched
    assert_same(simulate(model, params, history_samples=[1, 4], engine="numba"), ref)


def test_engine_names_are_checked():
    model, params = two([WELD], [], t_end=0.01)
    with pytest.raises(ValueError, match="engine must be one of"):
        simulate(model, params, engine="fortran")


def grid_table(rng, axes: dict) -> dict:
    """Random coefficients on the grid ``axes`` (every coefficient, so all six are read)."""
    shape = tuple(len(v) for v in axes.values())
    return {"axes": axes, "coefficients": {c: (rng.normal(0, 0.05, shape)).tolist()
                                           for c in ("CA", "CY", "CN", "Cl", "Cm", "Cn")}}


@pytest.mark.parametrize("environment", ["us1976_up", "us1976_radial", "constant"])
def test_aero_tables_in_every_atmosphere(environment):
    """Both bodies with free tables over mach, alpha and a single-point beta axis, b with a 5-axis
    interaction table over pose (translations and two angles) and the other body's sideslip,
    queried outside the grids too (clamped): flying through a 10 deg incidence with rates, under
    a pusher, in the standard atmosphere (altitude along up, or from the geocentric radius with
    point-mass gravity) or a constant one."""
    rng = np.random.default_rng(4)
    free = {"axes": {"mach": [0.5, 1.0, 2.0], "alpha_deg": [-10.0, 0.0, 5.0, 15.0], "beta_deg": [0.0]}}
    inter = {"dx": [0.0, 0.1, 0.3], "dz": [-0.02, 0.0, 0.02], "dphi_deg": [-1.0, 1.0],
             "dpsi_deg": [-0.5, 0.0, 0.5], "beta_deg": [-2.0, 2.0]}
    doc = two_bodies([dict(WELD, release={"at": 0.02})],
                     [{"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0, 0, 0], "direction": [1, 0, 0],
                       "force_vs_extension": {"extension": [0, 0.2], "force": [3e4, 1e4]}, "stroke": 0.2}], t_end=0.15)
    for body, area in zip(doc["bodies"], (2.0, 1.2), strict=True):
        body["aero"] = {"reference": {"area": area, "length": 3.0, "moment_point": [0.3, 0.0, 0.05]},
                        "free": {**free, **grid_table(rng, free["axes"])}}
    doc["bodies"][1]["aero"]["interaction"] = {"relative_to": "a", **grid_table(rng, inter)}
    velocity = [450.0, 12.0, 60.0]
    doc["stack"] = {"position": [0, 0, 0], "velocity": velocity, "attitude": {"roll_deg": 3.0, "pitch_deg": 10.0,
                                                                              "yaw_deg": -2.0},
                    "angular_velocity": [0.1, -0.2, 0.05]}
    doc["environment"] = {"gravity": {"model": "none"}, "atmosphere": {"model": "us1976"}, "origin_altitude": 12000.0}
    if environment == "us1976_radial":
        doc["stack"]["position"] = [6_378_137.0 + 12000.0, 0, 0]
        doc["environment"] = {"gravity": {"model": "point_mass", "mu": 3.986004418e14}, "atmosphere": {"model": "us1976"}}
    elif environment == "constant":
        doc["environment"]["atmosphere"] = {"model": "constant", "density": 0.3, "speed_of_sound": 320.0}
    model, params = compile_scenario(validate(doc), {"bodies.b.aero.interaction.scale": np.array([1.0, 2.0, 0.5])}, 3)
    fast, ref = both(model, params)
    assert_same(fast, ref)
    assert np.ptp(fast.y_end[:, 1, 11]) > 1e-3          # the interaction scale moves the pitch rate


def damped(name, location, release=None):
    return bushing(release, name, location, stiffness=(2e5, 3e5, 2.5e5, 4e5, 3e5, 5e5),
                   damping=(300.0, 200.0, 250.0, 80.0, 60.0, 90.0))


def test_bushings_released_by_time_force_and_moment():
    """Bushings deflected in all six axes by offset thrusters (the rotation-vector path), with
    damping: one released by time, one by its force limit, one by its moment limit, one left
    on; the third sample has the time-released one disabled from the start."""
    loads = [thruster("t1", [1.5, 0.4, 0.3], [1.0, 0.3, -0.2], 900.0), thruster("t2", [0.8, -0.5, 0.6], [0, 0, 1], 400.0)]
    forces = [damped("timed", [0.0, 0.3, 0.0], {"at": 0.04}),
              damped("by_force", [0.0, -0.3, 0.0], {"force_limit": 150.0}),
              damped("by_moment", [0.0, 0.0, 0.3], {"moment_limit": 40.0}),
              damped("held", [0.0, 0.0, -0.3])]
    sc = validate(two_bodies([], forces + loads, t_end=0.12))
    model, params = compile_scenario(sc, {"forces.timed.enabled": np.array([1.0, 1.0, 0.0])}, 3)
    fast, ref = both(model, params)
    assert_same(fast, ref)
    released = fast.joint_release_time
    assert np.isfinite(released[:, 1:3]).all() and np.isnan(released[:, 3]).all()
    np.testing.assert_array_equal(released[:, 0], [0.04, 0.04, np.nan])     # the disabled one never engaged
    assert fast.joint_force_max[2, 0] == 0.0 and fast.joint_drift_max[2, 0] == 0.0
    assert (fast.joint_force_max[:, 1] <= 150.0 * (1 + 1e-9)).all()


def test_cache_folder_changes_when_any_kernel_source_changes(tmp_path):
    """numba checks only a function's own file; the folder's digest covers every source of
    ``core``: the kernel's siblings, and the element modules and constants compiled into it."""
    from core.fused import cache_dir
    (tmp_path / "fused").mkdir()
    (tmp_path / "fused" / "forces.py").write_text("x = 1\n")
    (tmp_path / "springs.py").write_text("y = 2\n")
    first = cache_dir(tmp_path)
    assert cache_dir(tmp_path) == first                     # sources unchanged: the same cache
    (tmp_path / "fused" / "forces.py").write_text("x = 3\n")
    second = cache_dir(tmp_path)
    assert second != first                                  # a kernel module changed: another folder
    (tmp_path / "springs.py").write_text("y = 4\n")
    assert cache_dir(tmp_path) not in (first, second)       # an element module changed
    assert tmp_path not in cache_dir(tmp_path).parents      # never beside the sources


@pytest.mark.parametrize("variable", ["NUMBA_CACHE_DIR", "XDG_CACHE_HOME"])
def test_kernel_caches_where_numba_users_expect(tmp_path, variable):
    """``NUMBA_CACHE_DIR`` when set, else the user's cache folder; numba's own setting is kept
    for other code, and nothing is written into the package."""
    import core.fused
    package = Path(core.fused.__file__).parent
    before = sorted(f for f in package.rglob("*") if f.suffix != ".pyc")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env[variable] = str(tmp_path)
    code = ("import core.fused as f; from numba.core import config; from core.fused import stepper;"
            "print(stepper.run._cache._cache_path); print(repr(config.CACHE_DIR))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    path, setting = out.splitlines()
    expected = core.fused.cache_dir().name.replace("kernel-", "jettison-kernel-" if variable == "NUMBA_CACHE_DIR" else "kernel-")
    assert Path(path).is_relative_to(tmp_path) and expected in Path(path).parts
    assert setting == (repr(str(tmp_path)) if variable == "NUMBA_CACHE_DIR" else "''")
    assert sorted(f for f in package.rglob("*") if f.suffix != ".pyc") == before


def test_plain_indices_hold_only_while_compiling_inside_the_block():
    """A view one element into a buffer: its index -1 is the element before it when the wrap is
    off (the buffer's first), its last element when numba wraps. Only functions compiled inside
    ``plain_indices`` read the former; the hook is back after the block, even after an error."""
    from numba import njit

    from core.fused.indexing import compiled, plain_indices

    def minus_one(a):
        return a[np.int64(-1) * a.shape[0] // a.shape[0]]   # -1, not a literal numba could fold

    view = np.arange(10.0)[1:]
    inside, outside = njit(minus_one), njit(minus_one)
    with plain_indices() as hooked:
        inside.compile("float64(float64[::1])")
    outside.compile("float64(float64[::1])")
    assert hooked
    assert (inside(view), outside(view)) == (0.0, 9.0)
    with pytest.raises(RuntimeError), plain_indices():
        raise RuntimeError
    late = njit(minus_one)
    assert late(view) == 9.0
    entry = njit(minus_one)
    assert compiled(entry, view)(view) == 0.0 and len(entry.overloads) == 1
    assert compiled(entry, view) is entry and len(entry.overloads) == 1   # compiled once


@pytest.mark.parametrize("engine", ["numba", "numpy"])
def test_minimum_clearance_time_of_a_plateau_is_its_start(engine):
    """Welded throughout, the ring-to-tube clearance is constant up to rounding: its time is 0
    (``core.clearance.MIN_TIME_TIE``), not the step where rounding happens to be lowest."""
    doc = two_bodies([WELD], [thruster("t", [1.5, 0.3, 0.2], [0.3, 1.0, 0.2], 500.0)], t_end=0.3)
    doc["bodies"][0]["geometry"] = [{"name": "tube", "type": "tube", "a": [-1, 0, 0], "b": [0, 0, 0], "radius": 0.9}]
    doc["bodies"][1]["geometry"] = [{"name": "ring", "type": "ring", "center": [-0.5, 0, 0], "axis": [1, 0, 0],
                                     "radius": 0.5, "count": 8}]
    doc["clearance"] = [{"name": "ring_tube", "between": ["b.ring", "a.tube"]}]
    res = simulate(*compile_scenario(validate(doc), None, 2), engine=engine)
    np.testing.assert_allclose(res.clearance_min, 0.4, atol=1e-9)
    assert res.clearance_min_time.tolist() == [[0.0], [0.0]]


def test_the_ground_and_a_contact_that_only_pushes_on_both_engines():
    """A sled on a rail fixed to the ground (tests/core/test_joint_loads.py), three masses, and the
    same rail as a contact that opens on tension: every metric, per-axis loads included, to 1e-9."""
    from tests.core.test_joint_loads import rail
    doc = rail()
    masses = {"bodies.sled.mass": np.array([150.0, 200.0, 260.0])}
    assert_same(*both(*compile_scenario(validate(doc), masses, 3)))
    doc["joints"][0]["release"] = {"on_tension": True}
    doc["joints"][0]["type"] = "weld"
    doc["environment"]["gravity"]["vector"] = [-9.81, 0.0, 0.0]      # a ramped jack lifts the sled off its seat
    jack = doc["forces"][0]
    jack.pop("force_vs_extension")
    jack["force_vs_time"] = {"time": [0.0, 1.0], "force": [0.0, 5000.0]}
    fast, ref = both(*compile_scenario(validate(doc), masses, 3))
    assert_same(fast, ref)
    # the seat opens when the jack's force reaches the weight, m g / (5000 N/s)
    np.testing.assert_allclose(ref.joint_release_time[:, 0], masses["bodies.sled.mass"] * 9.81 / 5000.0, atol=1e-9)
