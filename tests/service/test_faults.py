"""Faults of the machine, not of the campaign: told apart, retried, and seen by /healthz's probe
(issue: a killed statistics process, a read-only data folder, too many open files)."""

import contextlib
import errno
import os
import shutil
import signal
import sqlite3
import subprocess
import time

import pytest

from service.offload import OffloadError
from service.runner import OFFLOAD_TRIES, Runner, machine_fault
from service.settings import Settings
from service.store import Store, Unavailable


@pytest.mark.parametrize("exc, fault", [
    (OSError(errno.ENOSPC, "No space left on device"), "out of disk space"),
    (OSError(errno.EMFILE, "Too many open files"), "out of resources (files, processes or memory)"),
    (OSError(errno.ENFILE, "Too many open files in system"), "out of resources (files, processes or memory)"),
    (MemoryError(), "out of resources (files, processes or memory)"),
    (OSError(errno.EROFS, "Read-only file system"), "the data folder is not writable"),
    (OSError(errno.EACCES, "Permission denied"), "the data folder is not writable"),
    (OffloadError("tabulate died in its process (exit code -9)"), "its statistics process died"),
    (ValueError("a scenario's own fault"), None),
    (OSError(errno.ENOENT, "No such file or directory"), None),
])
def test_machine_faults_are_told_from_the_campaigns_own(exc, fault):
    assert machine_fault(exc) == fault
    wrapped = RuntimeError("writing a chunk failed")
    wrapped.__cause__ = exc                       # pyarrow and the driver wrap the OS's error
    assert machine_fault(wrapped) == fault


def test_sqlite_full_is_a_full_disk():
    exc = sqlite3.OperationalError("database or disk is full")
    exc.sqlite_errorcode = sqlite3.SQLITE_FULL
    assert machine_fault(exc) == "out of disk space"


def die_the_first_times(marker: str, deaths: int) -> int:
    """SIGKILL this process (as the OOM killer would) until it has died ``deaths`` times."""
    with open(marker, "a+") as f:
        f.seek(0)
        died = len(f.read())
        if died < deaths:
            f.write("x")
            f.flush()
            os.kill(os.getpid(), signal.SIGKILL)
    return died


def test_a_killed_statistics_process_is_run_again(tmp_path):
    runner = Runner(Store(tmp_path / "db.sqlite"), Settings(data_dir=tmp_path), client=None)
    try:
        assert runner._offload_retried(die_the_first_times, str(tmp_path / "once"), 1) == 1
        assert (tmp_path / "once").read_text() == "x"
        with pytest.raises(OffloadError, match="died in its process"):
            runner._offload_retried(die_the_first_times, str(tmp_path / "always"), 99)
        assert len((tmp_path / "always").read_text()) == OFFLOAD_TRIES      # tried so often, then given up
    finally:
        runner.offload.stop()


@contextlib.contextmanager
def read_only(folder):
    """``folder`` mounted read-only over itself (root can: a bind mount), put back at the end."""
    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("a read-only mount needs root")
    if subprocess.run(["mount", "--bind", str(folder), str(folder)], capture_output=True).returncode != 0:
        pytest.skip("bind mounts are not allowed here")
    try:
        subprocess.run(["mount", "-o", "remount,bind,ro", str(folder)], check=True, capture_output=True)
        yield
    finally:
        subprocess.run(["umount", str(folder)], check=True, capture_output=True)


def test_a_read_only_campaigns_folder_is_seen_and_refuses_new_campaigns(tmp_path):
    campaigns = tmp_path / "data" / "campaigns"
    campaigns.mkdir(parents=True)
    store = Store(tmp_path / "db.sqlite", campaigns=campaigns)
    assert store.problem() is None
    with read_only(tmp_path / "data"):
        time.sleep(1.05)                           # the probe's result is kept for a second
        why = store.problem()
        assert why and "cannot be written: Read-only file system" in why
        with pytest.raises(Unavailable, match="Read-only file system"):
            store.create("x", {"name": "x"}, "0" * 64, 10)
    time.sleep(1.05)
    assert store.problem() is None                 # writable again: healthy again
    store.close()
