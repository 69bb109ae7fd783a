"""Shared fixtures: one real dask cluster (two single-threaded worker processes) for the session;
and, under pytest-xdist, a count of what ran against what was collected."""

import subprocess

import pytest

from tests.helpers import BIN, scheduler


class Ledger:
    """The controller's count under pytest-xdist: a run in which fewer tests reported than the
    workers collected fails. A scheduler that keys tests by node id (``--dist loadgroup``) ran one
    of schemathesis's ten same-named operations and passed green with 559 of 568."""

    def __init__(self) -> None:
        self.collected = 0
        self.reported = 0

    def pytest_xdist_node_collection_finished(self, node, ids) -> None:
        self.collected = max(self.collected, len(ids))

    def pytest_runtest_logreport(self, report) -> None:
        # one report per test: its call, or its setup when that failed or skipped
        if report.when == "call" or (report.when == "setup" and not report.passed):
            self.reported += 1

    @pytest.hookimpl(trylast=True)
    def pytest_sessionfinish(self, session, exitstatus) -> None:
        if exitstatus == 0 and self.reported < self.collected:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED
            session.config.pluginmanager.get_plugin("terminalreporter").write_line(
                f"only {self.reported} of the {self.collected} collected tests reported", red=True)


def pytest_configure(config) -> None:
    if config.pluginmanager.hasplugin("xdist") and not hasattr(config, "workerinput"):
        config.pluginmanager.register(Ledger(), "jettison-ledger")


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
                                           "--no-dashboard", "--name", f"w{i}", "--preload", "workers.preload"],
                                          stderr=subprocess.DEVNULL))
        from distributed import Client
        with Client(addr, timeout="60s") as c:
            c.wait_for_workers(2, timeout=60)
        yield addr, procs
    finally:
        for p in procs:
            p.kill()
            p.wait()
