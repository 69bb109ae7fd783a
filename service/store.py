"""The campaign database: an embedded SQLite file under the data directory.

It holds each campaign's request (the scenario document), its status and timings, its progress
and one row per finished chunk. The chunk files on disk are the data; these rows are what the
service reports and what it resumes from. Every status change goes through
:func:`service.lifecycle.transition`.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import sqlite3
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from campaign.folder import tables
from service.lifecycle import FINISHED, Action, Event, Status, transition

log = logging.getLogger("jettison.store")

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
    deleted integer not null default 0,
    retry_on_start integer not null default 0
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
# columns added since the first release, with their definitions: added to older databases at open
ADDED = {"retry_on_start": "integer not null default 0"}


class NotFound(Exception):
    """No campaign has this id."""


class Unavailable(Exception):
    """The database cannot record a campaign now; nothing is accepted until it can."""


class IdempotencyConflict(Exception):
    """An Idempotency-Key already names a different request."""


@dataclass
class Campaign:
    id: str
    name: str
    status: Status
    request: dict[str, Any] | None       # None in a listing (``Store.list``), which never parses them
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
    sensitivity: bool                     # the request asks for a sensitivity study (its tables)

    @property
    def tables(self) -> tuple[str, ...]:
        return tables(self.sensitivity)

    @classmethod
    def of(cls, row: sqlite3.Row) -> Campaign:
        request = json.loads(row["request"]) if row["request"] is not None else None
        sensitivity = (bool(row["sensitivity"]) if "sensitivity" in row.keys()
                       else bool(request and request.get("sensitivity")))
        return cls(row["id"], row["name"], Status(row["status"]), request, row["request_sha256"],
                   row["total"], row["done"], row["failed"], row["created_at"], row["started_at"],
                   row["finished_at"], json.loads(row["headline"]) if row["headline"] else None, row["error"],
                   bool(row["cancel_requested"]), sensitivity)


# a listing's columns: not the stored requests (a scenario may be megabytes; parsing a page of them
# on the event loop once took GET /campaigns to 436 ms), only whether each asks for sensitivity
LISTED = ("id, name, status, null as request, request_sha256, total, done, failed, created_at, started_at, "
          "finished_at, headline, error, cancel_requested, json_extract(request, '$.sensitivity') is not null "
          "as sensitivity")


def _headline(folder: Path) -> str | None:
    """The headline a finished campaign wrote beside its tables (``headline.json``), as stored."""
    try:
        return json.dumps(json.loads((folder / "headline.json").read_text()))
    except (OSError, ValueError):
        return None


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


class Store:
    """The campaign database, safe across threads: one connection per thread, WAL journal.

    Readers never wait for the writer (WAL); a read-modify-write runs in one ``begin immediate``
    transaction. ``synchronous=NORMAL`` keeps every commit through a crash of the process (the
    WAL is in the OS's hands); only a power loss can take the last commits.
    """

    def __init__(self, path: str | Path, campaigns: str | Path | None = None):
        """``campaigns``: the folder the campaigns' files go to, probed as :meth:`problem` says."""
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.path = str(path)
        self.campaigns = None if campaigns is None else Path(campaigns)
        self._probed: tuple[float, str | None] = (-1.0, None)     # (when, what the last probe found)
        self._local = threading.local()
        self._all: list[sqlite3.Connection] = []
        self._guard = threading.Lock()
        self._conn().executescript(SCHEMA)        # executescript manages its own transaction
        have = {r["name"] for r in self._conn().execute("pragma table_info(campaigns)")}
        for name, definition in ADDED.items():
            if name not in have:
                self._conn().execute(f"alter table campaigns add column {name} {definition}")
        self._inode = os.stat(self.path).st_ino

    def problem(self) -> str | None:
        """Why the database cannot keep what it is given, or the campaigns' folder take their
        files, or None. SQLite goes on writing to a file deleted or replaced under it, and those
        commits are gone at the next start; a campaign accepted into a read-only folder would fail."""
        try:
            if os.stat(self.path).st_ino != self._inode:
                return f"the database {self.path} was replaced while the service ran"
        except OSError:
            return f"the database {self.path} is gone"
        return self._writable()

    def _writable(self, every: float = 1.0) -> str | None:
        """A file made and removed in the campaigns' folder, at most once per ``every`` seconds."""
        if self.campaigns is None:
            return None
        when, found = self._probed
        if time.monotonic() - when < every:
            return found
        probe = self.campaigns / f".probe-{os.getpid()}-{threading.get_ident()}"
        try:
            self.campaigns.mkdir(parents=True, exist_ok=True)
            with open(probe, "wb") as f:
                f.write(b"0")
            probe.unlink()
            found = None
        except OSError as exc:
            found = f"the campaigns folder {self.campaigns} cannot be written: {exc.strerror or exc}"
        self._probed = (time.monotonic(), found)
        return found

    def _conn(self) -> sqlite3.Connection:
        conn = getattr(self._local, "conn", None)
        if conn is None:
            conn = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None, timeout=30)
            conn.row_factory = sqlite3.Row
            conn.execute("pragma journal_mode=wal")
            conn.execute("pragma synchronous=normal")
            conn.execute("pragma foreign_keys=on")
            self._local.conn = conn
            with self._guard:
                self._all.append(conn)
        return conn

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        db = self._conn()
        db.execute("begin immediate")
        try:
            yield db
        except BaseException:
            db.execute("rollback")
            raise
        db.execute("commit")

    def close(self) -> None:
        with self._guard:
            for conn in self._all:
                conn.close()
            self._all.clear()
        self._local = threading.local()

    def _one(self, sql: str, args: tuple = ()) -> sqlite3.Row | None:
        return self._conn().execute(sql, args).fetchone()

    def create(self, name: str, request: dict[str, Any], request_sha256: str, total: int,
               idempotency_key: str | None = None) -> tuple[Campaign, bool]:
        """A new queued campaign, or the existing one of this idempotency key (second value False);
        :class:`Unavailable` when the database cannot keep it (gone, replaced, disk full)."""
        if (why := self.problem()) is not None:
            raise Unavailable(why)
        try:
            return self._create(name, request, request_sha256, total, idempotency_key)
        except sqlite3.OperationalError as exc:          # disk full, read-only, I/O error
            raise Unavailable(f"the database cannot commit: {exc}") from None

    def _create(self, name: str, request: dict[str, Any], request_sha256: str, total: int,
                idempotency_key: str | None) -> tuple[Campaign, bool]:
        with self._tx() as db:
            if idempotency_key is not None:
                row = db.execute("select * from campaigns where idempotency_key = ?", (idempotency_key,)).fetchone()
                if row is not None:
                    if row["request_sha256"] != request_sha256:
                        raise IdempotencyConflict(f"Idempotency-Key {idempotency_key!r} was used for a different request")
                    return Campaign.of(row), False
            cid = uuid.uuid4().hex
            record = {"id": cid, "name": name, "request": request, "request_sha256": request_sha256,
                      "idempotency_key": idempotency_key, "total": total, "created_at": now(), "status": Status.queued}
            db.execute("insert into campaigns (id, name, status, request, request_sha256, idempotency_key, total,"
                             " created_at) values (?, ?, ?, ?, ?, ?, ?, ?)",
                       (cid, name, Status.queued, json.dumps(request), request_sha256, idempotency_key, total,
                        record["created_at"]))
            self._write_record(record)       # before the commit: no accepted campaign without its record
        return self.get(cid), True

    # -- each campaign's own record, beside its files: a lost or emptied database is rebuilt from them

    RECORD = "campaign.json"

    def _write_record(self, record: dict[str, Any]) -> None:
        if self.campaigns is None:
            return
        folder = self.campaigns / record["id"]
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{self.RECORD}.tmp"
            tmp.write_text(json.dumps(record))
            os.replace(tmp, folder / self.RECORD)
        except OSError as exc:
            raise Unavailable(f"the campaign's record cannot be written in {folder}: {exc.strerror or exc}") from None

    def _mark_record(self, cid: str, **fields: Any) -> None:
        """The record's status (and error) once a campaign finishes or is deleted; best effort (the
        database has it, and an unfinished record only means a rerun from the chunks on disk)."""
        if self.campaigns is None:
            return
        path = self.campaigns / cid / self.RECORD
        if not path.is_file():            # a campaign accepted before records were kept: nothing to mark
            return
        try:
            record = json.loads(path.read_text())
            self._write_record({**record, **fields})
        except (OSError, ValueError, Unavailable):
            log.warning("campaign %s: its record could not be updated", cid)

    def adopt(self) -> list[str]:
        """Register the campaigns whose folders have a record the database does not know (a lost
        WAL, an emptied or replaced database); returns their ids. A finished one whose tables are on
        disk keeps its outcome; the others are queued again and resume from their chunks."""
        if self.campaigns is None or not self.campaigns.is_dir():
            return []
        known = {r["id"] for r in self._conn().execute("select id from campaigns")}
        adopted = []
        for path in sorted(self.campaigns.glob(f"*/{self.RECORD}")):
            try:
                record = json.loads(path.read_text())
                cid = record["id"]
            except (OSError, ValueError, KeyError, TypeError):
                log.warning("%s is not a campaign record; left alone", path)
                continue
            if cid in known or cid != path.parent.name:
                continue
            if record.get("status") == "deleted":
                shutil.rmtree(path.parent, ignore_errors=True)
                continue
            status = record.get("status", Status.queued)
            if status == Status.succeeded and not (path.parent / "samples.parquet").is_file():
                status = Status.queued
            if status not in (Status.succeeded, Status.failed, Status.cancelled):
                status = Status.queued
            with self._tx() as db:
                db.execute("insert into campaigns (id, name, status, request, request_sha256, idempotency_key, total,"
                           " created_at, error, headline) values (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                           (cid, record["name"], status, json.dumps(record["request"]), record["request_sha256"],
                            record.get("idempotency_key"), record["total"], record["created_at"], record.get("error"),
                            _headline(path.parent) if status == Status.succeeded else None))
            log.warning("campaign %s was not in the database: registered again from its folder (%s)", cid, status)
            adopted.append(cid)
        return adopted

    def get(self, cid: str, deleted: bool = False) -> Campaign:
        """The campaign ``cid`` (NotFound); ``deleted=True`` also finds one marked for deletion."""
        row = self._one("select * from campaigns where id = ?" + ("" if deleted else " and not deleted"), (cid,))
        if row is None:
            raise NotFound(f"no campaign {cid!r}")
        return Campaign.of(row)

    def list(self, limit: int = 50, offset: int = 0, status: Status | None = None) -> tuple[list[Campaign], int]:
        where, args = ("where not deleted and status = ?", (status,)) if status else ("where not deleted", ())
        db = self._conn()
        db.execute("begin")        # one snapshot for the page and its total
        try:
            rows = db.execute(f"select {LISTED} from campaigns {where} order by created_at, id limit ? offset ?",
                              (*args, limit, offset)).fetchall()
            total = db.execute(f"select count(*) from campaigns {where}", args).fetchone()[0]
        finally:
            db.execute("commit")
        return [Campaign.of(r) for r in rows], total

    def apply(self, cid: str, event: Event, **fields: Any) -> tuple[Campaign, tuple[Action, ...]]:
        """Move a campaign through the lifecycle, stamping its timings; returns it and the actions."""
        with self._tx() as db:
            actions = self._apply(db, cid, event, fields)
        c = self.get(cid, deleted=True)
        if c.status in FINISHED:
            self._mark_record(cid, status=c.status, error=c.error)
        return c, actions

    def _apply(self, db: sqlite3.Connection, cid: str, event: Event, fields: dict[str, Any]) -> tuple[Action, ...]:
        row = db.execute("select status from campaigns where id = ?", (cid,)).fetchone()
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
        db.execute(f"update campaigns set {sets} where id = ?", (*values, cid))
        return actions

    def cancel(self, cid: str) -> Campaign:
        """Cancel a queued campaign at once; ask a running one to stop (the runner finishes the move)."""
        with self._tx() as db:
            row = db.execute("select status from campaigns where id = ? and not deleted", (cid,)).fetchone()
            if row is None:
                raise NotFound(f"no campaign {cid!r}")
            if row["status"] == Status.running:
                transition(row["status"], Event.cancel)
                db.execute("update campaigns set cancel_requested = 1 where id = ?", (cid,))
            else:
                self._apply(db, cid, Event.cancel, {"cancel_requested": 1})
        return self.get(cid, deleted=True)

    def progress(self, cid: str, done: int, failed: int, total: int | None = None) -> None:
        """Record the counts; ``total`` grows as subset simulation adds levels."""
        with self._tx() as db:
            db.execute("update campaigns set done = ?, failed = ?, total = coalesce(?, total) where id = ?",
                       (done, failed, total, cid))

    def chunk_done(self, cid: str, start: int, stop: int, n_ok: int, n_failed: int) -> None:
        with self._tx() as db:
            db.execute("insert or replace into chunks values (?, ?, ?, ?, ?)", (cid, start, stop, n_ok, n_failed))

    def chunks(self, cid: str) -> list[tuple[int, int, int, int]]:
        return [tuple(r) for r in self._conn().execute(
            "select start, stop, n_ok, n_failed from chunks where campaign_id = ? order by start", (cid,))]

    def mark_deleted(self, cid: str) -> None:
        with self._tx() as db:
            db.execute("update campaigns set deleted = 1, cancel_requested = 1 where id = ?", (cid,))
        self._mark_record(cid, status="deleted")

    def purge(self, cid: str) -> None:
        with self._tx() as db:
            db.execute("delete from campaigns where id = ?", (cid,))

    def next_queued(self) -> Campaign | None:
        row = self._one("select * from campaigns where status = ? and not deleted order by created_at, id limit 1",
                        (Status.queued,))
        return Campaign.of(row) if row else None

    def with_status(self, status: Status) -> list[Campaign]:
        return [Campaign.of(r) for r in self._conn().execute("select * from campaigns where status = ?", (status,))]

    def to_retry(self) -> list[Campaign]:
        """Failed campaigns whose failure was the machine's, not the scenario's (a full disk)."""
        return [Campaign.of(r) for r in self._conn().execute(
            "select * from campaigns where status = ? and retry_on_start and not deleted", (Status.failed,))]

    def deleted(self) -> list[str]:
        return [r[0] for r in self._conn().execute("select id from campaigns where deleted and status != ?",
                                                   (Status.running,))]
