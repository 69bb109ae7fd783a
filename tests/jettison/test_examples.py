"""The bundled examples: valid, and the campaign examples disperse what the issue asks for."""

import numpy as np
import pytest

from campaign.sampling import Design
from jettison import examples
from scenario.schema import Bernoulli
from scenario.screening import sample_errors
from scenario.validation import load


@pytest.mark.parametrize("name", examples.names())
def test_every_example_validates(name):
    load(examples.path(name))


@pytest.mark.parametrize("name", ["stage_skirt.yaml", "payload_kickoff.yaml"])
def test_campaign_examples_have_realistic_dispersions(name):
    sc = load(examples.path(name))
    targets = [d.target for d in sc.dispersions]
    for kind in (".mass", ".cg[", ".preload", ".stiffness", ".release.at"):
        assert any(kind in t for t in targets), kind
    failing = [d for d in sc.dispersions if isinstance(d, Bernoulli)]
    assert failing and all(d.target.endswith(".enabled") and 0 < d.p <= 0.05 for d in failing)
    drawn = Design.of(sc).inputs(np.arange(1000))
    assert sample_errors(sc, drawn, 1000) == [None] * 1000     # no draw breaks a field rule


def test_launcher_example_disperses_its_retro_motors():
    """launcher_separation disperses what a launcher analysis disperses (retro thrust, isp, ignition delay,
    propellant mass, cgs), no draw of 1000 breaks a field rule, and its four retros share the
    spent stage's propellant."""
    sc = load(examples.path("launcher_separation.yaml"))
    targets = [d.target for d in sc.dispersions]
    for kind in (".thrust.force[", ".isp", ".start.delay", ".propellant.mass", ".propellant.cg[", "spent_stage.cg[",
                 "upper_composite.cg["):
        assert any(kind in t for t in targets), kind
    retros = [f for f in sc.forces if f.type == "thruster"]
    assert len(retros) == 4 and {f.body for f in retros} == {"spent_stage"} and all(f.isp for f in retros)
    assert sc.environment.gravity.model == "point_mass" and sc.simulation.t_end >= 20.0
    drawn = Design.of(sc).inputs(np.arange(1000))
    assert sample_errors(sc, drawn, 1000) == [None] * 1000
