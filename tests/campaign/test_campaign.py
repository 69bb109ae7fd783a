"""Campaigns end to end on a real dask cluster: a closed-form answer, determinism, resume, outputs."""

import json

import duckdb
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from scipy import stats

from campaign import driver
from campaign.folder import TABLES
from scenario.validation import validate
from tests.helpers import kickoff_campaign
from workers.cluster import Executor, connect


def run(doc, out, client, chunk_size=100, **kw):
    return driver.run(validate(doc), out, Executor(client), chunk_size=chunk_size, **kw)


@pytest.fixture(scope="module")
def known(tmp_path_factory, client):
    out = tmp_path_factory.mktemp("known")
    head = run(kickoff_campaign(samples=600, p_fail=0.1), out, client, chunk_size=128)
    return out, head


def test_recontact_happens_exactly_when_the_spring_fails(known):
    out, head = known
    inputs = pd.read_parquet(out / "inputs.parquet")
    samples = pd.read_parquet(out / "samples.parquet")
    assert (samples["status"] == "ok").all()
    failed_spring = ~inputs["forces.kick.enabled"]
    assert (samples["recontact"] == failed_spring).all()
    probs = pd.read_parquet(out / "probabilities.parquet").set_index("event")
    k = int(failed_spring.sum())
    assert probs.loc["recontact", "k"] == k and probs.loc["recontact", "n"] == 600
    ref = stats.binomtest(k, 600).proportion_ci(method="exact")
    assert probs.loc["recontact", "ci_low"] == pytest.approx(ref.low, abs=1e-12)
    assert probs.loc["recontact", "ci_high"] == pytest.approx(ref.high, abs=1e-12)
    assert probs.loc["recontact", "ci_low"] < 0.1 < probs.loc["recontact", "ci_high"]   # covers the true p
    assert probs.loc["overload.j", "k"] == 0
    assert head["recontact"]["k"] == k


def test_a_metric_equal_to_a_normal_input_shows_its_mean_sigma_and_a_spearman_of_one(known):
    """joint_release_time.j is the drawn release.at: N(0.02, 0.002) truncated at 3 sigma."""
    out, _ = known
    summ = pd.read_parquet(out / "summary.parquet").set_index("metric")
    inputs = pd.read_parquet(out / "inputs.parquet")
    row = summ.loc["joint_release_time.j"]
    x = inputs["joints.j.release.at"]
    assert row["unit"] == "s" and row["n"] == 600 and row["n_failed"] == 0
    assert row["mean"] == pytest.approx(x.mean(), abs=1e-12)
    assert row["std"] == pytest.approx(x.std(ddof=1), abs=1e-12)
    truncated = stats.truncnorm(-3, 3, loc=0.02, scale=0.002)
    assert row["mean"] == pytest.approx(0.02, abs=4 * truncated.std() / np.sqrt(600))
    assert row["std"] == pytest.approx(truncated.std(), rel=0.1)
    assert row["p50"] == pytest.approx(np.quantile(x, 0.5), abs=1e-12)
    sens = pd.read_parquet(out / "sensitivity.parquet")
    hit = sens[(sens.metric == "joint_release_time.j") & (sens.input == "joints.j.release.at")].iloc[0]
    assert hit["spearman"] == pytest.approx(1.0, abs=1e-12) and hit["abs_rank"] == 1
    assert stats.spearmanr(samples_col(out, "clearance_min"), x).statistic == pytest.approx(
        sens[(sens.metric == "clearance_min") & (sens.input == "joints.j.release.at")].spearman.iloc[0], abs=1e-12)


def samples_col(out, name):
    return pd.read_parquet(out / "samples.parquet", columns=[name])[name].to_numpy()


