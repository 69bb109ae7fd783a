"""Campaign layer overhead: `jettison run` on local dask workers against the core in one process.

    python bench/campaign.py [--samples 100000] [--small 10000] [--chunk-size 1024] [--workers 2]
                             [--rare-runs 20] [--only-rare] [--integrator dopri5 [--rtol 1e-8]]
                             [--baseline 3]

Scenario: examples/stage_skirt.yaml with its dispersions (rk4 at its 1 ms, or dopri5 at ``rtol``
with dt 0.05 s, the largest step while anything acts). In one run it measures

1. the core: ``simulate`` on one dispersed batch of ``chunk-size`` samples (parameters compiled
   beforehand), samples per second, in this process alone and in ``workers`` processes at once
   (the machine's rate per core when every core runs the kernel, as the campaign's workers do:
   two kernels on two cores share the memory system, ~10 % slower each here), and what a chunk
   costs outside the kernel (``outside_kernel_ms``);
2. the whole campaign (sampling, screening, compilation, simulation, chunk files, final tables,
   statistics, histories) on ``workers`` local single-threaded worker processes, for ``small``
   and ``samples`` samples, samples per second from the first task to the last table, the cluster
   started just before (its workers still importing and loading the kernel, ``workers.preload``);
   and the marginal rate, ``(samples - small) / (T(samples) - T(small))``, without the fixed costs;

and prints the campaign's rate per worker as a fraction of the core's rate with every core busy
(the targets: >= 0.75 at 10^4, >= 0.9 at 10^5). The machine's speed drifts by tens of
per cent within minutes here, so the core with every core busy is measured before, between and
after the two campaigns, and each campaign is set against the mean of the two measurements that
bracket it (the marginal rate against the mean of all three); the three are printed, so a run
whose machine changed speed under it shows as such. The same ratio is also printed as two
factors measured in CPU time, which the machine's speed of the moment (its stolen time, its other
processes) hardly moves: the share of the workers' CPU time that the kernel's work accounts for
(the samples over the kernel's rate per CPU second, measured with the same two kernels at once),
and the share of the cores' time the workers had, the rest going to this process (driver,
scheduler, nannies) or idle. With the peak resident memory of this
process and of each worker for both sizes (flat in N: chunks go to disk as they finish and the
final tables are streamed), and against the per-sample scipy loop of ``bench/engine.py``
(solve_ivp's DOP853 at rtol 1e-9 from event to event, the nominal sample, ``baseline`` times).

3. rare events: subset simulation (1000 samples per level, p0 = 0.1) of the closed-form scenario
   of ``tests.helpers.sphere_gap`` at P(recontact) = 1e-5, repeated over ``rare-runs`` seeds: the
   simulations it used and the coefficient of variation of its estimates, against the
   ``(1 - p) / (p cov^2)`` samples crude Monte Carlo needs for the same coefficient of variation.
"""

from __future__ import annotations

import sys
from pathlib import Path

# Run as a script, this file's folder is first on sys.path and the script's own name would
# shadow the `campaign` package: put the checkout's root there instead (it also holds `tests`).
sys.path[0] = str(Path(__file__).resolve().parents[1])

import argparse
import resource
import shutil
import tempfile
import time

import numpy as np
import pyarrow.parquet as pq

