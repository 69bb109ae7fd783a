"""The service under load (named service_load.py: a bench/service.py would shadow the `service`
package for every script in bench/): status and submit latency, and what the load costs a running campaign.

    python bench/service_load.py [--samples 6000] [--seconds 30] [--pollers 50] [--submitters 20]

Starts `dask scheduler`, two `dask worker`s and `jettison serve` on loopback (as the tests do).
Phase 1 runs a campaign of examples/stage_skirt.yaml with no clients. Phase 2 runs the same
campaign while `pollers` clients poll its status (each every `--poll-every` s) and `submitters`
clients submit small campaigns (each every `--submit-every` s, clients at random phases) for
`seconds`; the small ones
queue behind it (one campaign at a time) and are deleted afterwards. Prints p50/p99 latency per
route and the phase-2 campaign throughput as a fraction of phase 1's (target: status p99 under
100 ms, throughput kept >= 0.90).
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

import httpx
import numpy as np

from jettison import examples
from scenario.validation import load_document

BIN = Path(sys.executable).parent
TOKEN = "bench"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(data: Path, nice: int) -> tuple[list[subprocess.Popen], str]:
    sched = f"tcp://127.0.0.1:{free_port()}"
    procs = [subprocess.Popen([BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", sched.rsplit(":", 1)[1],
                               "--no-dashboard"], stderr=subprocess.DEVNULL)]
    for _ in range(2):
        procs.append(subprocess.Popen(["nice", "-n", str(nice), BIN / "dask", "worker", sched, "--nthreads", "1",
                                       "--no-dashboard"], stderr=subprocess.DEVNULL))
    port = free_port()
    env = {**os.environ, "JETTISON_DATA_DIR": str(data), "JETTISON_SCHEDULER": sched, "JETTISON_API_TOKEN": TOKEN,
           "JETTISON_CHUNK_SIZE": "512"}
    procs.append(subprocess.Popen([BIN / "jettison", "serve", "--port", str(port)], env=env, stderr=subprocess.DEVNULL))
    url = f"http://127.0.0.1:{port}"
    for _ in range(600):
        try:
            if httpx.get(url + "/healthz", timeout=1).json()["workers"] == 2:
                return procs, url
        except (httpx.TransportError, ValueError, KeyError):
            pass
        time.sleep(0.1)
    raise RuntimeError("service did not start")


def rate(st: dict) -> float:
    t0, t1 = (datetime.fromisoformat(st[k]) for k in ("started_at", "finished_at"))
    return st["progress"]["total"] / (t1 - t0).total_seconds()


async def wait(http: httpx.AsyncClient, cid: str) -> dict:
    while True:
        st = (await http.get(f"/campaigns/{cid}")).json()
        if st["status"] in ("succeeded", "failed", "cancelled"):
            return st
        await asyncio.sleep(0.5)


async def loop(http, method, path, every, until, lat, body=None, made=None, phase=0.0):
    await asyncio.sleep(phase)        # independent clients are not in lock-step
    while time.monotonic() < until:
        t = time.perf_counter()
        r = await (http.post(path, json=body) if method == "POST" else http.get(path))
        lat.append(time.perf_counter() - t)
        if made is not None and r.status_code == 202:
            made.append(r.json()["id"])
        await asyncio.sleep(max(0.0, every - (time.perf_counter() - t)))


async def run(args, url: str) -> None:
    doc = load_document(examples.path("stage_skirt.yaml"))
    doc["sampling"]["samples"] = args.samples
    small = load_document(examples.path("stage_skirt.yaml"))
    small["sampling"]["samples"] = 10
    limits = httpx.Limits(max_connections=args.pollers + args.submitters + 5)
    async with httpx.AsyncClient(base_url=url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=60,
                                 limits=limits) as http:
        await wait(http, (await http.post("/campaigns", json=small)).json()["id"])     # warm the workers up
        quiet = await wait(http, (await http.post("/campaigns", json=doc)).json()["id"])
        print(f"phase 1, no clients: {rate(quiet):.1f} samples/s")
        cid = (await http.post("/campaigns", json=doc)).json()["id"]
        while (await http.get(f"/campaigns/{cid}")).json()["status"] != "running":
            await asyncio.sleep(0.1)
        until = time.monotonic() + args.seconds
        status_lat: list[float] = []
        submit_lat: list[float] = []
        made: list[str] = []
        rng = np.random.default_rng(0)
        await asyncio.gather(
            *(loop(http, "GET", f"/campaigns/{cid}", args.poll_every, until, status_lat,
                   phase=rng.uniform(0, args.poll_every)) for _ in range(args.pollers)),
            *(loop(http, "POST", "/campaigns", args.submit_every, until, submit_lat, small, made,
                   phase=rng.uniform(0, args.submit_every)) for _ in range(args.submitters)))
        for m in made:
            await http.delete(f"/campaigns/{m}")
        busy = await wait(http, cid)
        for name, lat in (("GET /campaigns/{id}", status_lat), ("POST /campaigns", submit_lat)):
            ms = np.array(lat) * 1e3
            print(f"{name}: {len(ms)} requests, p50 {np.percentile(ms, 50):.1f} ms, p99 {np.percentile(ms, 99):.1f} ms")
        print(f"phase 2, with clients: {rate(busy):.1f} samples/s = {rate(busy) / rate(quiet):.2f} of phase 1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=6000)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--pollers", type=int, default=50)
    ap.add_argument("--submitters", type=int, default=20)
    ap.add_argument("--poll-every", type=float, default=0.5)
    ap.add_argument("--submit-every", type=float, default=1.0)
    ap.add_argument("--nice", type=int, default=0, help="niceness of the worker processes (they share the cores "
                    "with the service and the clients on one machine)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="jettison-bench-") as data:
        procs, url = start(Path(data), args.nice)
        try:
            asyncio.run(run(args, url))
        finally:
            for p in procs:
                p.kill()
                p.wait()


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench import record  # --markdown PATH: the results as a docs section
    record.run(main, "The service under load (bench/service_load.py)")