def test_tables_read_back_with_pyarrow_pandas_and_duckdb_with_units(known):
    out, _ = known
    for name in TABLES:
        path = out / f"{name}.parquet"
        schema = pq.read_schema(path)
        units = json.loads(schema.metadata[b"units"])
        assert set(units) == set(schema.names)
        assert all(f.metadata[b"unit"].decode() == units[f.name] for f in schema)
        meta = schema.metadata
        assert meta[b"campaign_id"] and meta[b"version"] and len(meta[b"scenario_sha256"]) == 64
        n_duck = duckdb.sql(f"select count(*) from read_parquet('{path}')").fetchall()[0][0]
        assert n_duck == len(pd.read_parquet(path)) == pq.read_metadata(path).num_rows
    s = pq.read_schema(out / "samples.parquet")
    assert s.field("clearance_min.gap").metadata[b"unit"] == b"m"
    assert s.field("joint_force_max.j").metadata[b"unit"] == b"N"
    assert s.field("relative_angle_end.j").metadata[b"unit"] == b"deg"
    assert pq.read_schema(out / "inputs.parquet").field("bodies.b.mass").metadata[b"unit"] == b"kg"
    assert str(s.field("recontact").type) == "bool"
    assert duckdb.sql(f"select sum(recontact::int) from read_parquet('{out / 'samples.parquet'}')").fetchall()[0][0] == \
        pd.read_parquet(out / "probabilities.parquet").set_index("event").loc["recontact", "k"]
    hist = pd.read_parquet(out / "histories.parquet")
    worst = pd.read_parquet(out / "samples.parquet").query("status == 'ok'").nsmallest(5, "clearance_min")["sample"]
    assert set(hist["sample"]) == {0, *worst}
    assert {"x", "qw", "p", "joint_force.j", "clearance.gap"} <= set(hist.columns)


def test_only_text_columns_are_dictionary_encoded(known):
    """campaign.parquet.dictionary_columns: statuses, errors and warnings get a dictionary, numbers
    are written plain (the per-column dictionary Parquet tries by default, then drops for floats
    that are all different, was most of a chunk file's write), in chunk files and final tables."""
    out, _ = known
    files = [out / "samples.parquet", out / "inputs.parquet", *sorted((out / "chunks").rglob("samples-*.parquet"))[:2]]
    assert len(files) == 4
    columns = {}
    for path in files:
        group = pq.ParquetFile(path).metadata.row_group(0)
        columns[path] = [group.column(i) for i in range(group.num_columns)]
        for col in columns[path]:
            dictionary = any("DICTIONARY" in e for e in col.encodings)
            text = col.physical_type == "BYTE_ARRAY"
            assert dictionary == text, f"{path.name}: {col.path_in_schema} {col.physical_type} {col.encodings}"
    assert {"status", "warnings.list.element"} <= {col.path_in_schema for col in columns[files[0]]}
    n_ok = duckdb.sql(f"select count(*) from read_parquet('{files[0]}') where status = 'ok'").fetchall()[0][0]
    assert n_ok == (pd.read_parquet(files[0])["status"] == "ok").sum()


def test_same_rows_whatever_the_chunk_size_and_worker_count(tmp_path, client):
    doc = kickoff_campaign(samples=5000, t_end=0.06)
    run(doc, tmp_path / "a", client, chunk_size=1000)
    with connect(n_workers=1) as one:
        run(doc, tmp_path / "b", one, chunk_size=4096)
    for t in ("inputs", "samples"):
        a, b = (pq.read_table(tmp_path / d / f"{t}.parquet") for d in "ab")
        assert a.num_rows == 5000 and a.equals(b)


def test_an_extended_campaign_keeps_its_first_rows(tmp_path, client):
    run(kickoff_campaign(samples=700, t_end=0.06), tmp_path / "n", client, chunk_size=256)
    run(kickoff_campaign(samples=1400, t_end=0.06), tmp_path / "2n", client, chunk_size=300)
    for t in ("inputs", "samples"):
        short = pq.read_table(tmp_path / "n" / f"{t}.parquet")
        long = pq.read_table(tmp_path / "2n" / f"{t}.parquet")
        assert long.num_rows == 1400 and long.slice(0, 700).equals(short)


class Counting(Executor):
    def __init__(self, client):
        super().__init__(client)
        self.ranges = []

    def chunks(self, plan, ranges):
        self.ranges.extend(ranges)
        return super().chunks(plan, ranges)


def test_a_resumed_campaign_computes_only_missing_chunks_and_gives_the_same_rows(tmp_path, client):
    doc = kickoff_campaign(samples=500, t_end=0.06)
    run(doc, tmp_path, client, chunk_size=100)
    first = pq.read_table(tmp_path / "samples.parquet")
    folder = next((tmp_path / "chunks").iterdir())
    for f in folder.glob("*-000000200-000000300.parquet"):
        f.unlink()                                     # a crash lost this chunk
    (tmp_path / "samples.parquet").unlink()
    runner = Counting(client)
    driver.run(validate(doc), tmp_path, runner, chunk_size=100)
    assert runner.ranges == [(200, 300)]
    assert pq.read_table(tmp_path / "samples.parquet").equals(first)


