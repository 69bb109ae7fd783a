"""Work is bounded before anything is queued (SPEC 16): the estimate, the body, element and
clearance-point limits, for every reader of a scenario."""

import pytest
import yaml

from jettison import examples
from jettison.cli import main
from scenario.limits import Limits, clearance_points, work
from scenario.problems import ScenarioError
from scenario.validation import load, load_document, validate
from tests.helpers import body, two_bodies


@pytest.mark.parametrize("name", examples.names())
def test_every_bundled_example_is_admitted_with_room(name):
    sc = load(examples.path(name))
    assert work(sc) < Limits().max_work / 10


def test_the_estimate_counts_simulations_steps_and_what_each_step_evaluates():
    doc = load_document(examples.path("stage_skirt.yaml"))
    sc = validate(doc)
    steps = sc.simulation.t_end / sc.simulation.dt
    rings = sum(g.count for b in sc.bodies for g in b.geometry if g.type == "ring"
                if any(f"{b.name}.{g.name}" in p.between for p in sc.clearance))
    assert clearance_points(sc) == rings + 1            # the ring's points against the skirt
    assert work(sc) == pytest.approx(sc.sampling.samples * steps * (2 + 1 + 4 + rings + 1))
    doc["sampling"]["samples"] = 10**7
    doc["simulation"]["dt"] = 1e-5
    with pytest.raises(ScenarioError, match=r"sampling.samples: the work estimate .* is over the limit of 2e\+13"):
        validate(doc)


def test_bodies_elements_and_points_are_bounded():
    many = two_bodies()
    many["bodies"] += [body(f"x{i}", 1.0, [0, 0, 0], [1, 1, 1, 0, 0, 0]) for i in range(100)]
    with pytest.raises(ScenarioError, match="bodies: 102 bodies is over the limit of 100"):
        validate(many)
    rings = two_bodies()
    rings["bodies"][0]["geometry"] = [{"name": f"r{k}", "type": "ring", "center": [0, 0, 0], "axis": [1, 0, 0],
                                       "radius": 0.5, "count": 4096} for k in range(3)]
    rings["bodies"][1]["geometry"] = [{"name": "s", "type": "sphere", "center": [1, 0, 0], "radius": 0.1}]
    rings["clearance"] = [{"name": f"c{k}", "between": [f"a.r{k}", "b.s"]} for k in range(3)]
    with pytest.raises(ScenarioError, match="clearance: 12291 clearance points is over the limit of 10000"):
        validate(rings)
    validate(rings, max_points=20_000)


def test_the_command_line_applies_the_services_limits(tmp_path, monkeypatch, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(load_document(examples.path("stage_skirt.yaml"))))
    assert main(["validate", str(path)]) == 0
    monkeypatch.setenv("JETTISON_MAX_WORK", "1e6")
    assert main(["validate", str(path)]) == 2
    assert "the work estimate" in capsys.readouterr().err


def test_histories_that_would_not_fit_in_memory_are_refused_before_anything_runs(tmp_path, capsys):
    """10 samples of 1000 s at 1 ms with every step recorded: a work estimate far under its limit,
    but a million history points a sample (4.3 GB measured for a run, 1.3 GB for the nominal
    alone); refused naming history_every and the estimate, as each reader of a scenario does."""
    from scenario.limits import history_bytes, history_points
    doc = two_bodies()
    doc["simulation"] = {"t_end": 1000.0, "dt": 1e-3, "history_every": 1}
    doc["sampling"] = {"samples": 10}
    sc_doc = dict(doc)
    with pytest.raises(ScenarioError) as err:
        validate(sc_doc)
    (problem,) = [p for p in err.value.problems if p.path == "simulation.history_every"]
    assert "1e+06 history points" in problem.message and "over the limit of 4 GB" in problem.message
    assert not [p for p in err.value.problems if "work estimate" in p.message]      # the work alone passes
    doc["simulation"]["history_every"] = 1000                                     # a point a second
    sc = validate(doc)
    assert history_points(sc) == 1002 and history_bytes(sc) < 4e9 / 100
    (tmp_path / "s.yaml").write_text(yaml.safe_dump({**doc, "simulation": {"t_end": 1000.0, "dt": 1e-3}}))
    assert main(["validate", str(tmp_path / "s.yaml")]) == 0                      # the default, every 10 steps
    capsys.readouterr()
    doc["simulation"]["history_every"] = 1
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(doc))
    assert main(["validate", str(tmp_path / "s.yaml")]) == 2
    assert "simulation.history_every" in capsys.readouterr().err
