"""Jobs run out of the API process (``service.offload``): in another process, their errors and
deaths reported, and killed on stop so that a SIGTERM never waits for one."""

import errno
import os
import threading
import time

import pytest

from service.offload import Offload, OffloadError


def fail_with_enospc() -> None:
    raise OSError(errno.ENOSPC, "No space left on device")


def sleep_long() -> None:
    time.sleep(120)


def test_a_job_runs_in_another_process_and_returns_its_value():
    off = Offload(jobs=1)
    assert off.run(os.getpid) != os.getpid()
    assert off.run("os.path:join", "a", "b") == os.path.join("a", "b")    # a named function, imported there


def test_a_jobs_error_comes_back_with_its_type_and_errno():
    """The runner tells a full disk from a scenario's fault by the error's errno."""
    with pytest.raises(OSError) as info:
        Offload().run(fail_with_enospc)
    assert info.value.errno == errno.ENOSPC


def test_a_job_whose_process_dies_raises_offload_error():
    with pytest.raises(OffloadError, match="_exit died in its process .exit code 7."):
        Offload().run(os._exit, 7)


def test_stop_kills_a_running_job_at_once_and_refuses_new_ones():
    off = Offload()
    raised = []

    def call():
        try:
            off.run(sleep_long)
        except OffloadError as exc:
            raised.append(exc)

    t = threading.Thread(target=call)
    t.start()
    time.sleep(1.0)
    t0 = time.monotonic()
    off.stop()
    t.join(10)
    assert not t.is_alive() and raised and time.monotonic() - t0 < 2
    with pytest.raises(OffloadError, match="stopping"):
        off.run(os.getpid)
