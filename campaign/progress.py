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
    started: float = field(default_factory=time.monotonic)
    level: int | None = None           # subset simulation: the level being sampled
    threshold: float | None = None     # and the clearance_min its samples stay below (m)

    @property
    def rate(self) -> float:
        return self.done / max(time.monotonic() - self.started, 1e-9)
