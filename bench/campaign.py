"""Campaign layer overhead: `jettison run` on local dask workers against the core in one process.

    python bench/campaign.py [--samples 100000] [--small 10000] [--chunk-size 1024] [--workers 2]

Scenario: examples/stage_skirt.yaml with its dispersions. In one run it measures

1. the core alone: ``simulate`` on one dispersed batch of ``chunk-size`` samples in this process
   (parameters compiled beforehand), samples per second;
2. the whole campaign (sampling, screening, compilation, simulation, chunk files, final tables,
   statistics, histories) on ``workers`` local single-threaded worker processes, for ``small``
   and ``samples`` samples, samples per second from the first task to the last table;

and prints the campaign's rate per worker as a fraction of the core's rate (target >= 0.85), with
the peak resident memory of this process and of each worker for both sizes (flat in N: chunks go
to disk as they finish and the final tables are streamed).
"""

from __future__ import annotations

import argparse
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from campaign import driver
from campaign.sampling import Design
from core.simulate import simulate
from jettison import examples
from jettison.cli import with_sampling
from scenario.compile import compile_scenario
from scenario.validation import load
from workers.cluster import Executor, connect


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def core_rate(sc, batch: int) -> float:
    ids = np.arange(1, batch + 1)
    sc = with_sampling(sc, batch + 1, None)
    model, params = compile_scenario(sc, Design.of(sc).inputs(ids), batch)
    t = time.perf_counter()
    simulate(model, params)
    return batch / (time.perf_counter() - t)


def campaign_rate(sc, client, chunk_size: int) -> tuple[float, list[float]]:
    out = Path(tempfile.mkdtemp(prefix="jettison-bench-"))
    try:
        client.run(lambda: None)                      # workers up and importing before the clock
        t = time.perf_counter()
        driver.run(sc, out, Executor(client), chunk_size=chunk_size)
        rate = sc.sampling.samples / (time.perf_counter() - t)
        mem = list(client.run(lambda: __import__("resource").getrusage(0).ru_maxrss / 1024.0).values())
        return rate, mem
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--small", type=int, default=10_000)
    ap.add_argument("--chunk-size", type=int, default=1024)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    base = load(examples.path("stage_skirt.yaml"))

    core_rate(base, 64)                               # warm-up: imports, caches
    core = core_rate(base, args.chunk_size)
    print(f"core, one process, B={args.chunk_size}: {core:.1f} samples/s")
    rows = []
    for n in (args.small, args.samples):
        sc = with_sampling(base, n, None)
        with connect(n_workers=args.workers) as client:
            rate, mem = campaign_rate(sc, client, args.chunk_size)
        per_worker = rate / args.workers
        rows.append((n, rate, per_worker, per_worker / core, peak_mib(), max(mem)))
        print(f"campaign N={n}: {rate:.1f} samples/s on {args.workers} workers = {per_worker:.1f} per worker"
              f" = {per_worker / core:.2f} of the core; peak RSS driver {peak_mib():.0f} MiB,"
              f" worker {max(mem):.0f} MiB")
    (n1, *_, w1), (n2, *_, w2) = rows
    print(f"worker peak memory ratio N={n2} / N={n1}: {w2 / w1:.2f} (flat = 1)")


if __name__ == "__main__":
    main()
