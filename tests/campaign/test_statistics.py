"""Statistics against scipy.stats: quantiles, Clopper-Pearson, Spearman."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from campaign.statistics import QUANTILES, abs_ranks, clopper_pearson, describe, ranked, ranks, standardised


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
    assert describe(x, np.sort(v)) == d                     # the sorted entries, as the summary passes them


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
    np.testing.assert_array_equal(ranked(x)[1], np.sort(x))        # the sort they come from, nan last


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


@pytest.mark.parametrize("scope", [None, 150])
def test_summary_and_sensitivity_against_scipy_on_the_ok_rows(tmp_path, scope):
    """``assemble.summary_and_sensitivity`` on a samples file with failed rows, a metric nan on some
    rows (two metrics nan on the same rows share the inputs' ranks over the others), a constant
    metric and a tied one: each summary row against numpy's quantiles and moments of the ok, finite
    rows within ``scope``, each rho against scipy's spearmanr over the same rows."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from campaign import assemble

    rng = np.random.default_rng(5)
    n = 200
    x = {"a": rng.normal(size=n), "b": rng.uniform(size=n), "c": rng.integers(0, 4, n).astype(float)}
    gap = rng.uniform(size=n) < 0.2
    y = {"lin": 2 * x["a"] + 0.1 * rng.normal(size=n), "gap1": np.where(gap, np.nan, x["b"] ** 3),
         "gap2": np.where(gap, np.nan, -x["a"] + x["b"]), "flat": np.full(n, 1.5),
         "tied": np.round(x["a"] + x["c"], 0)}
    status = np.where(rng.uniform(size=n) < 0.1, "failed", "ok")
    units = {"lin": "m", "gap1": "N", "gap2": "s", "flat": "", "tied": "kg"}
    meta = {b"units": __import__("json").dumps(units).encode()}
    pq.write_table(pa.table({"sample": np.arange(n), **x}), tmp_path / "inputs.parquet")
    pq.write_table(pa.table({"sample": np.arange(n), "status": status, **y}).replace_schema_metadata(meta),
                   tmp_path / "samples.parquet")
    summ, sens = assemble.summary_and_sensitivity(tmp_path / "inputs.parquet", tmp_path / "samples.parquet", scope)
    ok = status == "ok"
    ok[slice(scope, None) if scope is not None else slice(0, 0)] = False
    assert summ["metric"] == list(y)
    for k, m in enumerate(y):
        v = y[m][ok & np.isfinite(y[m])]
        assert summ["n"][k] == len(v) and summ["n_failed"][k] == int(np.sum(status[:scope] != "ok"))
        assert summ["unit"][k] == units[m]
        np.testing.assert_array_equal([summ[q][k] for q in QUANTILES], np.quantile(v, list(QUANTILES.values())))
        assert summ["mean"][k] == pytest.approx(v.mean(), rel=1e-12)
        for t in x:
            row = next(i for i in range(len(sens["metric"])) if sens["metric"][i] == m and sens["input"][i] == t)
            keep = ok & np.isfinite(y[m])
            ref = stats.spearmanr(x[t][keep], y[m][keep]).statistic if np.ptp(y[m][keep]) > 0 else np.nan
            if np.isnan(ref):
                assert np.isnan(sens["spearman"][row])
            else:
                assert sens["spearman"][row] == pytest.approx(ref, abs=1e-12)


def test_chunk_files_are_joined_in_row_groups_of_the_budget(tmp_path):
    """``assemble.concatenate``: the rows of every part in order, the schema's metadata with the
    campaign's added, and consecutive parts joined into row groups of about the byte budget (a
    group closes once it holds the budget, so 3 parts of 1600 bytes make groups of 2 and 1 at a
    budget of 3000 bytes, one group each at 1 byte, one in all at 1 GB)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from campaign import assemble

    parts = []
    for k in range(3):
        t = pa.table({"sample": np.arange(100 * k, 100 * k + 100), "x": np.arange(100) * 0.5 + k})
        assert t.nbytes == 1600
        parts.append(tmp_path / f"p{k}.parquet")
        pq.write_table(t.replace_schema_metadata({b"units": b"{}"}), parts[-1])
    for budget, groups in ((3000, [200, 100]), (1, [100, 100, 100]), (2**30, [300])):
        target = assemble.concatenate(parts, tmp_path / "all.parquet", {"campaign": "c1"}, budget)
        meta = pq.read_metadata(target)
        assert [meta.row_group(g).num_rows for g in range(meta.num_row_groups)] == groups
        got = pq.read_table(target)
        np.testing.assert_array_equal(got.column("sample").to_numpy(), np.arange(300))
        assert got.schema.metadata[b"campaign"] == b"c1" and got.schema.metadata[b"units"] == b"{}"
