"""Statistics against scipy.stats: quantiles, Clopper-Pearson, Spearman."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from campaign.statistics import QUANTILES, abs_ranks, clopper_pearson, describe, ranks, standardised


def test_describe_matches_scipy_quantiles_and_moments():
    x = np.random.default_rng(0).gamma(2.0, size=3001)
    x[::97] = np.nan                                        # non-finite entries are left out
    d = describe(x)
    v = x[np.isfinite(x)]
    ref = stats.mstats.mquantiles(v, list(QUANTILES.values()), alphap=1, betap=1)   # Hyndman-Fan type 7
    np.testing.assert_allclose([d[k] for k in QUANTILES], ref, rtol=1e-12)
    assert d["n"] == len(v)
    assert d["mean"] == pytest.approx(np.mean(v), rel=1e-12)
    assert d["std"] == pytest.approx(stats.tstd(v), rel=1e-12)
    assert (d["min"], d["max"]) == (v.min(), v.max())


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 5000), frac=st.floats(0, 1))
def test_clopper_pearson_equals_binomtest_exact_interval(n, frac):
    k = int(round(frac * n))
    lo, hi = clopper_pearson(k, n)
    ref = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    assert float(lo) == pytest.approx(ref.low, abs=1e-12)
    assert float(hi) == pytest.approx(ref.high, abs=1e-12)


def test_clopper_pearson_with_no_events_is_the_rule_of_three():
    """k = 0: the upper bound solves (1 - p)^n = 0.025, about 3.69 / n for large n."""
    lo, hi = clopper_pearson(0, 10000)
    assert float(lo) == 0.0
    assert float(hi) == pytest.approx(1 - 0.025 ** (1 / 10000), rel=1e-10)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(-5, 5), st.floats(-10, 10)), min_size=3, max_size=200))
def test_spearman_matches_scipy_with_ties(pairs):
    x, y = np.array(pairs, float).T
    ref = stats.spearmanr(x, y).statistic if np.ptp(x) > 0 and np.ptp(y) > 0 else np.nan
    got = np.dot(standardised(ranks(x)), standardised(ranks(y)))     # as campaign.assemble.sensitivity
    if np.isnan(ref):
        assert np.isnan(got)
    else:
        assert got == pytest.approx(ref, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(-3, 3) | st.floats(-10, 10) | st.just(float("nan")), min_size=0, max_size=300))
def test_ranks_are_scipys_average_ranks(values):
    """The unstable-sort ranks against scipy.stats.rankdata: ties share their mean rank, a nan
    makes them all nan (rankdata's nan_policy 'propagate')."""
    x = np.array(values, float)
    np.testing.assert_array_equal(ranks(x), stats.rankdata(x))


@pytest.mark.parametrize("tied", [False, True])
def test_ranks_of_a_large_sample_with_and_without_ties(tied):
    """Both branches of ``ranks`` at a campaign's size: distinct values (ranks are the inverse
    permutation of the sort) and the same values with one tie added."""
    x = np.random.default_rng(3).normal(size=20_000)
    if tied:
        x[7] = x[11]
    np.testing.assert_array_equal(ranks(x), stats.rankdata(x))


def test_abs_ranks_order_by_magnitude_with_nan_last():
    assert abs_ranks(np.array([0.1, -0.9, np.nan, 0.5])).tolist() == [3, 1, 4, 2]


def test_columns_are_read_in_groups_that_fit_the_budget(tmp_path, monkeypatch):
    """``assemble._columns`` gives every column, in the order asked, whatever the group size; a
    budget of one column's bytes reads them one at a time, a large one in one read."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from campaign import assemble

    rng = np.random.default_rng(3)
    data = {f"m{k}": rng.normal(size=10) for k in range(5)}
    path = tmp_path / "t.parquet"
    pq.write_table(pa.table(data), path)
    names = ["m3", "m0", "m4", "m1", "m2"]
    reads = []
    real = pq.read_table
    monkeypatch.setattr(assemble.pq, "read_table", lambda *a, **k: reads.append(k["columns"]) or real(*a, **k))
    for budget, groups in ((80, 5), (160, 3), (10**9, 1)):
        reads.clear()
        got = list(assemble._columns(path, names, budget))
        assert [n for n, _ in got] == names and len(reads) == groups
        for n, v in got:
            np.testing.assert_array_equal(v, data[n])
