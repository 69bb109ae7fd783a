"""`jettison run` on a real dask scheduler and two worker processes on loopback, one of them killed."""

import os
import signal
import subprocess
import time

import pyarrow.parquet as pq
import pytest
import yaml

from campaign.chunk import Plan, run_chunk
from scenario.validation import validate
from tests.helpers import BIN, kickoff_campaign, scheduler


def jettison(*args, env=None):
    return subprocess.Popen([BIN / "jettison", *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, **(env or {})})


def test_campaign_on_a_real_scheduler_survives_the_loss_of_a_worker(tmp_path, cluster):
    addr, procs = cluster
    doc = kickoff_campaign(samples=400, t_end=0.1)
    path = tmp_path / "kickoff.yaml"
    path.write_text(yaml.safe_dump(doc))
    reference = run_chunk(Plan.of(validate(doc)), 0, 400).samples     # one process, one batch

    small = jettison("run", path, "-n", 80, "--chunk-size", 40, "--scheduler", addr, "--out", tmp_path / "small")
    out, err = small.communicate(timeout=300)
    assert small.returncode == 0, err
    assert "campaign 'test': 80 samples, 0 failed" in out
    assert pq.read_table(tmp_path / "small" / "samples.parquet").equals(reference.slice(0, 80))

    big = jettison("run", path, "--chunk-size", 40, "--out", tmp_path / "big", env={"JETTISON_SCHEDULER": addr})
    chunks = tmp_path / "big" / "chunks"
    deadline = time.monotonic() + 120
    while not list(chunks.glob("*/samples-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.05)
    at_kill = {p.name for p in chunks.glob("*/samples-*.parquet")}
    assert len(at_kill) < 10
    procs[1].send_signal(signal.SIGKILL)            # worker w0 dies with chunks in flight
    assert procs[1].wait(30) == -signal.SIGKILL     # the fault happened
    out, err = big.communicate(timeout=300)
    assert big.returncode == 0, err
    after = {p.name for p in chunks.glob("*/samples-*.parquet")}
    assert len(after) == 10 and at_kill < after     # the chunks missing at the kill were computed after it
    got = pq.read_table(tmp_path / "big" / "samples.parquet")
    assert got.num_rows == 400 and got.equals(reference)       # nothing lost, nothing duplicated


def _kernel_loaded() -> bool:
    from core.fused import stepper
    return bool(stepper.run.overloads)


def test_workers_load_the_kernel_as_they_join():
    """A fresh worker has the compiled kernel loaded before any task asks for it
    (``workers.cluster.Warm``): no chunk is submitted here, only the probe."""
    from workers.cluster import connect
    with connect(n_workers=1) as client:
        deadline = time.monotonic() + 120
        loaded = False
        while not loaded and time.monotonic() < deadline:
            loaded = all(client.run(_kernel_loaded).values())
            time.sleep(0.2)
        assert loaded


def _worker_state() -> tuple[bool, bool]:
    import sys
    return _kernel_loaded(), "pandas" in sys.modules


def test_a_worker_started_with_the_preload_prepares_itself_unasked():
    """The compose workers' ``--preload workers.preload``: a worker that no Jettison client has met
    (a plain dask client, no ``Warm`` plugin) loads the kernel, and keeps pandas out of pyarrow,
    which would import it on its first conversion (``campaign.parquet.without_pandas``)."""
    from pathlib import Path

    from distributed import Client
    addr, sched = scheduler()
    root = Path(__file__).resolve().parents[2]      # for the probe, a function of this module
    worker = subprocess.Popen([BIN / "dask", "worker", addr, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                               "--preload", "workers.preload"], stderr=subprocess.DEVNULL,
                              env={**os.environ, "PYTHONPATH": str(root)})
    try:
        with Client(addr, timeout="60s") as c:
            c.wait_for_workers(1, timeout=60)
            deadline = time.monotonic() + 120
            state = (False, False)
            while not state[0] and time.monotonic() < deadline:
                (state,) = c.run(_worker_state).values()
                time.sleep(0.2)
            assert state == (True, False)        # loaded; the warm-up chunk's tables made without pandas
    finally:
        for p in (worker, sched):
            p.kill()
            p.wait()


def test_without_pandas_leaves_pyarrow_working_and_pandas_importable():
    """In a fresh interpreter: pyarrow converts numpy arrays and lists with pandas never imported,
    and ``import pandas`` still works afterwards (the failing finder was removed)."""
    import sys
    from pathlib import Path
    code = ("import sys, numpy as np, pyarrow as pa\n"
            "from campaign.parquet import without_pandas\n"
            "assert without_pandas()\n"
            "t = pa.table({'x': np.arange(3.0), 's': ['ok', None, 'failed']})\n"
            "assert t.column('s').to_pylist() == ['ok', None, 'failed'] and 'pandas' not in sys.modules\n"
            "import pandas\n"
            "assert not without_pandas()\n"       # pandas imported now: nothing to do
            "print('ok')")
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(root)})
    assert out.stdout.strip() == "ok", out.stderr