from campaign import driver
from campaign.sampling import Design
from core.simulate import simulate
from jettison import examples
from jettison.analysis import override
from scenario.compile import compile_scenario
from scenario.validation import load
from workers.cluster import Executor, connect


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def cpu_seconds() -> float:
    """User and system CPU time of this process, all its threads."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def core_rates(sc, batch: int) -> tuple[float, float]:
    """The kernel's samples per second of wall time and per second of this process's CPU time."""
    ids = np.arange(1, batch + 1)
    sc = override(sc, samples=batch + 1)
    model, params = compile_scenario(sc, Design.of(sc).inputs(ids), batch)
    t, c = time.perf_counter(), cpu_seconds()
    simulate(model, params)
    return batch / (time.perf_counter() - t), batch / (cpu_seconds() - c)


def core_rate(sc, batch: int) -> float:
    return core_rates(sc, batch)[0]


def outside_kernel_ms(sc, chunk_size: int, chunks: int = 6) -> float:
    """Milliseconds a chunk of ``chunk_size`` costs outside the kernel in one process, the least of
    ``chunks`` chunks: its inputs, screening, compilation, parameter rows and tables (a worker's
    part) and its two sealed files (the driver's). Unlike the ratios below this hardly moves with
    the machine's speed of the moment, so it is the figure to compare builds by."""
    import core.fused.indexing as indexing
    from campaign.chunk import Plan, run_chunk
    from campaign.parquet import write_sealed
    inside = [0.0]
    compiled = indexing.compiled

    def timed(*args):               # the kernel's compiled entry point, timed (core.fused.integrate calls it)
        kernel = compiled(*args)

        def call(*a):
            start = time.perf_counter()
            kernel(*a)
            inside[0] += time.perf_counter() - start
        return call
    plan = Plan.of(override(sc, samples=chunk_size * (chunks + 1)))
    out = Path(tempfile.mkdtemp(prefix="jettison-bench-"))
    indexing.compiled = timed
    try:
        best = np.inf
        for k in range(chunks + 1):
            inside[0] = 0.0
            start = time.perf_counter()
            chunk = run_chunk(plan, k * chunk_size, (k + 1) * chunk_size)
            write_sealed(out / "inputs.parquet", chunk.inputs)
            write_sealed(out / "samples.parquet", chunk.samples)
            if k:                   # the first one warms
                best = min(best, time.perf_counter() - start - inside[0])
        return 1e3 * best
    finally:
        indexing.compiled = compiled
        shutil.rmtree(out, ignore_errors=True)


def settings(integrator: str, rtol: float) -> dict:
    """The benches' ``simulation`` settings: rk4 at the scenario's 1 ms, or dopri5 at ``rtol`` (atol
    1e-3 of it) with dt 0.05 s, the largest step while anything acts."""
    return {} if integrator == "rk4" else {"integrator": "dopri5", "rtol": rtol, "atol": 1e-3 * rtol, "dt": 0.05}


def scenario(simulation: dict):
    """examples/stage_skirt.yaml with ``simulation`` settings over its own."""
    from scenario.validation import validate
    doc = load(examples.path("stage_skirt.yaml")).model_dump(mode="json", exclude_none=True)
    return validate({**doc, "simulation": {**doc["simulation"], **simulation}})


def _core_at(start: float, batch: int, simulation: dict) -> tuple[float, float]:
    base = scenario(simulation)
    core_rate(base, 64)
    time.sleep(max(0.0, start - time.time()))
    runs = [core_rates(base, batch) for _ in range(2)]
    return max(r[0] for r in runs), max(r[1] for r in runs)


def core_rate_all_cores(batch: int, processes: int, simulation: dict) -> tuple[float, float]:
    """Mean of ``processes`` processes' kernel rates, measured at the same time: per second of
    wall time, and per second of each process's CPU time (which a machine's stolen time and its
    other processes hardly move, unlike the first)."""
    import concurrent.futures as cf
    import multiprocessing as mp
    with cf.ProcessPoolExecutor(processes, mp_context=mp.get_context("spawn")) as pool:
        start = time.time() + 15.0          # all imported and warm by then
        rates = list(pool.map(_core_at, [start] * processes, [batch] * processes, [simulation] * processes))
    return float(np.mean([r[0] for r in rates])), float(np.mean([r[1] for r in rates]))


def scipy_loop_rate(samples: int) -> float:
    """Samples/s of ``bench/engine.py``'s per-sample solve_ivp driver on the nominal stage_skirt."""
    from bench.engine import solve_ivp_run
    model, params = compile_scenario(load(examples.path("stage_skirt.yaml")), batch=1)
    t = time.perf_counter()
    for _ in range(samples):
        solve_ivp_run(model, params, 1e-9)
    return samples / (time.perf_counter() - t)


def campaign_rate(sc, client, chunk_size: int) -> tuple[float, list[float], float, float]:
    """Wall time, the workers' peak RSS (MiB), and the CPU seconds of the workers (summed) and of
    this process (the driver, with the local cluster's scheduler and nannies) over the campaign."""
    out = Path(tempfile.mkdtemp(prefix="jettison-bench-"))
    try:
        client.run(lambda: None)                      # workers up (and warming) before the clock
        w0, c0 = sum(client.run(cpu_seconds).values()), cpu_seconds()
        t = time.perf_counter()
        driver.run(sc, out, Executor(client), chunk_size=chunk_size)
        elapsed = time.perf_counter() - t
        w1, c1 = sum(client.run(cpu_seconds).values()), cpu_seconds()
        mem = list(client.run(lambda: __import__("resource").getrusage(0).ru_maxrss / 1024.0).values())
        return elapsed, mem, w1 - w0, c1 - c0
    finally:
        shutil.rmtree(out, ignore_errors=True)


def subset_vs_crude(runs: int, p: float = 1e-5) -> None:
    from scipy.stats import norm

    from campaign.compute import InProcess
    from scenario.validation import validate
    from tests.helpers import sphere_gap
    estimates, sims = [], []
    t = time.perf_counter()
    for seed in range(runs):
        out = Path(tempfile.mkdtemp(prefix="jettison-bench-"))
        try:
            driver.run(validate(sphere_gap(-norm.ppf(p), seed=seed)), out, InProcess(), chunk_size=4096)
            r = next(x for x in pq.read_table(out / "probabilities.parquet").to_pylist() if x["event"] == "recontact")
        finally:
            shutil.rmtree(out, ignore_errors=True)
        estimates.append(r["p"])
        sims.append(r["n"])
    est = np.array(estimates)
    cov = est.std(ddof=1) / p
    crude = (1 - p) / (p * cov**2)
    print(f"subset simulation at p = {p:g} ({runs} seeds, {time.perf_counter() - t:.1f} s): mean estimate"
          f" {est.mean():.3g}, coefficient of variation {cov:.2f} (measured over the seeds), {np.mean(sims):.0f}"
          f" simulations per estimate; crude Monte Carlo needs {crude:.3g} samples for the same coefficient of"
          f" variation ({crude / np.mean(sims):.0f}x more), and {100 / p:.3g} for 0.1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--small", type=int, default=10_000)
    ap.add_argument("--chunk-size", type=int, default=1024)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rare-runs", type=int, default=20)
    ap.add_argument("--only-rare", action="store_true", help="only part 3, the rare-event comparison")
    ap.add_argument("--integrator", choices=("rk4", "dopri5"), default="rk4")
    ap.add_argument("--rtol", type=float, default=1e-8, help="dopri5's (atol is 1e-3 of it)")
    ap.add_argument("--baseline", type=int, default=3,
                    help="samples of the per-sample scipy loop (bench/engine.py's solve_ivp DOP853, rtol 1e-9); 0: skip")
    args = ap.parse_args()
    if args.only_rare:
        return subset_vs_crude(args.rare_runs)
    simulation = settings(args.integrator, args.rtol)
    base = scenario(simulation)
    print(f"stage_skirt, {args.integrator} {simulation}")
    core_rate(base, 64)                               # warm-up: imports, caches
    alone = core_rate(base, args.chunk_size)
    print(f"a chunk of {args.chunk_size} outside the kernel: {outside_kernel_ms(base, args.chunk_size):.1f} ms"
          f" (the kernel alone takes {1e3 * args.chunk_size / alone:.0f} ms for it)")
    first, first_cpu = core_rate_all_cores(args.chunk_size, args.workers, simulation)
    cores, cpus = [first], [first_cpu]
    print(f"core, B={args.chunk_size}: {alone:.1f} samples/s in one process alone, {cores[0]:.1f} per process"
          f" with {args.workers} at once (the baseline below, measured again after each campaign), {cpus[0]:.1f}"
          f" per CPU second")
    rows = []
    for n in (args.small, args.samples):
        sc = override(base, samples=n)
        with connect(n_workers=args.workers) as client:
            elapsed, mem, worker_cpu, driver_cpu = campaign_rate(sc, client, args.chunk_size)
        rate, cpu = core_rate_all_cores(args.chunk_size, args.workers, simulation)
        cores.append(rate)
        cpus.append(cpu)
        core = (cores[-2] + cores[-1]) / 2
        per_worker = n / elapsed / args.workers
        rows.append((n, elapsed, max(mem)))
        print(f"campaign N={n}: {elapsed:.2f} s, {n / elapsed:.1f} samples/s on {args.workers} workers ="
              f" {per_worker:.1f} per worker = {per_worker / core:.2f} of the core ({core:.1f}, the mean of"
              f" {cores[-2]:.1f} before and {cores[-1]:.1f} after); peak RSS driver {peak_mib():.0f} MiB,"
              f" worker {max(mem):.0f} MiB")
        # the ratio above, as two factors that the machine's speed of the moment hardly moves: the
        # share of the workers' CPU that was the kernel's work, and of the cores that was the workers'
        kernel_cpu = n / ((cpus[-2] + cpus[-1]) / 2)
        print(f"  CPU: workers {worker_cpu:.1f} s, of which the kernel's work {kernel_cpu / worker_cpu:.2f} (at its"
              f" {(cpus[-2] + cpus[-1]) / 2:.0f} samples per CPU second with {args.workers} at once); the"
              f" workers {worker_cpu / (elapsed * args.workers):.2f} of the cores' time, this process (driver,"
              f" scheduler, nannies) {driver_cpu:.1f} s = {driver_cpu / (elapsed * args.workers):.2f}")
    (n1, t1, w1), (n2, t2, w2) = rows
    marginal = (n2 - n1) / (t2 - t1) / args.workers
    core = float(np.mean(cores))
    print(f"marginal rate, N={n1} to {n2}: {marginal:.1f} per worker = {marginal / core:.2f} of the core ({core:.1f};"
          f" its three measurements spread {100 * (max(cores) - min(cores)) / core:.0f} % of it)")
    if args.baseline:
        loop = scipy_loop_rate(args.baseline)
        print(f"per-sample scipy loop (solve_ivp DOP853 rtol 1e-9, nominal, one process): {loop:.2f} samples/s;"
              f" the campaign at N={n2} per worker is {n2 / t2 / args.workers / loop:.0f}x it")
    print(f"worker peak memory ratio N={n2} / N={n1}: {w2 / w1:.2f} (flat = 1)")
    if args.rare_runs:
        subset_vs_crude(args.rare_runs)


if __name__ == "__main__":
    from bench import record  # --markdown PATH: the results as a docs section
    record.run(main, "Campaign layer against the core (bench/campaign.py)")