def test_early_stop_ends_on_the_first_prefix_narrow_enough(tmp_path, client):
    doc = kickoff_campaign(samples=3000, p_fail=0.1, t_end=0.3)
    head = run(doc, tmp_path, client, chunk_size=100, ci_width=0.12)
    samples = pd.read_parquet(tmp_path / "samples.parquet")
    n = len(samples)
    assert n < 3000 and n % 100 == 0
    rec = samples["recontact"].to_numpy(bool)
    widths = [np.diff(stats.binomtest(int(rec[:m].sum()), m).proportion_ci(method="exact"))[0] for m in (n - 100, n)]
    assert widths[1] < 0.12 <= widths[0]
    assert head["samples"] == n
    assert pq.read_schema(tmp_path / "samples.parquet").metadata[b"samples_planned"] == b"3000"


def test_samples_with_inadmissible_draws_fail_alone_with_the_field_named(tmp_path, client):
    doc = kickoff_campaign(samples=300, t_end=0.06, dispersions=[
        {"target": "bodies.b.mass", "distribution": "normal", "sigma": 200.0}])   # P(m <= 0) = 2.3 %
    run(doc, tmp_path, client, chunk_size=64)
    inputs = pd.read_parquet(tmp_path / "inputs.parquet")
    samples = pd.read_parquet(tmp_path / "samples.parquet")
    bad = inputs["bodies.b.mass"] <= 0
    assert bad.sum() > 0
    assert (samples["status"] == np.where(bad, "failed", "ok")).all()
    assert samples.loc[bad, "error"].str.startswith("bodies.b.mass: must be > 0").all()
    assert samples.loc[~bad, "error"].isna().all()
    assert samples.loc[bad, "clearance_min"].isna().all() and samples.loc[bad, "recontact"].isna().all()
    summ = pd.read_parquet(tmp_path / "summary.parquet").set_index("metric")
    assert summ.loc["clearance_min", "n_failed"] == bad.sum() and summ.loc["clearance_min", "n"] == (~bad).sum()


def test_histories_are_run_and_written_in_pieces_that_give_the_same_rows(tmp_path):
    """A piece budget below one sample's history runs the histories one sample at a time, each a
    row group of the file: the rows are those of the whole-at-once run (the engine's batch and
    single-sample paths agree to rounding), and only one piece is held at a time."""
    from campaign import parquet
    from campaign.chunk import Plan
    from campaign.compute import InProcess
    from scenario.limits import sample_history_bytes
    sc = validate(kickoff_campaign(samples=40, t_end=0.05))
    out = tmp_path / "c"
    driver.run(sc, out, InProcess(), chunk_size=20)
    whole = pd.read_parquet(out / "histories.parquet")
    ids = sorted(set(whole["sample"]))
    assert len(ids) == 1 + driver.WORST_HISTORIES
    pieces = list(driver._histories(Plan.of(sc), ids, None, InProcess(), piece_bytes=sample_history_bytes(sc) / 2))
    assert [sorted(set(p.column("sample").to_pylist())) for p in pieces] == [[i] for i in ids]
    parquet.write_pieces(tmp_path / "pieces.parquet", iter(pieces))
    assert pq.ParquetFile(tmp_path / "pieces.parquet").num_row_groups == len(ids)
    got = pd.read_parquet(tmp_path / "pieces.parquet")
    key = ["sample", "t", "body"]
    pd.testing.assert_frame_equal(got.sort_values(key).reset_index(drop=True),
                                  whole.sort_values(key).reset_index(drop=True), rtol=1e-12, atol=1e-12)


def test_pieces_without_rows_are_left_out_unless_every_piece_is_empty(tmp_path):
    import pyarrow as pa

    from campaign import parquet
    empty = pa.table({"sample": pa.array([], pa.int64())})
    rows = pa.table({"sample": pa.array([3, 4], pa.int64()), "t": pa.array([0.0, 0.1])})
    parquet.write_pieces(tmp_path / "a.parquet", iter([empty, rows, empty, rows]))
    assert pq.read_table(tmp_path / "a.parquet").column("sample").to_pylist() == [3, 4, 3, 4]
    parquet.write_pieces(tmp_path / "b.parquet", iter([empty, empty]))
    assert pq.read_table(tmp_path / "b.parquet").num_rows == 0
    with pytest.raises(ValueError, match="no table"):
        parquet.write_pieces(tmp_path / "c.parquet", iter([]))
