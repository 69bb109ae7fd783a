"""`jettison run` as a user runs it from a terminal: the whole command's wall time, its own start
and the local cluster's included, against the kernel's time for the same samples.

    python bench/command.py [--samples 10000] [--runs 3] [--chunk-size 4096] [--integrator dopri5 [--rtol 1e-8]]

Scenario: examples/stage_skirt.yaml with its dispersions, written with ``simulation`` set to dopri5
at ``rtol`` (dt 0.05 s) or rk4 at its 1 ms. Each run is a fresh ``python -m jettison.cli run`` process
(its imports, the scenario, the local cluster of one worker per core with their start and kernel
load, the chunks, the tables and statistics, the cluster's shutdown), timed from its start to its
exit; the runs alternate with measurements of the kernel alone on every core at once
(``bench/campaign.py``'s ``core_rate_all_cores``), and each run is set against the mean of the two
that bracket it (the machine drifts by tens of per cent here). It prints each run's seconds, the
seconds the kernel alone needs for the same samples on the same cores, and the rest: what the
command costs besides simulation, which at 10^4 samples is most of it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

# as in bench/campaign.py: the checkout's root first on sys.path, not this folder
sys.path[0] = str(Path(__file__).resolve().parents[1])
from bench.campaign import core_rate_all_cores, scenario, settings  # noqa: E402


def run_once(path: Path, samples: int, chunk_size: int, out: Path) -> float:
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "jettison.cli", "run", str(path), "-n", str(samples), "--chunk-size",
                    str(chunk_size), "--out", str(out)], check=True, capture_output=True, text=True)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=10000)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--chunk-size", type=int, default=4096)
    ap.add_argument("--integrator", choices=("rk4", "dopri5"), default="dopri5")
    ap.add_argument("--rtol", type=float, default=1e-8)
    args = ap.parse_args()
    simulation = settings(args.integrator, args.rtol)
    workers = os.cpu_count() or 1
    folder = Path(tempfile.mkdtemp())
    try:
        path = folder / "scenario.yaml"
        path.write_text(yaml.safe_dump(scenario(simulation).model_dump(mode="json", exclude_none=True)))
        run_once(path, 64, args.chunk_size, folder / "out")        # the kernel compiled or loaded once, untimed
        cores = [core_rate_all_cores(args.chunk_size, workers, simulation)[0]]      # samples/s per process
        walls = []
        for _ in range(args.runs):
            walls.append(run_once(path, args.samples, args.chunk_size, folder / "out"))
            cores.append(core_rate_all_cores(args.chunk_size, workers, simulation)[0])
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"stage_skirt, {args.integrator}{f' rtol {args.rtol:g}' if args.integrator == 'dopri5' else ''},"
          f" N = {args.samples}, {workers} workers; kernel per core with every core busy: "
          + ", ".join(f"{c:.0f}" for c in cores) + " samples/s")
    for i, wall in enumerate(walls):
        kernel = args.samples / (workers * 0.5 * (cores[i] + cores[i + 1]))
        print(f"run {i + 1}: {wall:.2f} s; the kernel alone {kernel:.2f} s; the rest {wall - kernel:.2f} s"
              f" ({(wall - kernel) / wall:.0%} of the command)")


if __name__ == "__main__":
    from bench import record  # --markdown PATH: the results as a docs section
    record.run(main, "jettison run from start to exit (bench/command.py)")
