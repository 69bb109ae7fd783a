"""Shared fixtures: one real dask cluster (two single-threaded worker processes) for the session."""

import subprocess
import time

import psutil
import pytest

from tests.helpers import BIN, free_port


@pytest.fixture(scope="session")
def client():
    from workers.cluster import connect
    with connect(n_workers=2) as c:
        yield c


def scheduler() -> tuple[str, subprocess.Popen]:
    """A `dask scheduler` process listening on a free loopback port: ``(address, process)``.

    Workers start only once it listens: a worker started beside it once bound the port picked
    for the scheduler (a worker listens on a random port), the scheduler exited, and the fixture's
    client waited on the worker for ever."""
    for _ in range(3):
        port = free_port()
        proc = subprocess.Popen([BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                 "--no-dashboard"], stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < deadline:
            try:
                mine = {c.laddr.port for c in psutil.Process(proc.pid).net_connections("tcp") if c.status == psutil.CONN_LISTEN}
            except psutil.Error:
                mine = set()
            if port in mine:
                return f"tcp://127.0.0.1:{port}", proc
            time.sleep(0.1)
        proc.kill()                   # it lost the port to another process, or never came up
        proc.wait()
    raise RuntimeError("no dask scheduler came up on a free port in 3 tries")


@pytest.fixture
def cluster():
    """A real `dask scheduler` and two `dask worker` processes (no nanny) on loopback: ``(address, processes)``."""
    addr, first = scheduler()
    procs = [first]
    try:
        for i in range(2):     # no nanny: killing the process kills the worker, nothing restarts it
            procs.append(subprocess.Popen([BIN / "dask", "worker", addr, "--nthreads", "1", "--no-nanny",
                                           "--no-dashboard", "--name", f"w{i}"], stderr=subprocess.DEVNULL))
        from distributed import Client
        with Client(addr, timeout="60s") as c:
            c.wait_for_workers(2, timeout=60)
        yield addr, procs
    finally:
        for p in procs:
            p.kill()
            p.wait()
