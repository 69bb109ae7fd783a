"""The campaign database: an embedded SQLite file under the data directory.

It holds each campaign's request (the scenario document), its status and timings, its progress
and one row per finished chunk. The chunk files on disk are the data; these rows are what the
service reports and what it resumes from. Every status change goes through
:func:`service.lifecycle.transition`.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import uuid
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from service.lifecycle import FINISHED, Event, Status, transition

SCHEMA = """
create table if not exists campaigns (
    id text primary key,
    name text not null,
    status text not null,
    request text not null,
    request_sha256 text not null,
    idempotency_key text unique,
    total integer not null,
    done integer not null default 0,
    failed integer not null default 0,
    created_at text not null,
    started_at text,
    finished_at text,
    headline text,
    error text,
    cancel_requested integer not null default 0,
    deleted integer not null default 0
);
create table if not exists chunks (
    campaign_id text not null references campaigns(id) on delete cascade,
    start integer not null,
    stop integer not null,
    n_ok integer not null,
    n_failed integer not null,
    primary key (campaign_id, start)
);
"""


class NotFound(Exception):
    """No campaign has this id."""


class IdempotencyConflict(Exception):
    """An Idempotency-Key already names a different request."""


@dataclass
class Campaign:
    id: str
    name: str
    status: Status
    request: dict[str, Any]
    request_sha256: str
    total: int
    done: int
    failed: int
    created_at: str
    started_at: str | None
    finished_at: str | None
    headline: dict[str, Any] | None
    error: str | None
    cancel_requested: bool

    @classmethod
    def of(cls, row: sqlite3.Row) -> "Campaign":
        return cls(row["id"], row["name"], Status(row["status"]), json.loads(row["request"]), row["request_sha256"],
                   row["total"], row["done"], row["failed"], row["created_at"], row["started_at"],
                   row["finished_at"], json.loads(row["headline"]) if row["headline"] else None, row["error"],
                   bool(row["cancel_requested"]))


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


class Store:
    """Thread-safe access to the campaign database (one connection, one lock)."""

    def __init__(self, path: str | Path):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
        self._db.row_factory = sqlite3.Row
        self._lock = threading.Lock()
        with self._lock:
            self._db.execute("pragma journal_mode=wal")
            self._db.execute("pragma foreign_keys=on")
            self._db.executescript(SCHEMA)

    def close(self) -> None:
        self._db.close()

    def _one(self, sql: str, args: tuple = ()) -> sqlite3.Row | None:
        with self._lock:
            return self._db.execute(sql, args).fetchone()

    def create(self, name: str, request: dict[str, Any], request_sha256: str, total: int,
               idempotency_key: str | None = None) -> tuple[Campaign, bool]:
        """A new queued campaign, or the existing one of this idempotency key (second value False)."""
        with self._lock:
            if idempotency_key is not None:
                row = self._db.execute("select * from campaigns where idempotency_key = ?", (idempotency_key,)).fetchone()
                if row is not None:
                    if row["request_sha256"] != request_sha256:
                        raise IdempotencyConflict(f"Idempotency-Key {idempotency_key!r} was used for a different request")
                    return Campaign.of(row), False
            cid = uuid.uuid4().hex
            self._db.execute("insert into campaigns (id, name, status, request, request_sha256, idempotency_key, total,"
                             " created_at) values (?, ?, ?, ?, ?, ?, ?, ?)",
                             (cid, name, Status.queued, json.dumps(request), request_sha256, idempotency_key, total, now()))
        return self.get(cid), True

    def get(self, cid: str) -> Campaign:
        row = self._one("select * from campaigns where id = ? and not deleted", (cid,))
        if row is None:
            raise NotFound(f"no campaign {cid!r}")
        return Campaign.of(row)

    def list(self, limit: int = 50, offset: int = 0, status: Status | None = None) -> tuple[list[Campaign], int]:
        where, args = ("where not deleted and status = ?", (status,)) if status else ("where not deleted", ())
        with self._lock:
            rows = self._db.execute(f"select * from campaigns {where} order by created_at, id limit ? offset ?",
                                    (*args, limit, offset)).fetchall()
            total = self._db.execute(f"select count(*) from campaigns {where}", args).fetchone()[0]
        return [Campaign.of(r) for r in rows], total

    def apply(self, cid: str, event: Event, **fields: Any) -> tuple[Campaign, tuple[str, ...]]:
        """Move a campaign through the lifecycle, stamping its timings; returns it and the actions."""
        with self._lock:
            actions = self._apply(cid, event, fields)
        return self.get_any(cid), actions

    def _apply(self, cid: str, event: Event, fields: dict[str, Any]) -> tuple[str, ...]:
        row = self._db.execute("select status from campaigns where id = ?", (cid,)).fetchone()
        if row is None:
            raise NotFound(f"no campaign {cid!r}")
        status, actions = transition(row["status"], event)
        if status is Status.running:
            fields.setdefault("started_at", now())
        if status in FINISHED:
            fields.setdefault("finished_at", now())
        fields["status"] = status
        sets = ", ".join(f"{k} = ?" for k in fields)
        values = [json.dumps(v) if k == "headline" else v for k, v in fields.items()]
        self._db.execute(f"update campaigns set {sets} where id = ?", (*values, cid))
        return actions

    def cancel(self, cid: str) -> Campaign:
        """Cancel a queued campaign at once; ask a running one to stop (the runner finishes the move)."""
        with self._lock:
            row = self._db.execute("select status from campaigns where id = ? and not deleted", (cid,)).fetchone()
            if row is None:
                raise NotFound(f"no campaign {cid!r}")
            if row["status"] == Status.running:
                transition(row["status"], Event.cancel)
                self._db.execute("update campaigns set cancel_requested = 1 where id = ?", (cid,))
            else:
                self._apply(cid, Event.cancel, {"cancel_requested": 1})
        return self.get_any(cid)

    def get_any(self, cid: str) -> Campaign:
        row = self._one("select * from campaigns where id = ?", (cid,))
        if row is None:
            raise NotFound(f"no campaign {cid!r}")
        return Campaign.of(row)

    def progress(self, cid: str, done: int, failed: int) -> None:
        with self._lock:
            self._db.execute("update campaigns set done = ?, failed = ? where id = ?", (done, failed, cid))

    def chunk_done(self, cid: str, start: int, stop: int, n_ok: int, n_failed: int) -> None:
        with self._lock:
            self._db.execute("insert or replace into chunks values (?, ?, ?, ?, ?)", (cid, start, stop, n_ok, n_failed))

    def chunks(self, cid: str) -> list[tuple[int, int, int, int]]:
        with self._lock:
            return [tuple(r) for r in self._db.execute(
                "select start, stop, n_ok, n_failed from chunks where campaign_id = ? order by start", (cid,))]

    def mark_deleted(self, cid: str) -> None:
        with self._lock:
            self._db.execute("update campaigns set deleted = 1, cancel_requested = 1 where id = ?", (cid,))

    def purge(self, cid: str) -> None:
        with self._lock:
            self._db.execute("delete from campaigns where id = ?", (cid,))

    def next_queued(self) -> Campaign | None:
        row = self._one("select * from campaigns where status = ? and not deleted order by created_at, id limit 1",
                        (Status.queued,))
        return Campaign.of(row) if row else None

    def with_status(self, status: Status) -> list[Campaign]:
        with self._lock:
            return [Campaign.of(r) for r in self._db.execute("select * from campaigns where status = ?", (status,))]

    def deleted(self) -> list[str]:
        with self._lock:
            return [r[0] for r in self._db.execute("select id from campaigns where deleted and status != ?",
                                                   (Status.running,))]
