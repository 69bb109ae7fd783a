"""Subset simulation (SPEC 15) against a recontact probability known in closed form.

Two still spheres whose gap is 1 m plus a normal offset of sigma 0.1 m: P(clearance_min < 1 -
beta sigma) = Phi(-beta) exactly. The estimator must bracket it with its own interval, its
coefficient of variation must describe its spread over seeds (coverage), and its rows must not
depend on how the chains are grouped into tasks or where they run.
"""

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import norm

from campaign import driver, subset
from campaign.compute import InProcess
from campaign.folder import chunk_dir
from campaign.progress import Progress
from jettison.progress import Bar
from scenario.problems import ScenarioError
from scenario.validation import validate
from tests.helpers import Counting, sphere_gap
from workers.cluster import Executor


def recontact(out):
    rows = pq.read_table(out / "probabilities.parquet").to_pylist()
    return next(r for r in rows if r["event"] == "recontact")


@pytest.mark.parametrize("p", [1e-3, 1e-5, 1e-6])
def test_estimate_brackets_the_exact_probability(tmp_path, p):
    beta = -norm.ppf(p)
    driver.run(validate(sphere_gap(beta, seed=3)), tmp_path, InProcess(), chunk_size=512)
    r = recontact(tmp_path)
    assert r["method"] == "subset" and r["ci_low"] <= p <= r["ci_high"], r
    levels = int(np.ceil(np.log10(1 / p)))              # one level per decade at p0 = 0.1, maybe one more
    assert levels <= r["levels"] <= levels + 2
    samples = pq.read_table(tmp_path / "samples.parquet")
    assert r["n"] == samples.num_rows - 1                # every simulation but the nominal's
    assert r["n"] <= 1000 + (r["levels"] - 1) * 900      # a chain state equal to its predecessor is not re-run
    # the other tables describe the unconditional samples: the nominal and level 0
    summary = {s["metric"]: s for s in pq.read_table(tmp_path / "summary.parquet").to_pylist()}
    assert summary["clearance_min"]["n"] == 1001
    assert summary["clearance_min"]["mean"] == pytest.approx(1.0, abs=4 * 0.1 / np.sqrt(1000))
    mc = next(x for x in pq.read_table(tmp_path / "probabilities.parquet").to_pylist() if x["event"] == "recontact.gap")
    assert mc["method"] == "mc" and mc["n"] == 1001 and mc["levels"] == 1


def test_interval_covers_the_exact_value_over_repeated_seeds(tmp_path):
    """85 % of 40 runs at p = 1e-3 (the interval is nominally 95 %; a subset estimate is
    slightly biased and its coefficient of variation estimated)."""
    p = 1e-3
    inside, estimates = 0, []
    for seed in range(40):
        out = tmp_path / str(seed)
        driver.run(validate(sphere_gap(-norm.ppf(p), samples=500, seed=100 + seed)), out, InProcess(), chunk_size=1024)
        r = recontact(out)
        inside += r["ci_low"] <= p <= r["ci_high"]
        estimates.append(r["p"])
    assert inside >= 34, f"{inside}/40 intervals hold the exact value"
    assert np.mean(estimates) == pytest.approx(p, rel=0.25)   # about 0.5/sqrt(40) = 8 % standard error


def test_same_rows_whatever_the_chunking_and_the_runner(tmp_path, client):
    sc = validate(sphere_gap(-norm.ppf(1e-4), samples=400, seed=11))
    driver.run(sc, tmp_path / "a", InProcess(), chunk_size=1000)
    driver.run(sc, tmp_path / "b", Executor(client), chunk_size=37)
    for t in ("inputs", "samples", "probabilities", "summary"):
        a, b = (pq.read_table(tmp_path / x / f"{t}.parquet") for x in "ab")
        assert a.equals(b), t


def test_a_resumed_campaign_recomputes_only_the_lost_chains(tmp_path):
    sc = validate(sphere_gap(-norm.ppf(1e-4), samples=400, seed=5))
    driver.run(sc, tmp_path, InProcess(), chunk_size=90)
    first = pq.read_table(tmp_path / "samples.parquet")
    folder = chunk_dir(tmp_path, next((tmp_path / "chunks").iterdir()).name)
    lost = sorted(folder.glob("states-*.parquet"))[-1]       # a chain task of the last level
    lost.unlink()
    runner = Counting()
    driver.run(sc, tmp_path, runner, chunk_size=90)
    start, stop = lost.stem.split("-")[1:]
    assert runner.tasks == [f"jettison-chains-{first.schema.metadata[b'campaign_id'].decode()}-"
                            f"{pq.read_table(tmp_path / 'probabilities.parquet').to_pylist()[0]['levels'] - 1}-"
                            f"{int(start)}-{int(stop)}"]
    assert pq.read_table(tmp_path / "samples.parquet").equals(first)


