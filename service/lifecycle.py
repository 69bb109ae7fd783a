"""The campaign lifecycle as a pure transition function: (status, event) -> (status, actions).

    queued  --start-->   running    Compute
    queued  --cancel-->  cancelled
    running --succeed--> succeeded  Release
    running --fail-->    failed     Release
    running --cancel-->  cancelled  Release
    running --requeue--> queued     (the service restarted under a running campaign)
    failed  --retry-->   queued     (the service restarted after a campaign failed on a full disk)

Finished states (succeeded, failed, cancelled) take no event, but for a failed campaign's
retry. Actions are typed instructions that the runner carries out once the transition is
committed (``service.runner.Runner.dispatch``, which raises ``TypeError`` on one it does not
know, as distributed's worker state machine does); this module does no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class Status(StrEnum):
    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"


class Event(StrEnum):
    start = "start"
    succeed = "succeed"
    fail = "fail"
    cancel = "cancel"
    requeue = "requeue"
    retry = "retry"


FINISHED = frozenset({Status.succeeded, Status.failed, Status.cancelled})


@dataclass(frozen=True)
class Action:
    """An instruction to the runner, for the campaign whose transition produced it."""


@dataclass(frozen=True)
class Compute(Action):
    """Start computing the campaign's chunks (it now holds one of the runner's slots)."""


@dataclass(frozen=True)
class Release(Action):
    """The campaign holds no more work: drop its outstanding chunks and free its slot."""


_TABLE: dict[tuple[Status, Event], tuple[Status, tuple[Action, ...]]] = {
    (Status.queued, Event.start): (Status.running, (Compute(),)),
    (Status.queued, Event.cancel): (Status.cancelled, ()),
    (Status.running, Event.succeed): (Status.succeeded, (Release(),)),
    (Status.running, Event.fail): (Status.failed, (Release(),)),
    (Status.running, Event.cancel): (Status.cancelled, (Release(),)),
    (Status.running, Event.requeue): (Status.queued, ()),
    (Status.failed, Event.retry): (Status.queued, ()),
}


class InvalidTransition(Exception):
    """An event the campaign's current status does not accept."""

    def __init__(self, status: Status, event: Event):
        super().__init__(f"a {status} campaign cannot {event}")
        self.status, self.event = status, event


def transition(status: Status | str, event: Event | str) -> tuple[Status, tuple[Action, ...]]:
    """The next status and the actions the runner must take, or :class:`InvalidTransition`."""
    status, event = Status(status), Event(event)
    try:
        return _TABLE[(status, event)]
    except KeyError:
        raise InvalidTransition(status, event) from None
