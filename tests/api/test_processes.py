"""The service as real processes on loopback: `dask scheduler`, two `dask worker`s and `jettison serve`.

A campaign is submitted over HTTP, polled, downloaded and read with pyarrow and duckdb; then the
faults: a worker killed mid-campaign, and the service killed (SIGKILL) mid-campaign and
restarted. Each campaign ends with samples.parquet equal to an undisturbed run of its request.
"""

import os
import signal
import subprocess
import time
from pathlib import Path

import duckdb
import httpx
import pyarrow.parquet as pq
import pytest

from campaign.chunk import Plan, run_chunk
from scenario.validation import validate
from service.client import Client
from tests.helpers import BIN, free_port, kickoff_campaign

TOKEN = "e2e-token"


def serve(data_dir, scheduler, port):
    env = {**os.environ, "JETTISON_DATA_DIR": str(data_dir), "JETTISON_SCHEDULER": scheduler,
           "JETTISON_API_TOKEN": TOKEN, "JETTISON_CHUNK_SIZE": "50"}
    proc = subprocess.Popen([BIN / "jettison", "serve", "--port", str(port)], env=env, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            time.sleep(0.1)
    proc.kill()
    raise AssertionError("the service did not come up")


@pytest.fixture
def service(tmp_path, cluster):
    addr, procs = cluster
    port = free_port()
    holder = {"proc": serve(tmp_path / "data", addr, port)}
    client = Client(f"http://127.0.0.1:{port}", token=TOKEN)
    yield holder, client, procs, (tmp_path / "data", addr, port)
    client.close()
    holder["proc"].kill()
    holder["proc"].wait()


def chunk_files(data_dir, cid):
    return list((data_dir / "campaigns" / cid / "chunks").glob("*/samples-*.parquet"))


def wait_for_chunks(data_dir, cid, n, timeout=120):
    deadline = time.monotonic() + timeout
    while len(chunk_files(data_dir, cid)) < n and time.monotonic() < deadline:
        time.sleep(0.05)


def test_submit_poll_download_and_survive_a_worker_and_a_service_kill(tmp_path, service):
    holder, client, workers, (data_dir, addr, port) = service
    doc = kickoff_campaign(samples=600, t_end=0.1)
    reference = run_chunk(Plan.of(validate(doc)), 0, 600).samples

    # undisturbed, then downloaded and read back by two readers
    cid = client.submit(doc)["id"]
    assert client.wait(cid, every=0.2)["status"] == "succeeded"
    paths = client.download(cid, tmp_path / "dl")
    assert {p.name for p in paths} >= {"samples.parquet", "summary.parquet"}
    assert pq.read_table(tmp_path / "dl" / "samples.parquet").equals(reference)
    k = duckdb.sql(f"select count(*) from read_parquet('{tmp_path / 'dl' / 'samples.parquet'}') where recontact"
                   ).fetchall()[0][0]
    assert k == reference.column("recontact").to_pylist().count(True)
    # the report is drawn in a child process (SPEC 16): matplotlib's libraries are never mapped
    # into the service, as they would be had it drawn the figures itself
    r = httpx.get(f"http://127.0.0.1:{port}/campaigns/{cid}/report.html", headers={"Authorization": f"Bearer {TOKEN}"},
                  timeout=120)
    assert r.status_code == 200 and "Separation campaign" in r.text
    maps = Path(f"/proc/{holder['proc'].pid}/maps").read_text()
    assert "site-packages/numpy" in maps and "matplotlib" not in maps

    # the service killed mid-campaign, then restarted: the campaign resumes from its chunks
    doc2 = kickoff_campaign(samples=600, t_end=0.1, seed=8)
    reference2 = run_chunk(Plan.of(validate(doc2)), 0, 600).samples
    cid2 = client.submit(doc2)["id"]
    wait_for_chunks(data_dir, cid2, 2)
    assert len(chunk_files(data_dir, cid2)) < 12
    holder["proc"].send_signal(signal.SIGKILL)
    holder["proc"].wait()
    kept = {p.name for p in chunk_files(data_dir, cid2)}
    holder["proc"] = serve(data_dir, addr, port)
    st = client.wait(cid2, every=0.2)
    assert st["status"] == "succeeded" and st["progress"]["done"] == 600
    assert kept <= {p.name for p in chunk_files(data_dir, cid2)}
    client.download(cid2, tmp_path / "dl2", tables=("samples",))
    got = pq.read_table(tmp_path / "dl2" / "samples.parquet")
    assert got.num_rows == 600 and got.equals(reference2)           # nothing lost, nothing repeated

    # a worker killed mid-campaign
    doc3 = kickoff_campaign(samples=600, t_end=0.1, seed=9)
    reference3 = run_chunk(Plan.of(validate(doc3)), 0, 600).samples
    cid3 = client.submit(doc3)["id"]
    wait_for_chunks(data_dir, cid3, 1)
    at_kill = {p.name for p in chunk_files(data_dir, cid3)}
    assert len(at_kill) < 12
    workers[1].send_signal(signal.SIGKILL)
    assert workers[1].wait(30) == -signal.SIGKILL                      # the fault happened
    assert client.wait(cid3, every=0.2)["status"] == "succeeded"
    assert at_kill < {p.name for p in chunk_files(data_dir, cid3)}     # chunks missing at the kill came after
    client.download(cid3, tmp_path / "dl3", tables=("samples",))
    assert pq.read_table(tmp_path / "dl3" / "samples.parquet").equals(reference3)

    # SIGTERM mid-campaign: the service is gone within 10 s (SPEC 16), the campaign resumes
    doc4 = kickoff_campaign(samples=1200, t_end=0.3, seed=10)
    reference4 = run_chunk(Plan.of(validate(doc4)), 0, 1200).samples
    cid4 = client.submit(doc4)["id"]
    wait_for_chunks(data_dir, cid4, 1)
    assert len(chunk_files(data_dir, cid4)) < 24
    t = time.monotonic()
    holder["proc"].send_signal(signal.SIGTERM)
    holder["proc"].wait(30)
    assert time.monotonic() - t < 10
    holder["proc"] = serve(data_dir, addr, port)
    assert client.wait(cid4, every=0.2)["status"] == "succeeded"
    client.download(cid4, tmp_path / "dl4", tables=("samples",))
    assert pq.read_table(tmp_path / "dl4" / "samples.parquet").equals(reference4)


@pytest.mark.parametrize("damage", ["wal lost", "database emptied"])
def test_campaigns_the_database_lost_are_registered_again_from_their_folders(tmp_path, service, damage):
    """SIGKILL, then the WAL and its index removed (what it held is lost) or the database emptied:
    the restarted service finds the folders it does not know, says so in /healthz, and registers
    them again, a finished campaign with its outcome, a running one resumed from its chunks."""
    holder, client, _, (data_dir, addr, port) = service
    done_doc = kickoff_campaign(samples=100, t_end=0.05, seed=11)
    done = client.submit(done_doc)["id"]
    assert client.wait(done, every=0.2)["status"] == "succeeded"
    doc = kickoff_campaign(samples=600, t_end=0.1, seed=12)
    reference = run_chunk(Plan.of(validate(doc)), 0, 600).samples
    running = client.submit(doc)["id"]
    wait_for_chunks(data_dir, running, 1)
    holder["proc"].send_signal(signal.SIGKILL)
    holder["proc"].wait()
    db = data_dir / "jettison.sqlite"
    if damage == "wal lost":
        for suffix in ("-wal", "-shm"):
            Path(f"{db}{suffix}").unlink(missing_ok=True)
    else:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{db}{suffix}").unlink(missing_ok=True)
        db.write_bytes(b"")
    holder["proc"] = serve(data_dir, addr, port)
    health = httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=5).json()
    assert health["status"] == "ok" and health["recovered"] >= 1 and "registered again" in health["detail"]
    assert client.status(done)["status"] == "succeeded"
    assert client.wait(running, every=0.2)["status"] == "succeeded"
    client.download(running, tmp_path / "dl", tables=("samples",))
    assert pq.read_table(tmp_path / "dl" / "samples.parquet").equals(reference)