def test_chain_coefficient_of_variation_limits():
    """Au and Beck's eq. (29): chains of one state are independent samples (the binomial
    value); chains that never move count as one sample each (1 + gamma = chain length)."""
    rng = np.random.default_rng(0)
    h = rng.random((1000, 1)) < 0.1
    p = h.mean()
    assert subset.level_cov(h, np.ones(1000, np.int64)) == pytest.approx(np.sqrt((1 - p) / (1000 * p)), rel=1e-12)
    stuck = np.repeat(rng.random((100, 1)) < 0.1, 10, axis=1)
    p = stuck.mean()
    assert subset.level_cov(stuck, np.full(100, 10)) == pytest.approx(np.sqrt(10 * (1 - p) / (1000 * p)), rel=1e-12)


def test_modified_metropolis_keeps_the_conditional_distribution():
    """Chains started in the standard normal tail x < b stay distributed as that tail."""
    from scipy.stats import truncnorm
    b, C = -2.5, 400
    x = np.stack([truncnorm.rvs(-np.inf, b, size=C, random_state=1), np.zeros(C)], axis=1)
    visited = []
    for step in range(1, 60):
        cand = subset.propose(x, 7, 1, np.arange(C), step)
        take = cand[:, 0] <= b
        x[take] = cand[take]
        visited.append(x[:, 0].copy())
    v = np.concatenate(visited)
    assert v.mean() == pytest.approx(truncnorm.mean(-np.inf, b), abs=0.02)
    assert np.quantile(v, 0.5) == pytest.approx(truncnorm.ppf(0.5, -np.inf, b), abs=0.02)


def test_subset_needs_a_continuous_input_and_a_seed_per_level():
    doc = sphere_gap(3.0, samples=5)
    doc["sampling"]["p0"] = 0.1
    with pytest.raises(ScenarioError, match="sampling.p0"):
        validate(doc)
    doc = sphere_gap(3.0)
    doc["dispersions"] = []
    with pytest.raises(ScenarioError, match="sampling.method"):
        validate(doc)


def test_progress_bar_names_the_level_and_its_threshold():
    import io
    out = io.StringIO()
    Bar(out)(Progress(total=2800, done=1900, failed=0, level=2, threshold=0.7654321))
    assert "level 2 (clearance_min <= 0.7654 m), 1900/2800 samples" in out.getvalue()


def test_command_line_headline_and_report_show_the_estimate_and_the_indices(tmp_path, capsys):
    import yaml

    from jettison.cli import main
    doc = sphere_gap(float(-norm.ppf(1e-4)), samples=300, seed=2)
    doc["sensitivity"] = {"method": "sobol", "samples": 64}
    path = tmp_path / "rare.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert main(["run", str(path), "--workers", "1", "--out", str(tmp_path / "out")]) == 0
    r = recontact(tmp_path / "out")
    text = capsys.readouterr().out
    assert f"(subset simulation: {r['n']} simulations, {r['levels']} levels), 95% CI" in text
    assert "Sobol' total ST / first-order S1): bodies.b.geometry.s.center[0] " in text    # the one that matters first
    assert "sobol.parquet" in text
    assert main(["report", str(tmp_path / "out")]) == 0
    page = (tmp_path / "out" / "report.html").read_text()
    assert f"subset simulation, {r['n']} simulations, {r['levels']} levels" in page
    assert 'id="sobol_clearance_min"' in page and 'id="sensitivity_clearance_min"' in page
    assert main(["run", str(path), "--ci-width", "0.1", "--out", str(tmp_path / "x")]) == 2


def test_levels_that_never_reach_the_criterion_say_so_and_claim_no_precision(tmp_path, capsys):
    """The gap is bounded (uniform within 5 cm of 1 m) and the criterion 0.5 m: no level can reach
    it. After MAX_LEVELS levels the product of the levels' fractions (0.5^29 here) would claim
    P < 1e-9; the campaign says it did not converge, reports no estimate, and keeps the interval
    of its level 0 (Clopper-Pearson with 0 of 10: [0, 1 - 0.025^(1/10)])."""
    doc = sphere_gap(5.0, samples=10, seed=2)
    doc["criteria"]["min_clearance"] = 0.5
    doc["dispersions"][0] = {"target": "bodies.b.geometry.s.center[0]", "distribution": "uniform",
                             "low": -0.05, "high": 0.05}
    doc["sampling"]["p0"] = 0.5
    head = driver.run(validate(doc), tmp_path, InProcess(), chunk_size=512)
    r = recontact(tmp_path)
    assert r["converged"] is False and r["levels"] == subset.MAX_LEVELS and np.isnan(r["p"])
    assert r["ci_low"] == 0.0 and r["ci_high"] == pytest.approx(1 - 0.025 ** (1 / 10), rel=1e-12)
    assert all(x["converged"] for x in pq.read_table(tmp_path / "probabilities.parquet").to_pylist()
               if x["event"] != "recontact")
    from jettison.headline import text
    said = text("sphere-gap", head)
    assert f"did not reach clearance < 0.5 m in {subset.MAX_LEVELS} levels" in said and "0.3085" in said
