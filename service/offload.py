"""Work the API process must not do itself, in child processes: a campaign's statistics, reports.

Assembling the tables of a campaign with hundreds of bodies took minutes and gigabytes; done in
the API process it held the GIL (every request waited) and kept the memory. Each job here runs in
a process of its own, forked from a forkserver (a clean interpreter, not this threaded process),
and exits with its memory when it is done. :meth:`Offload.stop` kills the jobs in flight, so a
SIGTERM never waits for one; a job whose process dies raises :class:`OffloadError`.
"""

from __future__ import annotations

import importlib
import multiprocessing
import threading
from collections.abc import Callable
from typing import Any

# imported once by the forkserver, so a job's process starts with them loaded
PRELOAD = ["campaign.assemble", "campaign.driver", "campaign.report"]


def _name(fn: Callable | str) -> str:
    return fn.rpartition(":")[2] if isinstance(fn, str) else getattr(fn, "__name__", "job")


class OffloadError(RuntimeError):
    """A job's process died (killed, out of memory) or its error could not be sent back."""


def _resolve(fn: Callable | str) -> Callable:
    """``fn``, or the function a ``"module:function"`` name gives (imported in the child only)."""
    if not isinstance(fn, str):
        return fn
    module, _, name = fn.partition(":")
    return getattr(importlib.import_module(module), name)


def _child(conn, fn: Callable | str, args: tuple) -> None:
    try:
        fn = _resolve(fn)
        result: tuple[bool, Any] = (True, fn(*args))
    except BaseException as exc:       # noqa: BLE001 - every failure goes back to the caller
        result = (False, exc)
    try:
        conn.send(result)
    except Exception as exc:           # noqa: BLE001 - an unpicklable result or error
        conn.send((False, OffloadError(f"{type(exc).__name__}: {exc}")))
    conn.close()


class Offload:
    """``run(fn, *args)``: ``fn(*args)`` in a child process, at most ``jobs`` at once; ``fn`` may be
    a ``"module:function"`` name, so the caller need not import what only the child needs."""

    def __init__(self, jobs: int = 2):
        self._ctx = multiprocessing.get_context("forkserver")
        self._ctx.set_forkserver_preload(PRELOAD)
        self._slots = threading.BoundedSemaphore(jobs)
        self._running: set = set()
        self._lock = threading.Lock()
        self._stopped = False

    def run(self, fn: Callable | str, *args: Any) -> Any:
        with self._slots:
            if self._stopped:
                raise OffloadError("the service is stopping")
            parent, child = self._ctx.Pipe(duplex=False)
            proc = self._ctx.Process(target=_child, args=(child, fn, args), daemon=True,
                                     name=f"jettison-{_name(fn)}")
            with self._lock:
                proc.start()
                self._running.add(proc)
            child.close()
            try:
                ok, value = parent.recv()
            except EOFError:
                proc.join()
                raise OffloadError(f"{_name(fn)} died in its process "
                                   f"(exit code {proc.exitcode})") from None
            finally:
                parent.close()
                proc.join()
                with self._lock:
                    self._running.discard(proc)
        if not ok:
            raise value
        return value

    def __call__(self, fn: Callable, *args: Any) -> Any:
        return self.run(fn, *args)

    def stop(self) -> None:
        """Kill the jobs in flight (their callers get :class:`OffloadError`); refuse new ones."""
        self._stopped = True
        with self._lock:
            running = list(self._running)
        for proc in running:
            proc.kill()
