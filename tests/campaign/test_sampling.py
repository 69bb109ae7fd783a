"""Sampling against scipy.stats: inverse CDFs, marginals, copula, designs and their determinism."""

import numpy as np
import pytest
from scipy import stats
from scipy.stats import qmc

from campaign.sampling import SOBOL_KEY, Design, offset_of, permute
from scenario.problems import ScenarioError
from scenario.schema import Bernoulli, Choice, Lognormal, Normal, Triangular, Uniform
from scenario.validation import validate
from tests.helpers import kickoff_campaign

U = np.linspace(1e-6, 1 - 1e-6, 2001)


@pytest.mark.parametrize("d, ref", [
    (Normal(target="x", distribution="normal", sigma=2.0, mean=0.5), stats.norm(0.5, 2.0)),
    (Normal(target="x", distribution="normal", sigma=2.0, truncate=1.5), stats.truncnorm(-1.5, 1.5, scale=2.0)),
    (Uniform(target="x", distribution="uniform", low=-1.0, high=3.0), stats.uniform(-1.0, 4.0)),
    (Triangular(target="x", distribution="triangular", low=-0.002, mode=0.0, high=0.004),
     stats.triang(1 / 3, loc=-0.002, scale=0.006)),
    (Lognormal(target="x", distribution="lognormal", mu=-1.0, sigma=0.4), stats.lognorm(0.4, scale=np.exp(-1.0))),
])
def test_inverse_cdf_matches_scipy(d, ref):
    np.testing.assert_allclose(offset_of(d, U), ref.ppf(U), rtol=1e-9, atol=1e-12)


def test_choice_follows_its_weights():
    d = Choice(target="x", distribution="choice", values=[-1.0, 0.0, 2.0], weights=[1, 2, 1])
    x = offset_of(d, (np.arange(4000) + 0.5) / 4000)
    assert [np.mean(x == v) for v in (-1.0, 0.0, 2.0)] == [0.25, 0.5, 0.25]


def _design(dispersions, method="random", samples=20001, seed=3, correlations=()):
    doc = kickoff_campaign(samples=samples, seed=seed, method=method, dispersions=dispersions)
    doc["correlations"] = list(correlations)
    return Design.of(validate(doc))


def test_marginals_of_a_random_campaign_pass_kolmogorov_smirnov():
    """Whole pipeline (seeding, offsets, relative scaling) against the distribution it names."""
    design = _design([{"target": "bodies.b.mass", "distribution": "normal", "sigma": 0.02, "relative": True},
                      {"target": "joints.j.release.at", "distribution": "triangular", "low": -0.002, "mode": 0.0,
                       "high": 0.004}])
    x = design.inputs(np.arange(1, 20001))
    assert stats.kstest(x["bodies.b.mass"], stats.norm(400.0, 8.0).cdf).pvalue > 0.01
    assert stats.kstest(x["joints.j.release.at"], stats.triang(1 / 3, loc=0.018, scale=0.006).cdf).pvalue > 0.01


def test_sample_zero_is_nominal_and_bernoulli_flips_with_p():
    design = _design([{"target": "forces.kick.enabled", "distribution": "bernoulli", "p": 0.1},
                      {"target": "bodies.b.mass", "distribution": "uniform", "low": -5, "high": 5}])
    x = design.inputs(np.arange(0, 20001))
    assert x["forces.kick.enabled"][0] and x["bodies.b.mass"][0] == 400.0
    k = int((~x["forces.kick.enabled"][1:]).sum())
    ci = stats.binomtest(k, 20000, 0.1)
    assert ci.pvalue > 0.01


def test_gaussian_copula_gives_the_spearman_of_its_rho():
    """For a Gaussian copula, Spearman's rho_s = (6 / pi) asin(rho / 2) = 0.582 at rho = 0.6. With
    n = 1e5 its sd is (1 - rho_s^2) / sqrt(n) = 0.002, so 0.006 (3 sd) tells it from rho itself
    (0.018 away), which a copula that correlated the values instead of the normal scores would give."""
    rho = 0.6
    design = _design([{"target": "bodies.b.mass", "distribution": "uniform", "low": -1, "high": 1},
                      {"target": "bodies.a.mass", "distribution": "lognormal", "sigma": 0.5}],
                     correlations=[{"targets": ["bodies.b.mass", "bodies.a.mass"], "rho": rho}], samples=100001)
    x = design.inputs(np.arange(1, 100001))
    rs = stats.spearmanr(x["bodies.b.mass"], x["bodies.a.mass"]).statistic
    assert rs == pytest.approx(6 / np.pi * np.arcsin(rho / 2), abs=0.006)
    assert abs(rs - rho) > 0.012
    assert stats.kstest(x["bodies.b.mass"], stats.uniform(399.0, 2.0).cdf).pvalue > 0.01   # marginal kept


@pytest.mark.parametrize("method", ["random", "sobol", "lhs"])
def test_inputs_do_not_depend_on_the_chunking(method):
    design = _design([{"target": "bodies.b.mass", "distribution": "normal", "sigma": 3},
                      {"target": "bodies.a.mass", "distribution": "uniform", "low": -1, "high": 1}],
                     method=method, samples=1000)
    whole = design.inputs(np.arange(1000))
    pieces = [design.inputs(np.arange(a, min(a + 37, 1000))) for a in range(0, 1000, 37)]
    shuffled = design.inputs(np.array([999, 5, 6, 7, 500, 1]))
    for t in whole:
        np.testing.assert_array_equal(np.concatenate([p[t] for p in pieces]), whole[t])
        np.testing.assert_array_equal(shuffled[t], whole[t][[999, 5, 6, 7, 500, 1]])


