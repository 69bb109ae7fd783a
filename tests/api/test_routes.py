"""The REST API over real HTTP (uvicorn on loopback, a real dask cluster): routes, auth, limits, SPEC 10."""

import copy
import io
import json
import time

import pyarrow.parquet as pq
import pytest

from campaign.chunk import Plan, run_chunk
from scenario.validation import validate
from service.settings import Settings
from tests.api.conftest import http, served
from tests.helpers import BASE, CASES, kickoff_campaign

TOKEN = "s3cret-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def api(tmp_path_factory, client):
    settings = Settings(data_dir=tmp_path_factory.mktemp("data"), api_token=TOKEN, max_request_bytes=100_000,
                        max_samples=5000, chunk_size=100, max_concurrent=1)
    with served(settings, client) as url, http(url) as c:
        yield c


def wait(api, cid, until=("succeeded", "failed", "cancelled"), timeout=120):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        st = api.get(f"/campaigns/{cid}", headers=AUTH).json()
        if st["status"] in until:
            return st
        time.sleep(0.1)
    raise AssertionError(f"campaign {cid} still {st['status']}")


def test_healthz_needs_no_token_and_the_rest_does(api):
    assert api.get("/healthz").json() == {"status": "ok", "workers": 2}
    r = api.get("/campaigns")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert api.get("/campaigns", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert api.get("/campaigns", headers=AUTH).status_code == 200
    assert api.post("/scenarios/validate", json=kickoff_campaign()).status_code == 401
    for path in ("/openapi.json", "/docs"):                 # SPEC 9: the description is open to all
        assert api.get(path).status_code == 200
    schema = api.get("/openapi.json").json()
    assert "/campaigns/{cid}/report.html" in schema["paths"]
    assert schema["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"   # the docs page can authorize
    assert schema["security"] == [{"bearer": []}] and schema["paths"]["/healthz"]["get"]["security"] == []


def test_a_campaign_over_http_gives_the_rows_of_a_direct_run(api):
    doc = kickoff_campaign(samples=300, t_end=0.1)
    r = api.post("/campaigns", json=doc, headers=AUTH)
    assert r.status_code == 202
    body = r.json()
    assert r.headers["location"] == f"/campaigns/{body['id']}" and body["status"] == "queued"
    st = wait(api, body["id"])
    assert st["status"] == "succeeded" and st["progress"] == {"done": 300, "failed": 0, "total": 300}
    assert st["started_at"] >= st["created_at"] and st["finished_at"] >= st["started_at"]
    assert st["headline"]["samples"] == 300 and "recontact" in st["headline"]
    got = api.get(st["links"]["tables"]["samples"], headers=AUTH)
    assert got.status_code == 200
    table = pq.read_table(io.BytesIO(got.content))
    assert table.equals(run_chunk(Plan.of(validate(doc)), 0, 300).samples)
    for name in ("inputs", "summary", "probabilities", "sensitivity", "histories"):
        assert api.get(f"/campaigns/{body['id']}/{name}.parquet", headers=AUTH).status_code == 200
    page = api.get(f"/campaigns/{body['id']}/report.html", headers=AUTH)
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert "Separation campaign: test" in page.text and page.text.count("data:image/png;base64,") >= 5


def test_subset_and_sobol_campaign_over_http(api):
    """SPEC 15 through the service: the subset estimate in the headline and probabilities, the
    progress total grown by the levels, and sobol.parquet among the tables (404 where none)."""
    from tests.helpers import sphere_gap
    doc = sphere_gap(3.5, samples=200, seed=4)
    doc["sensitivity"] = {"method": "sobol", "samples": 32}
    r = api.post("/campaigns", json=doc, headers=AUTH)
    assert r.status_code == 202
    st = wait(api, r.json()["id"])
    assert st["status"] == "succeeded", st
    head = st["headline"]["recontact"]
    assert head["method"] == "subset" and head["levels"] >= 3
    assert st["progress"]["done"] == st["progress"]["total"] > 201 + 32 * 4
    assert set(st["links"]["tables"]) == {"inputs", "samples", "summary", "probabilities", "sensitivity", "histories",
                                          "sobol"}
    probs = pq.read_table(io.BytesIO(api.get(st["links"]["tables"]["probabilities"], headers=AUTH).content))
    assert probs.column("method").to_pylist()[0] == "subset"
    sob = pq.read_table(io.BytesIO(api.get(st["links"]["tables"]["sobol"], headers=AUTH).content))
    assert sob.num_rows == 2 * len([c for c in pq.read_table(io.BytesIO(api.get(
        st["links"]["tables"]["samples"], headers=AUTH).content)).schema if c.type == "double"])
    other = wait(api, api.post("/campaigns", json=kickoff_campaign(samples=20, t_end=0.05), headers=AUTH).json()["id"])
    missing = api.get(f"/campaigns/{other['id']}/sobol.parquet", headers=AUTH)
    assert missing.status_code == 404 and "no sobol table" in missing.json()["detail"]


def test_idempotency_key_returns_the_same_campaign(api):
    doc = kickoff_campaign(samples=50, t_end=0.05)
    a = api.post("/campaigns", json=doc, headers={**AUTH, "Idempotency-Key": "k-1"}).json()
    b = api.post("/campaigns", json=doc, headers={**AUTH, "Idempotency-Key": "k-1"}).json()
    assert a["id"] == b["id"]
    other = copy.deepcopy(doc)
    other["sampling"]["seed"] = 99
    r = api.post("/campaigns", json=other, headers={**AUTH, "Idempotency-Key": "k-1"})
    assert r.status_code == 409 and "different request" in r.json()["detail"]
    wait(api, a["id"])


def test_tables_are_409_until_done_then_cancel_and_delete(api):
    slow = api.post("/campaigns", json=kickoff_campaign(samples=3000, t_end=0.3), headers=AUTH).json()
    queued = api.post("/campaigns", json=kickoff_campaign(samples=20, t_end=0.05), headers=AUTH).json()
    r = api.get(f"/campaigns/{queued['id']}/samples.parquet", headers=AUTH)
    assert r.status_code == 409 and "queued" in r.json()["detail"]
    assert api.get(f"/campaigns/{queued['id']}/report.html", headers=AUTH).status_code == 409
    assert api.post(f"/campaigns/{queued['id']}/cancel", headers=AUTH).json()["status"] == "cancelled"
    wait(api, slow["id"], until=("running",))
    assert api.post(f"/campaigns/{slow['id']}/cancel", headers=AUTH).status_code == 202
    st = wait(api, slow["id"])
    assert st["status"] == "cancelled" and st["progress"]["done"] < 3000
    r = api.post(f"/campaigns/{slow['id']}/cancel", headers=AUTH)
    assert r.status_code == 409 and "cancelled campaign cannot cancel" in r.json()["detail"]
    assert api.delete(f"/campaigns/{slow['id']}", headers=AUTH).status_code == 204
    assert api.get(f"/campaigns/{slow['id']}", headers=AUTH).status_code == 404


def succeeded(api, n: int = 1) -> list[str]:
    """Ids of ``n`` succeeded campaigns, submitted here when the module's server has fewer (a test
    may run in a process where the module's earlier tests did not)."""
    have = [c["id"] for c in api.get("/campaigns", params={"status": "succeeded"}, headers=AUTH).json()["items"]]
    for seed in range(100, 100 + max(0, n - len(have))):
        cid = api.post("/campaigns", json=kickoff_campaign(samples=10, t_end=0.05, seed=seed), headers=AUTH).json()["id"]
        assert wait(api, cid)["status"] == "succeeded"
        have.append(cid)
    return have


def test_unknown_ids_and_tables_are_404_and_ids_cannot_traverse(api):
    succeeded(api)
    assert api.get("/campaigns/" + "0" * 32, headers=AUTH).status_code == 404
    assert api.get("/campaigns/..%2F..%2Fjettison.sqlite", headers=AUTH).status_code == 404
    assert api.get("/campaigns/" + "0" * 32 + "/samples.parquet", headers=AUTH).status_code == 404
    done = api.get("/campaigns", params={"status": "succeeded"}, headers=AUTH).json()["items"][0]
    assert api.get(f"/campaigns/{done['id']}/secrets.parquet", headers=AUTH).status_code == 404


def test_list_is_paginated(api):
    succeeded(api, 3)
    page = api.get("/campaigns", params={"limit": 2, "offset": 1}, headers=AUTH).json()
    everything = api.get("/campaigns", headers=AUTH).json()
    assert page["total"] == everything["total"] >= 3 and page["limit"] == 2
    assert [c["id"] for c in page["items"]] == [c["id"] for c in everything["items"][1:3]]
    assert api.get("/campaigns", params={"limit": 0}, headers=AUTH).status_code == 422


def test_oversize_body_is_413(api):
    doc = kickoff_campaign()
    doc["description"] = "x" * 200_000
    r = api.post("/campaigns", json=doc, headers=AUTH)
    assert r.status_code == 413 and "limit of 100000 bytes" in r.json()["detail"]


def test_a_chunked_body_over_the_limit_is_413_too(api):
    def chunks():
        for _ in range(30):
            yield b"x" * 10_000                         # 300 kB with no Content-Length
    r = api.post("/campaigns", content=chunks(), headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == 413 and r.json()["detail"] == "request body over the limit of 100000 bytes"


def test_the_token_is_checked_before_the_body_is_read(api):
    """Headers announcing a body that never comes: the answer is 401 at once, not a wait for it."""
    import socket
    host, port = api.base_url.host, api.base_url.port
    with socket.create_connection((host, port), timeout=5) as s:
        s.sendall(b"POST /campaigns HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  b"Content-Length: 90000\r\n\r\n{")
        head = s.recv(4096).decode()
    assert head.startswith("HTTP/1.1 401") and "content-type: application/json" in head.lower()


def test_every_error_is_json_with_detail(api):
    unknown = api.get("/no/such/route", headers=AUTH)
    assert unknown.status_code == 404 and set(unknown.json()) == {"detail", "problems"}
    wrong = api.put("/campaigns", headers=AUTH)
    assert wrong.status_code == 405 and set(wrong.json()) == {"detail", "problems"}
    assert wrong.headers["allow"] == "GET, POST"         # two routes share the path: both are named
    assert api.put(f"/campaigns/{'0' * 32}", headers=AUTH).headers["allow"] == "DELETE, GET"
    empty = api.post("/campaigns", json=kickoff_campaign(samples=10), headers={**AUTH, "Idempotency-Key": ""})
    assert empty.status_code == 422 and any("idempotency" in p["field"] for p in empty.json()["problems"])
    bad = api.post("/campaigns", content=b"{not json", headers={**AUTH, "Content-Type": "application/json"})
    assert bad.status_code == 422 and "detail" in bad.json()


def test_an_internal_error_is_json_too(tmp_path, client):
    def extend(app):
        @app.get("/boom")
        def boom():
            raise RuntimeError("a bug")

    with served(Settings(data_dir=tmp_path), client, extend) as url, http(url) as c:
        r = c.get("/boom")
    assert r.status_code == 500 and r.headers["content-type"] == "application/json"
    assert r.json()["detail"].startswith("internal error (RuntimeError)") and "a bug" not in r.json()["detail"]


@pytest.mark.parametrize("label,mutate,path,text", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("route", ["/campaigns", "/scenarios/validate"])
def test_every_bad_input_rule_is_422_with_its_field(api, route, label, mutate, path, text):
    doc = copy.deepcopy(BASE)
    mutate(doc)
    before = api.get("/campaigns", headers=AUTH).json()["total"]
    body = json.dumps(doc)           # allow_nan: the non-finite case sends Infinity, as JavaScript clients can
    r = api.post(route, content=body, headers={**AUTH, "content-type": "application/json"})
    assert r.status_code == 422
    assert any(p["field"] == path and text in p["message"] for p in r.json()["problems"]), r.json()
    assert api.get("/campaigns", headers=AUTH).json()["total"] == before       # nothing queued


def test_limits_and_malformed_bodies_are_422(api):
    doc = kickoff_campaign(samples=6000)
    r = api.post("/campaigns", json=doc, headers=AUTH)
    assert r.status_code == 422 and r.json()["problems"] == [
        {"field": "sampling.samples", "message": "6000 is over the limit of 5000"}]
    r = api.post("/campaigns", content=b"{not json", headers={**AUTH, "content-type": "application/json"})
    assert r.status_code == 422
    r = api.post("/campaigns", content=b"\xff\xd0{", headers={**AUTH, "content-type": "application/json"})
    assert r.status_code == 422 and r.json()["problems"] == [
        {"field": "body", "message": "the body is not a JSON document (not UTF-8 text)"}]
    r = api.post("/campaigns", json=[1, 2], headers=AUTH)
    assert r.status_code == 422 and r.json()["problems"][0]["field"] == "body"
    assert api.post("/scenarios/validate", json=kickoff_campaign(), headers=AUTH).json()["valid"] is True


def test_cli_client_submits_watches_downloads_and_cancels(api, tmp_path, capsys, monkeypatch):
    import re

    import yaml

    from jettison.cli import main
    url = str(api.base_url)
    path = tmp_path / "k.yaml"
    path.write_text(yaml.safe_dump(kickoff_campaign(samples=40, t_end=0.05)))
    monkeypatch.delenv("JETTISON_API_TOKEN", raising=False)
    assert main(["submit", str(path), "--server", url]) == 1
    assert "401" in capsys.readouterr().err
    monkeypatch.setenv("JETTISON_API_TOKEN", TOKEN)
    assert main(["submit", str(path), "--server", url, "--wait"]) == 0
    text = capsys.readouterr()
    cid = re.search(r"campaign ([0-9a-f]{32}) queued", text.out).group(1)
    assert f"campaign {cid} succeeded" in text.out and "40/40 samples" in text.err
    monkeypatch.setenv("JETTISON_SERVER", url)
    assert main(["status", cid]) == 0
    assert "succeeded, 40/40 samples, 0 failed" in capsys.readouterr().out
    assert main(["download", cid, "--out", str(tmp_path / "dl")]) == 0
    assert pq.read_table(tmp_path / "dl" / "samples.parquet").num_rows == 40
    # the report comes with the tables: the page the service draws, figures inlined
    assert "<img" in (tmp_path / "dl" / "report.html").read_text()
    assert main(["submit", str(path), "-n", "7", "--seed", "3"]) == 0      # set without editing the file
    other = re.search(r"campaign ([0-9a-f]{32}) queued", capsys.readouterr().out).group(1)
    assert api.get(f"/campaigns/{other}", headers=AUTH).json()["progress"]["total"] == 7
    assert main(["cancel", cid]) == 1
    assert "409" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**kickoff_campaign(), "simulation": {"t_end": 1.0, "dt": -1}}))
    assert main(["submit", str(bad)]) == 2
    assert "simulation.dt" in capsys.readouterr().err


def test_a_database_gone_under_the_service_refuses_new_campaigns_with_503(tmp_path, client):
    """SQLite would go on committing to the unlinked file and lose those campaigns at the next
    start: the service says 503 (and /healthz unhealthy) instead of a 202 it cannot keep."""
    settings = Settings(data_dir=tmp_path, api_token=TOKEN, max_samples=5000, chunk_size=100)
    with served(settings, client) as url, http(url) as c:
        assert c.post("/campaigns", json=kickoff_campaign(samples=10, t_end=0.05), headers=AUTH).status_code == 202
        for f in tmp_path.glob("jettison.sqlite*"):
            f.unlink()
        r = c.post("/campaigns", json=kickoff_campaign(samples=10, t_end=0.05, seed=3), headers=AUTH)
        assert r.status_code == 503 and r.json()["detail"].startswith("the database ")   # gone, or made anew
        h = c.get("/healthz")
        assert h.status_code == 503 and h.json()["status"] == "unhealthy"


def test_a_yaml_body_is_read_as_the_command_line_reads_a_file(api):
    """YAML 1.1 reads 2.0e4 as a string; the service's loader reads it as the number it is, names a
    problem's line, and takes the sample count and seed from the query."""
    import yaml
    text = yaml.safe_dump(kickoff_campaign(samples=40, t_end=0.05), sort_keys=False)
    text = text.replace("stiffness: 5000.0", "stiffness: 5.0e3")
    assert "5.0e3" in text and isinstance(yaml.safe_load(text)["forces"][0]["stiffness"], str)
    r = api.post("/campaigns", content=text, params={"samples": 9, "seed": 5},
                 headers={**AUTH, "content-type": "application/yaml"})
    assert r.status_code == 202, r.text
    assert api.get(r.headers["location"], headers=AUTH).json()["progress"]["total"] == 9
    bad = text.replace("stiffness: 5.0e3", "stifness: 5.0e3")
    r = api.post("/scenarios/validate", content=bad, headers={**AUTH, "content-type": "application/yaml"})
    line = 1 + next(i for i, t in enumerate(bad.splitlines()) if t.strip().startswith("stifness"))
    problem = next(p for p in r.json()["problems"] if p["field"].endswith("stifness"))
    assert r.status_code == 422 and problem["line"] == line and "did you mean 'stiffness'" in problem["message"]
    r = api.post("/campaigns", content=text, params={"samples": 0}, headers={**AUTH, "content-type": "application/yaml"})
    assert r.status_code == 422 and r.json()["problems"][0]["field"] == "query.samples"
    r = api.post("/campaigns", content=b"a: [", headers={**AUTH, "content-type": "application/yaml"})
    assert r.status_code == 422 and r.json()["problems"][0]["field"] == "body"


def test_a_huge_integer_and_a_repeated_key_are_named_in_a_body(api):
    import json
    text = json.dumps(kickoff_campaign(samples=10)).replace('"samples": 10', '"samples": ' + "9" * 5000)
    r = api.post("/campaigns", content=text, headers={**AUTH, "content-type": "application/json"})
    assert r.status_code == 422 and r.json()["problems"][0]["field"] == "sampling.samples"
    assert "an integer of 5000 digits" in r.json()["problems"][0]["message"]
    r = api.post("/scenarios/validate", content='{"name": "a", "name": "b"}',
                 headers={**AUTH, "content-type": "application/json"})
    assert r.status_code == 422 and r.json()["problems"] == [
        {"field": "body", "message": "the body is not a JSON document: duplicate key 'name'"}]
