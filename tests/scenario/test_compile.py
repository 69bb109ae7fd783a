"""The one place where a scenario becomes arrays: a batch's parameter block is its samples' blocks.

``scenario.compile`` computes what no dispersion touches once and broadcasts it (geometry that is
not dispersed), and the rest per sample; whichever way, row i of a batch must be what sample i
compiled alone gives.
"""

import numpy as np
import pytest

from campaign.sampling import Design
from core.fused import layout
from jettison import examples
from scenario.compile import compile_scenario
from scenario.validation import load, validate, with_sampling


def _dispersed_geometry():
    """stage_skirt with its nozzle ring's radius and the skirt's end dispersed as well."""
    doc = load(examples.path("stage_skirt.yaml")).model_dump(mode="json", exclude_none=True)
    doc["dispersions"] += [
        {"target": "bodies.upper_stage.geometry.nozzle_exit.radius", "distribution": "normal", "sigma": 0.01},
        {"target": "bodies.lower_stage.geometry.skirt.a[0]", "distribution": "uniform", "low": -0.01, "high": 0.01}]
    return validate(doc)


def _mixed_geometry():
    """stage_skirt with two more clearance pairs: a dispersed sphere against the skirt (a tube row
    beside the nominal ring's) and two nominal spheres (points against points)."""
    doc = load(examples.path("stage_skirt.yaml")).model_dump(mode="json", exclude_none=True)
    doc["bodies"][1]["geometry"].append({"name": "tip", "type": "sphere", "center": [-1.0, 0.2, 0.0], "radius": 0.1})
    doc["bodies"][0]["geometry"].append({"name": "ball", "type": "sphere", "center": [-3.0, 0.0, 0.0], "radius": 0.2})
    doc["clearance"] += [{"name": "tip_vs_skirt", "between": ["upper_stage.tip", "lower_stage.skirt"]},
                         {"name": "ball_vs_nozzle", "between": ["lower_stage.ball", "upper_stage.nozzle_exit"]}]
    doc["dispersions"] += [
        {"target": "bodies.upper_stage.geometry.tip.radius", "distribution": "uniform", "low": 0.09, "high": 0.11},
        {"target": "bodies.upper_stage.geometry.tip.center[1]", "distribution": "normal", "sigma": 0.01}]
    return validate(doc)


CASES = {name: (lambda name=name: load(examples.path(name))) for name in examples.names()}
CASES["stage_skirt, geometry dispersed"] = _dispersed_geometry
CASES["stage_skirt, dispersed and nominal geometry"] = _mixed_geometry


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_batch_is_its_samples_compiled_one_by_one(case):
    sc = validate(with_sampling(CASES[case]().model_dump(mode="json", exclude_none=True), 6))
    ids = np.arange(6)
    drawn = Design.of(sc).inputs(ids)
    model, batch = compile_scenario(sc, drawn, len(ids))
    rows = layout.build(model, batch)[0]
    for i in ids:
        _, one = compile_scenario(sc, {t: v[i:i + 1] for t, v in drawn.items()}, 1)
        assert one.keys() == batch.keys()
        # and the kernel's parameter row (its clearance points are built once when not dispersed)
        np.testing.assert_allclose(rows[i], layout.build(model, one)[0][0], rtol=1e-15, atol=1e-300, err_msg=case)
        for key, value in one.items():
            # the same operations on other shapes: equal to the last bit but for reductions' order
            np.testing.assert_allclose(batch[key][i], value[0], rtol=1e-15, atol=1e-300, err_msg=f"{case}: {key}")
