"""The last chunks of a campaign run as smaller tasks, so that the workers finish together."""

import heapq

import pyarrow.parquet as pq
from hypothesis import given, settings
from hypothesis import strategies as st

from campaign import driver
from campaign.compute import SMALLEST_PIECE, InProcess, ranges, tail_pieces
from scenario.validation import validate
from tests.helpers import kickoff_campaign
from workers.cluster import Executor


def makespan(sizes: list[int], workers: int) -> int:
    """When the last of ``workers`` finishes, each taking the next task as it becomes free and
    simulating a sample per unit of time (the dask scheduler with one thread per worker)."""
    free = [0] * workers
    for s in sizes:
        heapq.heappush(free, heapq.heappop(free) + s)
    return max(free)


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 300_000), st.integers(1, 8192), st.integers(1, 32))
def test_pieces_partition_the_spans_and_the_workers_finish_within_two_small_pieces(samples, chunk_size, workers):
    spans = ranges(samples, chunk_size)
    cut = tail_pieces(spans, workers)
    smallest = max(SMALLEST_PIECE, -(-min(samples, chunk_size) // 16))     # of the largest span
    assert len(cut) == len(spans)
    for (a, b), parts in zip(spans, cut, strict=True):
        assert parts[0][0] == a and parts[-1][1] == b
        assert all(p[1] == q[0] for p, q in zip(parts[:-1], parts[1:], strict=True))    # consecutive, no gap
        assert all(y - x >= min(smallest, b - a) for x, y in parts)                 # none tiny
        assert workers > 1 or parts == [(a, b)]                                     # one worker: no need
    sizes = [y - x for parts in cut for x, y in parts]
    # the ideal is samples / workers; whole spans can end up to a whole span later (3 spans on 2
    # workers: one of them idles a span), the pieces within two of the smallest (measured worst
    # over 20,000 random draws: 1.84)
    assert makespan(sizes, workers) <= samples / workers + 2 * smallest


def test_three_chunks_on_two_workers_idle_one_of_them_for_a_chunk_whole_but_not_cut():
    spans = ranges(10_000, 4096)                       # 4096, 4096, 1808
    assert makespan([b - a for a, b in spans], 2) == 4096 + 1808
    cut = tail_pieces(spans, 2)
    assert makespan([y - x for parts in cut for x, y in parts], 2) <= 5000 + 2 * 256


def test_a_campaign_cut_into_pieces_gives_the_rows_and_chunk_files_of_whole_chunks(tmp_path, client):
    sc = validate(kickoff_campaign(samples=3000, t_end=0.06))
    assert any(len(parts) > 1 for parts in tail_pieces(ranges(3000, 1000), 2))     # cut here
    driver.run(sc, tmp_path / "whole", InProcess(), chunk_size=1000)
    driver.run(sc, tmp_path / "cut", Executor(client), chunk_size=1000)
    for t in ("inputs", "samples"):
        assert pq.read_table(tmp_path / "cut" / f"{t}.parquet").equals(pq.read_table(tmp_path / "whole" / f"{t}.parquet"))
    names = {d: sorted(p.name for p in (tmp_path / d / "chunks").glob("*/*.parquet")) for d in ("whole", "cut")}
    assert names["cut"] == names["whole"] and len(names["cut"]) == 2 * 3     # the resume keys are the spans
