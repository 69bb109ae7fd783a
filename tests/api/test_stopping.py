"""Cancel and DELETE of a running campaign stop its chunks in flight within 5 s (SPEC 16).

dask cannot interrupt a task, so a cancelled future alone leaves its worker busy until the chunk
ends: here a chunk takes about 20 s, and the proof that it was stopped is that each of the two
single-threaded workers runs a new task within 5 s of the request.
"""

import time

import pytest

from service.settings import Settings
from tests.api.conftest import http, served
from tests.helpers import kickoff_campaign

TOKEN = "stop-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
LIMIT = 5.0      # SPEC 16


def status(c, cid) -> dict:
    return c.get(f"/campaigns/{cid}", headers=AUTH).json()


def workers_free_after(client, t0: float) -> float:
    """Seconds from ``t0`` until a task placed on every worker has run (each has one thread)."""
    futures = [client.submit(time.monotonic, workers=[w], allow_other_workers=False, pure=False)
               for w in client.scheduler_info()["workers"]]
    return max(client.gather(futures)) - t0


@pytest.mark.parametrize("how", ["cancel", "delete"])
def test_cancel_and_delete_stop_running_chunks_within_5_s(tmp_path, client, how):
    settings = Settings(data_dir=tmp_path, api_token=TOKEN, chunk_size=500, max_concurrent=1)
    with served(settings, client) as url, http(url) as c:
        cid = c.post("/campaigns", json=kickoff_campaign(samples=1500, t_end=20.0), headers=AUTH).json()["id"]
        deadline = time.monotonic() + 60
        while status(c, cid)["status"] != "running" and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(2.0)                        # both workers are inside a chunk (~20 s each)
        assert status(c, cid)["progress"]["done"] == 0
        t0 = time.monotonic()
        if how == "cancel":
            assert c.post(f"/campaigns/{cid}/cancel", headers=AUTH).status_code == 202
        else:
            assert c.delete(f"/campaigns/{cid}", headers=AUTH).status_code == 204
        free = workers_free_after(client, t0)
        print(f"workers free after {free:.2f} s")
        assert free < LIMIT
        while time.monotonic() - t0 < LIMIT:
            if how == "cancel" and status(c, cid)["status"] == "cancelled":
                break
            if how == "delete" and not (tmp_path / "campaigns" / cid).exists():
                break
            time.sleep(0.05)
        if how == "cancel":
            st = status(c, cid)
            assert st["status"] == "cancelled" and st["progress"]["done"] == 0
        else:
            assert c.get(f"/campaigns/{cid}", headers=AUTH).status_code == 404
            assert not (tmp_path / "campaigns" / cid).exists()
        assert time.monotonic() - t0 < LIMIT
