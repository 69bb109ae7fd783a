"""The counts a running campaign reports after every chunk (light: the CLI's client commands use it)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field


@dataclass
class Progress:
    """Samples planned, finished and failed so far."""

    total: int
    done: int = 0
    failed: int = 0
    found: int = 0                     # of ``done``: samples found on disk (a resumed campaign)
    started: float = field(default_factory=time.monotonic)
    level: int | None = None           # subset simulation: the level being sampled
    threshold: float | None = None     # and the clearance_min its samples stay below (m)

    @property
    def rate(self) -> float:
        """Samples per second computed since ``started`` (those found on disk not counted)."""
        return (self.done - self.found) / max(time.monotonic() - self.started, 1e-9)
