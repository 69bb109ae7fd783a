"""``--markdown PATH``: a bench's results as a page section, with the command, the machine and the date.

The docs' performance page includes these files; rerunning a bench with ``--markdown`` rewrites its
own section, so the page always shows the last run's figures (their history is in git).
"""

from __future__ import annotations

import contextlib
import datetime
import io
import os
import platform
import sys
from collections.abc import Callable, Iterator
from pathlib import Path


class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self.streams = streams

    def write(self, text: str) -> int:
        for s in self.streams:
            s.write(text)
        return len(text)

    def flush(self) -> None:
        for s in self.streams:
            s.flush()


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


@contextlib.contextmanager
def recorded(path: str | None, title: str) -> Iterator[None]:
    """Print as usual; with ``path``, also write what was printed there as a markdown section."""
    if not path:
        yield
        return
    buffer = io.StringIO()
    with contextlib.redirect_stdout(_Tee(sys.stdout, buffer)):
        yield
    command = " ".join(["python", *sys.argv])
    text = (f"## {title}\n\n`{command}`, on {machine()}, {datetime.date.today().isoformat()}:\n\n"
            f"```text\n{buffer.getvalue().rstrip()}\n```\n")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(text)


def run(main: Callable[[], None], title: str) -> None:
    """Run a bench's ``main``, taking ``--markdown PATH`` off the command line for :func:`recorded`."""
    path = None
    if "--markdown" in sys.argv:
        k = sys.argv.index("--markdown")
        path = sys.argv[k + 1]
        del sys.argv[k:k + 2]
    with recorded(path, title):
        main()
