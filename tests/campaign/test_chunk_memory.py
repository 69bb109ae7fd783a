"""Chunks sized by memory (SPEC 16): a chunk of a scenario with large clearance rings is cut so
that it holds at most the memory budget, and the estimate behind the cut is an upper bound of
what a chunk really allocates (tracemalloc counts numpy's buffers)."""

import tracemalloc

import pytest

from campaign import driver
from campaign.chunk import Plan, run_chunk
from jettison import examples
from scenario.limits import chunk_rows, sample_bytes
from scenario.validation import load_document, validate
from tests.helpers import Counting

BUDGET = 32 * 2**20


def skirt(count: int, samples: int = 200, t_end: float = 0.2):
    doc = load_document(examples.path("stage_skirt.yaml"))
    doc["bodies"][1]["geometry"][0]["count"] = count
    doc["simulation"]["t_end"] = t_end
    doc["sampling"]["samples"] = samples
    return validate(doc)


@pytest.mark.parametrize("count", [16, 1024, 4096])
def test_a_chunk_holds_less_than_its_estimate(count):
    sc = skirt(count, samples=1100)
    rows = chunk_rows(sc, 1024, BUDGET)
    assert rows == min(1024, BUDGET // sample_bytes(sc))
    plan = Plan.of(sc)
    run_chunk(plan, 0, 2)                                # compiled kernel, imports: not the chunk's
    tracemalloc.start()
    try:
        run_chunk(plan, 0, rows)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < rows * sample_bytes(sc) <= BUDGET


def test_a_campaign_of_large_rings_runs_in_chunks_cut_to_the_budget(tmp_path):
    sc = skirt(4096, samples=40, t_end=0.1)
    rows = chunk_rows(sc, 1024, BUDGET)
    assert 5 <= rows < 40                                # 600 B x 4097 points a sample: a dozen in 32 MiB
    runner = Counting()
    driver.run(sc, tmp_path, runner, chunk_size=1024, chunk_memory=BUDGET)
    assert runner.ranges == [(a, min(a + rows, 40)) for a in range(0, 40, rows)]