def test_early_hands_over_the_client_and_its_errors():
    """``early`` connects in a thread while the caller goes on: the client it hands over runs
    tasks, is the same at every call, and is closed with its cluster when the block ends; a
    failure to connect is raised in the caller's thread."""
    from workers.cluster import early
    with early(n_workers=1) as client:
        c = client()
        assert c.submit(lambda x: x + 1, 1).result(timeout=60) == 2
        assert client() is c
    assert c.status == "closed"
    with pytest.raises(ValueError, match="notaprotocol"), early("notaprotocol://x:1") as client:
        client()


def test_local_workers_run_with_dask_housekeeping_quieted(client):
    """``workers.cluster.QUIET`` reaches the worker processes (an idle cluster took 11 % of a core)."""
    import dask.config

    from workers.cluster import QUIET
    seen = client.run(lambda: {k: dask.config.get(k) for k in QUIET})
    assert len(seen) == 2 and all(v == QUIET for v in seen.values())


def _faults_to_touch_a_freed_array() -> int:
    """Minor page faults to fill a 16 MB array again after one of that size was freed."""
    import resource

    import numpy as np
    np.ones(2 << 20).sum()                     # allocated, touched, freed
    before = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt     # this thread: the warm-up may run beside
    np.ones(2 << 20).sum()
    return resource.getrusage(resource.RUSAGE_THREAD).ru_minflt - before


def test_workers_reuse_freed_memory_without_page_faults(client):
    """A nanny's ``MALLOC_TRIM_THRESHOLD_`` had every large array mapped afresh: a 16 MB array
    freed and allocated again took 520 page faults in a plain process started with it (measured
    here as the counterfactual), and none on a worker, where ``Warm`` lets glibc reuse the pages."""
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    assert set(client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_")).values()) == {"65536"}   # the nanny's
    faults = client.run(_faults_to_touch_a_freed_array)
    assert len(faults) == 2 and all(f < 100 for f in faults.values()), faults
    code = "from tests.workers.test_cluster import _faults_to_touch_a_freed_array as f; print(f())"
    plain = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536", "PYTHONPATH": str(root)})
    assert int(plain.stdout) > 300


def _complain() -> int:
    import logging
    logging.getLogger("distributed.worker").error("Failed to communicate with scheduler during heartbeat.")
    return os.getpid()


def test_dask_messages_go_to_the_log_file_not_the_terminal(tmp_path, capfd):
    """A worker's error that dask recovers from (a failed heartbeat) is written to the run's log
    file, with the worker's pid, and not to the terminal (the workers' stderr is this process's)."""
    from workers.cluster import connect
    log = tmp_path / "jettison.log"
    with connect(n_workers=1, log_file=log) as client:
        pid = client.submit(_complain, pure=False).result()
        time.sleep(0.5)
    assert pid != os.getpid()
    text = log.read_text()
    assert f"pid {pid} distributed.worker ERROR: Failed to communicate with scheduler during heartbeat." in text
    assert "Failed to communicate" not in capfd.readouterr().err
    assert "JETTISON_LOG_FILE" not in os.environ          # the setting ends with the cluster
