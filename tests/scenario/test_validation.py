"""Every SPEC section-10 rejection names its field."""

import copy

import pytest

from scenario.validation import ScenarioError, validate
from tests.helpers import BASE, CASES


def problems(mutate, **limits):
    doc = copy.deepcopy(BASE)
    mutate(doc)
    with pytest.raises(ScenarioError) as info:
        validate(doc, **limits)
    return [(p.path, p.message) for p in info.value.problems]


def test_base_document_is_valid():
    assert validate(copy.deepcopy(BASE)).name == "test"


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
