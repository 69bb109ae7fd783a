"""What a terminal shows while work runs: a campaign's progress bar, and a spinner for one long step."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

from campaign.progress import Progress


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class Bar:
    """Redraws one line on a terminal; elsewhere prints a line at most every tenth of the run.

    The rate is the bar's own: samples finished since the bar first saw the campaign, over the
    time since. So a resumed campaign (its chunks found on disk) or one watched on a server from
    halfway (``submit --wait``, ``status --watch``) shows the rate of this run, not a sum of
    past work over a few seconds. A resume is said once: ``resumed: N of M samples already done``.
    """

    def __init__(self, stream: TextIO | None = None, width: int = 30):
        self.stream, self.width = stream or sys.stderr, width
        self.tty = self.stream.isatty()
        self._shown = -1
        self._first: tuple[float, int] | None = None     # (time, done) of the first observation

    def rate(self, p: Progress) -> float | None:
        """Samples per second since the first observation; None before any time has passed."""
        now = time.monotonic()
        if self._first is None:
            self._first = (now, p.done)
            return None
        t0, d0 = self._first
        return (p.done - d0) / (now - t0) if now > t0 else None

    def __call__(self, p: Progress) -> None:
        first = self._first is None
        rate = self.rate(p)
        if first and p.found:
            self.stream.write(f"resumed: {p.found} of {p.total} samples already done\n")
        frac = p.done / p.total if p.total else 1.0
        if not self.tty and int(frac * 10) == self._shown and p.done < p.total:
            return
        self._shown = int(frac * 10)
        fill = int(frac * self.width)
        eta = (p.total - p.done) / rate if rate else None
        level = "" if p.level is None else (f"level {p.level}" + (
            f" (clearance_min <= {p.threshold:.4g} m)" if p.threshold is not None else "") + ", ")
        speed = "?" if rate is None else f"{rate:.1f}"
        text = (f"[{'#' * fill}{'.' * (self.width - fill)}] {level}{p.done}/{p.total} samples, {p.failed} failed, "
                f"{speed}/s, ETA {_clock(eta) if eta is not None else '?'}")
        self.stream.write(("\r" + text) if self.tty else text + "\n")
        if self.tty and p.done >= p.total:
            self.stream.write("\n")
        self.stream.flush()


@contextmanager
def spinner(text: str, stream: TextIO | None = None, every: float = 0.5) -> Iterator[None]:
    """Say ``text`` and, on a terminal, the seconds elapsed beside it until the block ends; then
    ``text ... done in N s``. Elsewhere (a log, CI) the first and the last line only."""
    stream = stream or sys.stderr
    tty = stream.isatty()
    start = time.monotonic()
    stop = threading.Event()
    marks = "|/-\\"

    def turn() -> None:
        k = 0
        while not stop.wait(every):
            k += 1
            stream.write(f"\r{text} {marks[k % 4]} {time.monotonic() - start:.0f} s")
            stream.flush()

    stream.write(f"{text} ..." + ("" if tty else "\n"))
    stream.flush()
    thread = threading.Thread(target=turn, daemon=True) if tty else None
    if thread:
        thread.start()
    try:
        yield
    finally:
        stop.set()
        if thread:
            thread.join()
        stream.write(("\r" if tty else "") + f"{text} ... done in {time.monotonic() - start:.0f} s\n")
        stream.flush()
