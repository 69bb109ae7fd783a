"""The campaign lifecycle as a pure transition function: (status, event) -> (status, actions).

    queued  --start-->   running    actions: submit
    queued  --cancel-->  cancelled
    running --succeed--> succeeded  actions: finalise
    running --fail-->    failed
    running --cancel-->  cancelled  actions: release
    running --requeue--> queued     (the service restarted under a running campaign)

Finished states (succeeded, failed, cancelled) take no event. The runner does the I/O the
actions name; this module does none.
"""

from __future__ import annotations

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


FINISHED = frozenset({Status.succeeded, Status.failed, Status.cancelled})

_TABLE: dict[tuple[Status, Event], tuple[Status, tuple[str, ...]]] = {
    (Status.queued, Event.start): (Status.running, ("submit",)),
    (Status.queued, Event.cancel): (Status.cancelled, ()),
    (Status.running, Event.succeed): (Status.succeeded, ("finalise",)),
    (Status.running, Event.fail): (Status.failed, ()),
    (Status.running, Event.cancel): (Status.cancelled, ("release",)),
    (Status.running, Event.requeue): (Status.queued, ()),
}


class InvalidTransition(Exception):
    """An event the campaign's current status does not accept."""

    def __init__(self, status: Status, event: Event):
        super().__init__(f"a {status} campaign cannot {event}")
        self.status, self.event = status, event


def transition(status: Status | str, event: Event | str) -> tuple[Status, tuple[str, ...]]:
    """The next status and the actions the runner must take, or :class:`InvalidTransition`."""
    status, event = Status(status), Event(event)
    try:
        return _TABLE[(status, event)]
    except KeyError:
        raise InvalidTransition(status, event) from None