def test_a_data_folder_made_read_only_mid_campaign_is_seen_and_retried_after_a_restart(tmp_path, service):
    """The data folder remounted read-only under a running campaign: /healthz turns unhealthy and
    POST answers 503 (not 202 for campaigns that would fail the same way); remounted read-write
    and the service restarted, the campaign resumes and ends with the rows of an undisturbed run."""
    import shutil

    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("a read-only mount needs root")
    holder, client, _, (data_dir, addr, port) = service
    doc = kickoff_campaign(samples=1200, t_end=0.3, seed=13)
    reference = run_chunk(Plan.of(validate(doc)), 0, 1200).samples
    cid = client.submit(doc)["id"]
    wait_for_chunks(data_dir, cid, 1)
    if subprocess.run(["mount", "--bind", str(data_dir), str(data_dir)], capture_output=True).returncode != 0:
        pytest.skip("bind mounts are not allowed here")
    try:
        subprocess.run(["mount", "-o", "remount,bind,ro", str(data_dir)], check=True, capture_output=True)
        deadline = time.monotonic() + 30
        while httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=5).status_code != 503:
            assert time.monotonic() < deadline, "the service did not see its read-only data folder"
            time.sleep(0.3)
        r = httpx.post(f"http://127.0.0.1:{port}/campaigns", json=kickoff_campaign(samples=10, t_end=0.05),
                       headers={"Authorization": f"Bearer {TOKEN}"}, timeout=10)
        assert r.status_code == 503 and ("cannot" in r.json()["detail"] or "read-only" in r.json()["detail"])
    finally:
        subprocess.run(["umount", str(data_dir)], capture_output=True)
    holder["proc"].send_signal(signal.SIGTERM)
    holder["proc"].wait(30)
    holder["proc"] = serve(data_dir, addr, port)
    st = client.wait(cid, every=0.2)
    assert st["status"] == "succeeded", st
    client.download(cid, tmp_path / "dl", tables=("samples",))
    assert pq.read_table(tmp_path / "dl" / "samples.parquet").equals(reference)