def test_sobol_samples_are_scipy_scrambled_sobol_points():
    design = _design([{"target": "bodies.b.mass", "distribution": "uniform", "low": 0, "high": 1},
                      {"target": "bodies.a.mass", "distribution": "uniform", "low": 0, "high": 1}],
                     method="sobol", samples=257, seed=11)
    ref = qmc.Sobol(2, scramble=True, seed=np.random.default_rng(np.random.SeedSequence(11, spawn_key=(SOBOL_KEY,))))
    pts = ref.random_base2(8)
    x = design.inputs(np.arange(1, 257))
    np.testing.assert_allclose(x["bodies.b.mass"] - 400.0, pts[:, 0], atol=1e-9)
    np.testing.assert_allclose(x["bodies.a.mass"] - 1000.0, pts[:, 1], atol=1e-9)


def test_lhs_puts_one_sample_in_every_stratum():
    n = 501
    design = _design([{"target": "bodies.b.mass", "distribution": "uniform", "low": 0, "high": 1},
                      {"target": "bodies.a.mass", "distribution": "uniform", "low": 0, "high": 1}],
                     method="lhs", samples=n)
    x = design.inputs(np.arange(1, n))
    for t, nominal in (("bodies.b.mass", 400.0), ("bodies.a.mass", 1000.0)):
        strata = np.floor((x[t] - nominal) * (n - 1)).astype(int)
        assert sorted(strata) == list(range(n - 1))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 255, 256, 257, 1000, 65537])
def test_lhs_strata_are_a_permutation_of_every_size(n):
    """A bijection of 0 .. n - 1 whatever n (cycle-walking on 2^(2h) >= n values), different per
    dimension and per seed, and not the identity."""
    p = permute(np.arange(n), n, 3, 0)
    assert sorted(p.tolist()) == list(range(n))
    if n >= 255:
        q, r = permute(np.arange(n), n, 3, 1), permute(np.arange(n), n, 4, 0)
        for other in (q, r, np.arange(n)):
            assert np.mean(p == other) < 0.02 and abs(np.corrcoef(p, other)[0, 1]) < 0.2


def test_lhs_inputs_of_a_chunk_cost_memory_of_the_chunk_not_of_the_design():
    """16 dispersions x 10^7 samples once cost a 640 MB strata table on every worker (int32); here
    6 x 10^7 would have cost 240 MB, and the strata of 1000 samples are now computed alone
    (tracemalloc counts numpy's buffers)."""
    import tracemalloc
    targets = ["bodies.b.mass", "bodies.a.mass", "forces.kick.preload", "forces.kick.stiffness", "joints.j.release.at",
               "bodies.b.cg[0]"]
    design = _design([{"target": t, "distribution": "uniform", "low": 0, "high": 1} for t in targets],
                     method="lhs", samples=10**7)
    tracemalloc.start()
    try:
        x = design.inputs(np.arange(5_000_000, 5_001_000))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(x["bodies.b.mass"]) == 1000
    assert peak < 20e6          # 1000 x 16 draws and their temporaries: a few MB; the table was 640 MB


@pytest.mark.parametrize("change, where, message", [
    (lambda d: d["correlations"].extend([{"targets": ["bodies.b.mass", "bodies.a.mass"], "rho": 0.9},
                                         {"targets": ["bodies.b.mass", "forces.kick.preload"], "rho": 0.9},
                                         {"targets": ["bodies.a.mass", "forces.kick.preload"], "rho": -0.9}]),
     "correlations", "not positive definite"),
    (lambda d: d["correlations"].append({"targets": ["bodies.b.mass", "bodies.a.mass"], "rho": 1.0}),
     "correlations[0].rho", "|rho| must be < 1"),
    (lambda d: d["dispersions"].append({"target": "bodies.b.geometry.base.count", "distribution": "normal",
                                        "sigma": 1}), "dispersions[3].target", "no scalar"),
])
def test_bad_correlations_are_rejected(change, where, message):
    doc = kickoff_campaign(dispersions=[{"target": t, "distribution": "normal", "sigma": 1.0}
                                        for t in ("bodies.b.mass", "bodies.a.mass", "forces.kick.preload")])
    doc["correlations"] = []
    change(doc)
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    assert any(p.path == where and message in p.message for p in err.value.problems), err.value.problems


def test_a_ring_count_cannot_be_dispersed():
    doc = kickoff_campaign(dispersions=[{"target": "bodies.b.geometry.ring.count", "distribution": "normal", "sigma": 1}])
    doc["bodies"][1]["geometry"].append({"name": "ring", "type": "ring", "center": [0, 0, 0], "axis": [1, 0, 0],
                                         "radius": 0.3, "count": 8})
    with pytest.raises(ScenarioError, match="structure"):
        validate(doc)


def test_bernoulli_draws_are_booleans():
    design = _design([{"target": "forces.kick.enabled", "distribution": "bernoulli", "p": 0.5}], samples=10)
    assert design.inputs(np.arange(10))["forces.kick.enabled"].dtype == bool
    assert isinstance(design.dispersions[0], Bernoulli)


def test_an_lhs_design_without_dispersions_gives_the_nominal():
    """No dimension to stratify: every sample is the nominal (the strata table once handled it; the
    per-dimension permutations must too)."""
    design = _design([], method="lhs", samples=10)
    assert design.inputs(np.arange(10)) == {}
