"""A full disk while a campaign runs (SPEC 16): the campaign fails with the OS's message, never
stays ``running``; when the database cannot take that outcome either, /healthz says so and the
runner records it once it can; after a restart the campaign is retried from its chunks on disk
and ends with the rows of an undisturbed run.

No tmpfs can be mounted here (no root), so the fault is injected where the OS would raise it:
the chunk writer raises ENOSPC as ``write(2)`` does on a full disk, and the store refuses the
outcome as SQLite does (``database or disk is full``).
"""

import errno
import sqlite3
import time

import pyarrow.parquet as pq

from campaign import parquet
from campaign.chunk import Plan, run_chunk
from scenario.validation import validate
from service.lifecycle import Event
from service.settings import Settings
from service.store import Store
from tests.api.conftest import http, served
from tests.helpers import kickoff_campaign

TOKEN = "disk-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def until(check, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = check()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError("timed out")


def test_a_full_disk_fails_the_campaign_loudly_and_a_restart_retries_it(tmp_path, client, monkeypatch):
    doc = kickoff_campaign(samples=400, t_end=0.1)
    settings = Settings(data_dir=tmp_path, api_token=TOKEN, chunk_size=50)
    real_write, real_apply = parquet.write_sealed, Store.apply
    written, full = [], {"disk": True, "db": True}

    def write_sealed(path, tbl):
        if full["disk"] and len(written) >= 4:           # two chunks (inputs and samples each) fit
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        written.append(path)
        return real_write(path, tbl)

    def apply(self, cid, event, **fields):
        if full["db"] and event is Event.fail:
            raise sqlite3.OperationalError("database or disk is full")
        return real_apply(self, cid, event, **fields)

    monkeypatch.setattr(parquet, "write_sealed", write_sealed)
    monkeypatch.setattr(Store, "apply", apply)
    with served(settings, client) as url, http(url) as c:
        cid = c.post("/campaigns", json=doc, headers=AUTH).json()["id"]
        h = until(lambda: (r := c.get("/healthz")).status_code == 503 and r)
        assert h.json()["status"] == "unhealthy"
        assert "could not be recorded" in h.json()["detail"] and cid in h.json()["detail"]
        assert "No space left on device" in h.json()["detail"]
        full["db"] = False                               # the database can commit again
        st = until(lambda: (s := c.get(f"/campaigns/{cid}", headers=AUTH).json())["status"] != "running" and s, 5)
        assert st["status"] == "failed"
        assert "No space left on device" in st["error"] and "retried when the service restarts" in st["error"]
        assert c.get("/healthz").status_code == 200
    full["disk"] = False                                 # space freed, the service restarted
    with served(settings, client) as url, http(url) as c:
        st = until(lambda: (s := c.get(f"/campaigns/{cid}", headers=AUTH).json())["status"] in ("succeeded", "failed") and s)
        assert st["status"] == "succeeded" and st["error"] is None
        got = pq.read_table(tmp_path / "campaigns" / cid / "samples.parquet")
        assert got.equals(run_chunk(Plan.of(validate(doc), cid), 0, 400).samples.replace_schema_metadata(
            got.schema.metadata))
    assert 2 * 2 <= len(written) < 2 * 2 + 2 * 8         # the two chunks on disk were kept, not recomputed
