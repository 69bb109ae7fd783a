"""Damaged state (SPEC 16): a chunk file is trusted only while it matches the sha256 recorded with
it; one missing, truncated or altered at resume or at assembly is recomputed (its rows depend
only on its indices), never trusted and never a reason to fail the campaign."""

import pyarrow.parquet as pq
import pytest
from scipy.stats import norm

from campaign import driver, parquet
from campaign.compute import InProcess
from scenario.validation import validate
from tests.helpers import Counting, kickoff_campaign, sphere_gap


def flip(path, at=-200):
    data = bytearray(path.read_bytes())
    data[at] ^= 0xFF
    data[at + 1] ^= 0xFF
    path.write_bytes(bytes(data))


def truncate(path):
    path.write_bytes(path.read_bytes()[:-100])


@pytest.mark.parametrize("damage", [flip, truncate, lambda p: p.unlink(), lambda p: parquet.digest_file(p).unlink()],
                         ids=["flipped", "truncated", "missing", "no digest"])
def test_a_damaged_chunk_is_recomputed_at_resume_with_the_same_rows(tmp_path, damage):
    sc = validate(kickoff_campaign(samples=300, t_end=0.06))
    driver.run(sc, tmp_path, InProcess(), chunk_size=100)
    first = pq.read_table(tmp_path / "samples.parquet")
    chunk = next((tmp_path / "chunks").iterdir()) / "samples-000000100-000000200.parquet"
    assert parquet.intact(chunk)
    damage(chunk)
    assert not parquet.intact(chunk)
    runner = Counting()
    driver.run(sc, tmp_path, runner, chunk_size=100)
    assert runner.ranges == [(100, 200)]                     # that chunk, and only that one
    assert parquet.intact(chunk)
    assert pq.read_table(tmp_path / "samples.parquet").equals(first)


def test_a_chunk_damaged_after_it_was_written_is_recomputed_before_assembly(tmp_path):
    """Bytes flipped on disk between a chunk's write and the final tables (the first time only)."""
    sc = validate(kickoff_campaign(samples=300, t_end=0.06))
    clean = tmp_path / "clean"
    driver.run(sc, clean, InProcess(), chunk_size=100)
    out = tmp_path / "damaged"
    hit = []

    def on_chunk(a, b, n_ok, n_failed):
        if a == 200 and not hit:
            hit.append(a)
            flip(next((out / "chunks").iterdir()) / "samples-000000200-000000300.parquet")

    runner = Counting()
    driver.run(sc, out, runner, chunk_size=100, on_chunk=on_chunk)
    assert hit and runner.ranges == [(0, 100), (100, 200), (200, 300), (200, 300)]
    for t in ("inputs", "samples", "summary", "probabilities"):
        assert pq.read_table(out / f"{t}.parquet").equals(pq.read_table(clean / f"{t}.parquet")), t


def test_a_damaged_chain_chunk_of_subset_simulation_is_recomputed(tmp_path):
    sc = validate(sphere_gap(float(-norm.ppf(1e-3)), samples=200, seed=9))
    driver.run(sc, tmp_path, InProcess(), chunk_size=60)
    first = pq.read_table(tmp_path / "samples.parquet")
    folder = next((tmp_path / "chunks").iterdir())
    states = sorted(folder.glob("states-*.parquet"))[0]
    flip(states)
    runner = Counting()
    driver.run(sc, tmp_path, runner, chunk_size=60)
    start, stop = (int(x) for x in states.stem.split("-")[1:])
    assert len(runner.tasks) == 1 and runner.tasks[0].endswith(f"-{start}-{stop}") and runner.ranges == []
    assert pq.read_table(tmp_path / "samples.parquet").equals(first)
