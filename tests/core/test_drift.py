"""Case I of the DLR CFE study: 2000 s of joint motion in orbit, constraint drift measured.

Paper-level bounds: about 1e-5 m without stabilisation and 1e-7 m with Baumgarte eta = 2.
Both runs share one batch (eta is a per-sample parameter).
"""

import numpy as np

from core.simulate import simulate
from jettison import examples
from scenario.compile import compile_scenario
from scenario.validation import load


def test_composite_orbit_drift_with_and_without_baumgarte():
    sc = load(examples.path("composite_orbit.yaml"))
    model, params = compile_scenario(sc, batch=2)
    params["baumgarte_eta"] = np.array([0.0, 2.0])
    res = simulate(model, params)
    assert res.status.tolist() == [0, 0]
    free, stabilised = res.joint_drift_max[:, 0]
    assert free <= 1e-5
    assert stabilised <= 1e-7
    assert stabilised < free / 10
    # the joint really moved: the bodies turned relative to each other by more than a radian
    assert np.all(res.relative_angle_end[:, 0] > 1.0)
