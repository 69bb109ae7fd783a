"""Test correlation (SPEC 12): ``jettison compare`` and ``jettison calibrate``.

References: measurements made by the engine itself with other parameter values (so the exact
answer is known); without noise the fit must return those values to 1e-6 relative (the
least-squares tolerances are 1e-12 and the runs are smooth in the parameters to ~1e-10); with
Gaussian noise of a known level, proportional to each channel's range so that the pooled
variance estimate is right, the fitted values must lie within 2 of their standard errors (a 95 %
event per parameter: the seeds are fixed, so the test is deterministic). Files are read back
with pandas (an independent Parquet reader).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml

from campaign.correlation import Measured, calibrate, compare, read_measured, synthetic, write_measured
from jettison import examples
from jettison.cli import main
from scenario.problems import InputError
from scenario.validation import load, validate
from tests.helpers import two_bodies

TRUE = {"bodies.b.mass": 440.0, "forces.kick.stiffness": 2.6e4}


def kickoff():
    """Two bodies held by a weld released at 10 ms and pushed apart by a preloaded spring."""
    doc = two_bodies([{"name": "j", "bodies": ["a", "b"], "location": [0.0, 0.0, 0.0], "type": "weld",
                       "release": {"at": 0.01}}],
                     [{"name": "kick", "type": "spring", "bodies": ["a", "b"], "attach": [0.0, 0.05, 0.0],
                       "direction": [1.0, 0.0, 0.0], "preload": 3000.0, "stiffness": 3.0e4, "stroke": 0.08,
                       "damping": 0.0}], t_end=0.3, dt=5e-4, history_every=10)
    return validate(doc)


CHANNELS = ["x.b", "vx.b", "q.b"]


def test_calibration_recovers_a_mass_and_a_stiffness_without_noise():
    sc = kickoff()
    measured = synthetic(sc, TRUE, CHANNELS)
    cal = calibrate(sc, measured, list(TRUE))
    for name, fitted in zip(cal.rows["parameter"], cal.rows["fitted"], strict=True):
        assert fitted == pytest.approx(TRUE[name], rel=1e-6), name
    assert cal.rows["nominal"] == [400.0, 3.0e4] and cal.rows["unit"] == ["kg", "N/m"]
    assert cal.cost < 1e-12
    # the calibrated scenario holds the fitted values, and its comparison is exact
    assert cal.scenario.bodies[1].mass == pytest.approx(440.0, rel=1e-6)
    rows = compare(cal.scenario, measured).rows
    assert max(rows["nrmse"]) < 1e-7


def test_calibration_with_noise_lies_within_two_standard_errors():
    sc = kickoff()
    clean = synthetic(sc, TRUE, CHANNELS)
    level = 0.01       # of each channel's range
    noise = {c: level * float(np.ptp(v)) for c, v in clean.channels.items()}
    measured = synthetic(sc, TRUE, CHANNELS, noise=noise, seed=7)
    cal = calibrate(sc, measured, list(TRUE))
    for name, fitted, se in zip(cal.rows["parameter"], cal.rows["fitted"], cal.rows["std_error"], strict=True):
        assert 0.0 < se < 0.05 * TRUE[name], name
        assert abs(fitted - TRUE[name]) < 2.0 * se, (name, fitted, se)
    # the residuals' spread is the noise's: nrmse about 1 % per channel
    rows = compare(cal.scenario, measured).rows
    np.testing.assert_allclose(rows["nrmse"], level, rtol=0.35)


def test_compare_reports_each_channels_errors():
    """Against measurements offset by a known constant, rms = max = |offset| and nrmse = offset / range."""
    sc = kickoff()
    m = synthetic(sc, {}, CHANNELS)
    shifted = Measured(m.t, {**m.channels, "x.b": m.channels["x.b"] + 0.01})
    rows = compare(sc, shifted).rows
    i = rows["channel"].index("x.b")
    assert rows["rms_error"][i] == pytest.approx(0.01, rel=1e-9) and rows["max_abs_error"][i] == pytest.approx(0.01, rel=1e-9)
    assert rows["nrmse"][i] == pytest.approx(0.01 / np.ptp(shifted.channels["x.b"]), rel=1e-9)
    assert rows["n"][i] == len(m.t)
    j = rows["channel"].index("vx.b")
    assert rows["rms_error"][j] < 1e-12       # the run itself, at its own history points


@pytest.mark.parametrize("text, field", [
    ("t,x.bb\n0,1\n", "measured channel x.bb"),
    ("t,x.b\n0,1\n0.5,2\n", "measured channel t"),
    ("t,x.b\n0,1\n0.1,nan\n", "measured file m.csv: x.b"),
    ("time,x.b\n0,1\n", "measured file m.csv: t"),
    ("t,x.b\n0.1,1\n0.0,2\n", "measured file m.csv: t"),
])
def test_bad_measurements_name_the_channel(tmp_path, text, field):
    (tmp_path / "m.csv").write_text(text)
    with pytest.raises(InputError) as err:
        compare(kickoff(), read_measured(tmp_path / "m.csv"))
    assert field in [p.path for p in err.value.problems], err.value


@pytest.mark.parametrize("param, field", [
    ("bodies.b.masss", "--param bodies.b.masss"), ("forces.kick.enabled", "--param forces.kick.enabled")])
def test_bad_parameters_are_refused_by_name(param, field):
    sc = kickoff()
    with pytest.raises(InputError) as err:
        calibrate(sc, synthetic(sc, {}, CHANNELS), [param])
    assert field in [p.path for p in err.value.problems]


def test_the_cli_calibrates_the_ground_test_example(tmp_path, capsys):
    """The README's command on the bundled example and its measured file: exit 0, the tables read
    back with pandas, fitted values near those the file was made with (1230 kg, 76 kN, within 3
    of their standard errors), a calibrated scenario that validates; a bad file exits 2."""
    code = main(["calibrate", str(examples.path("ground_test.yaml")), str(examples.path("ground_test_measured.csv")),
                 "--param", "bodies.vehicle.mass", "--param", "forces.pusher.force_vs_extension.force[0]",
                 "--out", str(tmp_path)])
    assert code == 0
    cal = pd.read_parquet(tmp_path / "calibration.parquet")
    assert list(cal.columns) == ["parameter", "nominal", "fitted", "std_error", "unit"]
    truth = np.array([1230.0, 7.6e4])
    assert np.all(np.abs(cal["fitted"].to_numpy() - truth) < 3.0 * cal["std_error"].to_numpy())
    doc = yaml.safe_load((tmp_path / "ground_test_calibrated.yaml").read_text())
    assert validate(doc).bodies[1].mass == pytest.approx(cal["fitted"][0])
    cmp = pd.read_parquet(tmp_path / "comparison.parquet")
    assert list(cmp.columns) == ["channel", "n", "rms_error", "max_abs_error", "nrmse"]
    assert set(cmp["channel"]) == {"x.vehicle", "vx.vehicle", "joint_moment.rail"}
    assert all((tmp_path / f"comparison_{c}.png").stat().st_size > 1000 for c in cmp["channel"])
    (tmp_path / "bad.csv").write_text("t,x.vehicle\n0,1\n9,2\n")
    assert main(["compare", str(examples.path("ground_test.yaml")), str(tmp_path / "bad.csv"), "--out", str(tmp_path)]) == 2
    assert "measured channel t" in capsys.readouterr().err


def test_measured_files_round_trip_as_csv_and_parquet(tmp_path):
    sc = load(examples.path("ground_test.yaml"))
    m = synthetic(sc, {}, ["x.vehicle", "joint_force.rail"])
    for name in ("m.csv", "m.parquet"):
        back = read_measured(write_measured(tmp_path / name, m))
        np.testing.assert_array_equal(back.t, m.t)
        for c in m.channels:
            np.testing.assert_allclose(back.channels[c], m.channels[c], rtol=1e-15)
