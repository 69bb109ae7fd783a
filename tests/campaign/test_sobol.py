"""Sobol' indices (SPEC 15): Saltelli's design against SALib's, Jansen's estimators against the
Ishigami function's known indices and SALib's total-order estimate, and a scenario whose one
input does nothing.
"""

import numpy as np
import pyarrow.parquet as pq
import pytest
from SALib.analyze import sobol as salib_analyze
from SALib.sample import sobol as salib_sample

from campaign import driver, sobol
from campaign.compute import InProcess
from campaign.sampling import SALTELLI_KEY, Design, sobol_engine
from scenario.validation import validate
from tests.helpers import sphere_gap

# Ishigami, a = 7, b = 0.1 (Ishigami and Homma 1990; Sobol' and Levitan 1999, the values
# SALib's own tests use): V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2
A, B = 7.0, 0.1
V = A**2 / 8 + B * np.pi**4 / 5 + B**2 * np.pi**8 / 18 + 0.5
V1 = 0.5 * (1 + B * np.pi**4 / 5) ** 2
V2 = A**2 / 8
V13 = B**2 * np.pi**8 / 18 - B**2 * np.pi**8 / 50
S1_EXACT = np.array([V1, V2, 0.0]) / V
ST_EXACT = np.array([V1 + V13, V2, V13]) / V
PROBLEM = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}


def ishigami(x: np.ndarray) -> np.ndarray:
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def design(N: int, seed: int = 4) -> np.ndarray:
    """Our design's unit points for three uniform inputs, rows 0 .. N (D + 2) - 1."""
    sc = validate(sphere_gap(3.0, method="random", extra=[
        {"target": "bodies.a.mass", "distribution": "uniform", "low": -1.0, "high": 1.0}]) | {
        "sampling": {"method": "random", "samples": 10, "seed": seed}, "sensitivity": {"method": "sobol", "samples": N}})
    d = Design.saltelli(sc)
    return d.unit_points(np.arange(d.rows))


def test_design_is_salibs_saltelli_design_row_for_row():
    N = 64
    ours = design(N)
    theirs = salib_sample.sample({"num_vars": 3, "names": list("abc"), "bounds": [[0, 1]] * 3}, N,
                                 calc_second_order=False, seed=np.random.default_rng(
                                     np.random.SeedSequence(4, spawn_key=(SALTELLI_KEY,))))
    np.testing.assert_array_equal(ours, theirs)
    assert sobol_engine(4, 6, SALTELLI_KEY).random(N).shape == (N, 6)


def test_ishigami_indices_through_the_campaign_estimator():
    """The estimator code the campaign runs, on the design it builds, against the exact indices."""
    N = 8192
    x = -np.pi + 2 * np.pi * design(N)
    got = sobol.of_design(ishigami(x), 3, np.random.default_rng(0), bootstrap=200)
    # Jansen's estimators at N = 8192 scatter by about 0.01 (SALib's tests allow 0.1 at N = 1024)
    np.testing.assert_allclose(got["S1"], S1_EXACT, atol=0.03)
    np.testing.assert_allclose(got["ST"], ST_EXACT, atol=0.03)
    for k in ("S1", "ST"):
        exact = S1_EXACT if k == "S1" else ST_EXACT
        assert np.all(got[f"{k}_ci_low"] <= got[k]) and np.all(got[k] <= got[f"{k}_ci_high"])
        assert np.all(got[f"{k}_ci_low"] - 0.01 <= exact) and np.all(exact <= got[f"{k}_ci_high"] + 0.01)


def test_total_indices_equal_salibs_on_the_same_design():
    """SALib's total order is Jansen's estimator too (its first order is Saltelli 2010's)."""
    N = 1024
    x = -np.pi + 2 * np.pi * design(N)
    y = ishigami(x)
    theirs = salib_analyze.analyze(PROBLEM, y, calc_second_order=False, num_resamples=10, seed=1)
    ours = sobol.of_design(y, 3, np.random.default_rng(0), bootstrap=10)
    np.testing.assert_allclose(ours["ST"], theirs["ST"], rtol=1e-12)
    np.testing.assert_allclose(ours["S1"], theirs["S1"], atol=0.05)    # two estimators of the same index


def test_scenario_input_that_does_nothing_has_no_share(tmp_path):
    """Body b's gap depends on its offsets along x and y (nonlinearly); its mass moves nothing."""
    doc = sphere_gap(3.0, method="random", samples=50, extra=[
        {"target": "bodies.b.geometry.s.center[1]", "distribution": "normal", "sigma": 0.5}])
    doc["sensitivity"] = {"method": "sobol", "samples": 512}
    driver.run(validate(doc), tmp_path, InProcess(), chunk_size=700)
    rows = {r["input"]: r for r in pq.read_table(tmp_path / "sobol.parquet").to_pylist() if r["metric"] == "clearance_min"}
    mass, x, y = (rows[f"bodies.b.{k}"] for k in ("mass", "geometry.s.center[0]", "geometry.s.center[1]"))
    assert mass["ST"] < 0.02 and abs(mass["S1"]) < 0.05
    # gap = |(2 + dx, dy)| - 1: the lateral offset enters quadratically, the axial one linearly
    assert x["ST"] > 0.3 and y["ST"] > 0.3 and x["S1"] + y["S1"] <= 1.05
    assert pq.read_table(tmp_path / "sobol.parquet").schema.names == list(sobol.COLUMNS)
    assert pq.read_metadata(tmp_path / "samples.parquet").num_rows == 50     # the design's rows are apart
    head = driver.run(validate(doc), tmp_path, InProcess(), chunk_size=700)  # resumed: nothing to compute
    assert head["sobol"][0]["input"] in (x["input"], y["input"])


def test_sobol_needs_dispersions_and_counts_against_the_sample_limit():
    doc = sphere_gap(3.0, method="random")
    doc["sensitivity"] = {"method": "sobol", "samples": 3 * 10**6}     # x (D + 2) = 1.2e7 simulations
    with pytest.raises(Exception, match="sensitivity.samples"):
        validate(doc)
    doc["dispersions"], doc["sensitivity"] = [], {"method": "sobol", "samples": 16}
    with pytest.raises(Exception, match="sensitivity"):
        validate(doc)
