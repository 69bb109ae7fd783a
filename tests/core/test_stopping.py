"""``simulate(..., should_stop=...)``: a run abandoned when asked (a cancelled campaign's running
chunk), and a run never asked to stop unchanged by the probe, on both engines."""

import numpy as np
import pytest

import core.fused
from core.simulate import Stopped, simulate
from scenario.compile import compile_scenario
from scenario.validation import validate
from tests.helpers import kickoff_campaign


def batch(n: int):
    sc = validate(kickoff_campaign(samples=n, t_end=0.2))
    rng = np.random.default_rng(3)
    drawn = {"bodies.b.mass": 50.0 * (1 + 0.02 * rng.standard_normal(n))}
    return compile_scenario(sc, drawn, n)


def test_a_probe_that_says_stop_ends_the_run_with_stopped(engine):
    """The probe is asked again and again while the run goes on (between the numpy path's steps,
    between the kernel's blocks of samples) and the first True ends it: had it been asked only
    once at the start or the end, the count would be 1 or the run would have finished."""
    model, params = batch(300)
    asked = []

    def probe():
        asked.append(1)
        return len(asked) >= 2

    with pytest.raises(Stopped):
        simulate(model, params, engine=engine, should_stop=probe)
    assert len(asked) == 2


def test_a_probe_that_never_says_stop_changes_no_result(engine, monkeypatch):
    """Blocks of samples are independent on the kernel, and the probe only reads: the results are
    bit-identical to a run without it (the kernel runs blocks sized to about ``STOP_SECONDS`` with
    a probe, 4096 samples without). The blocks are made 0.1 ms here, a sample or two each, so that
    the run has many whatever the machine's speed: at 0.1 s a faster kernel ran the 300 samples in
    two blocks."""
    monkeypatch.setattr(core.fused, "STOP_SECONDS", 1e-4)
    model, params = batch(300)
    asked = []
    plain = simulate(model, params, engine=engine)
    probed = simulate(model, params, engine=engine, should_stop=lambda: asked.append(1) and False)
    assert len(asked) > 20
    for name in ("y_end", "t_end", "steps", "clearance_min", "joint_force_max", "joint_release_time", "energy_error"):
        np.testing.assert_array_equal(getattr(probed, name), getattr(plain, name), err_msg=name)
