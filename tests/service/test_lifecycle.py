"""The campaign lifecycle (a pure function) and the store that applies it."""

import itertools

import pytest

from service.lifecycle import FINISHED, Action, Compute, Event, InvalidTransition, Release, Status, transition
from service.runner import Runner
from service.settings import Settings
from service.store import IdempotencyConflict, NotFound, Store

ALLOWED = {
    (Status.queued, Event.start): (Status.running, (Compute(),)),
    (Status.queued, Event.cancel): (Status.cancelled, ()),
    (Status.running, Event.succeed): (Status.succeeded, (Release(),)),
    (Status.running, Event.fail): (Status.failed, (Release(),)),
    (Status.running, Event.cancel): (Status.cancelled, (Release(),)),
    (Status.running, Event.requeue): (Status.queued, ()),
    (Status.failed, Event.retry): (Status.queued, ()),
}


@pytest.mark.parametrize("status,event", list(itertools.product(Status, Event)))
def test_every_pair_of_status_and_event(status, event):
    if (status, event) in ALLOWED:
        assert transition(status, event) == ALLOWED[(status, event)]
    else:
        with pytest.raises(InvalidTransition, match=f"a {status} campaign cannot {event}"):
            transition(status, event)


def test_finished_states_take_no_event_but_a_failed_campaigns_retry():
    for status, event in itertools.product(FINISHED, Event):
        if (status, event) == (Status.failed, Event.retry):
            continue
        with pytest.raises(InvalidTransition):
            transition(status, event)


def test_store_applies_the_lifecycle_and_survives_reopening(tmp_path):
    path = tmp_path / "db.sqlite"
    store = Store(path)
    c, new = store.create("x", {"name": "x"}, "sha1", 10, idempotency_key="key")
    assert new and c.status is Status.queued
    again, new = store.create("x", {"name": "x"}, "sha1", 10, idempotency_key="key")
    assert not new and again.id == c.id
    with pytest.raises(IdempotencyConflict):
        store.create("x", {"name": "y"}, "sha2", 10, idempotency_key="key")
    started, actions = store.apply(c.id, Event.start)
    assert started.status is Status.running and started.started_at and actions == (Compute(),)
    store.chunk_done(c.id, 0, 5, 4, 1)
    store.progress(c.id, 5, 1)
    store.close()

    store = Store(path)                               # a restart
    assert store.get(c.id).done == 5 and store.chunks(c.id) == [(0, 5, 4, 1)]
    assert [x.id for x in store.with_status(Status.running)] == [c.id]
    with pytest.raises(InvalidTransition):
        store.apply(c.id, Event.start)
    done, _ = store.apply(c.id, Event.succeed, headline={"p": 0.5})
    assert done.status is Status.succeeded and done.finished_at and done.headline == {"p": 0.5}
    with pytest.raises(NotFound):
        store.get("f" * 32)


def test_cancel_is_immediate_when_queued_and_requested_when_running(tmp_path):
    store = Store(tmp_path / "db.sqlite")
    a, _ = store.create("a", {}, "s", 1)
    b, _ = store.create("b", {}, "t", 1)
    assert store.cancel(a.id).status is Status.cancelled
    store.apply(b.id, Event.start)
    running = store.cancel(b.id)
    assert running.status is Status.running and running.cancel_requested
    with pytest.raises(InvalidTransition):
        store.cancel(a.id)


class _Chunks:
    """The one method of ``workers.cluster.Executor`` that Release calls, counted."""

    def __init__(self):
        self.cancelled = 0

    def stop(self):
        self.cancelled += 1


def test_runner_dispatches_every_action_the_lifecycle_returns_and_refuses_others(tmp_path):
    runner = Runner(Store(tmp_path / "db.sqlite"), Settings(data_dir=tmp_path), client=None)
    returned = {type(a) for _, actions in ALLOWED.values() for a in actions}
    assert returned == {Compute, Release}      # each has a case in Runner.dispatch, exercised below
    chunks = runner._active["c1"] = _Chunks()
    runner.dispatch("c1", Release())
    assert chunks.cancelled == 1 and "c1" not in runner._active
    runner.dispatch("c1", Release())           # released twice: nothing left to cancel
    assert chunks.cancelled == 1

    class Unknown(Action):
        pass

    with pytest.raises(TypeError, match=r"no handler for action .*Unknown\(\)"):
        runner.dispatch("c1", Unknown())
    runner._pool.shutdown()


def test_a_listing_reads_no_stored_request_but_knows_its_tables(tmp_path):
    """GET /campaigns lists from ``Store.list``: it must not parse the stored scenario documents
    (one of megabytes, a page of them on the event loop, once took the route to 436 ms), yet each
    item still knows whether its campaign has the sensitivity table (SQLite's json_extract)."""
    store = Store(tmp_path / "db.sqlite")
    big = {"name": "big", "description": "x" * 2_000_000}
    plain, _ = store.create("big", big, "s1", 1)
    sobol, _ = store.create("sobol", {"name": "sobol", "sensitivity": {"method": "saltelli", "base": 64}}, "s2", 1)
    items, total = store.list()
    assert total == 2 and [c.id for c in items] == [plain.id, sobol.id]
    assert all(c.request is None for c in items)
    assert [c.sensitivity for c in items] == [False, True]
    assert "sobol" in items[1].tables and "sobol" not in items[0].tables
    assert store.get(plain.id).request == big and store.get(sobol.id).tables == items[1].tables


def test_an_outcome_the_database_refused_is_recorded_at_the_next_pass_or_dropped_if_gone(tmp_path):
    """The runner keeps what the store refused (a full disk) and reports it (``problem``, which
    /healthz shows) until a dispatcher pass records it; one of a campaign the database no longer
    holds (a lost database) is dropped, not retried for ever."""
    store = Store(tmp_path / "db.sqlite")
    runner = Runner(store, Settings(data_dir=tmp_path), client=None)
    c, _ = store.create("x", {"name": "x"}, "sha1", 10)
    store.apply(c.id, Event.start)
    runner._unrecorded[c.id] = (Event.fail, {"error": "OSError: No space left on device"})
    runner._unrecorded["0" * 32] = (Event.fail, {"error": "lost"})
    assert c.id in runner.problem() and "could not be recorded" in runner.problem()
    runner._record_pending()
    assert runner.problem() is None
    got = store.get(c.id)
    assert got.status is Status.failed and got.error == "OSError: No space left on device"
