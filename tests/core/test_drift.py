"""Case I of the DLR CFE study: 2000 s of joint motion in orbit, constraint drift measured.

Paper-level bounds: about 1e-5 m without stabilisation and 1e-7 m with Baumgarte eta = 2. Both
runs share one batch (eta is a per-sample parameter).

The engines keep positions relative to the stack (``core.bodies.inertial``), so in ECI at 1.1e7 m
the drift is the integrator's, not the rounding of absolute positions (one unit there is 1.9e-9 m,
and it once made the unstabilised drift 6e-6 m): at the example's 0.1 s step both runs stay
below the stabilised bound. Baumgarte's own effect shows where the step no longer dominates: at
dt = 0.01 s it takes the drift from 1.7e-8 m to 4e-12 m (measured), checked as 100x here.
"""

import numpy as np

from core.simulate import simulate
from jettison import examples
from scenario.compile import compile_scenario
from scenario.validation import load, validate


def orbit(dt=None):
    sc = load(examples.path("composite_orbit.yaml"))
    if dt is not None:
        doc = sc.model_dump(mode="json", exclude_none=True)
        sc = validate({**doc, "simulation": {**doc["simulation"], "dt": dt}})
    model, params = compile_scenario(sc, batch=2)
    params["baumgarte_eta"] = np.array([0.0, 2.0])
    return simulate(model, params)


def test_composite_orbit_drift_with_and_without_baumgarte():
    res = orbit()
    assert res.status.tolist() == [0, 0]
    free, stabilised = res.joint_drift_max[:, 0]
    assert free <= 1e-7 and stabilised <= 1e-7
    # the joint really moved: the bodies turned relative to each other by more than a radian
    assert np.all(res.relative_angle_end[:, 0] > 1.0)
    fine = orbit(dt=0.01)
    free, stabilised = fine.joint_drift_max[:, 0]
    assert stabilised < free / 100
