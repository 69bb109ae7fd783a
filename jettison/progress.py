"""A terminal progress bar for campaigns: samples done, failed, rate and time to go."""

from __future__ import annotations

import sys
from typing import TextIO

from campaign.progress import Progress


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class Bar:
    """Redraws one line on a terminal; elsewhere prints a line at most every tenth of the run."""

    def __init__(self, stream: TextIO | None = None, width: int = 30):
        self.stream, self.width = stream or sys.stderr, width
        self.tty = self.stream.isatty()
        self._shown = -1

    def __call__(self, p: Progress) -> None:
        frac = p.done / p.total if p.total else 1.0
        if not self.tty and int(frac * 10) == self._shown and p.done < p.total:
            return
        self._shown = int(frac * 10)
        fill = int(frac * self.width)
        rate = p.rate
        eta = (p.total - p.done) / rate if rate > 0 else float("inf")
        level = "" if p.level is None else (f"level {p.level}" + (
            f" (clearance_min <= {p.threshold:.4g} m)" if p.threshold is not None else "") + ", ")
        text = (f"[{'#' * fill}{'.' * (self.width - fill)}] {level}{p.done}/{p.total} samples, {p.failed} failed, "
                f"{rate:.1f}/s, ETA {_clock(eta) if eta != float('inf') else '?'}")
        self.stream.write(("\r" + text) if self.tty else text + "\n")
        if self.tty and p.done >= p.total:
            self.stream.write("\n")
        self.stream.flush()
