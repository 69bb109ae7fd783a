"""Per-sample screening of drawn values: a value its field forbids fails that sample, by name."""

import numpy as np

from scenario.screening import sample_errors
from scenario.validation import validate
from tests.helpers import kickoff_campaign


def test_drawn_values_that_break_a_field_rule_name_the_field():
    doc = kickoff_campaign()
    doc["forces"].append({"name": "pusher", "type": "pusher", "bodies": ["a", "b"], "attach": [0, 0, 0],
                          "direction": [1, 0, 0], "stroke": 0.1,
                          "force_vs_extension": {"extension": [0.0, 0.05, 0.1], "force": [100.0, 80.0, 50.0]}})
    sc = validate(doc)
    drawn = {"bodies.b.mass": np.array([400.0, -1.0, 400.0, 400.0, 400.0, 400.0]),
             "forces.kick.stiffness": np.array([5000.0, 5000.0, -2.0, 5000.0, 5000.0, 5000.0]),
             "bodies.b.inertia[0]": np.array([150.0, 150.0, 150.0, 700.0, 150.0, 150.0]),
             "forces.pusher.force_vs_extension.extension[1]": np.array([0.05, 0.05, 0.05, 0.05, 0.2, 0.05]),
             "forces.pusher.force_vs_extension.force[2]": np.array([50.0, 50.0, 50.0, 50.0, 50.0, -3.0])}
    errors = sample_errors(sc, drawn, 6)
    assert errors[0] is None
    assert errors[1].startswith("bodies.b.mass: must be > 0")
    assert errors[2].startswith("forces.kick.stiffness: must be >= 0")
    assert errors[3].startswith("bodies.b.inertia: drawn inertia breaks the triangle inequality")  # 700 > 300 + 350
    assert errors[4] == "forces.pusher.force_vs_extension.extension: drawn breakpoints are not strictly increasing"
    assert errors[5].startswith("forces.pusher.force_vs_extension.force: a pusher only pushes")
