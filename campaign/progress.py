"""The counts a running campaign reports after every chunk (light: the CLI's client commands use it)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Progress:
    """Samples planned, finished and failed so far. The rate is the watcher's to measure (the
    terminal's bar times what it sees), as a campaign may be watched from anywhere mid-run."""

    total: int
    done: int = 0
    failed: int = 0
    found: int = 0                     # of ``done``: samples found on disk (a resumed campaign)
    level: int | None = None           # subset simulation: the level being sampled
    threshold: float | None = None     # and the clearance_min its samples stay below (m)
