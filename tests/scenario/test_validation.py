"""Every SPEC section-10 rejection names its field."""

import copy
import math

import pytest

from scenario.validation import ScenarioError, validate
from tests.helpers import two_bodies

BASE = two_bodies(
    [{"name": "j", "bodies": ["a", "b"], "location": [0, 0, 0], "type": "weld", "release": {"at": 0.01}}],
    [{"name": "s", "type": "spring", "bodies": ["a", "b"], "attach": [0, 0.5, 0], "direction": [1, 0, 0],
      "preload": 100.0, "stiffness": 1000.0, "stroke": 0.1}],
    clearance=[], dispersions=[{"target": "bodies.b.mass", "distribution": "normal", "sigma": 1.0}],
)
BASE["bodies"][0]["geometry"] = [{"name": "skirt", "type": "tube", "a": [-1, 0, 0], "b": [0, 0, 0], "radius": 1.0}]
BASE["bodies"][1]["geometry"] = [{"name": "ring", "type": "ring", "center": [-0.5, 0, 0], "axis": [1, 0, 0],
                                  "radius": 0.5, "count": 8}]
BASE["clearance"] = [{"name": "pair", "between": ["b.ring", "a.skirt"]}]


def problems(mutate, **limits):
    doc = copy.deepcopy(BASE)
    mutate(doc)
    with pytest.raises(ScenarioError) as info:
        validate(doc, **limits)
    return [(p.path, p.message) for p in info.value.problems]


def test_base_document_is_valid():
    assert validate(copy.deepcopy(BASE)).name == "test"


CASES = [
    ("unknown field", lambda d: d["bodies"][0].update(colour="red"), "bodies[0].colour", "unknown field"),
    ("wrong type", lambda d: d["bodies"][1].update(mass="heavy"), "bodies[1].mass", "number"),
    ("non-finite", lambda d: d["bodies"][1].update(mass=math.inf), "bodies[1].mass", "finite"),
    ("non-positive mass", lambda d: d["bodies"][1].update(mass=0.0), "bodies[1].mass", "greater than 0"),
    ("inertia not PD", lambda d: d["bodies"][0].update(inertia=[1, 1, 1, 2, 0, 0]), "bodies[0].inertia",
     "positive definite"),
    ("triangle", lambda d: d["bodies"][0].update(inertia=[10, 1, 1, 0, 0, 0]), "bodies[0].inertia", "triangle"),
    ("unresolved body", lambda d: d["joints"][0].update(bodies=["a", "c"]), "joints[0].bodies[1]", "unknown body 'c'"),
    ("duplicate", lambda d: d["bodies"][1].update(name="a"), "bodies[1].name", "duplicate name"),
    ("zero axis", lambda d: d["joints"][0].update(type="hinge", axis=[0, 0, 0]), "joints[0].axis", "non-zero"),
    ("table order", lambda d: d["forces"].append(
        {"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0, 0, 0], "direction": [1, 0, 0],
         "stroke": 0.3, "force_vs_extension": {"extension": [0, 0.2, 0.1], "force": [1, 2, 3]}}),
     "forces[1].force_vs_extension.extension", "strictly increasing"),
    ("table shape", lambda d: d["forces"].append(
        {"name": "p", "type": "pusher", "bodies": ["a", "b"], "attach": [0, 0, 0], "direction": [1, 0, 0],
         "stroke": 0.3, "force_vs_extension": {"extension": [0, 0.1], "force": [1, 2, 3]}}),
     "forces[1].force_vs_extension", "same"),
    ("dispersion path", lambda d: d["dispersions"].append(
        {"target": "bodies.b.masss", "distribution": "normal", "sigma": 1.0}), "dispersions[1].target",
     "bodies.b.mass"),
    ("dispersion not numeric", lambda d: d["dispersions"].append(
        {"target": "forces.s.enabled", "distribution": "normal", "sigma": 1.0}), "dispersions[1].target", "boolean"),
    ("rho", lambda d: d.update(correlations=[{"targets": ["bodies.b.mass", "bodies.b.mass"], "rho": 1.0}]),
     "correlations[0].rho", "< 1"),
    ("dt", lambda d: d["simulation"].update(dt=0.0), "simulation.dt", "greater than 0"),
    ("clearance ref", lambda d: d["clearance"][0].update(between=["b.nozzle", "a.skirt"]),
     "clearance[0].between[0]", "unknown geometry item 'nozzle'"),
    ("thruster ref", lambda d: d["forces"].append(
        {"name": "t", "type": "thruster", "body": "b", "point": [0, 0, 0], "direction": [1, 0, 0],
         "thrust": {"time": [0, 1], "force": [1, 1]}, "start": {"after_release_of": "nope"}}),
     "forces[1].start.after_release_of", "unknown joint"),
]


@pytest.mark.parametrize("label,mutate,path,text", CASES, ids=[c[0] for c in CASES])
def test_rejection_names_the_field(label, mutate, path, text):
    found = problems(mutate)
    assert any(p == path and text in m for p, m in found), found


def test_step_and_sample_limits():
    found = problems(lambda d: d["simulation"].update(t_end=10.0, dt=1e-3), max_steps=1000)
    assert ("simulation.dt", "t_end/dt = 1e+04 steps is over the limit of 1000") in found
    found = problems(lambda d: d.update(sampling={"samples": 101}), max_samples=100)
    assert found == [("sampling.samples", "101 is over the limit of 100")]


def test_every_problem_is_listed():
    def two(d):
        d["bodies"][0]["mass"] = -1
        d["simulation"]["dt"] = -1
    assert {p for p, _ in problems(two)} == {"bodies[0].mass", "simulation.dt"}
