"""Shared fixtures: one real dask cluster (two single-threaded worker processes) for the session."""

import subprocess

import pytest

from tests.helpers import BIN, scheduler


@pytest.fixture(scope="session")
def client():
    from workers.cluster import connect
    with connect(n_workers=2) as c:
        yield c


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
