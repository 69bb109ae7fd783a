"""The one place where a scenario becomes arrays: a batch's parameter block is its samples' blocks.

``scenario.compile`` computes what no dispersion touches once and broadcasts it (geometry that is
not dispersed), and the rest per sample; whichever way, row i of a batch must be what sample i
compiled alone gives.
"""

import numpy as np
import pytest

from campaign.sampling import Design
from jettison import examples
from jettison.cli import with_sampling
from scenario.compile import compile_scenario
from scenario.validation import load, validate


def _dispersed_geometry():
    """stage_skirt with its nozzle ring's radius and the skirt's end dispersed as well."""
    doc = load(examples.path("stage_skirt.yaml")).model_dump(mode="json", exclude_none=True)
    doc["dispersions"] += [
        {"target": "bodies.upper_stage.geometry.nozzle_exit.radius", "distribution": "normal", "sigma": 0.01},
        {"target": "bodies.lower_stage.geometry.skirt.a[0]", "distribution": "uniform", "low": -0.01, "high": 0.01}]
    return validate(doc)


CASES = {name: (lambda name=name: load(examples.path(name))) for name in examples.names()}
CASES["stage_skirt, geometry dispersed"] = _dispersed_geometry


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_batch_is_its_samples_compiled_one_by_one(case):
    sc = with_sampling(CASES[case](), 6, None)
    ids = np.arange(6)
    drawn = Design.of(sc).inputs(ids)
    _, batch = compile_scenario(sc, drawn, len(ids))
    for i in ids:
        _, one = compile_scenario(sc, {t: v[i:i + 1] for t, v in drawn.items()}, 1)
        assert one.keys() == batch.keys()
        for key, value in one.items():
            # the same operations on other shapes: equal to the last bit but for reductions' order
            np.testing.assert_allclose(batch[key][i], value[0], rtol=1e-15, atol=1e-300, err_msg=f"{case}: {key}")
